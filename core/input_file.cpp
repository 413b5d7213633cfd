#include "core/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <fmt/format.h>

namespace shadeval {

namespace {

std::string kind_of(mode_t mode) {
    return S_ISDIR(mode)    ? "a folder"
           : S_ISFIFO(mode) ? "a FIFO"
           : S_ISCHR(mode)  ? "a character device"
           : S_ISBLK(mode)  ? "a block device"
           : S_ISSOCK(mode) ? "a socket"
                            : "a special file";
}

std::string prefix(const std::filesystem::path& path, const std::string& what) {
    return what.empty() ? path.string() + ": " : path.string() + ": " + what + ": ";
}

}  // namespace

std::string file_kind_problem(const std::filesystem::path& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0)
        return std::string(errno == ENOENT ? "missing: " : "") + std::strerror(errno);
    return S_ISREG(st.st_mode) ? "" : kind_of(st.st_mode);
}

std::string regular_file_error(const std::filesystem::path& path, const std::string& what) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0)
        return prefix(path, what) + "cannot read: " + std::strerror(errno);
    if (S_ISREG(st.st_mode)) return {};
    return prefix(path, what) + "is " + kind_of(st.st_mode) + "; expected a regular file";
}

std::string read_regular_file(const std::filesystem::path& path, int64_t max_bytes,
                              std::string& out, const std::string& what) {
    out.clear();
    if (auto e = regular_file_error(path, what); !e.empty()) return e;
    const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) return prefix(path, what) + "cannot read: " + std::strerror(errno);
    struct stat st {};
    std::string error;
    if (::fstat(fd, &st) != 0) {
        error = prefix(path, what) + "cannot read: " + std::strerror(errno);
    } else if (!S_ISREG(st.st_mode)) {
        error = prefix(path, what) + "is " + kind_of(st.st_mode) + "; expected a regular file";
    } else if (st.st_size > max_bytes) {
        error = fmt::format("{}the file is {} bytes, over the limit of {}", prefix(path, what),
                            int64_t(st.st_size), max_bytes);
    } else {
        out.resize(size_t(st.st_size));
        size_t got = 0;
        // Up to the cap and one byte more: a file that grows while read is refused too.
        for (;;) {
            if (got == out.size()) {
                if (int64_t(out.size()) > max_bytes) break;
                out.resize(std::min<size_t>(size_t(max_bytes) + 1, out.size() * 2 + 4096));
            }
            const ssize_t n = ::read(fd, out.data() + got, out.size() - got);
            if (n < 0 && errno == EINTR) continue;
            if (n < 0) {
                error = prefix(path, what) + "cannot read: " + std::strerror(errno);
                break;
            }
            if (n == 0) break;
            got += size_t(n);
        }
        out.resize(got);
        if (error.empty() && int64_t(got) > max_bytes)
            error = fmt::format("{}the file is over the limit of {} bytes", prefix(path, what),
                                max_bytes);
    }
    ::close(fd);
    if (!error.empty()) out.clear();
    return error;
}

}  // namespace shadeval
