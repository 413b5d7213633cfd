// `shadeval bench [SCENE|DIR...] --out DIR`: run time against error for the reference,
// POV-Ray and Blender on each scene. Every point is a whole `shadeval render` process, timed
// from spawn to exit (median, min, max of --runs), measured against a double-precision ground
// truth at --truth-spp; writes DIR/bench.json, DIR/bench.svg (log-log, Pareto front) and
// DIR/index.html (plus DIR/bench-section.html, which `shadeval validate --bench DIR` embeds).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <sys/utsname.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "cli/cli.h"
#include "compare/flip.h"
#include "compare/masks.h"
#include "compare/metrics.h"
#include "core/exit_codes.h"
#include "core/html.h"
#include "core/image_io.h"
#include "core/process.h"
#include "reference/detail/triangle_grid.h"
#include "reference/plan.h"
#include "reference/render.h"
#include "scene/loader.h"
#include "validate/bench_points.h"
#include "validate/plot.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

struct BenchArgs {
    std::vector<std::string> inputs;
    std::string out;
    std::string renderers = "reference,povray,blender,blender-physical";
    int runs = 3;
    int threads = 0;
    int truth_spp = 1024;
    std::string spp = "1,4,16,64,256";
    std::string precisions = "float,double";
    std::string pov_aa = "0.3:2,0.1:3,0.02:4";
    std::string samples = "16,64,256";
    bool optimisations = true;
    bool replot = false;
    std::string povray = "povray", blender = "blender";
    double timeout = 600.0;
    const CLI::App* cmd = nullptr;  // to ask which options were given
};

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, sep))
        if (!item.empty()) out.push_back(item);
    return out;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

RgbImage to_rgb(const RenderResult& r) {
    return {r.width, r.height, r.rgb};
}

// Error of `img` against the ground truth: RMSE and mean HDR-FLIP (as validate computes it),
// over all pixels and over the truth's interior pixels.
struct Errors {
    double rmse = 0, flip = 0, rmse_interior = 0, flip_interior = 0, max_abs = 0;
};
Errors errors(const RgbImage& truth, const RgbImage& img, const EdgeMasks& masks) {
    Errors e;
    const FlipResult f = flip_hdr(truth, img);
    const PointwiseStats all = pointwise(truth, img);
    e.rmse = all.rmse;
    e.max_abs = all.max_abs;
    e.flip = f.mean;
    e.rmse_interior = pointwise(truth, img, &masks.interior).rmse;
    e.flip_interior = masked_mean(f.error_map, &masks.interior);
    return e;
}

json errors_json(const Errors& e) {
    return {{"rmse", e.rmse},
            {"flip", e.flip},
            {"rmse_interior", e.rmse_interior},
            {"flip_interior", e.flip_interior},
            {"max_abs", e.max_abs}};
}

// "shadeval render exited 2:\n<log tail>" on one line, for progress and the JSON's "error".
std::string one_line(const std::string& s) {
    std::string out;
    for (char c : s) out += c == '\n' ? std::string(" | ") : std::string(1, c);
    return out;
}

// What the machine was doing: CPU model, cores, load, and what starting a shadeval process
// costs (every point pays it once; dynamic linking of OpenImageIO dominates it).
json machine_json(const fs::path& self, int threads) {
    json m;
    std::ifstream cpu("/proc/cpuinfo");
    std::string line;
    while (std::getline(cpu, line))
        if (line.rfind("model name", 0) == 0) {
            m["cpu"] = line.substr(line.find(':') + 2);
            break;
        }
    m["hardware_threads"] = std::thread::hardware_concurrency();
    m["threads"] = threads;
    utsname u{};
    if (::uname(&u) == 0) m["kernel"] = fmt::format("{} {} {}", u.sysname, u.release, u.machine);
    std::vector<double> starts;
    const fs::path log =
        fs::temp_directory_path() / fmt::format("shadeval-bench-{}.log", ::getpid());
    for (int i = 0; i < 3; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        run_process({self.string(), "--version"}, fs::temp_directory_path(), log, 60.0);
        starts.push_back(seconds_since(t0));
    }
    std::error_code ec;
    fs::remove(log, ec);
    m["process_start_s"] = median(starts);
    return m;
}

json load_average() {
    std::ifstream in("/proc/loadavg");
    double a = 0, b = 0, c = 0;
    in >> a >> b >> c;
    return {a, b, c};
}

