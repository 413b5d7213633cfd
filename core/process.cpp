#include "core/process.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <string_view>
#include <thread>
#include <vector>

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <fmt/format.h>
#include <linux/close_range.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include "core/cleanup.h"

extern char** environ;

namespace shadeval {

namespace fs = std::filesystem;

std::string ProcessResult::describe(const std::string& name) const {
    std::string s;
    if (not_found) return fmt::format("{} not found", name);
    if (!start_error.empty()) return fmt::format("{}: {}", name, start_error);
    if (timed_out)
        s = fmt::format("{} timed out after {:g} s (raise it with --timeout SECONDS)", name,
                        timeout_seconds);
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
// '\r' ends a line as '\n' does (progress counters). A last line with no end (the renderer
// was killed mid-line, or the whole window is one line) shows its last 2 KiB instead: the
// end of a progress line or of a long message is what says where it stopped.
std::string tail_of(const fs::path& log, int lines, std::streamoff from = 0) {
    constexpr std::streamoff kWindow = 64 * 1024;
    constexpr size_t kLineChars = 300;
    constexpr size_t kPartialChars = 2048;
    std::ifstream in(log, std::ios::binary);
    if (!in) return {};
    in.seekg(0, std::ios::end);
    const std::streamoff size = in.tellg();
    const std::streamoff start = std::max(from, size - kWindow);
    const bool cut = start > from;
    in.seekg(std::max<std::streamoff>(0, start));
    std::deque<std::string> last;
    std::string head;   // the line's first kLineChars characters, cleaned
    std::string end;    // its last kPartialChars (at most twice that before a trim), cleaned
    bool first = true;  // after a cut, the first (partial) line is dropped once it ends
    auto push = [&](const std::string& line) {
        if (line.empty()) return;
        last.push_back(line);
        if (int(last.size()) > lines) last.pop_front();
    };
    std::vector<char> buf(8192);
    while (in) {
        in.read(buf.data(), std::streamsize(buf.size()));
        for (std::streamsize i = 0; i < in.gcount(); ++i) {
            const char c = buf[size_t(i)];
            if (c == '\n' || c == '\r') {
                if (!(first && cut)) push(head);
                first = false;
                head.clear();
                end.clear();
                continue;
            }
            // Printable ASCII only: no control sequences, and no bytes that could be invalid
            // UTF-8 (report.json must stay valid JSON whatever the renderer printed).
            const auto u = static_cast<unsigned char>(c);
            if ((u < 32 && c != '\t') || u == 127) continue;
            const char shown = u < 128 ? c : '?';
            if (head.size() < kLineChars) head += shown;
            end += shown;
            if (end.size() >= 2 * kPartialChars) end.erase(0, end.size() - kPartialChars);
        }
    }
    if (end.size() > kPartialChars) end.erase(0, end.size() - kPartialChars);
    push(end);
    std::string out;
    for (const auto& l : last) out += (out.empty() ? "" : "\n") + l;
    return out;
}

// What the child reports through the pipe when it cannot exec: which step, and errno.
struct StartFailure {
    int step = 0;  // 1: opening the log, 2: changing into the folder, 3: exec
    int error = 0;
};

// The first line of a script, "#!/x/y", for a "bad interpreter" message ("" otherwise).
std::string shebang(const fs::path& exe) {
    std::ifstream in(exe, std::ios::binary);
    std::string line(128, '\0');
    in.read(line.data(), std::streamsize(line.size()));
    line.resize(size_t(in.gcount()));
    line = line.substr(0, line.find('\n'));
    if (line.rfind("#!", 0) != 0) return {};
    for (char& ch : line)
        if (static_cast<unsigned char>(ch) < 32 || static_cast<unsigned char>(ch) > 126) ch = '?';
    return line;
}

std::string start_failure_text(const StartFailure& f, const fs::path& exe, const fs::path& cwd,
                               const fs::path& log) {
    const std::string reason = std::strerror(f.error);
    if (f.step == 1) return fmt::format("cannot open the log {}: {}", log.string(), reason);
    if (f.step == 2)
        return fmt::format("cannot change into the folder {}: {}", cwd.string(), reason);
    const std::string line = shebang(exe);
    if ((f.error == ENOENT || f.error == EACCES || f.error == ELIBBAD) && !line.empty())
        return fmt::format("exec failed: bad interpreter: {}: {}", line, reason);
    if (f.error == ENOEXEC)
        return fmt::format("exec failed: not a program or script with a #! line: {}", reason);
    if (f.error == EACCES) return "exec failed: permission denied";
    return "exec failed: " + reason;
}

// What the keeper tells shadeval through its pipe: first kStarted (the renderer's exec
// succeeded) or kStartFailed, and, when the renderer has ended, kExited with its status.
struct KeeperMessage {
    enum Kind : int { kStarted = 1, kStartFailed = 2, kExited = 3 };
    int kind = 0;
    StartFailure failure;
    int status = 0;
};

bool read_message(int fd, KeeperMessage& m) {
    size_t got = 0;
    auto* p = reinterpret_cast<char*>(&m);
    while (got < sizeof m) {
        const ssize_t n = ::read(fd, p + got, sizeof m - got);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        got += size_t(n);
    }
    return true;
}

// From here to the end of keeper_main: code that runs in the forked child of a threaded
// process, so system calls only (async-signal-safe): no allocation, no locks, no stdio.

void send(int fd, const KeeperMessage& m) {
    const ssize_t n = ::write(fd, &m, sizeof m);  // 20 bytes: one atomic pipe write
    (void)n;
}

void pause_ms(long ms) {
    timespec ts{0, ms * 1000000L};
    while (::nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
}

// Kills every process below the keeper. It is a child subreaper, so a descendant whose
// parent dies is reparented to it: killing its children, reaping, and reading its children
// again reaches every level, also processes that left the group with setsid. Bounded (2 s).
void kill_descendants_of_self() {
    char path[64] = "/proc/self/task/";
    {  // "/proc/self/task/<tid>/children", the keeper being single-threaded
        char digits[16];
        int n = 0;
        for (pid_t t = ::getpid(); t > 0; t /= 10) digits[n++] = char('0' + t % 10);
        size_t at = 16;
        while (n > 0) path[at++] = digits[--n];
        const char tail[] = "/children";
        for (size_t i = 0; i < sizeof tail; ++i) path[at + i] = tail[i];
    }
    for (int round = 0; round < 2000; ++round) {
        bool any = false;
        const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
        if (fd >= 0) {
            char buf[4096];
            long value = -1;
            for (;;) {
                const ssize_t n = ::read(fd, buf, sizeof buf);
                if (n < 0 && errno == EINTR) continue;
                if (n <= 0) break;
                for (ssize_t i = 0; i < n; ++i) {
                    if (buf[i] >= '0' && buf[i] <= '9') {
                        value = (value < 0 ? 0 : value * 10) + (buf[i] - '0');
                    } else if (value > 0) {
                        ::kill(pid_t(value), SIGKILL);
                        any = true;
                        value = -1;
                    }
                }
            }
            if (value > 0) {
                ::kill(pid_t(value), SIGKILL);
                any = true;
            }
            ::close(fd);
        }
        int st = 0;
        bool reaped = false;
        pid_t w;
        while ((w = ::waitpid(-1, &st, WNOHANG)) > 0) reaped = true;
        if (w < 0 && errno == ECHILD) return;  // nothing left below
        if (!any && !reaped) pause_ms(1);
    }
}

// The keeper: a small process between shadeval and the renderer, so that nothing the
// renderer starts outlives shadeval even when shadeval is killed with SIGKILL (which no
// handler sees). It starts the renderer, waits for it, and polls its own parent: when
// shadeval is gone it kills every descendant (kill_descendants_of_self) and exits; when the
// renderer ends it does the same for what the renderer left behind, reports the status and
// exits. A timeout or shadeval's signal handlers kill its whole group (keeper and renderer)
// at once; descendants that left the group are then reparented to shadeval, which finds
// them (cleanup::kill_orphans).
// `serve`: a job server's keeper (ServerProcess), whose fd 0 (the requests) and fd 3 (the
// answers) the renderer keeps.
[[noreturn]] void keeper_main(pid_t shadeval, int report_fd, const char* exe, char* const* argv,
                              char* const* envp, const char* log, const char* cwd, bool serve) {
    ::prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0);
    // Only the report pipe and 0, 1, 2 (and a server's 3): a copy of another run's pipe here
    // would keep that run from seeing its keeper's end.
    const int first = serve ? 4 : 3;
    if (report_fd > first) ::syscall(SYS_close_range, unsigned(first), unsigned(report_fd - 1), 0u);
    ::syscall(SYS_close_range, unsigned(report_fd + 1), ~0u, 0u);
    struct sigaction dfl {};
    dfl.sa_handler = SIG_DFL;
    for (int sig : {SIGPIPE, SIGXFSZ, SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGCHLD})
        ::sigaction(sig, &dfl, nullptr);
    // SIGCHLD blocked here and waited for (sigtimedwait), so that the keeper wakes when the
    // renderer ends; the renderer gets an empty mask.
    sigset_t none, chld;
    sigemptyset(&none);
    sigemptyset(&chld);
    sigaddset(&chld, SIGCHLD);
    ::sigprocmask(SIG_SETMASK, &chld, nullptr);
    int exec_pipe[2];
    KeeperMessage m;
    if (::pipe2(exec_pipe, O_CLOEXEC) != 0) {
        m.kind = KeeperMessage::kStartFailed;
        m.failure = {3, errno};
        send(report_fd, m);
        ::_exit(127);
    }
    const pid_t keeper = ::getpid();
    const pid_t renderer = ::fork();
    if (renderer == 0) {
        StartFailure f;
        ::sigprocmask(SIG_SETMASK, &none, nullptr);
        // Dies with the keeper; if the keeper died before this line, do not run at all.
        ::prctl(PR_SET_PDEATHSIG, SIGKILL, 0, 0, 0);
        if (::getppid() != keeper) ::_exit(127);
        // No descriptor of shadeval's but 0, 1, 2 reaches the renderer.
        ::syscall(SYS_close_range, 3u, ~0u, CLOSE_RANGE_CLOEXEC);
        if (serve) {
            ::fcntl(3, F_SETFD, 0);  // the answers
        } else {
            const int null_fd = ::open("/dev/null", O_RDONLY);
            if (null_fd >= 0) ::dup2(null_fd, 0);
        }
        const int log_fd = ::open(log, O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (log_fd < 0) {
            f = {1, errno};
        } else {
            ::dup2(log_fd, 1);
            ::dup2(log_fd, 2);
            if (cwd[0] != '\0' && ::chdir(cwd) != 0) {
                f = {2, errno};
            } else {
                ::execve(exe, argv, envp);
                f = {3, errno};
            }
        }
        const ssize_t n = ::write(exec_pipe[1], &f, sizeof f);
        (void)n;
        ::_exit(127);
    }
    ::close(exec_pipe[1]);
    if (renderer < 0) {
        m.kind = KeeperMessage::kStartFailed;
        m.failure = {3, errno};
        send(report_fd, m);
        ::_exit(127);
    }
    // The exec pipe closes on exec (nothing read) or carries the reason it failed.
    StartFailure f;
    ssize_t n = 0;
    do {
        n = ::read(exec_pipe[0], &f, sizeof f);
    } while (n < 0 && errno == EINTR);
    ::close(exec_pipe[0]);
    int status = 0;
    if (n == ssize_t(sizeof f)) {
        ::waitpid(renderer, &status, 0);
        m.kind = KeeperMessage::kStartFailed;
        m.failure = f;
        send(report_fd, m);
        ::_exit(127);
    }
    m.kind = KeeperMessage::kStarted;
    send(report_fd, m);
    for (;;) {
        // Reap whatever ended (orphans reparented here included), noting the renderer.
        bool renderer_done = false;
        for (;;) {
            int st = 0;
            const pid_t w = ::waitpid(-1, &st, WNOHANG);
            if (w <= 0) break;
            if (w == renderer) {
                status = st;
                renderer_done = true;
            }
        }
        if (renderer_done) break;
        if (::getppid() != shadeval) {  // shadeval is gone (SIGKILL): take everything along
            kill_descendants_of_self();
            ::_exit(137);
        }
        timespec wait{0, 5 * 1000000L};  // a child's end, or 5 ms to look at shadeval again
        ::sigtimedwait(&chld, nullptr, &wait);
    }
    kill_descendants_of_self();
    m.kind = KeeperMessage::kExited;
    m.status = status;
    send(report_fd, m);
    ::_exit(0);
}

}  // namespace

std::string executable_problem(const std::string& option, const std::string& program,
                               const std::string& debian_package) {
    if (program.empty())
        return fmt::format("{} '': an empty name; expected a program on PATH or a path", option);
    // "." and ".." hold no '/' but are folders, never names on PATH: said as paths are.
    if (program.find('/') == std::string::npos && program != "." && program != "..") {
        if (!find_executable(program).empty()) return {};
        return fmt::format("{} not found on PATH (install the Debian package {}, or give {} PATH)",
                           program, debian_package, option);
    }
    struct stat st {};
    if (::stat(program.c_str(), &st) != 0) {
        const int e = errno;
        return fmt::format("{} {}: {}({})", option, program, e == ENOENT ? "not found " : "",
                           std::strerror(e));
    }
    if (S_ISDIR(st.st_mode)) return fmt::format("{} {}: is a directory", option, program);
    if (!S_ISREG(st.st_mode)) return fmt::format("{} {}: not a regular file", option, program);
    if (::access(program.c_str(), X_OK) != 0)
        return fmt::format("{} {}: permission denied (not executable)", option, program);
    return {};
}

std::string prepare_keep_dir(const fs::path& dir) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec)
        return fmt::format("--keep {}: cannot create the folder: {}", dir.string(), ec.message());
    if (!fs::is_directory(dir, ec)) return fmt::format("--keep {}: not a folder", dir.string());
    auto it = fs::directory_iterator(dir, ec);
    if (ec) return fmt::format("--keep {}: cannot list the folder: {}", dir.string(), ec.message());
    if (it != fs::directory_iterator())
        return fmt::format(
            "--keep {}: the folder is not empty (it holds {}); give a new or empty folder, so "
            "that no earlier run's files can be taken for this run's",
            dir.string(), it->path().filename().string());
    return {};
}

