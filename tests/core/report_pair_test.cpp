// write_report_pair (core/image_io.h): a SIGKILL between any two of its renames never leaves
// a page that shows data beside a data file of another run. The renames are interposed here
// (this test binary's rename and renameat2 take the place of libc's for the code it links):
// armed, the k-th call kills the process before it runs, so every point of the commit is
// cut once, in a forked child, and the folder it leaves is inspected.
#include <fcntl.h>
#include <signal.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "core/image_io.h"
#include "tests/test_util.h"

namespace {

std::atomic<int> g_kill_at{0};  // 0: pass every call through
std::atomic<int> g_calls{0};

void maybe_die() {
    if (g_kill_at > 0 && ++g_calls == g_kill_at) ::kill(::getpid(), SIGKILL);
}

}  // namespace

extern "C" int rename(const char* from, const char* to) {
    maybe_die();
    return int(::syscall(SYS_rename, from, to));
}

extern "C" int renameat2(int from_dir, const char* from, int to_dir, const char* to,
                         unsigned int flags) {
    maybe_die();
    return int(::syscall(SYS_renameat2, from_dir, from, to_dir, to, flags));
}

namespace shadeval {
namespace {

namespace fs = std::filesystem;
using test::read_text;

// The generation a file says it is of: "gen-N" in it, or "" (the placeholder page).
std::string generation(const std::string& text) {
    const auto at = text.find("gen-");
    return at == std::string::npos ? "" : text.substr(at, text.find('"', at) - at);
}

TEST(CoreReportPair, NoInterruptionShowsAPageBesideAnotherRunsData) {
    char tmpl[] = "/tmp/shadeval-pair-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const fs::path dir = tmpl;
    const fs::path data = dir / "report.json", page = dir / "index.html";
    auto pair = [&](const std::string& gen) {
        return write_report_pair(data, "{\"generation\": \"" + gen + "\"}\n", page,
                                 "<meta name=shadeval-generation content=\"" + gen + "\">");
    };
    ASSERT_EQ(pair("gen-1"), "");
    int placeholders = 0, completed = 0;
    for (int kill_at = 1; kill_at <= 8; ++kill_at) {
        const pid_t child = ::fork();
        ASSERT_GE(child, 0);
        if (child == 0) {
            g_calls = 0;
            g_kill_at = kill_at;
            ::_exit(pair("gen-2").empty() ? 0 : 1);
        }
        int status = 0;
        ASSERT_EQ(::waitpid(child, &status, 0), child);
        const std::string d = generation(read_text(data)), p = read_text(page);
        ASSERT_TRUE(d == "gen-1" || d == "gen-2") << kill_at << ": " << read_text(data);
        if (generation(p).empty()) {
            // The placeholder: it shows no data, and says so.
            EXPECT_NE(p.find("being written"), std::string::npos) << kill_at << ": " << p;
            ++placeholders;
        } else {
            EXPECT_EQ(generation(p), d) << "killed at rename " << kill_at << ": the page is of "
                                        << generation(p) << ", report.json of " << d;
        }
        if (WIFEXITED(status)) {
            EXPECT_EQ(WEXITSTATUS(status), 0);
            EXPECT_EQ(d, "gen-2");
            EXPECT_EQ(generation(p), "gen-2");
            ++completed;
        }
        ASSERT_EQ(pair("gen-1"), "");  // the old pair again for the next cut
    }
    EXPECT_GE(placeholders, 2) << "a cut after the placeholder and after the data file";
    EXPECT_GE(completed, 1) << "the commit has fewer renames than the cuts tried";
    std::error_code ec;
    fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace shadeval
