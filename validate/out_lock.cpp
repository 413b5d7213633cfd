#include "validate/out_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

namespace shadeval {

OutLock::~OutLock() {
    if (fd_ >= 0) ::close(fd_);
}

std::string OutLock::take(const std::filesystem::path& out, const std::string& command) {
    const std::filesystem::path path = out / ".shadeval-lock";
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    // The folder is what the user named and what cannot take files: the lock file is ours.
    if (fd < 0) return fmt::format("cannot write {}: {}", out.string(), std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        char text[64] = {0};
        const ssize_t n = ::pread(fd, text, sizeof text - 1, 0);
        ::close(fd);
        // The holder wrote "PID COMMAND" (or, before bench and stress took it, "PID").
        std::string holder = n > 0 ? std::string(text, size_t(n)) : "";
        std::string pid = holder.substr(0, holder.find(' '));
        std::string who = holder.find(' ') == std::string::npos
                              ? std::string("validate")
                              : holder.substr(holder.find(' ') + 1);
        if (pid.empty()) pid = "unknown";
        return fmt::format("another {} is writing {} (pid {}); wait for it or choose another --out",
                           who == "validate" ? "validate" : "shadeval " + who, out.string(), pid);
    }
    const std::string me = fmt::format("{} {}", ::getpid(), command);
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, me.data(), me.size(), 0) < 0) {
        // The lock holds without the pid; only the message of a second run loses it.
    }
    fd_ = fd;
    return {};
}

}  // namespace shadeval
