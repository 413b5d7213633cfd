// LDR-FLIP and HDR-FLIP. Papers: P. Andersson, J. Nilsson, T. Akenine-Möller, M. Oskarsson,
// K. Åström, M. D. Fairchild, "FLIP: A Difference Evaluator for Alternating Images", HPG 2020;
// P. Andersson, J. Nilsson, P. Shirley, T. Akenine-Möller, "Visualizing Errors in Rendered High
// Dynamic Range Images", Eurographics 2021. The reference is NVIDIA's FLIP.h (NVlabs/flip,
// BSD-3-Clause); this is a rewrite of the same algorithm, not a copy. Where the papers leave a
// choice open (filter radii and normalisation, clamping, the separable form of the Cz filter,
// the exposure range) we do what FLIP.h does, in the same float arithmetic and summation
// order, so that our maps equal the tool's up to the last few bits.
//
// Pipeline for one LDR pair (both images linear RGB in [0, 1]):
//   1. linear RGB -> XYZ -> YCxCz (an opponent space that is linear in XYZ, so filtering in it
//      is meaningful);
//   2. colour pipeline: each channel filtered with its contrast sensitivity function (CSF),
//      back to linear RGB, clamped to [0, 1], to CIELab, Hunt-adjusted; HyAB distance ^ qc,
//      remapped to [0, 1] with the knee (pc * c_max -> pt);
//   3. feature pipeline on the unfiltered luminance (Y + 16) / 116: edges (1st derivative of
//      a Gaussian) and points (2nd derivative), difference ^ qf;
//   4. per pixel: ΔE_colour ^ (1 - ΔE_feature).
// HDR-FLIP runs this on exposures 2^e (e from start to stop), each ACES tone mapped and
// clamped, and keeps the per-pixel maximum.
#include "compare/flip.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