// The skips of make_plan that apply to this scene (against the plan that skips nothing).
std::vector<std::string> applicable_skips(const Scene& scene) {
    const RenderPlan on = make_plan(scene, true), off = make_plan(scene, false);
    std::vector<std::string> out;
    for (size_t i = 0; i < on.lights.size(); ++i) {
        if (!on.lights[i].trace_shadows && off.lights[i].trace_shadows)
            out.push_back(fmt::format("light {}: shadow rays skipped ({})", i, on.lights[i].why));
        if (on.lights[i].constant_half)
            out.push_back(fmt::format("light {}: constant half vector", i));
    }
    for (size_t i = 0; i < on.materials.size(); ++i) {
        if (!on.materials[i].specular)
            out.push_back(
                fmt::format("material '{}': specular skipped (ks = 0)", scene.materials[i].name));
        if (!on.materials[i].fresnel && on.materials[i].specular)
            out.push_back(
                fmt::format("material '{}': fresnel skipped (none)", scene.materials[i].name));
    }
    if (!on.build_bvh) out.push_back("no BVH (no meshes)");
    return out;
}

// One switch of Skips, and what it changes in this scene (empty: it does not apply).
struct SkipSwitch {
    std::string name;
    bool Skips::*member;
    std::vector<std::string> (*applies)(const Scene& scene, const Skips& without);
};

// What `without` (all skips but one) changes against the full plan, in applicable_skips' words.
std::vector<std::string> plan_changes(const Scene& scene, const Skips& without) {
    const RenderPlan on = make_plan(scene, Skips{}), off = make_plan(scene, without);
    std::vector<std::string> out;
    for (size_t i = 0; i < on.lights.size(); ++i) {
        if (on.lights[i].trace_shadows != off.lights[i].trace_shadows)
            out.push_back(fmt::format("light {}: shadow rays skipped ({})", i, on.lights[i].why));
        if (on.lights[i].constant_half != off.lights[i].constant_half)
            out.push_back(fmt::format("light {}: constant half vector", i));
    }
    for (size_t i = 0; i < on.materials.size(); ++i)
        if (on.materials[i].specular != off.materials[i].specular ||
            on.materials[i].fresnel != off.materials[i].fresnel)
            out.push_back(fmt::format("material '{}': {} skipped", scene.materials[i].name,
                                      on.materials[i].specular ? "fresnel" : "specular"));
    if (on.build_bvh != off.build_bvh) out.push_back("no BVH (no meshes)");
    return out;
}

std::vector<std::string> culling_applies(const Scene& scene, const Skips&) {
    for (const auto& o : scene.objects)
        if (!std::holds_alternative<Plane>(o.shape))
            return {
                "primary rays test only the spheres, boxes and BVH their 16-pixel span can hit"};
    return {};
}

std::vector<std::string> lanes_apply(const Scene&, const Skips&) {
    return {
        "primary rays, their hits, (inside one object) their shading and shadow rays 16 at a "
        "time, in SIMD lanes"};
}

std::vector<std::string> grids_apply(const Scene& scene, const Skips&) {
    size_t triangles = 0;
    for (const auto& o : scene.objects)
        if (const auto* m = std::get_if<Mesh>(&o.shape)) triangles += m->triangles.size();
    if (triangles < kTriangleGridMinTriangles) return {};
    return {
        "primary and shadow rays test the triangles of their cell in the camera's and each "
        "light's grid (triangle_grid.h) instead of walking the BVH"};
}

const std::vector<SkipSwitch>& skip_switches() {
    static const std::vector<SkipSwitch> switches = {
        {"shadow rays skipped", &Skips::shadow_rays, plan_changes},
        {"constant half vector", &Skips::constant_half, plan_changes},
        {"material terms skipped", &Skips::material_terms, plan_changes},
        {"no BVH", &Skips::bvh, plan_changes},
        {"primary-ray culling", &Skips::primary_culling, culling_applies},
        {"rays in lanes", &Skips::ray_batches, lanes_apply},
        {"triangle grids", &Skips::triangle_grids, grids_apply}};
    return switches;
}

// In-process timing of render() (set-up included: the BVH skip is set-up time), the two
// option sets alternated, median of `runs` each.
struct AB {
    double a_s, b_s;
    RenderResult a, b;
};
AB time_ab(const Scene& scene, const RenderOptions& a, const RenderOptions& b, int runs) {
    AB out;
    std::vector<double> ta, tb;
    for (int i = 0; i < runs; ++i) {
        auto t0 = std::chrono::steady_clock::now();
        out.a = render(scene, a);
        ta.push_back(seconds_since(t0));
        t0 = std::chrono::steady_clock::now();
        out.b = render(scene, b);
        tb.push_back(seconds_since(t0));
    }
    out.a_s = median(ta);
    out.b_s = median(tb);
    return out;
}

bool same_bits(const RenderResult& a, const RenderResult& b) {
    return a.rgb.size() == b.rgb.size() &&
           std::memcmp(a.rgb.data(), b.rgb.data(), a.rgb.size() * sizeof(float)) == 0;
}

