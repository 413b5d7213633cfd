// The reference renderer: the spec's image of a scene, in double (default) or float.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "core/image.h"
#include "reference/plan.h"
#include "scene/scene.h"

namespace shadeval {

enum class Precision { Double, Float };

struct RenderOptions {
    Precision precision = Precision::Double;
    int threads = 0;            // 0: all hardware threads
    std::optional<int> grid_k;  // overrides image.samples_per_pixel = k * k
    bool skips = true;          // false: the plan that skips nothing (for tests)
    Skips skip;                 // with skips = true: which of them (plan.h), all by default
    // Adaptive: one centre sample per pixel, the k x k grid only where the pixel or a
    // neighbour differs in object, triangle (flat meshes) or shadow bits, or where the
    // centre values of the 3x3 neighbourhood spread by more than adaptive_threshold.
    bool adaptive = false;
    double adaptive_threshold = 1.0 / 256.0;
    // Called from worker threads with (rows done, rows in all) as rows finish.
    std::function<void(int, int)> progress;
};

struct RenderStats {
    uint64_t primary_rays = 0;
    uint64_t shadow_rays = 0;
    uint64_t supersampled_pixels = 0;  // adaptive only
    double loop_seconds = 0.0;         // wall time of the pixel loops alone (no set-up, no I/O)
};

// The image (row 0 at the top) and its aux image (core/image.h).
struct RenderResult : RgbImage {
    AuxImage aux;
    RenderStats stats;
};

RenderResult render(const Scene& scene, const RenderOptions& options = {});

// Primary rays (the spec, "Pixels") for sample positions (x, y) in pixel units.
struct CameraRay {
    dvec3 origin, dir;  // dir is unit
};
class CameraRays {
  public:
    explicit CameraRays(const Scene& scene);
    // Origin relative to the eye (exactly 0 for perspective), as the renderer works.
    CameraRay eye_relative(double x, double y) const;
    CameraRay world(double x, double y) const;
    // kMaxLanes rays at once, one per lane (structure of arrays, so that the compiler can
    // compute several in one SIMD instruction): lane l is exactly eye_relative(x[l], y[l]).
    static constexpr int kMaxLanes = 16;
    struct Lanes {
        alignas(64) double ox[kMaxLanes], oy[kMaxLanes], oz[kMaxLanes];
        alignas(64) double dx[kMaxLanes], dy[kMaxLanes], dz[kMaxLanes];
    };
    void eye_relative(const double* x, const double* y, Lanes& out) const;

  private:
    dvec3 eye_, f_, r_, u_;
    double width_, height_, aspect_, tan_half_, half_height_;
    bool perspective_;
};

}  // namespace shadeval
