// Files written whole or not at all: each is written to a temporary name in its folder
// (sweeping the temporaries of writers that died) and renamed into place, several together
// when they belong together (an image and its aux file, a report's data and its page). The
// text writers are for everyone; AtomicBatch and the helpers below it are for core's own
// writers (core/image_io.cpp writes its images through them).
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace shadeval {

// Text files (reports, cache records) by the same temporary-name-and-rename rule.
// Errors name the file and the system's reason ("... cannot write the file: File too large").
std::string write_text_atomically(const std::filesystem::path& path, const std::string& text);
// Several text files committed together (AtomicBatch): all written to temporary names first,
// then moved into place with the first one of the list moved last; on a failure no old file
// is left replaced.
std::string write_texts_atomically(
    const std::vector<std::pair<std::filesystem::path, std::string>>& files);

// A data file and the page that shows it (report.json and index.html), committed so that no
// interruption, SIGKILL included, leaves a page beside a data file of another run: all is
// written first; then the page is replaced by a placeholder that shows no data ("this report
// is being written, or its run was interrupted"), the data file is moved into place, and
// the page last. Each state in between is the old pair, the placeholder with either data
// file, or the new pair. `with`: files the page shows (e.g. its plot), moved into place
// before the data file, so that the new page never appears without them.
std::string write_report_pair(
    const std::filesystem::path& data, const std::string& data_text,
    const std::filesystem::path& page, const std::string& page_html,
    const std::vector<std::pair<std::filesystem::path, std::string>>& with = {});

namespace atomic_files {

// Writes every (temp, final) pair, then moves them all into place; cleans up on any failure
// (the destructor removes what was not committed).
//
// The commit renames the files in the reverse order of add(): the first file added (OUT.exr,
// the one callers look for) is moved last, so once it is new, every other file of the batch
// (OUT.aux.exr, the preview) is new too. A final name that is a folder is refused before
// anything moves. A file that replaces an old one is swapped with it
// (renameat2(RENAME_EXCHANGE)), so the old file sits at the temporary name until the end:
// if a later rename fails, the earlier ones are swapped back (or, for a file that had no old
// version, moved away again) and no old file is left replaced. The renames run under
// cleanup::commit_lock(), so SIGINT/SIGTERM cannot stop the process between two of them.
// Only SIGKILL or a crash in that window (a few system calls) can leave a half commit, and
// then the one file that is new is never OUT.exr alone. Filesystems without RENAME_EXCHANGE
// fall back to a plain rename, which cannot be undone.
class AtomicBatch {
  public:
    AtomicBatch() = default;
    AtomicBatch(const AtomicBatch&) = delete;
    AtomicBatch& operator=(const AtomicBatch&) = delete;
    ~AtomicBatch();
    // The temporary name to write `final` at (registered for removal on a signal).
    std::filesystem::path add(const std::filesystem::path& final);
    // "" when every file is in place, else the error (and no old file is left replaced).
    std::string commit();

  private:
    std::vector<std::pair<std::filesystem::path, std::filesystem::path>> files_;
};

// Why no file can be created at `tmp`, beside `shown` ("" when one can), as a message naming
// `shown`, the operation and the reason: the folder missing or not a folder, or the system's
// reason (OpenImageIO's own messages say only "Could not open").
std::string create_problem(const std::filesystem::path& tmp, const std::filesystem::path& shown,
                           const char* what);
// `text` into a new file `tmp`; errors name `shown` and the system's reason.
std::string write_new_file(const std::filesystem::path& tmp, const std::filesystem::path& shown,
                           const std::string& text);
// The system's reason when a write failed for one of the reasons a user can act on (OpenEXR's
// and libpng's messages do not carry errno): " (reason)", or "" otherwise.
std::string system_reason(int e);

}  // namespace atomic_files
}  // namespace shadeval
