// Running an external renderer: argv, a log file, a timeout, and nothing left behind.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace shadeval {

struct ProcessResult {
    bool not_found = false;        // the executable is not on PATH / not executable
    bool timed_out = false;        // killed (with its whole process group) after the timeout
    double timeout_seconds = 0.0;  // the limit it ran under (named in describe())
    int exit_code = -1;            // when it exited normally
    int signal = 0;                // when a signal ended it
    std::string log_tail;          // the last lines of its combined stdout + stderr
    // It could not be started (the program was found): why, e.g. "exec failed: bad
    // interpreter: #!/no/such/sh: No such file or directory" or "cannot open the log FILE:
    // Permission denied". Empty when it ran.
    std::string start_error;

    bool ok() const {
        return !not_found && start_error.empty() && !timed_out && signal == 0 && exit_code == 0;
    }
    // "povray exited 1: <last lines>", "blender was killed by signal 11", "povray timed out
    // after 600 s (raise it with --timeout SECONDS)", ...
    std::string describe(const std::string& name) const;
};

// Resolves `program` on PATH (unless it contains a '/'); empty when not found.
std::filesystem::path find_executable(const std::string& program);

// Why the renderer named by an option (e.g. option "--povray", program "/x" or "povray")
// cannot be run, or "" when it can: "--povray /x: is a directory", "--povray /x: permission
// denied (not executable)", "--povray /x: not found (No such file or directory)", or for a name not
// on PATH "povray not found on PATH (install the Debian package povray, or give --povray PATH)".
// "." and ".." are paths ("--povray .: is a directory"); "" is "an empty name".
std::string executable_problem(const std::string& option, const std::string& program,
                               const std::string& debian_package);

// `--keep DIR` for a render: created if missing; "" when it exists and is empty, else the
// error (a non-empty folder could hold an earlier run's images, mistaken for this run's when
// the renderer writes nothing).
std::string prepare_keep_dir(const std::filesystem::path& dir);

// The last `max_bytes` of a log, raw: what the runners search for timings, so that a log of
// gigabytes (a renderer printing garbage until the timeout) is never read whole.
std::string log_end(const std::filesystem::path& log, size_t max_bytes = 64 * 1024);

// The last `lines` lines of what a log gained after byte `from` (cleaned as ProcessResult's
// log_tail is): what a server printed during one of its requests.
std::string log_tail_since(const std::filesystem::path& log, long long from, int lines = 15);

// Runs argv[0] with argv in `cwd`, stdout and stderr appended to `log`, in its own process
// group; kills the group after `timeout_seconds`. Never throws for the child's failures.
// Nothing it starts outlives it or shadeval (core/cleanup.h): argv[0] runs under a small
// keeper process (the group leader, a child subreaper) that kills every descendant of the
// renderer, also one that called setsid, when the renderer ends and when shadeval is gone,
// even killed with SIGKILL; a timeout kills the whole group and shadeval reaps the rest.
// `env`: NAME=value entries that replace or add to shadeval's environment for the child
// (e.g. its TMPDIR inside a folder shadeval removes).
ProcessResult run_process(const std::vector<std::string>& argv, const std::filesystem::path& cwd,
                          const std::filesystem::path& log, double timeout_seconds,
                          int tail_lines = 15, const std::vector<std::string>& env = {});

// A long-running child that serves requests: one line on its stdin per request, one line
// back on its file descriptor 3 per answer (Blender rendering job after job in one process,
// exporters/blender/blender_server.h). The same rules as run_process: it runs under a keeper
// in its own process group, registered with core/cleanup.h (a signal to shadeval kills it),
// nothing it starts outlives shadeval, and when it ends, by stop(), a crash or a timeout,
// its group and every descendant it left are killed and reaped. Not thread-safe: one request
// at a time.
class ServerProcess {
  public:
    ServerProcess() = default;
    ServerProcess(const ServerProcess&) = delete;
    ServerProcess& operator=(const ServerProcess&) = delete;
    ~ServerProcess();

    // Starts argv[0] with argv in `cwd`, stdout and stderr appended to `log`. On failure the
    // result has not_found or start_error set (ok() is false) and nothing runs.
    ProcessResult start(const std::vector<std::string>& argv, const std::filesystem::path& cwd,
                        const std::filesystem::path& log, const std::vector<std::string>& env = {});
    bool running() const { return pid_ > 0; }
    // Where the log stood when the last request began (the start of what it printed for it).
    long long request_log_from() const { return request_log_from_; }

    // Sends `line` (without its '\n') and waits up to `timeout_seconds` for one answer line.
    // True with `answer` set (without its '\n'); false when the process exited, was killed
    // by a signal, closed its answer pipe or timed out: it has then been ended (running() is
    // false) and `why` says how, with the log's last lines since this request was sent (for
    // the first request after start(): since the start, its start-up being part of it).
    bool request(const std::string& line, double timeout_seconds, std::string& answer,
                 ProcessResult& why);

    // Closes its stdin (the end of the requests), waits up to `grace_seconds` for it to
    // exit, then kills it; how it ended. Does nothing (and returns a default result) when it
    // is not running.
    ProcessResult stop(double grace_seconds = 10.0);

  private:
    // Ends it (killing it first unless `reaped`) and its group; `r` says how it ended.
    void end(int status, bool reaped, bool timed_out, double timeout_seconds,
             std::streamoff log_from, ProcessResult& r);
    pid_t pid_ = -1;        // its keeper (core/process.cpp), the group leader
    int report_fd_ = -1;    // the keeper's report pipe: the renderer's exit status
    int requests_fd_ = -1;  // our end of its stdin (a socket: writes never raise SIGPIPE)
    int answers_fd_ = -1;   // the read end of its fd 3
    std::filesystem::path log_;
    std::string buffer_;  // answer bytes read past the last line
    long long start_log_size_ = 0, request_log_from_ = 0;
    bool answered_ = false;  // since start()
};

}  // namespace shadeval
