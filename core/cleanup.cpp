#include "core/cleanup.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <map>
#include <set>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

namespace shadeval::cleanup {

namespace fs = std::filesystem;

namespace {

// Never destroyed: the signal thread may use them while the process exits.
struct Registry {
    std::mutex children_mutex;
    std::vector<pid_t> children;
    std::mutex temps_mutex;
    std::set<std::string> temps;
    std::mutex commit_mutex;
};

Registry& reg() {
    static Registry* r = new Registry;
    return *r;
}

struct ProcInfo {
    pid_t ppid = 0;
    pid_t pgrp = 0;
    char state = '?';
};

// The whole of a small /proc file, or "" when it cannot be read (the process is gone).
std::string read_proc_file(const fs::path& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return {};
    std::string text;
    char buf[1024];
    for (;;) {
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) text.clear();
        if (n <= 0) break;
        text.append(buf, size_t(n));
    }
    ::close(fd);
    return text;
}

// Every process on the machine that we can see: pid -> (ppid, pgrp, state), from /proc.
std::map<pid_t, ProcInfo> scan_processes() {
    std::map<pid_t, ProcInfo> out;
    std::error_code ec;
    for (auto it = fs::directory_iterator("/proc", ec); !ec && it != fs::directory_iterator();
         it.increment(ec)) {
        const std::string name = it->path().filename().string();
        if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
        // A process may exit while its stat is read (the read then fails with ESRCH, which
        // an istream would throw as an exception): read it with read(2), and skip it.
        const std::string stat = read_proc_file(it->path() / "stat");
        // "pid (comm) S ppid pgrp ...": comm may hold spaces and parentheses.
        const size_t close = stat.rfind(')');
        if (close == std::string::npos) continue;
        ProcInfo p;
        long ppid = 0, pgrp = 0;
        if (std::sscanf(stat.c_str() + close + 1, " %c %ld %ld", &p.state, &ppid, &pgrp) != 3)
            continue;
        p.ppid = pid_t(ppid);
        p.pgrp = pid_t(pgrp);
        out[pid_t(std::atol(name.c_str()))] = p;
    }
    return out;
}

// Our descendants, each with the direct child of ours its ancestry goes through. With
// `all`, every descendant; else only those under a direct child that is no running
// renderer and not in our own process group (what a renderer left behind, reparented to us).
std::vector<std::pair<pid_t, ProcInfo>> stray_descendants(const std::vector<pid_t>& running,
                                                          bool all) {
    const pid_t self = ::getpid(), own_group = ::getpgrp();
    const std::map<pid_t, ProcInfo> procs = scan_processes();
    std::vector<std::pair<pid_t, ProcInfo>> out;
    for (const auto& [pid, info] : procs) {
        pid_t root = pid, up = info.ppid;
        int depth = 0;
        while (up != self && up > 1 && depth++ < 4096) {
            const auto it = procs.find(up);
            if (it == procs.end()) break;
            root = up;
            up = it->second.ppid;
        }
        if (up != self) continue;
        if (!all) {
            if (std::find(running.begin(), running.end(), root) != running.end()) continue;
            const auto r = procs.find(root);
            if (r != procs.end() && r->second.pgrp == own_group) continue;
        }
        out.emplace_back(pid, info);
    }
    return out;
}

// Kills and reaps the descendants chosen by stray_descendants until none is left or the
// time is up. The caller holds children_mutex (no child is forked meanwhile).
void kill_descendants(const std::vector<pid_t>& running, bool all, double max_seconds) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(max_seconds);
    for (;;) {
        const auto found = stray_descendants(running, all);
        if (found.empty()) return;
        for (const auto& [pid, info] : found) {
            if (info.state != 'Z') ::kill(pid, SIGKILL);
            if (info.ppid == ::getpid()) ::waitpid(pid, nullptr, WNOHANG);
        }
        if (std::chrono::steady_clock::now() > deadline) return;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
}

void say(const char* text) {
    const ssize_t n = ::write(2, text, std::strlen(text));
    (void)n;
}

[[noreturn]] void on_signal(int sig) {
    Registry& r = reg();
    std::unique_lock<std::mutex> children(r.children_mutex);  // no fork from here on
    for (pid_t c : r.children) {
        ::kill(-c, SIGKILL);
        ::kill(c, SIGKILL);
    }
    kill_descendants({}, true, 2.0);
    std::unique_lock<std::mutex> commit(r.commit_mutex);  // lets a commit finish
    std::unique_lock<std::mutex> temps(r.temps_mutex);
    for (const std::string& t : r.temps) {
        std::error_code ec;
        fs::remove_all(t, ec);
    }
    const std::string msg =
        fmt::format("shadeval: stopped by {}; renderers killed, temporary files removed\n",
                    sig == SIGINT    ? "SIGINT"
                    : sig == SIGTERM ? "SIGTERM"
                    : sig == SIGHUP  ? "SIGHUP"
                                     : "a signal");
    say(msg.c_str());
    ::_exit(128 + sig);
}

}  // namespace

