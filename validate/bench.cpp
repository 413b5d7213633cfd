#include "validate/bench.h"

#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <thread>

#include <fmt/format.h>

#include "compare/flip.h"
#include "compare/metrics.h"
#include "core/cleanup.h"
#include "core/image_io.h"
#include "core/input_file.h"
#include "core/process.h"
#include "reference/render.h"
#include "scene/loader.h"
#include "validate/bench_json_check.h"
#include "validate/bench_optimisations.h"
#include "validate/bench_report.h"
#include "validate/out_lock.h"
#include "validate/plot.h"
#include "validate/printf_string.h"
#include "validate/timing.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

BenchErrors bench_errors(const RgbImage& truth, const RgbImage& img, const EdgeMasks& masks) {
    BenchErrors e;
    const FlipResult f = flip_hdr(truth, img);
    const PointwiseStats all = pointwise(truth, img);
    e.rmse = all.rmse;
    e.max_abs = all.max_abs;
    e.flip = f.mean;
    e.rmse_interior = pointwise(truth, img, &masks.interior).rmse;
    e.flip_interior = masked_mean(f.error_map, &masks.interior);
    return e;
}

json bench_errors_json(const BenchErrors& e) {
    return {{"rmse", e.rmse},
            {"flip", e.flip},
            {"rmse_interior", e.rmse_interior},
            {"flip_interior", e.flip_interior},
            {"max_abs", e.max_abs}};
}

namespace {

// bench.json read back by --replot (docs/limits.md).
constexpr int64_t kMaxBenchJsonBytes = int64_t(64) << 20;

// "shadeval render exited 2:\n<log tail>" on one line, for progress and the JSON's "error".
std::string one_line(const std::string& s) {
    std::string out;
    for (char c : s) out += c == '\n' ? std::string(" | ") : std::string(1, c);
    return out;
}

// What the machine was doing: CPU model, cores, load, and what starting a shadeval process
// costs (every point pays it once; dynamic linking of OpenImageIO dominates it).
json machine_json(const fs::path& self, int threads, const fs::path& tmp) {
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
    const fs::path log = tmp / "version.log";
    for (int i = 0; i < 3; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        run_process({self.string(), "--version"}, tmp, log, 60.0);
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

struct SceneBench {
    json scene;              // ground truth, optimisations
    std::vector<json> runs;  // one per point
};

class Bench {
  public:
    Bench(const BenchOptions& o, int threads, fs::path tmp, const ProgressFn& progress)
        : opt_(o),
          threads_(threads),
          tmp_(std::move(tmp)),
          progress_(progress),
          povray_(caller_path(o.povray)),
          blender_(caller_path(o.blender)) {
        povray_found_ = !find_executable(povray_).empty();
        blender_found_ = !find_executable(blender_).empty();
    }
    // The scene's points are appended to `points`.
    SceneBench run(const fs::path& file, std::vector<BenchPointResult>& points, int& exit_code);

  private:
    const BenchOptions& opt_;
    int threads_;
    fs::path tmp_;
    const ProgressFn& progress_;
    // The renderers as the caller named them: a path with a '/' made absolute here, since
    // every point's render runs in a folder of its own ("./wrap/povray" would name nothing
    // there); a bare name is looked up on PATH as given.
    const std::string povray_, blender_;
    bool povray_found_, blender_found_;

    static std::string caller_path(const std::string& program) {
        std::error_code ec;
        if (program.find('/') == std::string::npos) return program;
        const fs::path p = fs::absolute(program, ec);
        return ec ? program : p.string();
    }

    void say(const std::string& line) const {
        if (progress_) progress_(line);
    }

    // What every point's render gets: the threads, and for an external renderer its
    // executable and timeout (render refuses options that do not apply to the renderer).
    std::vector<std::string> common_args(RendererId renderer) const {
        std::vector<std::string> a = {"--threads", std::to_string(threads_)};
        switch (renderer) {
            case RendererId::Reference:
                return a;
            case RendererId::Povray:
                a.insert(a.end(), {"--povray", povray_});
                break;
            case RendererId::Blender:
            case RendererId::BlenderPhysical:
                a.insert(a.end(), {"--blender", blender_});
                break;
        }
        a.insert(a.end(), {"--timeout", fmt::format("{}", opt_.timeout)});
        return a;
    }

    // Why the renderer's program cannot run ("" when it can).
    std::string missing_program(RendererId renderer) const {
        if (renderer == RendererId::Povray && !povray_found_)
            return executable_problem("--povray", opt_.povray, "povray");
        if (runs_blender(renderer) && !blender_found_)
            return executable_problem("--blender", opt_.blender, "blender");
        return {};
    }
};

SceneBench Bench::run(const fs::path& file, std::vector<BenchPointResult>& all, int& exit_code) {
    SceneBench out;
    LoadResult loaded = load_scene_file(file);
    if (!loaded) {
        say(loaded.error);
        out.scene = {{"file", file.string()}, {"error", loaded.error}};
        exit_code = worst_exit(exit_code, kExitUsageOrInput);
        return out;
    }
    const Scene& scene = *loaded.scene;

    // Ground truth and its convergence: the same render at about half the samples.
    const int k = int(std::lround(std::sqrt(double(opt_.truth_spp))));
    const int k_half = std::max(1, int(std::lround(double(k) / std::sqrt(2.0))));
    RenderOptions topt;
    topt.threads = threads_;
    topt.grid_k = k;
    say(printf_string("bench %s: ground truth, double, %d spp ...", scene.name.c_str(), k * k));
    auto t0 = std::chrono::steady_clock::now();
    const RenderResult truth_r = render(scene, topt);
    const double truth_s = seconds_since(t0);
    const RgbImage truth = truth_r;
    const EdgeMasks masks = edge_masks(truth_r.aux);
    topt.grid_k = k_half;
    t0 = std::chrono::steady_clock::now();
    const RenderResult half_r = render(scene, topt);
    const double half_s = seconds_since(t0);
    const BenchErrors conv = bench_errors(truth, half_r, masks);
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
                   {"error_of_half", bench_errors_json(conv)}}}};
    say(printf_string("bench %s: ground truth %.1f s; %d spp against it: RMSE %.3g (interior %.3g)",
                      scene.name.c_str(), truth_s, k_half * k_half, conv.rmse, conv.rmse_interior));

