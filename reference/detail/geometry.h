// Ray-primitive intersection in either precision, for coordinates relative to the eye.
//
// Shadow rays follow the spec's rule with no epsilon: a ray starting at P on primitive X
// ignores only the crossing at P, i.e. the root nearest t = 0 of X's own sphere/box, X's own
// plane entirely, or X's own triangle; every other crossing with 0 < t < t_max counts.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

#include "reference/detail/shading.h"

namespace shadeval {

template <typename T>
struct Ray {
    vec3t<T> origin;
    vec3t<T> dir;  // unit
};

// x as a float no greater (float_below) or no less (float_above) than x: bounds kept in
// float (BVH nodes, grid footprints) stay conservative. Beyond float's range the bound is
// the largest float or an infinity, still on the right side.
inline float float_below(double x) {
    const float f = float(x);
    return double(f) > x ? std::nextafter(f, -std::numeric_limits<float>::infinity()) : f;
}
inline float float_above(double x) {
    const float f = float(x);
    return double(f) < x ? std::nextafter(f, std::numeric_limits<float>::infinity()) : f;
}

// Rays kRayLanes at a time, as structure of arrays, so that loops over lanes compile to SIMD
// instructions (detail/lanes.h, Bvh::closest_lanes).
inline constexpr int kRayLanes = 16;
// Lane masks and indices as integers of T's width, so that loops mixing them with T keep one
// vector length.
template <typename T>
using LaneInt = std::conditional_t<sizeof(T) == sizeof(double), int64_t, int32_t>;

template <typename T>
struct RayLanes {
    alignas(64) T ox[kRayLanes], oy[kRayLanes], oz[kRayLanes];
    alignas(64) T dx[kRayLanes], dy[kRayLanes], dz[kRayLanes];
    Ray<T> ray(int l) const { return {{ox[l], oy[l], oz[l]}, {dx[l], dy[l], dz[l]}}; }
};

// Both roots of |o + t d - c|^2 = r^2 (t0 <= t1), or false when the ray misses.
// Uses the closest-approach form of the discriminant (r^2 - |f|^2, f = oc - b d) and the
// stable q-form of the roots, so far-away and near-tangent rays keep their precision.
#define SHADEVAL_INLINE inline __attribute__((always_inline))

template <typename T>
SHADEVAL_INLINE bool sphere_roots(const Ray<T>& ray, const vec3t<T>& center, T radius, T& t0,
                                  T& t1) {
    const vec3t<T> oc = ray.origin - center;
    const T b = glm::dot(oc, ray.dir);
    const T c = glm::dot(oc, oc) - radius * radius;
    // Both roots negative (origin outside, sphere behind): no crossing with t > 0 at all.
    // Callers only ever accept roots > 0, so report the miss early.
    if (c > T(0) && b > T(0)) return false;
    const vec3t<T> f = oc - b * ray.dir;
    const T disc = radius * radius - glm::dot(f, f);
    if (disc < T(0)) return false;
    const T q = -b - std::copysign(std::sqrt(disc), b);
    if (q == T(0)) {  // b = 0 and tangent: a double root at 0 (the ray starts on the sphere)
        t0 = t1 = T(0);
        return true;
    }
    t0 = q;
    t1 = c / q;
    if (t0 > t1) std::swap(t0, t1);
    return true;
}

// Slab test. On a hit, [t_near, t_far] with the axis of each crossing.
template <typename T>
SHADEVAL_INLINE bool box_span(const Ray<T>& ray, const vec3t<T>& lo, const vec3t<T>& hi, T& t_near,
                              T& t_far, int& axis_near, int& axis_far) {
    t_near = -std::numeric_limits<T>::infinity();
    t_far = std::numeric_limits<T>::infinity();
    axis_near = axis_far = 0;
    for (int a = 0; a < 3; ++a) {
        if (ray.dir[a] == T(0)) {
            if (ray.origin[a] < lo[a] || ray.origin[a] > hi[a]) return false;
            continue;
        }
        // Division, not a reciprocal: a face then gets exactly the t of a coincident
        // axis-aligned plane, so the spec's "object listed first wins" tie rule applies.
        T ta = (lo[a] - ray.origin[a]) / ray.dir[a];
        T tb = (hi[a] - ray.origin[a]) / ray.dir[a];
        if (ta > tb) std::swap(ta, tb);
        if (ta > t_near) {
            t_near = ta;
            axis_near = a;
        }
        if (tb < t_far) {
            t_far = tb;
            axis_far = a;
        }
    }
    return t_near <= t_far;
}

// The crossing of its own sphere by a shadow ray from P on it (unit direction d), other than
// the one at P: t = -2 (P - c).d. The two roots of |P + t d - c|^2 = r^2 sum to -2 (P - c).d
// (Vieta), and the spec's crossing at P is t = 0. Not far_root_from_zero of sphere_roots:
// for a grazing ray (N.L = s) the roots are 0 and -2 r s, and the discriminant r^2 - |f|^2
// = (r s)^2 drowns in its rounding (eps r^2) once s < sqrt(eps), so the computed roots of a
// P that rounding left inside come out as +-sqrt(eps) r, nearly symmetric, and "the one
// farther from 0" is a coin toss: float acne at N.L up to 1e-4 (stress seeds 5, 2^64 - 1).
// -2 (P - c).d carries the dot product's own error, ~eps r, whatever the angle.
template <typename T>
SHADEVAL_INLINE T sphere_far_crossing_from(const vec3t<T>& p, const vec3t<T>& d,
                                           const vec3t<T>& center) {
    return T(-2) * glm::dot(p - center, d);
}

// Of two crossings, the one that is not "at P" (the one farther from t = 0).
template <typename T>
T far_root_from_zero(T a, T b) {
    return std::abs(a) <= std::abs(b) ? b : a;
}

// The lane forms of sphere_roots and box_span, for loops over ray lanes: the same
// operations in the same order, with the branches turned into selects so that the loops
// vectorise; every lane gets exactly the scalar function's answer. They return whether the
// scalar function would return true, except that sphere_roots_lane also returns false for
// the double root at t = 0 (sphere_roots: true, t0 = t1 = 0), which no caller counts.
// sphere_roots_lane in two halves, so that a batch can skip the square root and the
// division (the costly half) for groups of lanes that all miss: sphere_setup_lane gives b, c
// and the discriminant and whether the lane may cross (not wholly behind, disc >= 0);
// sphere_finish_lane the roots from them. The same operations as sphere_roots_lane.
template <typename T>
SHADEVAL_INLINE bool sphere_setup_lane(T ox, T oy, T oz, T dx, T dy, T dz, T cx, T cy, T cz, T r2,
                                       T& b, T& c, T& disc) {
    const T ocx = ox - cx, ocy = oy - cy, ocz = oz - cz;
    b = ocx * dx + ocy * dy + ocz * dz;
    c = (ocx * ocx + ocy * ocy + ocz * ocz) - r2;
    const T fx = ocx - b * dx, fy = ocy - b * dy, fz = ocz - b * dz;
    disc = r2 - (fx * fx + fy * fy + fz * fz);
    const bool behind = (c > T(0)) & (b > T(0));
    const bool miss = disc < T(0);
    return !behind & !miss;
}

template <typename T>
SHADEVAL_INLINE bool sphere_finish_lane(T b, T c, T disc, T& t0, T& t1) {
    const T q = -b - std::copysign(std::sqrt(disc), b);
    const T r = c / q;
    t0 = q > r ? r : q;
    t1 = q > r ? q : r;
    return q != T(0);
}

template <typename T>
SHADEVAL_INLINE bool sphere_roots_lane(T ox, T oy, T oz, T dx, T dy, T dz, T cx, T cy, T cz, T r2,
                                       T& t0, T& t1) {
    T b, c, disc;
    const bool may = sphere_setup_lane(ox, oy, oz, dx, dy, dz, cx, cy, cz, r2, b, c, disc);
    const bool nonzero = sphere_finish_lane(b, c, disc, t0, t1);
    return may & nonzero;
}

// One axis of box_span: `outside` when the ray runs parallel to the slab outside it.
template <typename T, typename I>
SHADEVAL_INLINE void box_slab_lane(T o, T d, T lo, T hi, I axis, T& t_near, T& t_far, I& axis_near,
                                   I& axis_far, bool& outside) {
    const bool zero = d == T(0);
    const bool out = (o < lo) | (o > hi);
    outside = outside | (zero & out);
    const T ta = (lo - o) / d, tb = (hi - o) / d;
    const T near = ta > tb ? tb : ta, far = ta > tb ? ta : tb;
    const bool up_near = !zero & (near > t_near), up_far = !zero & (far < t_far);
    t_near = up_near ? near : t_near;
    axis_near = up_near ? axis : axis_near;
    t_far = up_far ? far : t_far;
    axis_far = up_far ? axis : axis_far;
}

template <typename T, typename I>
SHADEVAL_INLINE bool box_span_lane(T ox, T oy, T oz, T dx, T dy, T dz, const vec3t<T>& lo,
                                   const vec3t<T>& hi, T& t_near, T& t_far, I& axis_near,
                                   I& axis_far) {
    t_near = -std::numeric_limits<T>::infinity();
    t_far = std::numeric_limits<T>::infinity();
    axis_near = axis_far = 0;
    bool outside = false;
    box_slab_lane(ox, dx, lo.x, hi.x, I(0), t_near, t_far, axis_near, axis_far, outside);
    box_slab_lane(oy, dy, lo.y, hi.y, I(1), t_near, t_far, axis_near, axis_far, outside);
    box_slab_lane(oz, dz, lo.z, hi.z, I(2), t_near, t_far, axis_near, axis_far, outside);
    return !outside & (t_near <= t_far);
}

// box_span's crossings estimated with multiplications by the ray's reciprocal direction
// (inv = 1 / d, once per ray) instead of its six divisions, to rule out boxes the ray surely
// misses. Each estimate (lo - o) * inv lies within 3 roundings (3 u, relative) of box_span's
// quotient (lo - o) / d (both from the same lo - o): here `margin` allows 16 eps (32 u) of
// the sum of the |crossings| plus 16 smallest normals (subnormal results), so box_span's entry
// lies in [near - margin, near + margin] and its exit in [far - margin, far + margin].
// `margin` is infinite (nothing can be ruled out) when a crossing is not finite or near
// overflow: a zero direction component (inv infinite) or a far-away box; box_span decides
// those. The callers' tests then compare near - margin and far + margin, which an infinite
// margin makes false.
template <typename T>
SHADEVAL_INLINE void box_slab_estimate(T ox, T oy, T oz, T ix, T iy, T iz, const vec3t<T>& lo,
                                       const vec3t<T>& hi, T& near, T& far, T& margin) {
    const T ax = (lo.x - ox) * ix, bx = (hi.x - ox) * ix;
    const T ay = (lo.y - oy) * iy, by = (hi.y - oy) * iy;
    const T az = (lo.z - oz) * iz, bz = (hi.z - oz) * iz;
    const T nx = ax > bx ? bx : ax, fx = ax > bx ? ax : bx;
    const T ny = ay > by ? by : ay, fy = ay > by ? ay : by;
    const T nz = az > bz ? bz : az, fz = az > bz ? az : bz;
    near = std::max(std::max(nx, ny), nz);
    far = std::min(std::min(fx, fy), fz);
    // A sum, not a max, so that a NaN (0 * inf) or inf anywhere makes the margin infinite.
    const T mag = ((std::abs(ax) + std::abs(bx)) + (std::abs(ay) + std::abs(by))) +
                  (std::abs(az) + std::abs(bz));
    constexpr T kEps = T(16) * std::numeric_limits<T>::epsilon();
    constexpr T kTiny = T(16) * std::numeric_limits<T>::min();
    constexpr T kBig = std::numeric_limits<T>::max() / T(16);
    margin = mag < kBig ? kEps * mag + kTiny : std::numeric_limits<T>::infinity();  // NaN: inf
}

// From the estimate: true when box_span's [t_near, t_far] is surely empty, or lies wholly at
// t <= 0, or when its nearest crossing with t > 0 is surely beyond `best` (t_near > best and
// > 0, so the box's t would be t_near): a closest-hit query cannot take the box.
template <typename T>
SHADEVAL_INLINE bool slab_surely_not_nearer(T near, T far, T margin, T best) {
    return (near - margin > far + margin) | (far + margin <= T(0)) |
           ((near - margin > T(0)) & (near - margin > best));
}

// The lines through the origin tangent to a circle of radius r about (a, z), a across and z
// in depth (z^2 > r^2): x = t z for t = t0 <= t1, from (a - t z)^2 = r^2 (1 + t^2). A ball's
// extent, seen from a point, along one axis of an image plane (PrimaryCull's eye, a point
// light's grid faces).
inline void tangent_slopes(double a, double z, double r, double& t0, double& t1) {
    const double denom = z * z - r * r;
    const double root = r * std::sqrt(std::max(0.0, a * a + denom));
    t0 = (a * z - root) / denom;
    t1 = (a * z + root) / denom;
}

template <typename T>
T difference_of_products(T a, T b, T c, T d) {
    // a*b - c*d with one rounding of the error term (Kahan), as pbrt does.
    const T cd = c * d;
    const T err = std::fma(-c, d, cd);
    const T dop = std::fma(a, b, -cd);
    return dop + err;
}

// The per-ray part of the watertight triangle test: the axis permutation (kz the largest
// |dir| component) and the shear. A BVH computes it once per ray, not once per triangle; the
// values are those intersect_triangle would compute itself.
template <typename T>
struct TriangleRay {
    vec3t<T> origin;
    int kx, ky, kz;
    T sx, sy, sz;
    explicit TriangleRay(const Ray<T>& ray) : origin(ray.origin) {
        const vec3t<T> ad(std::abs(ray.dir.x), std::abs(ray.dir.y), std::abs(ray.dir.z));
        kz = ad.x > ad.y ? (ad.x > ad.z ? 0 : 2) : (ad.y > ad.z ? 1 : 2);
        kx = kz == 2 ? 0 : kz + 1;
        ky = kx == 2 ? 0 : kx + 1;
        const vec3t<T> d(ray.dir[kx], ray.dir[ky], ray.dir[kz]);
        sx = -d.x / d.z;
        sy = -d.y / d.z;
        sz = T(1) / d.z;
    }
};

// Watertight ray/triangle test (Woop, Benthin, Wald 2013, as in pbrt-v4): no ray slips
// between two triangles that share an edge. Accepts 0 < t < t_max. (b1, b2) are the
// barycentrics of p1 and p2, the spec's (u, v).
template <typename T>
SHADEVAL_INLINE bool intersect_triangle(const TriangleRay<T>& r, const vec3t<T>& p0,
                                        const vec3t<T>& p1, const vec3t<T>& p2, T t_max, T& t_hit,
                                        T& b1, T& b2) {
    vec3t<T> a = p0 - r.origin, b = p1 - r.origin, c = p2 - r.origin;
    a = vec3t<T>(a[r.kx], a[r.ky], a[r.kz]);
    b = vec3t<T>(b[r.kx], b[r.ky], b[r.kz]);
    c = vec3t<T>(c[r.kx], c[r.ky], c[r.kz]);
    const T sx = r.sx, sy = r.sy, sz = r.sz;
    a.x += sx * a.z;
    a.y += sy * a.z;
    b.x += sx * b.z;
    b.y += sy * b.z;
    c.x += sx * c.z;
    c.y += sy * c.z;
    T e0 = difference_of_products(b.x, c.y, b.y, c.x);
    T e1 = difference_of_products(c.x, a.y, c.y, a.x);
    T e2 = difference_of_products(a.x, b.y, a.y, b.x);
    if constexpr (sizeof(T) == sizeof(float)) {
        // An edge function that rounds to exactly 0 is re-evaluated in double (pbrt).
        if (e0 == T(0) || e1 == T(0) || e2 == T(0)) {
            e0 = T(double(b.x) * double(c.y) - double(b.y) * double(c.x));
            e1 = T(double(c.x) * double(a.y) - double(c.y) * double(a.x));
            e2 = T(double(a.x) * double(b.y) - double(a.y) * double(b.x));
        }
    }
    if ((e0 < 0 || e1 < 0 || e2 < 0) && (e0 > 0 || e1 > 0 || e2 > 0)) return false;
    const T det = e0 + e1 + e2;
    if (det == T(0)) return false;
    a.z *= sz;
    b.z *= sz;
    c.z *= sz;
    const T t_scaled = e0 * a.z + e1 * b.z + e2 * c.z;
    if (det < 0 && (t_scaled >= 0 || t_scaled <= t_max * det)) return false;
    if (det > 0 && (t_scaled <= 0 || t_scaled >= t_max * det)) return false;
    const T inv_det = T(1) / det;
    t_hit = t_scaled * inv_det;
    if (!(t_hit > T(0)) || !(t_hit < t_max)) return false;
    b1 = e1 * inv_det;
    b2 = e2 * inv_det;
    return true;
}

template <typename T>
bool intersect_triangle(const Ray<T>& ray, const vec3t<T>& p0, const vec3t<T>& p1,
                        const vec3t<T>& p2, T t_max, T& t_hit, T& b1, T& b2) {
    return intersect_triangle(TriangleRay<T>(ray), p0, p1, p2, t_max, t_hit, b1, b2);
}

}  // namespace shadeval
