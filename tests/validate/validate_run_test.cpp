// The validate pipeline called as a library (validate/run.h), not through the binary: a
// reference-only run and its report, the render cache, the regression gate against a
// baseline, a POV-Ray wrapped to render 1 % too bright, and a missing renderer.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "core/exit_codes.h"
#include "core/image_io.h"
#include "validate/run.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

class ValidateRun : public ::testing::Test {
  protected:
    void SetUp() override {
        char tmpl[] = "/tmp/shadeval-validate-run-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
        std::ofstream(dir_ / "ball.json") << R"({"format": "shadeval-scene/1", "name": "ball",
          "image": {"width": 48, "height": 36},
          "camera": {"type": "perspective", "position": [0, 0, 4], "look_at": [0, 0, 0],
                     "fov_y": 40},
          "lights": [{"type": "directional", "direction": [0, 0, -1]}],
          "materials": {"m": {"kd": 0.5}},
          "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}]})";
    }
    void TearDown() override { fs::remove_all(dir_); }

    ValidateOptions options(std::vector<RendererId> renderers) const {
        ValidateOptions o;
        o.inputs = {(dir_ / "ball.json").string()};
        o.out = (dir_ / "rep").string();
        o.renderers = std::move(renderers);
        o.suite_root = SHADEVAL_SOURCE_DIR;
        return o;
    }
    ValidateResult run(const ValidateOptions& o) {
        lines_.clear();
        return run_validation(o, [this](const std::string& line) { lines_.push_back(line); });
    }
    bool said(const std::string& text) const {
        for (const auto& l : lines_)
            if (l.find(text) != std::string::npos) return true;
        return false;
    }
    json report_file() const {
        std::ifstream in(dir_ / "rep" / "report.json");
        return json::parse(in);
    }
    // The row of `renderer` in the (only) scene.
    static const RendererResult* row(const ValidateResult& r, const std::string& renderer) {
        if (r.scenes.size() != 1) return nullptr;
        for (const auto& x : r.scenes[0].results)
            if (x.renderer == renderer) return &x;
        return nullptr;
    }
    std::string progress_text() const {
        std::string all;
        for (const auto& l : lines_) all += l + "\n";
        return all;
    }

    fs::path dir_;
    std::vector<std::string> lines_;
};

TEST_F(ValidateRun, ReferenceOnlyPassesAndWritesTheReport) {
    const ValidateResult r = run(options({RendererId::Reference}));
    EXPECT_EQ(r.exit_code, kExitOk) << r.error << progress_text();
    EXPECT_EQ(r.error, "");
    EXPECT_EQ(r.index_html, dir_ / "rep" / "index.html");
    EXPECT_TRUE(fs::exists(dir_ / "rep" / "index.html"));
    const RendererResult* ref = row(r, "reference");
    ASSERT_NE(ref, nullptr);
    EXPECT_EQ(ref->status, "pass");
    EXPECT_FALSE(ref->cached);
    EXPECT_TRUE(said("[1/1] ball reference: ")) << progress_text();
    // report.json on disk is the result's report.
    const json j = report_file();
    EXPECT_EQ(j, r.report);
    ASSERT_EQ(j["scenes"].size(), 1u);
    EXPECT_EQ(j["scenes"][0]["name"], "ball");
    EXPECT_EQ(j["scenes"][0]["results"][0]["renderer"], "reference");
    EXPECT_EQ(j["scenes"][0]["results"][0]["status"], "pass");
    EXPECT_EQ(j["summary"]["by_status"]["pass"], 1);
    EXPECT_EQ(j["provenance"]["shadeval"], "unknown");  // not given: the options' default
}

TEST_F(ValidateRun, ASecondRunReusesTheCachedReference) {
    ASSERT_EQ(run(options({RendererId::Reference})).exit_code, kExitOk) << progress_text();
    const ValidateResult again = run(options({RendererId::Reference}));
    EXPECT_EQ(again.exit_code, kExitOk) << again.error << progress_text();
    const RendererResult* ref = row(again, "reference");
    ASSERT_NE(ref, nullptr);
    EXPECT_TRUE(ref->cached);
    EXPECT_EQ(ref->status, "pass");
    EXPECT_TRUE(said("(cached)")) << progress_text();
    EXPECT_TRUE(report_file()["scenes"][0]["results"][0]["cached"].get<bool>());
}