namespace {

// Moves `fd` to a number >= 10 (close-on-exec), so that the keeper's dup2 onto 0 and 3
// never lands on it; -1 stays -1.
int above_standard(int fd) {
    if (fd < 0 || fd >= 10) return fd;
    const int moved = ::fcntl(fd, F_DUPFD_CLOEXEC, 10);
    ::close(fd);
    return moved;
}

// The executable argv[0] names, absolute (the child changes into `cwd` before the exec,
// where "./fake" is not found); empty when not found.
fs::path resolve(const std::vector<std::string>& argv) {
    fs::path exe = argv.empty() ? fs::path() : find_executable(argv[0]);
    std::error_code ec;
    if (!exe.empty()) exe = fs::absolute(exe, ec);
    return exe;
}

// Starts argv (resolved to `exe`) under its keeper (keeper_main) in `cwd`, in its own
// process group, stdout and stderr appended to `log`; a server's requests (`stdin_fd`) and
// answers (`answer_fd`) become its fds 0 and 3 (both -1: stdin from /dev/null). Registered
// with core/cleanup.h. Returns the keeper's pid with `report_fd` the read end of its report
// pipe, or -1 with r.start_error set (then nothing runs).
pid_t spawn(const std::vector<std::string>& argv, const fs::path& exe, const fs::path& cwd,
            const fs::path& log, const std::vector<std::string>& env, int stdin_fd, int answer_fd,
            int& report_fd, ProcessResult& r) {
    // Everything the child needs is ready before the fork: after it, in the child of a
    // threaded process, only system calls (async-signal-safe) are allowed.
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    // Our environment with `env`'s NAME=value entries in place of (or beside) ours.
    std::vector<char*> envp;
    for (char** e = environ; *e; ++e) {
        const std::string_view entry(*e);
        const std::string_view name = entry.substr(0, entry.find('='));
        bool replaced = false;
        for (const auto& x : env)
            replaced = replaced || (x.size() > name.size() && x[name.size()] == '=' &&
                                    std::string_view(x).substr(0, name.size()) == name);
        if (!replaced) envp.push_back(*e);
    }
    for (const auto& x : env) envp.push_back(const_cast<char*>(x.c_str()));
    envp.push_back(nullptr);
    const std::string exe_s = exe.string(), log_s = log.string(), cwd_s = cwd.string();
    const bool serve = stdin_fd >= 0;
    int pipe_fds[2];
    if (::pipe2(pipe_fds, O_CLOEXEC) != 0) {
        r.start_error = fmt::format("cannot create a pipe: {}", std::strerror(errno));
        return -1;
    }
    pipe_fds[0] = above_standard(pipe_fds[0]);
    pipe_fds[1] = above_standard(pipe_fds[1]);
    cleanup::become_subreaper();
    const pid_t parent = ::getpid();
    pid_t pid = -1;
    {
        // Registered under the lock, so no orphan scan sees it unregistered.
        auto lock = cleanup::child_lock();
        pid = ::fork();
        if (pid == 0) {
            // The keeper (keeper_main): the group leader, the renderer's parent.
            ::setpgid(0, 0);  // its own group, so a timeout kills the renderer and its children
            if (::getppid() != parent) ::_exit(127);
            if (serve) {  // (both >= 10: never 0 or 3, nor the report pipe)
                ::dup2(stdin_fd, 0);
                ::dup2(answer_fd, 3);
            }
            keeper_main(parent, pipe_fds[1], exe_s.c_str(), args.data(), envp.data(), log_s.c_str(),
                        cwd_s.c_str(), serve);
        }
        if (pid > 0) {
            ::setpgid(pid, pid);  // as the child does: whichever runs first
            cleanup::register_child_locked(pid);
        }
    }
    ::close(pipe_fds[1]);
    if (pid < 0) {
        ::close(pipe_fds[0]);
        r.start_error = fmt::format("cannot start a process: {}", std::strerror(errno));
        return -1;
    }
    // The keeper's first message: the renderer runs, or why it could not start.
    KeeperMessage m;
    const bool got = read_message(pipe_fds[0], m);
    if (!got || m.kind == KeeperMessage::kStartFailed) {
        int status = 0;
        ::waitpid(pid, &status, 0);
        cleanup::unregister_child(pid);
        ::close(pipe_fds[0]);
        r.start_error = got ? start_failure_text(m.failure, exe, cwd, log)
                            : "cannot start a process: the keeper process ended first";
        return -1;
    }
    report_fd = pipe_fds[0];
    return pid;
}

// Ends a keeper that has exited (`status`, reaped) or was killed with its group (timed
// out): what it left running goes with it (its group, and descendants that left the group
// and were reparented to us when the keeper died), and `r` gets the renderer's own status
// from the keeper's last message and the log's tail from `log_from`. Closes `report_fd`.
void finish(pid_t pid, int status, int report_fd, const fs::path& log, std::streamoff log_from,
            int tail_lines, ProcessResult& r) {
    ::kill(-pid, SIGKILL);
    cleanup::unregister_child(pid);
    cleanup::kill_orphans();
    // The keeper exits 0 after its message; one that died without it (killed) reads as
    // killed by its signal. Non-blocking: the keeper has ended, so its message is there or
    // will never be.
    KeeperMessage m;
    ::fcntl(report_fd, F_SETFL, O_NONBLOCK);
    const bool reported =
        !r.timed_out && read_message(report_fd, m) && m.kind == KeeperMessage::kExited;
    ::close(report_fd);
    if (reported) status = m.status;
    if (!r.timed_out) {
        if (WIFEXITED(status))
            r.exit_code = WEXITSTATUS(status);
        else if (WIFSIGNALED(status))
            r.signal = WTERMSIG(status);
        if (!reported && r.signal == 0) r.signal = SIGKILL;
    }
    r.log_tail = tail_of(log, tail_lines, log_from);
}

}  // namespace

