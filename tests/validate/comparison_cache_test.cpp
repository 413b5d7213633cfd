// The comparison cache (validate/comparison_cache.h) through run_validation: a warm run
// compares nothing and writes the cold run's report (timings and provenance dates aside) and
// pictures byte for byte; a changed render, a changed gate or a tampered entry miss.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "core/exit_codes.h"
#include "core/image_io.h"
#include "validate/cache.h"
#include "validate/comparison_cache.h"
#include "validate/run.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

class ComparisonCache : public ::testing::Test {
  protected:
    void SetUp() override {
        char tmpl[] = "/tmp/shadeval-comparison-cache-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
        write_scene("");
    }
    void TearDown() override { fs::remove_all(dir_); }

    // A small ball; `validation` is the scene's gate override ("" for none).
    void write_scene(const std::string& validation) {
        std::ofstream(dir_ / "ball.json") << R"({"format": "shadeval-scene/1", "name": "ball",
          "image": {"width": 48, "height": 36},
          "camera": {"type": "perspective", "position": [0, 0, 4], "look_at": [0, 0, 0],
                     "fov_y": 40},
          "lights": [{"type": "directional", "direction": [0, 0, -1]}],
          "materials": {"m": {"kd": 0.5, "ks": 0.3, "shininess": 20}},)"
                                          << validation << R"(
          "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}]})";
    }
    ValidateResult run() {
        lines_.clear();
        ValidateOptions o;
        o.inputs = {(dir_ / "ball.json").string()};
        o.out = (dir_ / "rep").string();
        o.renderers = {RendererId::Reference, RendererId::Povray};
        o.suite_root = SHADEVAL_SOURCE_DIR;
        return run_validation(o, [this](const std::string& l) { lines_.push_back(l); });
    }
    bool said(const std::string& text) const {
        for (const auto& l : lines_)
            if (l.find(text) != std::string::npos) return true;
        return false;
    }
    std::string progress_text() const {
        std::string all;
        for (const auto& l : lines_) all += l + "\n";
        return all;
    }
    // report.json without what differs between two runs of the same inputs by design.
    json stable_report() const {
        std::ifstream in(dir_ / "rep" / "report.json");
        json j = json::parse(in);
        j["provenance"].erase("date");
        j["provenance"].erase("generation");
        for (auto& s : j["scenes"])
            for (auto& r : s["results"]) {
                r.erase("time_s");
                r.erase("cached");
            }
        return j;
    }
    std::map<std::string, std::string> pictures() const {
        std::map<std::string, std::string> out;
        for (const auto& e : fs::directory_iterator(dir_ / "rep" / "img")) {
            std::ifstream in(e.path(), std::ios::binary);
            std::string bytes((std::istreambuf_iterator<char>(in)),
                              std::istreambuf_iterator<char>());
            // The viewer's data carries the run's generation (it differs by design).
            bytes = std::regex_replace(bytes, std::regex(R"("generation":"[^"]*")"),
                                       R"("generation":"G")");
            out[e.path().filename().string()] = std::move(bytes);
        }
        return out;
    }
    std::vector<fs::path> entries(const std::string& prefix) const {
        std::vector<fs::path> out;
        for (const auto& e : fs::directory_iterator(dir_ / "rep" / "cache"))
            if (e.path().filename().string().rfind(prefix, 0) == 0) out.push_back(e.path());
        return out;
    }
    const RendererResult* povray_row(const ValidateResult& r) const {
        if (r.scenes.size() != 1) return nullptr;
        for (const auto& x : r.scenes[0].results)
            if (x.renderer == "povray") return &x;
        return nullptr;
    }

    fs::path dir_;
    std::vector<std::string> lines_;
};

TEST_F(ComparisonCache, AWarmRunComparesNothingAndWritesTheSameReport) {
    const ValidateResult cold = run();
    ASSERT_EQ(cold.exit_code, kExitOk) << progress_text();
    ASSERT_NE(povray_row(cold), nullptr);
    EXPECT_FALSE(said("comparison cached")) << progress_text();
    ASSERT_EQ(entries("compare-").size(), 1u);
    const json cold_report = stable_report();
    const auto cold_pictures = pictures();
    EXPECT_GE(cold_pictures.size(), 3u);  // reference, render, heat map

    // The report folder's pictures are gone: they come back from the cache.
    fs::remove_all(dir_ / "rep" / "img");
    const ValidateResult warm = run();
    ASSERT_EQ(warm.exit_code, kExitOk) << progress_text();
    EXPECT_TRUE(said("povray: pass") && said("comparison cached")) << progress_text();
    EXPECT_TRUE(povray_row(warm)->cached);
    EXPECT_EQ(stable_report(), cold_report);
    EXPECT_EQ(pictures(), cold_pictures);
    EXPECT_EQ(entries("compare-").size(), 1u);
}