TEST_F(ValidateRun, ABaselineOnePercentTooBrightFailsTheRegressionGate) {
    ValidateOptions o = options({RendererId::Reference});
    o.baseline = (dir_ / "baselines").string();
    o.update_baseline = true;
    const ValidateResult made = run(o);
    ASSERT_EQ(made.exit_code, kExitOk) << made.error << progress_text();
    ASSERT_NE(row(made, "baseline"), nullptr);
    EXPECT_EQ(row(made, "baseline")->status, "pass");
    EXPECT_NE(row(made, "baseline")->reason.find("baseline updated"), std::string::npos);

    // The unchanged baseline passes ...
    o.update_baseline = false;
    const ValidateResult same = run(o);
    EXPECT_EQ(same.exit_code, kExitOk) << progress_text();
    ASSERT_NE(row(same, "baseline"), nullptr);
    EXPECT_EQ(row(same, "baseline")->status, "pass");

    // ... and one 1 % too bright fails: exit 1, the row "fail".
    const fs::path base = dir_ / "baselines" / "ball.exr";
    RgbImage b;
    ASSERT_EQ(read_rgb(base, b), "");
    for (float& v : b.rgb) v *= 1.01f;
    ASSERT_EQ(write_rgb_exr(base, b), "");
    const ValidateResult bright = run(o);
    EXPECT_EQ(bright.exit_code, kExitComparisonFailed) << progress_text();
    const RendererResult* r = row(bright, "baseline");
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->status, "fail");
    EXPECT_NE(r->reason.find("vs baseline tolerance"), std::string::npos) << r->reason;
    ASSERT_TRUE(r->metrics.has_value());
    EXPECT_GT(r->metrics->all.pointwise.max_abs, 1e-3);
    EXPECT_EQ(row(bright, "reference")->status, "pass");  // the reference itself is fine
    EXPECT_EQ(report_file()["summary"]["by_status"]["fail"], 1);
}

TEST_F(ValidateRun, APovrayOnePercentTooBrightFails) {
    // The real POV-Ray, then every value it wrote scaled by 1.01 (as tests/cli/
    // verdict_cli_test.cpp's wrapper does).
    const fs::path wrapper = dir_ / "povray-bright";
    std::ofstream(wrapper) << R"(#!/bin/sh
povray "$@" || exit $?
for a in "$@"; do case "$a" in +O*) out="${a#+O}";; esac; done
[ -n "$out" ] && [ -f "$out" ] && oiiotool "$out" --mulc 1.01 -d uint16 -o "$out"
)";
    fs::permissions(wrapper, fs::perms::owner_all, fs::perm_options::add);

    // The real one passes ...
    const ValidateResult real = run(options({RendererId::Reference, RendererId::Povray}));
    EXPECT_EQ(real.exit_code, kExitOk) << progress_text();
    ASSERT_NE(row(real, "povray"), nullptr);
    EXPECT_EQ(row(real, "povray")->status, "pass") << row(real, "povray")->reason;

    // ... the bright one fails (its own cache entry: the program's identity is in the key).
    ValidateOptions o = options({RendererId::Reference, RendererId::Povray});
    o.povray = wrapper.string();
    const ValidateResult bright = run(o);
    EXPECT_EQ(bright.exit_code, kExitComparisonFailed) << progress_text();
    const RendererResult* r = row(bright, "povray");
    ASSERT_NE(r, nullptr);
    EXPECT_FALSE(r->cached);
    EXPECT_EQ(r->status, "fail") << r->reason;
    EXPECT_EQ(report_file()["scenes"][0]["results"][1]["status"], "fail");
}

TEST_F(ValidateRun, AMissingRendererIsExitThreeNamingIt) {
    ValidateOptions o = options({RendererId::Reference, RendererId::Povray});
    o.povray = "/nonexistent/povray";
    const ValidateResult r = run(o);
    EXPECT_EQ(r.exit_code, kExitRendererFailed) << progress_text();
    EXPECT_EQ(r.error, "");  // a row's error, not the run's
    const RendererResult* pov = row(r, "povray");
    ASSERT_NE(pov, nullptr);
    EXPECT_EQ(pov->status, "error");
    EXPECT_NE(pov->reason.find("not found"), std::string::npos) << pov->reason;
    EXPECT_EQ(row(r, "reference")->status, "pass");
    EXPECT_EQ(r.report["provenance"]["povray"], "not found");
    EXPECT_TRUE(fs::exists(dir_ / "rep" / "report.json"));
}

TEST_F(ValidateRun, UsageErrorsStopTheRunBeforeItWritesAnything) {
    ValidateOptions o = options({RendererId::Reference});
    o.update_baseline = true;
    ValidateResult r = run(o);
    EXPECT_EQ(r.exit_code, kExitUsageOrInput);
    EXPECT_NE(r.error.find("--update-baseline needs --baseline"), std::string::npos) << r.error;

    o = options({RendererId::Reference});
    o.inputs = {(dir_ / "missing.json").string()};
    r = run(o);
    EXPECT_EQ(r.exit_code, kExitUsageOrInput);
    EXPECT_NE(r.error.find("no such scene file or folder"), std::string::npos) << r.error;
    EXPECT_TRUE(r.scenes.empty());
    EXPECT_FALSE(fs::exists(dir_ / "rep"));

    std::vector<RendererId> ids;
    EXPECT_EQ(parse_renderer_list("reference,,povray,blender-physical", ids), "");
    EXPECT_EQ(ids, (std::vector<RendererId>{RendererId::Reference, RendererId::Povray,
                                            RendererId::BlenderPhysical}));
    EXPECT_EQ(parse_renderer_list("reference,cycles", ids),
              "unknown renderer 'cycles' (expected reference, povray, blender, "
              "blender-physical)");
}

}  // namespace
}  // namespace shadeval