ProcessResult run_process(const std::vector<std::string>& argv, const fs::path& cwd,
                          const fs::path& log, double timeout_seconds, int tail_lines,
                          const std::vector<std::string>& env) {
    ProcessResult r;
    r.timeout_seconds = timeout_seconds;
    const fs::path exe = resolve(argv);
    if (exe.empty()) {
        r.not_found = true;
        return r;
    }
    int report_fd = -1;
    const pid_t pid = spawn(argv, exe, cwd, log, env, -1, -1, report_fd, r);
    if (pid < 0) return r;
    int status = 0;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_seconds);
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
    finish(pid, status, report_fd, log, 0, tail_lines, r);
    return r;
}

std::string log_tail_since(const fs::path& log, long long from, int lines) {
    return tail_of(log, lines, std::streamoff(from));
}

// --- ServerProcess -------------------------------------------------------------------------

namespace {

std::streamoff log_size(const fs::path& p) {
    std::error_code ec;
    const auto n = fs::file_size(p, ec);
    return ec ? 0 : std::streamoff(n);
}

void close_fd(int& fd) {
    if (fd >= 0) ::close(fd);
    fd = -1;
}

}  // namespace

ServerProcess::~ServerProcess() {
    if (running()) {
        ProcessResult ignored;
        end(0, false, false, 0.0, 0, ignored);
    }
    close_fd(requests_fd_);
    close_fd(answers_fd_);
}

