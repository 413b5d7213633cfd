// The renderer's bounded and unbounded primitives (spheres, planes, boxes) as it holds them,
// eye-relative in precision T, and the tests on them that its queries share (pbrt-v4's
// shapes: the primitive's data next to its intersection code). Triangles live in the BVH
// (detail/bvh.h), their test in detail/geometry.h.
#pragma once

#include <cstdint>

#include <glm/geometric.hpp>

#include "reference/detail/geometry.h"
#include "reference/detail/hit.h"

namespace shadeval::detail {

template <typename T>
struct SphereP {
    vec3t<T> center;
    T radius;
    uint32_t object;
};

template <typename T>
struct PlaneP {
    vec3t<T> point, normal;
    uint32_t object;
};

template <typename T>
struct BoxP {
    vec3t<T> lo, hi;
    uint32_t object;
    vec3t<T> centre;  // of a bounding sphere, generous by 1e-5 relative: a ray that misses
    T radius;         // it cannot meet the box, whatever the rounding (box_bound_missed)
};

// True when the ray (t > 0) surely misses box b: a dozen multiplications instead of the
// slab test's six divisions, for the many rays that pass far from a box.
template <typename T>
inline bool box_bound_missed(const Ray<T>& ray, const BoxP<T>& b) {
    using V = vec3t<T>;
    const V oc = ray.origin - b.centre;
    const T along = glm::dot(oc, ray.dir);
    const T r2 = b.radius * b.radius;
    if (along > T(0) && glm::dot(oc, oc) > r2) return true;  // wholly behind the origin
    const V f = oc - along * ray.dir;
    return glm::dot(f, f) > r2;
}

// box_bound_missed for each lane (missed[l] = 1 where it is true); false when every
// lane misses, so that the box costs its slab test's divisions only when needed.
template <typename T>
inline bool box_bound_missed_lanes(const RayLanes<T>& rays, const BoxP<T>& b, LaneInt<T>* missed) {
    const T r2 = b.radius * b.radius;
    LaneInt<T> all = 1;
    for (int l = 0; l < kLanes; ++l) {
        const T ox = rays.ox[l] - b.centre.x, oy = rays.oy[l] - b.centre.y,
                oz = rays.oz[l] - b.centre.z;
        const T dx = rays.dx[l], dy = rays.dy[l], dz = rays.dz[l];
        const T along = ox * dx + oy * dy + oz * dz;
        const T fx = ox - along * dx, fy = oy - along * dy, fz = oz - along * dz;
        const bool behind = (along > T(0)) & ((ox * ox + oy * oy + oz * oz) > r2);
        const bool wide = (fx * fx + fy * fy + fz * fz) > r2;
        missed[l] = (behind | wide) ? 1 : 0;
        all &= missed[l];
    }
    return all == 0;
}

}  // namespace shadeval::detail
