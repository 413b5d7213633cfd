// Highlight measurements (see highlights.h).
#include "compare/highlights.h"

#include <cmath>
#include <numbers>

namespace shadeval {

namespace {

double luminance(const float* rgb) {
    return 0.2126 * double(rgb[0]) + 0.7152 * double(rgb[1]) + 0.0722 * double(rgb[2]);
}

}  // namespace

std::optional<HighlightStats> highlight_stats(const RgbImage& image, const RgbImage& diffuse) {
    if (image.width != diffuse.width || image.height != diffuse.height) return std::nullopt;
    const size_t n = size_t(image.width) * size_t(image.height);
    std::vector<double> spec(n);
    HighlightStats s;
    size_t peak_at = 0;
    for (size_t i = 0; i < n; ++i) {
        spec[i] = luminance(&image.rgb[3 * i]) - luminance(&diffuse.rgb[3 * i]);
        if (spec[i] > s.peak) {
            s.peak = spec[i];
            peak_at = i;
        }
        s.energy += std::max(spec[i], 0.0);
    }
    if (s.peak <= 0.0) return std::nullopt;
    size_t above = 0;
    for (double v : spec) above += v > 0.5 * s.peak;
    s.width_px = 2.0 * std::sqrt(double(above) / std::numbers::pi);
    s.peak_x = double(peak_at % size_t(image.width)) + 0.5;
    s.peak_y = double(peak_at / size_t(image.width)) + 0.5;
    return s;
}

std::optional<HighlightComparison> compare_highlights(const RgbImage& test,
                                                      const RgbImage& reference,
                                                      const RgbImage& diffuse) {
    const auto a = highlight_stats(test, diffuse), b = highlight_stats(reference, diffuse);
    if (!a || !b) return std::nullopt;
    HighlightComparison c;
    c.shift_px = std::hypot(a->peak_x - b->peak_x, a->peak_y - b->peak_y);
    c.peak_ratio = a->peak / b->peak;
    c.width_ratio = a->width_px / b->width_px;
    c.energy_ratio = a->energy / b->energy;
    return c;
}

}  // namespace shadeval