json optimisations_json(const Scene& scene, const RgbImage& truth, const EdgeMasks& masks,
                        int threads, int runs) {
    json out = json::array();
    RenderOptions base;
    base.threads = threads;
    base.grid_k = 4;  // 16 spp: long enough to time, the bench's middle setting
    // Each skip that applies against the same render with only that skip switched off,
    // then all of them together against the plan that skips nothing.
    auto time_skip = [&](const std::string& name, const RenderOptions& without,
                         const json& details) {
        const AB r = time_ab(scene, without, base, runs);
        const PointwiseStats d = pointwise(to_rgb(r.a), to_rgb(r.b));
        out.push_back({{"name", name},
                       {"skips", details},
                       {"setting", "double 16 spp"},
                       {"time_without_s", r.a_s},
                       {"time_with_s", r.b_s},
                       {"speedup", r.a_s / std::max(1e-9, r.b_s)},
                       {"bit_identical", same_bits(r.a, r.b)},
                       {"max_abs_diff", d.max_abs},
                       {"method", fmt::format("in-process render(), median of {}", runs)}});
    };
    for (const SkipSwitch& sw : skip_switches()) {
        RenderOptions without = base;
        without.skip.*sw.member = false;
        const std::vector<std::string> applies = sw.applies(scene, without.skip);
        if (!applies.empty()) time_skip(sw.name, without, applies);
    }
    const std::vector<std::string> skips = applicable_skips(scene);
    if (!skips.empty()) {
        RenderOptions none = base;
        none.skips = false;
        time_skip("plan skips", none, skips);
    }
    for (int k : {4, 8}) {
        RenderOptions grid = base, adaptive = base;
        grid.grid_k = adaptive.grid_k = k;
        adaptive.adaptive = true;
        const AB r = time_ab(scene, grid, adaptive, runs);
        const RgbImage g = to_rgb(r.a), ad = to_rgb(r.b);
        const Errors eg = errors(truth, g, masks), ea = errors(truth, ad, masks);
        out.push_back({{"name", "adaptive AA"},
                       {"setting", fmt::format("double {} spp", k * k)},
                       {"time_without_s", r.a_s},
                       {"time_with_s", r.b_s},
                       {"speedup", r.a_s / std::max(1e-9, r.b_s)},
                       {"bit_identical", same_bits(r.a, r.b)},
                       {"max_abs_diff", pointwise(g, ad).max_abs},
                       {"max_abs_diff_interior", pointwise(g, ad, &masks.interior).max_abs},
                       {"supersampled_pixels", r.b.stats.supersampled_pixels},
                       {"rmse_without", eg.rmse},
                       {"rmse_with", ea.rmse},
                       {"method", fmt::format("in-process render(), median of {}", runs)}});
    }
    return out;
}

// --- one scene -------------------------------------------------------------------------

struct PointResult {
    std::vector<double> times;
    std::string error;
    int exit_code = kExitOk;
    Errors err;
};

const char* colour_for(const std::string& family) {
    static const std::map<std::string, const char*> c = {
        {"reference double", "#1f5fbf"}, {"reference double adaptive", "#1f5fbf"},
        {"reference float", "#3aa7d9"},  {"reference float adaptive", "#3aa7d9"},
        {"povray -A", "#d9480f"},        {"povray adaptive (+AM2)", "#d9480f"},
        {"blender matched", "#2b8a3e"},  {"blender physical", "#9c36b5"}};
    const auto it = c.find(family);
    return it == c.end() ? "#444" : it->second;
}

struct SceneBench {
    json scene;              // ground truth, optimisations
    std::vector<json> runs;  // one per point
};

class Bench {
  public:
    Bench(const BenchArgs& a, BenchSettings s, int threads, fs::path tmp)
        : args_(a), settings_(std::move(s)), threads_(threads), tmp_(std::move(tmp)) {
        self_ = fs::read_symlink("/proc/self/exe");
        povray_found_ = !find_executable(a.povray).empty();
        blender_found_ = !find_executable(a.blender).empty();
    }
    const fs::path& self() const { return self_; }
    SceneBench run(const fs::path& file, int& exit_code);

  private:
    const BenchArgs& args_;
    BenchSettings settings_;
    int threads_;
    fs::path tmp_, self_;
    bool povray_found_, blender_found_;

    // What every point's render gets: the threads, and for an external renderer its
    // executable and timeout (render refuses options that do not apply to the renderer).
    std::vector<std::string> common_args(const std::string& renderer) const {
        std::vector<std::string> a = {"--threads", std::to_string(threads_)};
        if (renderer == "reference") return a;
        if (renderer == "povray") {
            a.insert(a.end(), {"--povray", args_.povray});
        } else {
            a.insert(a.end(), {"--blender", args_.blender});
        }
        a.insert(a.end(), {"--timeout", fmt::format("{}", args_.timeout)});
        return a;
    }
};

