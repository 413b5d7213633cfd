// The regression gate of `shadeval validate --baseline DIR`: the reference render of a scene
// against DIR/<scene name>.exr on every pixel, or (--update-baseline) the baseline written.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "core/image.h"
#include "validate/report.h"

namespace shadeval {

struct BaselineOptions {
    std::filesystem::path dir;  // DIR: one <scene name>.exr per scene
    bool update = false;        // write the baselines instead of comparing
    double tolerance = 1e-5;    // max |delta| allowed on every pixel
};

struct BaselineCheck {
    RendererResult result;      // renderer "baseline": pass | new | fail | error
    int exit_code = 0;          // exit_codes.h: what the row adds to the run's code
    std::string picture_error;  // writing its pictures failed ("" when not): the caller's to report
};

// Fills `r`'s metrics and the report's pictures of `image` against the reference (named
// "baseline" in the pictures' names); returns the first write error ("" when none).
using CompareFn = std::function<std::string(RendererResult& r, const RgbImage& image)>;

// `scene_name` names the baseline file, `scene_file` the command that adds a missing one.
BaselineCheck check_baseline(const BaselineOptions& options, const std::string& scene_name,
                             const std::string& scene_file, const RgbImage& reference,
                             const CompareFn& compare);

}  // namespace shadeval
