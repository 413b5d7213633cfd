// Running an external renderer: argv, a log file, a timeout, and nothing left behind.
#pragma once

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
std::string executable_problem(const std::string& option, const std::string& program,
                               const std::string& debian_package);

// `--keep DIR` for a render: created if missing; "" when it exists and is empty, else the
// error (a non-empty folder could hold an earlier run's images, mistaken for this run's when
// the renderer writes nothing).
std::string prepare_keep_dir(const std::filesystem::path& dir);

// The last `max_bytes` of a log, raw: what the runners search for timings, so that a log of
// gigabytes (a renderer printing garbage until the timeout) is never read whole.
std::string log_end(const std::filesystem::path& log, size_t max_bytes = 64 * 1024);

// Runs argv[0] with argv in `cwd`, stdout and stderr appended to `log`, in its own process
// group; kills the group after `timeout_seconds`. Never throws for the child's failures.
// Nothing it starts outlives it or shadeval (core/cleanup.h): argv[0] runs under a small
// keeper process (the group leader, a child subreaper) that kills every descendant of the
// renderer, also one that called setsid, when the renderer ends and when shadeval is gone,
// even killed with SIGKILL; a timeout kills the whole group and shadeval reaps the rest.
ProcessResult run_process(const std::vector<std::string>& argv, const std::filesystem::path& cwd,
                          const std::filesystem::path& log, double timeout_seconds,
                          int tail_lines = 15);

}  // namespace shadeval
