// Hardening, end to end with the real binary: external renderers that fail in every way we
// could think of (stand-in povray/blender scripts), hostile strings in scenes rendered for
// real by POV-Ray and Blender, input paths that try to leave the scene folder, the limits of
// docs/limits.md, and outputs that an interrupted or corrupted run must not leave trusted.
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "scene/obj.h"
#include "scene/scene.h"

#include "tests/test_util.h"

namespace shadeval {
namespace {

using shadeval::test::read_text;
using shadeval::test::shell_quote;

namespace fs = std::filesystem;
using json = nlohmann::json;

void spit(const fs::path& p, const std::string& text) {
    if (p.has_parent_path()) fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
}

bool contains(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
}

// Every path under `dir`, relative, sorted ({} when `dir` does not exist).
std::set<std::string> listing(const fs::path& dir) {
    std::set<std::string> out;
    std::error_code ec;
    if (!fs::exists(dir, ec)) return out;
    for (auto it = fs::recursive_directory_iterator(dir, ec); it != fs::end(it); it.increment(ec))
        out.insert(fs::relative(it->path(), dir).string());
    return out;
}

// `ulimit -v 2000000` (KiB) as /bin/sh has it: about 2 GB of address space.
constexpr rlim_t kAddressCap = rlim_t{2000000} * 1024;

// A lit sphere, 16 x 12: every run with it is quick.
json small_scene(const std::string& name) {
    json j = json::parse(R"({"format": "shadeval-scene/1", "name": "x",
      "description": "fault test",
      "image": {"width": 16, "height": 12},
      "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0], "fov_y": 40},
      "lights": [{"type": "directional", "direction": [-1, -1, -1]}],
      "materials": {"m": {"color": [0.8, 0.5, 0.3], "ka": 0.1, "ks": 0.3}},
      "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}]})");
    j["name"] = name;
    return j;
}

// Writes a float RGB image (PNG: 16-bit; EXR: float) whose pixel p holds value(p, channel).
template <typename F>
void write_image(const fs::path& path, int w, int h, F value) {
    const bool png = path.extension() == ".png";
    OIIO::ImageSpec spec(w, h, 3, png ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::FLOAT);
    std::vector<float> px(size_t(w) * size_t(h) * 3);
    for (size_t i = 0; i < px.size(); ++i) px[i] = value(i / 3, i % 3);
    auto out = OIIO::ImageOutput::create(path.string());
    ASSERT_TRUE(out && out->open(path.string(), spec) &&
                out->write_image(OIIO::TypeDesc::FLOAT, px.data()) && out->close())
        << path;
}

float noise(size_t p, size_t c) {
    uint32_t x = uint32_t(p * 3 + c) * 2654435761u;
    x ^= x >> 13;
    return float(x % 1000u) / 1000.0f;
}

class FaultTest : public ::testing::Test {
  protected:
    void SetUp() override {
        char tmpl[] = "/tmp/shadeval-fault-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        work_ = tmpl;
        fs::create_directories(work_ / "tmp");
        fs::create_directories(work_ / "out");
        fs::create_directories(work_ / "fakes");
        // Unique per test process and test: the stand-ins' sleeps carry it in their command
        // line, so that a survivor can be found without confusing it with anyone else's.
        static int counter = 0;
        sleep_ = fmt::format("1000.{}{:03d}", ::getpid(), counter++);
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(work_, ec);
    }

    // Runs shadeval in work_ with TMPDIR=work_/tmp; `opt` adds limits and variables.
    using Run = test::RunResult;
    Run shadeval(const std::vector<std::string>& args, test::RunOptions opt = {}) const {
        return test::run_shadeval(args, in_work(std::move(opt)));
    }
    test::RunOptions in_work(test::RunOptions opt) const {
        opt.cwd = work_;
        opt.env.emplace_back("TMPDIR", (work_ / "tmp").string());
        return opt;
    }
    fs::path scene_file(const std::string& rel, const json& j) const {
        spit(work_ / rel, j.dump(2));
        return work_ / rel;
    }

    // A stand-in for `renderer` ("povray" or "blender") failing in `mode`. It finds its
    // output like the real ones: POV-Ray's +O<file> (in its working folder), Blender's
    // script argument --output <file>.
    fs::path fake(const std::string& renderer, const std::string& mode) {
        const fs::path fix = work_ / "fakes";
        const std::string ext = renderer == "povray" ? "png" : "exr";
        // What the real renderer would be asked for at 16 x 12 and k = 1, whole and cut short.
        if (!fs::exists(fix / ("good." + ext))) {
            write_image(fix / ("good." + ext), 16, 12, noise);
            write_image(fix / ("small." + ext), 8, 8, noise);
            const std::string good = read_text(fix / ("good." + ext));
            spit(fix / ("trunc." + ext), good.substr(0, good.size() / 2));
            const float nan = std::numeric_limits<float>::quiet_NaN();
            const float inf = std::numeric_limits<float>::infinity();
            write_image(fix / "nan.exr", 16, 12,
                        [&](size_t p, size_t c) { return p == 37 ? nan : noise(p, c); });
            write_image(fix / "inf.exr", 16, 12,
                        [&](size_t p, size_t c) { return p == 5 && c == 1 ? inf : noise(p, c); });
        }
        std::string body;
        if (mode == "exit1")
            body = "echo 'FAKE-ERROR: the scene exploded' >&2\nexit 1";
        else if (mode == "segv")
            body = "sleep " + sleep_ + " &\necho 'FAKE-LOG: about to crash'\nkill -SEGV $$";
        else if (mode == "hang")
            body = "sleep " + sleep_ + " &\necho 'FAKE-LOG: hanging'\nsleep " + sleep_;
        else if (mode == "forkhang")  // grandchildren in its group and out of it (setsid)
            body = "sleep " + sleep_ + " &\nsetsid sleep " + sleep_ + " &\nsetsid sh -c 'sleep " +
                   sleep_ + " & sleep " + sleep_ + "' &\necho 'FAKE-LOG: hanging'\nsleep " + sleep_;
        else if (mode == "exechang")  // the renderer process itself hangs (no grandchild)
            body = "exec sleep " + sleep_;
        else if (mode == "tmphang")  // as Blender: a session folder in TMPDIR, then a hang
            body = "mkdir -p \"${TMPDIR:-/tmp}/blender_stand_in_$$\"\nexec sleep " + sleep_;
        else if (mode == "good")
            body = "cp " + shell_quote((fix / ("good." + ext)).string()) + " \"$out\"";
        else if (mode == "nofile")
            body = "echo 'FAKE-LOG: all done'\nexit 0";
        else if (mode == "truncated")
            body = "cp " + shell_quote((fix / ("trunc." + ext)).string()) + " \"$out\"\nexit 0";
        else if (mode == "wrongsize")
            body = "cp " + shell_quote((fix / ("small." + ext)).string()) + " \"$out\"\nexit 0";
        else if (mode == "garbage")
            body =
                "head -c 65536 /dev/urandom\nhead -c 3000000 /dev/zero | tr '\\0' 'x'\n"
                "printf '\\033[31m\\001\\002\\377\\n'\necho\necho 'FAKE-LOG: garbage done'\nexit 0";
        else if (mode == "notimage")
            body = "head -c 5000 /dev/urandom > \"$out\"\nexit 0";
        else if (mode == "nan" || mode == "inf")
            body = "cp " + shell_quote((fix / (mode + ".exr")).string()) + " \"$out\"\nexit 0";
        else
            ADD_FAILURE() << "unknown mode " << mode;
        const fs::path p = fix / (renderer + "-" + mode);
        // One-shot (render): the failure once. As validate's Blender job server (--serve FD,
        // exporters/blender/blender_server.h): the failure for each job read from stdin, and
        // an answer on fd 3 for each job the body lives through.
        spit(p,
             "#!/bin/sh\n# shadeval fault stand-in\nout=''\nprev=''\nserve=''\n"
             "for a in \"$@\"; do\n"
             "  case \"$a\" in +O*) out=\"${a#+O}\" ;; esac\n"
             "  if [ \"$prev\" = --output ]; then out=\"$a\"; fi\n"
             "  if [ \"$a\" = --serve ]; then serve=1; fi\n  prev=\"$a\"\ndone\n"
             "echo \"$$ $*\" >> " +
                 shell_quote(p.string() + ".starts") + "\necho \"FAKE-LOG-" + mode +
                 ": starting\"\njob() {\n" + body +
                 "\n}\nif [ -z \"$serve\" ]; then job; exit $?; fi\n"
                 "while IFS= read -r line; do\n"
                 "  id=$(printf '%s\\n' \"$line\" | sed -n 's/.*\"id\":\\([0-9]*\\).*/\\1/p')\n"
                 "  out=$(printf '%s\\n' \"$line\" | "
                 "sed -n 's/.*\"--output\",\"\\([^\"]*\\)\".*/\\1/p')\n"
                 "  echo \"FAKE-LOG-" +
                 mode +
                 ": job $id\"\n  ( job ) || exit $?\n"
                 "  printf '{\"id\":%s,\"ok\":true}\\n' \"$id\" >&3\ndone\n");
        ::chmod(p.c_str(), 0755);
        return p;
    }

    // Nothing of the run may remain: no process, no temporary file or folder.
    void expect_no_leftovers(const std::string& what) {
        EXPECT_EQ(test::live_processes_with(sleep_), std::vector<std::string>{}) << what;
        EXPECT_EQ(test::live_processes_with((work_ / "fakes").string()), std::vector<std::string>{})
            << what;
        EXPECT_EQ(listing(work_ / "tmp"), std::set<std::string>{}) << what;
    }

