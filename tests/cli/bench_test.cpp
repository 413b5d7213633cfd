// `shadeval bench`: the Pareto front and dominance ratios on known points, and end-to-end runs
// of the command (bench.json keys and numbers, the SVG, a missing renderer, usage errors,
// the bench embedded in validate's page).
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "validate/plot.h"

#include "tests/test_util.h"

namespace {

using shadeval::test::read_text;
using shadeval::test::shell_quote;

namespace fs = std::filesystem;
using nlohmann::json;
using shadeval::PlotPoint;

TEST(BenchPareto, FrontOfKnownPoints) {
    // (1, 5) (2, 3) (3, 4) (4, 1) (2, 3) (5, 1) (0.5, 9):
    // (3, 4) is dominated by (2, 3); the second (2, 3) duplicates the first; (5, 1) by (4, 1).
    const std::vector<PlotPoint> pts = {{1, 5, ""}, {2, 3, ""}, {3, 4, ""},  {4, 1, ""},
                                        {2, 3, ""}, {5, 1, ""}, {0.5, 9, ""}};
    EXPECT_EQ(shadeval::pareto_front(pts), (std::vector<size_t>{6, 0, 1, 3}));
}

TEST(BenchPareto, EqualTimeKeepsTheLowerErrorOnly) {
    const std::vector<PlotPoint> pts = {{1, 2, ""}, {1, 1, ""}, {2, 0.5, ""}};
    EXPECT_EQ(shadeval::pareto_front(pts), (std::vector<size_t>{1, 2}));
}

TEST(BenchPareto, NonFinitePointsAreIgnored) {
    const std::vector<PlotPoint> pts = {{NAN, 1, ""}, {1, INFINITY, ""}, {3, 3, ""}};
    EXPECT_EQ(shadeval::pareto_front(pts), (std::vector<size_t>{2}));
    EXPECT_TRUE(shadeval::pareto_front({}).empty());
}

TEST(BenchPareto, DominanceRatios) {
    const std::vector<PlotPoint> ref = {{1, 0.1, "a"}, {4, 0.01, "b"}, {8, 0.001, "c"}};
    // (2, 0.05): a is faster but worse; b, c are as accurate, the fastest of them (b) takes
    // 4/2 = 2x the time: not dominated; the most accurate no slower is a: 0.1/0.05 = 2.
    auto d = shadeval::dominance({2, 0.05, ""}, ref);
    EXPECT_FALSE(d.dominated);
    EXPECT_DOUBLE_EQ(d.time_ratio, 2.0);
    EXPECT_DOUBLE_EQ(d.error_ratio, 2.0);
    EXPECT_EQ(d.by, 1u);
    // (5, 0.02): b is faster (4/5) and more accurate (0.01/0.02).
    d = shadeval::dominance({5, 0.02, ""}, ref);
    EXPECT_TRUE(d.dominated);
    EXPECT_DOUBLE_EQ(d.time_ratio, 0.8);
    EXPECT_DOUBLE_EQ(d.error_ratio, 0.5);
    // Equal time and equal error counts as dominated (ratio exactly 1).
    d = shadeval::dominance({1, 0.1, ""}, ref);
    EXPECT_TRUE(d.dominated);
    EXPECT_DOUBLE_EQ(d.time_ratio, 1.0);
    // More accurate than every reference point and faster than all: no ratios at all.
    d = shadeval::dominance({0.5, 0.0001, ""}, ref);
    EXPECT_FALSE(d.dominated);
    EXPECT_EQ(d.time_ratio, -1.0);
    EXPECT_EQ(d.error_ratio, -1.0);
}

// A sphere on a plane (silhouette and shadow edges, so antialiasing matters), small enough
// that a process per point stays cheap.
const char* const kScene = R"({
  "format": "shadeval-scene/1",
  "name": "bench-small",
  "image": {"width": 48, "height": 36, "samples_per_pixel": 1},
  "camera": {"type": "perspective", "position": [0, 0.5, 5], "look_at": [0, 0, 0], "fov_y": 40},
  "background": [0.25, 0.5, 0.75],
  "lights": [{"type": "directional", "direction": [-0.5, -1, -1]}],
  "materials": {"m": {"ks": 0.5, "shininess": 20}},
  "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"},
              {"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"}]
})";

