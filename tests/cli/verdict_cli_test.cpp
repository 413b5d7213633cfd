// Verdicts end to end with the real binary: a POV-Ray and a Blender wrapped to render every
// value 1 % too bright must fail; scene-name clashes, bad validation objects, NaN images and
// aux images are refused; a missing baseline is "new"; the report records its provenance.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "core/image_io.h"
#include "tests/test_util.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using test::read_text;

using CliResult = test::RunResult;

class ValidateVerdict : public ::testing::Test {
  protected:
    void SetUp() override {
        char tmpl[] = "/tmp/shadeval-verdict-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override { fs::remove_all(dir_); }

    CliResult shadeval(const std::vector<std::string>& args) const {
        return test::run_shadeval(args, {.cwd = dir_});
    }
    void write(const std::string& rel, const std::string& text, bool executable = false) const {
        fs::create_directories((dir_ / rel).parent_path());
        std::ofstream(dir_ / rel) << text;
        if (executable) fs::permissions(dir_ / rel, fs::perms::owner_all, fs::perm_options::add);
    }
    json report(const std::string& out) const {
        std::ifstream in(dir_ / out / "report.json");
        return json::parse(in);
    }
    static std::string suite(const std::string& name) {
        return std::string(SHADEVAL_SOURCE_DIR) + "/scenes/" + name + ".json";
    }
    // status of `renderer` in each scene of the report
    static std::vector<std::string> statuses(const json& r, const std::string& renderer) {
        std::vector<std::string> out;
        for (const auto& s : r["scenes"])
            for (const auto& x : s["results"])
                if (x["renderer"] == renderer) out.push_back(x["status"]);
        return out;
    }
    fs::path dir_;
};

std::string verdict_scene(const std::string& name, const std::string& extra = "") {
    return R"({"format": "shadeval-scene/1", "name": ")" + name + R"(",
      "image": {"width": 24, "height": 18},
      "camera": {"type": "perspective", "position": [0, 0, 4], "look_at": [0, 0, 0], "fov_y": 40},
      "lights": [{"type": "directional", "direction": [0, 0, -1]}],
      "materials": {"m": {"kd": 0.5}},
      "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}])" +
           extra + "}";
}

// The real renderers, wrapped to scale every value they write by 1.01.
const char* const kPovBright = R"(#!/bin/sh
povray "$@" || exit $?
for a in "$@"; do case "$a" in +O*) out="${a#+O}";; esac; done
[ -n "$out" ] && [ -f "$out" ] && oiiotool "$out" --mulc 1.01 -d uint16 -o "$out"
)";
// Blender: one-shot (--output FILE), or validate's job server (--serve 3): there every
// answer's image ("output": FILE) is brightened before the answer is passed on.
const char* const kBlenderBright = R"SH(#!/bin/sh
out=""; prev=""; serve=""
for a in "$@"; do [ "$prev" = "--output" ] && out="$a"; [ "$a" = "--serve" ] && serve=1; prev="$a"; done
if [ -z "$serve" ]; then
  blender "$@" || exit $?
  [ -n "$out" ] && [ -f "$out" ] && oiiotool "$out" --mulc 1.01 -d float -o "$out"
  exit 0
fi
blender "$@" 3>&1 1>&2 | while IFS= read -r line; do
  out=$(printf '%s\n' "$line" | sed -n 's/.*"output": "\([^"]*\)".*/\1/p')
  [ -n "$out" ] && [ -f "$out" ] && oiiotool "$out" --mulc 1.01 -d float -o "$out" >&2
  printf '%s\n' "$line" >&3
done
)SH";

TEST_F(ValidateVerdict, ScenesWithOneNameAreRefusedNamingBothFiles) {
    write("a/one.json", verdict_scene("same"));
    write("b/two.json", verdict_scene("same"));
    const CliResult r = shadeval(
        {"validate", "a/one.json", "b/two.json", "--renderers", "reference", "--out", "rep"});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("a/one.json and b/two.json both have the name 'same'"), std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "rep" / "report.json"));
}

