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

// Box [lo, hi] of object `object` with its bounding sphere: about the box's centre, its half
// diagonal widened by 1e-5 relative (of itself and of the centre's distance).
template <typename T>
BoxP<T> make_box(const vec3t<T>& lo, const vec3t<T>& hi, uint32_t object) {
    const dvec3 centre = 0.5 * (dvec3(lo) + dvec3(hi));
    const double half = 0.5 * glm::length(dvec3(hi) - dvec3(lo));
    return {lo, hi, object, vec3t<T>(centre), T(half + 1e-5 * (half + glm::length(centre)))};
}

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

// True when the ray starts outside one of box b's slabs, or on its face, and moves away from
// it: then box_span's two crossings of that slab are both t <= 0 (the signs of its divisions
// are exact), so the box has no crossing at t > 0, and a shadow ray's test of it is false
// whether or not it is the ray's own box. Six comparisons instead of the bound's dozen
// multiplications and the slab's six divisions: a shadow ray from a roof rules out its own box
// and every lower box beside it this way.
template <typename T>
SHADEVAL_INLINE bool box_left_behind(T ox, T oy, T oz, T dx, T dy, T dz, const BoxP<T>& b) {
    return ((ox <= b.lo.x) & (dx < T(0))) | ((ox >= b.hi.x) & (dx > T(0))) |
           ((oy <= b.lo.y) & (dy < T(0))) | ((oy >= b.hi.y) & (dy > T(0))) |
           ((oz <= b.lo.z) & (dz < T(0))) | ((oz >= b.hi.z) & (dz > T(0)));
}
template <typename T>
SHADEVAL_INLINE bool box_left_behind(const Ray<T>& ray, const BoxP<T>& b) {
    return box_left_behind(ray.origin.x, ray.origin.y, ray.origin.z, ray.dir.x, ray.dir.y,
                           ray.dir.z, b);
}

// The lanes of a batch in groups of one AVX2 vector (4 doubles or 8 floats): a primitive's
// costly half (square roots, divisions) runs only for the groups that have a lane its cheap
// half did not rule out. Across a crowd of small objects most primitives a batch meets are
// missed by most of its lanes, and skipping a group whose lanes all miss changes no answer.
template <typename T>
inline constexpr int kLaneGroup = 32 / int(sizeof(T));
template <typename T>
inline constexpr int kLaneGroups = kLanes / kLaneGroup<T>;
static_assert(kLanes % kLaneGroup<double> == 0 && kLanes % kLaneGroup<float> == 0);

template <typename T>
inline constexpr unsigned kAllGroups = (1u << kLaneGroups<T>)-1u;

// The bits of the groups with a lane where may[l] != 0.
template <typename T>
SHADEVAL_INLINE unsigned live_groups(const LaneInt<T>* may) {
    unsigned live = 0;
    for (int g = 0; g < kLaneGroups<T>; ++g) {
        LaneInt<T> any = 0;
        for (int l = g * kLaneGroup<T>; l < (g + 1) * kLaneGroup<T>; ++l) any |= may[l];
        live |= unsigned(any != 0) << g;
    }
    return live;
}

// f(l) for every lane of the groups set in `live` (a group's lanes in one loop, which
// vectorises).
template <typename T, typename F>
SHADEVAL_INLINE void for_live_lanes(unsigned live, F&& f) {
    for (int g = 0; g < kLaneGroups<T>; ++g) {
        if (!(live >> g & 1u)) continue;
        for (int l = g * kLaneGroup<T>; l < (g + 1) * kLaneGroup<T>; ++l) f(l);
    }
}