void become_subreaper() {
    static const bool done = [] {
        ::prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0);
        return true;
    }();
    (void)done;
}

void install() {
    std::signal(SIGXFSZ, SIG_IGN);
    become_subreaper();
    sigset_t set;
    sigemptyset(&set);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
        struct sigaction old {};
        if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler != SIG_IGN) sigaddset(&set, sig);
    }
    ::pthread_sigmask(SIG_BLOCK, &set, nullptr);
    std::thread([set] {
        int sig = 0;
        while (::sigwait(&set, &sig) != 0) {
        }
        on_signal(sig);
    }).detach();
}

std::unique_lock<std::mutex> child_lock() {
    return std::unique_lock<std::mutex>(reg().children_mutex);
}

void register_child_locked(pid_t pid) {
    reg().children.push_back(pid);
}

void unregister_child(pid_t pid) {
    Registry& r = reg();
    std::lock_guard<std::mutex> lock(r.children_mutex);
    r.children.erase(std::remove(r.children.begin(), r.children.end(), pid), r.children.end());
}

void kill_orphans(double max_seconds) {
    Registry& r = reg();
    std::lock_guard<std::mutex> lock(r.children_mutex);
    kill_descendants(r.children, false, max_seconds);
}

bool pid_is_gone(long pid) {
    if (pid <= 0 || pid == long(::getpid())) return false;
    return ::kill(pid_t(pid), 0) != 0 && errno == ESRCH;
}

void add_temp(const fs::path& path) {
    Registry& r = reg();
    std::lock_guard<std::mutex> lock(r.temps_mutex);
    r.temps.insert(path.string());
}

void remove_temp(const fs::path& path) {
    Registry& r = reg();
    std::lock_guard<std::mutex> lock(r.temps_mutex);
    r.temps.erase(path.string());
}

std::unique_lock<std::mutex> commit_lock() {
    return std::unique_lock<std::mutex>(reg().commit_mutex);
}

fs::path temp_root(std::string& error) {
    error.clear();
    // TMPDIR set to "" means unset, as for mktemp(1) (std::filesystem would take "" as is).
    const char* env = std::getenv("TMPDIR");
    const fs::path tmp = env && *env ? fs::path(env) : fs::path("/tmp");
    const std::string named = env && *env ? fmt::format("TMPDIR={}", env) : tmp.string();
    struct stat st {};
    if (::stat(tmp.c_str(), &st) != 0)
        error =
            fmt::format("cannot create a temporary folder: {}: {}", named, std::strerror(errno));
    else if (!S_ISDIR(st.st_mode))
        error =
            fmt::format("cannot create a temporary folder: {}: {}", named, std::strerror(ENOTDIR));
    else if (::access(tmp.c_str(), W_OK | X_OK) != 0)
        error =
            fmt::format("cannot create a temporary folder: {}: {}", named, std::strerror(errno));
    return error.empty() ? tmp : fs::path();
}

fs::path make_temp_dir(const std::string& prefix, std::string& error) {
    const fs::path tmp = temp_root(error);
    if (tmp.empty()) return {};
    std::error_code ec;
    // Folders of runs that were killed (SIGKILL) before they could remove them.
    const std::string start = prefix + "-";
    for (auto it = fs::directory_iterator(tmp, ec); !ec && it != fs::directory_iterator();
         it.increment(ec)) {
        const std::string name = it->path().filename().string();
        if (name.rfind(start, 0) != 0) continue;
        const size_t dash = name.find('-', start.size());
        const std::string digits = name.substr(start.size(), dash - start.size());
        if (dash == std::string::npos || digits.empty() ||
            digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 9)
            continue;
        if (!pid_is_gone(std::atol(digits.c_str()))) continue;
        struct stat st {};
        if (::lstat(it->path().c_str(), &st) != 0 || !S_ISDIR(st.st_mode) ||
            st.st_uid != ::getuid())
            continue;
        std::error_code rm;
        fs::remove_all(it->path(), rm);
    }
    std::string pattern = (tmp / fmt::format("{}{}-XXXXXX", start, ::getpid())).string();
    if (::mkdtemp(pattern.data()) == nullptr) {
        error = fmt::format("{}: cannot create a temporary folder: {}", tmp.string(),
                            std::strerror(errno));
        return {};
    }
    add_temp(pattern);
    return pattern;
}

}  // namespace shadeval::cleanup
