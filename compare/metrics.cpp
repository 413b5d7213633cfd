#include "compare/metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/image_io.h"

namespace shadeval {

namespace {

void check_sizes(const RgbImage& a, const RgbImage& b, const Mask* mask) {
    if (a.width != b.width || a.height != b.height)
        throw std::invalid_argument(fmt::format("image sizes differ: {}x{} vs {}x{}", a.width,
                                                a.height, b.width, b.height));
    if (mask && !mask->empty() && mask->size() != size_t(a.width) * size_t(a.height))
        throw std::invalid_argument("the mask's size differs from the images'");
}

bool selected(const Mask* mask, size_t p) {
    return !mask || mask->empty() || (*mask)[p];
}

}  // namespace

PointwiseStats pointwise(const RgbImage& a, const RgbImage& b, const Mask* mask,
                         double fail_threshold) {
    check_sizes(a, b, mask);
    PointwiseStats s;
    const size_t npix = size_t(a.width) * size_t(a.height);
    double sum_abs = 0.0, sum_sq = 0.0, maxval = 1.0;
    size_t failed = 0;
    for (size_t p = 0; p < npix; ++p) {
        if (!selected(mask, p)) continue;
        ++s.pixels;
        bool fail = false;
        const float* pa = &a.rgb[p * 3];
        const float* pb = &b.rgb[p * 3];
        if (!(std::isfinite(pa[0]) && std::isfinite(pa[1]) && std::isfinite(pa[2]) &&
              std::isfinite(pb[0]) && std::isfinite(pb[1]) && std::isfinite(pb[2]))) {
            ++s.nonfinite;
            ++failed;
            continue;
        }
        for (int c = 0; c < 3; ++c) {
            const double va = a.rgb[p * 3 + size_t(c)], vb = b.rgb[p * 3 + size_t(c)];
            const double d = std::abs(va - vb);
            sum_abs += d;
            sum_sq += d * d;
            maxval = std::max({maxval, std::abs(va), std::abs(vb)});
            if (d > s.max_abs || s.max_at[0] < 0) {
                s.max_abs = d;
                s.max_at = {int(p % size_t(a.width)), int(p / size_t(a.width)), c};
            }
            s.max_rel = std::max(s.max_rel, d / std::max(1.0, std::abs(va)));
            fail = fail || d > fail_threshold;
        }
        if (fail) ++failed;
    }
    s.fail_fraction = s.pixels ? double(failed) / double(s.pixels) : 0.0;
    const size_t finite = s.pixels - s.nonfinite;
    if (finite == 0) return s;
    const double n = double(finite) * 3.0;
    s.mean_abs = sum_abs / n;
    s.rmse = std::sqrt(sum_sq / n);
    if (s.rmse > 0.0) s.psnr = 20.0 * std::log10(maxval / s.rmse);
    return s;
}

namespace {

// Separable Gaussian blur with weights clipped at the border and renormalised, of `plane` in
// place (`tmp`: scratch of its size). Rows run in parallel; away from the borders, and in the
// vertical pass everywhere, the loops run over x innermost. Every output value is still the
// same sum, 0 + w0 v0 + w1 v1 + ... over the taps inside the image, in the same order, divided
// by the same sum of those taps' weights, so the result depends on neither.
void blur(std::vector<double>& plane, std::vector<double>& tmp, int w, int h,
          const std::vector<double>& kernel) {
    const int r = int(kernel.size() / 2);
    double full_norm = 0.0;  // every tap inside: as the per-pixel loop sums it
    for (const double k : kernel) full_norm += k;
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y != rows.end(); ++y) {
            const double* in = &plane[size_t(y) * size_t(w)];
            double* out = &tmp[size_t(y) * size_t(w)];
            auto clipped = [&](int x) {
                double acc = 0.0, norm = 0.0;
                for (int k = -r; k <= r; ++k) {
                    const int xx = x + k;
                    if (xx < 0 || xx >= w) continue;
                    acc += kernel[size_t(k + r)] * in[xx];
                    norm += kernel[size_t(k + r)];
                }
                out[x] = acc / norm;
            };
            const int lo = std::min(r, w), hi = std::max(lo, w - r);  // [lo, hi): all taps inside
            for (int x = 0; x < lo; ++x) clipped(x);
            for (int x = hi; x < w; ++x) clipped(x);
            if (hi > lo) {
                for (int x = lo; x < hi; ++x) out[x] = 0.0 + kernel[0] * in[x - r];
                for (int k = 1; k <= 2 * r; ++k) {
                    const double kv = kernel[size_t(k)];
                    for (int x = lo; x < hi; ++x) out[x] += kv * in[x - r + k];
                }
                for (int x = lo; x < hi; ++x) out[x] /= full_norm;
            }
        }
    });
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y != rows.end(); ++y) {
            double* out = &plane[size_t(y) * size_t(w)];
            double norm = 0.0;
            bool first = true;
            for (int k = -r; k <= r; ++k) {
                const int yy = y + k;
                if (yy < 0 || yy >= h) continue;
                const double kv = kernel[size_t(k + r)];
                const double* src = &tmp[size_t(yy) * size_t(w)];
                if (first) {
                    for (int x = 0; x < w; ++x) out[x] = 0.0 + kv * src[x];
                } else {
                    for (int x = 0; x < w; ++x) out[x] += kv * src[x];
                }
                norm += kv;
                first = false;
            }
            for (int x = 0; x < w; ++x) out[x] /= norm;
        }
    });
}

}  // namespace