namespace shadeval {
namespace {

// ---------------------------------------------------------------------------------------------
// Constants, named as in the papers (FLIP.h's FLIPConstants / GaussianConstants).

struct FlipConstants {
    float qc = 0.7f;   // exponent on the HyAB colour distance
    float pc = 0.4f;   // knee of the colour remap, as a fraction of c_max ...
    float pt = 0.95f;  // ... mapped to this error
    float w = 0.082f;  // feature filter width, degrees (σ = 0.5 w ppd pixels)
    float qf = 0.5f;   // exponent on the feature difference
};
constexpr FlipConstants kFlip{};

// The CSFs as Gaussians in the frequency-domain form a·sqrt(π/b)·exp(-π² x² / b), x in degrees
// (paper, eq. 3-4 and table 1). Y and Cx have one Gaussian; Cz (blue-yellow) has two.
struct CsfGaussian {
    float a, b;
};
constexpr CsfGaussian kCsfY{1.0f, 0.0047f};
constexpr CsfGaussian kCsfCx{1.0f, 0.0053f};
constexpr CsfGaussian kCsfCz1{34.1f, 0.04f};
constexpr CsfGaussian kCsfCz2{13.5f, 0.025f};
constexpr float kCsfMaxB = 0.04f;  // the widest of the b's sets the filter radius

constexpr float kPi = 3.14159265358979f;  // float π, as FLIP.h
constexpr float kPiSq = kPi * kPi;

// HDR: the ACES fit (Narkowicz 2015) as (c² t0 + c t1 + t2) / (c² t3 + c t4 + t5), with FLIP.h's
// 0.6 pre-exposure cancelled into the coefficients; and the tone-mapped value whose input sets
// the exposure range.
constexpr float kAces[6] = {0.6f * 0.6f * 2.51f, 0.6f * 0.03f, 0.0f,
                            0.6f * 0.6f * 2.43f, 0.6f * 0.59f, 0.14f};
constexpr float kExposureTarget = 0.85f;

struct Vec3 {
    float x, y, z;
};

// ---------------------------------------------------------------------------------------------
// Colour spaces (D65). The matrices are FLIP.h's (sRGB primaries, exact rational form for
// RGB -> XYZ).

constexpr Vec3 kD65{0.950428545f, 1.000000000f, 1.088900371f};
constexpr Vec3 kInvD65{1.052156925f, 1.000000000f, 0.918357670f};

Vec3 linear_rgb_to_xyz(Vec3 c) {
    constexpr float a11 = 10135552.0f / 24577794.0f, a12 = 8788810.0f / 24577794.0f,
                    a13 = 4435075.0f / 24577794.0f;
    constexpr float a21 = 2613072.0f / 12288897.0f, a22 = 8788810.0f / 12288897.0f,
                    a23 = 887015.0f / 12288897.0f;
    constexpr float a31 = 1425312.0f / 73733382.0f, a32 = 8788810.0f / 73733382.0f,
                    a33 = 70074185.0f / 73733382.0f;
    return {a11 * c.x + a12 * c.y + a13 * c.z, a21 * c.x + a22 * c.y + a23 * c.z,
            a31 * c.x + a32 * c.y + a33 * c.z};
}

Vec3 xyz_to_linear_rgb(Vec3 c) {
    return {3.241003275f * c.x + -1.537398934f * c.y + -0.498615861f * c.z,
            -0.969224334f * c.x + 1.875930071f * c.y + 0.041554224f * c.z,
            0.055639423f * c.x + -0.204011202f * c.y + 1.057148933f * c.z};
}

Vec3 xyz_to_ycxcz(Vec3 c) {
    const float x = c.x * kInvD65.x, y = c.y * kInvD65.y, z = c.z * kInvD65.z;
    return {116.0f * y - 16.0f, 500.0f * (x - y), 200.0f * (y - z)};
}

Vec3 ycxcz_to_xyz(Vec3 c) {
    const float y = (c.x + 16.0f) / 116.0f;
    const float cx = c.y / 500.0f;
    const float cz = c.z / 200.0f;
    return {(y + cx) * kD65.x, y * kD65.y, (y - cz) * kD65.z};
}

Vec3 xyz_to_cielab(Vec3 c) {
    constexpr float delta = 6.0f / 29.0f;
    constexpr float delta_sq = delta * delta;
    constexpr float delta_cube = delta * delta_sq;
    constexpr float factor = 1.0f / (3.0f * delta_sq);
    constexpr float term = 4.0f / 29.0f;
    auto f = [&](float t) { return t > delta_cube ? std::pow(t, 1.0f / 3.0f) : factor * t + term; };
    const float fx = f(c.x * kInvD65.x), fy = f(c.y * kInvD65.y), fz = f(c.z * kInvD65.z);
    return {116.0f * fy - 16.0f, 500.0f * (fx - fy), 200.0f * (fy - fz)};
}

// Clamp to [0, 1] as FLIP.h does it: a NaN becomes 0.
float clamp01(float v) {
    v = v > 0.0f ? v : 0.0f;
    return v > 1.0f ? 1.0f : v;
}
Vec3 clamp01(Vec3 c) {
    return {clamp01(c.x), clamp01(c.y), clamp01(c.z)};
}

// CIELab with the Hunt effect (chroma scaled by 0.01 L), from linear RGB.
Vec3 hunt_lab_from_linear_rgb(Vec3 rgb) {
    const Vec3 lab = xyz_to_cielab(linear_rgb_to_xyz(rgb));
    return {lab.x, 0.01f * lab.x * lab.y, 0.01f * lab.x * lab.z};
}

// HyAB: city-block distance in L plus Euclidean distance in (a, b).
float hyab(Vec3 p, Vec3 q) {
    const float da = p.y - q.y, db = p.z - q.z;
    return std::fabs(p.x - q.x) + std::sqrt(da * da + db * db);
}

// ---------------------------------------------------------------------------------------------
// Filters. All are separable, applied as a horizontal then a vertical pass with edge pixels
// repeated (clamp-to-edge), as FLIP.h.

// The CSF in the spatial domain, sampled at pixel spacing 1 / ppd degrees.
float csf_gaussian(float x_sq, CsfGaussian g) {
    return g.a * std::sqrt(kPi / g.b) * std::exp(-kPiSq * x_sq / g.b);
}
// A square root of the amplitude, so that the 2D kernel g(x) g(y) of a Cz term has amplitude
// a·sqrt(π/b): Cz's sum of two Gaussians is filtered as two separable passes whose results
// are added (NVIDIA's misc/separatedConvolutions.pdf).
float csf_gaussian_sqrt_amplitude(float x_sq, CsfGaussian g) {
    return std::sqrt(g.a * std::sqrt(kPi / g.b)) * std::exp(-kPiSq * x_sq / g.b);
}

struct SpatialFilters {
    int radius = 0;
    // Per tap, 2 * radius + 1 of each. y and cx each sum to 1; cz1 and cz2 are scaled together
    // so that their 2D kernels together sum to 1.
    std::vector<float> y, cx, cz1, cz2;
};

SpatialFilters make_spatial_filters(float ppd) {
    SpatialFilters f;
    // Three standard deviations of the widest Gaussian, σ = sqrt(b / (2π²)) degrees.
    f.radius = static_cast<int>(std::ceil(3.0f * std::sqrt(kCsfMaxB / (2.0f * kPiSq)) * ppd));
    const int width = 2 * f.radius + 1;
    const float dx_degrees = 1.0f / ppd;
    f.y.resize(width);
    f.cx.resize(width);
    f.cz1.resize(width);
    f.cz2.resize(width);
    float sum_y = 0.0f, sum_cx = 0.0f, sum_cz1 = 0.0f, sum_cz2 = 0.0f;
    for (int i = 0; i < width; ++i) {
        const float x = static_cast<float>(i - f.radius) * dx_degrees;
        const float x_sq = x * x;
        f.y[i] = csf_gaussian(x_sq, kCsfY);
        f.cx[i] = csf_gaussian(x_sq, kCsfCx);
        f.cz1[i] = csf_gaussian_sqrt_amplitude(x_sq, kCsfCz1);
        f.cz2[i] = csf_gaussian_sqrt_amplitude(x_sq, kCsfCz2);
        sum_y += f.y[i];
        sum_cx += f.cx[i];
        sum_cz1 += f.cz1[i];
        sum_cz2 += f.cz2[i];
    }
    const float norm_y = 1.0f / sum_y, norm_cx = 1.0f / sum_cx;
    const float norm_cz = 1.0f / std::sqrt(sum_cz1 * sum_cz1 + sum_cz2 * sum_cz2);
    for (int i = 0; i < width; ++i) {
        f.y[i] *= norm_y;
        f.cx[i] *= norm_cx;
        f.cz1[i] *= norm_cz;
        f.cz2[i] *= norm_cz;
    }
    return f;
}

struct FeatureFilters {
    int radius = 0;
    // Gaussian g (sums to 1), its 1st derivative dg and 2nd derivative ddg; the positive and
    // the negative weights of dg and ddg are each normalised to sum to +1 and -1.
    std::vector<float> g, dg, ddg;
};

FeatureFilters make_feature_filters(float ppd) {
    FeatureFilters f;
    const float sigma = 0.5f * kFlip.w * ppd;  // pixels
    f.radius = static_cast<int>(std::ceil(3.0f * sigma));
    const int width = 2 * f.radius + 1;
    f.g.resize(width);
    f.dg.resize(width);
    f.ddg.resize(width);
    float sum_g = 0.0f, dg_pos = 0.0f, dg_neg = 0.0f, ddg_pos = 0.0f, ddg_neg = 0.0f;
    for (int i = 0; i < width; ++i) {
        const float x = static_cast<float>(i - f.radius);
        const float g = std::exp(-(x * x) / (2.0f * sigma * sigma));
        const float dg = -x * g;
        const float ddg = (x * x / (sigma * sigma) - 1.0f) * g;
        sum_g += g;
        (dg > 0.0f ? dg_pos : dg_neg) += std::fabs(dg);
        (ddg > 0.0f ? ddg_pos : ddg_neg) += std::fabs(ddg);
        f.g[i] = g;
        f.dg[i] = dg;
        f.ddg[i] = ddg;
    }
    for (int i = 0; i < width; ++i) {
        f.g[i] /= sum_g;
        f.dg[i] /= f.dg[i] > 0.0f ? dg_pos : dg_neg;
        f.ddg[i] /= f.ddg[i] > 0.0f ? ddg_pos : ddg_neg;
    }
    return f;
}

// Rows in parallel; every output pixel is computed by one thread in a fixed order, so the
// result does not depend on the scheduling.
template <class RowFn>
void for_each_row(int height, RowFn&& row_fn) {
    tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y != r.end(); ++y) row_fn(y);
    });
}

