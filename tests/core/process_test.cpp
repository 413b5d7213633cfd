// The external-renderer process runner: exit codes, signals, timeouts, missing programs.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/process.h"
#include "tests/test_util.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;

// A sleep duration no other process uses: the marker of this test's survivors.
std::string unique_sleep() {
    static int n = 0;
    return "1000." + std::to_string(::getpid()) + std::to_string(100 + n++);
}

class ProcessTest : public ::testing::Test {
  protected:
    void SetUp() override {
        char tmpl[] = "/tmp/shadeval-process-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path script(const std::string& body) {
        // (built with append: GCC 12 warns falsely on "s" + std::to_string(...))
        std::string name = "s";
        name += std::to_string(n_++);
        name += ".sh";
        const fs::path p = dir_ / name;
        std::ofstream(p) << "#!/bin/sh\n" << body << "\n";
        ::chmod(p.c_str(), 0755);
        return p;
    }
    fs::path dir_;
    int n_ = 0;
};

TEST_F(ProcessTest, MissingProgramIsNotFound) {
    const ProcessResult r = run_process({"shadeval-no-such-program"}, dir_, dir_ / "log", 5);
    EXPECT_TRUE(r.not_found);
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.describe("povray"), "povray not found");
    EXPECT_TRUE(find_executable("sh").is_absolute());
    EXPECT_TRUE(find_executable("/nonexistent/povray").empty());
}

TEST_F(ProcessTest, ExitCodeAndLogTail) {
    const ProcessResult r =
        run_process({script("echo line1; echo line2 >&2; exit 4").string()}, dir_, dir_ / "log", 5);
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.exit_code, 4);
    EXPECT_EQ(r.log_tail, "line1\nline2");
    EXPECT_EQ(r.describe("blender"), "blender exited 4:\nline1\nline2");
}

TEST_F(ProcessTest, SuccessRunsInTheGivenFolder) {
    const ProcessResult r = run_process({script("pwd").string()}, dir_, dir_ / "log", 5);
    EXPECT_TRUE(r.ok());
    EXPECT_EQ(fs::path(r.log_tail), fs::canonical(dir_));
}

TEST_F(ProcessTest, SignalIsReported) {
    const ProcessResult r = run_process({script("kill -SEGV $$").string()}, dir_, dir_ / "log", 5);
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.signal, 11);
    EXPECT_NE(r.describe("povray").find("signal 11"), std::string::npos);
}

TEST_F(ProcessTest, TimeoutKillsTheWholeGroup) {
    // The child starts a grandchild that would create a marker after 3 s; both must die.
    const fs::path marker = dir_ / "marker";
    const auto start = std::chrono::steady_clock::now();
    const ProcessResult r =
        run_process({script("(sleep 3; touch " + marker.string() + ") & sleep 30").string()}, dir_,
                    dir_ / "log", 0.5);
    const double took =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_TRUE(r.timed_out);
    EXPECT_FALSE(r.ok());
    // The message states the limit and the option that raises it.
    EXPECT_EQ(r.describe("povray").substr(0, 62),
              "povray timed out after 0.5 s (raise it with --timeout SECONDS)");
    EXPECT_LT(took, 10.0);  // not a timing test: only that it did not wait for sleep 30
    ::sleep(4);
    EXPECT_FALSE(fs::exists(marker)) << "a grandchild survived the timeout";
}

// A grandchild that leaves the process group (setsid) escapes a group kill: it is reparented
// to us (child subreaper) and killed when the renderer ends, normally or by the timeout.
TEST_F(ProcessTest, SetsidGrandchildIsKilledWhenTheChildEnds) {
    const std::string quick = unique_sleep(), slow = unique_sleep();
    ProcessResult r =
        run_process({script("setsid sleep " + quick + " & sleep 0.2; echo done").string()}, dir_,
                    dir_ / "log", 5);
    EXPECT_TRUE(r.ok()) << r.describe("sh");
    EXPECT_EQ(test::live_processes_with(quick), std::vector<std::string>{})
        << "after a normal exit";
    r = run_process({script("setsid sleep " + slow + " & sleep 30").string()}, dir_, dir_ / "log2",
                    0.5);
    EXPECT_TRUE(r.timed_out);
    EXPECT_EQ(test::live_processes_with(slow), std::vector<std::string>{}) << "after the timeout";
    // A double fork in a new session (a daemon): reparented once its parent is gone.
    const std::string daemon = unique_sleep();
    r = run_process({script("setsid sh -c 'sleep " + daemon + " & exit 0' & sleep 0.3").string()},
                    dir_, dir_ / "log3", 5);
    EXPECT_TRUE(r.ok()) << r.describe("sh");
    EXPECT_EQ(test::live_processes_with(daemon), std::vector<std::string>{})
        << "a daemonised grandchild";
}

