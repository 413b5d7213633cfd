// The bench as a library (validate/bench.h): the points a BenchSettings expands to, a small
// reference-only bench on a tiny scene, a missing renderer program, usage errors, and a
// wrong renderer (a stand-in `shadeval` whose renders are 1 % too bright) whose error is
// seen to be larger than the real renderer's: the error column can move.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/renderer_id.h"
#include "validate/bench.h"
#include "validate/bench_points.h"
#include "validate/bench_report.h"

#include "tests/test_util.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::read_text;
using test::shell_quote;

// --- the points -------------------------------------------------------------------------

std::vector<std::string> settings_of(const std::vector<BenchPoint>& points, RendererId id) {
    std::vector<std::string> out;
    for (const auto& p : points)
        if (p.renderer == id) out.push_back(p.setting);
    return out;
}

TEST(BenchRunPoints, ReferenceAndPovrayInTheirOrderWhateverTheSettingsOrder) {
    BenchSettings s;
    s.renderers = {RendererId::Povray, RendererId::Reference};
    s.precisions = {"double", "float"};
    s.spp = {1, 4, 64};
    s.pov_aa = {{0.3, 2}};
    const std::vector<BenchPoint> points = bench_points(s);
    // Reference: 2 precisions x (3 spp + adaptive at 4 and 64); POV-Ray: -A at 1 and 4 (64 >
    // 16) and one +AM2.
    ASSERT_EQ(points.size(), 10u + 3u);
    for (size_t i = 0; i < points.size(); ++i)
        EXPECT_EQ(points[i].renderer, i < 10 ? RendererId::Reference : RendererId::Povray) << i;
    EXPECT_EQ(settings_of(points, RendererId::Reference),
              (std::vector<std::string>{"double 1 spp", "double 4 spp", "double 4 spp adaptive",
                                        "double 64 spp", "double 64 spp adaptive", "float 1 spp",
                                        "float 4 spp", "float 4 spp adaptive", "float 64 spp",
                                        "float 64 spp adaptive"}));
    EXPECT_EQ(settings_of(points, RendererId::Povray),
              (std::vector<std::string>{"-A 1 spp", "-A 4 spp", "+AM2 +A0.3 +R2"}));
    EXPECT_EQ(points[2].render_args,
              (std::vector<std::string>{"--renderer", "reference", "--precision", "double", "--spp",
                                        "4", "--adaptive"}));
    EXPECT_EQ(points[12].render_args,
              (std::vector<std::string>{"--renderer", "povray", "--spp", "1", "--pov-aa",
                                        "0.29999999999999999:2"}));
    EXPECT_EQ(bench_family(points[2].renderer, points[2].params), "reference double adaptive");
    EXPECT_EQ(bench_family(points[7].renderer, points[7].params), "reference float adaptive");
    EXPECT_EQ(bench_family(points[10].renderer, points[10].params), "povray -A");
    EXPECT_EQ(bench_family(points[12].renderer, points[12].params), "povray adaptive (+AM2)");
}

TEST(BenchRunPoints, BlenderMatchedUpTo16SppAndPhysicalPerSampleCount) {
    BenchSettings s;
    s.renderers = {RendererId::BlenderPhysical, RendererId::Blender};
    s.precisions = {"double"};  // reference only: no points here
    s.spp = {1, 16, 64};
    s.physical_samples = {16, 256};
    const std::vector<BenchPoint> points = bench_points(s);
    ASSERT_EQ(points.size(), 4u);
    EXPECT_EQ(settings_of(points, RendererId::Blender),
              (std::vector<std::string>{"matched 1 spp", "matched 16 spp"}));
    EXPECT_EQ(settings_of(points, RendererId::BlenderPhysical),
              (std::vector<std::string>{"physical 16 samples", "physical 256 samples"}));
    EXPECT_EQ(points[3].render_args, (std::vector<std::string>{"--renderer", "blender-physical",
                                                               "--spp", "1", "--samples", "256"}));
    EXPECT_EQ(bench_family(points[0].renderer, points[0].params), "blender matched");
    EXPECT_EQ(bench_family(points[3].renderer, points[3].params), "blender physical");
    EXPECT_TRUE(bench_points({}).empty());
}

// --- whole benches ----------------------------------------------------------------------

