// `shadeval validate` as a library call: render each scene with each renderer (reusing
// unchanged renders from the cache, OUT/cache or --cache), compare against the reference on the
// spec's interior pixels, judge by the gates, and write OUT/report.json and OUT/index.html. Nothing
// is printed: progress lines go to a callback, the result carries the verdicts and the code.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/exit_codes.h"
#include "core/renderer_id.h"
#include "validate/progress.h"
#include "validate/report.h"

namespace shadeval {

struct ValidateOptions {
    std::vector<std::string> inputs;  // scene files or folders; none: the suite (suite_root)
    std::string out;                  // the report folder
    std::vector<RendererId> renderers = {kAllRenderers.begin(), kAllRenderers.end()};
    int jobs = 1;                  // scenes validated at once (>= 1)
    std::string baseline;          // also compare the reference with baseline/<scene>.exr
    bool update_baseline = false;  // ... or write those baselines
    double baseline_tolerance = 1e-5;
    std::string povray = "povray", blender = "blender";  // executables (PATH names or paths)
    double timeout = 600.0;                              // seconds per external render
    std::string bench;  // a `shadeval bench --out` folder to embed in index.html
    // A `shadeval stress --out` folder: its summary (stress.json) goes into index.html and
    // its page is copied beside it as stress.html.
    std::string stress;
    // What only the caller knows (the binary's build and command line), for the report's
    // provenance, and where the suite is when there are no inputs and no ./scenes.
    std::string version = "unknown", commit = "unknown", command;
    std::filesystem::path suite_root = ".";
    // The cache folder ("": OUT/cache). Runs with different --out folders (shards, CTest
    // jobs, machines over a network file system) may share one (validate/cache_store.h).
    std::string cache;
    // Run only shard shard_k (0-based) of shard_n of the (scene x renderer) jobs
    // (validate/shard.h) and record the part for `shadeval merge`; shard_n == 0: every job.
    int shard_k = 0, shard_n = 0;
};

struct ValidateResult {
    int exit_code = kExitOk;  // exit_codes.h: the worst of every row, or a usage error
    // Why the run stopped before or after the renders ("" when it did not); the CLI prints
    // it as "shadeval validate: <error>" (exit_code is then kExitUsageOrInput).
    std::string error;
    std::vector<SceneReport> scenes;   // one per scene file, in input order
    nlohmann::json report;             // report.json's content (null when no scene ran)
    std::filesystem::path index_html;  // OUT/index.html once written ("" otherwise)
};

// The checks of `options` that need no scene ("" or the message), in the order the run makes
// them: --update-baseline without --baseline, the baseline tolerance, the --bench folder,
// the --stress folder, the shard.
std::string validate_options_error(const ValidateOptions& options);

// "reference,povray": the ids in order, or the message naming an unknown one.
std::string parse_renderer_list(const std::string& list, std::vector<RendererId>& out);

ValidateResult run_validation(const ValidateOptions& options, const ProgressFn& progress);

}  // namespace shadeval