using Plane = std::vector<float>;  // width * height, row-major

// 1D convolutions with clamp-to-edge. Each output is 0 + t[0] v[-r] + t[1] v[-r + 1] + ... in
// that order (float, no contraction), the order FLIP.h sums in, so the results are identical;
// the loops run over x innermost so that the compiler can vectorise them.
void convolve_x(const Plane& in, Plane& out, const std::vector<float>& taps, int width,
                int height) {
    const int radius = static_cast<int>(taps.size() / 2);
    out.assign(in.size(), 0.0f);
    tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& r) {
        std::vector<float> padded(std::size_t(width + 2 * radius));  // one row, edges repeated
        for (int y = r.begin(); y != r.end(); ++y) {
            const float* row = &in[std::size_t(y) * width];
            for (int x = -radius; x < width + radius; ++x) {
                padded[std::size_t(x + radius)] = row[std::clamp(x, 0, width - 1)];
            }
            float* dst = &out[std::size_t(y) * width];
            for (std::size_t k = 0; k < taps.size(); ++k) {
                const float t = taps[k];
                const float* src = &padded[k];
                for (int x = 0; x < width; ++x) dst[x] += t * src[x];
            }
        }
    });
}

void convolve_y(const Plane& in, Plane& out, const std::vector<float>& taps, int width,
                int height) {
    const int radius = static_cast<int>(taps.size() / 2);
    out.assign(in.size(), 0.0f);
    for_each_row(height, [&](int y) {
        float* dst = &out[std::size_t(y) * width];
        for (int k = -radius; k <= radius; ++k) {
            const float t = taps[std::size_t(k + radius)];
            const float* src = &in[std::size_t(std::clamp(y + k, 0, height - 1)) * width];
            for (int x = 0; x < width; ++x) dst[x] += t * src[x];
        }
    });
}

void separable(const Plane& in, Plane& tmp, Plane& out, const std::vector<float>& taps_x,
               const std::vector<float>& taps_y, int width, int height) {
    convolve_x(in, tmp, taps_x, width, height);
    convolve_y(tmp, out, taps_y, width, height);
}

// ---------------------------------------------------------------------------------------------
// LDR-FLIP on two linear RGB images already in [0, 1] (interleaved), into `error` (w * h): the
// plain form, one full-image pass per step and filter, as the pipeline above describes it. It
// is the oracle of flip_*_plain; FusedFlip below computes the same numbers faster.

