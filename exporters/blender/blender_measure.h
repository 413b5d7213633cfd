// Physical mode's highlights against the reference's, as numbers.
#pragma once

#include <optional>

#include "core/image_io.h"
#include "reference/render.h"

namespace shadeval::blender {

// The specular part of an image is what it adds over the reference rendered with ks = 0
// (physical mode's diffuse term is the reference's: a Lambert BSDF under the same lights).
// Luminance is Rec. 709 Y.
struct HighlightStats {
    double peak_x = 0.0, peak_y = 0.0;  // pixel centre of the largest specular luminance
    double peak = 0.0;                  // that luminance
    double width_px = 0.0;              // diameter of a disc with the area above half the peak
    double energy = 0.0;                // sum of positive specular luminance over the image
};

std::optional<HighlightStats> highlight_stats(const RgbImage& image, const RenderResult& diffuse);

// Physical vs reference: peak shift (px), peak-height, width and energy ratios.
struct HighlightComparison {
    double shift_px = 0.0, peak_ratio = 0.0, width_ratio = 0.0, energy_ratio = 0.0;
};
std::optional<HighlightComparison> compare_highlights(const RgbImage& test,
                                                      const RenderResult& reference,
                                                      const RenderResult& diffuse);

// The reference of `scene` without its specular terms (every ks = 0).
RenderResult diffuse_reference(const Scene& scene, std::optional<int> grid_k);

}  // namespace shadeval::blender