double ssim(const RgbImage& a, const RgbImage& b, const Mask* mask) {
    check_sizes(a, b, mask);
    constexpr int kWindow = 11;
    constexpr double kSigma = 1.5, kK1 = 0.01, kK2 = 0.03, kL = 1.0;
    constexpr double kC1 = (kK1 * kL) * (kK1 * kL), kC2 = (kK2 * kL) * (kK2 * kL);
    std::vector<double> kernel(kWindow);
    for (int i = 0; i < kWindow; ++i) {
        const double d = i - kWindow / 2;
        kernel[size_t(i)] = std::exp(-d * d / (2 * kSigma * kSigma));
    }
    const int w = a.width, h = a.height, r = kWindow / 2;
    const size_t npix = size_t(w) * size_t(h);
    if (npix == 0) return 1.0;
    // Windows that fit entirely, as in Wang's reference ('valid'); else all (clipped) windows.
    const bool fits = w >= kWindow && h >= kWindow;
    auto counted = [&](int x, int y) {
        if (fits && (x < r || y < r || x >= w - r || y >= h - r)) return false;
        return selected(mask, size_t(y) * size_t(w) + size_t(x));
    };
    double total = 0.0;
    // The planes, allocated once for the three channels and blurred in place.
    std::vector<double> mx(npix), my(npix), sxx(npix), syy(npix), sxy(npix), tmp(npix);
    for (int c = 0; c < 3; ++c) {
        for (size_t p = 0; p < npix; ++p) {
            const double x = std::clamp(double(a.rgb[p * 3 + size_t(c)]), 0.0, 1.0);
            const double y = std::clamp(double(b.rgb[p * 3 + size_t(c)]), 0.0, 1.0);
            mx[p] = x;
            my[p] = y;
            sxx[p] = x * x;
            syy[p] = y * y;
            sxy[p] = x * y;
        }
        for (auto* plane : {&mx, &my, &sxx, &syy, &sxy}) blur(*plane, tmp, w, h, kernel);
        double sum = 0.0;
        size_t n = 0;
        for (int py = 0; py < h; ++py)
            for (int px = 0; px < w; ++px) {
                if (!counted(px, py)) continue;
                const size_t p = size_t(py) * size_t(w) + size_t(px);
                const double vx = sxx[p] - mx[p] * mx[p], vy = syy[p] - my[p] * my[p];
                const double cxy = sxy[p] - mx[p] * my[p];
                sum += ((2 * mx[p] * my[p] + kC1) * (2 * cxy + kC2)) /
                       ((mx[p] * mx[p] + my[p] * my[p] + kC1) * (vx + vy + kC2));
                ++n;
            }
        total += n > 0 ? sum / double(n) : 1.0;
    }
    return total / 3.0;
}