    // The points, round-robin over the runs so that drifting machine load spreads over all.
    const std::vector<BenchPoint> points = bench_points(opt_.settings);
    std::vector<BenchPointResult> res(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
        res[i].scene = scene.name;
        res[i].point = points[i];
        res[i].error = missing_program(points[i].renderer);
        if (!res[i].error.empty()) res[i].exit_code = kExitRendererFailed;
    }
    for (size_t i = 0; i < points.size(); ++i)
        if (!res[i].error.empty()) {
            say(printf_string("bench %s %s %s: %s", scene.name.c_str(),
                              std::string(renderer_name(points[i].renderer)).c_str(),
                              points[i].setting.c_str(), res[i].error.c_str()));
            exit_code = worst_exit(exit_code, res[i].exit_code);
        }
    for (int run = 0; run < opt_.runs; ++run)
        for (size_t i = 0; i < points.size(); ++i) {
            BenchPointResult& pr = res[i];
            if (!pr.error.empty()) continue;
            const fs::path exr = tmp_ / fmt::format("point{}.exr", i);
            std::vector<std::string> a = points[i].render_args;
            for (const auto& c : common_args(points[i].renderer)) a.push_back(c);
            const TimedRun t =
                time_render_process(opt_.shadeval, file, exr, a, opt_.timeout + 60.0);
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
                        pr.errors = bench_errors(truth, img, masks);
                    }
                }
            }
            std::error_code ec;
            fs::remove(exr, ec);
            fs::remove(aux_path_for(exr), ec);
            say(printf_string(
                "bench %s [run %d/%d] %s %s: %s", scene.name.c_str(), run + 1, opt_.runs,
                std::string(renderer_name(points[i].renderer)).c_str(), points[i].setting.c_str(),
                pr.error.empty()
                    ? fmt::format("{:.3f} s, RMSE {:.3g}", t.seconds, pr.errors.rmse).c_str()
                    : one_line(pr.error).c_str()));
            if (!pr.error.empty()) exit_code = worst_exit(exit_code, pr.exit_code);
        }

    // Dominance: each external point against the reference's points (time and RMSE).
    std::vector<PlotPoint> ref_points;
    std::vector<size_t> ref_index;
    for (size_t i = 0; i < points.size(); ++i)
        if (res[i].error.empty()) res[i].time_s = median(res[i].times);
    for (size_t i = 0; i < points.size(); ++i)
        if (points[i].renderer == RendererId::Reference && res[i].error.empty()) {
            ref_points.push_back({res[i].time_s, res[i].errors.rmse, points[i].setting});
            ref_index.push_back(i);
        }
    for (size_t i = 0; i < points.size(); ++i) {
        const BenchPoint& p = points[i];
        const BenchPointResult& pr = res[i];
        json j = {{"scene", scene.name},
                  {"renderer", std::string(renderer_name(p.renderer))},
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
        const double t = pr.time_s;
        j["time_s"] = t;
        j["time_min_s"] = *std::min_element(pr.times.begin(), pr.times.end());
        j["time_max_s"] = *std::max_element(pr.times.begin(), pr.times.end());
        j["times_s"] = pr.times;
        j.update(bench_errors_json(pr.errors));
        if (p.renderer != RendererId::Reference) {
            const Dominance d = dominance({t, pr.errors.rmse, p.setting}, ref_points);
            j["dominated"] = d.dominated;
            j["time_ratio"] = d.time_ratio >= 0 ? json(d.time_ratio) : json(nullptr);
            j["rmse_ratio"] = d.error_ratio >= 0 ? json(d.error_ratio) : json(nullptr);
            j["dominated_by"] =
                d.time_ratio >= 0 ? json(points[ref_index[d.by]].setting) : json(nullptr);
        }
        out.runs.push_back(j);
    }
    for (auto& r : res) all.push_back(std::move(r));
    if (opt_.optimisations) {
        say(printf_string("bench %s: optimisations (in process) ...", scene.name.c_str()));
        out.scene["optimisations"] =
            bench_optimisations_json(scene, truth, masks, threads_, std::max(3, opt_.runs));
    }
    return out;
}