SceneBench Bench::run(const fs::path& file, int& exit_code) {
    SceneBench out;
    LoadResult loaded = load_scene_file(file);
    if (!loaded) {
        std::fprintf(stderr, "%s\n", loaded.error.c_str());
        out.scene = {{"file", file.string()}, {"error", loaded.error}};
        exit_code = worst_exit(exit_code, kExitUsageOrInput);
        return out;
    }
    const Scene& scene = *loaded.scene;

    // Ground truth and its convergence: the same render at about half the samples.
    const int k = int(std::lround(std::sqrt(double(args_.truth_spp))));
    const int k_half = std::max(1, int(std::lround(double(k) / std::sqrt(2.0))));
    RenderOptions topt;
    topt.threads = threads_;
    topt.grid_k = k;
    std::fprintf(stderr, "bench %s: ground truth, double, %d spp ...\n", scene.name.c_str(), k * k);
    auto t0 = std::chrono::steady_clock::now();
    const RenderResult truth_r = render(scene, topt);
    const double truth_s = seconds_since(t0);
    const RgbImage truth = to_rgb(truth_r);
    const EdgeMasks masks = edge_masks(truth_r.aux);
    topt.grid_k = k_half;
    t0 = std::chrono::steady_clock::now();
    const RenderResult half_r = render(scene, topt);
    const double half_s = seconds_since(t0);
    const Errors conv = errors(truth, to_rgb(half_r), masks);
    size_t interior = 0;
    for (auto m : masks.interior) interior += m;
    out.scene = {{"scene", scene.name},
                 {"file", file.string()},
                 {"width", scene.image.width},
                 {"height", scene.image.height},
                 {"interior_pixels", interior},
                 {"ground_truth",
                  {{"precision", "double"},
                   {"spp", k * k},
                   {"seconds", truth_s},
                   {"half_spp", k_half * k_half},
                   {"half_seconds", half_s},
                   {"error_of_half", errors_json(conv)}}}};
    std::fprintf(stderr,
                 "bench %s: ground truth %.1f s; %d spp against it: RMSE %.3g (interior %.3g)\n",
                 scene.name.c_str(), truth_s, k_half * k_half, conv.rmse, conv.rmse_interior);

    // The points, round-robin over the runs so that drifting machine load spreads over all.
    const std::vector<BenchPoint> points = bench_points(settings_);
    std::vector<PointResult> res(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
        const std::string& r = points[i].renderer;
        if (r == "povray" && !povray_found_)
            res[i] = {{},
                      executable_problem("--povray", args_.povray, "povray"),
                      kExitRendererFailed,
                      {}};
        if ((r == "blender" || r == "blender-physical") && !blender_found_)
            res[i] = {{},
                      executable_problem("--blender", args_.blender, "blender"),
                      kExitRendererFailed,
                      {}};
    }
    for (size_t i = 0; i < points.size(); ++i)
        if (!res[i].error.empty()) {
            std::fprintf(stderr, "bench %s %s %s: %s\n", scene.name.c_str(),
                         points[i].renderer.c_str(), points[i].setting.c_str(),
                         res[i].error.c_str());
            exit_code = worst_exit(exit_code, res[i].exit_code);
        }
    for (int run = 0; run < args_.runs; ++run)
        for (size_t i = 0; i < points.size(); ++i) {
            PointResult& pr = res[i];
            if (!pr.error.empty()) continue;
            const fs::path exr = tmp_ / fmt::format("point{}.exr", i);
            std::vector<std::string> a = points[i].render_args;
            for (const auto& c : common_args(points[i].renderer)) a.push_back(c);
            const TimedRun t = time_render_process(self_, file, exr, a, args_.timeout + 60.0);
            if (!t.error.empty()) {
                pr.error = t.error;
                pr.exit_code =
                    t.exit_code == kExitUsageOrInput ? kExitUsageOrInput : kExitRendererFailed;
            } else {
                pr.times.push_back(t.seconds);
                if (run == 0) {
                    RgbImage img;
                    if (auto e = read_rgb(exr, img); !e.empty()) {
                        pr.error = e;
                        pr.exit_code = kExitRendererFailed;
                    } else if (img.width != truth.width || img.height != truth.height) {
                        pr.error = fmt::format("{}x{} image, expected {}x{}", img.width, img.height,
                                               truth.width, truth.height);
                        pr.exit_code = kExitRendererFailed;
                    } else {
                        pr.err = errors(truth, img, masks);
                    }
                }
            }
            std::error_code ec;
            fs::remove(exr, ec);
            fs::remove(aux_path_for(exr), ec);
            std::fprintf(stderr, "bench %s [run %d/%d] %s %s: %s\n", scene.name.c_str(), run + 1,
                         args_.runs, points[i].renderer.c_str(), points[i].setting.c_str(),
                         pr.error.empty()
                             ? fmt::format("{:.3f} s, RMSE {:.3g}", t.seconds, pr.err.rmse).c_str()
                             : one_line(pr.error).c_str());
            if (!pr.error.empty()) exit_code = worst_exit(exit_code, pr.exit_code);
        }

    // Dominance: each external point against the reference's points (time and RMSE).
    std::vector<PlotPoint> ref_points;
    std::vector<size_t> ref_index;
    for (size_t i = 0; i < points.size(); ++i)
        if (points[i].renderer == "reference" && res[i].error.empty()) {
            ref_points.push_back({median(res[i].times), res[i].err.rmse, points[i].setting});
            ref_index.push_back(i);
        }
    for (size_t i = 0; i < points.size(); ++i) {
        const BenchPoint& p = points[i];
        const PointResult& pr = res[i];
        json j = {{"scene", scene.name},
                  {"renderer", p.renderer},
                  {"setting", p.setting},
                  {"params", p.params},
                  {"threads", threads_}};
        if (!pr.error.empty()) {
            j["error"] = one_line(pr.error);
            j["log"] = pr.error;
            for (const char* key : {"time_s", "time_min_s", "time_max_s", "rmse", "flip",
                                    "rmse_interior", "flip_interior"})
                j[key] = nullptr;
            out.runs.push_back(j);
            continue;
        }
        const double t = median(pr.times);
        j["time_s"] = t;
        j["time_min_s"] = *std::min_element(pr.times.begin(), pr.times.end());
        j["time_max_s"] = *std::max_element(pr.times.begin(), pr.times.end());
        j["times_s"] = pr.times;
        j.update(errors_json(pr.err));
        if (p.renderer != "reference") {
            const Dominance d = dominance({t, pr.err.rmse, p.setting}, ref_points);
            j["dominated"] = d.dominated;
            j["time_ratio"] = d.time_ratio >= 0 ? json(d.time_ratio) : json(nullptr);
            j["rmse_ratio"] = d.error_ratio >= 0 ? json(d.error_ratio) : json(nullptr);
            j["dominated_by"] =
                d.time_ratio >= 0 ? json(points[ref_index[d.by]].setting) : json(nullptr);
        }
        out.runs.push_back(j);
    }
    if (args_.optimisations) {
        std::fprintf(stderr, "bench %s: optimisations (in process) ...\n", scene.name.c_str());
        out.scene["optimisations"] =
            optimisations_json(scene, truth, masks, threads_, std::max(3, args_.runs));
    }
    return out;
}

