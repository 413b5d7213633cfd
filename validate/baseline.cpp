#include "validate/baseline.h"

#include <fmt/format.h>

#include "compare/metrics.h"
#include "core/exit_codes.h"
#include "core/image_io.h"

namespace shadeval {

namespace fs = std::filesystem;

BaselineCheck check_baseline(const BaselineOptions& options, const std::string& scene_name,
                             const std::string& scene_file, const RgbImage& ref,
                             const CompareFn& compare) {
    BaselineCheck c;
    RendererResult& r = c.result;
    r.renderer = "baseline";
    r.status = "pass";
    const fs::path base = options.dir / (scene_name + ".exr");
    RgbImage b;
    if (options.update) {
        std::error_code ec;
        fs::create_directories(options.dir, ec);
        const std::string err = ec ? fmt::format("{}: cannot create the baseline folder: {}",
                                                 options.dir.string(), ec.message())
                                   : write_rgb_exr(base, ref);
        r.status = err.empty() ? "pass" : "error";
        r.reason = err.empty() ? "baseline updated: " + base.string() : err;
        if (!err.empty()) c.exit_code = worst_exit(c.exit_code, kExitUsageOrInput);
    } else if (!fs::exists(base)) {
        // A scene without a baseline yet is new, not broken: say how to add it.
        r.status = "new";
        r.reason = fmt::format(
            "no baseline {} yet; add it with: shadeval validate {} --renderers reference "
            "--baseline {} --update-baseline --out DIR",
            base.string(), scene_file, options.dir.string());
    } else if (auto err = read_rgb(base, b); !err.empty()) {
        r.status = "error";
        r.reason = "cannot read the baseline: " + err;
        c.exit_code = worst_exit(c.exit_code, kExitUsageOrInput);
    } else if (b.width != ref.width || b.height != ref.height) {
        r.status = "fail";
        r.reason = fmt::format("baseline is {}x{}, the render {}x{}", b.width, b.height, ref.width,
                               ref.height);
        c.exit_code = worst_exit(c.exit_code, kExitComparisonFailed);
    } else {
        const size_t bad = zero_nonfinite(b);  // values; the gate below refuses any
        c.picture_error = compare(r, b);
        const auto& all = r.metrics->all.pointwise;
        // Baselines gate every pixel: the same renderer must reproduce its own image, and
        // a NaN or Inf on either side is never a match.
        const bool ok = bad == 0 && all.max_abs <= options.tolerance;
        r.status = ok ? "pass" : "fail";
        r.reason = fmt::format(
            "max abs {:.3g} over all pixels at ({}, {}) vs baseline "
            "tolerance {:.3g}; mean abs {:.3g}",
            all.max_abs, all.max_at[0], all.max_at[1], options.tolerance, all.mean_abs);
        if (bad) r.reason = fmt::format("{} NaN/Inf values in the baseline; ", bad) + r.reason;
        if (!ok) c.exit_code = worst_exit(c.exit_code, kExitComparisonFailed);
    }
    return c;
}

}  // namespace shadeval
