#include "core/atomic_files.h"

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <system_error>

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/cleanup.h"
#include "core/html.h"
#include "core/temp_names.h"

namespace shadeval {

namespace fs = std::filesystem;

namespace {

// Removes the temporaries of `target` (temp_name's ".STEM.tmpPID-N.EXT") left by writers
// that are gone: a process killed between writing and renaming (SIGKILL cannot be caught)
// leaves one, and the next write of the same file sweeps it. Live writers' are kept.
void sweep_dead_temps(const fs::path& dir, const fs::path& target) {
    const std::string stem = target.stem().string(), ext = target.extension().string();
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const TempName t = parse_temp_name(it->path().filename().string());
        if (t.kind != TempName::Kind::File || t.stem != stem || t.ext != ext ||
            !cleanup::pid_is_gone(t.pid))
            continue;
        std::error_code rm;
        fs::remove(it->path(), rm);
    }
}

// A sibling temporary name with the same extension (OpenImageIO picks the format from it).
fs::path temp_name(const fs::path& target) {
    static std::atomic<unsigned> counter{0};
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    sweep_dead_temps(dir, target);
    return dir / temp_file_name(target.stem().string(), ::getpid(), counter++,
                                target.extension().string());
}

}  // namespace

namespace atomic_files {

std::string system_reason(int e) {
    switch (e) {
        case EFBIG:
        case ENOSPC:
        case EDQUOT:
        case EIO:
        case EACCES:
        case EPERM:
        case EROFS:
        case ENOENT:
        case ENOTDIR:
            return std::string(" (") + std::strerror(e) + ")";
        default:
            return {};
    }
}

std::string create_problem(const fs::path& tmp, const fs::path& shown, const char* what) {
    const fs::path folder = shown.parent_path().empty() ? fs::path(".") : shown.parent_path();
    struct stat st {};
    if (::stat(folder.c_str(), &st) != 0)
        return fmt::format(
            "{}: cannot write the {}: the folder {} {}", shown.string(), what, folder.string(),
            errno == ENOENT ? std::string("does not exist")
                            : std::string("cannot be read: ") + std::strerror(errno));
    if (!S_ISDIR(st.st_mode))
        return fmt::format("{}: cannot write the {}: {} is not a folder", shown.string(), what,
                           folder.string());
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0)
        return fmt::format("{}: cannot write the {}: cannot create a file in the folder {}: {}",
                           shown.string(), what, folder.string(), std::strerror(errno));
    ::close(fd);
    ::unlink(tmp.c_str());
    return {};
}

AtomicBatch::~AtomicBatch() {
    std::error_code ec;
    for (auto& [tmp, final] : files_) {
        fs::remove(tmp, ec);
        cleanup::remove_temp(tmp);
    }
}

fs::path AtomicBatch::add(const fs::path& final) {
    files_.emplace_back(temp_name(final), final);
    cleanup::add_temp(files_.back().first);
    return files_.back().first;
}