// --- outputs -------------------------------------------------------------------------------

// One panel per scene, one series per setting family, points in the order measured.
std::vector<PlotPanel> panels_from(const json& bench) {
    std::vector<PlotPanel> panels;
    for (const auto& s : bench["scenes"]) {
        if (!s.contains("scene")) continue;
        PlotPanel panel;
        panel.title = fmt::format("{} ({}x{}), {} threads", s["scene"].get<std::string>(),
                                  s["width"].get<int>(), s["height"].get<int>(),
                                  bench["machine"]["threads"].get<int>());
        std::map<std::string, size_t> series_of;
        for (const auto& r : bench["runs"]) {
            if (r["scene"] != s["scene"] || !r["time_s"].is_number()) continue;
            const std::string family =
                bench_family(r["renderer"].get<std::string>(), r.value("params", json::object()));
            if (!series_of.count(family)) {
                series_of[family] = panel.series.size();
                panel.series.push_back(
                    {family, colour_for(family), family.find("adaptive") != std::string::npos, {}});
            }
            const double t = r["time_s"], e = r["rmse"];
            panel.series[series_of[family]].points.push_back(
                {t, e,
                 fmt::format("{} {}: {:.3g} s, RMSE {:.3g}", r["renderer"].get<std::string>(),
                             r["setting"].get<std::string>(), t, e)});
        }
        panels.push_back(std::move(panel));
    }
    return panels;
}

// bench.svg, bench-section.html and index.html from a bench.json (and bench.json itself
// when `with_json`).
std::string write_outputs(const json& j, const fs::path& out, bool with_json);

std::string num(const json& v, const char* f = "{:.3g}") {
    return v.is_number() ? fmt::format(fmt::runtime(f), v.get<double>()) : "–";
}

