// The points of `shadeval bench`: which renderer settings are timed, each as the arguments of
// one `shadeval render` child process, and how one such process is timed.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/renderer_id.h"

namespace shadeval {

struct BenchSettings {
    std::vector<RendererId> renderers;    // points in kAllRenderers order, whatever this order
    std::vector<std::string> precisions;  // reference: float, double
    std::vector<int> spp;                 // reference (all), POV-Ray -A and Blender (<= 16)
    std::vector<std::pair<double, int>> pov_aa;  // POV-Ray adaptive: threshold, depth
    std::vector<int> physical_samples;           // Blender physical, at 1 spp (k = 1)
};

struct BenchPoint {
    RendererId renderer = RendererId::Reference;
    std::string setting;  // readable, unique per renderer: "double 16 spp adaptive"
    std::vector<std::string> render_args;  // after `shadeval render SCENE -o OUT.exr`
    nlohmann::json params;                 // the same, as fields (spp, precision, ...)
};

// The plot's series a point belongs to, from its renderer and params: "reference double
// adaptive", "povray -A", "povray adaptive (+AM2)", "blender matched", "blender physical".
std::string bench_family(RendererId renderer, const nlohmann::json& params);

// Reference: precision x spp x adaptive off/on (adaptive only where spp > 1: at one sample
// there is nothing to refine, so it would repeat the non-adaptive point). POV-Ray: -A on the
// k x k grid at every spp <= 16, then +AM2 adaptive anti-aliasing at 1 spp per (threshold,
// depth). Blender matched: every spp <= 16. Blender physical: k = 1, the given Cycles samples.
std::vector<BenchPoint> bench_points(const BenchSettings& settings);

struct TimedRun {
    double seconds = 0.0;  // wall time from spawn to exit
    int exit_code = 0;     // the child's exit code (exit_codes.h); -1 killed or not started
    std::string error;     // empty when it succeeded
};

// Runs `exe render scene -o out_exr ARGS...` as its own process (log beside out_exr) and
// times it with a steady clock around spawn and wait.
TimedRun time_render_process(const std::filesystem::path& exe, const std::filesystem::path& scene,
                             const std::filesystem::path& out_exr,
                             const std::vector<std::string>& args, double timeout_seconds);

}  // namespace shadeval
