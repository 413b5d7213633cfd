// Input files read whole (report fragments, bench.json, scene and mesh files): only regular
// files, up to a size cap. A FIFO would block the read, /dev/zero would grow the buffer
// until the allocation fails, and a folder reads as an empty file: each is refused up front
// with a message that says what the path is.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace shadeval {

// What a path that is not a regular file is ("a FIFO", "a folder", "a character device",
// ...), "" for a regular file, or the system's reason it cannot be examined ("No such file
// or directory"), prefixed "missing: " when it does not exist.
std::string file_kind_problem(const std::filesystem::path& path);

// "" or "PATH: is a FIFO; expected a regular file" / "PATH: cannot read: No such file or
// directory" (the `what` word, e.g. "the scene file", goes before the reason when given).
std::string regular_file_error(const std::filesystem::path& path, const std::string& what = "");

// Reads a regular file of at most `max_bytes` into `out`. The file is opened without
// blocking and checked again on the open descriptor, so a path swapped for a FIFO between
// the check and the open cannot hang the read. "" or a message naming the file and why.
std::string read_regular_file(const std::filesystem::path& path, int64_t max_bytes,
                              std::string& out, const std::string& what = "");

}  // namespace shadeval
