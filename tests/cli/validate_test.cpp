// `shadeval validate` end to end with the real binary: report.json content, the render
// cache, the regression gate against baselines, and a missing renderer reported as an error.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "tests/test_util.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

using CliRun = test::RunResult;

CliRun shadeval(const std::vector<std::string>& args, const fs::path& dir) {
    return test::run_shadeval(args, {.cwd = dir});
}

std::string scene(const std::string& name, double ks) {
    return R"({"format": "shadeval-scene/1", "name": ")" + name + R"(",
      "description": "validate test",
      "image": {"width": 48, "height": 36},
      "camera": {"type": "perspective", "position": [0, 1, 4], "look_at": [0, 0, 0], "fov_y": 45},
      "lights": [{"type": "point", "position": [2, 3, 2]}],
      "materials": {"m": {"kd": 0.6, "ks": )" +
           std::to_string(ks) + R"(, "shininess": 30}},
      "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"},
                  {"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"}]})";
}

class ValidateTest : public ::testing::Test {
  protected:
    void SetUp() override {
        char tmpl[] = "/tmp/shadeval-validate-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
        fs::create_directories(dir_ / "suite");
        write("suite/alpha.json", scene("alpha", 0.5));
        write("suite/beta.json", scene("beta", 0.3));
    }
    void TearDown() override { fs::remove_all(dir_); }
    void write(const std::string& rel, const std::string& text) {
        std::ofstream(dir_ / rel) << text;
    }
    json report(const std::string& out) {
        std::ifstream in(dir_ / out / "report.json");
        return json::parse(in);
    }
    fs::path dir_;
};

TEST_F(ValidateTest, ReferenceOnlyReportAndCache) {
    const CliRun first =
        shadeval({"validate", "suite", "--renderers", "reference", "--out", "rep"}, dir_);
    ASSERT_EQ(first.exit_code, 0) << first.err;
    const json r = report("rep");
    ASSERT_EQ(r["scenes"].size(), 2u);
    EXPECT_EQ(r["scenes"][0]["name"], "alpha");
    EXPECT_EQ(r["scenes"][1]["name"], "beta");
    EXPECT_EQ(r["scenes"][0]["results"][0]["renderer"], "reference");
    EXPECT_EQ(r["scenes"][0]["results"][0]["status"], "pass");
    EXPECT_FALSE(r["scenes"][0]["results"][0]["cached"].get<bool>());
    EXPECT_TRUE(fs::exists(dir_ / "rep" / "index.html"));
    EXPECT_TRUE(fs::exists(dir_ / "rep" / "img" / "alpha-reference.png"));
    // A second run of the unchanged suite renders nothing.
    const CliRun second =
        shadeval({"validate", "suite", "--renderers", "reference", "--out", "rep"}, dir_);
    ASSERT_EQ(second.exit_code, 0) << second.err;
    EXPECT_TRUE(report("rep")["scenes"][1]["results"][0]["cached"].get<bool>());
    // Changing a scene invalidates its render only.
    write("suite/beta.json", scene("beta", 0.31));
    shadeval({"validate", "suite", "--renderers", "reference", "--out", "rep"}, dir_);
    const json third = report("rep");
    EXPECT_TRUE(third["scenes"][0]["results"][0]["cached"].get<bool>());
    EXPECT_FALSE(third["scenes"][1]["results"][0]["cached"].get<bool>());
}

TEST_F(ValidateTest, RegressionGateCatchesAKsChangeOf002) {
    const CliRun update = shadeval({"validate", "suite", "--renderers", "reference", "--out", "rep",
                                    "--baseline", "base", "--update-baseline"},
                                   dir_);
    ASSERT_EQ(update.exit_code, 0) << update.err;
    ASSERT_TRUE(fs::exists(dir_ / "base" / "alpha.exr"));
    const CliRun same = shadeval(
        {"validate", "suite", "--renderers", "reference", "--out", "rep", "--baseline", "base"},
        dir_);
    EXPECT_EQ(same.exit_code, 0) << same.err;
    write("suite/alpha.json", scene("alpha", 0.52));
    const CliRun changed = shadeval(
        {"validate", "suite", "--renderers", "reference", "--out", "rep", "--baseline", "base"},
        dir_);
    EXPECT_EQ(changed.exit_code, 1) << changed.err;
    EXPECT_NE(changed.err.find("alpha baseline: fail"), std::string::npos) << changed.err;
    EXPECT_EQ(changed.err.find("beta baseline: fail"), std::string::npos) << changed.err;
    const json r = report("rep");
    const json& alpha = r["scenes"][0]["results"];
    bool found = false;
    for (const auto& res : alpha)
        if (res["renderer"] == "baseline") {
            found = true;
            EXPECT_EQ(res["status"], "fail");
            EXPECT_GT(res["metrics"]["all"]["max_abs"].get<double>(), 1e-3);
        }
    EXPECT_TRUE(found);
}