ProcessResult ServerProcess::start(const std::vector<std::string>& argv, const fs::path& cwd,
                                   const fs::path& log, const std::vector<std::string>& env) {
    ProcessResult r;
    if (running()) stop(0.0);
    const fs::path exe = resolve(argv);
    if (exe.empty()) {
        r.not_found = true;
        return r;
    }
    int requests[2], answers[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, requests) != 0) {
        r.start_error = fmt::format("cannot create a socket pair: {}", std::strerror(errno));
        return r;
    }
    if (::pipe2(answers, O_CLOEXEC) != 0) {
        r.start_error = fmt::format("cannot create a pipe: {}", std::strerror(errno));
        ::close(requests[0]);
        ::close(requests[1]);
        return r;
    }
    for (int* fd : {&requests[0], &requests[1], &answers[0], &answers[1]})
        *fd = above_standard(*fd);
    // Our end only: reads never block, also when a descendant keeps the write end open after
    // the server died.
    ::fcntl(answers[0], F_SETFL, O_NONBLOCK);
    start_log_size_ = log_size(log);  // before it can print anything
    int report_fd = -1;
    const pid_t pid = spawn(argv, exe, cwd, log, env, requests[1], answers[1], report_fd, r);
    ::close(requests[1]);
    ::close(answers[1]);
    if (pid < 0) {
        ::close(requests[0]);
        ::close(answers[0]);
        return r;
    }
    pid_ = pid;
    report_fd_ = report_fd;
    requests_fd_ = requests[0];
    answers_fd_ = answers[0];
    log_ = log;
    buffer_.clear();
    answered_ = false;
    return r;
}

