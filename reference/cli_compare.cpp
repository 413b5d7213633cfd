// `shadeval compare A B`: the metrics of B against the reference A, and pass or fail.
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "compare/flip.h"
#include "compare/masks.h"
#include "compare/metrics.h"
#include "reference/cli.h"
#include "reference/exit_codes.h"
#include "reference/image_io.h"

namespace shadeval {

namespace {

struct CompareArgs {
    std::string a, b;
    bool json = false;
    std::string heatmap;
    std::string mask;
    double fail = 1e-6;  // idiff's defaults
    double failpercent = 0.0;
};

// 8- and 16-bit files get LDR-FLIP (and are compared as decoded, like idiff); float files
// get HDR-FLIP.
bool is_float_file(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    return in && in->spec().format.is_floating_point() && in->spec().format.size() >= 2;
}

int run_compare(const CompareArgs& args) {
    RgbImage a, b;
    for (auto [path, img] : {std::pair{&args.a, &a}, std::pair{&args.b, &b}})
        if (auto err = read_rgb(*path, *img); !err.empty()) {
            std::fprintf(stderr, "shadeval compare: %s\n", err.c_str());
            return kExitUsageOrInput;
        }
    if (a.width != b.width || a.height != b.height) {
        std::fprintf(stderr, "shadeval compare: image sizes differ: %s is %dx%d, %s is %dx%d\n",
                     args.a.c_str(), a.width, a.height, args.b.c_str(), b.width, b.height);
        return kExitUsageOrInput;
    }
    Mask mask;
    if (!args.mask.empty()) {
        EdgeMasks m;
        // Checked here too: the mask reader would block on a FIFO or hang on a device.
        if (auto err = check_image_file(args.mask); !err.empty()) {
            std::fprintf(stderr, "shadeval compare: %s\n", err.c_str());
            return kExitUsageOrInput;
        }
        if (auto err = read_edge_masks(args.mask, m); !err.empty()) {
            std::fprintf(stderr, "shadeval compare: %s\n", err.c_str());
            return kExitUsageOrInput;
        }
        if (m.width != a.width || m.height != a.height) {
            std::fprintf(stderr, "shadeval compare: the mask %s is %dx%d, the images %dx%d\n",
                         args.mask.c_str(), m.width, m.height, a.width, a.height);
            return kExitUsageOrInput;
        }
        mask = m.interior;
    }
    const Mask* mp = mask.empty() ? nullptr : &mask;
    const PointwiseStats s = pointwise(a, b, mp, args.fail);
    const double ss = ssim(a, b, mp);
    const bool hdr = is_float_file(args.a) || is_float_file(args.b);
    const FlipResult f = hdr ? flip_hdr(a, b) : flip_ldr(a, b);
    // FLIP is spatial, so it is computed on the whole image, then averaged over the mask.
    const double flip_mean = mp ? masked_mean(f.error_map, mp) : f.mean;
    const bool pass = s.fail_fraction * 100.0 <= args.failpercent;

    if (!args.heatmap.empty())
        if (auto err = write_heatmap(args.heatmap, a, b); !err.empty()) {
            std::fprintf(stderr, "shadeval compare: %s\n", err.c_str());
            return kExitUsageOrInput;
        }
    if (args.json) {
        nlohmann::json j;
        j["max_abs"] = s.max_abs;
        j["max_at"] = s.max_at;
        j["mean_abs"] = s.mean_abs;
        j["rmse"] = s.rmse;
        j["psnr"] = s.psnr ? nlohmann::json(*s.psnr) : nlohmann::json(nullptr);
        j["ssim"] = ss;
        j["flip"] = flip_mean;
        j["flip_mode"] = hdr ? "hdr" : "ldr";
        if (hdr) {
            j["flip_exposures"] = {
                {"start", f.start_exposure}, {"stop", f.stop_exposure}, {"count", f.num_exposures}};
        }
        j["fail_fraction"] = s.fail_fraction;
        j["fail_threshold"] = args.fail;
        j["pixels"] = s.pixels;
        j["pass"] = pass;
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("%s vs %s%s\n", args.a.c_str(), args.b.c_str(),
                    mp ? " (interior pixels of the mask)" : "");
        std::printf("  pixels        %zu\n", s.pixels);
        std::printf("  mean abs      %.6g\n", s.mean_abs);
        std::printf("  RMSE          %.6g\n", s.rmse);
        std::printf("  PSNR          %s\n",
                    s.psnr ? fmt::format("{:.6g}", *s.psnr).c_str() : "inf");
        std::printf("  max abs       %.6g @ (%d, %d, %c)\n", s.max_abs, s.max_at[0], s.max_at[1],
                    s.max_at[2] >= 0 ? "RGB"[s.max_at[2]] : '-');
        std::printf("  SSIM          %.6g\n", ss);
        std::printf("  FLIP (%s)    %.6g\n", hdr ? "HDR" : "LDR", flip_mean);
        std::printf("  over %.3g     %.4g %%\n", args.fail, s.fail_fraction * 100.0);
        std::printf("%s\n", pass ? "PASS" : "FAIL");
    }
    return pass ? kExitOk : kExitComparisonFailed;
}

}  // namespace

Command add_compare_command(CLI::App& app) {
    auto args = std::make_shared<CompareArgs>();
    CLI::App* cmd = app.add_subcommand(
        "compare",
        "Compare image B with the reference A: mean abs, RMSE, PSNR, max abs, SSIM, "
        "FLIP, fail fraction (pointwise metrics as idiff computes them)");
    cmd->add_option("a", args->a, "Reference image")->required();
    cmd->add_option("b", args->b, "Test image")->required();
    cmd->add_flag("--json", args->json, "Print the metrics as JSON");
    cmd->add_option("--heatmap", args->heatmap, "Write a heat map of |A - B| to this PNG");
    cmd->add_option("--mask", args->mask,
                    "The reference's OUT.aux.exr: compare interior pixels only");
    cmd->add_option("--fail", args->fail, "A pixel fails when any channel differs by more")
        ->check(finite_number(0.0, 1e300))
        ->capture_default_str();
    cmd->add_option("--failpercent", args->failpercent,
                    "Pass while at most this percentage of pixels fails")
        ->check(finite_number(0.0, 100.0))
        ->capture_default_str();
    return [args] {
        try {
            return run_compare(*args);
        } catch (const std::invalid_argument& e) {
            std::fprintf(stderr, "shadeval compare: %s\n", e.what());
            return int(kExitUsageOrInput);
        }
    };
}

}  // namespace shadeval
