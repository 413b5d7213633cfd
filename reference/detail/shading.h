// The spec's local illumination formulas ("The shading model"), one function per term, in
// either precision. Inputs are unit vectors; N faces the viewer (N.V >= 0).
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "scene/scene.h"

namespace shadeval {

template <typename T>
using vec3t = glm::vec<3, T, glm::defaultp>;

// Phong: cos(phi) = R.V with R = 2(N.L)N - L.
template <typename T>
T phong_cosine(const vec3t<T>& n, const vec3t<T>& l, const vec3t<T>& v, T n_dot_l) {
    const vec3t<T> r = (T(2) * n_dot_l) * n - l;
    return glm::dot(r, v);
}

// Blinn: H = (L + V)/|L + V|, and H = N when L + V = 0 (the spec's limit).
template <typename T>
vec3t<T> half_vector(const vec3t<T>& n, const vec3t<T>& l, const vec3t<T>& v) {
    const vec3t<T> s = l + v;
    const T len = glm::length(s);
    return len > T(0) ? s / len : n;
}

// S = max(0, cosine)^n; the caller guarantees N.L > 0, where n = 0 gives 1 (0^0 = 1 in pow).
template <typename T>
T specular_lobe(T cosine, T exponent) {
    return std::pow(std::max(T(0), cosine), exponent);
}

// x^n for an integer n >= 0 by repeated squaring, several times cheaper than std::pow.
// Each squaring doubles the relative error already in x, so the result carries about
// n/2 roundings: no worse than the n-fold amplification of the rounding error that the
// cosine itself brings to any x^n, but in float that is 3e-8 * n.
template <typename T>
T integer_power(T x, unsigned n) {
    T result = T(1);
    while (n) {
        if (n & 1u) result *= x;
        n >>= 1;
        if (n) x *= x;
    }
    return result;
}

// The exponent as an integer when it is one and small enough that integer_power stays
// within the precision's error budget (double: n <= 4096, 2.3e-13 relative; float:
// n <= 64, 2e-6 relative), else -1 (std::pow).
template <typename T>
int integer_exponent(double n) {
    const double limit = sizeof(T) == sizeof(float) ? 64.0 : 4096.0;
    return n >= 0.0 && n <= limit && n == double(int(n)) ? int(n) : -1;
}

// std::clamp(x, 0, 1) (NaN and -0 pass through likewise), as selects on values, so that
// loops over ray lanes calling the Fresnel functions vectorise.
template <typename T>
T clamp01(T x) {
    const T lo = x < T(0) ? T(0) : x;
    return T(1) < lo ? T(1) : lo;
}

// F0 = ((ior - 1)/(ior + 1))^2.
template <typename T>
T fresnel_f0(T ior) {
    const T r = (ior - T(1)) / (ior + T(1));
    return r * r;
}

// Schlick: W = F0 + (1 - F0)(1 - c)^5, c = clamp(N.L, 0, 1).
template <typename T>
T fresnel_schlick(T n_dot_l, T ior) {
    const T c = clamp01(n_dot_l);
    const T f0 = fresnel_f0(ior);
    const T m = T(1) - c;
    const T m2 = m * m;
    return f0 + (T(1) - f0) * (m2 * m2 * m);
}

// Exact unpolarised dielectric reflectance: the mean of the s and p reflectances.
// With k = ior^2 - 1 = g^2 - c^2, g - c is computed as k / (g + c): for ior near 1, g is
// near c and both ior^2 - 1 and g - c would cancel (shadeval stress measured 2.6e5 ulps of
// W in double, 150 in float, at ior = 1 + 1e-7 and 1 + 2.5e-4).
template <typename T>
T fresnel_exact(T n_dot_l, T ior) {
    const T c = clamp01(n_dot_l);
    const T k = (ior - T(1)) * (ior + T(1));
    const T g = std::sqrt(k + c * c);
    const T g_minus_c = k / (g + c);
    const T a = g_minus_c / (g + c);
    const T b = (c * (g + c) - T(1)) / (c * g_minus_c + T(1));
    return T(0.5) * a * a * (T(1) + b * b);
}

template <typename T>
T fresnel(FresnelModel model, T n_dot_l, T ior) {
    switch (model) {
        case FresnelModel::Schlick:
            return fresnel_schlick(n_dot_l, ior);
        case FresnelModel::Exact:
            return fresnel_exact(n_dot_l, ior);
        case FresnelModel::None:
            break;
    }
    return T(1);
}

// The angle between two vectors, stable for all angles: atan2(|a x b|, a.b).
template <typename T>
T angle_between(const vec3t<T>& a, const vec3t<T>& b) {
    return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

}  // namespace shadeval