class BenchCli : public ::testing::Test {
  protected:
    fs::path dir_;
    void SetUp() override {
        std::string tmpl = (fs::temp_directory_path() / "shadeval-bench-XXXXXX").string();
        if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
        dir_ = tmpl;
        std::ofstream(dir_ / "small.json") << kScene;
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }
    // `shadeval ARGS` run in dir_.
    shadeval::test::RunResult Shadeval(const std::vector<std::string>& args) const {
        return shadeval::test::run_shadeval(args, {.cwd = dir_});
    }
    json ReadJson(const fs::path& p) const { return json::parse(read_text(p)); }
};

TEST_F(BenchCli, ReferenceOnlyWritesTheJsonAndThePlot) {
    const auto run =
        Shadeval({"bench", "small.json", "--out", "out", "--renderers", "reference", "--runs", "2",
                  "--spp", "1,4,16", "--precisions", "double", "--truth-spp", "256"});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const json b = ReadJson(dir_ / "out" / "bench.json");
    ASSERT_TRUE(b.contains("machine"));
    EXPECT_EQ(b["machine"]["threads"].get<int>() > 0, true);
    EXPECT_GT(b["machine"]["process_start_s"].get<double>(), 0.0);
    // 1, 4, 16 spp, plus adaptive at 4 and 16 (none at 1 spp: nothing to refine).
    ASSERT_EQ(b["runs"].size(), 5u);
    std::map<std::string, json> by_setting;
    for (const auto& r : b["runs"]) {
        for (const char* key : {"scene", "renderer", "setting", "threads", "time_s", "time_min_s",
                                "time_max_s", "rmse", "flip", "rmse_interior", "flip_interior"})
            ASSERT_TRUE(r.contains(key)) << key;
        EXPECT_EQ(r["renderer"], "reference");
        EXPECT_EQ(r["scene"], "bench-small");
        EXPECT_EQ(r["times_s"].size(), 2u);
        EXPECT_GT(r["time_s"].get<double>(), 0.0);
        EXPECT_LE(r["time_min_s"].get<double>(), r["time_s"].get<double>());
        EXPECT_LE(r["time_s"].get<double>(), r["time_max_s"].get<double>());
        EXPECT_GT(r["rmse"].get<double>(), 0.0);  // 256 spp truth: a different grid
        EXPECT_GE(r["flip"].get<double>(), 0.0);
        EXPECT_LE(r["flip"].get<double>(), 1.0);
        // Interior pixels are smooth: any grid gives nearly the truth there.
        EXPECT_LT(r["rmse_interior"].get<double>(), r["rmse"].get<double>());
        by_setting[r["setting"].get<std::string>()] = r;
    }
    const double e1 = by_setting.at("double 1 spp")["rmse"],
                 e4 = by_setting.at("double 4 spp")["rmse"],
                 e16 = by_setting.at("double 16 spp")["rmse"];
    EXPECT_GT(e1, 1.5 * e4);
    EXPECT_GT(e4, 1.5 * e16);
    ASSERT_EQ(b["scenes"].size(), 1u);
    const json& g = b["scenes"][0]["ground_truth"];
    EXPECT_EQ(g["spp"], 256);
    EXPECT_EQ(g["half_spp"], 121);  // k = round(16 / sqrt 2) = 11
    // Converged: the truth moves by far less, between 121 and 256 spp, than any point's error.
    EXPECT_LT(g["error_of_half"]["rmse"].get<double>(), 0.5 * e16);
    // Plan skips here: no BVH, no fresnel; bit-identical to the plan without skips.
    bool saw_skips = false, saw_no_bvh = false;
    for (const auto& o : b["scenes"][0]["optimisations"]) {
        if (o["name"] != "adaptive AA") {
            EXPECT_TRUE(o["bit_identical"].get<bool>()) << o["name"];
        }
        saw_no_bvh = saw_no_bvh || o["name"] == "no BVH";
    }
    EXPECT_TRUE(saw_no_bvh);  // each skip is also timed on its own
    for (const auto& o : b["scenes"][0]["optimisations"])
        if (o["name"] == "plan skips") {
            saw_skips = true;
            EXPECT_TRUE(o["bit_identical"].get<bool>());
            EXPECT_EQ(o["max_abs_diff"].get<double>(), 0.0);
            EXPECT_GT(o["speedup"].get<double>(), 0.0);
        }
    EXPECT_TRUE(saw_skips);

    const std::string svg = read_text(dir_ / "out" / "bench.svg");
    EXPECT_NE(svg.find(R"(data-series="reference double")"), std::string::npos);
    EXPECT_NE(svg.find(R"(data-series="reference double adaptive")"), std::string::npos);
    EXPECT_NE(svg.find(R"(class="front")"), std::string::npos);
    const std::string check =
        "python3 -c 'import sys, xml.dom.minidom as m; m.parse(sys.argv[1])' " +
        shell_quote((dir_ / "out" / "bench.svg").string());
    std::string check_out;
    EXPECT_EQ(shadeval::test::run_shell(check, check_out), 0)
        << "bench.svg is not well-formed XML\n"
        << check_out;
    const std::string html = read_text(dir_ / "out" / "index.html");
    EXPECT_NE(html.find("<img src=bench.svg"), std::string::npos);
    EXPECT_NE(html.find("double 16 spp adaptive"), std::string::npos);
    // No temporary folder left behind.
    for (const auto& e : fs::directory_iterator(dir_ / "out"))
        EXPECT_EQ(e.path().filename().string().rfind("tmp-", 0), std::string::npos) << e.path();

    // --replot redraws the plot from bench.json alone.
    fs::remove(dir_ / "out" / "bench.svg");
    const auto replot = Shadeval({"bench", "--replot", "--out", "out"});
    ASSERT_EQ(replot.exit_code, 0) << replot.err;
    EXPECT_EQ(read_text(dir_ / "out" / "bench.svg"), svg);

    // validate --bench embeds the plot and the tables in its page.
    const auto validate = Shadeval({"validate", "small.json", "--renderers", "reference", "--out",
                                    "report", "--bench", "out"});
    ASSERT_EQ(validate.exit_code, 0) << validate.err;
    const std::string page = read_text(dir_ / "report" / "index.html");
    EXPECT_NE(page.find("Run time against error"), std::string::npos);
    EXPECT_NE(page.find("<img src=bench.svg"), std::string::npos);
    EXPECT_TRUE(fs::exists(dir_ / "report" / "bench.svg"));
    EXPECT_EQ(Shadeval({"validate", "small.json", "--renderers", "reference", "--out", "report2",
                        "--bench", "nowhere"})
                  .exit_code,
              2);
}