// A sphere on a plane (silhouette and shadow edges), tiny: a process per point stays cheap.
std::string tiny_scene(double brightness) {
    const double b = brightness;
    return R"({
  "format": "shadeval-scene/1",
  "name": "bench-tiny",
  "image": {"width": 32, "height": 24, "samples_per_pixel": 1},
  "camera": {"type": "perspective", "position": [0, 0.5, 5], "look_at": [0, 0, 0], "fov_y": 40},
  "background": [)" +
           std::to_string(0.25 * b) + ", " + std::to_string(0.5 * b) + ", " +
           std::to_string(0.75 * b) + R"(],
  "lights": [{"type": "directional", "direction": [-0.5, -1, -1], "intensity": )" +
           std::to_string(b) + R"(}],
  "materials": {"m": {"ks": 0.5, "shininess": 20}},
  "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"},
              {"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"}]
})";
}

class BenchRun : public ::testing::Test {
  protected:
    fs::path dir_;
    std::vector<std::string> progress_;

    void SetUp() override {
        std::string tmpl = (fs::temp_directory_path() / "shadeval-bench-run-XXXXXX").string();
        if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
        dir_ = tmpl;
        std::ofstream(dir_ / "tiny.json") << tiny_scene(1.0);
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }

    // Reference, double, the given spp, one run, a 16 spp truth, no in-process timings.
    BenchOptions Options(const std::string& out, std::vector<int> spp) const {
        BenchOptions o;
        o.scenes = {dir_ / "tiny.json"};
        o.out = dir_ / out;
        o.settings.renderers = {RendererId::Reference};
        o.settings.precisions = {"double"};
        o.settings.spp = std::move(spp);
        o.runs = 1;
        o.threads = 2;
        o.truth_spp = 16;
        o.optimisations = false;
        o.shadeval = SHADEVAL_BINARY;
        return o;
    }
    BenchResult Run(const BenchOptions& o) {
        return run_bench(o, [this](const std::string& line) { progress_.push_back(line); });
    }
    const BenchPointResult& Point(const BenchResult& r, const std::string& setting) const {
        for (const auto& p : r.points)
            if (p.point.setting == setting) return p;
        throw std::runtime_error("no point " + setting);
    }
};

bool finite_errors(const BenchErrors& e) {
    return std::isfinite(e.rmse) && std::isfinite(e.flip) && std::isfinite(e.rmse_interior) &&
           std::isfinite(e.flip_interior) && std::isfinite(e.max_abs);
}

TEST_F(BenchRun, ReferenceOnlyOnATinySceneGivesFiniteTimesAndConvergingErrors) {
    const BenchResult r = Run(Options("out", {1, 4}));
    ASSERT_EQ(r.error, "");
    EXPECT_EQ(r.exit_code, kExitOk);
    ASSERT_EQ(r.points.size(), 3u);  // 1, 4, 4 adaptive
    for (const auto& p : r.points) {
        EXPECT_EQ(p.error, "") << p.point.setting;
        EXPECT_EQ(p.scene, "bench-tiny");
        ASSERT_EQ(p.times.size(), 1u);
        EXPECT_TRUE(std::isfinite(p.time_s) && p.time_s > 0.0) << p.time_s;
        EXPECT_TRUE(finite_errors(p.errors)) << p.point.setting;
        EXPECT_GT(p.errors.rmse, 0.0);  // a 16 spp truth: a different grid
    }
    const BenchPointResult &e1 = Point(r, "double 1 spp"), &e4 = Point(r, "double 4 spp");
    EXPECT_LE(e4.errors.rmse, e1.errors.rmse);
    EXPECT_LE(e4.errors.flip, e1.errors.flip);

    // The JSON holds the same numbers, and the outputs are written.
    ASSERT_EQ(r.json["runs"].size(), 3u);
    for (size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(r.json["runs"][i]["setting"], r.points[i].point.setting);
        EXPECT_EQ(r.json["runs"][i]["renderer"], "reference");
        EXPECT_EQ(r.json["runs"][i]["rmse"].get<double>(), r.points[i].errors.rmse);
        EXPECT_EQ(r.json["runs"][i]["time_s"].get<double>(), r.points[i].time_s);
    }
    EXPECT_EQ(r.json["scenes"][0]["ground_truth"]["spp"], 16);
    EXPECT_EQ(json::parse(read_text(dir_ / "out" / "bench.json")), r.json);
    for (const char* f : {"bench.svg", "bench-section.html", "index.html"})
        EXPECT_TRUE(fs::exists(dir_ / "out" / f)) << f;
    // Progress came through the callback, one line per step.
    ASSERT_FALSE(progress_.empty());
    EXPECT_NE(progress_.front().find("ground truth"), std::string::npos) << progress_.front();
    EXPECT_EQ(std::count_if(progress_.begin(), progress_.end(),
                            [](const std::string& l) { return l.find("[run 1/1]") != l.npos; }),
              3);
    // The summary has a header and one line per point.
    const std::string summary = bench_summary(r.json);
    EXPECT_EQ(std::count(summary.begin(), summary.end(), '\n'), 4);

    // Replot: the same plot again from bench.json alone.
    const std::string svg = read_text(dir_ / "out" / "bench.svg");
    fs::remove(dir_ / "out" / "bench.svg");
    const BenchResult again = replot_bench(dir_ / "out");
    EXPECT_EQ(again.error, "");
    EXPECT_EQ(again.exit_code, kExitOk);
    EXPECT_EQ(read_text(dir_ / "out" / "bench.svg"), svg);
}

