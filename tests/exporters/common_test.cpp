// exporters/common/: the job folder (one rule for --keep and temporary folders, for POV-Ray
// and Blender alike) and reading render times from logs.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <string>

#include "core/exit_codes.h"
#include "exporters/common/job_dir.h"
#include "exporters/common/log_timing.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;

fs::path fresh_common_dir(const std::string& name) {
    const fs::path dir = fs::temp_directory_path() / ("shadeval-common-test-" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

void spit(const fs::path& p, const std::string& text) {
    std::ofstream(p) << text;
}

// Sets TMPDIR (and the working folder) for one test, restoring both afterwards.
class Environment {
  public:
    Environment(const std::optional<std::string>& tmpdir, const fs::path& cwd)
        : cwd_(fs::current_path()) {
        if (const char* t = std::getenv("TMPDIR")) old_ = t;
        if (tmpdir)
            ::setenv("TMPDIR", tmpdir->c_str(), 1);
        else
            ::unsetenv("TMPDIR");
        fs::current_path(cwd);
    }
    ~Environment() {
        if (old_)
            ::setenv("TMPDIR", old_->c_str(), 1);
        else
            ::unsetenv("TMPDIR");
        fs::current_path(cwd_);
    }

  private:
    std::optional<std::string> old_;
    fs::path cwd_;
};

TEST(CommonJobDir, ErrorsAreInputErrors) {
    EXPECT_EQ(kJobDirExit, kExitUsageOrInput);
}

// --keep: created if missing, absolute (the renderer runs inside it), kept afterwards.
TEST(CommonJobDir, KeepIsCreatedAbsoluteAndKept) {
    const fs::path base = fresh_common_dir("keep");
    Environment env(std::nullopt, base);
    fs::path path;
    {
        JobDir dir;
        ASSERT_EQ(dir.open("a/b", "povray"), "");
        EXPECT_TRUE(dir.kept());
        EXPECT_TRUE(dir.path().is_absolute()) << dir.path();
        EXPECT_TRUE(fs::equivalent(dir.path(), base / "a" / "b"));
        path = dir.path();
        spit(path / "pass1.png", "x");
    }
    EXPECT_TRUE(fs::exists(path / "pass1.png"));
}

// The same messages for every renderer: a --keep that is a file, lies under a file, or holds
// anything (an earlier run's images could be taken for this run's); nothing in it is touched.
TEST(CommonJobDir, KeepThatCannotServeIsRefused) {
    const fs::path base = fresh_common_dir("keep-bad");
    spit(base / "afile", "x");
    fs::create_directories(base / "full");
    spit(base / "full" / "pass1.png", "old");
    for (const std::string renderer : {"povray", "blender"}) {
        JobDir a, b, c;
        EXPECT_EQ(
            a.open(base / "afile", renderer),
            "--keep " + (base / "afile").string() + ": cannot create the folder: Not a directory");
        EXPECT_EQ(b.open(base / "afile" / "sub", renderer),
                  "--keep " + (base / "afile" / "sub").string() +
                      ": cannot create the folder: Not a directory");
        const std::string e = c.open(base / "full", renderer);
        EXPECT_EQ(e.rfind("--keep " + (base / "full").string() +
                              ": the folder is not empty (it holds pass1.png)",
                          0),
                  0u)
            << e;
        EXPECT_TRUE(a.path().empty() && b.path().empty() && c.path().empty());
    }
    std::ifstream in(base / "full" / "pass1.png");
    std::string old;
    in >> old;
    EXPECT_EQ(old, "old");
}

// Without --keep: TMPDIR/shadeval-RENDERER-PID-XXXXXX, absolute also for a relative TMPDIR
// (Blender is handed the script's path and runs inside the folder), removed afterwards.
TEST(CommonJobDir, TemporaryFolderIsAbsoluteAndRemoved) {
    const fs::path base = fresh_common_dir("temp");
    fs::create_directories(base / "reltmp");
    Environment env(std::string("reltmp"), base);
    fs::path path;
    {
        JobDir dir;
        ASSERT_EQ(dir.open("", "blender"), "");
        EXPECT_FALSE(dir.kept());
        path = dir.path();
        EXPECT_TRUE(path.is_absolute()) << path;
        EXPECT_TRUE(fs::is_directory(path));
        EXPECT_TRUE(fs::equivalent(path.parent_path(), base / "reltmp"));
        EXPECT_EQ(path.filename().string().rfind(
                      "shadeval-blender-" + std::to_string(::getpid()) + "-", 0),
                  0u)
            << path;
        spit(path / "scene.py", "x");
    }
    EXPECT_FALSE(fs::exists(path));
}

// A temporary folder that cannot be made is the same input error for every renderer.
TEST(CommonJobDir, TemporaryFolderThatCannotBeMadeIsNamed) {
    const fs::path base = fresh_common_dir("temp-bad");
    spit(base / "tmpfile", "x");
    for (const std::string renderer : {"povray", "blender"}) {
        {
            Environment env((base / "missing").string(), base);
            JobDir dir;
            EXPECT_EQ(dir.open("", renderer),
                      "cannot create a temporary folder: TMPDIR=" + (base / "missing").string() +
                          ": No such file or directory");
            EXPECT_TRUE(dir.path().empty());
        }
        {
            Environment env((base / "tmpfile").string(), base);
            JobDir dir;
            EXPECT_EQ(dir.open("", renderer),
                      "cannot create a temporary folder: TMPDIR=" + (base / "tmpfile").string() +
                          ": Not a directory");
        }
    }
}

// Before each renderer run: its earlier outputs go; one that cannot go is named.
TEST(CommonJobDir, RemoveOutputs) {
    const fs::path base = fresh_common_dir("outputs");
    JobDir dir;
    ASSERT_EQ(dir.open(base / "keep", "povray"), "");
    spit(dir.path() / "pass1.png", "old");
    spit(dir.path() / "pass1.log", "old");
    spit(dir.path() / "other.txt", "stays");
    EXPECT_EQ(dir.remove_outputs({"pass1.log", "pass1.png", "absent.png"}), "");
    EXPECT_FALSE(fs::exists(dir.path() / "pass1.png"));
    EXPECT_FALSE(fs::exists(dir.path() / "pass1.log"));
    EXPECT_TRUE(fs::exists(dir.path() / "other.txt"));
    fs::create_directories(dir.path() / "pass2.png");
    spit(dir.path() / "pass2.png" / "inside", "x");
    const std::string e = dir.remove_outputs({"pass2.png"});
    EXPECT_EQ(e.rfind((dir.path() / "pass2.png").string() + ": cannot remove the earlier file", 0),
              0u)
        << e;
}

// The last matching line of the log's end; 0 when none matches or there is no log.
TEST(CommonLogTiming, LastMatchOrZero) {
    const fs::path base = fresh_common_dir("log");
    const std::regex pov(R"(Trace Time:.*\(([0-9.]+) seconds\))");
    const std::regex blender(R"(shadeval: \S+ \S+: render ([0-9.]+) s)");
    spit(base / "pov.log",
         "Render Time:\n  Trace Time:       0 hours  0 minutes  1 seconds (1.250 seconds)\n"
         "  Trace Time:       0 hours  0 minutes  2 seconds (2.500 seconds)\nPOV-Ray finished\n");
    spit(base / "blender.log",
         "Fra:1 Mem:10M\nshadeval: far matched: render 3.125 s, total 4.000 s\n\nBlender quit\n");
    spit(base / "none.log", "nothing here\n");
    EXPECT_DOUBLE_EQ(seconds_from_log(base / "pov.log", pov), 2.5);
    EXPECT_DOUBLE_EQ(seconds_from_log(base / "blender.log", blender), 3.125);
    EXPECT_DOUBLE_EQ(seconds_from_log(base / "none.log", pov), 0.0);
    EXPECT_DOUBLE_EQ(seconds_from_log(base / "missing.log", blender), 0.0);
}

}  // namespace
}  // namespace shadeval