// The plot and the tables, as an HTML fragment (used by index.html and validate's report).
std::string section_html(const json& bench) {
    std::string h = "<h2 id=bench>Run time against error</h2>\n";
    const json& m = bench["machine"];
    h += fmt::format(
        "<p>Every point is one whole <code>shadeval render</code> process (median of {} runs; "
        "min–max in the table), {} threads, on {} (starting a process alone costs {:.2f} s "
        "here). Error: RMSE against a double-precision ground truth at {} spp over all pixels. "
        "Ringed points form the Pareto front.</p>\n<img src=bench.svg alt='time against "
        "error, log-log' style='max-width:100%'>\n",
        bench["runs_per_point"].get<int>(), m["threads"].get<int>(),
        html_escape(m.value("cpu", std::string("?"))), m["process_start_s"].get<double>(),
        bench["truth_spp"].get<int>());
    for (const auto& s : bench["scenes"]) {
        if (!s.contains("ground_truth")) continue;
        const json& g = s["ground_truth"];
        h += fmt::format(
            "<h3>{}</h3><p class=small>ground truth {} spp ({:.1f} s); against it, {} spp has "
            "RMSE {:.3g} (interior {:.3g}): the convergence bound.</p>\n",
            html_escape(s["scene"].get<std::string>()), g["spp"].get<int>(),
            g["seconds"].get<double>(), g["half_spp"].get<int>(),
            g["error_of_half"]["rmse"].get<double>(),
            g["error_of_half"]["rmse_interior"].get<double>());
        h += "<table class=m><tr><th>renderer</th><th>setting</th><th>time s (min–max)</th>"
             "<th>RMSE</th><th>RMSE interior</th><th>FLIP</th><th>FLIP interior</th>"
             "<th>dominated by the reference</th></tr>\n";
        for (const auto& r : bench["runs"]) {
            if (r["scene"] != s["scene"]) continue;
            std::string dom;
            if (r.contains("error"))
                dom = "error: " + html_escape(r["error"].get<std::string>());
            else if (r.contains("dominated"))
                dom = r["dominated"].get<bool>()
                          ? fmt::format("yes, by {} (time x{:.2f})",
                                        html_escape(r["dominated_by"].get<std::string>()),
                                        r["time_ratio"].get<double>())
                          : fmt::format("<b>no</b>: time ratio {}, RMSE ratio {}",
                                        num(r["time_ratio"]), num(r["rmse_ratio"]));
            h += fmt::format(
                "<tr><td>{}</td><td>{}</td><td>{} ({}–{})</td><td>{}</td><td>{}</td><td>{}</td>"
                "<td>{}</td><td>{}</td></tr>\n",
                html_escape(r["renderer"].get<std::string>()),
                html_escape(r["setting"].get<std::string>()), num(r["time_s"]),
                num(r["time_min_s"]), num(r["time_max_s"]), num(r["rmse"]), num(r["rmse_interior"]),
                num(r["flip"]), num(r["flip_interior"]), dom);
        }
        h += "</table>\n";
        if (s.contains("optimisations")) {
            h += "<table class=m><tr><th>optimisation</th><th>setting</th><th>without s</th>"
                 "<th>with s</th><th>speedup</th><th>check</th></tr>\n";
            for (const auto& o : s["optimisations"]) {
                std::string what = o["name"].get<std::string>();
                if (o.contains("skips"))
                    for (const auto& k : o["skips"])
                        what += "<br>" + html_escape(k.get<std::string>());
                h += fmt::format(
                    "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>x{:.2f}</td><td>{}</td>"
                    "</tr>\n",
                    what, html_escape(o["setting"].get<std::string>()), num(o["time_without_s"]),
                    num(o["time_with_s"]), o["speedup"].get<double>(),
                    o["bit_identical"].get<bool>()
                        ? std::string("bit-identical")
                        : fmt::format("max abs diff {} (RMSE vs truth {} → {})",
                                      num(o["max_abs_diff"]), num(o.value("rmse_without", json())),
                                      num(o.value("rmse_with", json()))));
            }
            h += "</table>\n";
        }
    }
    return h;
}

std::string index_html(const std::string& section) {
    return "<!doctype html><html lang=en><head><meta charset=utf-8><title>shadeval bench</title>"
           "<style>body{font:14px/1.4 sans-serif;margin:1.5em;color:#222}table{border-collapse:"
           "collapse;margin:.5em 0}td,th{padding:2px 6px;border:1px solid #ddd;font-size:12px;"
           "text-align:left}.small{font-size:12px;color:#555}</style></head><body>\n" +
           section + "</body></html>\n";
}

void print_summary(const json& bench) {
    std::printf("%-22s %-17s %-26s %9s %10s  %s\n", "scene", "renderer", "setting", "time_s",
                "rmse", "dominated by the reference");
    for (const auto& r : bench["runs"]) {
        std::string dom = "";
        if (r.contains("error"))
            dom = "ERROR: " + r["error"].get<std::string>();
        else if (r.contains("dominated"))
            dom = r["dominated"].get<bool>()
                      ? fmt::format("yes (time ratio {:.2f}, by {})", r["time_ratio"].get<double>(),
                                    r["dominated_by"].get<std::string>())
                      : fmt::format("NO (time ratio {}, rmse ratio {})", num(r["time_ratio"]),
                                    num(r["rmse_ratio"]));
        std::printf("%-22s %-17s %-26s %9s %10s  %s\n", r["scene"].get<std::string>().c_str(),
                    r["renderer"].get<std::string>().c_str(),
                    r["setting"].get<std::string>().c_str(), num(r["time_s"], "{:.3f}").c_str(),
                    num(r["rmse"]).c_str(), dom.c_str());
    }
}

// Absolute: every point runs as a child process in a folder of its own.
std::vector<fs::path> collect(const std::vector<std::string>& inputs, std::string& error) {
    std::vector<fs::path> files = scene_files(inputs, error);
    for (auto& f : files) f = fs::absolute(f);
    return files;
}

