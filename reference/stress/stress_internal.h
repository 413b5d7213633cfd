// Shared by the stress engine's parts (stress_*.cpp): deterministic chunked parallel runs,
// seeded generators, ULP sizes. Not part of the library's interface.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <tbb/parallel_for.h>
#include <glm/mat3x3.hpp>
#include <nlohmann/json.hpp>

#include "reference/stress/stress.h"

namespace shadeval::stress {

using ld = long double;
using lvec = vec3t<long double>;
using dvec = vec3t<double>;

// splitmix64: decorrelates neighbouring (seed, stream, chunk) triples.
inline uint64_t mix(uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}
inline uint64_t chunk_seed(uint64_t seed, uint64_t stream, uint64_t chunk) {
    return mix(mix(mix(seed) ^ stream) ^ chunk);
}

// Case counts scale with --scale but never drop below a minimum that still covers every
// adversarial kind.
inline uint64_t scaled(double scale, uint64_t full, uint64_t minimum = 64) {
    return std::max<uint64_t>(minimum, uint64_t(std::llround(double(full) * scale)));
}

// Runs body(rng, begin, end, acc) over fixed chunks of `cases`, in parallel, and merges the
// per-chunk accumulators in chunk order: the same result for any number of threads.
template <typename Acc, typename Body>
Acc run_chunks(uint64_t seed, uint64_t stream, uint64_t cases, uint64_t chunk, Body body) {
    const uint64_t n = (cases + chunk - 1) / chunk;
    std::vector<Acc> parts(n);
    tbb::parallel_for(uint64_t(0), n, [&](uint64_t c) {
        std::mt19937_64 rng(chunk_seed(seed, stream, c));
        body(rng, c * chunk, std::min(cases, (c + 1) * chunk), parts[c]);
    });
    Acc total;
    for (const auto& p : parts) total.merge(p);
    return total;
}

inline double uniform(std::mt19937_64& rng, double a, double b) {
    // Not std::uniform_real_distribution: its algorithm is the library's choice, and the
    // cases must be the same wherever shadeval is built.
    return a + (b - a) * (double(rng() >> 11) * 0x1.0p-53);
}
inline double log_uniform(std::mt19937_64& rng, double lo_exp10, double hi_exp10) {
    return std::pow(10.0, uniform(rng, lo_exp10, hi_exp10));
}
inline dvec random_unit(std::mt19937_64& rng) {
    for (;;) {
        const dvec p(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1));
        const double l2 = glm::dot(p, p);
        if (l2 > 1e-4 && l2 <= 1.0) return p / std::sqrt(l2);
    }
}
// A unit vector perpendicular to n.
inline dvec any_perpendicular(const dvec& n, std::mt19937_64& rng) {
    for (;;) {
        const dvec c = glm::cross(n, random_unit(rng));
        const double l = glm::length(c);
        if (l > 1e-3) return c / l;
    }
}

// The spacing of T's numbers at |x| (the denormal spacing below the normal range).
template <typename T>
ld ulp_of(ld x) {
    x = std::abs(x);
    if (x < ld(std::numeric_limits<T>::min())) return ld(std::numeric_limits<T>::denorm_min());
    return std::ldexp(ld(1), std::ilogb(x) - (std::numeric_limits<T>::digits - 1));
}

inline lvec to_l(const dvec& v) {
    return lvec(ld(v.x), ld(v.y), ld(v.z));
}
template <typename T>
lvec to_l(const vec3t<T>& v) {
    return lvec(ld(v.x), ld(v.y), ld(v.z));
}
inline nlohmann::json to_json(const ErrorStat& e) {
    return {{"cases", e.cases},
            {"max_abs", e.max_abs},
            {"max_rel", e.max_rel},
            {"max_ulps", e.max_ulps},
            {"worst_inputs", e.worst}};
}

// A closed icosphere of radius 1 (subdivided twice: 162 vertices, 320 triangles), faces
// counter-clockwise seen from outside.
struct Icosphere {
    std::vector<dvec> v;
    std::vector<std::array<uint32_t, 3>> f;
};
const Icosphere& unit_icosphere();
// A random rotation (columns: an orthonormal right-handed frame).
glm::dmat3 random_rotation(std::mt19937_64& rng);

// Parts of run_stress, each filling its section of the report.
struct Part {
    nlohmann::json json;
    std::vector<StressBound> bounds;
    uint64_t cases = 0;
    FiniteCount finite;
};
Part formulas_part(const StressOptions& o);
Part claims_part(const StressOptions& o);
Part geometry_part(const StressOptions& o);
Part scenes_part(const StressOptions& o);

}  // namespace shadeval::stress