// The renders' scratch folder is TMPDIR/shadeval-bench-PID-XXXXXX: gone after the run, and a
// folder left by a run killed with SIGKILL (its PID no longer alive) is swept by the next.
// bench.json and index.html are one pair (write_report_pair): when the page cannot be
// replaced (here a folder stands in its place), the old bench.json stays and no new plot
// appears; before, the new bench.json was written first and sat beside the old page.
TEST_F(BenchCli, FailedPageWriteLeavesNeitherHalfNew) {
    fs::create_directories(dir_ / "out" / "index.html");
    std::ofstream(dir_ / "out" / "index.html" / "keep") << "user's";
    std::ofstream(dir_ / "out" / "bench.json") << "{\"old\": true}\n";
    const std::vector<std::string> args = {
        "bench", "small.json", "--out", "out",          "--renderers", "reference",   "--runs",
        "1",     "--spp",      "1",     "--precisions", "double",      "--truth-spp", "4"};
    const auto failed = Shadeval(args);
    EXPECT_EQ(failed.exit_code, 2) << failed.err;
    EXPECT_NE(failed.err.find("index.html"), std::string::npos) << failed.err;
    EXPECT_EQ(read_text(dir_ / "out" / "bench.json"), "{\"old\": true}\n");
    EXPECT_FALSE(fs::exists(dir_ / "out" / "bench.svg"));
    EXPECT_FALSE(fs::exists(dir_ / "out" / "bench-section.html"));
    for (const auto& e : fs::directory_iterator(dir_ / "out"))  // no temporary left behind
        EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
    // With the folder gone, the pair is written.
    fs::remove_all(dir_ / "out" / "index.html");
    const auto ok = Shadeval(args);
    ASSERT_EQ(ok.exit_code, 0) << ok.err;
    EXPECT_TRUE(ReadJson(dir_ / "out" / "bench.json").contains("runs"));
    EXPECT_NE(read_text(dir_ / "out" / "index.html").find("bench.svg"), std::string::npos);
}