// "1,4,16" -> {1, 4, 16}: positive integers (squares when `square`); false after printing
// the error.
bool parse_ints(const std::string& text, const char* option, bool square, std::vector<int>& out) {
    for (const auto& item : split(text, ',')) {
        char* end = nullptr;
        const long v = std::strtol(item.c_str(), &end, 10);
        const long k = std::lround(std::sqrt(double(v)));
        if (*end != '\0' || v < 1 || v > 1 << 20 || (square && (k * k != v || k > kMaxGridK))) {
            std::fprintf(stderr, "shadeval bench: %s: '%s' is not a positive integer%s\n", option,
                         item.c_str(), square ? " square k*k" : "");
            return false;
        }
        out.push_back(int(v));
    }
    return true;
}

std::string write_outputs(const json& j, const fs::path& out, bool with_json) {
    const std::string section = section_html(j);
    std::vector<std::pair<std::string, std::string>> files = {
        {"bench.svg", loglog_svg(panels_from(j))},
        {"bench-section.html", section},
        {"index.html", index_html(section)}};
    if (with_json) files.insert(files.begin(), {"bench.json", j.dump(2) + "\n"});
    for (const auto& [name, text] : files)
        if (auto e = write_text_atomically(out / name, text); !e.empty()) return e;
    return {};
}

// --replot: the plot and pages again from DIR/bench.json, nothing run.
int replot(const fs::path& out) {
    std::ifstream in(out / "bench.json");
    json j;
    try {
        j = json::parse(in);
        if (auto e = write_outputs(j, out, false); !e.empty()) {
            std::fprintf(stderr, "shadeval bench: %s\n", e.c_str());
            return kExitUsageOrInput;
        }
    } catch (const json::exception& e) {
        std::fprintf(stderr, "shadeval bench: %s: not a bench.json: %s\n",
                     (out / "bench.json").string().c_str(), e.what());
        return kExitUsageOrInput;
    }
    print_summary(j);
    return kExitOk;
}

int run_bench(const BenchArgs& a) {
    for (const std::string& e :
         {check_threads(a.threads), check_timeout(a.timeout),
          a.runs >= 1 ? std::string() : fmt::format("--runs must be >= 1, got {}", a.runs),
          a.truth_spp >= 1
              ? std::string()
              : fmt::format("--truth-spp must be a square k*k >= 1, got {}", a.truth_spp)})
        if (!e.empty()) {
            std::fprintf(stderr, "shadeval bench: %s\n", e.c_str());
            return kExitUsageOrInput;
        }
    if (a.replot) return replot(a.out);
    BenchSettings s;
    s.renderers = split(a.renderers, ',');
    const std::set<std::string> known = {"reference", "povray", "blender", "blender-physical"};
    for (const auto& r : s.renderers)
        if (!known.count(r)) {
            std::fprintf(stderr,
                         "shadeval bench: unknown renderer '%s' (expected reference, povray, "
                         "blender, blender-physical)\n",
                         r.c_str());
            return kExitUsageOrInput;
        }
    {
        const auto has = [&](const char* r) {
            return std::find(s.renderers.begin(), s.renderers.end(), r) != s.renderers.end();
        };
        const bool blender = has("blender") || has("blender-physical");
        std::string e;
        if (given(a.cmd, "--povray") && !has("povray"))
            e = "--povray does not apply: povray is not in --renderers";
        else if (given(a.cmd, "--pov-aa") && !has("povray"))
            e = "--pov-aa does not apply: povray is not in --renderers";
        else if (given(a.cmd, "--blender") && !blender)
            e = "--blender does not apply: neither blender nor blender-physical is in --renderers";
        else if (given(a.cmd, "--samples") && !has("blender-physical"))
            e = "--samples does not apply: blender-physical is not in --renderers";
        else if (given(a.cmd, "--timeout") && !has("povray") && !blender)
            e = "--timeout does not apply: no external renderer in --renderers";
        else if (given(a.cmd, "--precisions") && !has("reference"))
            e = "--precisions does not apply: reference is not in --renderers";
        if (!e.empty()) {
            std::fprintf(stderr, "shadeval bench: %s\n", e.c_str());
            return kExitUsageOrInput;
        }
    }
    s.precisions = split(a.precisions, ',');
    for (const auto& p : s.precisions)
        if (p != "float" && p != "double") {
            std::fprintf(stderr, "shadeval bench: --precisions: '%s' is not float or double\n",
                         p.c_str());
            return kExitUsageOrInput;
        }
    if (!parse_ints(a.spp, "--spp", true, s.spp) ||
        !parse_ints(a.samples, "--samples", false, s.physical_samples))
        return kExitUsageOrInput;
    {
        const int k = int(std::lround(std::sqrt(double(a.truth_spp))));
        if (k * k != a.truth_spp || k > kMaxGridK) {
            std::fprintf(stderr, "shadeval bench: --truth-spp must be a square k*k, k <= %d\n",
                         kMaxGridK);
            return kExitUsageOrInput;
        }
    }
    // A point at the truth's own grid would measure zero error: it is left out.
    const auto at_truth =
        std::remove_if(s.spp.begin(), s.spp.end(), [&](int spp) { return spp >= a.truth_spp; });
    if (at_truth != s.spp.end())
        std::fprintf(stderr, "shadeval bench: --spp values >= --truth-spp %d left out\n",
                     a.truth_spp);
    s.spp.erase(at_truth, s.spp.end());
    for (const auto& pa : split(a.pov_aa, ',')) {
        double t = 0.0;
        int d = 0;
        if (auto e = parse_pov_aa(pa, t, d); !e.empty()) {
            std::fprintf(stderr, "shadeval bench: %s (a comma-separated list of them)\n",
                         e.c_str());
            return kExitUsageOrInput;
        }
        s.pov_aa.emplace_back(t, d);
    }
    std::string error;
    const std::vector<fs::path> files = collect(a.inputs, error);
    if (!error.empty()) {
        std::fprintf(stderr, "shadeval bench: %s\n", error.c_str());
        return kExitUsageOrInput;
    }
    const int threads =
        a.threads > 0 ? a.threads : int(std::max(1u, std::thread::hardware_concurrency()));
    const fs::path out = fs::absolute(a.out);  // the children run in a folder of their own
    std::error_code ec;
    fs::create_directories(out, ec);
    std::string tmpl = (out / "tmp-XXXXXX").string();
    if (ec || ::mkdtemp(tmpl.data()) == nullptr) {
        std::fprintf(stderr, "shadeval bench: %s: cannot create the folder\n", a.out.c_str());
        return kExitUsageOrInput;
    }
    const fs::path tmp = tmpl;

    Bench bench(a, s, threads, tmp);
    json j;
    j["format"] = "shadeval-bench/1";
    j["machine"] = machine_json(bench.self(), threads);
    j["machine"]["load_average_start"] = load_average();
    j["runs_per_point"] = a.runs;
    j["truth_spp"] = a.truth_spp;
    j["time"] = "wall time of the whole `shadeval render` process, spawn to exit";
    j["flip_mode"] = "hdr";
    j["runs"] = json::array();
    j["scenes"] = json::array();
    int exit_code = kExitOk;
    for (const auto& f : files) {
        SceneBench sb = bench.run(f, exit_code);
        for (auto& r : sb.runs) j["runs"].push_back(std::move(r));
        j["scenes"].push_back(sb.scene);
    }
    fs::remove_all(tmp, ec);
    j["machine"]["load_average_end"] = load_average();

    if (auto e = write_outputs(j, out, true); !e.empty()) {
        std::fprintf(stderr, "shadeval bench: %s\n", e.c_str());
        return kExitUsageOrInput;
    }
    print_summary(j);
    std::printf("bench: %s, %s\n", (out / "bench.json").string().c_str(),
                (out / "index.html").string().c_str());
    return exit_code;
}

}  // namespace

