// trace_ratio: the reference's render-loop time against POV-Ray's own Trace Time, per scene,
// on the same image (resolution, 1 spp, threads) in the same run:
//
//   ratio = median of N POV-Ray "Trace Time"s / median of N reference loop times (double)
//
// The resolution is the scene's, scaled after probe renders so that POV-Ray traces for at
// least --min-trace seconds (the issue asks >= 0.5 s, where POV-Ray's
// own timer, printed to 3 decimals, is well resolved). POV-Ray renders the standalone export
// (what `shadeval export --to povray` writes), each pass of the scene (a scene whose lights
// differ in `shadows` needs one per light group; their sum is the image), with -A and
// +WT<threads>. Neither time includes parsing, BVH/bounding set-up or file I/O.
//
//   trace_ratio [--scenes=DIR] [--threads=N] [--runs=N] [--min-trace=S] [--povray=PATH]
//               [--json=FILE] [SCENE.json...]
//
// Prints one line per scene and, with --json, writes them as JSON. Exit 1 when POV-Ray is
// missing or fails on a scene (reported, never skipped), 2 on a bad argument.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/image_io.h"
#include "core/process.h"
#include "exporters/common/external.h"
#include "exporters/pov/pov_writer.h"
#include "perf/pov_stats.h"
#include "reference/render.h"
#include "scene/loader.h"
#include "validate/renderers.h"
#include "validate/timing.h"