TEST_F(BenchCli, ScratchFolderIsInTmpdirAndSwept) {
    const fs::path tmp = dir_ / "tmp";
    fs::create_directories(tmp);
    const pid_t dead = ::fork();
    if (dead == 0) ::_exit(0);
    ASSERT_GT(dead, 0);
    ::waitpid(dead, nullptr, 0);
    const fs::path stale = tmp / fmt::format("shadeval-bench-{}-AbCdEf", dead);
    fs::create_directories(stale / "inner");
    const auto run = shadeval::test::run_shadeval(
        {"bench", "small.json", "--out", "out", "--renderers", "reference", "--runs", "1", "--spp",
         "1", "--precisions", "double", "--truth-spp", "16"},
        {.cwd = dir_, .env = {{"TMPDIR", tmp.string()}}});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_FALSE(fs::exists(stale));
    for (const auto& e : fs::directory_iterator(tmp)) ADD_FAILURE() << "left: " << e.path();
}

TEST_F(BenchCli, MissingRendererIsAnErrorEntryAndExit3) {
    const auto run =
        Shadeval({"bench", "small.json", "--out", "out", "--renderers", "reference,povray",
                  "--runs", "1", "--spp", "1", "--precisions", "double", "--truth-spp", "16",
                  "--pov-aa", "0.3:2", "--no-optimisations", "--povray", "/nonexistent/povray"});
    EXPECT_EQ(run.exit_code, 3) << run.err;
    const json b = ReadJson(dir_ / "out" / "bench.json");
    int errors = 0, ok = 0;
    for (const auto& r : b["runs"]) {
        if (r["renderer"] == "povray") {
            ASSERT_TRUE(r.contains("error"));
            EXPECT_NE(r["error"].get<std::string>().find("--povray /nonexistent/povray: not found"),
                      std::string::npos);
            EXPECT_TRUE(r["time_s"].is_null());
            ++errors;
        } else {
            EXPECT_GT(r["time_s"].get<double>(), 0.0);
            ++ok;
        }
    }
    EXPECT_EQ(errors, 2);  // -A 1 spp and +AM2 +A0.3 +R2
    EXPECT_EQ(ok, 1);
    EXPECT_NE(run.out.find("ERROR"), std::string::npos);
}

TEST_F(BenchCli, UsageErrors) {
    EXPECT_EQ(Shadeval({"bench", "small.json", "--out", "out", "--spp", "3"}).exit_code, 2);
    EXPECT_EQ(Shadeval({"bench", "small.json", "--out", "out", "--pov-aa", "0.3"}).exit_code, 2);
    EXPECT_EQ(Shadeval({"bench", "small.json", "--out", "out", "--renderers", "mitsuba"}).exit_code,
              2);
    EXPECT_EQ(Shadeval({"bench", "missing.json", "--out", "out"}).exit_code, 2);
    EXPECT_EQ(Shadeval({"bench", "small.json", "--out", "out", "--truth-spp", "1000"}).exit_code,
              2);
    EXPECT_FALSE(fs::exists(dir_ / "out" / "bench.json"));
}

}  // namespace