void ldr_flip_plain(const std::vector<float>& ref_rgb, const std::vector<float>& test_rgb,
                    int width, int height, float ppd, std::vector<float>& error) {
    const std::size_t n = std::size_t(width) * height;
    const std::vector<float>* rgb[2] = {&ref_rgb, &test_rgb};

    // 1. YCxCz, per image.
    Plane y[2], cx[2], cz[2];
    for (int im = 0; im < 2; ++im) {
        y[im].resize(n), cx[im].resize(n), cz[im].resize(n);
        const std::vector<float>& src = *rgb[im];
        for_each_row(height, [&](int row) {
            for (std::size_t i = std::size_t(row) * width; i < std::size_t(row + 1) * width; ++i) {
                const Vec3 c =
                    xyz_to_ycxcz(linear_rgb_to_xyz({src[3 * i], src[3 * i + 1], src[3 * i + 2]}));
                y[im][i] = c.x, cx[im][i] = c.y, cz[im][i] = c.z;
            }
        });
    }

    // 2. Colour pipeline: CSF-filter each channel (Cz as the sum of two separable filters),
    // then the colour difference per pixel.
    const SpatialFilters sf = make_spatial_filters(ppd);
    Plane tmp, y_f[2], cx_f[2], cz_f[2], cz2_f;
    for (int im = 0; im < 2; ++im) {
        separable(y[im], tmp, y_f[im], sf.y, sf.y, width, height);
        separable(cx[im], tmp, cx_f[im], sf.cx, sf.cx, width, height);
        separable(cz[im], tmp, cz_f[im], sf.cz1, sf.cz1, width, height);
        separable(cz[im], tmp, cz2_f, sf.cz2, sf.cz2, width, height);
        for (std::size_t i = 0; i < n; ++i) cz_f[im][i] += cz2_f[i];
    }
    const float c_max = std::pow(hyab(hunt_lab_from_linear_rgb({0.0f, 1.0f, 0.0f}),   // green
                                      hunt_lab_from_linear_rgb({0.0f, 0.0f, 1.0f})),  // blue
                                 kFlip.qc);
    const float pc_c_max = kFlip.pc * c_max;
    Plane colour_error(n);
    for_each_row(height, [&](int row) {
        for (std::size_t i = std::size_t(row) * width; i < std::size_t(row + 1) * width; ++i) {
            // Filtered YCxCz -> linear RGB, clamped to the displayable range -> Hunt Lab.
            Vec3 lab[2];
            for (int im = 0; im < 2; ++im) {
                const Vec3 filtered{y_f[im][i], cx_f[im][i], cz_f[im][i]};
                lab[im] =
                    hunt_lab_from_linear_rgb(clamp01(xyz_to_linear_rgb(ycxcz_to_xyz(filtered))));
            }
            float e = std::pow(hyab(lab[0], lab[1]), kFlip.qc);
            // Remap: [0, pc c_max) -> [0, pt) linearly, [pc c_max, c_max] -> [pt, 1].
            if (e < pc_c_max) {
                e *= kFlip.pt / pc_c_max;
            } else {
                e = kFlip.pt + ((e - pc_c_max) / (c_max - pc_c_max)) * (1.0f - kFlip.pt);
            }
            colour_error[i] = e;
        }
    });

    // 3. Feature pipeline on the unfiltered luminance, normalised to [0, 1]:
    // d/dx = (dg along x, g along y), d/dy = (g along x, dg along y); likewise d²/dx², d²/dy².
    const FeatureFilters ff = make_feature_filters(ppd);
    constexpr float kOneOver116 = 1.0f / 116.0f, kSixteenOver116 = 16.0f / 116.0f;
    Plane edge[2], point[2], gx, dx, dy, ddx, ddy;
    for (int im = 0; im < 2; ++im) {
        Plane& lum = y[im];  // no longer needed as Y: normalise in place
        for (float& v : lum) v = v * kOneOver116 + kSixteenOver116;
        separable(lum, tmp, dx, ff.dg, ff.g, width, height);
        separable(lum, tmp, ddx, ff.ddg, ff.g, width, height);
        convolve_x(lum, gx, ff.g, width, height);
        convolve_y(gx, dy, ff.dg, width, height);
        convolve_y(gx, ddy, ff.ddg, width, height);
        edge[im].resize(n), point[im].resize(n);
        for (std::size_t i = 0; i < n; ++i) {
            edge[im][i] = std::sqrt(dx[i] * dx[i] + dy[i] * dy[i]);
            point[im][i] = std::sqrt(ddx[i] * ddx[i] + ddy[i] * ddy[i]);
        }
    }

    // 4. Feature difference, and the combination with the colour difference.
    const float inv_sqrt2 = 1.0f / std::sqrt(2.0f);
    error.resize(n);
    for_each_row(height, [&](int row) {
        for (std::size_t i = std::size_t(row) * width; i < std::size_t(row + 1) * width; ++i) {
            const float edge_diff = std::fabs(edge[0][i] - edge[1][i]);
            const float point_diff = std::fabs(point[0][i] - point[1][i]);
            const float feature_error =
                std::pow(inv_sqrt2 * (edge_diff > point_diff ? edge_diff : point_diff), kFlip.qf);
            error[i] = std::pow(colour_error[i], 1.0f - feature_error);
        }
    });
}

// ---------------------------------------------------------------------------------------------
// LDR-FLIP, fused: the same operations on the same values in the same order as ldr_flip_plain
// (so the maps are identical to the bit), arranged for speed. Per image the horizontal pass
// converts one input row to YCxCz and runs all seven x filters on it while it is in cache
// (Y, Cx, Cz twice for the colour CSFs; dg, ddg, g of the luminance for the features); the
// vertical pass runs the eight y filters over a strip of columns and finishes each pixel
// (colour difference, feature difference, the error) at once. The planes between the two
// passes are allocated once and reused by every exposure of HDR-FLIP; no plane is zeroed
// (each sum starts as 0 + t0 v0, as the plain form's zeroed sums do).

enum XPlane { kXY, kXCx, kXCz1, kXCz2, kXDg, kXDdg, kXG, kXPlanes };

