// The external-renderer process runner: exit codes, signals, timeouts, missing programs.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "exporters/process.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;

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
    EXPECT_LT(took, 10.0);  // not a timing test: only that it did not wait for sleep 30
    ::sleep(4);
    EXPECT_FALSE(fs::exists(marker)) << "a grandchild survived the timeout";
}

}  // namespace
}  // namespace shadeval