TEST_F(ValidateVerdict, ABadValidationObjectIsAnInputError) {
    write("s.json", verdict_scene("s", R"(, "validation": {"povray": {"tolerence": 1e-3}})"));
    const CliResult r =
        shadeval({"validate", "s.json", "--renderers", "reference", "--out", "rep"});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("s.json: validation.povray.tolerence: unknown key"), std::string::npos)
        << r.err;
    // The scene's row is the error: nothing is judged with a gate the scene did not mean.
    EXPECT_EQ(report("rep")["scenes"][0]["results"][0]["status"], "error");
    // Renderers ignore the object (the format says so): render takes it as it is.
    write("t.json", verdict_scene("t", R"(, "validation": {"tolerance": "big", "notes": 1})"));
    EXPECT_EQ(shadeval({"render", "t.json", "-o", "t.exr"}).exit_code, 0);
    EXPECT_TRUE(fs::exists(dir_ / "t.exr"));
}

TEST_F(ValidateVerdict, UpdateBaselineWithoutBaselineIsAUsageError) {
    write("s.json", verdict_scene("s"));
    const CliResult r = shadeval(
        {"validate", "s.json", "--renderers", "reference", "--out", "rep", "--update-baseline"});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--update-baseline needs --baseline"), std::string::npos) << r.err;
    EXPECT_EQ(shadeval({"validate", "s.json", "--renderers", "reference", "--out", "rep",
                        "--baseline", "b", "--baseline-tolerance", "-1"})
                  .exit_code,
              2);
}

TEST_F(ValidateVerdict, OptionValuesAndOptionsThatDoNotApplyAreUsageErrors) {
    write("s.json", verdict_scene("s"));
    struct Case {
        const char *flag, *value, *message;
    };
    const Case cases[] = {
        {"--jobs", "0", "--jobs must be >= 1, got 0"},
        {"--timeout", "nan", "expected a finite number in [0.001, 1e+06], got nan"},
        {"--timeout", "0", "expected a finite number in [0.001, 1e+06], got 0"},
        {"--povray", "/x", "--povray applies only when --renderers includes povray"},
        {"--blender", "/x", "--blender applies only when --renderers includes blender"},
        {"--timeout", "5", "--timeout applies only to the external renderers"}};
    for (const auto& [flag, value, message] : cases) {
        const std::string option = std::string(flag) + " " + value;
        const CliResult r = shadeval(
            {"validate", "s.json", "--renderers", "reference", "--out", "rep", flag, value});
        EXPECT_EQ(r.exit_code, 2) << option;
        EXPECT_NE(r.err.find(message), std::string::npos) << option << ": " << r.err;
        EXPECT_FALSE(fs::exists(dir_ / "rep")) << option;
    }
}

TEST_F(ValidateVerdict, OneWriterPerReportFolder) {
    write("s.json", verdict_scene("s"));
    ASSERT_EQ(
        shadeval({"validate", "s.json", "--renderers", "reference", "--out", "rep"}).exit_code, 0);
    // The test holds the folder's lock (flock(2)), as a running validate would, while a second
    // validate into the same folder starts: refused, exit 2, the report left as it was.
    const std::string before = read_text(dir_ / "rep" / "report.json");
    const int lock =
        ::open((dir_ / "rep" / ".shadeval-lock").c_str(), O_RDONLY | O_CREAT | O_CLOEXEC, 0644);
    ASSERT_GE(lock, 0);
    ASSERT_EQ(::flock(lock, LOCK_EX), 0);
    const CliResult locked =
        shadeval({"validate", "s.json", "--renderers", "reference", "--out", "rep"});
    ::close(lock);
    EXPECT_EQ(locked.exit_code, 2);
    EXPECT_NE(locked.err.find("another validate is writing rep"), std::string::npos) << locked.err;
    EXPECT_EQ(read_text(dir_ / "rep" / "report.json"), before);
    // Once the lock is free, the folder is writable again.
    EXPECT_EQ(
        shadeval({"validate", "s.json", "--renderers", "reference", "--out", "rep"}).exit_code, 0);
}