double masked_mean(const std::vector<float>& map, const Mask* mask) {
    double sum = 0.0;
    size_t n = 0;
    for (size_t p = 0; p < map.size(); ++p)
        if (selected(mask, p)) {
            sum += map[p];
            ++n;
        }
    return n ? sum / double(n) : 0.0;
}

size_t zero_nonfinite(RgbImage& image) {
    size_t n = 0;
    for (float& v : image.rgb)
        if (!std::isfinite(v)) {
            v = 0.0f;
            ++n;
        }
    return n;
}

std::vector<float> abs_diff_map(const RgbImage& a, const RgbImage& b) {
    check_sizes(a, b, nullptr);
    const size_t npix = size_t(a.width) * size_t(a.height);
    std::vector<float> d(npix);
    for (size_t p = 0; p < npix; ++p)
        d[p] = std::max({std::abs(a.rgb[p * 3] - b.rgb[p * 3]),
                         std::abs(a.rgb[p * 3 + 1] - b.rgb[p * 3 + 1]),
                         std::abs(a.rgb[p * 3 + 2] - b.rgb[p * 3 + 2])});
    return d;
}

std::string write_heatmap(const std::filesystem::path& png, const RgbImage& a, const RgbImage& b,
                          double scale) {
    return write_png_preview(png, heatmap_image(a, b, scale));
}

RgbImage heatmap_image(const RgbImage& a, const RgbImage& b, double scale) {
    const std::vector<float> d = abs_diff_map(a, b);
    // A fixed log scale by default, so maps are comparable: 1e-6 (or less) black, the
    // 1e-4 gate purple-orange, 0.1 (or more) yellow.
    const double lo = std::log10(1e-6), hi = std::log10(scale > 0.0 ? scale : 0.1);
    // Black -> purple -> orange -> yellow: zero is black, the worst pixel bright yellow.
    static const double stops[][3] = {{0, 0, 0}, {0.25, 0.02, 0.45}, {0.9, 0.3, 0.1}, {1, 1, 0.3}};
    RgbImage heat{a.width, a.height, std::vector<float>(d.size() * 3)};
    for (size_t p = 0; p < d.size(); ++p) {
        double t = d[p] > 0.0f ? (std::log10(double(d[p])) - lo) / (hi - lo) : 0.0;
        t = std::clamp(t, 0.0, 1.0) * 3.0;
        const int i = std::min(2, int(t));
        const double f = t - i;
        for (int c = 0; c < 3; ++c) {
            // Stored linear; the PNG writer sRGB-encodes, so square the perceptual ramp.
            const double v = stops[i][c] + f * (stops[i + 1][c] - stops[i][c]);
            heat.rgb[p * 3 + size_t(c)] = float(v * v);
        }
    }
    return heat;
}

std::string write_region_overlay(const std::filesystem::path& png, RgbImage base,
                                 const std::vector<RegionLayer>& layers) {
    const int w = base.width, h = base.height;
    for (const auto& layer : layers) {
        const Mask& m = *layer.region;
        // Linear values: the PNG writer sRGB-encodes them.
        const float tint[3] = {layer.bounded ? 0.0f : 0.8f, layer.bounded ? 0.6f : 0.0f, 0.8f};
        auto in = [&](int x, int y) {
            return x >= 0 && y >= 0 && x < w && y < h && m[size_t(y) * size_t(w) + size_t(x)];
        };
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                if (!in(x, y)) continue;
                const bool outline =
                    !in(x - 1, y) || !in(x + 1, y) || !in(x, y - 1) || !in(x, y + 1);
                const float a = outline ? 1.0f : 0.35f;
                float* px = &base.rgb[(size_t(y) * size_t(w) + size_t(x)) * 3];
                for (int c = 0; c < 3; ++c) px[c] = (1.0f - a) * px[c] + a * tint[c];
            }
    }
    return write_png_preview(png, base);
}

}  // namespace shadeval