// Eight floats as one value (GCC/Clang vector extension): one AVX register, or two SSE ones.
// Each lane is computed by the same IEEE operations as a scalar float.
typedef float Float8 __attribute__((vector_size(32)));
Float8 load8(const float* p) {
    Float8 v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
void store8(float* p, Float8 v) {
    std::memcpy(p, &v, sizeof v);
}

// dst[j] = 0 + taps[0] rows[0][j] + taps[1] rows[1][j] + ..., for j in [0, n), in that order.
// Blocks of 32 outputs stay in four registers across all the taps (one load per tap and value,
// one store per output; four independent chains of additions), which is where the filters'
// time goes.
void weighted_rows(const float* const* rows, const std::vector<float>& taps, float* dst, int n) {
    const std::size_t count = taps.size();
    int j = 0;
    for (; j + 32 <= n; j += 32) {
        const float t0 = taps[0];
        const float* s0 = rows[0] + j;
        Float8 a0 = 0.0f + t0 * load8(s0), a1 = 0.0f + t0 * load8(s0 + 8);
        Float8 a2 = 0.0f + t0 * load8(s0 + 16), a3 = 0.0f + t0 * load8(s0 + 24);
        for (std::size_t k = 1; k < count; ++k) {
            const float t = taps[k];
            const float* s = rows[k] + j;
            a0 += t * load8(s);
            a1 += t * load8(s + 8);
            a2 += t * load8(s + 16);
            a3 += t * load8(s + 24);
        }
        store8(dst + j, a0);
        store8(dst + j + 8, a1);
        store8(dst + j + 16, a2);
        store8(dst + j + 24, a3);
    }
    for (; j + 8 <= n; j += 8) {
        Float8 a = 0.0f + taps[0] * load8(rows[0] + j);
        for (std::size_t k = 1; k < count; ++k) a += taps[k] * load8(rows[k] + j);
        store8(dst + j, a);
    }
    for (; j < n; ++j) {
        float acc = 0.0f + taps[0] * rows[0][j];
        for (std::size_t k = 1; k < count; ++k) acc += taps[k] * rows[k][j];
        dst[j] = acc;
    }
}

// dst[x] = 0 + taps[0] src[x] + taps[1] src[x + 1] + ..., for x in [0, n). `rows`: scratch
// for taps.size() pointers.
void convolve_row(const float* src, const std::vector<float>& taps, float* dst, int n,
                  const float** rows) {
    for (std::size_t k = 0; k < taps.size(); ++k) rows[k] = src + k;
    weighted_rows(rows, taps, dst, n);
}

// dst[j] = 0 + taps[0] plane(x0 + j, y - r) + ... (rows clamped to the image), j in [0, n).
void convolve_column_strip(const float* plane, const std::vector<float>& taps, int y, int x0, int n,
                           int width, int height, float* dst, const float** rows) {
    const int radius = static_cast<int>(taps.size() / 2);
    for (int k = 0; k < static_cast<int>(taps.size()); ++k)
        rows[k] = plane + std::size_t(std::clamp(y + k - radius, 0, height - 1)) * width + x0;
    weighted_rows(rows, taps, dst, n);
}

class FusedFlip {
  public:
    FusedFlip(int width, int height, float ppd)
        : width_(width),
          height_(height),
          sf_(make_spatial_filters(ppd)),
          ff_(make_feature_filters(ppd)),
          pad_(std::max(sf_.radius, ff_.radius)) {
        c_max_ = std::pow(hyab(hunt_lab_from_linear_rgb({0.0f, 1.0f, 0.0f}),   // green
                               hunt_lab_from_linear_rgb({0.0f, 0.0f, 1.0f})),  // blue
                          kFlip.qc);
        // Uninitialised: every value is written by the horizontal pass before it is read.
        for (auto& im : x_)
            for (auto& plane : im)
                plane = std::make_unique_for_overwrite<float[]>(std::size_t(width) * height);
    }

    // LDR-FLIP of (to_unit(ref), to_unit(test)), to_unit applied to each value (it clamps to
    // [0, 1]); sink(i, error) is called once per pixel i.
    template <class ToUnit, class Sink>
    void run(const float* ref_rgb, const float* test_rgb, ToUnit to_unit, Sink sink) {
        const float* rgb[2] = {ref_rgb, test_rgb};
        tbb::parallel_for(
            tbb::blocked_range<int>(0, height_), [&](const tbb::blocked_range<int>& r) {
                std::vector<float> rows(4 * std::size_t(width_ + 2 * pad_));
                std::vector<const float*> taps(2 * std::size_t(pad_) + 1);
                for (int y = r.begin(); y != r.end(); ++y)
                    for (int im = 0; im < 2; ++im)
                        horizontal(rgb[im], to_unit, y, x_[im], rows.data(), taps.data());
            });
        tbb::parallel_for(tbb::blocked_range<int>(0, height_),
                          [&](const tbb::blocked_range<int>& r) {
                              std::vector<float> strip(kStripScratch * kStrip);
                              std::vector<const float*> taps(2 * std::size_t(pad_) + 1);
                              for (int y = r.begin(); y != r.end(); ++y)
                                  for (int x0 = 0; x0 < width_; x0 += kStrip)
                                      vertical(y, x0, std::min(kStrip, width_ - x0), strip.data(),
                                               taps.data(), sink);
                          });
    }

  private:
    static constexpr int kStrip = 256;               // columns per vertical strip
    static constexpr int kStripScratch = 8 + 2 * 5;  // 8 sums; per image lab (3), edge, point

    int width_, height_;
    SpatialFilters sf_;
    FeatureFilters ff_;
    int pad_;  // the widest radius: padding each side of a horizontal row
    float c_max_ = 0.0f;
    using RawPlane = std::unique_ptr<float[]>;         // width * height, row-major
    std::array<std::array<RawPlane, kXPlanes>, 2> x_;  // per image, the x pass's outputs

    template <class ToUnit>
    void horizontal(const float* rgb, ToUnit to_unit, int y, std::array<RawPlane, kXPlanes>& out,
                    float* rows, const float** taps) const {
        constexpr float kOneOver116 = 1.0f / 116.0f, kSixteenOver116 = 16.0f / 116.0f;
        const int w = width_, padded = w + 2 * pad_;
        float* py = rows;
        float* pcx = rows + padded;
        float* pcz = rows + 2 * padded;
        float* plum = rows + 3 * padded;
        const float* src = rgb + 3 * std::size_t(y) * w;
        for (int x = 0; x < w; ++x) {
            const Vec3 c = xyz_to_ycxcz(linear_rgb_to_xyz(
                {to_unit(src[3 * x]), to_unit(src[3 * x + 1]), to_unit(src[3 * x + 2])}));
            py[pad_ + x] = c.x, pcx[pad_ + x] = c.y, pcz[pad_ + x] = c.z;
            plum[pad_ + x] = c.x * kOneOver116 + kSixteenOver116;
        }
        for (float* row : {py, pcx, pcz, plum}) {  // clamp to the edge
            std::fill(row, row + pad_, row[pad_]);
            std::fill(row + pad_ + w, row + padded, row[pad_ + w - 1]);
        }
        const std::size_t at = std::size_t(y) * w;
        const int ds = pad_ - sf_.radius, df = pad_ - ff_.radius;
        convolve_row(py + ds, sf_.y, &out[kXY][at], w, taps);
        convolve_row(pcx + ds, sf_.cx, &out[kXCx][at], w, taps);
        convolve_row(pcz + ds, sf_.cz1, &out[kXCz1][at], w, taps);
        convolve_row(pcz + ds, sf_.cz2, &out[kXCz2][at], w, taps);
        convolve_row(plum + df, ff_.dg, &out[kXDg][at], w, taps);
        convolve_row(plum + df, ff_.ddg, &out[kXDdg][at], w, taps);
        convolve_row(plum + df, ff_.g, &out[kXG][at], w, taps);
    }

    template <class Sink>
    void vertical(int y, int x0, int n, float* scratch, const float** taps, Sink& sink) const {
        // Per strip column: 8 sums (reused per image), then per image lab (3), edge, point.
        float* sum[8];
        for (int k = 0; k < 8; ++k) sum[k] = scratch + k * kStrip;
        float* lab[2][3];
        float* edge[2];
        float* point[2];
        for (int im = 0; im < 2; ++im) {
            for (int c = 0; c < 3; ++c) lab[im][c] = scratch + (8 + 5 * im + c) * kStrip;
            edge[im] = scratch + (8 + 5 * im + 3) * kStrip;
            point[im] = scratch + (8 + 5 * im + 4) * kStrip;
        }
        const int w = width_, h = height_;
        for (int im = 0; im < 2; ++im) {
            const auto& p = x_[im];
            convolve_column_strip(p[kXY].get(), sf_.y, y, x0, n, w, h, sum[0], taps);
            convolve_column_strip(p[kXCx].get(), sf_.cx, y, x0, n, w, h, sum[1], taps);
            convolve_column_strip(p[kXCz1].get(), sf_.cz1, y, x0, n, w, h, sum[2], taps);
            convolve_column_strip(p[kXCz2].get(), sf_.cz2, y, x0, n, w, h, sum[3], taps);
            convolve_column_strip(p[kXDg].get(), ff_.g, y, x0, n, w, h, sum[4], taps);   // d/dx
            convolve_column_strip(p[kXDdg].get(), ff_.g, y, x0, n, w, h, sum[5], taps);  // d²/dx²
            convolve_column_strip(p[kXG].get(), ff_.dg, y, x0, n, w, h, sum[6], taps);   // d/dy
            convolve_column_strip(p[kXG].get(), ff_.ddg, y, x0, n, w, h, sum[7], taps);  // d²/dy²
            for (int j = 0; j < n; ++j) {
                // Filtered YCxCz -> linear RGB, clamped to the displayable range -> Hunt Lab.
                const Vec3 filtered{sum[0][j], sum[1][j], sum[2][j] + sum[3][j]};
                const Vec3 l =
                    hunt_lab_from_linear_rgb(clamp01(xyz_to_linear_rgb(ycxcz_to_xyz(filtered))));
                lab[im][0][j] = l.x, lab[im][1][j] = l.y, lab[im][2][j] = l.z;
                edge[im][j] = std::sqrt(sum[4][j] * sum[4][j] + sum[6][j] * sum[6][j]);
                point[im][j] = std::sqrt(sum[5][j] * sum[5][j] + sum[7][j] * sum[7][j]);
            }
        }
        const float pc_c_max = kFlip.pc * c_max_;
        const float inv_sqrt2 = 1.0f / std::sqrt(2.0f);
        for (int j = 0; j < n; ++j) {
            const Vec3 l0{lab[0][0][j], lab[0][1][j], lab[0][2][j]};
            const Vec3 l1{lab[1][0][j], lab[1][1][j], lab[1][2][j]};
            float colour = std::pow(hyab(l0, l1), kFlip.qc);
            if (colour < pc_c_max) {
                colour *= kFlip.pt / pc_c_max;
            } else {
                colour = kFlip.pt + ((colour - pc_c_max) / (c_max_ - pc_c_max)) * (1.0f - kFlip.pt);
            }
            const float edge_diff = std::fabs(edge[0][j] - edge[1][j]);
            const float point_diff = std::fabs(point[0][j] - point[1][j]);
            const float feature =
                std::pow(inv_sqrt2 * (edge_diff > point_diff ? edge_diff : point_diff), kFlip.qf);
            sink(std::size_t(y) * w + std::size_t(x0 + j), std::pow(colour, 1.0f - feature));
        }
    }
};

// ---------------------------------------------------------------------------------------------
// HDR exposures.

float luminance(const float* rgb) {
    return 0.2126f * rgb[0] + 0.7152f * rgb[1] + 0.0722f * rgb[2];
}

float aces(float c) {
    return ((c * c) * kAces[0] + c * kAces[1] + kAces[2]) /
           (c * c * kAces[3] + c * kAces[4] + kAces[5]);
}

// The input x_max at which the ACES curve reaches kExposureTarget: the larger root of
// (t0 - T t3) x² + (t1 - T t4) x + (t2 - T t5) = 0.
float aces_input_for_target() {
    const float a = kAces[0] - kExposureTarget * kAces[3];
    const float b = kAces[1] - kExposureTarget * kAces[4];
    const float c = kAces[2] - kExposureTarget * kAces[5];
    const float d1 = -0.5f * (b / a);
    const float d2 = std::sqrt((d1 * d1) - (c / a));
    return d1 + d2;
}

// NVIDIA's computeExposures: start = log2(x_max / Y_max) maps the brightest reference pixel to
// 0.85 after tone mapping, stop = log2(x_max / Y_median) the median one. FLIP.h takes the
// element at index n/2 after nth_element (the upper median for even n) and log2 in double.
// Deviations, only where FLIP.h has no defined result: non-finite luminances are left out;
// if Y_median <= 0, e.g. a black background over half the image (FLIP.h: stop = inf, then
// int(inf) exposures, undefined behaviour; NVIDIA's tool here prints -2147483648 exposures and
// an all-zero map), we take the same statistic over the positive luminances; if none is
// positive (FLIP.h: NaN exposures), start = stop = 0.
void compute_exposures(const RgbImage& reference, float& start, float& stop) {
    std::vector<float> lum;
    lum.reserve(std::size_t(reference.width) * reference.height);
    for (std::size_t i = 0; i + 2 < reference.rgb.size(); i += 3) {
        const float l = luminance(&reference.rgb[i]);
        if (std::isfinite(l)) lum.push_back(l);
    }
    auto upper_median = [](std::vector<float>& v) {
        const auto mid = v.begin() + std::ptrdiff_t(v.size() / 2);
        std::nth_element(v.begin(), mid, v.end());
        return *mid;
    };
    const float y_max = lum.empty() ? 0.0f : *std::max_element(lum.begin(), lum.end());
    if (!(y_max > 0.0f)) {
        start = stop = 0.0f;
        return;
    }
    float y_median = upper_median(lum);
    if (!(y_median > 0.0f)) {
        std::erase_if(lum, [](float l) { return !(l > 0.0f); });
        y_median = upper_median(lum);
    }
    const float x_max = aces_input_for_target();
    start = static_cast<float>(std::log2(static_cast<double>(x_max / y_max)));
    stop = static_cast<float>(std::log2(static_cast<double>(x_max / y_median)));
}

// ---------------------------------------------------------------------------------------------
// Shared entry checks and pooling.

void check_inputs(const RgbImage& reference, const RgbImage& test, const char* fn) {
    auto valid = [](const RgbImage& im) {
        return im.width > 0 && im.height > 0 &&
               im.rgb.size() == 3 * std::size_t(im.width) * std::size_t(im.height);
    };
    if (!valid(reference) || !valid(test)) {
        throw std::invalid_argument(std::string(fn) +
                                    ": empty image or rgb size is not 3 * width * height");
    }
    if (reference.width != test.width || reference.height != test.height) {
        throw std::invalid_argument(std::string(fn) + ": size mismatch: reference " +
                                    std::to_string(reference.width) + "x" +
                                    std::to_string(reference.height) + ", test " +
                                    std::to_string(test.width) + "x" + std::to_string(test.height));
    }
}

// The map's values in ascending order. Maps hold values in [0, 1], whose bit patterns sort as
// unsigned integers, so an LSD radix sort on two 16-bit digits gives std::sort's order in
// linear time; anything else (a negative zero or a NaN would not sort so) takes a comparison
// sort. A sorted order is unique, so the pooled numbers do not depend on which.
std::vector<float> sorted_values(const std::vector<float>& m) {
    std::vector<float> sorted = m;
    const bool unit =
        std::all_of(m.begin(), m.end(), [](float v) { return v >= 0.0f && !std::signbit(v); });
    if (!unit) {
        tbb::parallel_sort(sorted.begin(), sorted.end());
        return sorted;
    }
    std::vector<std::uint32_t> keys(m.size()), scratch(m.size());
    std::memcpy(keys.data(), m.data(), m.size() * sizeof(float));
    std::vector<std::size_t> count(std::size_t(1) << 16);
    for (const int shift : {0, 16}) {
        std::fill(count.begin(), count.end(), 0);
        for (const std::uint32_t k : keys) ++count[(k >> shift) & 0xffffu];
        std::size_t at = 0;
        for (std::size_t& c : count) at += std::exchange(c, at);
        for (const std::uint32_t k : keys) scratch[count[(k >> shift) & 0xffffu]++] = k;
        keys.swap(scratch);
    }
    std::memcpy(sorted.data(), keys.data(), m.size() * sizeof(float));
    return sorted;
}

void pool(FlipResult& r) {
    const auto& m = r.error_map;
    double sum = 0.0, max = 0.0;
    for (float v : m) {
        sum += v;
        max = std::max(max, double(v));
    }
    r.mean = sum / double(m.size());
    r.max = max;

    const std::vector<float> sorted = sorted_values(m);
    const std::size_t n = sorted.size();
    r.median = n % 2 ? sorted[n / 2] : 0.5 * (double(sorted[n / 2 - 1]) + sorted[n / 2]);
    // NVIDIA pooling::getPercentile(0.5, weighted = true), in double.
    r.weighted_median = 0.0;
    double running = 0.0;
    for (float v : sorted) {
        running += v;
        if (running > 0.5 * sum) {
            r.weighted_median = v;
            break;
        }
    }
}

}  // namespace

