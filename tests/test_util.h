// Small helpers shared by the tests: run_shadeval runs the shadeval binary (SHADEVAL_BINARY,
// defined for every test target), run_shell a shell command line.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

extern char** environ;

namespace shadeval::test {

// `s` as one single-quoted shell word.
inline std::string shell_quote(const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

// The whole file ("" when it cannot be read).
inline std::string read_text(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    try {
        return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    } catch (const std::exception&) {
        // /proc/PID/cmdline of a process that ended while it was read (seen on a busy
        // machine): reads as empty, as a file that is gone does.
        return {};
    }
}

// Live (not zombie) processes whose command line contains `marker`. A group kill that was
// just sent may take a moment to land, so this waits up to 2 s for them to go.
inline std::vector<std::string> live_processes_with(const std::string& marker) {
    std::vector<std::string> found;
    for (int attempt = 0; attempt < 40; ++attempt) {
        found.clear();
        std::error_code ec;
        for (const auto& e : std::filesystem::directory_iterator("/proc", ec)) {
            const std::string pid = e.path().filename().string();
            if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
            std::string cmd = read_text(e.path() / "cmdline");
            for (char& c : cmd)
                if (c == '\0') c = ' ';
            if (cmd.find(marker) == std::string::npos) continue;
            const std::string stat = read_text(e.path() / "stat");
            const auto close = stat.rfind(')');
            if (close != std::string::npos && close + 2 < stat.size() && stat[close + 2] == 'Z')
                continue;
            found.push_back(pid + ": " + cmd);
        }
        if (found.empty()) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return found;
}

// How run_shadeval runs the binary. The defaults: the test's working folder and environment,
// stdin from /dev/null, stdout and stderr captured apart, no time or resource limit.
struct RunOptions {
    std::filesystem::path cwd{};                             // "": the test's own
    std::vector<std::pair<std::string, std::string>> env{};  // NAME=value over the test's own
    bool merge_stderr = false;  // stderr into `out` as well, interleaved (`2>&1`); `err` is ""
    double timeout_s = 0;       // > 0: SIGKILL after that many seconds (timed_out is set)
    std::optional<rlim_t> max_file_bytes{};     // RLIMIT_FSIZE, soft and hard (`ulimit -f`)
    std::optional<rlim_t> max_address_bytes{};  // RLIMIT_AS, soft and hard (`ulimit -v`)
    bool ignore_sigxfsz = false;                // SIGXFSZ ignored (`trap '' XFSZ`)
};

// What a run did. exit_code is the exit status, or 128 + N when signal N killed it (as a shell
// reports it, and as shadeval itself exits on SIGINT/SIGTERM); `signal` tells the two apart.
struct RunResult {
    int exit_code = -1;  // -1: the process could not be started (the reason is in `err`)
    int signal = 0;      // N when killed by signal N, else 0
    bool timed_out = false;
    std::string out, err;
};

// A started process (start_shadeval), not yet waited for; the destructor kills (SIGKILL) and
// reaps it if wait() was not called, so a failed ASSERT leaves nothing running.
class Running {
  public:
    // argv[0] is the program's path (no PATH search).
    Running(std::vector<std::string> argv_s, const RunOptions& opt) : opt_(opt) {
        out_fd_ = ::memfd_create("shadeval-test-stdout", MFD_CLOEXEC);
        err_fd_ = opt.merge_stderr ? -1 : ::memfd_create("shadeval-test-stderr", MFD_CLOEXEC);
        if (out_fd_ < 0 || (!opt.merge_stderr && err_fd_ < 0)) {
            start_error_ = std::string("memfd_create: ") + std::strerror(errno);
            return;
        }
        std::vector<std::string> env_s;
        for (char** e = environ; *e != nullptr; ++e) {
            const std::string var(*e);
            bool replaced = false;
            for (const auto& [name, value] : opt.env)
                replaced = replaced || var.rfind(name + "=", 0) == 0;
            if (!replaced) env_s.push_back(var);
        }
        for (const auto& [name, value] : opt.env) env_s.push_back(name + "=" + value);
        std::vector<char*> argv, envp;
        for (auto& a : argv_s) argv.push_back(a.data());
        argv.push_back(nullptr);
        for (auto& e : env_s) envp.push_back(e.data());
        envp.push_back(nullptr);
        const std::string cwd = opt.cwd.string();
        const int out_fd = out_fd_, err_fd = opt.merge_stderr ? out_fd_ : err_fd_;
        pid_ = ::fork();
        if (pid_ < 0) {
            start_error_ = std::string("fork: ") + std::strerror(errno);
            return;
        }
        if (pid_ == 0) {  // the child: only async-signal-safe calls from here on
            auto fail = [err_fd](const char* what) {  // "WHAT: errno N", exit 127
                char num[16];
                int at = sizeof num;
                for (int e = errno; at == int(sizeof num) || e > 0; e /= 10)
                    num[--at] = char('0' + e % 10);
                [[maybe_unused]] ssize_t n = ::write(err_fd, what, std::strlen(what));
                n = ::write(err_fd, ": errno ", 8);
                n = ::write(err_fd, num + at, sizeof num - size_t(at));
                ::_exit(127);
            };
            const int null_fd = ::open("/dev/null", O_RDONLY);
            if (null_fd < 0 || ::dup2(null_fd, 0) < 0 || ::dup2(out_fd, 1) < 0 ||
                ::dup2(err_fd, 2) < 0)
                fail("run_shadeval: redirecting");
            if (!cwd.empty() && ::chdir(cwd.c_str()) != 0) fail("run_shadeval: chdir");
            if (opt.max_file_bytes) {
                const rlimit l{*opt.max_file_bytes, *opt.max_file_bytes};
                if (::setrlimit(RLIMIT_FSIZE, &l) != 0) fail("run_shadeval: RLIMIT_FSIZE");
            }
            if (opt.max_address_bytes) {
                const rlimit l{*opt.max_address_bytes, *opt.max_address_bytes};
                if (::setrlimit(RLIMIT_AS, &l) != 0) fail("run_shadeval: RLIMIT_AS");
            }
            if (opt.ignore_sigxfsz) ::signal(SIGXFSZ, SIG_IGN);
            ::execve(argv[0], argv.data(), envp.data());
            fail("run_shadeval: execve");
        }
    }
    Running(const Running&) = delete;
    Running& operator=(const Running&) = delete;
    ~Running() {
        if (pid_ > 0) {
            ::kill(pid_, SIGKILL);
            int status = 0;
            ::waitpid(pid_, &status, 0);
        }
        close_fds();
    }

    pid_t pid() const { return pid_; }
    // What it has written to stderr so far (to stdout, with merge_stderr).
    std::string err_so_far() const { return slurp(opt_.merge_stderr ? out_fd_ : err_fd_); }

    // Waits for it to end (up to timeout_s, then kills it).
    RunResult wait() {
        RunResult r;
        if (pid_ <= 0) {
            r.err = start_error_.empty() ? "run_shadeval: already waited for" : start_error_;
            return r;
        }
        int status = 0;
        pid_t got = 0;  // < 0: waitpid failed, and the status means nothing
        const auto reap = [&] {
            do {
                got = ::waitpid(pid_, &status, 0);
            } while (got < 0 && errno == EINTR);
        };
        if (opt_.timeout_s > 0) {
            const auto deadline =
                std::chrono::steady_clock::now() + std::chrono::duration<double>(opt_.timeout_s);
            for (;;) {
                got = ::waitpid(pid_, &status, WNOHANG);
                if (got < 0 && errno == EINTR) continue;
                if (got != 0) break;
                if (std::chrono::steady_clock::now() >= deadline) {
                    r.timed_out = true;
                    ::kill(pid_, SIGKILL);
                    reap();
                    break;
                }
                std::this_thread::sleep_for(std::chrono::milliseconds(5));
            }
        } else {
            reap();
        }
        pid_ = -1;
        if (got < 0) {
            // Never a pass: -1 is "could not run or reap", which no test expects.
            r.exit_code = -1;
        } else if (WIFEXITED(status)) {
            r.exit_code = WEXITSTATUS(status);
        } else if (WIFSIGNALED(status)) {
            r.signal = WTERMSIG(status);
            r.exit_code = 128 + r.signal;
        }
        r.out = slurp(out_fd_);
        if (!opt_.merge_stderr) r.err = slurp(err_fd_);
        close_fds();
        return r;
    }

  private:
    static std::string slurp(int fd) {
        std::string s;
        if (fd < 0) return s;
        char buf[65536];
        for (off_t at = 0;;) {
            const ssize_t n = ::pread(fd, buf, sizeof buf, at);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) break;
            s.append(buf, size_t(n));
            at += n;
        }
        return s;
    }
    void close_fds() {
        for (int* fd : {&out_fd_, &err_fd_})
            if (*fd >= 0) {
                ::close(*fd);
                *fd = -1;
            }
    }

    RunOptions opt_;
    pid_t pid_ = -1;
    int out_fd_ = -1, err_fd_ = -1;
    std::string start_error_;
};

// Starts `shadeval ARGS...` (no shell: each element is one argument) without waiting for it.
inline Running start_shadeval(const std::vector<std::string>& args, const RunOptions& opt = {}) {
    std::vector<std::string> argv = {SHADEVAL_BINARY};
    argv.insert(argv.end(), args.begin(), args.end());
    return Running(std::move(argv), opt);
}

// Runs `shadeval ARGS...` (no shell: each element is one argument) to its end. stdout and
// stderr are captured in memory, so they never land among a test's files.
inline RunResult run_shadeval(const std::vector<std::string>& args, const RunOptions& opt = {}) {
    return start_shadeval(args, opt).wait();
}

// The arguments as one line, for failure messages.
inline std::string join_args(const std::vector<std::string>& args) {
    std::string s;
    for (const auto& a : args) s += (s.empty() ? "" : " ") + a;
    return s;
}

// Runs a shell command line (/bin/sh -c, stdin from /dev/null); its exit status (-1 when the
// shell was killed) and its combined stdout + stderr in `output`.
inline int run_shell(const std::string& command, std::string& output) {
    RunOptions opt;
    opt.merge_stderr = true;
    RunResult r = Running({"/bin/sh", "-c", command}, opt).wait();
    output = std::move(r.out);
    if (r.exit_code == -1) output += r.err;
    return r.signal != 0 ? -1 : r.exit_code;
}

}  // namespace shadeval::test