Command add_bench_command(CLI::App& app) {
    auto args = std::make_shared<BenchArgs>();
    CLI::App* cmd = app.add_subcommand(
        "bench",
        "Time each renderer at several settings (each a whole process) against its error "
        "from a high-sample ground truth; write DIR/bench.json, DIR/bench.svg, DIR/index.html");
    cmd->add_option("scenes", args->inputs, "Scene files or folders");
    cmd->add_flag("--replot", args->replot,
                  "Only redraw DIR/bench.svg and the pages from an existing DIR/bench.json");
    cmd->add_option("--out", args->out, "Output folder")->required();
    cmd->add_option("--renderers", args->renderers, "Comma-separated renderers")
        ->capture_default_str();
    cmd->add_option("--runs", args->runs, "Timed runs per point (median, min, max)")
        ->capture_default_str();
    cmd->add_option("--threads", args->threads, "Threads for every renderer (0: all cores)")
        ->capture_default_str();
    cmd->add_option("--truth-spp", args->truth_spp,
                    "Samples per pixel of the double-precision ground truth (a square)")
        ->capture_default_str();
    cmd->add_option("--spp", args->spp,
                    "Samples per pixel of the reference points (POV-Ray -A and Blender matched: "
                    "those <= 16)")
        ->capture_default_str();
    cmd->add_option("--precisions", args->precisions, "Reference precisions")
        ->capture_default_str();
    cmd->add_option("--pov-aa", args->pov_aa,
                    "POV-Ray adaptive anti-aliasing points, THRESHOLD:DEPTH, comma-separated")
        ->capture_default_str();
    cmd->add_option("--samples", args->samples, "Blender physical points: Cycles samples per pixel")
        ->capture_default_str();
    cmd->add_flag("!--no-optimisations", args->optimisations,
                  "Skip timing the plan skips and adaptive AA against their absence");
    add_external_renderer_options(cmd, args->povray, args->blender, args->timeout,
                                  /*readable_checks=*/true);
    args->cmd = cmd;
    return [args] { return run_bench(*args); };
}

}  // namespace shadeval