std::string AtomicBatch::commit() {
    auto lock = cleanup::commit_lock();
    for (auto& [tmp, final] : files_) {
        struct stat st {};
        if (::stat(final.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
            return fmt::format("{}: is a folder; cannot replace it with the file", final.string());
        // A device, FIFO or socket is never replaced by a rename (as root, "--heatmap
        // /dev/full" would have put a PNG where the device was).
        if (::lstat(final.c_str(), &st) == 0 && !S_ISREG(st.st_mode) && !S_ISLNK(st.st_mode))
            return fmt::format(
                "{}: cannot write the file: it is {}; expected a regular file or a new name",
                final.string(),
                S_ISFIFO(st.st_mode)   ? "a FIFO"
                : S_ISCHR(st.st_mode)  ? "a character device"
                : S_ISBLK(st.st_mode)  ? "a block device"
                : S_ISSOCK(st.st_mode) ? "a socket"
                                       : "a special file");
    }
    struct Moved {
        const fs::path* tmp;
        const fs::path* final;
        bool swapped;  // the old file is now at *tmp
    };
    std::vector<Moved> moved;
    auto undo = [&] {
        for (auto it = moved.rbegin(); it != moved.rend(); ++it) {
            if (it->swapped)
                ::renameat2(AT_FDCWD, it->tmp->c_str(), AT_FDCWD, it->final->c_str(),
                            RENAME_EXCHANGE);
            else
                ::rename(it->final->c_str(), it->tmp->c_str());
        }
    };
    for (auto it = files_.rbegin(); it != files_.rend(); ++it) {
        const fs::path& tmp = it->first;
        const fs::path& final = it->second;
        struct stat st {};
        bool swapped = false;
        int rc = -1;
        if (::lstat(final.c_str(), &st) == 0) {
            rc = ::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, final.c_str(), RENAME_EXCHANGE);
            swapped = rc == 0;
            if (rc != 0 && (errno == EINVAL || errno == ENOSYS || errno == EOPNOTSUPP))
                rc = ::rename(tmp.c_str(), final.c_str());
        } else {
            rc = ::rename(tmp.c_str(), final.c_str());
        }
        if (rc != 0) {
            const int e = errno;
            undo();
            return fmt::format("{}: cannot move the finished file into place: {}", final.string(),
                               std::strerror(e));
        }
        moved.push_back({&tmp, &final, swapped});
    }
    // Committed: what the temporary names hold now is the old files (or nothing).
    std::error_code ec;
    for (auto& [tmp, final] : files_) {
        fs::remove(tmp, ec);
        cleanup::remove_temp(tmp);
    }
    files_.clear();
    return {};
}

std::string write_new_file(const fs::path& tmp, const fs::path& shown, const std::string& text) {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0)
        return fmt::format("{}: cannot create the file {}: {}", shown.string(), tmp.string(),
                           std::strerror(errno));
    size_t done = 0;
    while (done < text.size()) {
        const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            const int e = n < 0 ? errno : EIO;
            ::close(fd);
            return fmt::format("{}: cannot write the file: {}", shown.string(), std::strerror(e));
        }
        done += size_t(n);
    }
    if (::close(fd) != 0)
        return fmt::format("{}: cannot write the file: {}", shown.string(), std::strerror(errno));
    return {};
}

}  // namespace atomic_files

using atomic_files::AtomicBatch;
using atomic_files::write_new_file;

std::string write_text_atomically(const fs::path& path, const std::string& text) {
    return write_texts_atomically({{path, text}});
}

std::string write_texts_atomically(
    const std::vector<std::pair<std::filesystem::path, std::string>>& files) {
    AtomicBatch batch;
    for (const auto& [path, text] : files)
        if (auto e = write_new_file(batch.add(path), path, text); !e.empty()) return e;
    return batch.commit();
}

std::string write_report_pair(const fs::path& data, const std::string& data_text,
                              const fs::path& page, const std::string& page_html,
                              const std::vector<std::pair<fs::path, std::string>>& with) {
    const std::string placeholder = fmt::format(
        "<!doctype html><html lang=en><head><meta charset=utf-8>"
        "<meta name=shadeval-generation content=incomplete><title>shadeval: report being "
        "written</title></head><body><h1>This report is being written</h1><p>Or the run that "
        "was writing it was interrupted. {} beside this page may belong to a newer run than "
        "the page that was here; run the command again for a whole report.</p></body></html>\n",
        html_escape(data.filename().string()));
    AtomicBatch hold, pair;
    if (auto e = write_new_file(hold.add(page), page, placeholder); !e.empty()) return e;
    // The batch moves the last of its list first: `with`, the data file, then the page.
    if (auto e = write_new_file(pair.add(page), page, page_html); !e.empty()) return e;
    if (auto e = write_new_file(pair.add(data), data, data_text); !e.empty()) return e;
    for (const auto& [path, text] : with)
        if (auto e = write_new_file(pair.add(path), path, text); !e.empty()) return e;
    if (auto e = hold.commit(); !e.empty()) return e;
    return pair.commit();
}

}  // namespace shadeval
