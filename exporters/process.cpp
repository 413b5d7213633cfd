#include "exporters/process.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace shadeval {

namespace fs = std::filesystem;

std::string ProcessResult::describe(const std::string& name) const {
    std::string s;
    if (not_found) return fmt::format("{} not found", name);
    if (timed_out)
        s = fmt::format("{} timed out and was killed", name);
    else if (signal != 0)
        s = fmt::format("{} was killed by signal {}", name, signal);
    else
        s = fmt::format("{} exited {}", name, exit_code);
    if (!log_tail.empty()) s += ":\n" + log_tail;
    return s;
}

fs::path find_executable(const std::string& program) {
    auto runnable = [](const fs::path& p) {
        struct stat st {};
        return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(p.c_str(), X_OK) == 0;
    };
    if (program.find('/') != std::string::npos)
        return runnable(program) ? fs::path(program) : fs::path();
    const char* path = std::getenv("PATH");
    std::string dirs = path ? path : "/usr/local/bin:/usr/bin:/bin";
    size_t start = 0;
    while (start <= dirs.size()) {
        size_t end = dirs.find(':', start);
        if (end == std::string::npos) end = dirs.size();
        const std::string dir = dirs.substr(start, end - start);
        const fs::path candidate = fs::path(dir.empty() ? "." : dir) / program;
        if (runnable(candidate)) return candidate;
        start = end + 1;
    }
    return {};
}

std::string log_end(const fs::path& log, size_t max_bytes) {
    std::ifstream in(log, std::ios::binary);
    if (!in) return {};
    in.seekg(0, std::ios::end);
    const auto size = static_cast<size_t>(std::max<std::streamoff>(0, in.tellg()));
    const size_t n = std::min(size, max_bytes);
    in.seekg(static_cast<std::streamoff>(size - n));
    std::string text(n, '\0');
    in.read(text.data(), static_cast<std::streamsize>(n));
    text.resize(static_cast<size_t>(in.gcount()));
    return text;
}

namespace {

// Only the log's last 64 KiB are read and each line is cut at 300 characters as it is read,
// so a renderer that prints megabytes without a newline (or binary garbage) costs no memory.
std::string tail_of(const fs::path& log, int lines) {
    constexpr std::streamoff kWindow = 64 * 1024;
    constexpr size_t kLineChars = 300;
    std::ifstream in(log, std::ios::binary);
    if (!in) return {};
    in.seekg(0, std::ios::end);
    const std::streamoff size = in.tellg();
    const bool cut = size > kWindow;
    in.seekg(cut ? size - kWindow : 0);
    std::deque<std::string> last;
    std::string clean;
    bool first = true;  // after a cut, the first (partial) line is dropped
    auto finish_line = [&] {
        if (!clean.empty() && !(first && cut)) {
            last.push_back(clean);
            if (int(last.size()) > lines) last.pop_front();
        }
        first = false;
        clean.clear();
    };
    std::vector<char> buf(8192);
    while (in) {
        in.read(buf.data(), std::streamsize(buf.size()));
        for (std::streamsize i = 0; i < in.gcount(); ++i) {
            const char c = buf[size_t(i)];
            if (c == '\n') {
                finish_line();
                continue;
            }
            // Printable ASCII only: no control sequences, and no bytes that could be invalid
            // UTF-8 (report.json must stay valid JSON whatever the renderer printed).
            const auto u = static_cast<unsigned char>(c);
            if (clean.size() >= kLineChars || (u < 32 && c != '\t') || u == 127) continue;
            clean += u < 128 ? c : '?';
        }
    }
    finish_line();
    std::string out;
    for (const auto& l : last) out += (out.empty() ? "" : "\n") + l;
    return out;
}

}  // namespace

ProcessResult run_process(const std::vector<std::string>& argv, const fs::path& cwd,
                          const fs::path& log, double timeout_seconds, int tail_lines) {
    ProcessResult r;
    // Absolute: the child changes into `cwd` before the exec, where "./fake" is not found.
    fs::path exe = argv.empty() ? fs::path() : find_executable(argv[0]);
    std::error_code abs_ec;
    if (!exe.empty()) exe = fs::absolute(exe, abs_ec);
    if (exe.empty()) {
        r.not_found = true;
        return r;
    }
    posix_spawn_file_actions_t actions;
    posix_spawnattr_t attr;
    posix_spawn_file_actions_init(&actions);
    posix_spawnattr_init(&attr);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
    posix_spawnattr_setpgroup(&attr, 0);  // its own group, so a timeout kills its children too
    sigset_t defaults;
    sigemptyset(&defaults);
    sigaddset(&defaults, SIGPIPE);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGDEF);

    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_t pid = -1;
    const int err = posix_spawn(&pid, exe.c_str(), &actions, &attr, args.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attr);
    if (err != 0) {
        r.not_found = true;
        return r;
    }

    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_seconds);
    int status = 0;
    for (;;) {
        const pid_t w = ::waitpid(pid, &status, WNOHANG);
        if (w == pid) break;
        if (w < 0) {
            r.signal = SIGKILL;
            break;
        }
        if (std::chrono::steady_clock::now() > deadline) {
            ::kill(-pid, SIGKILL);
            ::waitpid(pid, &status, 0);
            r.timed_out = true;
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    // Whatever the group left running (a renderer's own children) goes with it.
    ::kill(-pid, SIGKILL);
    if (!r.timed_out) {
        if (WIFEXITED(status))
            r.exit_code = WEXITSTATUS(status);
        else if (WIFSIGNALED(status))
            r.signal = WTERMSIG(status);
    }
    r.log_tail = tail_of(log, tail_lines);
    return r;
}

}  // namespace shadeval
