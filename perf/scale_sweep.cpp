// scale_sweep: how POV-Ray and the reference scale with the scene, on generated scenes that grow
// in one dimension (perf/scale_scenes.h: a crowd of N spheres and boxes, a mesh of N
// triangles), every point in the same run, both renderers on 1 thread at 1 spp, the reference
// in double:
//
//   scale_sweep [--out DIR] [--points crowd:1000,mesh:1e5,...] [--runs R] [--scale F]
//               [--povray EXE] [--shadeval EXE] [--timeout S] [--scenes DIR]
//   scale_sweep --write-scenes DIR [--points ...] [--scale F]
//
// Per point and run: POV-Ray renders the standalone export (what `shadeval export --to povray`
// writes; -A, +WT1, one pass since both lights cast shadows) and its own Parse, Bounding and
// Trace Times and ray counts are read from its statistics; the reference runs in
// perf/scale_reference, a program that links the renderer alone and times the scene load and
// render() (threads 1): set-up = load + (render()'s wall time - the pixel loops), loop =
// RenderStats::loop_seconds. Then, once per point, `shadeval render SCENE -o OUT.exr
// --threads 1` (the command a user runs: its peak memory includes OpenImageIO's libraries,
// its wall time their loading). Peak memory is each process's ru_maxrss from wait4(), taken
// by perf/measured_exec (a small parent, so that the number is the process's own); the same
// for an empty scene gives each process's floor. Medians of R runs, interleaved. Writes
// DIR/scale_sweep.json, .txt (the table) and .svg (time per ray against N, log-log).
//
// Exit 0; 1 when a reference run failed or timed out (reported in the outputs); 2 on a usage
// or input error; 3 when POV-Ray is missing or fails (reported, never skipped).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/cleanup.h"
#include "core/exit_codes.h"
#include "core/image_io.h"
#include "core/process.h"
#include "exporters/pov/pov_writer.h"
#include "perf/pov_stats.h"
#include "perf/scale_scenes.h"
#include "scene/loader.h"
#include "validate/plot.h"
#include "validate/renderers.h"
#include "validate/timing.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using shadeval::perf::ScalePoint;

constexpr int kThreads = 1;
constexpr const char* kManifest = "scale_scenes.json";

struct Args {
    std::string out = "out/scale-sweep";
    std::string points_text;
    std::vector<ScalePoint> points = shadeval::perf::default_points();
    int runs = 3;
    double scale = 1.0;
    std::string povray = "povray";
    double timeout = 3600.0;
    std::string scenes;        // keep the scenes (and POV-Ray's files) here
    std::string write_scenes;  // only write the scenes
    std::string shadeval;      // default: the build's, beside this program's folder
    std::string pov_export, result;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return shadeval::seconds_since(t0);
}

