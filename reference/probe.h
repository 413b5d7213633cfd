// Per-sample geometric facts of the spec's image: what each camera sample hits, and how each
// light meets that point. The validation uses them to compute the pixels where an external
// renderer's named model difference can act (its region), from geometry rather than from
// keywords: e.g. where a shadow ray passes within POV-Ray's 1e-3 of an occluder.
//
// The probe traces in double, eye-relative, with the renderer's own intersection kernels
// (reference/detail/geometry.h, the BVH) and the spec's rules (nearest t > 0, the object listed
// first wins ties, a shadow ray ignores only the crossing at P); it is simple and scalar,
// since it runs once per validation, not per pixel of a benchmark.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <vector>

#include "scene/scene.h"

namespace shadeval {

struct LightFacts {
    double n_dot_l = 0.0;  // shading N (faced toward the viewer) . L
    double r_dot_v = 0.0;  // the Phong cosine R.V, R = 2(N.L)N - L
    double distance = std::numeric_limits<double>::infinity();  // to a point light
    // The shadow ray from P meets a surface other than the crossing at P at 0 < t <= band
    // (near) or, for a point light, at d - band <= t < d (far). Only for lights with shadows.
    bool near_occluder = false, far_occluder = false;
};

struct SampleFacts {
    uint32_t object = 0xFFFFFFFFu;   // index into Scene::objects, or none (background)
    double t = 0.0;                  // primary hit distance (from the orthographic origin plane)
    std::vector<LightFacts> lights;  // by light; empty for background samples
};

struct ProbeOptions {
    double shadow_band = 1e-3;  // the band tested for near/far occluders
    std::optional<int> grid_k;  // overrides image.samples_per_pixel = k * k
    int threads = 0;
};

// Calls visit(x, y, facts) for every sample of pixel (x, y), the pixel's k * k samples in a
// row on one thread; pixels run in parallel (visit must be safe for distinct pixels).
void probe_samples(const Scene& scene, const ProbeOptions& options,
                   const std::function<void(int x, int y, const SampleFacts&)>& visit);

}  // namespace shadeval