// A script whose interpreter does not exist is "bad interpreter", naming the #! line; a file
// that is neither a program nor a script says so.
TEST_F(ProcessTest, ExecFailuresSayWhy) {
    const fs::path bad = dir_ / "bad";
    std::ofstream(bad) << "#!/nonexistent/shell\necho hi\n";
    ::chmod(bad.c_str(), 0755);
    ProcessResult r = run_process({bad.string()}, dir_, dir_ / "log", 5);
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.start_error,
              "exec failed: bad interpreter: #!/nonexistent/shell: No such file or directory");
    EXPECT_EQ(r.describe("povray"), "povray: " + r.start_error);
    const fs::path junk = dir_ / "junk";
    std::ofstream(junk) << "\x01\x02 not a program\n";
    ::chmod(junk.c_str(), 0755);
    r = run_process({junk.string()}, dir_, dir_ / "log", 5);
    EXPECT_NE(r.start_error.find("exec failed: not a program or script with a #! line"),
              std::string::npos)
        << r.start_error;
    // A log that cannot be opened: the path and the reason.
    r = run_process({script("echo hi").string()}, dir_, dir_ / "no" / "such" / "log", 5);
    EXPECT_NE(r.start_error.find("cannot open the log " + (dir_ / "no/such/log").string() +
                                 ": No such file or directory"),
              std::string::npos)
        << r.start_error;
}

TEST_F(ProcessTest, ExecutableProblemsNameThePathAndTheReason) {
    const fs::path plain = dir_ / "plain";
    std::ofstream(plain) << "#!/bin/sh\n";
    ::chmod(plain.c_str(), 0644);
    EXPECT_EQ(executable_problem("--povray", dir_.string(), "povray"),
              "--povray " + dir_.string() + ": is a directory");
    EXPECT_EQ(executable_problem("--povray", plain.string(), "povray"),
              "--povray " + plain.string() + ": permission denied (not executable)");
    EXPECT_EQ(executable_problem("--blender", "/nonexistent/blender", "blender"),
              "--blender /nonexistent/blender: not found (No such file or directory)");
    EXPECT_EQ(executable_problem("--povray", "shadeval-no-such-program", "povray"),
              "shadeval-no-such-program not found on PATH (install the Debian package povray, "
              "or give --povray PATH)");
    EXPECT_EQ(executable_problem("--povray", "sh", "povray"), "");
    // No '/', yet folders: before, "." not found on PATH (with the package hint).
    EXPECT_EQ(executable_problem("--povray", ".", "povray"), "--povray .: is a directory");
    EXPECT_EQ(executable_problem("--blender", "..", "blender"), "--blender ..: is a directory");
    EXPECT_EQ(executable_problem("--povray", "", "povray"),
              "--povray '': an empty name; expected a program on PATH or a path");
}

// The last 64 KiB of a log with no newline (one long line, or '\r' progress) still show
// their end: the last 2 KiB of the partial line.
TEST_F(ProcessTest, LogTailWithoutNewlineShowsTheLastBytes) {
    ProcessResult r = run_process(
        {script("head -c 200000 /dev/zero | tr '\\0' 'x'; printf 'FATAL-END'; exit 2").string()},
        dir_, dir_ / "log", 5);
    EXPECT_EQ(r.exit_code, 2);
    ASSERT_GE(r.log_tail.size(), 9u);
    EXPECT_EQ(r.log_tail.substr(r.log_tail.size() - 9), "FATAL-END") << r.log_tail.size();
    EXPECT_EQ(r.log_tail.size(), 2048u);
    r = run_process({script("i=0; while [ $i -lt 9000 ]; do printf 'progress %d\\r' $i; "
                            "i=$((i+1)); done; printf 'out of memory'; exit 3")
                         .string()},
                    dir_, dir_ / "log2", 20);
    EXPECT_EQ(r.exit_code, 3);
    EXPECT_NE(r.log_tail.find("progress 8999\nout of memory"), std::string::npos) << r.log_tail;
    // Lines that end are still cut at 300 characters.
    r = run_process({script("head -c 1000 /dev/zero | tr '\\0' 'y'; echo; echo last").string()},
                    dir_, dir_ / "log3", 5);
    EXPECT_EQ(r.log_tail, std::string(300, 'y') + "\nlast");
}

}  // namespace
}  // namespace shadeval