    // Starts shadeval in work_ (TMPDIR=work_/tmp) without waiting for it.
    test::Running start_shadeval(const std::vector<std::string>& args) const {
        return test::start_shadeval(args, in_work({}));
    }
    // Waits (up to 30 s) until a stand-in's sleep is running.
    bool stand_in_running() const {
        for (int i = 0; i < 600; ++i) {
            for (const auto& e : fs::directory_iterator("/proc")) {
                std::string cmd = read_text(e.path() / "cmdline");
                for (char& c : cmd)
                    if (c == '\0') c = ' ';
                if (contains(cmd, "sleep " + sleep_)) return true;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
        }
        return false;
    }

    fs::path work_;
    std::string sleep_;
};

// ---- renderer faults: `shadeval render` -----------------------------------------------

struct FaultCase {
    std::string renderer;  // --renderer
    std::string mode;      // the stand-in's failure
    std::string expect;    // in the error message (besides the log excerpt)
    std::string log_line;  // what the stand-in printed that the excerpt must show
};

class FaultRender : public FaultTest, public ::testing::WithParamInterface<FaultCase> {};

TEST_P(FaultRender, ExitsThreeWithTheReasonAndLeavesNothing) {
    const FaultCase& c = GetParam();
    const std::string program = c.renderer == "povray" ? "povray" : "blender";
    const fs::path stand_in = fake(program, c.mode);
    scene_file("scene.json", small_scene("fault"));
    const auto start = std::chrono::steady_clock::now();
    const Run r = shadeval({"render", "scene.json", "--renderer", c.renderer, "--" + program,
                            stand_in.string(), "--timeout", c.mode == "hang" ? "1" : "30", "-o",
                            "out/o.exr", "--png", "out/o.png"});
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("[ fault    ] %-16s %-9s exit %d: %s\n", c.renderer.c_str(), c.mode.c_str(),
                r.exit_code,
                r.err.substr(0, r.err.find('\n', r.err.find("shadeval render"))).c_str());
    EXPECT_EQ(r.exit_code, 3) << r.err;
    EXPECT_TRUE(contains(r.err, "shadeval render: ")) << r.err;
    EXPECT_TRUE(contains(r.err, c.expect)) << r.err;
    EXPECT_TRUE(contains(r.err, c.log_line)) << r.err;
    EXPECT_FALSE(contains(r.out, "->")) << r.out;  // never reported as a render
    EXPECT_FALSE(fs::exists(work_ / "out" / "o.exr"));
    EXPECT_EQ(listing(work_ / "out"), std::set<std::string>{});
    if (c.mode == "hang") {
        EXPECT_LT(seconds, 10.0);
    }
    expect_no_leftovers(c.renderer + " " + c.mode);
}

std::vector<FaultCase> fault_cases() {
    std::vector<FaultCase> cases;
    for (const std::string renderer : {"povray", "blender"}) {
        const std::string name = renderer;
        cases.push_back({renderer, "exit1", name + " exited 1", "FAKE-ERROR: the scene exploded"});
        cases.push_back(
            {renderer, "segv", name + " was killed by signal 11", "FAKE-LOG: about to crash"});
        cases.push_back({renderer, "hang",
                         name + " timed out after 1 s (raise it with --timeout SECONDS)",
                         "FAKE-LOG: hanging"});
        cases.push_back({renderer, "nofile", "no image was written", "FAKE-LOG: all done"});
        cases.push_back({renderer, "truncated", "truncated or corrupt", "FAKE-LOG-truncated"});
        cases.push_back(
            {renderer, "wrongsize", "the image is 8x8, expected 16x12", "FAKE-LOG-wrongsize"});
        cases.push_back({renderer, "garbage", "no image was written", "FAKE-LOG: garbage done"});
        cases.push_back({renderer, "notimage", "not a readable image", "FAKE-LOG-notimage"});
    }
    cases.push_back({"blender", "nan", "holds nan; expected finite values", "FAKE-LOG-nan"});
    cases.push_back({"blender", "inf", "holds inf; expected finite values", "FAKE-LOG-inf"});
    cases.push_back({"blender-physical", "exit1", "blender exited 1", "FAKE-ERROR"});
    cases.push_back({"blender-physical", "hang", "blender timed out", "FAKE-LOG: hanging"});
    cases.push_back({"blender-physical", "nan", "holds nan", "FAKE-LOG-nan"});
    return cases;
}

INSTANTIATE_TEST_SUITE_P(Fault, FaultRender, ::testing::ValuesIn(fault_cases()),
                         [](const ::testing::TestParamInfo<FaultCase>& param_info) {
                             std::string s =
                                 param_info.param.renderer + "_" + param_info.param.mode;
                             for (char& ch : s)
                                 if (ch == '-') ch = '_';
                             return s;
                         });

// ---- renderer faults: `shadeval validate` -----------------------------------------------

// The stand-ins fail every scene; validate still renders and reports every scene and
// renderer, the reference rows pass, the failures are `error` with the log, and exit is 3.
TEST_F(FaultTest, ValidateReportsEveryFailureAsErrorAndGoesOn) {
    scene_file("suite/alpha.json", small_scene("alpha"));
    scene_file("suite/beta.json", small_scene("beta"));
    struct Variant {
        std::string povray_mode, blender_mode, povray_expect, blender_expect, povray_log,
            blender_log;
    };
    for (const Variant& v :
         {Variant{"exit1", "nan", "povray exited 1", "holds nan", "FAKE-ERROR", "FAKE-LOG-nan"},
          Variant{"hang", "segv", "povray timed out", "blender was killed by signal 11",
                  "FAKE-LOG: hanging", "FAKE-LOG: about to crash"}}) {
        const std::string tag = v.povray_mode + "+" + v.blender_mode;
        const Run r = shadeval({"validate", "suite", "--renderers", "reference,povray,blender",
                                "--povray", fake("povray", v.povray_mode).string(), "--blender",
                                fake("blender", v.blender_mode).string(), "--timeout", "1",
                                "--jobs", "2", "--out", "rep-" + v.povray_mode});
        EXPECT_EQ(r.exit_code, 3) << tag << "\n" << r.err;
        const fs::path rep = work_ / ("rep-" + v.povray_mode);
        const json j = json::parse(read_text(rep / "report.json"));
        ASSERT_EQ(j["scenes"].size(), 2u) << tag;
        for (const json& s : j["scenes"]) {
            const json& res = s["results"];
            ASSERT_EQ(res.size(), 3u) << tag << " " << s.dump(2);
            EXPECT_EQ(res[0]["renderer"], "reference");
            EXPECT_EQ(res[0]["status"], "pass");
            EXPECT_EQ(res[1]["renderer"], "povray");
            EXPECT_EQ(res[2]["renderer"], "blender");
            for (int i : {1, 2}) {
                EXPECT_EQ(res[i]["status"], "error") << tag << " " << res[i].dump(2);
                const std::string reason = res[i]["reason"], log = res[i]["log"];
                EXPECT_TRUE(contains(reason, i == 1 ? v.povray_expect : v.blender_expect))
                    << tag << " " << reason;
                EXPECT_TRUE(contains(log, i == 1 ? v.povray_log : v.blender_log))
                    << tag << " " << log;
            }
        }
        const std::string html = read_text(rep / "index.html");
        EXPECT_TRUE(contains(html, "alpha") && contains(html, "beta")) << tag;
        EXPECT_TRUE(contains(html, "FAKE-")) << tag << ": the log excerpt is on the page";
        // Failed renders are not cached; nothing half-written is left in the report folder.
        for (const auto& f : listing(rep)) {
            EXPECT_FALSE(contains(f, ".tmp")) << f;
            EXPECT_FALSE(contains(f, "cache/povray") || contains(f, "cache/blender")) << f;
        }
        expect_no_leftovers(tag);
    }
}

// One Blender process per validate run (exporters/blender/blender_server.h): however many
// scenes and Blender renderers, and with two scenes at once, the stand-in starts once and
// renders every job (before: one process per scene and renderer, six here).
TEST_F(FaultTest, ValidateStartsBlenderOncePerRun) {
    for (const char* name : {"alpha", "beta", "gamma"})
        scene_file(std::string("suite/") + name + ".json", small_scene(name));
    const fs::path stand_in = fake("blender", "good");
    const Run r =
        shadeval({"validate", "suite", "--renderers", "reference,blender,blender-physical",
                  "--blender", stand_in.string(), "--jobs", "2", "--out", "rep"});
    // The stand-in's image is noise: every render is compared (and fails), none is an error.
    EXPECT_EQ(r.exit_code, 1) << r.err;
    const json j = json::parse(read_text(work_ / "rep" / "report.json"));
    ASSERT_EQ(j["scenes"].size(), 3u);
    for (const json& s : j["scenes"]) {
        ASSERT_EQ(s["results"].size(), 3u) << s.dump(2);
        for (int i : {1, 2}) EXPECT_NE(s["results"][i]["status"], "error") << s.dump(2);
    }
    // Each start's arguments, one line each: `blender --version` once for the report's
    // provenance, and one job server.
    std::istringstream starts(read_text(stand_in.string() + ".starts"));
    int servers = 0, others = 0;
    for (std::string line; std::getline(starts, line);) {
        if (contains(line, " --serve 3"))
            ++servers;
        else if (!contains(line, " --version"))
            ++others;
    }
    EXPECT_EQ(servers, 1);
    EXPECT_EQ(others, 0);
    expect_no_leftovers("one blender");
}

// ---- interrupted runs: nothing outlives shadeval -----------------------------------------

struct SignalCase {
    std::string command;  // "render" or "validate"
    std::string renderer;
    int sig;
};

class FaultSignal : public FaultTest, public ::testing::WithParamInterface<SignalCase> {};

// SIGTERM or SIGINT while a renderer hangs (with a grandchild of its own): shadeval kills
// both, removes its temporary folder and exits 128 + the signal; nothing is left running.
TEST_P(FaultSignal, KillsTheRendererRemovesTempAndExits128PlusSignal) {
    const SignalCase& c = GetParam();
    const std::string program = c.renderer == "povray" ? "povray" : "blender";
    const fs::path stand_in = fake(program, "hang");
    scene_file("scene.json", small_scene("sig"));
    std::vector<std::string> args;
    if (c.command == "render")
        args = {"render",       "scene.json",      "--renderer", c.renderer,
                "--" + program, stand_in.string(), "-o",         "out/o.exr"};
    else
        args = {"validate",     "scene.json",
                "--renderers",  "reference," + c.renderer,
                "--" + program, stand_in.string(),
                "--out",        "out/rep",
                "--jobs",       "2"};
    test::Running run = start_shadeval(args);
    ASSERT_TRUE(stand_in_running()) << run.err_so_far();
    EXPECT_NE(listing(work_ / "tmp"), std::set<std::string>{}) << "the run's temp folder";
    ::kill(run.pid(), c.sig);
    const Run r = run.wait();
    const std::string& err = r.err;
    EXPECT_EQ(r.exit_code, 128 + c.sig) << err;
    EXPECT_TRUE(contains(err, c.sig == SIGINT ? "stopped by SIGINT" : "stopped by SIGTERM")) << err;
    EXPECT_FALSE(fs::exists(work_ / "out" / "o.exr"));
    expect_no_leftovers(c.command + " " + c.renderer);
}

INSTANTIATE_TEST_SUITE_P(Fault, FaultSignal,
                         ::testing::Values(SignalCase{"render", "povray", SIGTERM},
                                           SignalCase{"render", "povray", SIGINT},
                                           SignalCase{"render", "blender", SIGTERM},
                                           SignalCase{"validate", "povray", SIGINT},
                                           SignalCase{"validate", "blender-physical", SIGTERM}),
                         [](const ::testing::TestParamInfo<SignalCase>& param_info) {
                             const SignalCase& p = param_info.param;
                             std::string s = p.command + "_" + p.renderer +
                                             (p.sig == SIGINT ? "_int" : "_term");
                             for (char& ch : s)
                                 if (ch == '-') ch = '_';
                             return s;
                         });

// SIGKILL cannot be handled: the renderer dies with shadeval (PR_SET_PDEATHSIG), and the
// temporary folder it leaves is swept by the next run (its owner's pid is dead).
TEST_F(FaultTest, SigkillTakesTheRendererAlongAndTheNextRunSweepsTheFolder) {
    scene_file("scene.json", small_scene("kill"));
    for (const std::string renderer : {"povray", "blender"}) {
        test::Running run =
            start_shadeval({"render", "scene.json", "--renderer", renderer, "--" + renderer,
                            fake(renderer, "exechang").string(), "-o", "out/o.exr"});
        const pid_t pid = run.pid();
        ASSERT_TRUE(stand_in_running()) << run.err_so_far();
        ::kill(pid, SIGKILL);
        EXPECT_EQ(run.wait().exit_code, 128 + SIGKILL);
        EXPECT_EQ(test::live_processes_with(sleep_), std::vector<std::string>{}) << renderer;
        std::set<std::string> left;
        for (const auto& e : fs::directory_iterator(work_ / "tmp"))
            left.insert(e.path().filename().string());
        ASSERT_EQ(left.size(), 1u) << renderer;
        EXPECT_EQ(left.begin()->rfind(fmt::format("shadeval-{}-{}-", renderer, pid), 0), 0u)
            << *left.begin();
        // The next run (of either renderer) removes it; a live run's folder is kept.
        const Run r = shadeval({"render", "scene.json", "--renderer", renderer, "--" + renderer,
                                fake(renderer, "exit1").string(), "-o", "out/o.exr"});
        EXPECT_EQ(r.exit_code, 3) << r.err;
        expect_no_leftovers(renderer);
    }
}

// A missing TMPDIR is an input error naming it and the reason, never "internal error".
TEST_F(FaultTest, MissingTmpdirIsNamed) {
    scene_file("scene.json", small_scene("tmpdir"));
    fs::remove_all(work_ / "tmp");
    for (const std::string renderer : {"povray", "blender"}) {
        const Run r = shadeval({"render", "scene.json", "--renderer", renderer, "-o", "out/o.exr"});
        EXPECT_EQ(r.exit_code, 2) << r.err;
        EXPECT_TRUE(
            contains(r.err, "cannot create a temporary folder: TMPDIR=" + (work_ / "tmp").string()))
            << r.err;
        EXPECT_FALSE(contains(r.err, "internal error")) << r.err;
    }
}

// OUT.aux.exr belongs to the render that wrote it: a POV-Ray render into the OUT.exr of an
// earlier reference render removes the reference's aux (compare would take it for the new
// image's edge mask) and says so; the new image is written.
TEST_F(FaultTest, ExternalRenderRemovesAStaleAux) {
    scene_file("scene.json", small_scene("aux"));
    ASSERT_EQ(shadeval({"render", "scene.json", "-o", "out/o.exr"}).exit_code, 0);
    ASSERT_TRUE(fs::exists(work_ / "out" / "o.aux.exr"));
    const auto before = fs::last_write_time(work_ / "out" / "o.exr");
    const Run r = shadeval({"render", "scene.json", "--renderer", "povray", "-o", "out/o.exr"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_FALSE(fs::exists(work_ / "out" / "o.aux.exr"));
    EXPECT_TRUE(contains(r.err,
                         "removed out/o.aux.exr (an earlier render's aux file; povray "
                         "writes none)"))
        << r.err;
    EXPECT_NE(fs::last_write_time(work_ / "out" / "o.exr"), before);
    // Without an aux beside it there is nothing to remove, and nothing is said.
    const Run again = shadeval({"render", "scene.json", "--renderer", "povray", "-o", "out/o.exr"});
    EXPECT_EQ(again.exit_code, 0) << again.err;
    EXPECT_FALSE(contains(again.err, "removed")) << again.err;
}

// Thread and job counts are bounded before anything runs: --threads 10^7 crashed in oneTBB's
// arena (SIGSEGV) and --jobs 65537 in its task_arena; now both are usage errors naming the
// option (exit 2), and the bound itself is accepted.
TEST_F(FaultTest, ThreadAndJobCountsAreBounded) {
    scene_file("scene.json", small_scene("threads"));
    const std::vector<std::vector<std::string>> bad = {
        {"render", "scene.json", "-o", "out/t.exr", "--threads", "10000000"},
        {"render", "scene.json", "-o", "out/t.exr", "--threads", "-1"},
        {"stress", "--out", "out/s", "--threads", "1025"},
        {"bench", "scene.json", "--out", "out/b", "--threads", "99999999"},
        {"validate", "scene.json", "--out", "out/v", "--renderers", "reference", "--jobs", "65537"},
        {"validate", "scene.json", "--out", "out/v", "--renderers", "reference", "--jobs", "0"}};
    for (const auto& args : bad) {
        const Run r = shadeval(args);
        EXPECT_EQ(r.exit_code, 2) << args[0] << " " << args.back() << "\n" << r.err;
        EXPECT_TRUE(contains(r.err, args[0] == "validate" ? "--jobs" : "--threads"))
            << args[0] << "\n"
            << r.err;
    }
    for (const char* made : {"out/t.exr", "out/s", "out/b", "out/v"})
        EXPECT_FALSE(fs::exists(work_ / made)) << made;
    EXPECT_EQ(shadeval({"render", "scene.json", "-o", "out/t.exr", "--threads", "1024"}).exit_code,
              0);
}

// --keep DIR starts from an empty folder: an earlier run's pass1.png (or Blender's EXR) is
// never taken for this run's when the renderer writes nothing.
TEST_F(FaultTest, KeepRefusesAFolderThatIsNotEmpty) {
    scene_file("scene.json", small_scene("keep"));
    for (const std::string renderer : {"povray", "blender"}) {
        const std::string keep = "keep-" + renderer;
        Run r = shadeval({"render", "scene.json", "--renderer", renderer, "--keep", keep, "-o",
                          "out/first.exr"});
        ASSERT_EQ(r.exit_code, 0) << renderer << "\n" << r.err;
        const std::set<std::string> before = listing(work_ / keep);
        r = shadeval({"render", "scene.json", "--renderer", renderer, "--" + renderer,
                      fake(renderer, "nofile").string(), "--keep", keep, "-o", "out/second.exr"});
        EXPECT_EQ(r.exit_code, 2) << r.err;
        EXPECT_TRUE(contains(r.err, "--keep " + keep + ": the folder is not empty")) << r.err;
        EXPECT_FALSE(fs::exists(work_ / "out" / "second.exr"));
        EXPECT_EQ(listing(work_ / keep), before) << "nothing of it touched";
        // An empty folder is fine, and then the renderer that writes nothing is found out.
        fs::create_directories(work_ / (keep + "-empty"));
        r = shadeval({"render", "scene.json", "--renderer", renderer, "--" + renderer,
                      fake(renderer, "nofile").string(), "--keep", keep + "-empty", "-o",
                      "out/second.exr"});
        EXPECT_EQ(r.exit_code, 3) << r.err;
        EXPECT_TRUE(contains(r.err, "no image was written")) << r.err;
    }
}

// An explicit --povray / --blender that cannot run: the path and the reason, never the
// package hint (which is for a name not found on PATH).
TEST_F(FaultTest, ExplicitRendererPathsThatCannotRunSayWhy) {
    scene_file("scene.json", small_scene("exe"));
    spit(work_ / "fakes" / "plain", "#!/bin/sh\nexit 0\n");
    ::chmod((work_ / "fakes" / "plain").c_str(), 0644);
    spit(work_ / "fakes" / "badshebang", "#!/nonexistent/interpreter\nexit 0\n");
    ::chmod((work_ / "fakes" / "badshebang").c_str(), 0755);
    struct Case {
        std::string path, expect;
    };
    for (const std::string renderer : {"povray", "blender"}) {
        for (const Case& c :
             {Case{"./fakes", "--" + renderer + " ./fakes: is a directory"},
              Case{".", "--" + renderer + " .: is a directory"},  // no '/': was "not on PATH"
              Case{"fakes/plain", "--" + renderer + " fakes/plain: permission denied"},
              Case{"fakes/missing", "--" + renderer + " fakes/missing: not found"},
              Case{"fakes/badshebang", "--" + renderer +
                                           " fakes/badshebang: exec failed: bad interpreter: "
                                           "#!/nonexistent/interpreter"}}) {
            const Run r = shadeval({"render", "scene.json", "--renderer", renderer, "--" + renderer,
                                    c.path, "-o", "out/o.exr"});
            EXPECT_EQ(r.exit_code, 3) << c.path << "\n" << r.err;
            EXPECT_TRUE(contains(r.err, c.expect)) << r.err;
            EXPECT_FALSE(contains(r.err, "Debian package")) << r.err;
            EXPECT_EQ(listing(work_ / "out"), std::set<std::string>{}) << c.path;
        }
    }
    expect_no_leftovers("exe");
}

// ---- injection --------------------------------------------------------------------------

// Strings that would do something if any exporter spliced them into its output as code: POV-Ray
// directives that write a file, Python breakouts that run a shell, shell substitutions.
std::vector<std::string> hostile_strings(const fs::path& py_marker) {
    const std::string m = py_marker.string();
    return {
        "*/ #fopen Shadeval_F \"pov-marker.txt\" write #fclose Shadeval_F /* //",
        "\n#fopen Shadeval_G \"pov-marker.txt\" write\n#fclose Shadeval_G\n",
        "\r#declare Shadeval_Scale = 0;\n#end\n#include \"/etc/passwd\"\n#system \"touch " + m +
            "\"\n",
        "\"\"\"\n__import__('os').system('touch " + m + "')\n\"\"\"",
        "'''\nimport os; os.system(\"touch " + m + "\")\n'''",
        "\\\"); __import__(\"os\").system(\"touch " + m + "\"); print(\"\\",
        "$(touch " + m + ") `touch " + m + "` @SCENE_BASE64@ {0} %s",
        std::string("nul") + '\0' +
            "byte \x01\x7f \xc3\xa9 #fopen Shadeval_H \"pov-marker.txt\" write",
    };
}

// Hostile description, material keys and "_" comment keys everywhere, rendered for real by
// POV-Ray and by Blender: no marker file appears, the image is a real render, and the
// exported files hold the strings only as comments (.pov) or encoded data (.py).
TEST_F(FaultTest, InjectionHostileStringsAreInertInPovrayAndBlender) {
    const fs::path py_marker = work_ / "py-marker";
    const std::vector<std::string> h = hostile_strings(py_marker);
    json j = small_scene("inject");
    std::string all;
    for (const auto& s : h) all += s;
    j["description"] = all;
    j["_" + h[0]] = h[3];
    j["_note"] = h[5];
    j["image"]["_" + h[1]] = h[4];
    j["camera"]["_c"] = h[2];
    j["lights"][0]["_" + h[6]] = h[1];
    j["materials"]["_" + h[4]] = h[7];
    j["materials"]["m"]["_k"] = h[3];
    j["materials"][h[1]] = {{"color", {0.2, 0.7, 0.4}}, {"ks", 0.2}, {"_" + h[2], h[5]}};
    j["materials"][h[3]] = {{"color", {0.9, 0.9, 0.9}}, {"kd", 0.5}};
    j["materials"][h[7]] = {{"color", {0.1, 0.2, 0.9}}};
    j["objects"][0]["_o"] = h[6];
    j["objects"].push_back({{"type", "sphere"},
                            {"center", {1.2, 0.5, -1}},
                            {"radius", 0.6},
                            {"material", h[1]},
                            {"_" + h[5], h[0]}});
    j["objects"].push_back(
        {{"type", "plane"}, {"point", {0, -1, 0}}, {"normal", {0, 1, 0}}, {"material", h[3]}});
    j["objects"].push_back(
        {{"type", "box"}, {"min", {-2, -1, -2}}, {"max", {-1.5, 0, -1.5}}, {"material", h[7]}});
    scene_file("scene.json", j);

    for (const std::string renderer : {"povray", "blender"}) {
        const Run r = shadeval({"render", "scene.json", "--renderer", renderer, "--keep",
                                "keep-" + renderer, "-o", "out/" + renderer + ".exr"});
        ASSERT_EQ(r.exit_code, 0) << renderer << "\n" << r.err;
        OIIO::ImageBuf img((work_ / "out" / (renderer + ".exr")).string());
        ASSERT_TRUE(img.read()) << renderer;
        float top = 0.0f;
        std::vector<float> px(16 * 12 * 3);
        img.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, px.data());
        for (float v : px) top = std::max(top, v);
        EXPECT_GT(top, 0.1f) << renderer << ": a real image (no injected Shadeval_Scale = 0)";
    }
    EXPECT_FALSE(fs::exists(py_marker));
    EXPECT_FALSE(fs::exists(work_ / "keep-povray" / "pov-marker.txt"));
    EXPECT_FALSE(fs::exists(work_ / "pov-marker.txt"));
    EXPECT_FALSE(fs::exists(work_ / "keep-blender" / "pov-marker.txt"));

    // .pov: every line that carries a fragment of the attack is a line comment.
    const std::string pov = read_text(work_ / "keep-povray" / "inject.pov");
    ASSERT_FALSE(pov.empty());
    EXPECT_TRUE(contains(pov, "#fopen Shadeval_F")) << "the description is kept, as a comment";
    std::istringstream lines(pov);
    std::string line;
    for (const std::string frag :
         {"fopen", "Shadeval_G", "passwd", "touch", "__import__", "#system", "'''", "\"\"\""}) {
        lines.clear();
        lines.seekg(0);
        while (std::getline(lines, line)) {
            if (contains(line, frag)) {
                EXPECT_EQ(line.rfind("//", 0), 0u) << frag << ": " << line;
            }
        }
    }
    EXPECT_EQ(pov.find('\r'), std::string::npos);
    EXPECT_EQ(pov.find('\0'), std::string::npos);
    for (const auto& f : listing(work_ / "keep-povray")) {
        if (fs::path(f).extension() == ".ini") {
            EXPECT_FALSE(contains(read_text(work_ / "keep-povray" / f), "fopen")) << f;
        }
    }
    // .py: the scene travels base64-encoded, so no fragment appears in the script at all.
    const std::string py = read_text(work_ / "keep-blender" / "inject.py");
    ASSERT_FALSE(py.empty());
    for (const std::string frag : {"touch /", "__import__('os')", "fopen", "py-marker"})
        EXPECT_FALSE(contains(py, frag)) << frag;

    // Controls: the same strings outside a comment / a string literal do act, so the
    // absence of the markers above means something.
    spit(work_ / "control" / "control.pov", "#version 3.7;\n" + h[1]);
    std::string log;
    test::run_shell("cd " + shell_quote((work_ / "control").string()) +
                        " && povray -D -V +W8 +H8 +Icontrol.pov -Ocontrol.png",
                    log);
    EXPECT_TRUE(fs::exists(work_ / "control" / "pov-marker.txt")) << log;
    spit(work_ / "control" / "control.py", "x = \"\"\"" + h[3] + "\"\"\"\n");
    test::run_shell("python3 " + shell_quote((work_ / "control" / "control.py").string()), log);
    EXPECT_TRUE(fs::exists(py_marker)) << log;
}

// `name` becomes file names: anything outside [a-z0-9-]+ is an input error, nothing written.
TEST_F(FaultTest, InputBadNamesExitTwo) {
    for (const std::string name :
         {"Bad", "../escape", "a b", "x\n#declare X = 1;", "", "a_b", "caf\xc3\xa9", "a/b", "-"}) {
        if (name == "-") continue;  // "-" matches the pattern; kept out of the bad list
        json j = small_scene("x");
        j["name"] = name;
        scene_file("scene.json", j);
        const Run r = shadeval({"render", "scene.json", "-o", "out/o.exr"});
        EXPECT_EQ(r.exit_code, 2) << name << "\n" << r.err;
        EXPECT_TRUE(contains(r.err, "scene.json: name: expected a name matching [a-z0-9-]+"))
            << r.err;
        EXPECT_EQ(listing(work_ / "out"), std::set<std::string>{}) << name;
    }
}

// An OBJ path must stay inside the scene's folder, also through symlinks (file or folder).
TEST_F(FaultTest, InputObjPathsThatLeaveTheFolderExitTwo) {
    const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    spit(work_ / "outside" / "tri.obj", tri);
    spit(work_ / "sub" / "inside.obj", tri);
    fs::create_symlink("../outside/tri.obj", work_ / "sub" / "link.obj");
    fs::create_directory_symlink("../outside", work_ / "sub" / "meshes");
    struct Bad {
        std::string file, expect;
    };
    for (const Bad& b :
         {Bad{"link.obj", "through a symlink"}, Bad{"meshes/tri.obj", "through a symlink"},
          Bad{"meshes/../../outside/tri.obj", "leaves the scene file's folder"},
          Bad{"./../outside/tri.obj", "leaves the scene file's folder"},
          Bad{(work_ / "outside" / "tri.obj").string(), "relative to the scene"},
          Bad{"/etc/passwd", "relative to the scene"}}) {
        json j = small_scene("obj");
        j["objects"][0] = {{"type", "mesh"}, {"file", b.file}, {"material", "m"}};
        scene_file("sub/scene.json", j);
        const Run r = shadeval({"render", "sub/scene.json", "-o", "out/o.exr"});
        EXPECT_EQ(r.exit_code, 2) << b.file << "\n" << r.err;
        EXPECT_TRUE(contains(r.err, "sub/scene.json: objects[0].file: ")) << r.err;
        EXPECT_TRUE(contains(r.err, b.expect)) << b.file << "\n" << r.err;
        EXPECT_EQ(listing(work_ / "out"), std::set<std::string>{}) << b.file;
    }
    // The control: the same scene with the OBJ inside renders.
    json j = small_scene("obj");
    j["objects"][0] = {{"type", "mesh"}, {"file", "inside.obj"}, {"material", "m"}};
    scene_file("sub/scene.json", j);
    EXPECT_EQ(shadeval({"render", "sub/scene.json", "-o", "out/o.exr"}).exit_code, 0);
}

// ---- limits (docs/limits.md) -------------------------------------------------------------

// 16384 x 16384 at 64 x 64 samples would need ~15 GB for the reference's buffers alone: it is
// rejected from the header, before anything is allocated (address space capped at 2 GB).
TEST_F(FaultTest, LimitHugeImageIsRejectedBeforeAllocating) {
    const test::RunOptions cap{.max_address_bytes = kAddressCap};
    scene_file("good.json", small_scene("good"));
    ASSERT_EQ(shadeval({"render", "good.json", "-o", "out/good.exr"}, cap).exit_code, 0)
        << "the control must work under the same cap";
    json j = small_scene("huge");
    j["image"] = {{"width", 16384}, {"height", 16384}, {"samples_per_pixel", 4096}};
    scene_file("scene.json", j);
    const Run r = shadeval({"render", "scene.json", "-o", "out/o.exr"}, cap);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err,
                         "scene.json: image: width x height = 16384 x 16384 = 268435456 pixels, "
                         "over the limit of 16777216"))
        << r.err;
    EXPECT_FALSE(fs::exists(work_ / "out" / "o.exr"));
}

// POV-Ray and Blender render the k x k grid as one big image: bounded too, before either runs.
TEST_F(FaultTest, LimitSupersampledExternalRenderIsRejectedBeforeRunning) {
    json j = small_scene("big");
    j["image"] = {{"width", 4096}, {"height", 4096}, {"samples_per_pixel", 4}};
    scene_file("scene.json", j);
    const fs::path marker = work_ / "ran";
    spit(work_ / "fakes" / "touch", "#!/bin/sh\ntouch " + shell_quote(marker.string()) + "\n");
    ::chmod((work_ / "fakes" / "touch").c_str(), 0755);
    for (const std::string renderer : {"povray", "blender", "blender-physical"}) {
        const std::string program = renderer == "povray" ? "povray" : "blender";
        const Run r = shadeval({"render", "scene.json", "--renderer", renderer, "--" + program,
                                "fakes/touch", "-o", "out/o.exr"});
        EXPECT_EQ(r.exit_code, 2) << renderer << "\n" << r.err;
        EXPECT_TRUE(contains(r.err,
                             "scene.json: image: 4096 x 4096 pixels at 2 x 2 samples per "
                             "pixel is a 8192 x 8192 render for " +
                                 renderer + ", over the limit of 16777216 pixels"))
            << r.err;
        EXPECT_FALSE(fs::exists(marker)) << renderer;
    }
    // --spp counts the same way.
    j["image"] = {{"width", 320}, {"height", 240}};
    scene_file("small.json", j);
    const Run r = shadeval({"render", "small.json", "--renderer", "povray", "--povray",
                            "fakes/touch", "--spp", "4096", "-o", "out/o.exr"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(
        contains(r.err, "at 64 x 64 samples per pixel is a 20480 x 15360 render for povray"))
        << r.err;
    EXPECT_FALSE(fs::exists(marker));
    expect_no_leftovers("supersampled");
}

TEST_F(FaultTest, LimitSamplesLightsAndTimeout) {
    json j = small_scene("spp");
    j["image"]["samples_per_pixel"] = 65 * 65;
    scene_file("scene.json", j);
    Run r = shadeval({"render", "scene.json", "-o", "out/o.exr"});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(contains(r.err,
                         "scene.json: image.samples_per_pixel: expected an integer in "
                         "1..4096, got 4225"))
        << r.err;

    j = small_scene("lights");
    for (int i = 0; i < 256; ++i) j["lights"].push_back(j["lights"][0]);
    scene_file("scene.json", j);
    r = shadeval({"render", "scene.json", "-o", "out/o.exr"});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(contains(r.err, "scene.json: lights: 257 lights, over the limit of 256")) << r.err;
    j["lights"].erase(0);  // 256: allowed
    scene_file("scene.json", j);
    EXPECT_EQ(shadeval({"render", "scene.json", "-o", "out/o.exr"}).exit_code, 0);

    scene_file("scene.json", small_scene("timeout"));
    for (const std::vector<std::string>& args :
         {std::vector<std::string>{"render", "scene.json", "--renderer", "povray", "--timeout", "0",
                                   "-o", "out/t.exr"},
          std::vector<std::string>{"validate", "scene.json", "--timeout", "0", "--out", "rep"}}) {
        r = shadeval(args);
        EXPECT_EQ(r.exit_code, 2) << test::join_args(args);
        EXPECT_TRUE(contains(r.err, "--timeout")) << r.err;
    }
}

// --timeout nan would disable the timeout (every comparison with nan is false): nan, inf,
// negative, 0 and values past 10^6 s are usage errors with a readable message, before
// anything runs; so are nan thresholds of render and compare.
TEST_F(FaultTest, LimitOptionValuesMustBeFinite) {
    scene_file("scene.json", small_scene("opt"));
    const fs::path marker = work_ / "ran";
    spit(work_ / "fakes" / "touch", "#!/bin/sh\ntouch " + shell_quote(marker.string()) + "\n");
    ::chmod((work_ / "fakes" / "touch").c_str(), 0755);
    for (const std::string value :
         {"nan", "NaN", "inf", "-inf", "-1", "0", "1e7", "1e999", "abc"}) {
        for (std::vector<std::string> args :
             {std::vector<std::string>{"render", "scene.json", "--renderer", "povray", "--povray",
                                       "fakes/touch", "-o", "out/t.exr", "--timeout"},
              std::vector<std::string>{"validate", "scene.json", "--renderers", "reference,povray",
                                       "--povray", "fakes/touch", "--out", "rep", "--timeout"},
              std::vector<std::string>{"stress", "--out", "st", "--povray", "fakes/touch",
                                       "--timeout"}}) {
            const std::string cmd = test::join_args(args) + " ";
            args.push_back(value);
            const Run r = shadeval(args);
            EXPECT_EQ(r.exit_code, 2) << cmd << value << "\n" << r.err;
            EXPECT_TRUE(contains(r.err, "--timeout") &&
                        contains(r.err, "expected a finite number in [0.001, 1e+06], got " + value))
                << cmd << value << "\n"
                << r.err;
        }
    }
    EXPECT_FALSE(fs::exists(marker)) << "nothing ran";
    EXPECT_FALSE(fs::exists(work_ / "rep"));
    EXPECT_EQ(listing(work_ / "out"), std::set<std::string>{});
    // The control: a finite timeout is accepted.
    EXPECT_EQ(shadeval({"render", "scene.json", "--renderer", "povray", "--timeout", "0.5",
                        "--povray", "fakes/touch", "-o", "out/t.exr"})
                  .exit_code,
              3);
    ASSERT_EQ(shadeval({"render", "scene.json", "-o", "out/a.exr"}).exit_code, 0);
    for (const auto& [flag, value] : {std::pair<std::string, std::string>{"--fail", "nan"},
                                      {"--failpercent", "nan"},
                                      {"--fail", "inf"}}) {
        const std::string opt = flag + " " + value;
        const Run r = shadeval({"compare", "out/a.exr", "out/a.exr", flag, value});
        EXPECT_EQ(r.exit_code, 2) << opt << "\n" << r.err;
        EXPECT_TRUE(contains(r.err, "must be a finite")) << r.err;
    }
    const Run r = shadeval(
        {"render", "scene.json", "-o", "out/b.exr", "--adaptive", "--adaptive-threshold", "nan"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
}

// Sizes are checked from the file system before a byte is read (the files here are sparse).
TEST_F(FaultTest, LimitFileSizes) {
    {
        std::ofstream(work_ / "big.json") << "{";
        fs::resize_file(work_ / "big.json", uintmax_t(kMaxSceneFileBytes) + 1);
    }
    Run r = shadeval({"render", "big.json", "-o", "out/o.exr"}, {.max_address_bytes = kAddressCap});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(contains(r.err, fmt::format("big.json: file is {} bytes, over the limit of {} for "
                                            "scene files",
                                            kMaxSceneFileBytes + 1, kMaxSceneFileBytes)))
        << r.err;

    {
        std::ofstream(work_ / "big.obj") << "v 0 0 0\n";
        fs::resize_file(work_ / "big.obj", uintmax_t(kMaxObjFileBytes) + 1);
    }
    json j = small_scene("obj");
    j["objects"][0] = {{"type", "mesh"}, {"file", "big.obj"}, {"material", "m"}};
    scene_file("scene.json", j);
    r = shadeval({"render", "scene.json", "-o", "out/o.exr"}, {.max_address_bytes = kAddressCap});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(contains(r.err, fmt::format("scene.json: objects[0].file: cannot load OBJ file "
                                            "./big.obj: file is {} bytes, over the limit of {} "
                                            "for OBJ files",
                                            kMaxObjFileBytes + 1, kMaxObjFileBytes)))
        << r.err;
    EXPECT_EQ(listing(work_ / "out"), std::set<std::string>{});
}

// Polygons of 102 corners fan into 100 triangles each: kMaxTriangles / 100 + 1 of them are one
// too many.
TEST_F(FaultTest, LimitTriangleCount) {
    {
        std::ofstream obj(work_ / "fan.obj");
        obj << "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        std::string face = "f";
        for (int i = 0; i < 102; ++i) face += i % 3 == 0 ? " 1" : i % 3 == 1 ? " 2" : " 3";
        for (int64_t f = 0; f <= kMaxTriangles / 100; ++f) obj << face << "\n";
    }
    json j = small_scene("fan");
    j["objects"][0] = {{"type", "mesh"}, {"file", "fan.obj"}, {"material", "m"}};
    scene_file("scene.json", j);
    const Run r = shadeval({"render", "scene.json", "-o", "out/o.exr"});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(contains(r.err, fmt::format("scene.json: objects[0].file: cannot load OBJ file "
                                            "./fan.obj: more than {} triangles",
                                            kMaxTriangles)))
        << r.err;
}

// A face of any number of corners is fanned (c0, ci, ci+1), as the format says: the reader
// streams the corners (tinyobjloader's callback API), so nothing counts them in a byte and a
// face of 300 corners neither wraps nor shifts the faces after it. The fan of the 300-corner
// face (corners 1 2 3 1 2 3 ...) covers the same triangle as the last face, so the image is
// that of the last face alone, and the triangle count is exact.
TEST_F(FaultTest, WideFacesAreFanned) {
    std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf";
    for (int i = 0; i < 300; ++i) obj += i % 3 == 0 ? " 1" : i % 3 == 1 ? " 2" : " 3";
    spit(work_ / "wide.obj", obj + "\nf 1 2 3\n");
    const shadeval::ObjResult wide = shadeval::read_obj(work_ / "wide.obj");
    ASSERT_TRUE(wide.mesh) << wide.error;
    EXPECT_EQ(wide.mesh->triangles.size(), 298u + 1u);
    // Corner i + 1 of the fan is corner (i + 1) % 3 of the cycle 1 2 3.
    for (size_t t = 0; t < 298; ++t) {
        EXPECT_EQ(wide.mesh->triangles[t][0], 0u);
        EXPECT_EQ(wide.mesh->triangles[t][1], uint32_t((t + 1) % 3));
        EXPECT_EQ(wide.mesh->triangles[t][2], uint32_t((t + 2) % 3));
    }
    EXPECT_EQ(wide.mesh->triangles[298], (std::array<uint32_t, 3>{0, 1, 2}));
    json j = small_scene("wide");
    j["objects"][0] = {{"type", "mesh"}, {"file", "wide.obj"}, {"material", "m"}};
    scene_file("scene.json", j);
    const Run r = shadeval({"render", "scene.json", "-o", "out/o.exr"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
}

// SIGKILL of shadeval while a forking renderer runs: the keeper process between shadeval and
// the renderer (core/process.cpp) sees shadeval gone and kills every descendant, those that
// left the group with setsid included (they are reparented to the keeper). Before the
// keeper, the wrapper died (PR_SET_PDEATHSIG) but its children lived on.
TEST_F(FaultTest, SigkillLeavesNoGrandchildren) {
    scene_file("scene.json", small_scene("killfork"));
    for (const std::string renderer : {"povray", "blender"}) {
        test::Running run =
            start_shadeval({"render", "scene.json", "--renderer", renderer, "--" + renderer,
                            fake(renderer, "forkhang").string(), "-o", "out/o.exr"});
        ASSERT_TRUE(stand_in_running()) << run.err_so_far();
        // All five sleeps (the wrapper's own, one in its group, three out of it) and the
        // setsid sh -c (its command line holds "sleep" too) are running.
        std::vector<std::string> live;
        for (int i = 0; i < 400 && live.size() < 6; ++i) {
            live = test::live_processes_with("sleep " + sleep_);
            if (live.size() < 6) std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        ASSERT_EQ(live.size(), 6u) << renderer;
        ::kill(run.pid(), SIGKILL);
        EXPECT_EQ(run.wait().exit_code, 128 + SIGKILL);
        for (int i = 0; i < 300 && !live.empty(); ++i) {  // the keeper polls every 5 ms
            live = test::live_processes_with(sleep_);
            if (!live.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        EXPECT_EQ(live, std::vector<std::string>{}) << renderer;
        EXPECT_EQ(test::live_processes_with((work_ / "fakes").string()), std::vector<std::string>{})
            << renderer;
    }
}

// ---- image inputs ------------------------------------------------------------------------

// A FIFO, a device or a folder given as an image is refused at once (never a hang: the
// readers would block on the FIFO and loop on /dev/zero), for both images and the mask.
TEST_F(FaultTest, InputImagesMustBeRegularFiles) {
    scene_file("scene.json", small_scene("img"));
    ASSERT_EQ(shadeval({"render", "scene.json", "-o", "out/a.exr"}).exit_code, 0);
    ASSERT_EQ(::mkfifo((work_ / "fifo").c_str(), 0644), 0);
    struct Case {
        std::vector<std::string> args;
        std::string expect;
    };
    for (const Case& c :
         {Case{{"compare", "/dev/zero", "out/a.exr"},
               "/dev/zero: cannot read the image: it is a character device"},
          Case{{"compare", "out/a.exr", "fifo"}, "fifo: cannot read the image: it is a FIFO"},
          Case{{"compare", "out", "out/a.exr"}, "out: cannot read the image: it is a folder"},
          Case{{"compare", "out/a.exr", "out/a.exr", "--mask", "fifo"},
               "fifo: cannot read the image: it is a FIFO"},
          Case{{"compare", "out/a.exr", "out/a.exr", "--mask", "/dev/zero"},
               "/dev/zero: cannot read the image"}}) {
        const auto start = std::chrono::steady_clock::now();
        const Run r = shadeval(c.args, {.timeout_s = 60});
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        EXPECT_EQ(r.exit_code, 2) << test::join_args(c.args) << "\n" << r.err;
        EXPECT_TRUE(contains(r.err, "shadeval compare: " + c.expect)) << r.err;
        EXPECT_TRUE(contains(r.err, "expected a regular file")) << r.err;
        EXPECT_LT(s, 30.0) << test::join_args(c.args);
    }
}

// A forged EXR header (a 1 x 1 file claiming 16384 x 16384, 350 KB) is refused from the
// header by the total-pixel cap, with the address space capped at 2 GB (3.2 GB otherwise).
TEST_F(FaultTest, LimitForgedExrHeaderIsRefusedBeforeAllocating) {
    json j = small_scene("forge");
    j["image"] = {{"width", 400}, {"height", 300}};
    scene_file("scene.json", j);
    ASSERT_EQ(shadeval({"render", "scene.json", "-o", "out/a.exr"}).exit_code, 0);
    std::string bytes = read_text(work_ / "out" / "a.exr");
    for (const std::string& name :
         {std::string("dataWindow\0box2i\0", 17), std::string("displayWindow\0box2i\0", 20)}) {
        const size_t at = bytes.find(name);
        ASSERT_NE(at, std::string::npos);
        const int32_t box[4] = {0, 0, 16383, 16383};
        std::memcpy(bytes.data() + at + name.size() + 4, box, sizeof box);
    }
    bytes += std::string(120000, '\0');
    spit(work_ / "forged.exr", bytes);
    const test::RunOptions cap{.max_address_bytes = kAddressCap};
    for (const auto& [a, b] : {std::pair<std::string, std::string>{"forged.exr", "out/a.exr"},
                               {"out/a.exr", "forged.exr"}}) {
        const Run r = shadeval({"compare", a, b}, cap);
        EXPECT_EQ(r.exit_code, 2) << r.err;
        EXPECT_TRUE(contains(r.err,
                             "forged.exr: the image is 16384 x 16384 = 268435456 pixels, over "
                             "the limit of 16777216"))
            << r.err;
    }
}

// ---- atomic outputs and the cache --------------------------------------------------------

// A cached render whose file was cut short or altered in place is not reused: re-rendered.
TEST_F(FaultTest, CacheCorruptedEntriesAreRerendered) {
    scene_file("scene.json", small_scene("cached"));
    Run r = shadeval({"validate", "scene.json", "--renderers", "reference,povray", "--out", "rep"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto entry = [&](const std::string& renderer) {
        for (const auto& e : fs::directory_iterator(work_ / "rep" / "cache"))
            if (e.path().filename().string().rfind(renderer + "-", 0) == 0)
                return e.path() / "image.exr";
        return fs::path();
    };
    auto cached = [&](int i) {
        const json j = json::parse(read_text(work_ / "rep" / "report.json"));
        const json& res = j["scenes"][0]["results"][i];
        EXPECT_EQ(res["status"], "pass") << res.dump(2);
        return res["cached"].get<bool>();
    };
    r = shadeval({"validate", "scene.json", "--renderers", "reference,povray", "--out", "rep"});
    EXPECT_TRUE(cached(0) && cached(1)) << "the unchanged scene is reused";

    for (const std::string how : {"truncate", "flip"}) {
        for (const std::string renderer : {"reference", "povray"}) {
            const fs::path f = entry(renderer);
            ASSERT_FALSE(f.empty()) << renderer;
            std::string bytes = read_text(f);
            const size_t size = bytes.size();
            if (how == "truncate")
                bytes.resize(size / 2);
            else
                bytes[size - 10] = char(bytes[size - 10] ^ 0x5a);  // same size, other content
            spit(f, bytes);
            r = shadeval(
                {"validate", "scene.json", "--renderers", "reference,povray", "--out", "rep"});
            EXPECT_EQ(r.exit_code, 0) << how << " " << renderer << "\n" << r.err;
            EXPECT_FALSE(cached(renderer == "reference" ? 0 : 1)) << how << " " << renderer;
            EXPECT_EQ(fs::file_size(f), size) << "rewritten whole";
        }
    }
}

// OUT.exr and OUT.aux.exr are committed together: when OUT.aux.exr cannot be replaced (here
// a folder stands at its name), the old OUT.exr is not replaced either, and no temporary file
// is left. The same with a preview that cannot be written.
TEST_F(FaultTest, AtomicRenderCommitsTheExrAndItsAuxTogether) {
    scene_file("scene.json", small_scene("pair"));
    spit(work_ / "out" / "o.exr", "OLD-EXR");
    spit(work_ / "out" / "o.aux.exr" / "keep.txt", "a folder");
    Run r = shadeval({"render", "scene.json", "-o", "out/o.exr"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "out/o.aux.exr: is a folder")) << r.err;
    EXPECT_EQ(read_text(work_ / "out" / "o.exr"), "OLD-EXR");
    EXPECT_EQ(listing(work_ / "out"),
              (std::set<std::string>{"o.exr", "o.aux.exr", "o.aux.exr/keep.txt"}));

    fs::remove_all(work_ / "out");
    spit(work_ / "out" / "o.aux.exr", "OLD-AUX");
    spit(work_ / "out" / "o.exr" / "keep.txt", "a folder");
    r = shadeval({"render", "scene.json", "-o", "out/o.exr"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(read_text(work_ / "out" / "o.aux.exr"), "OLD-AUX");
    EXPECT_EQ(listing(work_ / "out"),
              (std::set<std::string>{"o.exr", "o.aux.exr", "o.exr/keep.txt"}));

    // Both replaced when nothing is in the way (the old files are gone, no temporary left).
    fs::remove_all(work_ / "out");
    spit(work_ / "out" / "o.exr", "OLD-EXR");
    spit(work_ / "out" / "o.aux.exr", "OLD-AUX");
    r = shadeval({"render", "scene.json", "-o", "out/o.exr", "--png", "out/o.png"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(read_text(work_ / "out" / "o.exr"), "OLD-EXR");
    EXPECT_NE(read_text(work_ / "out" / "o.aux.exr"), "OLD-AUX");
    EXPECT_EQ(listing(work_ / "out"), (std::set<std::string>{"o.exr", "o.aux.exr", "o.png"}));
}

// The renderer's identity in the cache key is its content and its environment: a wrapper
// changed in place to the same size and mtime, or POVINI set, is rendered again, not served
// from the cache.
TEST_F(FaultTest, CacheKeyHasTheRenderersContentAndEnvironment) {
    scene_file("scene.json", small_scene("ident"));
    const fs::path wrapper = work_ / "fakes" / "povray-wrapper";
    const std::string good = "#!/bin/sh\nexec povray \"$@\"\n";
    const std::string bad = "#!/bin/sh\nexit 7\n";
    ASSERT_LT(bad.size(), good.size());
    spit(wrapper, good);
    ::chmod(wrapper.c_str(), 0755);
    const std::vector<std::string> cmd = {
        "validate", "scene.json",     "--renderers", "reference,povray",
        "--povray", wrapper.string(), "--out",       "rep"};
    auto row = [&] {
        const json j = json::parse(read_text(work_ / "rep" / "report.json"));
        return j["scenes"][0]["results"][1];
    };
    Run r = shadeval(cmd);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = shadeval(cmd);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(row()["cached"].get<bool>()) << "unchanged: reused";

    // Same size, same mtime (to the nanosecond), other behaviour.
    struct stat before {};
    ASSERT_EQ(::stat(wrapper.c_str(), &before), 0);
    spit(wrapper, bad + std::string(good.size() - bad.size(), '#'));
    const struct timespec times[2] = {before.st_atim, before.st_mtim};
    ASSERT_EQ(::utimensat(AT_FDCWD, wrapper.c_str(), times, 0), 0);
    ASSERT_EQ(fs::file_size(wrapper), uintmax_t(before.st_size));
    r = shadeval(cmd);
    EXPECT_EQ(r.exit_code, 3) << r.err;
    EXPECT_EQ(row()["status"], "error") << row().dump(2);
    EXPECT_FALSE(row()["cached"].get<bool>());

    spit(wrapper, good);
    ASSERT_EQ(::utimensat(AT_FDCWD, wrapper.c_str(), times, 0), 0);
    r = shadeval(cmd);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(row()["cached"].get<bool>()) << "the same content again: reused";
    // The environment that changes POV-Ray's output is part of the key.
    spit(work_ / "empty.ini", "");
    r = shadeval(cmd, {.env = {{"POVINI", (work_ / "empty.ini").string()}}});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_FALSE(row()["cached"].get<bool>()) << "POVINI set: rendered again";
    r = shadeval(cmd, {.env = {{"POVINI", (work_ / "empty.ini").string()}}});
    EXPECT_TRUE(row()["cached"].get<bool>()) << "and then reused under that POVINI";
}

// A run killed while writing (file size limit: SIGXFSZ) leaves no truncated file under a
// final name, and a failed write (SIGXFSZ ignored: EFBIG) leaves no temporary file either.
// The next run trusts nothing of it and validates from scratch.
TEST_F(FaultTest, AtomicInterruptedWritesLeaveNothingTrusted) {
    json j = small_scene("big");
    j["image"] = {{"width", 400}, {"height", 300}};
    scene_file("scene.json", j);
    // 64 blocks of 512 bytes (/bin/sh's `ulimit -f 64`): well under one 400 x 300 EXR.
    const test::RunOptions limit{.max_file_bytes = 64 * 512};
    // SIGXFSZ does not kill shadeval (it ignores it): the write fails with EFBIG, is
    // reported with the file's name, and its temporary file is removed.
    Run r = shadeval({"render", "scene.json", "-o", "out/o.exr"}, limit);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "shadeval render: ") && contains(r.err, "out/o.exr")) << r.err;
    EXPECT_EQ(listing(work_ / "out"), std::set<std::string>{});
    scene_file("small.json", small_scene("small"));
    r = shadeval({"validate", "small.json", "--renderers", "reference", "--out", "rep-small"},
                 {.max_file_bytes = 2 * 512});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    for (const auto& f : listing(work_ / "rep-small")) EXPECT_FALSE(contains(f, ".tmp")) << f;

    fs::remove_all(work_ / "out");
    fs::create_directories(work_ / "out");
    r = shadeval({"render", "scene.json", "-o", "out/o.exr"},
                 {.max_file_bytes = limit.max_file_bytes, .ignore_sigxfsz = true});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "out/o.exr")) << r.err;
    EXPECT_EQ(listing(work_ / "out"), std::set<std::string>{});

    r = shadeval({"validate", "scene.json", "--renderers", "reference", "--out", "rep"}, limit);
    EXPECT_NE(r.exit_code, 0);
    EXPECT_FALSE(
        fs::exists(work_ / "rep" / "report.json") &&
        json::parse(read_text(work_ / "rep" / "report.json"), nullptr, false).is_discarded())
        << "a report.json that exists is whole";
    r = shadeval({"validate", "scene.json", "--renderers", "reference", "--out", "rep"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json rep = json::parse(read_text(work_ / "rep" / "report.json"));
    EXPECT_FALSE(rep["scenes"][0]["results"][0]["cached"].get<bool>());
    EXPECT_EQ(rep["scenes"][0]["results"][0]["status"], "pass");
}

// ---- the second fault probe -------------------------------------------------------------

// What a test run leaves in `dir` that is a FIFO: the named pipe at `path`.
void make_fifo(const fs::path& path) {
    fs::create_directories(path.parent_path());
    ASSERT_EQ(::mkfifo(path.c_str(), 0644), 0) << path;
}

// --bench DIR and --stress DIR take only regular files: a FIFO blocked the run at its end,
// /dev/zero grew a buffer until bad_alloc, a folder was embedded as nothing. Each is exit 2
// before any render, naming the file and what it is.
TEST_F(FaultTest, InputBenchAndStressFilesMustBeRegularFiles) {
    scene_file("scene.json", small_scene("embed"));
    spit(work_ / "b" / "bench.svg", "<svg/>");
    spit(work_ / "s" / "index.html", "<p>stress</p>");
    struct Case {
        std::string option, dir, file, kind;
    };
    for (const Case& c : {Case{"--bench", "b", "bench-section.html", "a FIFO"},
                          Case{"--bench", "b", "bench-section.html", "a character device"},
                          Case{"--bench", "b", "bench-section.html", "a folder"},
                          Case{"--stress", "s", "stress.json", "a FIFO"},
                          Case{"--stress", "s", "stress.json", "a character device"}}) {
        const fs::path f = work_ / c.dir / c.file;
        fs::remove_all(f);
        if (c.kind == "a FIFO") make_fifo(f);
        if (c.kind == "a character device") fs::create_symlink("/dev/zero", f);
        if (c.kind == "a folder") fs::create_directories(f);
        const Run r = shadeval(
            {"validate", "scene.json", "--renderers", "reference", "--out", "rep", c.option, c.dir},
            {.timeout_s = 60});
        EXPECT_FALSE(r.timed_out) << c.option << " " << c.kind;
        EXPECT_EQ(r.exit_code, 2) << c.option << " " << c.kind << ": " << r.err;
        EXPECT_TRUE(
            contains(r.err, f.filename().string() + ": is " + c.kind + "; expected a regular file"))
            << r.err;
        EXPECT_FALSE(fs::exists(work_ / "rep" / "report.json")) << "refused before any render";
    }
}

// `bench --replot` reads bench.json back as an input: a FIFO, a wrong type or an impossible
// number is exit 2 naming the file, the JSON path and what was expected.
TEST_F(FaultTest, InputBenchReplotChecksBenchJson) {
    const json good = json::parse(R"({"format": "shadeval-bench/1",
      "machine": {"threads": 2, "process_start_s": 0.1, "cpu": "test"},
      "runs_per_point": 1, "truth_spp": 4,
      "scenes": [{"scene": "s", "width": 4, "height": 4}],
      "runs": [{"scene": "s", "renderer": "reference", "setting": "1 spp", "time_s": 0.5,
                "rmse": 0.01}]})");
    spit(work_ / "b" / "bench.json", good.dump());
    Run r = shadeval({"bench", "--replot", "--out", "b"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(fs::exists(work_ / "b" / "bench.svg"));
    struct Case {
        std::string pointer;
        json value;
        std::string expect;
    };
    for (const Case& c :
         {Case{"/runs/0/rmse", -1, "runs[0].rmse: expected a finite number >= 0, got -1"},
          Case{"/runs/0/time_s", -3.5, "runs[0].time_s: expected a finite number >= 0, got -3.5"},
          Case{"/runs/0/time_s", "fast", "runs[0].time_s: expected a finite number >= 0"},
          Case{"/format", 5, "format: expected a string, got 5"},
          Case{"/machine/threads", 0, "machine.threads: expected an integer >= 1, got 0"},
          Case{"/scenes/0", json::array(), "scenes[0]: expected an object, got []"}}) {
        json j = good;
        j[json::json_pointer(c.pointer)] = c.value;
        spit(work_ / "b" / "bench.json", j.dump());
        r = shadeval({"bench", "--replot", "--out", "b"});
        EXPECT_EQ(r.exit_code, 2) << c.pointer << ": " << r.err;
        EXPECT_TRUE(contains(r.err, "b/bench.json: not a bench.json: " + c.expect)) << r.err;
        EXPECT_FALSE(contains(r.err, "[json.exception")) << r.err;
    }
    fs::remove(work_ / "b" / "bench.json");
    make_fifo(work_ / "b" / "bench.json");
    r = shadeval({"bench", "--replot", "--out", "b"}, {.timeout_s = 60});
    EXPECT_FALSE(r.timed_out);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "bench.json: is a FIFO; expected a regular file")) << r.err;
}

// bench and stress take the --out lock that validate takes: one writer per folder.
TEST_F(FaultTest, LockBenchAndStressTakeTheOutLock) {
    scene_file("scene.json", small_scene("lock"));
    for (const std::string dir : {"b", "s"}) {
        fs::create_directories(work_ / dir);
        const int fd =
            ::open((work_ / dir / ".shadeval-lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        ASSERT_GE(fd, 0);
        ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
        const Run r =
            dir == "b"
                ? shadeval({"bench", "scene.json", "--out", "b", "--renderers", "reference",
                            "--runs", "1", "--truth-spp", "4", "--spp", "1", "--no-optimisations"})
                : shadeval({"stress", "--out", "s", "--renderers", "reference", "--scale", "0.01"});
        ::close(fd);
        EXPECT_EQ(r.exit_code, 2) << dir << ": " << r.err;
        EXPECT_TRUE(contains(r.err, "is writing " + dir + " (pid")) << r.err;
        EXPECT_FALSE(fs::exists(work_ / dir / (dir == "b" ? "bench.json" : "stress.json")));
    }
}

// A relative --povray path names a file from the caller's folder, also in bench, whose
// points run in a folder of their own.
TEST_F(FaultTest, BenchTakesARelativeRendererPathFromTheCallersFolder) {
    scene_file("scene.json", small_scene("relative"));
    fake("povray", "good");
    const Run r = shadeval({"bench", "scene.json", "--out", "b", "--renderers", "povray",
                            "--povray", "./fakes/povray-good", "--runs", "1", "--truth-spp", "4",
                            "--spp", "1", "--pov-aa", "0.3:2", "--no-optimisations"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_FALSE(contains(r.err, "not found")) << r.err;
    const json j = json::parse(read_text(work_ / "b" / "bench.json"));
    ASSERT_FALSE(j["runs"].empty());
    for (const auto& run : j["runs"]) EXPECT_FALSE(run.contains("error")) << run.dump();
}

// A SIGTERM to bench takes its `shadeval render` child and that child's POV-Ray job folder
// along: the child's TMPDIR is inside the bench's own scratch folder.
TEST_F(FaultTest, SigtermToBenchLeavesNoTempFolder) {
    scene_file("scene.json", small_scene("benchterm"));
    test::Running run =
        start_shadeval({"bench", "scene.json", "--out", "b", "--renderers", "povray", "--povray",
                        fake("povray", "hang").string(), "--runs", "1", "--truth-spp", "4", "--spp",
                        "1", "--pov-aa", "0.3:2", "--no-optimisations"});
    ASSERT_TRUE(stand_in_running()) << run.err_so_far();
    ::kill(run.pid(), SIGTERM);
    const Run r = run.wait();
    EXPECT_EQ(r.exit_code, 128 + SIGTERM) << r.err;
    expect_no_leftovers("bench");
}

// Blender's session folder (TMPDIR/blender_XXXXXX, left when it is killed) is made inside
// shadeval's job folder, which goes with the run: nothing is left in TMPDIR.
TEST_F(FaultTest, BlenderTmpdirIsInsideTheJobFolder) {
    scene_file("scene.json", small_scene("blendertmp"));
    const fs::path stand_in = fake("blender", "tmphang");
    Run r = shadeval({"render", "scene.json", "--renderer", "blender", "--blender",
                      stand_in.string(), "--timeout", "1", "-o", "out/o.exr"});
    EXPECT_EQ(r.exit_code, 3) << r.err;
    EXPECT_TRUE(contains(r.err, "timed out")) << r.err;
    expect_no_leftovers("render");
    r = shadeval({"validate", "scene.json", "--renderers", "reference,blender", "--blender",
                  stand_in.string(), "--timeout", "1", "--out", "rep"});
    EXPECT_EQ(r.exit_code, 3) << r.err;
    expect_no_leftovers("validate");
}

// readback: a pass image older than the export, a scale that overflows float32, and a field
// of the wrong type are input errors (exit 2) that say so.
TEST_F(FaultTest, ReadbackRefusesStaleImagesOverflowAndWrongTypes) {
    scene_file("scene.json", small_scene("rb"));
    Run r = shadeval({"export", "scene.json", "--to", "povray", "-o", "ex"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const fs::path sidecar = work_ / "ex" / "rb.shadeval.json";
    const json side = json::parse(read_text(sidecar));
    const int w = side["width"].get<int>() * side["k"].get<int>();
    const int h = side["height"].get<int>() * side["k"].get<int>();
    for (const auto& p : side["passes"])
        write_image(work_ / "ex" / p["image"].get<std::string>(), w, h,
                    [](size_t, size_t) { return 0.25f; });
    r = shadeval({"readback", "ex", "-o", "rb.exr"});
    ASSERT_EQ(r.exit_code, 0) << r.err;

    // Exported again: the old renders are stale, and the export removes them; one copied
    // back in from before the export is still refused by its time.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    r = shadeval({"export", "scene.json", "--to", "povray", "-o", "ex"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const auto& p : side["passes"]) {
        const fs::path image = work_ / "ex" / p["image"].get<std::string>();
        EXPECT_FALSE(fs::exists(image)) << image;
        write_image(image, w, h, [](size_t, size_t) { return 0.25f; });
        fs::last_write_time(image, fs::last_write_time(sidecar) - std::chrono::seconds(10));
    }
    r = shadeval({"readback", "ex", "-o", "rb.exr"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "older than the export rb.shadeval.json")) << r.err;
    for (const auto& p : side["passes"])
        write_image(work_ / "ex" / p["image"].get<std::string>(), w, h,
                    [](size_t, size_t) { return 0.25f; });
    ASSERT_EQ(shadeval({"readback", "ex", "-o", "rb.exr"}).exit_code, 0);

    const fs::path images_time = work_ / "ex" / side["passes"][0]["image"].get<std::string>();
    const auto keep_older = [&] {  // the edited sidecar must stay older than the images
        const auto t = fs::last_write_time(images_time);
        fs::last_write_time(sidecar, t - std::chrono::seconds(10));
    };
    json j = side;
    j["scale"] = 1e308;
    spit(sidecar, j.dump());
    keep_older();
    r = shadeval({"readback", "ex", "-o", "big.exr"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "past float32's range")) << r.err;
    EXPECT_FALSE(fs::exists(work_ / "big.exr"));
    j = side;
    j["format"] = 5;
    spit(sidecar, j.dump());
    keep_older();
    r = shadeval({"readback", "ex", "-o", "f.exr"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "\"format\" is not \"shadeval-povray-export/1\" (got 5)")) << r.err;
    EXPECT_FALSE(contains(r.err, "internal error")) << r.err;
}

// An export into a folder holding an earlier export of the same scene: the earlier export's
// renders (POV-Ray pass images named in its NAME.shadeval.json, Blender's NAME.blend beside
// a NAME.py shadeval wrote) are removed, so none looks current; the user's files, other
// scenes' exports and folders stay. Before, every old pass image was left behind.
TEST_F(FaultTest, ExportRemovesTheEarlierExportsRendersOnly) {
    json scene = small_scene("again");
    scene["lights"] =
        json::array({{{"type", "directional"}, {"direction", {0, -1, -1}}, {"shadows", true}},
                     {{"type", "directional"}, {"direction", {1, -1, -1}}, {"shadows", false}}});
    scene_file("two.json", scene);
    Run r = shadeval({"export", "two.json", "--to", "povray", "-o", "ex"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json side = json::parse(read_text(work_ / "ex" / "again.shadeval.json"));
    ASSERT_EQ(side["passes"].size(), 2u);
    for (const auto& p : side["passes"]) spit(work_ / "ex" / p["image"].get<std::string>(), "old");
    spit(work_ / "ex" / "notes.txt", "mine");
    spit(work_ / "ex" / "again.png", "mine too: no earlier export named it");
    fs::create_directories(work_ / "ex" / "again1.png.d");
    scene_file("other.json", small_scene("other"));
    ASSERT_EQ(shadeval({"export", "other.json", "--to", "povray", "-o", "ex"}).exit_code, 0);
    spit(work_ / "ex" / "other.png", "other scene's render");

    scene["lights"][1]["shadows"] = true;  // one pass now: again.png
    scene_file("one.json", scene);
    r = shadeval({"export", "one.json", "--to", "povray", "-o", "ex"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const auto& p : side["passes"])
        EXPECT_FALSE(fs::exists(work_ / "ex" / p["image"].get<std::string>())) << p;
    EXPECT_EQ(read_text(work_ / "ex" / "notes.txt"), "mine");
    EXPECT_TRUE(fs::exists(work_ / "ex" / "again.png"));
    EXPECT_TRUE(fs::is_directory(work_ / "ex" / "again1.png.d"));
    EXPECT_EQ(read_text(work_ / "ex" / "other.png"), "other scene's render");
    EXPECT_TRUE(fs::exists(work_ / "ex" / "other.pov"));
    // Exported again with one pass: that export's render, again.png, is now stale.
    r = shadeval({"export", "one.json", "--to", "povray", "-o", "ex"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_FALSE(fs::exists(work_ / "ex" / "again.png"));
    // A forged sidecar naming files outside the folder reaches nothing.
    json forged = json::parse(read_text(work_ / "ex" / "again.shadeval.json"));
    forged["passes"][0]["image"] = "../two.json";
    spit(work_ / "ex" / "again.shadeval.json", forged.dump());
    ASSERT_EQ(shadeval({"export", "one.json", "--to", "povray", "-o", "ex"}).exit_code, 0);
    EXPECT_TRUE(fs::exists(work_ / "two.json"));

    // Blender: the script's default NAME.blend goes with the script it came from.
    ASSERT_EQ(shadeval({"export", "one.json", "--to", "blender", "-o", "bl"}).exit_code, 0);
    spit(work_ / "bl" / "again.blend", "old scene");
    ASSERT_EQ(shadeval({"export", "one.json", "--to", "blender", "-o", "bl"}).exit_code, 0);
    EXPECT_FALSE(fs::exists(work_ / "bl" / "again.blend"));
    spit(work_ / "bl2" / "again.py", "# my own script\n");
    spit(work_ / "bl2" / "again.blend", "my own file");
    ASSERT_EQ(shadeval({"export", "one.json", "--to", "blender", "-o", "bl2"}).exit_code, 0);
    EXPECT_EQ(read_text(work_ / "bl2" / "again.blend"), "my own file");
}

// Every write failure says why; a device or FIFO is never replaced by an output.
TEST_F(FaultTest, WriteFailuresSayWhyAndSpareDevices) {
    // Noise: a heat map of a few hundred KB, well over the file size limit below.
    write_image(work_ / "a.exr", 320, 240, noise);
    write_image(work_ / "b.exr", 320, 240, [](size_t p, size_t c) { return noise(p, c) * 0.5f; });
    make_fifo(work_ / "fifo.png");
    Run r = shadeval({"compare", "a.exr", "b.exr", "--heatmap", "fifo.png"}, {.timeout_s = 60});
    EXPECT_NE(r.exit_code, 0) << r.err;
    EXPECT_TRUE(contains(r.err, "fifo.png: cannot write the file: it is a FIFO")) << r.err;
    struct stat st {};
    ASSERT_EQ(::lstat((work_ / "fifo.png").c_str(), &st), 0);
    EXPECT_TRUE(S_ISFIFO(st.st_mode)) << "the FIFO is still there";
    // A PNG cut short by the file size limit: the reason is named, never "".
    r = shadeval({"compare", "a.exr", "b.exr", "--heatmap", "out/h.png"},
                 {.max_file_bytes = 512, .ignore_sigxfsz = true});
    // (Before, the PNG writer missed the failed fwrite: a truncated h.png, and no error.)
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "out/h.png: cannot write the file: File too large")) << r.err;
    EXPECT_EQ(listing(work_ / "out"), std::set<std::string>{});
}

// A path that is not a regular file says what it is.
TEST_F(FaultTest, InputNonRegularFilesSayWhatTheyAre) {
    json j = small_scene("fifo");
    j["objects"] = json::parse(R"([{"type": "mesh", "file": "m.obj", "material": "m"}])");
    scene_file("scene.json", j);
    make_fifo(work_ / "m.obj");
    Run r = shadeval({"render", "scene.json", "-o", "out/o.exr"}, {.timeout_s = 60});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "is a FIFO; expected a regular file")) << r.err;
    EXPECT_FALSE(contains(r.err, "file not found")) << r.err;
    r = shadeval({"validate", "/dev/zero", "--renderers", "reference", "--out", "rep"},
                 {.timeout_s = 60});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "/dev/zero: is a character device")) << r.err;
    EXPECT_FALSE(contains(r.err, "no such scene")) << r.err;
}

// A NUL inside objects[].file is refused, and the message shows it escaped with what follows.
TEST_F(FaultTest, InputNulInAnObjPathIsEscaped) {
    json j = small_scene("nul");
    j["objects"] = json::array(
        {{{"type", "mesh"}, {"file", std::string("a\0b-after-nul.obj", 17)}, {"material", "m"}}});
    scene_file("scene.json", j);
    spit(work_ / "a", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const Run r = shadeval({"render", "scene.json", "-o", "out/o.exr"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "objects[0].file: the path contains a NUL byte")) << r.err;
    EXPECT_TRUE(contains(r.err, "a\\u0000b-after-nul.obj")) << r.err;
}

// Option values are printed as given: 100.0000001 is not "100", 1e-320 not out of (0, 1e6].
TEST_F(FaultTest, LimitOptionValuesArePrintedAsGiven) {
    write_image(work_ / "a.exr", 4, 4, noise);
    Run r = shadeval({"compare", "a.exr", "a.exr", "--failpercent", "100.0000001"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "got 100.0000001")) << r.err;
    scene_file("scene.json", small_scene("denormal"));
    r = shadeval(
        {"render", "scene.json", "--renderer", "povray", "--timeout", "1e-320", "-o", "out/o.exr"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "expected a finite number in [0.001, 1e+06], got 1e-320")) << r.err;
}

// The renderer's --version probe runs under --timeout (at most 60 s), not a fixed 10 s.
TEST_F(FaultTest, VersionProbeFollowsTheTimeout) {
    scene_file("scene.json", small_scene("version"));
    const Run r = shadeval({"validate", "scene.json", "--renderers", "reference,povray", "--povray",
                            fake("povray", "hang").string(), "--timeout", "1", "--out", "rep"});
    EXPECT_EQ(r.exit_code, 3) << r.err;
    const json rep = json::parse(read_text(work_ / "rep" / "report.json"));
    const std::string version = rep["provenance"]["povray"].get<std::string>();
    EXPECT_TRUE(contains(version, "timed out") && contains(version, "after 1 s")) << version;
}

// Folder-level problems are named with the folder and found before the first render.
TEST_F(FaultTest, FolderProblemsAreNamedBeforeTheFirstRender) {
    scene_file("scene.json", small_scene("folders"));
    // An --out that cannot take files: the folder is named, not the lock file.
    Run r = shadeval({"validate", "scene.json", "--renderers", "reference", "--out", "/proc"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "cannot write /proc: ")) << r.err;
    EXPECT_FALSE(contains(r.err, ".shadeval-lock")) << r.err;
    // TMPDIR missing: refused before the reference is rendered, no report.
    r = shadeval({"validate", "scene.json", "--renderers", "reference,povray", "--povray",
                  fake("povray", "good").string(), "--out", "rep"},
                 {.env = {{"TMPDIR", (work_ / "no-such-tmp").string()}}});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(
        r.err, "TMPDIR=" + (work_ / "no-such-tmp").string() + ": No such file or directory"))
        << r.err;
    EXPECT_FALSE(fs::exists(work_ / "rep" / "report.json"));
    EXPECT_FALSE(contains(r.err, "[1/1]")) << "nothing rendered: " << r.err;
    // TMPDIR="" is unset: /tmp.
    for (const std::vector<std::string>& args :
         {std::vector<std::string>{"validate", "scene.json", "--renderers", "reference,povray",
                                   "--povray", fake("povray", "good").string(), "--out", "rep"},
          std::vector<std::string>{"render", "scene.json", "--renderer", "povray", "--povray",
                                   fake("povray", "good").string(), "-o", "out/o.exr"}}) {
        r = test::run_shadeval(args, {.cwd = work_, .env = {{"TMPDIR", ""}}});
        // (The stand-in's image is noise: validate judges it a fail, exit 1.)
        EXPECT_EQ(r.exit_code, args[0] == "validate" ? 1 : 0) << args[0] << ": " << r.err;
        EXPECT_FALSE(contains(r.err, "temporary folder")) << r.err;
    }
    // --baseline FILE: a clear message, not a filesystem exception.
    spit(work_ / "base.txt", "not a folder");
    r = shadeval({"validate", "scene.json", "--renderers", "reference", "--baseline", "base.txt",
                  "--update-baseline", "--out", "rep"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "--baseline base.txt: is a regular file; expected a folder"))
        << r.err;
    EXPECT_FALSE(contains(r.err, "filesystem error")) << r.err;
}

// An entry whose image cannot be read where it stands (here a folder in its place, beside no
// meta.json) is not served and does not block the new one: the render is staged and the
// broken entry moved aside (validate/cache_store.h), so the row passes on a fresh render
// and the entry left behind verifies. (A write that fails in the staging folder is the
// row's error for every renderer: the image is the file the report links.)
TEST_F(FaultTest, CacheEntryInTheWayIsReplacedNotServed) {
    scene_file("scene.json", small_scene("cachewrite"));
    const std::vector<std::string> cmd = {"validate",    "scene.json",
                                          "--renderers", "reference,povray",
                                          "--povray",    fake("povray", "good").string(),
                                          "--out",       "rep"};
    Run r = shadeval(cmd);
    ASSERT_LE(r.exit_code, 1) << r.err;
    fs::path entry;
    for (const auto& e : fs::directory_iterator(work_ / "rep" / "cache"))
        if (e.path().filename().string().rfind("povray-", 0) == 0) entry = e.path();
    ASSERT_FALSE(entry.empty());
    fs::remove(entry / "meta.json");
    fs::remove(entry / "image.exr");
    fs::create_directories(entry / "image.exr");
    r = shadeval(cmd);
    EXPECT_LE(r.exit_code, 1) << r.err;
    const json rep = json::parse(read_text(work_ / "rep" / "report.json"));
    const json& row = rep["scenes"][0]["results"][1];
    EXPECT_NE(row["status"], "error") << row.dump(2);
    EXPECT_FALSE(row["cached"].get<bool>()) << row;
    EXPECT_TRUE(fs::is_regular_file(entry / "image.exr"));
    EXPECT_TRUE(fs::is_regular_file(entry / "meta.json"));
}

// POV-Ray's own INI file ($HOME/.povray/3.7/povray.ini here) is part of its cache key: an
// edit that changes the image is rendered again, never served from the cache.
TEST_F(FaultTest, CacheKeyHasPovraysIniFile) {
    scene_file("scene.json", small_scene("ini"));
    const fs::path ini = work_ / "home" / ".povray" / "3.7" / "povray.ini";
    spit(ini, "Library_Path=\"/usr/share/povray-3.7/include\"\n");
    const test::RunOptions home{.env = {{"HOME", (work_ / "home").string()}}};
    const std::vector<std::string> cmd = {"validate",         "scene.json", "--renderers",
                                          "reference,povray", "--out",      "rep"};
    auto row = [&] {
        return json::parse(read_text(work_ / "rep" / "report.json"))["scenes"][0]["results"][1];
    };
    Run r = shadeval(cmd, home);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = shadeval(cmd, home);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(row()["cached"].get<bool>());
    // Quality 0: only the pigments' colours, no lighting. Rendered again (and judged).
    spit(ini, "Library_Path=\"/usr/share/povray-3.7/include\"\nQuality=0\n");
    r = shadeval(cmd, home);
    EXPECT_FALSE(row()["cached"].get<bool>()) << row().dump(2);
    EXPECT_EQ(r.exit_code, 1) << "the INI changes the image: " << r.err;
}

// --- a second fault probe ------------------------------------------------------------------

// Radiance past float32's range (an inverse-square light 1e-4 from the surface; the loader's
// bound cannot see how close a surface comes) made `render` write an EXR of Inf with exit 0,
// where validate called it an error. Now nothing is written and the exit is 2.
TEST_F(FaultTest, ProbeRenderRefusesNonfiniteOutput) {
    json s = small_scene("infpix");
    s["camera"] = {{"type", "orthographic"},
                   {"position", {0, 0, 5}},
                   {"look_at", {0, 0, 0}},
                   {"height", 0.01}};
    s["lights"].push_back({{"type", "point"},
                           {"position", {0, 0, 1.0001}},
                           {"falloff", "inverse_square"},
                           {"intensity", 1.5e37}});
    scene_file("scene.json", s);
    for (const char* precision : {"double", "float"}) {
        const Run r = shadeval({"render", "scene.json", "-o", "out/inf.exr", "--png", "out/inf.png",
                                "--precision", precision});
        EXPECT_EQ(r.exit_code, 2) << precision << r.err;
        EXPECT_TRUE(contains(r.err, "NaN/Inf values")) << r.err;
        EXPECT_FALSE(fs::exists(work_ / "out" / "inf.exr")) << precision;
        EXPECT_FALSE(fs::exists(work_ / "out" / "inf.png")) << precision;
    }
}

// A mask that marks every pixel an edge (a 2 x 2 image: every pixel touches the border)
// left `compare` nothing to judge, and it said PASS even for an all-NaN image; and NaN on
// the edges was not counted at all.
TEST_F(FaultTest, ProbeCompareOfNoInteriorPixelFails) {
    json s = small_scene("tiny");
    s["image"] = {{"width", 2}, {"height", 2}};
    scene_file("scene.json", s);
    ASSERT_EQ(shadeval({"render", "scene.json", "-o", "a.exr"}).exit_code, 0);
    write_image(work_ / "nan.exr", 2, 2,
                [](size_t, size_t) { return std::numeric_limits<float>::quiet_NaN(); });
    Run r = shadeval({"compare", "a.exr", "a.exr", "--mask", "a.aux.exr"});
    EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
    EXPECT_TRUE(contains(r.out, "no interior pixel")) << r.out;
    r = shadeval({"compare", "a.exr", "nan.exr", "--mask", "a.aux.exr", "--json"});
    EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
    const json j = json::parse(r.out);
    EXPECT_FALSE(j["pass"].get<bool>());
    EXPECT_EQ(j["nonfinite_pixels"], 4);
    // Without the mask the exact copy is judged on its 4 pixels, and passes.
    EXPECT_EQ(shadeval({"compare", "a.exr", "a.exr"}).exit_code, 0);
}

// A render killed between writing its temporary and renaming it (SIGKILL) left
// ".o.tmp<pid>-0.exr" beside the output for ever; the next write of the same file removes
// those of writers that are gone, and keeps a live writer's.
TEST_F(FaultTest, ProbeDeadWritersTemporariesAreSwept) {
    scene_file("scene.json", small_scene("sweep"));
    const pid_t child = ::fork();
    if (child == 0) ::_exit(0);
    ASSERT_GT(child, 0);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);  // a pid that is gone
    fs::create_directories(work_ / "out");
    const fs::path dead = work_ / "out" / fmt::format(".o.tmp{}-0.exr", child);
    const fs::path dead_aux = work_ / "out" / fmt::format(".o.aux.tmp{}-3.exr", child);
    const fs::path live = work_ / "out" / fmt::format(".o.tmp{}-0.exr", ::getpid());
    const fs::path other = work_ / "out" / fmt::format(".p.tmp{}-0.exr", child);
    for (const auto& p : {dead, dead_aux, live, other}) spit(p, "partial");
    const Run r = shadeval({"render", "scene.json", "-o", "out/o.exr"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_FALSE(fs::exists(dead));
    EXPECT_FALSE(fs::exists(dead_aux));
    EXPECT_TRUE(fs::exists(live)) << "a live writer's temporary is kept";
    EXPECT_TRUE(fs::exists(other)) << "another file's temporaries are not this write's business";
}

// Option values the probe found taken: --png naming the EXR itself (or any extension), a
// stress --scale of 1e300 (std::bad_alloc, "internal error"), a --seed of -1 or past 2^64
// (wrapped to 2^64 - 1), and --pov-aa's message for the reference naming Blender.
TEST_F(FaultTest, ProbeOptionValues) {
    scene_file("scene.json", small_scene("opts"));
    struct Case {
        std::vector<std::string> args;
        std::string message;
    };
    const std::vector<Case> cases = {
        {{"render", "scene.json", "-o", "out/w.exr", "--png", "out/w.exr"},
         "--png must name a .png file"},
        {{"render", "scene.json", "-o", "out/w.exr", "--png", "out/w.tif"},
         "--png must name a .png file, got out/w.tif"},
        {{"render", "scene.json", "-o", "out/w.exr", "--pov-aa", "0.3"},
         "--pov-aa does not apply to the reference renderer (it is for --renderer povray)"},
        {{"bench", "scene.json", "--out", "b", "--renderers", "reference", "--spp", ""},
         "--spp '': expected a comma-separated list of values with none empty"},
        {{"bench", "scene.json", "--out", "b", "--renderers", "reference", "--spp", "1,,4"},
         "--spp '1,,4': expected a comma-separated list of values with none empty"},
        {{"bench", "scene.json", "--out", "b", "--renderers", "reference", "--spp", "1,1"},
         "one appears twice"},
        {{"bench", "scene.json", "--out", "b", "--renderers", "reference", "--precisions", ""},
         "--precisions '': expected a comma-separated list"},
        {{"bench", "scene.json", "--out", "b", "--renderers", "reference", "--runs", "1000000000"},
         "--runs must be in 1..1000, got 1000000000"},
        {{"validate", "scene.json", "--out", "v", "--renderers", ""}, "--renderers is empty"},
        {{"stress", "--out", "st", "--renderers", "reference", "--scale", "1e300"},
         "--scale must be > 0 and <= 100, got 1e+300"},
        {{"stress", "--out", "st", "--renderers", "reference", "--seed", "-1"},
         "--seed must be a whole number from 0 to 18446744073709551615, got '-1'"},
        {{"stress", "--out", "st", "--renderers", "reference", "--seed", "99999999999999999999999"},
         "--seed must be a whole number"},
    };
    for (const auto& c : cases) {
        const Run r = shadeval(c.args);
        EXPECT_EQ(r.exit_code, 2) << c.args.back() << ": " << r.err;
        EXPECT_TRUE(contains(r.err, c.message)) << r.err;
        EXPECT_FALSE(contains(r.err, "internal error")) << r.err;
    }
    EXPECT_FALSE(fs::exists(work_ / "out" / "w.exr"));
    EXPECT_FALSE(fs::exists(work_ / "st")) << "refused before the folder is made";
    EXPECT_FALSE(fs::exists(work_ / "b" / "bench.json"));
    // The .png preview beside the EXR is still fine.
    EXPECT_EQ(shadeval({"render", "scene.json", "-o", "out/w.exr", "--png", "out/w.png"}).exit_code,
              0);
}

// compare read the first part of an EXR and its first three channels whatever they were
// named, and OpenImageIO's PFM reader filled a truncated file: each passed against a
// matching image. Now each is an input error naming the file.
TEST_F(FaultTest, ProbeCompareRefusesOtherChannelsPartsAndTruncatedPfm) {
    const auto value = [](size_t p, size_t c) { return 0.1f * float(c + 1) + 0.01f * float(p); };
    write_image(work_ / "a.exr", 8, 4, value);
    {  // X, Y, Z channels with the same values
        OIIO::ImageSpec spec(8, 4, 3, OIIO::TypeDesc::FLOAT);
        spec.channelnames = {"X", "Y", "Z"};
        std::vector<float> px(8 * 4 * 3);
        for (size_t i = 0; i < px.size(); ++i) px[i] = value(i / 3, i % 3);
        auto out = OIIO::ImageOutput::create("xyz.exr");
        const std::string f = (work_ / "xyz.exr").string();
        ASSERT_TRUE(out && out->open(f, spec) &&
                    out->write_image(OIIO::TypeDesc::FLOAT, px.data()) && out->close());
        // Two parts, the first equal to a.exr.
        OIIO::ImageSpec rgb(8, 4, 3, OIIO::TypeDesc::FLOAT);
        rgb.channelnames = {"R", "G", "B"};
        OIIO::ImageSpec specs[2] = {rgb, rgb};
        specs[0].attribute("name", "one");
        specs[1].attribute("name", "two");
        const std::string two = (work_ / "two.exr").string();
        auto multi = OIIO::ImageOutput::create("two.exr");
        ASSERT_TRUE(multi && multi->supports("multiimage"));
        ASSERT_TRUE(multi->open(two, 2, specs) &&
                    multi->write_image(OIIO::TypeDesc::FLOAT, px.data()) &&
                    multi->open(two, specs[1], OIIO::ImageOutput::AppendSubimage) &&
                    multi->write_image(OIIO::TypeDesc::FLOAT, px.data()) && multi->close())
            << multi->geterror();
    }
    // PFM by hand: "PF", the size, a negative scale (little-endian), rows bottom to top.
    std::string whole = "PF\n8 4\n-1.0\n";
    for (int y = 3; y >= 0; --y)
        for (int x = 0; x < 8; ++x)
            for (size_t c = 0; c < 3; ++c) {
                const float f = value(size_t(y * 8 + x), c);
                whole.append(reinterpret_cast<const char*>(&f), sizeof f);
            }
    spit(work_ / "a.pfm", whole);
    spit(work_ / "cut.pfm", whole.substr(0, whole.size() - 40));
    ASSERT_EQ(shadeval({"compare", "a.exr", "a.pfm"}).exit_code, 0) << "the whole PFM matches";
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"xyz.exr", "channel 1 is 'X'; expected R, G and B"},
        {"two.exr", "holds more than one image"},
        {"cut.pfm", "truncated"},
    };
    for (const auto& [file, message] : cases) {
        const Run r = shadeval({"compare", "a.exr", file});
        EXPECT_EQ(r.exit_code, 2) << file << ": " << r.out << r.err;
        EXPECT_TRUE(contains(r.err, file) && contains(r.err, message)) << r.err;
    }
}

}  // namespace
}  // namespace shadeval