std::string read_text(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// ---- The children (each a mode of this program, so that its peak memory is its own). ----

// --pov-export SCENE --result DIR: the standalone POV-Ray files, and DIR/export.json.
int pov_export_child(const Args& a) {
    shadeval::LoadResult loaded = shadeval::load_scene_file(a.pov_export);
    if (!loaded) {
        std::fprintf(stderr, "%s\n", loaded.error.c_str());
        return shadeval::kExitUsageOrInput;
    }
    const shadeval::Scene& scene = *loaded.scene;
    const fs::path dir = a.result;
    if (auto e = shadeval::export_scene(shadeval::RendererId::Povray, scene, dir); !e.empty()) {
        std::fprintf(stderr, "%s\n", e.c_str());
        return shadeval::kExitUsageOrInput;
    }
    const json out = {{"stem", shadeval::pov::file_stem(scene)},
                      {"passes", shadeval::pov::passes(scene).size()},
                      {"width", scene.image.width},
                      {"height", scene.image.height}};
    if (auto e = shadeval::write_text_atomically(dir / "export.json", out.dump(2) + "\n");
        !e.empty()) {
        std::fprintf(stderr, "%s\n", e.c_str());
        return shadeval::kExitUsageOrInput;
    }
    return shadeval::kExitOk;
}

// --write-scenes DIR: the scenes, and DIR/scale_scenes.json listing them.
int write_scenes(const Args& a) {
    json list = json::array();
    for (const ScalePoint& p : a.points) {
        const auto t0 = std::chrono::steady_clock::now();
        shadeval::perf::ScaleScene s;
        if (auto e = shadeval::perf::write_scene(p, a.write_scenes, a.scale, s); !e.empty()) {
            std::fprintf(stderr, "scale_sweep: %s: %s\n", s.name.c_str(), e.c_str());
            return shadeval::kExitUsageOrInput;
        }
        std::printf("%s: %dx%d, %ld spheres, %ld boxes, %ld planes, %ld triangles (%.1f s)\n",
                    s.json.string().c_str(), s.width, s.height, s.spheres, s.boxes, s.planes,
                    s.triangles, seconds_since(t0));
        std::fflush(stdout);
        list.push_back({{"name", s.name},
                        {"kind", shadeval::perf::kind_name(p.kind)},
                        {"n", p.n},
                        {"json", s.json.filename().string()},
                        {"obj", s.obj.empty() ? "" : s.obj.filename().string()},
                        {"width", s.width},
                        {"height", s.height},
                        {"spheres", s.spheres},
                        {"boxes", s.boxes},
                        {"planes", s.planes},
                        {"triangles", s.triangles},
                        {"vertices", s.vertices}});
    }
    const json manifest = {
        {"format", "shadeval-scale-scenes/1"}, {"scale", a.scale}, {"scenes", list}};
    if (auto e = shadeval::write_text_atomically(fs::path(a.write_scenes) / kManifest,
                                                 manifest.dump(2) + "\n");
        !e.empty()) {
        std::fprintf(stderr, "scale_sweep: %s\n", e.c_str());
        return shadeval::kExitUsageOrInput;
    }
    return shadeval::kExitOk;
}

// ---- The sweep. ----

fs::path self_exe() {
    std::error_code ec;
    const fs::path p = fs::read_symlink("/proc/self/exe", ec);
    return ec ? fs::path() : p;
}

double mb(long kib) {
    return double(kib) * 1024.0 / 1e6;
}

// The paths a sweep needs: this program (its children), measured_exec and scale_reference
// beside it, and the shadeval command.
struct Tools {
    fs::path exe, launcher, reference, cli;
    std::string povray;  // absolute: the processes run in other folders
};

// A process run through measured_exec (perf/measured_exec.cpp), so that its ru_maxrss is its
// own, not this process's pages that Linux counts for a child between fork and exec.
struct Measured {
    shadeval::ProcessResult process;
    double rss_mb = 0.0;  // 0 when measured_exec wrote none
};
Measured run_measured(const Tools& t, std::vector<std::string> argv, const fs::path& cwd,
                      const fs::path& log, double timeout) {
    fs::path usage = log;
    usage.replace_extension(".rusage");
    std::error_code ec;
    fs::remove(log, ec);
    fs::remove(usage, ec);
    argv.insert(argv.begin(), {t.launcher.string(), usage.string()});
    Measured m;
    m.process = shadeval::run_process(argv, cwd, log, timeout);
    std::ifstream in(usage);
    std::string key;
    long kib = 0;
    if (in >> key >> kib && key == "max_rss_kib") m.rss_mb = mb(kib);
    return m;
}

struct PovRun {
    double parse = 0, bounding = 0, trace = 0, rays = 0, shadow_tests = 0, rss_mb = 0;
    double peak_used_mb = -1;  // POV-Ray's "Peak memory used", when printed
};
struct RefRun {
    double load = 0, setup = 0, loop = 0, primary = 0, shadow = 0, rss_mb = 0;
};
struct CliRun {
    double wall = 0, rss_mb = 0;
};

struct Point {
    json scene;  // the manifest's entry
    std::string name;
    std::vector<PovRun> pov;
    std::vector<RefRun> ref;
    std::optional<CliRun> cli;
    std::string pov_error, ref_error, cli_error;
    bool ref_timed_out = false;
};

// The export of `scene` into `dir`, as `shadeval export --to povray` writes it, and its facts
// (stem, passes, size); "" or the error.
std::string export_povray(const Args& a, const Tools& t, const fs::path& scene, const fs::path& dir,
                          json& exported) {
    const shadeval::ProcessResult x = shadeval::run_process(
        {t.exe.string(), "--pov-export", scene.string(), "--result", dir.string()},
        dir.parent_path(), dir.parent_path() / "export.log", a.timeout);
    if (!x.ok()) return x.describe("the POV-Ray export");
    try {
        exported = json::parse(read_text(dir / "export.json"));
    } catch (const std::exception& e) {
        return fmt::format("{}: {}", (dir / "export.json").string(), e.what());
    }
    return {};
}

// One POV-Ray run of every pass of the export in `dir` (their times and counts summed; the
// peak memory is the largest pass's); "" or the error.
std::string run_povray(const Args& a, const Tools& t, const fs::path& dir, const json& exported,
                       int run, PovRun& out) {
    const std::string stem = exported.at("stem");
    const size_t passes = exported.at("passes");
    const int w = exported.at("width"), h = exported.at("height");
    out = PovRun{};
    for (size_t p = 1; p <= passes; ++p) {
        const fs::path log = dir / fmt::format("pass{}-run{}.log", p, run);
        const Measured m = run_measured(
            t, shadeval::perf::pov_pass_argv(t.povray, stem, w, h, kThreads, int(p), passes), dir,
            log, a.timeout);
        if (!m.process.ok()) return m.process.describe("povray");
        const shadeval::perf::PovStats s = shadeval::perf::read_pov_stats(log);
        if (s.trace_seconds < 0 || s.parse_seconds < 0 || s.bounding_seconds < 0 || s.rays < 0)
            return fmt::format(
                "povray exited 0 but its statistics (Parse, Bounding, Trace Time, Rays) are "
                "not all in {}",
                log.string());
        if (!(m.rss_mb > 0)) return "measured_exec reported no peak memory for povray";
        out.parse += s.parse_seconds;
        out.bounding += s.bounding_seconds;
        out.trace += s.trace_seconds;
        out.rays += s.rays;
        out.shadow_tests += std::max(0.0, s.shadow_ray_tests);
        out.rss_mb = std::max(out.rss_mb, m.rss_mb);
        if (s.peak_memory_bytes >= 0)
            out.peak_used_mb = std::max(out.peak_used_mb, s.peak_memory_bytes / 1e6);
    }
    return {};
}

// One reference child; "" or the error (timed_out set when it was the timeout).
std::string run_reference(const Args& a, const Tools& t, const fs::path& scene, const fs::path& dir,
                          int run, RefRun& out, bool& timed_out) {
    const fs::path result = dir / fmt::format("reference-run{}.json", run);
    std::error_code ec;
    fs::remove(result, ec);
    const Measured m = run_measured(t, {t.reference.string(), scene.string(), result.string()}, dir,
                                    dir / fmt::format("reference-run{}.log", run), a.timeout);
    timed_out = m.process.timed_out;
    if (m.process.timed_out)
        return fmt::format("the reference timed out after {:g} s (--timeout)", a.timeout);
    if (!m.process.ok()) return m.process.describe("scale_reference");
    if (!(m.rss_mb > 0)) return "measured_exec reported no peak memory for the reference";
    try {
        const json j = json::parse(read_text(result));
        out.load = j.at("load_s");
        out.loop = j.at("loop_s");
        out.setup = out.load + (double(j.at("render_s")) - out.loop);
        out.primary = j.at("primary_rays");
        out.shadow = j.at("shadow_rays");
        out.rss_mb = m.rss_mb;
    } catch (const std::exception& e) {
        return fmt::format("{}: {}", result.string(), e.what());
    }
    return {};
}

// One `shadeval render` of the scene on one thread; "" or the error.
std::string run_cli(const Args& a, const Tools& t, const fs::path& scene, const fs::path& dir,
                    CliRun& out) {
    const auto t0 = std::chrono::steady_clock::now();
    const Measured m = run_measured(t,
                                    {t.cli.string(), "render", scene.string(), "-o",
                                     (dir / "cli.exr").string(), "--threads", "1"},
                                    dir, dir / "cli.log", a.timeout);
    out.wall = seconds_since(t0);
    if (!m.process.ok()) return m.process.describe("shadeval render");
    if (!(m.rss_mb > 0)) return "measured_exec reported no peak memory for shadeval render";
    out.rss_mb = m.rss_mb;
    return {};
}

template <class Run>
double med(const std::vector<Run>& runs, double Run::*field) {
    std::vector<double> v;
    for (const Run& r : runs) v.push_back(r.*field);
    return shadeval::median(v);
}

template <class Run>
std::vector<double> all(const std::vector<Run>& runs, double Run::*field) {
    std::vector<double> v;
    for (const Run& r : runs) v.push_back(r.*field);
    return v;
}

// A ray count (every run of a point traces the same rays).
uint64_t count(double v) {
    return uint64_t(std::llround(v));
}

// The row of one point: medians, ratios, and every run.
json point_json(const Point& p, const Args& a) {
    json j = {{"name", p.name},
              {"kind", p.scene.at("kind")},
              {"n", p.scene.at("n")},
              {"width", p.scene.at("width")},
              {"height", p.scene.at("height")},
              {"spheres", p.scene.at("spheres")},
              {"boxes", p.scene.at("boxes")},
              {"triangles", p.scene.at("triangles")}};
    std::optional<double> pov_trace, pov_setup, ref_loop, ref_setup;
    if (p.pov_error.empty() && !p.pov.empty()) {
        const double parse = med(p.pov, &PovRun::parse), bounding = med(p.pov, &PovRun::bounding);
        const double trace = med(p.pov, &PovRun::trace);
        const double rays = p.pov[0].rays + p.pov[0].shadow_tests;
        const double peak_used = med(p.pov, &PovRun::peak_used_mb);
        pov_trace = trace;
        std::vector<double> setups;
        for (const PovRun& r : p.pov) setups.push_back(r.parse + r.bounding);
        pov_setup = shadeval::median(setups);
        j["povray"] = {{"parse_s", parse},
                       {"bounding_s", bounding},
                       {"parse_bounding_s", *pov_setup},
                       {"trace_s", trace},
                       {"camera_rays", count(p.pov[0].rays)},
                       {"shadow_ray_tests", count(p.pov[0].shadow_tests)},
                       {"rays", count(rays)},
                       {"ns_per_ray", trace * 1e9 / std::max(rays, 1.0)},
                       {"peak_rss_mb", med(p.pov, &PovRun::rss_mb)},
                       {"peak_memory_used_mb", peak_used >= 0 ? json(peak_used) : json(nullptr)},
                       {"runs",
                        {{"parse_s", all(p.pov, &PovRun::parse)},
                         {"bounding_s", all(p.pov, &PovRun::bounding)},
                         {"trace_s", all(p.pov, &PovRun::trace)},
                         {"peak_rss_mb", all(p.pov, &PovRun::rss_mb)}}}};
    } else {
        j["povray"] = {{"error", p.pov_error}};
    }
    if (p.ref_error.empty() && !p.ref.empty()) {
        const double loop = med(p.ref, &RefRun::loop), setup = med(p.ref, &RefRun::setup);
        const double rays = p.ref[0].primary + p.ref[0].shadow;
        ref_loop = loop;
        ref_setup = setup;
        j["reference"] = {{"load_s", med(p.ref, &RefRun::load)},
                          {"setup_s", setup},
                          {"loop_s", loop},
                          {"primary_rays", count(p.ref[0].primary)},
                          {"shadow_rays", count(p.ref[0].shadow)},
                          {"rays", count(rays)},
                          {"ns_per_ray", loop * 1e9 / std::max(rays, 1.0)},
                          {"peak_rss_mb", med(p.ref, &RefRun::rss_mb)},
                          {"runs",
                           {{"load_s", all(p.ref, &RefRun::load)},
                            {"setup_s", all(p.ref, &RefRun::setup)},
                            {"loop_s", all(p.ref, &RefRun::loop)},
                            {"peak_rss_mb", all(p.ref, &RefRun::rss_mb)}}}};
    } else {
        j["reference"] = {{"error", p.ref_error}};
        if (p.ref_timed_out) {
            j["reference"]["timed_out"] = true;
            j["reference"]["timeout_s"] = a.timeout;
        }
    }
    if (p.cli)
        j["cli"] = {{"peak_rss_mb", p.cli->rss_mb}, {"wall_s", p.cli->wall}};
    else
        j["cli"] = {{"error", p.cli_error.empty() ? std::string("not run") : p.cli_error}};
    j["trace_ratio"] =
        pov_trace && ref_loop ? json(*pov_trace / std::max(*ref_loop, 1e-9)) : json(nullptr);
    j["setup_ratio"] =
        pov_setup && ref_setup ? json(*pov_setup / std::max(*ref_setup, 1e-9)) : json(nullptr);
    // A reference that timed out bounds the ratio: its loop took longer than the timeout.
    if (pov_trace && p.ref_timed_out) j["trace_ratio_below"] = *pov_trace / a.timeout;
    return j;
}

// A number of the table, or "-" when absent.
std::string cell(const json& j, const char* fmt_spec, const char* key) {
    if (!j.contains(key) || !j.at(key).is_number()) return "-";
    return fmt::format(fmt::runtime(fmt_spec), j.at(key).get<double>());
}

std::string si(double x) {
    for (auto [unit, div] : {std::pair{"G", 1e9}, {"M", 1e6}, {"k", 1e3}})
        if (std::abs(x) >= div) return fmt::format("{:.2f}{}", x / div, unit);
    return fmt::format("{:.0f}", x);
}

std::string table(const json& rows, const json& meta) {
    std::string t = fmt::format(
        "Scale sweep, {} UTC: 1 thread, 1 spp, reference in double; medians of {} run(s); "
        "image scale {}.\n"
        "POV-Ray: parse+bounding and trace are its own Parse, Bounding and Trace Times; rays = "
        "Rays + Shadow Ray Tests.\n"
        "Reference: set-up = scene load + render() outside the pixel loops; loop = the pixel "
        "loops; rays = primary + shadow.\n"
        "trace ratio = POV-Ray trace / reference loop; set-up ratio = POV-Ray parse+bounding / "
        "reference set-up. MB = peak resident set (ru_maxrss) of the process: ref the renderer "
        "alone (perf/scale_reference), cli `shadeval render -o OUT.exr --threads 1` (one run; "
        "cli s its wall time, process start and EXR writing included); of an empty scene (1x1 "
        "pixel, no objects): POV-Ray {:.1f} MB, reference {:.1f} MB, cli {:.1f} MB.\n\n",
        meta.at("date").get<std::string>(), meta.at("runs").get<int>(),
        meta.at("scale").get<double>(), meta.at("empty_scene_rss_mb").at("povray").get<double>(),
        meta.at("empty_scene_rss_mb").at("reference").get<double>(),
        meta.at("empty_scene_rss_mb").at("cli").get<double>());
    t += fmt::format(
        "{:<14} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} "
        "{:>8} {:>8} {:>8}\n",
        "point", "size", "pov set", "pov trc", "ref set", "ref loop", "trace x", "set-up x",
        "pov MB", "ref MB", "cli MB", "cli s", "pov rays", "ref rays", "pov ns", "ref ns");
    for (const json& r : rows) {
        const json& pov = r.at("povray");
        const json& ref = r.at("reference");
        const json& cli = r.at("cli");
        std::string ref_loop = cell(ref, "{:.4f}", "loop_s");
        std::string ratio = cell(r, "{:.3g}", "trace_ratio");
        if (ref.value("timed_out", false)) {
            ref_loop = fmt::format(">{:g}", ref.at("timeout_s").get<double>());
            if (r.contains("trace_ratio_below"))
                ratio = fmt::format("<{:.3g}", r.at("trace_ratio_below").get<double>());
        }
        t += fmt::format(
            "{:<14} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} "
            "{:>8} {:>8} {:>8}\n",
            r.at("name").get<std::string>(),
            fmt::format("{}x{}", r.at("width").get<int>(), r.at("height").get<int>()),
            cell(pov, "{:.3f}", "parse_bounding_s"), cell(pov, "{:.3f}", "trace_s"),
            cell(ref, "{:.4f}", "setup_s"), ref_loop, ratio, cell(r, "{:.3g}", "setup_ratio"),
            cell(pov, "{:.1f}", "peak_rss_mb"), cell(ref, "{:.1f}", "peak_rss_mb"),
            cell(cli, "{:.1f}", "peak_rss_mb"), cell(cli, "{:.3f}", "wall_s"),
            pov.contains("rays") ? si(pov.at("rays").get<double>()) : "-",
            ref.contains("rays") ? si(ref.at("rays").get<double>()) : "-",
            cell(pov, "{:.0f}", "ns_per_ray"), cell(ref, "{:.0f}", "ns_per_ray"));
    }
    for (const json& r : rows)
        for (const char* who : {"povray", "reference", "cli"})
            if (r.at(who).contains("error"))
                t += fmt::format("{} {}: {}\n", r.at("name").get<std::string>(), who,
                                 r.at(who).at("error").get<std::string>());
    return t;
}

std::string plot(const json& rows) {
    shadeval::PlotPanel panel;
    panel.title = "time per ray against scene size (1 thread, 1 spp)";
    for (const char* kind : {"crowd", "mesh"})
        for (const char* who : {"povray", "reference"}) {
            shadeval::PlotSeries s;
            s.name = fmt::format("{} {} ({})", kind,
                                 who == std::string("povray") ? "POV-Ray" : "reference",
                                 kind == std::string("crowd") ? "N objects" : "N triangles");
            s.colour = who == std::string("povray") ? "#d62728" : "#1f77b4";
            s.dashed = kind == std::string("mesh");
            for (const json& r : rows)
                if (r.at("kind") == kind && r.at(who).contains("ns_per_ray"))
                    s.points.push_back(
                        {r.at("n").get<double>(), r.at(who).at("ns_per_ray").get<double>(),
                         fmt::format("{} {}: {:.0f} ns/ray", r.at("name").get<std::string>(), who,
                                     r.at(who).at("ns_per_ray").get<double>())});
            panel.series.push_back(std::move(s));
        }
    shadeval::PlotAxes axes;
    axes.x_label = "N (crowd: objects; mesh: triangles)";
    axes.y_label = "ns per ray (POV-Ray trace time, reference loop time)";
    axes.pareto_front = false;
    return shadeval::loglog_svg({panel}, axes);
}

std::string today_utc() {
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M", &tm);
    return buf;
}

// The folder the scenes go to: --scenes (kept), else a temporary one, removed on every way out.
class WorkDir {
  public:
    std::string open(const std::string& keep) {
        if (!keep.empty()) {
            path_ = keep;
            std::error_code ec;
            fs::create_directories(path_, ec);
            if (ec) return fmt::format("{}: cannot create the folder: {}", keep, ec.message());
            return {};
        }
        std::string e;
        path_ = shadeval::cleanup::make_temp_dir("shadeval-scale-sweep", e);
        temporary_ = !path_.empty();
        return e;
    }
    ~WorkDir() {
        if (!temporary_) return;
        std::error_code ec;
        fs::remove_all(path_, ec);
        shadeval::cleanup::remove_temp(path_);
    }
    const fs::path& path() const { return path_; }

  private:
    fs::path path_;
    bool temporary_ = false;
};

// The smallest scene (1 x 1 pixel, no lights, no objects): what each renderer's process
// costs in memory before the scene adds anything.
constexpr const char* kEmptyScene = R"({
  "format": "shadeval-scene/1",
  "name": "empty",
  "description": "scale_sweep's memory floor: one pixel, nothing in the scene",
  "image": { "width": 1, "height": 1 },
  "camera": { "type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0], "fov_y": 40 }
}
)";

