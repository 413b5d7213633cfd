#include "reference/render.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <type_traits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <glm/geometric.hpp>

#include "core/fresh_memory.h"
#include "reference/detail/lanes.h"
#include "reference/detail/parallel.h"
#include "reference/detail/prepared.h"
#include "reference/detail/primary_cull.h"

namespace shadeval {

CameraRays::CameraRays(const Scene& scene)
    : eye_(scene.camera.position),
      f_(scene.camera.forward()),
      r_(scene.camera.right()),
      u_(scene.camera.true_up()),
      width_(scene.image.width),
      height_(scene.image.height),
      aspect_(scene.image.aspect()),
      tan_half_(std::tan(scene.camera.fov_y * (3.14159265358979323846 / 360.0))),
      half_height_(scene.camera.height / 2.0),
      perspective_(scene.camera.type == CameraType::Perspective) {}

CameraRay CameraRays::eye_relative(double x, double y) const {
    const double xs = (2.0 * x / width_ - 1.0) * aspect_;
    const double ys = 1.0 - 2.0 * y / height_;
    if (perspective_)
        return {dvec3(0.0), glm::normalize(xs * tan_half_ * r_ + ys * tan_half_ * u_ + f_)};
    return {half_height_ * (xs * r_ + ys * u_), f_};
}

// The same operations as eye_relative, in the same order (glm's normalize is v * (1 / sqrt(
// v.v)) with the dot product summed x, y, z), written per component so that they vectorise.
void CameraRays::eye_relative(const double* x, const double* y, Lanes& out) const {
    if (perspective_) {
        for (int l = 0; l < kMaxLanes; ++l) {
            const double a = (2.0 * x[l] / width_ - 1.0) * aspect_ * tan_half_;
            const double b = (1.0 - 2.0 * y[l] / height_) * tan_half_;
            const double vx = a * r_.x + b * u_.x + f_.x, vy = a * r_.y + b * u_.y + f_.y,
                         vz = a * r_.z + b * u_.z + f_.z;
            const double inv = 1.0 / std::sqrt(vx * vx + vy * vy + vz * vz);
            out.ox[l] = out.oy[l] = out.oz[l] = 0.0;
            out.dx[l] = vx * inv;
            out.dy[l] = vy * inv;
            out.dz[l] = vz * inv;
        }
        return;
    }
    for (int l = 0; l < kMaxLanes; ++l) {
        const double xs = (2.0 * x[l] / width_ - 1.0) * aspect_;
        const double ys = 1.0 - 2.0 * y[l] / height_;
        out.ox[l] = half_height_ * (xs * r_.x + ys * u_.x);
        out.oy[l] = half_height_ * (xs * r_.y + ys * u_.y);
        out.oz[l] = half_height_ * (xs * r_.z + ys * u_.z);
        out.dx[l] = f_.x;
        out.dy[l] = f_.y;
        out.dz[l] = f_.z;
    }
}

CameraRay CameraRays::world(double x, double y) const {
    CameraRay r = eye_relative(x, y);
    r.origin += eye_;
    return r;
}

namespace {

using detail::Candidates;
using detail::kLanes;
using detail::LaneTracer;
using detail::Occluder;
using detail::Prepared;
using detail::PrimaryCull;
using detail::SampleAux;

template <typename T>
RenderResult render_with(const Scene& scene, const RenderOptions& opt) {
    const Skips skips = opt.skips ? opt.skip : Skips::none();
    const RenderPlan plan = make_plan(scene, skips);
    // The set-up (the BVH and the grids build in parallel) runs on the render's threads too.
    // One thread: no oneTBB at all, set-up and loops on this thread (detail/parallel.h).
    const bool serial = opt.threads == 1;
    const detail::SerialScope serial_scope(serial);
    std::optional<tbb::task_arena> arena;
    // A local first: emplace takes its argument by reference, which would odr-use TBB's
    // `automatic` (declared, never defined out of line: a link error without inlining).
    const int concurrency = opt.threads > 0 ? opt.threads : int(tbb::task_arena::automatic);
    if (!serial) arena.emplace(concurrency);
    auto in_arena = [&](auto&& f) { return serial ? f() : arena->execute(f); };
    const Prepared<T> prep =
        in_arena([&] { return Prepared<T>(scene, plan, skips.triangle_grids); });
    const LaneTracer<T> tracer(scene, prep);

    const int w = scene.image.width, h = scene.image.height;
    const int k = opt.grid_k.value_or(scene.image.k);
    const int nc = prep.shadow_channels;
    const size_t npix = size_t(w) * size_t(h);
    RenderResult out;
    out.width = w;
    out.height = h;
    out.aux.width = w;
    out.aux.height = h;
    out.aux.shadow_channels = nc;
    // Populated before they are filled (core/fresh_memory.h): their page faults were most
    // of a small scene's set-up.
    assign_prefaulted(out.rgb, npix * 3, 0.0f);
    assign_prefaulted(out.aux.id, npix, kNoObject);
    assign_prefaulted(out.aux.face, npix, kNoObject);
    assign_prefaulted(out.aux.shadow, npix * size_t(nc), 0u);
    if (k > 1) assign_prefaulted(out.aux.mixed, npix, 0u);
    std::vector<uint8_t> refine;  // adaptive: pixels that get the full grid

    std::atomic<uint64_t> primary{0}, shadow{0}, refined{0};
    std::atomic<int> rows_done{0};
    const int centre = k / 2;
    const bool adaptive = opt.adaptive && k > 1;
    const int passes = adaptive ? 2 : 1;
    const int total_rows = h * passes;

    // Through raw pointers (the arrays keep their size from here on), so that the stores of
    // one pixel do not make the compiler reload the others' addresses.
    float* const rgb_out = out.rgb.data();
    uint32_t* const id_out = out.aux.id.data();
    uint32_t* const face_out = out.aux.face.data();
    uint32_t* const shadow_out = out.aux.shadow.data();
    auto store = [rgb_out](size_t pix, const dvec3& c) {
        for (int ch = 0; ch < 3; ++ch) rgb_out[pix * 3 + size_t(ch)] = float(c[ch]);
    };

    // What one worker keeps between pixels: shadow-bit scratch, the current span's
    // candidate list, its shadow cache (one Occluder per light) and the lanes of a batch.
    constexpr int kSpan = kLanes;  // pixels of a row that share one candidate list
    // The lanes' batches are blocks of kBlock x kBlock pixels (centre_rows).
    constexpr int kBlock = 4;
    const bool lanes = skips.ray_batches;
    const PrimaryCull cull(scene, prep, skips.primary_culling, lanes ? kBlock : 0);
    struct Worker {
        std::vector<uint32_t> bits, centre_bits;
        std::vector<Occluder> last;
        Candidates cand, tile;
        int span = -1;
        uint64_t shadow_rays = 0, primary_rays = 0, refined = 0;
        std::vector<double> sx, sy;       // sample positions of one pixel's grid, centre first
        std::vector<uint32_t> lane_bits;  // kLanes * shadow_channels
        SampleAux lane_aux[kLanes];
        dvec3 lane_rgb[kLanes];
    };
    auto candidates = [&](Worker& wk, int i, int j) -> const Candidates& {
        if (i / kSpan != wk.span) {
            wk.span = i / kSpan;
            cull.candidates(wk.span * kSpan, std::min(w, (wk.span + 1) * kSpan), j, j + 1, wk.cand);
        }
        return wk.cand;
    };
    auto write_aux = [&](size_t pix, const SampleAux& aux, const uint32_t* b) {
        id_out[pix] = aux.id;
        face_out[pix] = aux.face;
        if (nc == 1)  // the common case, without a call to memmove
            shadow_out[pix] = b[0];
        else
            std::copy(b, b + nc, shadow_out + pix * size_t(nc));
    };

    // The centre samples of rows [j0, j1) (k = 1, or adaptive pass 1). In lanes, a block of
    // kBlock x (j1 - j0) pixels at a time: a square of 16 pixels keeps the rays of a batch,
    // and their shadow rays' origins, closer together than a row of 16 (fewer candidates
    // across a crowd of small objects); the candidate list is the block's, from the cull's
    // block lists where it has them, else narrowed from a walk for a tile of four blocks.
    constexpr int kTile = 4 * kBlock;  // the blocks of a tile narrow its candidate list
    auto centre_rows = [&](Worker& wk, int j0, int j1) {
        if (!lanes) {
            for (int j = j0; j < j1; ++j) {
                wk.span = -1;
                const size_t row = size_t(j) * size_t(w);
                for (int i = 0; i < w; ++i) {
                    const Candidates& cand = candidates(wk, i, j);
                    SampleAux aux;
                    store(row + size_t(i),
                          tracer.sample(i + 0.5, j + 0.5, cand, aux, wk.centre_bits.data(),
                                        wk.last.data(), wk.shadow_rays));
                    write_aux(row + size_t(i), aux, wk.centre_bits.data());
                }
                wk.primary_rays += uint64_t(w);
            }
            return;
        }
        const bool blocks = cull.has_blocks();
        for (int i0 = 0; i0 < w; i0 += kBlock) {
            const int i1 = std::min(w, i0 + kBlock);
            if (!blocks && i0 % kTile == 0)
                cull.candidates(i0, std::min(w, i0 + kTile), j0, j1, wk.tile);
            double x[kLanes], y[kLanes];
            size_t pix[kLanes];
            int n = 0;
            for (int j = j0; j < j1; ++j)
                for (int i = i0; i < i1; ++i) {
                    x[n] = i + 0.5;
                    y[n] = j + 0.5;
                    pix[n++] = size_t(j) * size_t(w) + size_t(i);
                }
            if (blocks)
                cull.block_lanes(i0 / kBlock, j0 / kBlock, n, x, y, wk.cand);
            else
                cull.narrow_lanes(wk.tile, n, x, y, wk.cand);
            tracer.sample_lanes(n, x, y, wk.cand, wk.lane_aux, wk.lane_bits.data(), wk.last.data(),
                                wk.shadow_rays, wk.lane_rgb);
            for (int l = 0; l < n; ++l) {
                store(pix[l], wk.lane_rgb[l]);
                write_aux(pix[l], wk.lane_aux[l], wk.lane_bits.data() + size_t(l) * size_t(nc));
            }
            wk.primary_rays += uint64_t(n);
        }
        wk.span = -1;  // wk.cand is the last block's now
    };
    static_assert(kBlock * kBlock == kLanes);

    // The k x k grid of one pixel: mean radiance, centre-sample aux, mixed flag. The centre
    // sample first, so every other sample compares against it; the sum in that order.
    auto grid = [&](Worker& wk, int i, int j) {
        const Candidates& cand = candidates(wk, i, j);
        dvec3 acc(0.0);
        SampleAux centre_aux;
        bool mixed = false;
        auto add = [&](const dvec3& c, const SampleAux& aux, const uint32_t* b) {
            acc += c;
            mixed = mixed || aux.id != centre_aux.id || aux.face != centre_aux.face ||
                    !std::equal(b, b + nc, wk.centre_bits.begin());
        };
        if (!lanes) {
            SampleAux aux;
            acc += tracer.sample(i + (centre + 0.5) / k, j + (centre + 0.5) / k, cand, centre_aux,
                                 wk.centre_bits.data(), wk.last.data(), wk.shadow_rays);
            for (int t = 0; t < k; ++t)
                for (int s = 0; s < k; ++s) {
                    if (s == centre && t == centre) continue;
                    add(tracer.sample(i + (s + 0.5) / k, j + (t + 0.5) / k, cand, aux,
                                      wk.bits.data(), wk.last.data(), wk.shadow_rays),
                        aux, wk.bits.data());
                }
        } else {
            int m = 0;
            wk.sx[m] = i + (centre + 0.5) / k;
            wk.sy[m++] = j + (centre + 0.5) / k;
            for (int t = 0; t < k; ++t)
                for (int s = 0; s < k; ++s) {
                    if (s == centre && t == centre) continue;
                    wk.sx[m] = i + (s + 0.5) / k;
                    wk.sy[m++] = j + (t + 0.5) / k;
                }
            for (int c0 = 0; c0 < m; c0 += kLanes) {
                const int n = std::min(kLanes, m - c0);
                tracer.sample_lanes(n, &wk.sx[size_t(c0)], &wk.sy[size_t(c0)], cand, wk.lane_aux,
                                    wk.lane_bits.data(), wk.last.data(), wk.shadow_rays,
                                    wk.lane_rgb);
                for (int l = 0; l < n; ++l) {
                    const uint32_t* b = wk.lane_bits.data() + size_t(l) * size_t(nc);
                    if (c0 + l == 0) {
                        acc += wk.lane_rgb[0];
                        centre_aux = wk.lane_aux[0];
                        std::copy(b, b + nc, wk.centre_bits.begin());
                    } else {
                        add(wk.lane_rgb[l], wk.lane_aux[l], b);
                    }
                }
            }
        }
        return std::make_tuple(acc / double(k * k), centre_aux, mixed);
    };

    // body(range) over [0, n) in parallel, or as one range on this thread for a one-thread
    // render (no tasks to split and steal).
    auto for_range = [&](int n, auto&& body) {
        if (serial)
            body(tbb::blocked_range<int>(0, n, 1));
        else
            tbb::parallel_for(tbb::blocked_range<int>(0, n, 1), body);
    };

    // Rows run in parallel, each chunk of rows with its own Worker.
    auto run_rows = [&](auto&& body) {
        for_range(h, [&](const tbb::blocked_range<int>& r) {
            Worker wk;
            wk.bits.resize(size_t(nc));
            wk.centre_bits.resize(size_t(nc));
            wk.last.resize(prep.lights.size());
            wk.sx.resize(size_t(k) * size_t(k));
            wk.sy.resize(size_t(k) * size_t(k));
            wk.lane_bits.resize(size_t(kLanes) * size_t(nc));
            for (int j = r.begin(); j < r.end(); ++j) {
                wk.span = -1;
                body(wk, j);
                const int done = ++rows_done;
                if (opt.progress) opt.progress(done, total_rows);
            }
            shadow += wk.shadow_rays;
            primary += wk.primary_rays;
            refined += wk.refined;
        });
    };

    // Bands of kBlock rows in parallel, for centre_rows.
    auto run_bands = [&] {
        const int bands = (h + kBlock - 1) / kBlock;
        for_range(bands, [&](const tbb::blocked_range<int>& r) {
            Worker wk;
            wk.centre_bits.resize(size_t(nc));
            wk.last.resize(prep.lights.size());
            wk.lane_bits.resize(size_t(kLanes) * size_t(nc));
            for (int b = r.begin(); b < r.end(); ++b) {
                const int j0 = b * kBlock, j1 = std::min(h, j0 + kBlock);
                centre_rows(wk, j0, j1);
                const int done = (rows_done += j1 - j0);
                if (opt.progress) opt.progress(done, total_rows);
            }
            shadow += wk.shadow_rays;
            primary += wk.primary_rays;
        });
    };

    const auto loop_start = std::chrono::steady_clock::now();
    auto loops = [&] {
        if (!adaptive) {
            if (k == 1) {
                run_bands();
                return;
            }
            run_rows([&](Worker& wk, int j) {
                for (int i = 0; i < w; ++i) {
                    const size_t pix = size_t(j) * size_t(w) + size_t(i);
                    auto [c, aux, mixed] = grid(wk, i, j);
                    store(pix, c);
                    write_aux(pix, aux, wk.centre_bits.data());
                    out.aux.mixed[pix] = mixed ? 1u : 0u;
                    wk.primary_rays += uint64_t(k) * uint64_t(k);
                }
            });
            return;
        }
        // Adaptive, pass 1: the pixel centre only.
        run_bands();
        // Which pixels need the grid: any aux difference or a value spread in the 3x3.
        refine.assign(npix, 0);
        const std::vector<float> centre_rgb = out.rgb;
        for_range(h, [&](const tbb::blocked_range<int>& rows) {
            for (int j = rows.begin(); j < rows.end(); ++j)
                for (int i = 0; i < w; ++i) {
                    const size_t p = size_t(j) * size_t(w) + size_t(i);
                    bool need = false;
                    for (int dj = -1; dj <= 1 && !need; ++dj)
                        for (int di = -1; di <= 1 && !need; ++di) {
                            const int x = i + di, y = j + dj;
                            if (x < 0 || y < 0 || x >= w || y >= h) continue;
                            const size_t q = size_t(y) * size_t(w) + size_t(x);
                            need =
                                out.aux.id[q] != out.aux.id[p] ||
                                out.aux.face[q] != out.aux.face[p] ||
                                !std::equal(
                                    out.aux.shadow.begin() + std::ptrdiff_t(q * size_t(nc)),
                                    out.aux.shadow.begin() + std::ptrdiff_t((q + 1) * size_t(nc)),
                                    out.aux.shadow.begin() + std::ptrdiff_t(p * size_t(nc)));
                            for (int ch = 0; ch < 3 && !need; ++ch)
                                need = std::abs(centre_rgb[q * 3 + size_t(ch)] -
                                                centre_rgb[p * 3 + size_t(ch)]) >
                                       opt.adaptive_threshold;
                        }
                    refine[p] = need ? 1 : 0;
                }
        });
        // Pass 2: the full grid where needed (aux from pass 1 stays: the centre sample).
        run_rows([&](Worker& wk, int j) {
            for (int i = 0; i < w; ++i) {
                const size_t pix = size_t(j) * size_t(w) + size_t(i);
                if (!refine[pix]) continue;
                auto [c, aux, mixed] = grid(wk, i, j);
                store(pix, c);
                write_aux(pix, aux, wk.centre_bits.data());
                out.aux.mixed[pix] = mixed ? 1u : 0u;
                wk.primary_rays += uint64_t(k) * uint64_t(k);
                ++wk.refined;
            }
        });
    };
    in_arena(loops);
    out.stats.loop_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - loop_start).count();
    out.stats.primary_rays = primary;
    out.stats.shadow_rays = shadow;
    out.stats.supersampled_pixels = refined;
    return out;
}

}  // namespace

RenderResult render(const Scene& scene, const RenderOptions& options) {
    return options.precision == Precision::Float ? render_with<float>(scene, options)
                                                 : render_with<double>(scene, options);
}

}  // namespace shadeval