RgbImage flip_tool_decode_ldr(const RgbImage& file, int bits) {
    if (bits != 8 && bits != 16)
        throw std::invalid_argument(
            "flip_tool_decode_ldr: expected 8 or 16 bits per channel, got " + std::to_string(bits));
    const double scale = bits == 8 ? 255.0 : 65535.0;
    // The EOTF of each of the 256 codes, computed once (the same expression, so the same
    // floats as evaluating it per value).
    float linear[256];
    for (int code = 0; code < 256; ++code) {
        const float s = static_cast<float>(code) / 255.0f;
        linear[code] = s <= 0.04045f ? s / 12.92f : std::pow((s + 0.055f) / 1.055f, 2.4f);
    }
    RgbImage out{file.width, file.height, std::vector<float>(file.rgb.size())};
    for (std::size_t i = 0; i < file.rgb.size(); ++i) {
        const double v =
            std::isfinite(file.rgb[i]) ? std::clamp(double(file.rgb[i]), 0.0, 1.0) : 0.0;
        long code = std::lround(v * scale);
        if (bits == 16) code >>= 8;  // stb_image's 16 -> 8 bit conversion keeps the high byte
        out.rgb[i] = linear[code];
    }
    return out;
}

namespace {

// The exposures flip_hdr evaluates: p's, or automatic ones from the reference.
struct Exposures {
    float start = 0.0f, step = 0.0f;
    int count = 0;
};

Exposures resolve_exposures(const RgbImage& reference, const FlipParameters& p, FlipResult& r) {
    if (std::isinf(p.start_exposure) || std::isinf(p.stop_exposure)) {
        throw std::invalid_argument("flip_hdr: exposures must be finite (NaN: automatic)");
    }
    if (p.num_exposures == 0 || p.num_exposures < -1) {
        throw std::invalid_argument("flip_hdr: num_exposures must be -1 (automatic) or >= 1");
    }
    float start = static_cast<float>(p.start_exposure);
    float stop = static_cast<float>(p.stop_exposure);
    if (std::isnan(start) || std::isnan(stop)) {
        float auto_start = 0.0f, auto_stop = 0.0f;
        compute_exposures(reference, auto_start, auto_stop);
        if (std::isnan(start)) start = auto_start;
        if (std::isnan(stop)) stop = auto_stop;
    }
    if (start > stop) {
        throw std::invalid_argument("flip_hdr: start exposure " + std::to_string(start) +
                                    " is above stop exposure " + std::to_string(stop));
    }
    const int count = p.num_exposures == -1
                          ? static_cast<int>(std::max(2.0f, std::ceil(stop - start)))
                          : p.num_exposures;
    r.start_exposure = start;
    r.stop_exposure = stop;
    r.num_exposures = count;
    return {start, count > 1 ? (stop - start) / static_cast<float>(count - 1) : 0.0f, count};
}

}  // namespace

