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
#include <utility>

#include "reference/shading.h"

namespace shadeval {

template <typename T>
struct Ray {
    vec3t<T> origin;
    vec3t<T> dir;  // unit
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

// Of two crossings, the one that is not "at P" (the one farther from t = 0).
template <typename T>
T far_root_from_zero(T a, T b) {
    return std::abs(a) <= std::abs(b) ? b : a;
}

template <typename T>
T difference_of_products(T a, T b, T c, T d) {
    // a*b - c*d with one rounding of the error term (Kahan), as pbrt does.
    const T cd = c * d;
    const T err = std::fma(-c, d, cd);
    const T dop = std::fma(a, b, -cd);
    return dop + err;
}

// Watertight ray/triangle test (Woop, Benthin, Wald 2013, as in pbrt-v4): no ray slips
// between two triangles that share an edge. Accepts 0 < t < t_max. (b1, b2) are the
// barycentrics of p1 and p2, the spec's (u, v).
template <typename T>
bool intersect_triangle(const Ray<T>& ray, const vec3t<T>& p0, const vec3t<T>& p1,
                        const vec3t<T>& p2, T t_max, T& t_hit, T& b1, T& b2) {
    vec3t<T> a = p0 - ray.origin, b = p1 - ray.origin, c = p2 - ray.origin;
    const vec3t<T> ad(std::abs(ray.dir.x), std::abs(ray.dir.y), std::abs(ray.dir.z));
    const int kz = ad.x > ad.y ? (ad.x > ad.z ? 0 : 2) : (ad.y > ad.z ? 1 : 2);
    const int kx = kz == 2 ? 0 : kz + 1;
    const int ky = kx == 2 ? 0 : kx + 1;
    const vec3t<T> d(ray.dir[kx], ray.dir[ky], ray.dir[kz]);
    a = vec3t<T>(a[kx], a[ky], a[kz]);
    b = vec3t<T>(b[kx], b[ky], b[kz]);
    c = vec3t<T>(c[kx], c[ky], c[kz]);
    const T sx = -d.x / d.z, sy = -d.y / d.z, sz = T(1) / d.z;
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

}  // namespace shadeval
