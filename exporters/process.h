// Running an external renderer: argv, a log file, a timeout, and nothing left behind.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace shadeval {

struct ProcessResult {
    bool not_found = false;  // the executable is not on PATH / not executable
    bool timed_out = false;  // killed (with its whole process group) after the timeout
    int exit_code = -1;      // when it exited normally
    int signal = 0;          // when a signal ended it
    std::string log_tail;    // the last lines of its combined stdout + stderr

    bool ok() const { return !not_found && !timed_out && signal == 0 && exit_code == 0; }
    // "povray exited 1: <last lines>", "blender was killed by signal 11", ...
    std::string describe(const std::string& name) const;
};

// Resolves `program` on PATH (unless it contains a '/'); empty when not found.
std::filesystem::path find_executable(const std::string& program);

// The last `max_bytes` of a log, raw: what the runners search for timings, so that a log of
// gigabytes (a renderer printing garbage until the timeout) is never read whole.
std::string log_end(const std::filesystem::path& log, size_t max_bytes = 64 * 1024);

// Runs argv[0] with argv in `cwd`, stdout and stderr appended to `log`, in its own process
// group; kills the group after `timeout_seconds`. Never throws for the child's failures.
ProcessResult run_process(const std::vector<std::string>& argv, const std::filesystem::path& cwd,
                          const std::filesystem::path& log, double timeout_seconds,
                          int tail_lines = 15);

}  // namespace shadeval
