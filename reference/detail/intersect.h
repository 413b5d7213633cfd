// The renderer's spheres, planes and boxes as it holds them (eye-relative, in precision T),
// each with ONE intersection kernel that every query shares (pbrt-v4's shapes: a shape's
// basic intersection, then what closest-hit and occlusion each make of it): the crossings of
// the ray with the primitive, with no choice between them. The closest-hit queries take the
// nearest with t > 0, the shadow queries every one except the crossing at P (detail/tracer.h;
// the lane forms, one ray lane at a time, in detail/lanes.h). Triangles live in the BVH
// (detail/bvh.h: closer_triangle, meets_triangle); their test is in detail/geometry.h.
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

// The kernels for one ray. Sphere: both crossings t0 <= t1 (sphere_roots; false when the ray
// misses, or when both crossings lie behind its origin).
template <typename T>
SHADEVAL_INLINE bool intersect(const Ray<T>& ray, const SphereP<T>& s, T& t0, T& t1) {
    return sphere_roots(ray, s.center, s.radius, t0, t1);
}

// Plane: its one crossing; false when the ray runs parallel to it.
template <typename T>
SHADEVAL_INLINE bool intersect(const Ray<T>& ray, const PlaneP<T>& p, T& t) {
    const T denom = glm::dot(ray.dir, p.normal);
    if (denom == T(0)) return false;
    t = glm::dot(p.point - ray.origin, p.normal) / denom;
    return true;
}

// Box: the entry and exit crossings (box_span, after the bounding-sphere test), each with
// the axis of its face.
template <typename T>
SHADEVAL_INLINE bool intersect(const Ray<T>& ray, const BoxP<T>& b, T& t_near, T& t_far,
                               int& axis_near, int& axis_far) {
    return !box_bound_missed(ray, b) &&
           box_span(ray, b.lo, b.hi, t_near, t_far, axis_near, axis_far);
}

// The same kernels for lane l of a batch of rays, branch-free, so that a loop over the lanes
// vectorises (the same operations, so each lane gets the scalar kernel's crossings wherever
// that returns true; sphere: see sphere_roots_lane). The primitive comes as values taken out
// of the loop (lane_form), which the lanes' stores cannot alias.
template <typename T>
struct SphereLane {
    T cx, cy, cz, r2;
};
template <typename T>
SHADEVAL_INLINE SphereLane<T> lane_form(const SphereP<T>& s) {
    return {s.center.x, s.center.y, s.center.z, s.radius * s.radius};
}
template <typename T>
SHADEVAL_INLINE bool intersect_lane(const RayLanes<T>& rays, int l, const SphereLane<T>& s, T& t0,
                                    T& t1) {
    return sphere_roots_lane(rays.ox[l], rays.oy[l], rays.oz[l], rays.dx[l], rays.dy[l], rays.dz[l],
                             s.cx, s.cy, s.cz, s.r2, t0, t1);
}

template <typename T>
struct PlaneLane {
    T px, py, pz, nx, ny, nz;
};
template <typename T>
SHADEVAL_INLINE PlaneLane<T> lane_form(const PlaneP<T>& p) {
    return {p.point.x, p.point.y, p.point.z, p.normal.x, p.normal.y, p.normal.z};
}
// t is computed (and meaningless) also where it returns false.
template <typename T>
SHADEVAL_INLINE bool intersect_lane(const RayLanes<T>& rays, int l, const PlaneLane<T>& p, T& t) {
    const T denom = rays.dx[l] * p.nx + rays.dy[l] * p.ny + rays.dz[l] * p.nz;
    t = ((p.px - rays.ox[l]) * p.nx + (p.py - rays.oy[l]) * p.ny + (p.pz - rays.oz[l]) * p.nz) /
        denom;
    return denom != T(0);
}

// Box: box_span_lane only; the bounding-sphere test is box_bound_missed_lanes, once for all
// lanes before the loop.
template <typename T>
SHADEVAL_INLINE bool intersect_lane(const RayLanes<T>& rays, int l, const BoxP<T>& b, T& t_near,
                                    T& t_far, LaneInt<T>& axis_near, LaneInt<T>& axis_far) {
    return box_span_lane(rays.ox[l], rays.oy[l], rays.oz[l], rays.dx[l], rays.dy[l], rays.dz[l],
                         b.lo, b.hi, t_near, t_far, axis_near, axis_far);
}

}  // namespace shadeval::detail