// box_bound_missed for the lanes of the groups in `groups` (missed[l] = 1 where it is true;
// the other groups' lanes are left unset); returns which of those groups have a lane not
// missed (0 when every lane misses), so that the box costs its slab test's divisions only
// where needed.
template <typename T>
inline unsigned box_bound_live_groups(const RayLanes<T>& rays, const BoxP<T>& b, LaneInt<T>* missed,
                                      unsigned groups) {
    const T r2 = b.radius * b.radius;
    unsigned live = 0;
    for (int g = 0; g < kLaneGroups<T>; ++g) {
        if (!(groups >> g & 1u)) continue;
        LaneInt<T> all = 1;
        for (int l = g * kLaneGroup<T>; l < (g + 1) * kLaneGroup<T>; ++l) {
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
        live |= unsigned(all == 0) << g;
    }
    return live;
}

// box_left_behind for the lanes of the groups in `live` (missed[l] |= 1 where it is true);
// returns those groups that still have a lane not missed.
template <typename T>
SHADEVAL_INLINE unsigned box_left_behind_live_groups(const RayLanes<T>& rays, const BoxP<T>& b,
                                                     LaneInt<T>* missed, unsigned live) {
    unsigned left = 0;
    for (int g = 0; g < kLaneGroups<T>; ++g) {
        if (!(live >> g & 1u)) continue;
        LaneInt<T> all = 1;
        for (int l = g * kLaneGroup<T>; l < (g + 1) * kLaneGroup<T>; ++l) {
            const bool behind = box_left_behind(rays.ox[l], rays.oy[l], rays.oz[l], rays.dx[l],
                                                rays.dy[l], rays.dz[l], b);
            missed[l] = ((missed[l] != 0) | behind) ? 1 : 0;
            all &= missed[l];
        }
        left |= unsigned(all == 0) << g;
    }
    return left;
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

// The sphere kernel's cheap half (sphere_setup_lane) for the lanes of the groups in
// `groups`; returns which of those groups have a lane that may cross. The roots:
// sphere_finish_lane(b[l], c[l], disc[l], ...) & may[l].
template <typename T>
struct SphereSetupLanes {
    alignas(64) T b[kLanes], c[kLanes], disc[kLanes];
    alignas(64) LaneInt<T> may[kLanes];
};
template <typename T>
SHADEVAL_INLINE unsigned sphere_setup_lanes(const RayLanes<T>& rays, const SphereLane<T>& s,
                                            SphereSetupLanes<T>& out, unsigned groups) {
    unsigned live = 0;
    for (int g = 0; g < kLaneGroups<T>; ++g) {
        if (!(groups >> g & 1u)) continue;
        LaneInt<T> any = 0;
        for (int l = g * kLaneGroup<T>; l < (g + 1) * kLaneGroup<T>; ++l) {
            out.may[l] = sphere_setup_lane(rays.ox[l], rays.oy[l], rays.oz[l], rays.dx[l],
                                           rays.dy[l], rays.dz[l], s.cx, s.cy, s.cz, s.r2, out.b[l],
                                           out.c[l], out.disc[l])
                             ? 1
                             : 0;
            any |= out.may[l];
        }
        live |= unsigned(any != 0) << g;
    }
    return live;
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

// The reciprocals of a batch's ray directions, for box_slab_live_groups (filled on first use:
// a batch that meets no box needs none).
template <typename T>
struct InverseLanes {
    alignas(64) T x[kLanes], y[kLanes], z[kLanes];
    bool filled = false;
    SHADEVAL_INLINE const InverseLanes& of(const RayLanes<T>& rays) {
        if (!filled) {
            for (int l = 0; l < kLanes; ++l) {
                x[l] = T(1) / rays.dx[l];
                y[l] = T(1) / rays.dy[l];
                z[l] = T(1) / rays.dz[l];
            }
            filled = true;
        }
        return *this;
    }
};

// After box_bound_live_groups, for a closest-hit query, for the groups in `live`: missed[l] = 1
// also where the slab estimate rules lane l out (slab_surely_not_nearer, best[l] the lane's
// best t so far). Returns the groups that still have a lane not missed: only they pay
// box_span_lane's six divisions.
template <typename T>
SHADEVAL_INLINE unsigned box_slab_live_groups(const RayLanes<T>& rays, const InverseLanes<T>& inv,
                                              const BoxP<T>& b, const T* best, LaneInt<T>* missed,
                                              unsigned live) {
    unsigned left = 0;
    for (int g = 0; g < kLaneGroups<T>; ++g) {
        if (!(live >> g & 1u)) continue;
        LaneInt<T> all = 1;
        for (int l = g * kLaneGroup<T>; l < (g + 1) * kLaneGroup<T>; ++l) {
            T near, far, margin;
            box_slab_estimate(rays.ox[l], rays.oy[l], rays.oz[l], inv.x[l], inv.y[l], inv.z[l],
                              b.lo, b.hi, near, far, margin);
            const bool out = slab_surely_not_nearer(near, far, margin, best[l]);
            missed[l] = ((missed[l] != 0) | out) ? 1 : 0;
            all &= missed[l];
        }
        left |= unsigned(all == 0) << g;
    }
    return left;
}

// Box: box_span_lane only; the bounding-sphere test is box_bound_live_groups, once for all
// lanes before the loop.
template <typename T>
SHADEVAL_INLINE bool intersect_lane(const RayLanes<T>& rays, int l, const BoxP<T>& b, T& t_near,
                                    T& t_far, LaneInt<T>& axis_near, LaneInt<T>& axis_far) {
    return box_span_lane(rays.ox[l], rays.oy[l], rays.oz[l], rays.dx[l], rays.dy[l], rays.dz[l],
                         b.lo, b.hi, t_near, t_far, axis_near, axis_far);
}

}  // namespace shadeval::detail
