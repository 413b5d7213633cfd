// `shadeval stress`: seeded adversarial and random cases against the shading formulas
// (shading.h), the intersections (geometry.h, bvh.h) and the renderer (render.h), in float
// and double, measured against long double (x87, 64-bit significand) and against exact
// geometric truth. Deterministic: every chunk of cases draws from its own generator seeded
// by (seed, category, chunk index), and chunks are merged in index order, so the result is
// identical for any thread count. docs/stress.md states how cases are made and the bounds.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reference/detail/geometry.h"
#include "scene/scene.h"

namespace shadeval {

inline constexpr uint64_t kStressDefaultSeed = 20261214;

struct StressOptions {
    uint64_t seed = kStressDefaultSeed;
    double scale = 1.0;  // multiplies every case count (tests use 0.01)
    int threads = 0;     // 0: all hardware threads
};

// The error of one formula in one precision against the long double evaluation of the
// same (already rounded) inputs, so that it measures the formula, not the input rounding.
// rel = |got - ref| / max(|ref|, floor), ulps = |got - ref| / ulp_T(max(|ref|, floor));
// the floor is the formula's natural scale (1 for cosines of unit vectors, whose error is
// relative to the operands, not to the result; 2^-100 for lobe values).
struct ErrorStat {
    uint64_t cases = 0;
    double max_abs = 0.0, max_rel = 0.0, max_ulps = 0.0;
    std::vector<double> worst;  // the inputs of the worst case (by ulps), for reproduction

    // Returns true when this case is the new worst (then the caller records `worst`).
    bool add(long double ref, long double got, long double floor, long double ulp);
    void merge(const ErrorStat& o);
};

// Counts of non-finite values over everything the engine computed in float and double.
struct FiniteCount {
    uint64_t nan = 0, inf = 0;
    void check(double x) {
        if (std::isnan(x)) ++nan;
        if (std::isinf(x)) ++inf;
    }
    void merge(const FiniteCount& o) {
        nan += o.nan;
        inf += o.inf;
    }
};

// The notes' claims about the half vector, for N.L > 0 and N.V > 0.
struct HalfAngleClaims {
    uint64_t coplanar_cases = 0, noncoplanar_cases = 0;
    double coplanar_half_angle_max_dev = 0.0;  // max |angle(N,H) - phi/2| when coplanar
    uint64_t noncoplanar_violations = 0;       // angle(N,H) < phi/2 - 1e-12 otherwise
    double noncoplanar_min_margin = 1e300;     // min (angle(N,H) - phi/2) seen
    std::vector<double> worst;                 // n, l, v of the worst case
    void merge(const HalfAngleClaims& o);
};

using HalfVectorFn = std::function<vec3t<double>(const vec3t<double>& n, const vec3t<double>& l,
                                                 const vec3t<double>& v)>;

// `count` seeded cases, half coplanar (random, grazing, near the mirror direction), half not
// (random, nearly coplanar, grazing, L near V). `half` defaults to shading.h's half_vector;
// tests pass a broken one to see it caught.
HalfAngleClaims check_half_angle_claims(uint64_t seed, uint64_t count,
                                        const HalfVectorFn& half = nullptr);

// Watertightness: rays aimed exactly at shared edges and vertices of closed meshes (and at
// the long diagonal of sliver quads) that hit no triangle, or only one behind the target.
struct WatertightResult {
    uint64_t rays = 0, slipped = 0;
    uint64_t slipped_in_bvh = 0;  // slipped through the BVH although a triangle test hits
    uint64_t not_front = 0;       // excluded: the rounded ray misses exactly as well
    std::vector<double> worst;    // the first slipped ray
    void merge(const WatertightResult& o);
};

// A triangle test with shading.h's signature, so tests can plug in a non-watertight one.
template <typename T>
using TriangleFn = bool (*)(const Ray<T>&, const vec3t<T>&, const vec3t<T>&, const vec3t<T>&, T, T&,
                            T&, T&);

// Through the Bvh when `through_bvh` (closed meshes), else triangle by triangle with `fn`.
template <typename T>
WatertightResult check_watertight(uint64_t seed, uint64_t rays, bool through_bvh,
                                  TriangleFn<T> fn = &intersect_triangle<T>);

// The whole run. `json` is DIR/stress.json; `bounds` every stated bound with its value.
struct StressBound {
    std::string name;  // e.g. "acne_fraction.double"
    double value = 0.0, limit = 0.0;
    bool pass = true;
    std::string what;  // one line: what is bounded and why
};

struct StressReport {
    nlohmann::json json;
    std::vector<StressBound> bounds;
    bool all_pass() const;
};

StressReport run_stress(const StressOptions& options);

// The subset of adversarial scenes that POV-Ray and Blender render too (built in code).
std::vector<Scene> stress_external_scenes();

// DIR/index.html for a stress.json (including its "external" part).
std::string stress_html(const nlohmann::json& report);

}  // namespace shadeval