TEST_F(BenchRun, AMissingRendererProgramIsAPointErrorAndExit3) {
    BenchOptions o = Options("out", {1});
    o.settings.renderers = {RendererId::Povray};
    o.povray = "/nonexistent/povray";
    const BenchResult r = Run(o);
    ASSERT_EQ(r.error, "");
    EXPECT_EQ(r.exit_code, kExitRendererFailed);
    ASSERT_EQ(r.points.size(), 1u);  // -A 1 spp
    EXPECT_EQ(r.points[0].point.renderer, RendererId::Povray);
    EXPECT_NE(r.points[0].error.find("--povray /nonexistent/povray: not found"), std::string::npos)
        << r.points[0].error;
    EXPECT_EQ(r.points[0].exit_code, kExitRendererFailed);
    EXPECT_TRUE(r.points[0].times.empty());
    EXPECT_TRUE(r.json["runs"][0]["time_s"].is_null());
    EXPECT_NE(r.json["runs"][0]["error"].get<std::string>().find("not found"), std::string::npos);
}

TEST_F(BenchRun, UsageErrorsAreExit2AndWriteNothing) {
    BenchOptions o = Options("out", {1});
    o.truth_spp = 15;  // not a square
    EXPECT_EQ(Run(o).exit_code, kExitUsageOrInput);
    o = Options("out", {1});
    o.runs = 0;
    EXPECT_EQ(Run(o).exit_code, kExitUsageOrInput);
    o = Options("out", {1});
    o.scenes = {dir_ / "missing.json"};
    const BenchResult missing = Run(o);
    EXPECT_EQ(missing.exit_code, kExitUsageOrInput);
    EXPECT_NE(missing.error, "");
    o = Options("out", {1});
    o.shadeval = dir_ / "no-such-shadeval";
    const BenchResult no_exe = Run(o);
    EXPECT_EQ(no_exe.exit_code, kExitUsageOrInput);
    EXPECT_NE(no_exe.error.find("no-such-shadeval"), std::string::npos) << no_exe.error;
    EXPECT_FALSE(fs::exists(dir_ / "out" / "bench.json"));
    EXPECT_EQ(replot_bench(dir_ / "nowhere").exit_code, kExitUsageOrInput);
}

TEST_F(BenchRun, ARenderOnePercentTooBrightHasTheLargerError) {
    // The stand-in shadeval renders the same scene with light and background 1 % brighter
    // (ka = 0: the whole image scales); the bench measures it against the real truth.
    std::ofstream(dir_ / "bright.json") << tiny_scene(1.01);
    const fs::path stand_in = dir_ / "bright-shadeval";
    std::ofstream(stand_in) << "#!/bin/sh\nif [ \"$1\" = render ]; then shift 2; exec "
                            << shell_quote(SHADEVAL_BINARY) << " render "
                            << shell_quote((dir_ / "bright.json").string()) << " \"$@\"; fi\nexec "
                            << shell_quote(SHADEVAL_BINARY) << " \"$@\"\n";
    fs::permissions(stand_in, fs::perms::owner_all);

    const BenchResult real = Run(Options("real", {4}));
    BenchOptions o = Options("bright", {4});
    o.shadeval = stand_in;
    const BenchResult bright = Run(o);
    ASSERT_EQ(real.exit_code, kExitOk) << real.error;
    ASSERT_EQ(bright.exit_code, kExitOk) << bright.error;
    const BenchErrors &e = Point(real, "double 4 spp").errors,
                      &b = Point(bright, "double 4 spp").errors;
    EXPECT_GT(b.rmse, e.rmse);
    // Inside objects the grids agree closely; there the 1 % dominates.
    EXPECT_GT(b.rmse_interior, 2.0 * e.rmse_interior);
    EXPECT_GT(b.max_abs, 0.0);
    EXPECT_EQ(bright.json["runs"][0]["rmse"].get<double>(), b.rmse);
}

}  // namespace
}  // namespace shadeval