int sweep(const Args& a) {
    if (auto e = shadeval::executable_problem("--povray", a.povray, "povray"); !e.empty()) {
        std::fprintf(stderr, "scale_sweep: %s\n", e.c_str());
        return shadeval::kExitRendererFailed;
    }
    Tools t;
    t.exe = self_exe();
    t.launcher = t.exe.parent_path() / "measured_exec";
    t.reference = t.exe.parent_path() / "scale_reference";
    t.cli = a.shadeval.empty() ? t.exe.parent_path().parent_path() / "shadeval"
                               : fs::path(shadeval::find_executable(a.shadeval));
    std::error_code ec;
    t.povray = fs::absolute(shadeval::find_executable(a.povray), ec).string();
    if (t.exe.empty() || shadeval::find_executable(t.launcher.string()).empty()) {
        std::fprintf(stderr,
                     "scale_sweep: cannot find measured_exec beside this program (%s); build "
                     "the measured_exec target\n",
                     t.launcher.string().c_str());
        return shadeval::kExitUsageOrInput;
    }
    if (shadeval::find_executable(t.reference.string()).empty()) {
        std::fprintf(stderr,
                     "scale_sweep: cannot find scale_reference beside this program (%s); build "
                     "the scale_reference target\n",
                     t.reference.string().c_str());
        return shadeval::kExitUsageOrInput;
    }
    if (t.cli.empty() || shadeval::find_executable(t.cli.string()).empty()) {
        std::fprintf(stderr,
                     "scale_sweep: cannot find the shadeval command (%s); build it, or name it "
                     "with --shadeval\n",
                     a.shadeval.empty() ? t.cli.string().c_str() : a.shadeval.c_str());
        return shadeval::kExitUsageOrInput;
    }
    t.cli = fs::absolute(t.cli, ec);
    const fs::path out = a.out;
    fs::create_directories(out, ec);
    if (ec) {
        std::fprintf(stderr, "scale_sweep: %s: %s\n", out.string().c_str(), ec.message().c_str());
        return shadeval::kExitUsageOrInput;
    }
    WorkDir work_dir;
    if (auto e = work_dir.open(a.scenes); !e.empty()) {
        std::fprintf(stderr, "scale_sweep: %s\n", e.c_str());
        return shadeval::kExitUsageOrInput;
    }
    const fs::path& work = work_dir.path();
    const auto start = std::chrono::steady_clock::now();
    auto progress = [&](const std::string& s) {
        std::fprintf(stderr, "scale_sweep [%6.0f s] %s\n", seconds_since(start), s.c_str());
    };

    // Written by a child: this process stays small (it holds no scene at any time).
    progress(fmt::format("writing {} scene(s) into {}", a.points.size(), work.string()));
    std::vector<std::string> gen = {t.exe.string(), "--write-scenes", work.string(), "--scale",
                                    fmt::format("{:.17g}", a.scale)};
    if (!a.points_text.empty()) gen.insert(gen.end(), {"--points", a.points_text});
    const shadeval::ProcessResult g =
        shadeval::run_process(gen, work, work / "write-scenes.log", a.timeout);
    if (!g.ok()) {
        std::fprintf(stderr, "scale_sweep: %s\n", g.describe("writing the scenes").c_str());
        return shadeval::kExitUsageOrInput;
    }
    const json manifest = json::parse(read_text(work / kManifest));

    // The memory floor of each renderer's process, from the empty scene.
    json floor = {{"povray", 0.0}, {"reference", 0.0}, {"cli", 0.0}};
    {
        const fs::path dir = work / "empty";
        fs::create_directories(dir / "povray", ec);
        const fs::path scene = dir / "empty.json";
        if (auto e = shadeval::write_text_atomically(scene, kEmptyScene); !e.empty()) {
            std::fprintf(stderr, "scale_sweep: %s\n", e.c_str());
            return shadeval::kExitUsageOrInput;
        }
        json exported;
        PovRun pr;
        std::string e = export_povray(a, t, scene, dir / "povray", exported);
        if (e.empty()) e = run_povray(a, t, dir / "povray", exported, 1, pr);
        if (!e.empty()) {
            std::fprintf(stderr, "scale_sweep: the empty scene: %s\n", e.c_str());
            return shadeval::kExitRendererFailed;
        }
        RefRun rr;
        bool timed_out = false;
        if (e = run_reference(a, t, scene, dir, 1, rr, timed_out); !e.empty()) {
            std::fprintf(stderr, "scale_sweep: the empty scene: %s\n", e.c_str());
            return shadeval::kExitComparisonFailed;
        }
        CliRun cr;
        if (e = run_cli(a, t, scene, dir, cr); !e.empty()) {
            std::fprintf(stderr, "scale_sweep: the empty scene: %s\n", e.c_str());
            return shadeval::kExitComparisonFailed;
        }
        floor = {{"povray", pr.rss_mb}, {"reference", rr.rss_mb}, {"cli", cr.rss_mb}};
        progress(
            fmt::format("empty scene: povray {:.1f} MB, reference {:.1f} MB, shadeval "
                        "render {:.1f} MB ({:.3f} s)",
                        pr.rss_mb, rr.rss_mb, cr.rss_mb, cr.wall));
    }

    std::vector<Point> points;
    int status = shadeval::kExitOk;
    for (const json& sc : manifest.at("scenes")) {
        Point p;
        p.scene = sc;
        p.name = sc.at("name");
        const fs::path scene = work / sc.at("json").get<std::string>();
        const fs::path dir = work / p.name;
        const fs::path pov_dir = dir / "povray";
        fs::create_directories(pov_dir, ec);
        json exported;
        p.pov_error = export_povray(a, t, scene, pov_dir, exported);
        // Interleaved, so that a change in the machine's load falls on both renderers.
        for (int run = 1; run <= a.runs; ++run) {
            if (p.pov_error.empty()) {
                PovRun pr;
                progress(fmt::format("{} run {}/{}: povray", p.name, run, a.runs));
                p.pov_error = run_povray(a, t, pov_dir, exported, run, pr);
                if (p.pov_error.empty()) {
                    p.pov.push_back(pr);
                    progress(fmt::format(
                        "{} run {}/{}: povray parse {:.3f} s, bounding {:.3f} s, trace {:.3f} s, "
                        "{:.1f} MB",
                        p.name, run, a.runs, pr.parse, pr.bounding, pr.trace, pr.rss_mb));
                }
            }
            if (p.ref_error.empty()) {
                RefRun rr;
                progress(fmt::format("{} run {}/{}: reference", p.name, run, a.runs));
                p.ref_error = run_reference(a, t, scene, dir, run, rr, p.ref_timed_out);
                if (p.ref_error.empty()) {
                    p.ref.push_back(rr);
                    progress(fmt::format(
                        "{} run {}/{}: reference set-up {:.4f} s, loop {:.4f} s, {:.1f} MB", p.name,
                        run, a.runs, rr.setup, rr.loop, rr.rss_mb));
                }
            }
        }
        if (p.ref_error.empty()) {  // the command a user runs, once
            CliRun cr;
            progress(fmt::format("{}: shadeval render", p.name));
            p.cli_error = run_cli(a, t, scene, dir, cr);
            if (p.cli_error.empty()) {
                p.cli = cr;
                progress(fmt::format("{}: shadeval render {:.3f} s, {:.1f} MB", p.name, cr.wall,
                                     cr.rss_mb));
            }
        }
        if (!p.cli_error.empty()) {
            std::fprintf(stderr, "scale_sweep: %s: %s\n", p.name.c_str(), p.cli_error.c_str());
            status = shadeval::worst_exit(status, shadeval::kExitComparisonFailed);
        }
        if (!p.pov_error.empty()) {
            std::fprintf(stderr, "scale_sweep: %s: %s\n", p.name.c_str(), p.pov_error.c_str());
            status = shadeval::worst_exit(status, shadeval::kExitRendererFailed);
        }
        if (!p.ref_error.empty()) {
            std::fprintf(stderr, "scale_sweep: %s: %s\n", p.name.c_str(), p.ref_error.c_str());
            status = shadeval::worst_exit(status, shadeval::kExitComparisonFailed);
        }
        points.push_back(std::move(p));
    }

    json rows = json::array();
    for (const Point& p : points) rows.push_back(point_json(p, a));
    json doc = {{"format", "shadeval-scale-sweep/1"},
                {"date", today_utc()},
                {"threads", kThreads},
                {"spp", 1},
                {"precision", "double"},
                {"runs", a.runs},
                {"scale", a.scale},
                {"timeout_s", a.timeout},
                {"povray", t.povray},
                {"hardware_threads", ::sysconf(_SC_NPROCESSORS_ONLN)},
                {"empty_scene_rss_mb", floor},
                {"wall_s", seconds_since(start)}};
    const std::string text = table(rows, doc);
    doc["points"] = rows;
    std::fputs(text.c_str(), stdout);
    if (auto e = shadeval::write_texts_atomically({{out / "scale_sweep.json", doc.dump(2) + "\n"},
                                                   {out / "scale_sweep.txt", text},
                                                   {out / "scale_sweep.svg", plot(rows)}});
        !e.empty()) {
        std::fprintf(stderr, "scale_sweep: %s\n", e.c_str());
        status = shadeval::worst_exit(status, shadeval::kExitUsageOrInput);
    }
    return status;
}

}  // namespace