FlipResult flip_ldr(const RgbImage& reference, const RgbImage& test, const FlipParameters& p) {
    check_inputs(reference, test, "flip_ldr");
    FlipResult r;
    r.error_map.resize(std::size_t(reference.width) * reference.height);
    FusedFlip flip(reference.width, reference.height, static_cast<float>(p.ppd));
    // The input should be in [0, 1]; clamp as FLIP.h does for LDR.
    flip.run(
        reference.rgb.data(), test.rgb.data(), [](float v) { return clamp01(v); },
        [&](std::size_t i, float e) { r.error_map[i] = e; });
    pool(r);
    return r;
}

FlipResult flip_hdr(const RgbImage& reference, const RgbImage& test, const FlipParameters& p) {
    check_inputs(reference, test, "flip_hdr");
    FlipResult r;
    const Exposures ex = resolve_exposures(reference, p, r);
    r.error_map.assign(std::size_t(reference.width) * reference.height, 0.0f);
    FusedFlip flip(reference.width, reference.height, static_cast<float>(p.ppd));
    for (int e = 0; e < ex.count; ++e) {
        const float scale = std::pow(2.0f, ex.start + static_cast<float>(e) * ex.step);
        flip.run(
            reference.rgb.data(), test.rgb.data(),
            [scale](float v) { return clamp01(aces(v * scale)); },
            [&](std::size_t i, float err) {
                if (err > r.error_map[i]) r.error_map[i] = err;
            });
    }
    pool(r);
    return r;
}