TEST_F(ValidateTest, MissingRendererIsAnErrorWithExitThree) {
    const CliRun r = shadeval({"validate", "suite/alpha.json", "--renderers", "reference,povray",
                               "--povray", "/nonexistent/povray", "--out", "rep"},
                              dir_);
    EXPECT_EQ(r.exit_code, 3) << r.err;
    const json j = report("rep");
    const json& res = j["scenes"][0]["results"];
    ASSERT_EQ(res.size(), 2u);
    EXPECT_EQ(res[1]["renderer"], "povray");
    EXPECT_EQ(res[1]["status"], "error");
    EXPECT_NE(res[1]["reason"].get<std::string>().find("not"), std::string::npos);
}

TEST_F(ValidateTest, BadInputsExitTwo) {
    EXPECT_EQ(shadeval({"validate", "nowhere", "--out", "rep"}, dir_).exit_code, 2);
    EXPECT_EQ(
        shadeval({"validate", "suite", "--renderers", "reference,nosuch", "--out", "rep"}, dir_)
            .exit_code,
        2);
    write("suite/broken.json", "{");
    const CliRun r =
        shadeval({"validate", "suite", "--renderers", "reference", "--out", "rep"}, dir_);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(report("rep")["scenes"].size(), 3u);  // the others are still reported
}

}  // namespace
}  // namespace shadeval

namespace shadeval {
namespace {

TEST_F(ValidateTest, CompareExitCodesAndJson) {
    ASSERT_EQ(shadeval({"render", "suite/alpha.json", "-o", "a.exr"}, dir_).exit_code, 0);
    ASSERT_EQ(shadeval({"render", "suite/beta.json", "-o", "b.exr"}, dir_).exit_code, 0);
    // Identical images: pass, SSIM 1, FLIP 0, PSNR null.
    const CliRun same = shadeval({"compare", "a.exr", "a.exr", "--json"}, dir_);
    ASSERT_EQ(same.exit_code, 0) << same.err;
    const json j = json::parse(same.out);
    for (const char* key : {"max_abs", "mean_abs", "rmse", "psnr", "ssim", "flip", "fail_fraction"})
        EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_EQ(j["max_abs"], 0.0);
    EXPECT_TRUE(j["psnr"].is_null());
    EXPECT_EQ(j["ssim"], 1.0);
    EXPECT_EQ(j["flip"], 0.0);
    // ks 0.5 vs 0.3: the highlight differs, so the default idiff-like gate fails (exit 1),
    // and passes with a generous threshold.
    const CliRun diff =
        shadeval({"compare", "a.exr", "b.exr", "--json", "--heatmap", "heat.png"}, dir_);
    EXPECT_EQ(diff.exit_code, 1) << diff.err;
    EXPECT_GT(json::parse(diff.out)["max_abs"].get<double>(), 0.01);
    EXPECT_TRUE(fs::exists(dir_ / "heat.png"));
    EXPECT_EQ(shadeval({"compare", "a.exr", "b.exr", "--fail", "10"}, dir_).exit_code, 0);
    // Interior pixels only, with the reference's aux image as the mask.
    const CliRun masked =
        shadeval({"compare", "a.exr", "b.exr", "--json", "--mask", "a.aux.exr"}, dir_);
    EXPECT_LT(json::parse(masked.out)["pixels"].get<int>(), 48 * 36);
    // Bad input: a missing file, a size mismatch.
    const CliRun missing = shadeval({"compare", "a.exr", "nothere.exr"}, dir_);
    EXPECT_EQ(missing.exit_code, 2);
    EXPECT_NE(missing.err.find("nothere.exr"), std::string::npos) << missing.err;
    write("suite/small.json", scene("small", 0.5));
    {
        std::string t = scene("small", 0.5);
        t.replace(t.find("\"width\": 48"), 11, "\"width\": 40");
        write("suite/small.json", t);
    }
    ASSERT_EQ(shadeval({"render", "suite/small.json", "-o", "s.exr"}, dir_).exit_code, 0);
    const CliRun mismatch = shadeval({"compare", "a.exr", "s.exr"}, dir_);
    EXPECT_EQ(mismatch.exit_code, 2);
    EXPECT_NE(mismatch.err.find("sizes differ"), std::string::npos) << mismatch.err;
}

}  // namespace
}  // namespace shadeval
