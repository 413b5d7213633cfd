// NVIDIA FLIP: a perceptual difference between a reference and a test image, per pixel in
// [0, 1] (Andersson et al. 2020, "FLIP: A Difference Evaluator for Alternating Images";
// HDR-FLIP: Andersson et al. 2021, "Visualizing Errors in Rendered High Dynamic Range
// Images"). The algorithm, constants and float arithmetic follow NVIDIA's reference
// implementation (github NVlabs/flip, src/cpp/FLIP.h), so the numbers match NVIDIA's `flip`
// tool; flip.cpp is our own rewrite of it, and tests/compare/flip_test.cpp records the tool's
// values.
//
// Inputs are linear RGB (Rec. 709 primaries, D65), `RgbImage::rgb` interleaved floats.
//  - flip_ldr clamps them to [0, 1] and evaluates them as they are. NVIDIA's tool reads an 8-bit
//    sRGB PNG and decodes it to linear before this same step, so to reproduce the tool on a PNG,
//    pass the file's values through flip_tool_decode_ldr (code / 255 through the sRGB EOTF, in
//    float); read_rgb alone gives the undecoded code / 255.
//  - flip_hdr evaluates LDR-FLIP on a range of exposures (2^e * rgb, ACES tone mapped, clamped)
//    and keeps the per-pixel maximum. The tool reads a linear EXR and does the same.
//
// Failure: images of different sizes, an empty image, or an `rgb` whose size is not
// 3 * width * height throw std::invalid_argument; so do exposures with start > stop or a
// num_exposures that is 0 or below -1. Non-finite inputs do not throw: the [0, 1] clamp maps
// NaN to 0, as NVIDIA's does.
#pragma once

#include <limits>
#include <vector>

#include "core/image.h"

namespace shadeval {

// Pixels per degree of visual angle for a screen `screen_width_m` wide showing
// `resolution_x` pixels, seen from `distance_m` (FLIP paper, section 5; NVIDIA's
// calculatePPD, whose float arithmetic this repeats).
constexpr double flip_pixels_per_degree(double distance_m, double resolution_x,
                                        double screen_width_m) {
    return static_cast<float>(
        static_cast<float>(distance_m) *
        (static_cast<float>(resolution_x) / static_cast<float>(screen_width_m)) *
        (3.14159265358979f / 180.0f));
}

struct FlipParameters {
    // NVIDIA's default observer: 0.7 m from a 0.7 m wide, 3840-pixel screen (67.0206).
    double ppd = flip_pixels_per_degree(0.7, 3840.0, 0.7);
    // HDR only. NaN: automatic from the reference's luminance, as NVIDIA's tool does:
    // start = log2(x_max / Y_max), stop = log2(x_max / Y_median), where x_max is where the ACES
    // curve reaches 0.85 and Y is the luminance 0.2126 R + 0.7152 G + 0.0722 B. Where NVIDIA's
    // value is undefined we deviate (see flip.cpp, compute_exposures): when Y_median <= 0
    // (e.g. a black background over half the image) the median of the positive luminances is
    // used instead; when no luminance is positive, start = stop = 0.
    double start_exposure = std::numeric_limits<double>::quiet_NaN();
    double stop_exposure = std::numeric_limits<double>::quiet_NaN();
    // HDR only. -1: automatic, max(2, ceil(stop - start)), as NVIDIA. 1: the start exposure only.
    int num_exposures = -1;
};

struct FlipResult {
    double mean = 0.0;    // mean of error_map
    double median = 0.0;  // conventional median of error_map (mean of the middle two if even)
    // NVIDIA's tool's "Weighted median": the smallest value v of the sorted map at which the
    // running sum of values exceeds half the total (0 for an all-zero map).
    double weighted_median = 0.0;
    double max = 0.0;
    std::vector<float> error_map;  // width * height, row-major from the top, in [0, 1]
    // HDR: the exposures actually used (recorded in reports); LDR: 0, 0, 0.
    double start_exposure = 0.0, stop_exposure = 0.0;
    int num_exposures = 0;
};

// What NVIDIA's tool (src/cpp/tool: stb_image, then sRGBToLinearRGB) feeds LDR-FLIP for an 8- or
// 16-bit file whose values, as read_rgb gives them, are `file` = code / (2^bits - 1): stb_image
// loads 8 bits per channel (a 16-bit code keeps its high byte, code >> 8), the tool divides by
// 255 and applies the sRGB EOTF s <= 0.04045 ? s / 12.92 : ((s + 0.055) / 1.055)^2.4, in float.
// `bits` must be 8 or 16 (else std::invalid_argument).
RgbImage flip_tool_decode_ldr(const RgbImage& file, int bits);

// LDR-FLIP on linear RGB clamped to [0, 1].
FlipResult flip_ldr(const RgbImage& reference, const RgbImage& test, const FlipParameters& p = {});
// HDR-FLIP on linear RGB: the per-pixel maximum of LDR-FLIP over a range of exposures,
// each tone mapped with ACES and clamped to [0, 1].
FlipResult flip_hdr(const RgbImage& reference, const RgbImage& test, const FlipParameters& p = {});

// The same results by the plain form of the pipeline (a full-image pass per step and filter,
// fresh planes per exposure): slower, kept as the oracle that tests/compare/flip_test.cpp holds
// flip_ldr and flip_hdr to, bit for bit.
FlipResult flip_ldr_plain(const RgbImage& reference, const RgbImage& test,
                          const FlipParameters& p = {});
FlipResult flip_hdr_plain(const RgbImage& reference, const RgbImage& test,
                          const FlipParameters& p = {});

}  // namespace shadeval