FlipResult flip_ldr_plain(const RgbImage& reference, const RgbImage& test,
                          const FlipParameters& p) {
    check_inputs(reference, test, "flip_ldr");
    std::vector<float> ref = reference.rgb, tst = test.rgb;
    for (float& v : ref) v = clamp01(v);
    for (float& v : tst) v = clamp01(v);
    FlipResult r;
    ldr_flip_plain(ref, tst, reference.width, reference.height, static_cast<float>(p.ppd),
                   r.error_map);
    pool(r);
    return r;
}

FlipResult flip_hdr_plain(const RgbImage& reference, const RgbImage& test,
                          const FlipParameters& p) {
    check_inputs(reference, test, "flip_hdr");
    FlipResult r;
    const Exposures ex = resolve_exposures(reference, p, r);
    r.error_map.assign(std::size_t(reference.width) * reference.height, 0.0f);
    std::vector<float> ref(reference.rgb.size()), tst(test.rgb.size()), exposure_error;
    for (int e = 0; e < ex.count; ++e) {
        const float scale = std::pow(2.0f, ex.start + static_cast<float>(e) * ex.step);
        const std::size_t row_floats = 3 * std::size_t(reference.width);
        for_each_row(reference.height, [&](int y) {
            for (std::size_t i = y * row_floats; i < (y + 1) * row_floats; ++i) {
                ref[i] = clamp01(aces(reference.rgb[i] * scale));
                tst[i] = clamp01(aces(test.rgb[i] * scale));
            }
        });
        ldr_flip_plain(ref, tst, reference.width, reference.height, static_cast<float>(p.ppd),
                       exposure_error);
        for (std::size_t i = 0; i < exposure_error.size(); ++i) {
            if (exposure_error[i] > r.error_map[i]) r.error_map[i] = exposure_error[i];
        }
    }
    pool(r);
    return r;
}

}  // namespace shadeval