TEST_F(ComparisonCache, AChangedRenderMissesAndIsJudgedAgain) {
    ASSERT_EQ(run().exit_code, kExitOk) << progress_text();
    // The cached POV-Ray render, 2 % brighter, with a meta.json that verifies: the render
    // cache reuses it, the comparison cache must not reuse the old verdict.
    const auto pov = entries("povray-");
    ASSERT_EQ(pov.size(), 1u);
    RgbImage img;
    ASSERT_EQ(read_rgb(pov[0] / "image.exr", img), "");
    for (float& v : img.rgb) v *= 1.02f;
    ASSERT_EQ(write_rgb_exr(pov[0] / "image.exr", img), "");
    std::ifstream in(pov[0] / "meta.json");
    json meta = json::parse(in);
    meta.erase("files");
    ASSERT_EQ(write_cache_meta(pov[0], {"image.exr"}, meta), "");

    const ValidateResult r = run();
    EXPECT_EQ(r.exit_code, kExitComparisonFailed) << progress_text();
    EXPECT_TRUE(povray_row(r)->cached);  // the render came from the cache ...
    EXPECT_EQ(povray_row(r)->status, "fail") << povray_row(r)->reason;  // ... its verdict did not
    EXPECT_FALSE(said("comparison cached")) << progress_text();
    EXPECT_EQ(entries("compare-").size(), 2u);
}

TEST_F(ComparisonCache, AChangedGateMissesTheCache) {
    ASSERT_EQ(run().exit_code, kExitOk) << progress_text();
    const Gate g = default_gate(RendererId::Povray);
    ComparisonInputs in{"scene", "povray", "ref", "aux", "render", g, {}};
    const std::string key = comparison_cache_key(in);
    EXPECT_EQ(key.size(), 16u);
    EXPECT_EQ(comparison_cache_key(in), key);
    auto changed = [&](auto edit) {
        ComparisonInputs c = in;
        edit(c);
        return comparison_cache_key(c);
    };
    EXPECT_NE(changed([](ComparisonInputs& c) { c.gate.tolerance *= 1.000001; }), key);
    EXPECT_NE(changed([](ComparisonInputs& c) { c.gate.relative = !c.gate.relative; }), key);
    EXPECT_NE(changed([](ComparisonInputs& c) { c.gate.fail_percent = 0.5; }), key);
    EXPECT_NE(changed([](ComparisonInputs& c) { c.render_hash = "render2"; }), key);
    EXPECT_NE(changed([](ComparisonInputs& c) { c.reference_hash = "ref2"; }), key);
    EXPECT_NE(changed([](ComparisonInputs& c) { c.aux_hash = "aux2"; }), key);
    EXPECT_NE(changed([](ComparisonInputs& c) {
                  c.named.push_back({"x", "y", std::nullopt});
              }),
              key);
    EXPECT_EQ(changed([](ComparisonInputs& c) { c.render_hash = ""; }), "");  // unknown: none

    // Through the run: a gate no render can pass (a scene override) is a new comparison.
    write_scene(R"( "validation": {"povray": {"tolerance": 1e-12}},)");
    const ValidateResult r = run();
    EXPECT_EQ(r.exit_code, kExitComparisonFailed) << progress_text();
    EXPECT_EQ(povray_row(r)->status, "fail") << povray_row(r)->reason;
    EXPECT_FALSE(said("comparison cached")) << progress_text();
}

TEST_F(ComparisonCache, ATamperedEntryIsDiscardedWithAWarningAndRecomputed) {
    ASSERT_EQ(run().exit_code, kExitOk) << progress_text();
    const json cold_report = stable_report();
    const auto cmp = entries("compare-");
    ASSERT_EQ(cmp.size(), 1u);
    {  // a verdict edited by hand: the hash in meta.json no longer matches
        std::ifstream in(cmp[0] / "result.json");
        json j = json::parse(in);
        j["status"] = "fail";
        std::ofstream(cmp[0] / "result.json") << j.dump();
    }
    ValidateResult r = run();
    EXPECT_EQ(r.exit_code, kExitOk) << progress_text();
    EXPECT_EQ(povray_row(r)->status, "pass");
    EXPECT_TRUE(said("failed verification; comparing again")) << progress_text();
    EXPECT_EQ(stable_report(), cold_report);
    // Stored again: the next run reuses it.
    r = run();
    EXPECT_TRUE(said("comparison cached")) << progress_text();
    EXPECT_EQ(stable_report(), cold_report);

    // A lost picture is a miss too.
    fs::remove(cmp[0] / "heatmap.png");
    r = run();
    EXPECT_EQ(povray_row(r)->status, "pass");
    EXPECT_TRUE(said("failed verification; comparing again")) << progress_text();
    EXPECT_EQ(stable_report(), cold_report);
}

}  // namespace
}  // namespace shadeval
