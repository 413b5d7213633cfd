// Where a highlight is and how big, as numbers: physical mode's highlights against the
// reference's (the "highlight-measured" difference).
#pragma once

#include <optional>

#include "core/image.h"

namespace shadeval {

// The specular part of an image is what it adds over `diffuse`, the same scene rendered with
// no specular term (every ks = 0). Luminance is Rec. 709 Y.
struct HighlightStats {
    double peak_x = 0.0, peak_y = 0.0;  // pixel centre of the largest specular luminance
    double peak = 0.0;                  // that luminance
    double width_px = 0.0;              // diameter of a disc with the area above half the peak
    double energy = 0.0;                // sum of positive specular luminance over the image
};

// None when the sizes differ or there is no highlight (no positive specular luminance).
std::optional<HighlightStats> highlight_stats(const RgbImage& image, const RgbImage& diffuse);

// test vs reference: peak shift (px), peak-height, width and energy ratios.
struct HighlightComparison {
    double shift_px = 0.0, peak_ratio = 0.0, width_ratio = 0.0, energy_ratio = 0.0;
};
std::optional<HighlightComparison> compare_highlights(const RgbImage& test,
                                                      const RgbImage& reference,
                                                      const RgbImage& diffuse);

}  // namespace shadeval