namespace {

namespace fs = std::filesystem;

struct Args {
    fs::path scenes = fs::path(SHADEVAL_SOURCE_DIR) / "scenes";
    std::vector<fs::path> files;
    int threads = 1;
    int runs = 5;
    double min_trace = 0.5;
    std::string povray = "povray";
    fs::path json;
};

using shadeval::median;

// POV-Ray's summed Trace Time over the scene's passes, or an error message.
struct PovTime {
    double seconds = 0.0;
    std::string error;
};
PovTime pov_trace(const shadeval::Scene& scene, const Args& a, const fs::path& dir) {
    PovTime t;
    if (auto e = shadeval::export_scene(shadeval::RendererId::Povray, scene, dir); !e.empty()) {
        t.error = e;
        return t;
    }
    const std::string stem = shadeval::pov::file_stem(scene);
    const size_t passes = shadeval::pov::passes(scene).size();
    for (size_t p = 1; p <= passes; ++p) {
        const fs::path log = dir / fmt::format("pass{}.log", p);
        std::error_code ec;
        fs::remove(log, ec);
        const shadeval::ProcessResult r = shadeval::run_process(
            shadeval::perf::pov_pass_argv(a.povray, stem, scene.image.width, scene.image.height,
                                          a.threads, int(p), passes),
            dir, log, 3600.0);
        if (r.not_found) {
            t.error = "povray not found (install the Debian package povray)";
            return t;
        }
        if (!r.ok()) {
            t.error = r.describe("povray");
            return t;
        }
        const double s = shadeval::perf::read_pov_stats(log).trace_seconds;
        if (s < 0) {
            t.error = "no Trace Time in " + log.string();
            return t;
        }
        t.seconds += s;
    }
    return t;
}

double reference_loop(const shadeval::Scene& scene, int threads) {
    shadeval::RenderOptions o;
    o.precision = shadeval::Precision::Double;
    o.threads = threads;
    o.grid_k = 1;
    return shadeval::render(scene, o).stats.loop_seconds;
}

bool parse(int argc, char** argv, Args& a) {
    for (int i = 1; i < argc; ++i) {
        const std::string_view s(argv[i]);
        auto value = [&](std::string_view key, std::string& out) {
            if (s.rfind(key, 0) != 0) return false;
            out = std::string(s.substr(key.size()));
            return true;
        };
        std::string v;
        try {
            if (value("--scenes=", v))
                a.scenes = v;
            else if (value("--threads=", v))
                a.threads = std::stoi(v);
            else if (value("--runs=", v))
                a.runs = std::stoi(v);
            else if (value("--min-trace=", v))
                a.min_trace = std::stod(v);
            else if (value("--povray=", v))
                a.povray = v;
            else if (value("--json=", v))
                a.json = v;
            else if (!s.empty() && s[0] != '-')
                a.files.emplace_back(s);
            else {
                std::fprintf(stderr, "trace_ratio: unknown argument %s\n", argv[i]);
                return false;
            }
        } catch (const std::exception&) {
            std::fprintf(stderr, "trace_ratio: bad value in %s\n", argv[i]);
            return false;
        }
    }
    if (a.threads < 1 || a.runs < 1 || !(a.min_trace > 0)) {
        std::fprintf(stderr, "trace_ratio: --threads and --runs must be >= 1, --min-trace > 0\n");
        return false;
    }
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    Args a;
    if (!parse(argc, argv, a)) return 2;
    if (a.files.empty()) {
        std::error_code ec;
        for (const auto& e : fs::directory_iterator(a.scenes, ec))
            if (e.is_regular_file() && e.path().extension() == ".json") a.files.push_back(e.path());
        std::sort(a.files.begin(), a.files.end());
    }
    if (a.files.empty()) {
        std::fprintf(stderr, "trace_ratio: no scenes\n");
        return 2;
    }
    char tmpl[] = "/tmp/shadeval-trace-ratio-XXXXXX";
    if (mkdtemp(tmpl) == nullptr) return 2;
    const fs::path work(tmpl);

    std::printf("%-22s %11s %12s %12s %8s\n", "scene", "size", "povray s", "reference s", "ratio");
    nlohmann::json rows = nlohmann::json::array();
    int status = 0;
    for (const auto& file : a.files) {
        shadeval::LoadResult loaded = shadeval::load_scene_file(file);
        if (!loaded) {
            std::fprintf(stderr, "trace_ratio: %s\n", loaded.error.c_str());
            status = 2;
            continue;
        }
        shadeval::Scene scene = *loaded.scene;
        scene.image.k = 1;
        const fs::path dir = work / scene.name;
        // Probes fix the factor (trace time grows with the pixel count); a probe is one noisy
        // run, so grow again until one of them traces long enough.
        PovTime probe = pov_trace(scene, a, dir);
        for (int attempt = 0; attempt < 4 && probe.error.empty() && probe.seconds < a.min_trace;
             ++attempt) {
            const double f =
                std::ceil(std::sqrt(1.5 * a.min_trace / std::max(probe.seconds, 1e-3)) * 8.0) / 8.0;
            scene.image.width = int(std::ceil(scene.image.width * f));
            scene.image.height = int(std::ceil(scene.image.height * f));
            probe = pov_trace(scene, a, dir);
        }
        if (!probe.error.empty()) {
            std::fprintf(stderr, "trace_ratio: %s: %s\n", scene.name.c_str(), probe.error.c_str());
            rows.push_back({{"scene", scene.name}, {"error", probe.error}});
            status = 1;
            continue;
        }
        std::vector<double> pov, ref;
        std::string error;
        // The condition is on the median: when it still falls short of --min-trace
        // (the probe was a slow outlier), grow the image and measure again (twice at most).
        for (int attempt = 0; attempt < 3 && error.empty(); ++attempt) {
            pov.clear();
            ref.clear();
            for (int r = 0; r < a.runs && error.empty(); ++r) {
                const PovTime t = pov_trace(scene, a, dir);
                error = t.error;
                pov.push_back(t.seconds);
                ref.push_back(reference_loop(scene, a.threads));
            }
            const double mp = error.empty() ? median(pov) : 0.0;
            if (!error.empty() || mp >= a.min_trace || attempt == 2) break;
            const double f =
                std::ceil(std::sqrt(1.3 * a.min_trace / std::max(mp, 1e-3)) * 8.0) / 8.0;
            scene.image.width = int(std::ceil(scene.image.width * f));
            scene.image.height = int(std::ceil(scene.image.height * f));
        }
        if (!error.empty()) {
            std::fprintf(stderr, "trace_ratio: %s: %s\n", scene.name.c_str(), error.c_str());
            rows.push_back({{"scene", scene.name}, {"error", error}});
            status = 1;
            continue;
        }
        const double mp = median(pov), mr = median(ref);
        const double ratio = mp / std::max(mr, 1e-9);
        std::printf("%-22s %5dx%-5d %12.4f %12.4f %7.2fx\n", scene.name.c_str(), scene.image.width,
                    scene.image.height, mp, mr, ratio);
        std::fflush(stdout);
        rows.push_back({{"scene", scene.name},
                        {"width", scene.image.width},
                        {"height", scene.image.height},
                        {"threads", a.threads},
                        {"povray_trace_s", pov},
                        {"reference_loop_s", ref},
                        {"povray_median_s", mp},
                        {"reference_median_s", mr},
                        {"ratio", ratio}});
    }
    std::error_code ec;
    fs::remove_all(work, ec);
    if (!a.json.empty()) {
        const std::string text = nlohmann::json{{"runs", rows}}.dump(2) + "\n";
        if (auto e = shadeval::write_text_atomically(a.json, text); !e.empty()) {
            std::fprintf(stderr, "trace_ratio: %s\n", e.c_str());
            return 2;
        }
    }
    return status;
}
