// How cache entries are written so that many processes, on one machine or on several over a
// network file system, can share one cache folder (`shadeval validate --cache DIR`):
// - an entry is built in a private staging folder CACHE/.stage-<host>-<pid>-<n>-<entry>/ and
//   made visible by one rename onto its final name, so a reader sees a whole entry or none,
//   and a writer killed half-way leaves only its staging folder, which no reader looks at;
// - two writers of one entry: the first rename wins, the second finds a valid entry in place
//   and drops its copy, so one valid entry remains (the content is a function of the key);
// - an entry in place that does not verify (cache_valid) is moved aside and removed before
//   the new one goes in; readers verify every file's size and hash before using an entry.
// sweep_dead_writers removes what writers that are gone left behind.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

namespace shadeval {

// A fresh, empty staging folder for the entry `final_dir` (beside it, in the same cache
// folder, so that the rename stays within one file system). Registered with cleanup::add_temp,
// so an interrupted run removes it. "" with `error` set when it cannot be made.
std::filesystem::path begin_entry(const std::filesystem::path& final_dir, std::string& error);

// Moves `stage` to `final_dir` in one rename. When `final_dir` already holds a valid entry
// (another writer's), the staged copy is removed and that entry stands; `*won` (when given)
// says whether ours is the one in place. An entry in place that does not verify is moved
// aside first. "" or the error (the staged folder is then removed).
std::string publish_entry(const std::filesystem::path& stage,
                          const std::filesystem::path& final_dir, bool* won = nullptr);

// Removes a staging folder that will not be published (a write into it failed).
void abandon_entry(const std::filesystem::path& stage);

// Removes, from `cache_root` and from each entry folder in it, what writers that are no
// longer alive left behind: staging and discarded folders named with this host and a pid
// that is gone, and atomic-write temporary files (".NAME.tmp<pid>-<n>.EXT", core/image_io)
// of a pid that is gone. Live writers' files are kept. Returns how many were removed.
// A temporary file carries no host name: on a cache shared by machines, a file of another
// machine's live writer whose pid is free here is removed too; that writer's rename then
// fails and it reports "not cached" (never a wrong entry).
size_t sweep_dead_writers(const std::filesystem::path& cache_root);

// The pid a temporary name of core/image_io (".NAME.tmp<pid>-<n>.EXT") or of begin_entry
// (".stage-<host>-<pid>-...") was written by, and the host for the latter; pid 0 when the
// name is neither.
struct TempOwner {
    long pid = 0;
    std::string host;  // "" for the files of core/image_io
};
TempOwner temp_owner(const std::string& file_name);

}  // namespace shadeval