BenchResult usage_error(std::string message) {
    BenchResult r;
    r.exit_code = kExitUsageOrInput;
    r.error = std::move(message);
    return r;
}

}  // namespace

BenchResult run_bench(const BenchOptions& o, const ProgressFn& progress) {
    // The command checks its options with their own messages first; these guard the library.
    if (o.runs < 1) return usage_error(fmt::format("--runs must be >= 1, got {}", o.runs));
    if (o.threads < 0) return usage_error(fmt::format("--threads must be >= 0, got {}", o.threads));
    if (o.threads > 1024)  // as the CLI's kMaxThreads: beyond it oneTBB's arena crashes
        return usage_error(fmt::format("--threads must be <= 1024, got {}", o.threads));
    {
        const int k = int(std::lround(std::sqrt(double(std::max(1, o.truth_spp)))));
        if (o.truth_spp < 1 || k * k != o.truth_spp || k > kMaxGridK)
            return usage_error(fmt::format("--truth-spp must be a square k*k, k <= {}, got {}",
                                           kMaxGridK, o.truth_spp));
    }
    if (o.shadeval.empty() || find_executable(o.shadeval.string()).empty())
        return usage_error(fmt::format("the shadeval executable '{}' to time cannot be found",
                                       o.shadeval.string()));
    // Absolute: every point runs as a child process in a folder of its own.
    std::vector<std::string> inputs;
    for (const auto& s : o.scenes) inputs.push_back(s.string());
    std::string error;
    std::vector<fs::path> files = scene_files(inputs, error);
    if (!error.empty()) return usage_error(error);
    for (auto& f : files) f = fs::absolute(f);

    const int threads =
        o.threads > 0 ? o.threads : int(std::max(1u, std::thread::hardware_concurrency()));
    const fs::path out = fs::absolute(o.out);  // the children run in a folder of their own
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec)
        return usage_error(
            fmt::format("{}: cannot create the folder: {}", o.out.string(), ec.message()));
    // One writer per --out, as validate's (validate/out_lock.h).
    OutLock lock;
    if (auto e = lock.take(o.out, "bench"); !e.empty()) return usage_error(e);
    // The renders' scratch folder, TMPDIR/shadeval-bench-PID-XXXXXX: removed at the end or by
    // a signal, and, after a SIGKILL, by the next run that finds PID gone.
    std::string tmp_error;
    const fs::path tmp = cleanup::make_temp_dir("shadeval-bench", tmp_error);
    if (tmp.empty()) return usage_error(tmp_error);

    BenchResult result;
    Bench bench(o, threads, tmp, progress);
    json& j = result.json;
    j["format"] = "shadeval-bench/1";
    j["machine"] = machine_json(o.shadeval, threads, tmp);
    j["machine"]["load_average_start"] = load_average();
    j["runs_per_point"] = o.runs;
    j["truth_spp"] = o.truth_spp;
    j["time"] = "wall time of the whole `shadeval render` process, spawn to exit";
    j["flip_mode"] = "hdr";
    j["runs"] = json::array();
    j["scenes"] = json::array();
    for (const auto& f : files) {
        SceneBench sb = bench.run(f, result.points, result.exit_code);
        for (auto& r : sb.runs) j["runs"].push_back(std::move(r));
        j["scenes"].push_back(sb.scene);
    }
    fs::remove_all(tmp, ec);
    cleanup::remove_temp(tmp);
    j["machine"]["load_average_end"] = load_average();

    if (auto e = write_bench_outputs(j, out, true); !e.empty()) {
        result.error = e;
        result.exit_code = kExitUsageOrInput;
    }
    return result;
}

BenchResult replot_bench(const fs::path& out) {
    BenchResult r;
    const fs::path file = out / "bench.json";
    std::string text;
    if (auto e = read_regular_file(file, kMaxBenchJsonBytes, text); !e.empty())
        return usage_error(e);
    OutLock lock;  // the pages are rewritten: not while a bench run writes them
    if (auto e = lock.take(out, "bench"); !e.empty()) return usage_error(e);
    r.json = json::parse(text, nullptr, false);
    if (r.json.is_discarded())
        return usage_error(fmt::format("{}: not a bench.json: malformed JSON", file.string()));
    if (auto e = bench_json_error(r.json); !e.empty())
        return usage_error(fmt::format("{}: not a bench.json: {}", file.string(), e));
    try {
        if (auto e = write_bench_outputs(r.json, out, false); !e.empty()) return usage_error(e);
    } catch (const json::exception& e) {
        // A shape bench_json_error does not know of: still an input error, with the file.
        return usage_error(fmt::format("{}: not a bench.json: {}", file.string(), e.what()));
    }
    return r;
}

}  // namespace shadeval
