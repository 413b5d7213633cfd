// Image metrics as free functions over RGB images, each with an optional mask (the place of
// OpenImageIO's ROI). Pointwise definitions follow ImageBufAlgo::compare / idiff exactly:
// averages over every channel value of the selected pixels, PSNR = 20 log10(maxval / rmse)
// with maxval = max(1, largest |value| in either image), a pixel fails once whichever
// channel exceeds the threshold.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"

namespace shadeval {

// Which pixels a metric looks at: true = counted. Empty = all pixels.
using Mask = std::vector<uint8_t>;

struct PointwiseStats {
    size_t pixels = 0;      // pixels considered
    double mean_abs = 0.0;  // mean |a - b| over channel values
    double rmse = 0.0;
    std::optional<double> psnr;  // none when rmse = 0
    double max_abs = 0.0;
    std::array<int, 3> max_at{-1, -1, -1};  // x, y, channel of max_abs (-1: none)
    double max_rel = 0.0;                   // max |a - b| / max(1, |a|), a = the reference
    double fail_fraction = 0.0;             // pixels with any channel |a - b| > fail_threshold
    // Pixels with a NaN or Inf value in either image: they count as failing pixels (in
    // fail_fraction) and are left out of the other statistics, which stay finite.
    size_t nonfinite = 0;
};

// a is the reference. Throws std::invalid_argument on a size mismatch.
PointwiseStats pointwise(const RgbImage& a, const RgbImage& b, const Mask* mask = nullptr,
                         double fail_threshold = 1e-6);

// SSIM (Wang et al. 2004): 11x11 Gaussian window, sigma 1.5, K1 = 0.01, K2 = 0.03, L = 1,
// per channel on values clamped to [0, 1], the mean over windows that fit in the image
// (centred on masked pixels when a mask is given), then the mean of the channels.
// Images smaller than the window use windows clipped to the image.
double ssim(const RgbImage& a, const RgbImage& b, const Mask* mask = nullptr);

// The mean of a per-pixel map (e.g. FLIP's error map) over the masked pixels (all when
// mask is null or empty); 0 when none is selected.
double masked_mean(const std::vector<float>& map, const Mask* mask);

// Sets every NaN or Inf value to 0, so that spatial metrics (SSIM, FLIP, heat maps) stay
// finite once pointwise() has counted those pixels as failing. Returns how many values.
size_t zero_nonfinite(RgbImage& image);

// Per-pixel max over channels of |a - b| (for heat maps and fail counts).
std::vector<float> abs_diff_map(const RgbImage& a, const RgbImage& b);

// A heat map PNG of abs_diff_map on a log scale from 1e-6 (black) to `scale` (yellow;
// scale <= 0: 0.1); written atomically.
std::string write_heatmap(const std::filesystem::path& png, const RgbImage& a, const RgbImage& b,
                          double scale = 0.0);
RgbImage heatmap_image(const RgbImage& a, const RgbImage& b, double scale = 0.0);

// Regions drawn over an image (e.g. a heat map): each region's pixels tinted, cyan for a
// bounded region, magenta for an unbounded one, its outline at full colour; written as an
// sRGB PNG, atomically.
struct RegionLayer {
    const Mask* region = nullptr;
    bool bounded = true;
};
std::string write_region_overlay(const std::filesystem::path& png, RgbImage base,
                                 const std::vector<RegionLayer>& layers);

}  // namespace shadeval