void ServerProcess::end(int status, bool reaped, bool timed_out, double timeout_seconds,
                        std::streamoff log_from, ProcessResult& r) {
    r.timeout_seconds = timeout_seconds;
    r.timed_out = timed_out;
    const pid_t pid = pid_;
    pid_ = -1;
    close_fd(requests_fd_);
    close_fd(answers_fd_);
    if (pid <= 0) return;
    // A live one (a timeout, or an answer pipe closed by a process that did not exit) is
    // killed with its group (keeper and renderer) first.
    if (!reaped) {
        ::kill(-pid, SIGKILL);
        ::waitpid(pid, &status, 0);
    }
    const int report_fd = report_fd_;
    report_fd_ = -1;
    finish(pid, status, report_fd, log_, log_from, 15, r);
}

bool ServerProcess::request(const std::string& line, double timeout_seconds, std::string& answer,
                            ProcessResult& why) {
    why = ProcessResult{};
    why.timeout_seconds = timeout_seconds;
    if (!running()) {
        why.start_error = "the server is not running";
        return false;
    }
    const std::streamoff log_from = answered_ ? log_size(log_) : start_log_size_;
    request_log_from_ = log_from;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_seconds);
    auto take_line = [&] {
        const size_t nl = buffer_.find('\n');
        if (nl == std::string::npos) return false;
        answer = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        answered_ = true;
        return true;
    };
    // Sent whole, unless it is gone (EPIPE: its exit status says why, below).
    const std::string text = line + "\n";
    for (size_t sent = 0; sent < text.size();) {
        const ssize_t n =
            ::send(requests_fd_, text.data() + sent, text.size() - sent, MSG_NOSIGNAL);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        sent += size_t(n);
    }
    char chunk[4096];
    for (;;) {
        if (take_line()) return true;
        int status = 0;
        // The keeper exits when the renderer has ended (and what it left is killed).
        const pid_t w = ::waitpid(pid_, &status, WNOHANG);
        if (w == pid_ || w < 0) {
            // It exited: an answer it wrote before still counts.
            for (ssize_t n; (n = ::read(answers_fd_, chunk, sizeof chunk)) > 0;)
                buffer_.append(chunk, size_t(n));
            const bool answered = take_line();
            if (w < 0) why.signal = SIGKILL;  // cannot be waited for: treated as killed
            end(status, true, false, timeout_seconds, log_from, why);
            return answered;
        }
        const auto now = std::chrono::steady_clock::now();
        if (now > deadline) {
            end(0, false, true, timeout_seconds, log_from, why);
            return false;
        }
        pollfd p{answers_fd_, POLLIN, 0};
        const int ms = int(std::min<double>(
            50.0, std::chrono::duration<double, std::milli>(deadline - now).count() + 1.0));
        const int ready = ::poll(&p, 1, ms);
        if (ready < 0 && errno != EINTR) {
            const int e = errno;
            end(0, false, false, timeout_seconds, log_from, why);
            why.start_error = fmt::format("cannot wait for its answer: {}", std::strerror(e));
            return false;
        }
        if (ready <= 0) continue;
        const ssize_t n = ::read(answers_fd_, chunk, sizeof chunk);
        if (n > 0) {
            buffer_.append(chunk, size_t(n));
        } else if (n == 0) {
            // It closed its answers: it is exiting, or can answer no more. A moment to exit
            // on its own, so that its exit status is the reason given.
            pid_t gone = 0;
            for (int i = 0; i < 100 && (gone = ::waitpid(pid_, &status, WNOHANG)) == 0; ++i)
                std::this_thread::sleep_for(std::chrono::milliseconds(10));
            end(status, gone == pid_, false, timeout_seconds, log_from, why);
            return false;
        }
    }
}

ProcessResult ServerProcess::stop(double grace_seconds) {
    ProcessResult r;
    if (!running()) return r;
    close_fd(requests_fd_);  // end of input: a server loop ends and the program exits
    int status = 0;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(grace_seconds);
    while (::waitpid(pid_, &status, WNOHANG) == 0) {
        if (std::chrono::steady_clock::now() > deadline) {
            end(0, false, true, grace_seconds, 0, r);
            return r;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    end(status, true, false, grace_seconds, 0, r);
    return r;
}

}  // namespace shadeval