TEST_F(ValidateVerdict, PicturesThatCannotBeWrittenAreRowErrors) {
    write("s.json", verdict_scene("s"));
    write("t.json", verdict_scene("t"));
    fs::create_directories(dir_ / "rep" / "img" / "s-reference.png");  // a folder in the way
    const CliResult r =
        shadeval({"validate", "s.json", "t.json", "--renderers", "reference", "--out", "rep"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    const json j = report("rep");
    EXPECT_EQ(j["scenes"][0]["results"][0]["status"], "error");
    EXPECT_NE(j["scenes"][0]["results"][0]["reason"].get<std::string>().find(
                  "cannot write the report's image"),
              std::string::npos);
    EXPECT_EQ(j["scenes"][1]["results"][0]["status"], "pass");  // the run went on
    // report.json and index.html carry one generation.
    const std::string gen = j["provenance"]["generation"];
    EXPECT_NE(read_text(dir_ / "rep" / "index.html")
                  .find("<meta name=shadeval-generation content=\"" + gen + "\">"),
              std::string::npos);
}

TEST_F(ValidateVerdict, ATamperedCacheEntryIsRenderedAgainWithAWarning) {
    write("s.json", verdict_scene("s"));
    ASSERT_EQ(
        shadeval({"validate", "s.json", "--renderers", "reference", "--out", "rep"}).exit_code, 0);
    size_t tampered = 0;
    for (const auto& e : fs::directory_iterator(dir_ / "rep" / "cache")) {
        if (e.path().filename().string().rfind("reference-", 0) != 0) continue;  // renders only
        std::ofstream(e.path() / "image.exr", std::ios::trunc) << "not an image";
        ++tampered;
    }
    ASSERT_EQ(tampered, 1u);
    const CliResult r =
        shadeval({"validate", "s.json", "--renderers", "reference", "--out", "rep"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("failed verification; rendering it again"), std::string::npos) << r.err;
    const json res = report("rep")["scenes"][0]["results"][0];
    EXPECT_EQ(res["status"], "pass");
    EXPECT_FALSE(res["cached"].get<bool>());
    // ... and the entry is whole again: the next run reuses it.
    ASSERT_EQ(
        shadeval({"validate", "s.json", "--renderers", "reference", "--out", "rep"}).exit_code, 0);
    EXPECT_TRUE(report("rep")["scenes"][0]["results"][0]["cached"].get<bool>());
}

TEST_F(ValidateVerdict, AnUnwritableCacheOrBaselineIsARowErrorNotAnAbort) {
    write("s.json", verdict_scene("s"));
    write("t.json", verdict_scene("t"));
    // A file where the cache folder should be (as root, permissions would not stop us).
    write("rep/cache", "not a folder");
    const CliResult r =
        shadeval({"validate", "s.json", "t.json", "--renderers", "reference", "--out", "rep"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
    const json j = report("rep");
    ASSERT_EQ(j["scenes"].size(), 2u);
    for (const auto& sc : j["scenes"]) {
        EXPECT_EQ(sc["results"][0]["status"], "error");
        EXPECT_NE(sc["results"][0]["reason"].get<std::string>().find("cannot create the cache"),
                  std::string::npos)
            << sc.dump();
    }
    // A baseline that cannot be written is an error too, never a silent exit 0.
    fs::create_directories(dir_ / "base" / "s.exr");  // a folder in its place
    const CliResult b = shadeval({"validate", "s.json", "--renderers", "reference", "--out", "rep2",
                                  "--baseline", "base", "--update-baseline"});
    EXPECT_EQ(b.exit_code, 2) << b.err;
    EXPECT_EQ(report("rep2")["scenes"][0]["results"][1]["status"], "error");
}

TEST_F(ValidateVerdict, AMissingBaselineIsNewWithTheCommandThatAddsIt) {
    write("s.json", verdict_scene("s"));
    fs::create_directories(dir_ / "base");
    const CliResult r = shadeval(
        {"validate", "s.json", "--renderers", "reference", "--out", "rep", "--baseline", "base"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const json j = report("rep");
    const json& res = j["scenes"][0]["results"];
    ASSERT_EQ(res.size(), 2u);
    EXPECT_EQ(res[1]["renderer"], "baseline");
    EXPECT_EQ(res[1]["status"], "new");
    EXPECT_NE(res[1]["reason"].get<std::string>().find("--update-baseline"), std::string::npos);
    EXPECT_EQ(j["summary"]["by_status"]["new"], 1);
}

// A mistyped baseline folder is an error, not a run where every scene is "new" and passes.
TEST_F(ValidateVerdict, AMissingBaselineFolderIsAnError) {
    write("s.json", verdict_scene("s"));
    const CliResult r = shadeval(
        {"validate", "s.json", "--renderers", "reference", "--out", "rep", "--baseline", "basse"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("--baseline basse: no such folder"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "rep" / "report.json"));
    // Writing them creates it.
    const CliResult w = shadeval({"validate", "s.json", "--renderers", "reference", "--out", "rep",
                                  "--baseline", "basse", "--update-baseline"});
    EXPECT_EQ(w.exit_code, 0) << w.err;
    EXPECT_TRUE(fs::is_regular_file(dir_ / "basse" / "s.exr"));
}

TEST_F(ValidateVerdict, TheReportRecordsItsProvenance) {
    write("s.json", verdict_scene("s"));
    ASSERT_EQ(
        shadeval({"validate", "s.json", "--renderers", "reference", "--out", "rep"}).exit_code, 0);
    const json p = report("rep")["provenance"];
    EXPECT_EQ(p["shadeval"], "0.1.0");
    EXPECT_FALSE(p["commit"].get<std::string>().empty());
    EXPECT_NE(p["command"].get<std::string>().find("validate s.json --renderers reference"),
              std::string::npos);
    EXPECT_EQ(p["date"].get<std::string>().size(), 20u);  // 2026-12-16T19:07:18Z
    EXPECT_TRUE(p["gates"].contains("povray"));
    EXPECT_NE(read_text(dir_ / "rep" / "index.html").find("provenance"), std::string::npos);
}

TEST_F(ValidateVerdict, CompareFailsOnNanPixelsAndRefusesAuxImages) {
    RgbImage a{16, 16, std::vector<float>(16 * 16 * 3, 0.25f)};
    RgbImage b = a;
    for (int y = 4; y < 8; ++y)
        for (int x = 4; x < 8; ++x)
            b.rgb[size_t(y * 16 + x) * 3] = std::numeric_limits<float>::quiet_NaN();
    RgbImage all_nan = a;
    for (float& v : all_nan.rgb) v = std::numeric_limits<float>::quiet_NaN();
    ASSERT_EQ(write_rgb_exr(dir_ / "a.exr", a), "");
    ASSERT_EQ(write_rgb_exr(dir_ / "b.exr", b), "");
    ASSERT_EQ(write_rgb_exr(dir_ / "nan.exr", all_nan), "");
    const CliResult patch = shadeval({"compare", "a.exr", "b.exr"});
    EXPECT_EQ(patch.exit_code, 1) << patch.out;
    EXPECT_NE(patch.out.find("16 NaN/Inf pixels"), std::string::npos) << patch.out;
    EXPECT_EQ(patch.out.find("nan"), std::string::npos) << patch.out;
    const CliResult whole =
        shadeval({"compare", "a.exr", "nan.exr", "--json", "--failpercent", "100"});
    EXPECT_EQ(whole.exit_code, 1) << whole.out;
    const json j = json::parse(whole.out);
    EXPECT_EQ(j["pass"], false);
    EXPECT_EQ(j["nonfinite_pixels"], 256);

    write("s.json", verdict_scene("s"));
    ASSERT_EQ(shadeval({"render", "s.json", "-o", "s.exr"}).exit_code, 0);
    const CliResult aux = shadeval({"compare", "s.exr", "s.aux.exr"});
    EXPECT_EQ(aux.exit_code, 2);
    EXPECT_NE(aux.err.find("aux image"), std::string::npos) << aux.err;
}

// The gates can fail: the real programs, 1 % too bright, fail on suite scenes, while the real
// programs pass or differ as named.
class PovVerdict : public ValidateVerdict {};
class BlenderVerdict : public ValidateVerdict {};

TEST_F(PovVerdict, OnePercentTooBrightFailsTheRealOnePasses) {
    write("povray-bright", kPovBright, true);
    const auto validate = [&](const std::vector<std::string>& options) {
        std::vector<std::string> args = {"validate", suite("phong-lobe"), suite("fresnel"),
                                         suite("point-falloff"), suite("boxes-and-samples")};
        args.insert(args.end(), options.begin(), options.end());
        return shadeval(args);
    };
    const CliResult bright = validate(
        {"--renderers", "reference,povray", "--povray", "./povray-bright", "--out", "bright"});
    EXPECT_EQ(bright.exit_code, 1) << bright.err;
    EXPECT_EQ(statuses(report("bright"), "povray"),
              (std::vector<std::string>{"fail", "fail", "fail", "fail"}))
        << bright.err;
    const CliResult real = validate({"--renderers", "reference,povray", "--out", "real"});
    EXPECT_EQ(real.exit_code, 0) << real.err;
    EXPECT_EQ(statuses(report("real"), "povray"),
              (std::vector<std::string>{"pass", "difference", "pass", "pass"}))
        << real.err;
}

TEST_F(PovVerdict, StressJudgesExternalRendersWithTheScopedGate) {
    const CliResult r =
        shadeval({"stress", "--scale", "0.01", "--renderers", "reference,povray", "--out", "st"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::ifstream in(dir_ / "st" / "stress.json");
    const json j = json::parse(in);
    size_t n = 0;
    for (const auto& s : j["external"]["povray"]["scenes"]) {
        ++n;
        const std::string name = s["scene"];
        if (name == "stress-eye-far-2e7") {  // the scene lies beyond POV-Ray's 1e7
            EXPECT_EQ(s["verdict"], "difference") << s.dump();
            bool far = false;
            for (const auto& d : s["scoped_differences"])
                far |= d["id"] == "far-geometry" && d["explained"].get<size_t>() > 0 &&
                       d["predicted"] == "unbounded";
            EXPECT_TRUE(far) << s.dump();
        } else {
            EXPECT_EQ(s["verdict"], "pass") << s.dump();
        }
    }
    EXPECT_GE(n, 5u);
}

TEST_F(BlenderVerdict, OnePercentTooBrightFailsTheRealOnePasses) {
    write("blender-bright", kBlenderBright, true);
    const auto validate = [&](const std::vector<std::string>& options) {
        std::vector<std::string> args = {"validate", suite("phong-lobe"), suite("plane-shadows")};
        args.insert(args.end(), options.begin(), options.end());
        return shadeval(args);
    };
    const CliResult bright = validate(
        {"--renderers", "reference,blender", "--blender", "./blender-bright", "--out", "bright"});
    EXPECT_EQ(bright.exit_code, 1) << bright.err;
    EXPECT_EQ(statuses(report("bright"), "blender"), (std::vector<std::string>{"fail", "fail"}))
        << bright.err;
    const CliResult real = validate({"--renderers", "reference,blender", "--out", "real"});
    EXPECT_EQ(real.exit_code, 0) << real.err;
    EXPECT_EQ(statuses(report("real"), "blender"), (std::vector<std::string>{"pass", "pass"}));
}

}  // namespace
}  // namespace shadeval
