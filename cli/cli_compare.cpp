// `shadeval compare A B`: the metrics of B against the reference A, and pass or fail.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/cli.h"
#include "compare/flip.h"
#include "compare/masks.h"
#include "compare/metrics.h"
#include "core/exit_codes.h"
#include "core/image_io.h"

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

// Float files (half or float) get HDR-FLIP on their values. 8- and 16-bit files keep their
// values (code / max, as idiff compares them) for the pointwise metrics and SSIM, and get
// LDR-FLIP on what NVIDIA's tool makes of them: sRGB-decoded to linear (flip_tool_decode_ldr).
// Returns 8 or 16 for such a file, 0 for any other (float, half, 32-bit integers).
int integer_bits(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) return 0;
    const OIIO::TypeDesc f = in->spec().format;
    if (f.is_floating_point()) return 0;
    return f.size() == 1 ? 8 : f.size() == 2 ? 16 : 0;
}

// An aux image (OUT.aux.exr: UINT id, face, shadow channels) is not an RGB render.
std::string refuse_aux_image(const std::string& path) {
    // Only regular files are opened here: read_rgb refuses the rest (a FIFO or /dev/zero
    // would block OpenImageIO's readers).
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) return "";
    auto in = OIIO::ImageInput::open(path);
    if (!in) return "";  // read_rgb reports it
    const OIIO::ImageSpec& spec = in->spec();
    for (int c = 0; c < std::min(3, spec.nchannels); ++c)
        if (spec.channelformat(c).basetype == OIIO::TypeDesc::UINT32 ||
            spec.channelformat(c).basetype == OIIO::TypeDesc::INT32)
            return fmt::format(
                "{}: channel '{}' holds 32-bit integers: this is an aux image (id, face, "
                "shadow bits; pass it with --mask), not an RGB render",
                path, spec.channel_name(c));
    return "";
}

int run_compare(const CompareArgs& args) {
    std::string bad;
    if (!(args.fail >= 0.0) || !std::isfinite(args.fail))
        bad = fmt::format("--fail must be a finite number >= 0, got {}", args.fail);
    else if (!(args.failpercent >= 0.0 && args.failpercent <= 100.0))
        bad = fmt::format("--failpercent must be a finite percentage in 0..100, got {}",
                          args.failpercent);
    if (!bad.empty()) {
        std::fprintf(stderr, "shadeval compare: %s\n", bad.c_str());
        return kExitUsageOrInput;
    }
    RgbImage a, b;
    for (auto [path, img] : {std::pair{&args.a, &a}, std::pair{&args.b, &b}})
        if (auto err = refuse_aux_image(*path);
            !err.empty() || !(err = read_rgb(*path, *img)).empty()) {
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
    // NaN and Inf fail wherever they are, edges included: no mask makes them agree.
    size_t nonfinite_anywhere = 0;
    for (size_t v = 0; v < a.rgb.size(); v += 3) {
        bool nonfinite = false;
        for (size_t c = 0; c < 3; ++c)
            nonfinite = nonfinite || !std::isfinite(a.rgb[v + c]) || !std::isfinite(b.rgb[v + c]);
        nonfinite_anywhere += nonfinite;
    }
    zero_nonfinite(a);  // counted above; SSIM, FLIP and the heat map see them as 0
    zero_nonfinite(b);
    const double ss = ssim(a, b, mp);
    const int bits_a = integer_bits(args.a), bits_b = integer_bits(args.b);
    const bool hdr = bits_a == 0 || bits_b == 0;
    const FlipResult f =
        hdr ? flip_hdr(a, b)
            : flip_ldr(flip_tool_decode_ldr(a, bits_a), flip_tool_decode_ldr(b, bits_b));
    // FLIP is spatial, so it is computed on the whole image, then averaged over the mask.
    const double flip_mean = mp ? masked_mean(f.error_map, mp) : f.mean;
    // A NaN or Inf pixel is never a pass, whatever --failpercent allows.
    // Nor is a comparison of no pixel at all (a mask that marks every pixel an edge).
    const bool pass =
        nonfinite_anywhere == 0 && s.pixels > 0 && s.fail_fraction * 100.0 <= args.failpercent;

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
        j["nonfinite_pixels"] = nonfinite_anywhere;
        j["pass"] = pass;
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("%s vs %s%s\n", args.a.c_str(), args.b.c_str(),
                    mp ? " (interior pixels of the mask)" : "");
        std::printf("  pixels        %zu\n", s.pixels);
        std::printf("  mean abs      %.6g\n", s.mean_abs);
        std::printf("  RMSE          %.6g\n", s.rmse);
        std::printf("  PSNR          %s\n", s.psnr
                                                ? fmt::format("{:.6g}", *s.psnr).c_str()
                                                : "inf (RMSE 0: identical images; null in --json)");
        std::printf("  max abs       %.6g @ (%d, %d, %c)\n", s.max_abs, s.max_at[0], s.max_at[1],
                    s.max_at[2] >= 0 ? "RGB"[s.max_at[2]] : '-');
        std::printf("  SSIM          %.6g\n", ss);
        std::printf("  FLIP (%s)    %.6g\n", hdr ? "HDR" : "LDR", flip_mean);
        std::printf("  over %.3g     %.4g %%\n", args.fail, s.fail_fraction * 100.0);
        if (nonfinite_anywhere > 0)
            std::printf(
                "  %zu NaN/Inf pixel%s (in A or B%s): failing, left out of the "
                "statistics above\n",
                nonfinite_anywhere, nonfinite_anywhere == 1 ? "" : "s",
                mp ? ", anywhere in the image" : "");
        if (s.pixels == 0)
            std::printf(
                "  no interior pixel: the mask marks every pixel an edge, so nothing "
                "was compared\n");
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
    cmd->add_option("--fail", args->fail, "A pixel fails when any channel differs by more (>= 0)")
        ->capture_default_str();
    cmd->add_option("--failpercent", args->failpercent,
                    "Pass while at most this percentage of pixels fails (0..100)")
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
