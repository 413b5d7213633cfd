// `shadeval bench` as a library call: run time against error for the reference, POV-Ray and
// Blender on each scene. Every point is a whole `shadeval render` child process (the
// executable named by BenchOptions::shadeval), timed from spawn to exit (median, min, max
// of `runs`), measured against a double-precision ground truth at `truth_spp`; writes
// OUT/bench.json, OUT/bench.svg, OUT/bench-section.html and OUT/index.html
// (validate/bench_report.h). Nothing is printed: progress arrives through the callback.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "compare/masks.h"
#include "core/exit_codes.h"
#include "core/image.h"
#include "validate/bench_points.h"
#include "validate/progress.h"

namespace shadeval {

struct BenchOptions {
    std::vector<std::filesystem::path> scenes;  // scene files or folders (scene_files)
    std::filesystem::path out;                  // created if missing
    BenchSettings settings;                     // the points (bench_points)
    int runs = 3;                               // timed runs per point, >= 1
    int threads = 0;                            // for every renderer; 0: all cores
    int truth_spp = 1024;                       // a square k*k, k <= kMaxGridK
    bool optimisations = true;  // also time the plan skips and adaptive AA in process
    std::string povray = "povray", blender = "blender";  // the external renderers' programs
    double timeout = 600.0;                              // seconds, for an external renderer
    std::filesystem::path shadeval;  // the executable whose `render` sub-command is timed
};

// Error of an image against the ground truth: RMSE and mean HDR-FLIP (as validate computes
// them), over all pixels and over the truth's interior pixels.
struct BenchErrors {
    double rmse = 0, flip = 0, rmse_interior = 0, flip_interior = 0, max_abs = 0;
};
BenchErrors bench_errors(const RgbImage& truth, const RgbImage& img, const EdgeMasks& masks);
nlohmann::json bench_errors_json(const BenchErrors& e);

struct BenchPointResult {
    std::string scene;          // the scene's name
    BenchPoint point;           // renderer, setting, render arguments
    std::vector<double> times;  // seconds, one per successful run, in order
    double time_s = 0.0;        // their median
    BenchErrors errors;         // of the first run's image against the ground truth
    std::string error;          // empty when every run succeeded
    int exit_code = kExitOk;    // kExitRendererFailed or kExitUsageOrInput with an error
};

struct BenchResult {
    std::vector<BenchPointResult> points;  // every scene's points, in bench.json's order
    nlohmann::json json;                   // bench.json (null when nothing ran)
    int exit_code = kExitOk;               // exit_codes.h, the worst of all points and scenes
    std::string error;  // why the bench could not run or write its outputs (exit 2)
};

// Runs the whole bench and writes its outputs into options.out.
BenchResult run_bench(const BenchOptions& options, const ProgressFn& progress = {});

// `--replot`: bench.svg and the pages again from OUT/bench.json, nothing run. json is the
// file's content; error and exit 2 when it cannot be read or the outputs cannot be written.
BenchResult replot_bench(const std::filesystem::path& out);

}  // namespace shadeval
