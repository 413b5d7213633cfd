// What the renderer's ray queries return (detail/tracer.h, detail/lanes.h): a primary ray's
// nearest hit, the same for a batch of lanes, and the shadow cache's last occluder. Kept
// apart so that the scalar and the lane queries share one definition of a hit.
#pragma once

#include <cstdint>
#include <limits>

#include "reference/detail/geometry.h"
#include "reference/render.h"
#include "scene/scene.h"

namespace shadeval::detail {

enum class HitKind : uint8_t { None, Sphere, Plane, Box, Triangle };

template <typename T>
struct Hit {
    T t = std::numeric_limits<T>::infinity();
    uint32_t object = kNoObject;
    HitKind kind = HitKind::None;
    uint32_t prim = 0;  // index into the per-kind array (BVH order for triangles)
    T b1 = 0, b2 = 0;   // triangle barycentrics
    int axis = 0;       // box face axis
};

// The last primitive that blocked a light, per thread (Tracer::occluded). Triangles are
// cached as a whole: the light's grid or the BVH is then queried first.
struct Occluder {
    HitKind kind = HitKind::None;
    uint32_t index = 0;
    // How this light's batches whose shadow rays all start on one object have fared walking
    // the object BVH (LaneTracer::walks_go_deep): a decaying count of such walks and of the
    // spheres and boxes they visited, and the batches sent to the light's grid since the
    // last walk. Set only by those batches; the shadow cache's updates keep them.
    uint32_t walks = 0, visits = 0, since_walk = 0;
    void cache(HitKind k, uint32_t i) { kind = k, index = i; }
};

// Primary rays' nearest hits, kLanes at a time (RayLanes, geometry.h). Lane integers have
// T's width, which keeps the loops that mix them with T uniform in vector length.
constexpr int kLanes = kRayLanes;
static_assert(kLanes == CameraRays::kMaxLanes);

template <typename T>
struct HitLanes {
    using I = LaneInt<T>;
    alignas(64) T t[kLanes], b1[kLanes], b2[kLanes];
    alignas(64) I object[kLanes], kind[kLanes], prim[kLanes], axis[kLanes];
    Hit<T> hit(int l) const {
        Hit<T> h;
        h.t = t[l];
        h.object = uint32_t(object[l]);
        h.kind = HitKind(kind[l]);
        h.prim = uint32_t(prim[l]);
        if (h.kind == HitKind::Triangle) {  // written only by triangle hits
            h.b1 = b1[l];
            h.b2 = b2[l];
        }
        if (h.kind == HitKind::Box) h.axis = int(axis[l]);
        return h;
    }
};

}  // namespace shadeval::detail