int main(int argc, char** argv) {
    shadeval::cleanup::install();
    Args a;
    CLI::App app{
        "scale_sweep: POV-Ray and the reference on generated scenes of growing size (a crowd of "
        "N spheres and boxes, a smooth mesh of N triangles), 1 thread, 1 spp, every point in "
        "one run.\nWrites OUT/scale_sweep.json, .txt and .svg. Exit codes: 0 ok, 1 a reference "
        "run failed or timed out, 2 usage or input error, 3 POV-Ray missing or failed."};
    app.add_option("--out", a.out, "Output folder (default out/scale-sweep)");
    app.add_option("--points", a.points_text,
                   "Points to run, KIND:N,... (default crowd:10,crowd:100,crowd:1000,"
                   "crowd:10000,crowd:100000,mesh:1e3,mesh:1e4,mesh:1e5,mesh:1e6)");
    app.add_option("--runs", a.runs, "Runs per point; medians are reported (default 3)")
        ->check(CLI::Range(1, 100));
    app.add_option("--scale", a.scale, "Image size factor (default 1: crowd 480x360, mesh 640x480)")
        ->check(CLI::Range(1e-3, 16.0));
    app.add_option("--povray", a.povray, "POV-Ray executable (default povray on PATH)");
    app.add_option("--shadeval", a.shadeval,
                   "The shadeval command measured once per point (default: the build's, "
                   "../shadeval from this program)");
    app.add_option("--timeout", a.timeout,
                   "Limit per process in seconds (default 3600); a reference run that hits it "
                   "is reported as timed out (exit 1), a POV-Ray run as failed (exit 3)")
        ->check(CLI::Range(1e-3, 1e6));
    app.add_option("--scenes", a.scenes,
                   "Write the scenes, POV-Ray's files and the logs here and keep them (default: "
                   "a temporary folder, removed)");
    app.add_option("--write-scenes", a.write_scenes,
                   "Only write the scenes (JSON + OBJ) into this folder, with scale_scenes.json");
    app.add_option("--pov-export", a.pov_export)->group("");
    app.add_option("--result", a.result)->group("");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? shadeval::kExitOk : shadeval::kExitUsageOrInput;
    }
    if (!a.points_text.empty())
        if (auto e = shadeval::perf::parse_points(a.points_text, a.points); !e.empty()) {
            std::fprintf(stderr, "scale_sweep: --points %s\n", e.c_str());
            return shadeval::kExitUsageOrInput;
        }
    try {
        if (!a.pov_export.empty()) return pov_export_child(a);
        if (!a.write_scenes.empty()) return write_scenes(a);
        return sweep(a);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "scale_sweep: %s\n", e.what());
        return shadeval::kExitUsageOrInput;
    }
}
