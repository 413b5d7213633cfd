// The stress engine at small scale: no NaN/Inf, no acne in double, the notes' claims, no
// slipped rays; deterministic for any thread count; deliberately broken formulas are
// caught; and `shadeval stress` end to end (exit codes, stress.json keys, index.html).
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reference/detail/shading.h"
#include "reference/stress/stress.h"
#include "reference/stress/stress_internal.h"

#include "tests/test_util.h"

namespace shadeval {
namespace {

using shadeval::test::read_text;

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr uint64_t kSeed = 12345;

const StressReport& small_run() {
    static const StressReport r = [] {
        StressOptions o;
        o.seed = kSeed;
        o.scale = 0.01;
        return run_stress(o);
    }();
    return r;
}

TEST(StressEngine, SmallScaleMeetsEveryBound) {
    const StressReport& r = small_run();
    const json& j = r.json;
    for (const auto& b : r.bounds)
        EXPECT_TRUE(b.pass) << b.name << " = " << b.value << " > " << b.limit << " (seed " << kSeed
                            << ")";
    EXPECT_GT(j["cases"].get<uint64_t>(), 20000u);
    EXPECT_EQ(j["nan"].get<uint64_t>(), 0u);
    EXPECT_EQ(j["inf"].get<uint64_t>(), 0u);
    EXPECT_EQ(j["acne"]["double"].get<double>(), 0.0);
    EXPECT_GT(j["acne"]["pairs"].get<uint64_t>(), 1000u);
    EXPECT_LE(j["claims"]["coplanar_half_angle_max_dev"].get<double>(), 1e-9);
    EXPECT_EQ(j["claims"]["noncoplanar_violations"].get<uint64_t>(), 0u);
    EXPECT_GT(j["watertight"]["rays"].get<uint64_t>(), 2000u);
    EXPECT_EQ(j["watertight"]["slipped"].get<uint64_t>(), 0u);
    EXPECT_EQ(j["leaking"]["double"]["leaks"]["bad"].get<uint64_t>(), 0u);
    EXPECT_GT(j["leaking"]["double"]["leaks"]["eligible"].get<uint64_t>(), 100u);
    // Every formula measured in both precisions, float's errors above double's.
    for (const char* f : {"phong_cosine", "blinn_cosine", "specular_lobe_pow", "integer_power",
                          "fresnel_f0", "fresnel_schlick", "fresnel_exact", "angle_between",
                          "shading_normal", "shade_term", "sphere_t"}) {
        ASSERT_TRUE(j["errors"]["float"].contains(f)) << f;
        EXPECT_GT(j["errors"]["double"][f]["cases"].get<uint64_t>(), 0u) << f;
    }
    EXPECT_GT(j["max_rel_error"]["float"].get<double>(),
              j["max_rel_error"]["double"].get<double>());
    EXPECT_LT(j["max_rel_error"]["double"].get<double>(), 1e-12);
}

// The shadow scenes at full size (one part, ~2 s per seed) for the seeds where float once
// broke its stated acne-free range: seed 5 (a sphere 1e4 from the origin, two pairs lit at
// N.L = 1.6e-5 and 3.9e-5) and 2^64 - 1 (a sphere at 1e7, N.L = 7.6e-5; a flat mesh at 1e2,
// four pixels 0.002 of a triangle from an edge, N.L = 9.7e-5). The sphere was the renderer
// (the own sphere's far root, see sphere_far_crossing_from); the mesh the bound (pairs whose
// shadow ray clears a convex edge by less than float resolves, see docs/stress.md).
TEST(StressScenes, FloatStatedRangeHoldsAtOnceFailingSeeds) {
    for (const uint64_t seed : {uint64_t(5), UINT64_MAX}) {
        StressOptions o;
        o.seed = seed;
        const stress::Part p = stress::scenes_part(o);
        for (const auto& b : p.bounds)
            EXPECT_TRUE(b.pass) << b.name << " = " << b.value << " > " << b.limit << " (seed "
                                << seed << ")";
        EXPECT_GT(p.json["acne_fraction"]["pairs"].get<uint64_t>(), 500000u) << seed;
    }
}

TEST(StressEngine, IdenticalForAnyThreadCount) {
    StressOptions one;
    one.seed = kSeed;
    one.scale = 0.01;
    one.threads = 1;
    json a = run_stress(one).json, b = small_run().json;
    a.erase("timing_seconds");
    b.erase("timing_seconds");
    EXPECT_EQ(a, b);
    StressOptions other = one;
    other.seed = kSeed + 1;
    json c = run_stress(other).json;
    c.erase("timing_seconds");
    EXPECT_NE(a["shading"], c["shading"]);  // the seed matters
}

TEST(StressClaims, BrokenHalfVectorIsCaught) {
    const HalfAngleClaims good = check_half_angle_claims(kSeed, 20000);
    EXPECT_GT(good.coplanar_cases + good.noncoplanar_cases, 19000u);  // a few leave N.V > 0
    EXPECT_LE(good.coplanar_half_angle_max_dev, 1e-9);
    EXPECT_EQ(good.noncoplanar_violations, 0u);
    // H tilted toward L: angle(N, H) is no longer phi/2 in the plane, and drops below it off
    // the plane for some configurations.
    const HalfAngleClaims bad = check_half_angle_claims(
        kSeed, 20000, [](const vec3t<double>&, const vec3t<double>& l, const vec3t<double>& v) {
            return glm::normalize(l + 0.8 * v);
        });
    EXPECT_GT(bad.coplanar_half_angle_max_dev, 1e-3);
    EXPECT_GT(bad.noncoplanar_violations, 0u);
}

// Moller-Trumbore with strict inequalities: each of two triangles sharing an edge may
// reject a ray through that edge, so rays slip through.
bool moller_trumbore(const Ray<float>& ray, const vec3t<float>& p0, const vec3t<float>& p1,
                     const vec3t<float>& p2, float t_max, float& t, float& u, float& v) {
    const vec3t<float> e1 = p1 - p0, e2 = p2 - p0, pv = glm::cross(ray.dir, e2);
    const float det = glm::dot(e1, pv);
    if (det == 0.0f) return false;
    const float inv = 1.0f / det;
    const vec3t<float> tv = ray.origin - p0, qv = glm::cross(tv, e1);
    u = glm::dot(tv, pv) * inv;
    v = glm::dot(ray.dir, qv) * inv;
    if (!(u > 0.0f) || !(v > 0.0f) || !(u + v < 1.0f)) return false;
    t = glm::dot(e2, qv) * inv;
    return t > 0.0f && t < t_max;
}

TEST(StressWatertight, EdgeRaysNeverSlipAndANonWatertightTestIsCaught) {
    const WatertightResult good = check_watertight<float>(kSeed, 20000, false);
    EXPECT_GT(good.rays, 19000u);  // rays that miss in exact arithmetic too are not counted
    EXPECT_EQ(good.slipped, 0u);
    const WatertightResult good_bvh = check_watertight<double>(kSeed, 5000, true);
    EXPECT_GT(good_bvh.rays, 1000u);  // targets with any face near edge-on are left out
    EXPECT_EQ(good_bvh.slipped, 0u);
    const WatertightResult bad = check_watertight<float>(kSeed, 20000, false, &moller_trumbore);
    EXPECT_GT(bad.slipped, 100u) << "seed " << kSeed;
}

TEST(StressErrorStat, UlpsAndRelativeErrorsOfKnownValues) {
    ErrorStat e;
    // 1 + 2^-52 against 1: one double ulp, relative 2^-52.
    EXPECT_TRUE(e.add(1.0L, 1.0L + 0x1.0p-52L, 0.0L, 0x1.0p-52L));
    EXPECT_DOUBLE_EQ(e.max_ulps, 1.0);
    EXPECT_DOUBLE_EQ(e.max_rel, 0x1.0p-52);
    // A smaller error is not the new worst; the floor caps the relative error of tiny refs.
    EXPECT_FALSE(e.add(1e-30L, 2e-30L, 1.0L, 0x1.0p-52L));
    EXPECT_DOUBLE_EQ(e.max_rel, 0x1.0p-52);
    EXPECT_EQ(e.cases, 2u);
}

// The textbook form, as shading.h had it before stress found the cancellation.
template <typename T>
T fresnel_exact_naive(T c, T ior) {
    const T g = std::sqrt(ior * ior - T(1) + c * c);
    const T a = (g - c) / (g + c);
    const T b = (c * (g + c) - T(1)) / (c * (g - c) + T(1));
    return T(0.5) * a * a * (T(1) + b * b);
}

TEST(StressFresnel, ExactIsStableNearIorOne) {
    // Against long double on the same inputs, in ulps of 1 (W weighs ks in [0, 1]).
    double worst = 0, worst_naive = 0;
    for (double ior : {1.0 + 1.3e-7, 1.0 + 1e-5, 1.00025, 1.5, 2.4})
        for (double c : {0.0, 1e-9, 1e-6, 1e-4, 0.01, 0.3, 0.9, 1.0}) {
            const long double ref = fresnel_exact<long double>(c, ior);
            worst = std::max(worst, double(std::abs(fresnel_exact(c, ior) - ref)) / 0x1.0p-52);
            worst_naive = std::max(worst_naive,
                                   double(std::abs(fresnel_exact_naive(c, ior) - ref)) / 0x1.0p-52);
            EXPECT_GE(fresnel_exact(c, ior), 0.0);
            EXPECT_LE(fresnel_exact(c, ior), 1.0 + 1e-15);
        }
    EXPECT_LE(worst, 16.0);
    EXPECT_GT(worst_naive, 1000.0);  // the old form: ~2.6e5 ulps at ior = 1 + 1.3e-7
    // Unchanged where nothing cancels: glass at normal incidence is 4 %.
    EXPECT_NEAR(fresnel_exact(1.0, 1.5), 0.04, 1e-15);
}

// --- the command -------------------------------------------------------------------------

fs::path temp_dir(const char* tag) {
    std::string tmpl =
        (fs::temp_directory_path() / (std::string("shadeval-stress-") + tag + "-XXXXXX")).string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    return tmpl;
}

// `shadeval ARGS`, its stdout and stderr together in `out`.
test::RunResult run_cli(const std::vector<std::string>& args) {
    return test::run_shadeval(args, {.merge_stderr = true});
}

TEST(StressCli, SmallRunExitsZeroAndWritesTheReport) {
    const fs::path dir = temp_dir("ok");
    const auto r =
        run_cli({"stress", "--scale", "0.01", "--renderers", "reference", "--out", dir.string()});
    EXPECT_EQ(r.exit_code, 0) << r.out;
    const json j = json::parse(read_text(dir / "stress.json"));
    for (const char* k : {"cases", "nan", "inf", "acne_fraction", "acne", "max_rel_error", "errors",
                          "claims", "watertight", "leaking", "categories", "external", "bounds"})
        EXPECT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j["max_rel_error"].contains("float") && j["max_rel_error"].contains("double"));
    EXPECT_TRUE(j["claims"].contains("coplanar_half_angle_max_dev"));
    EXPECT_TRUE(j["claims"].contains("noncoplanar_violations"));
    EXPECT_TRUE(j["claims"].contains("blinn_phong4n"));
    EXPECT_TRUE(j["watertight"].contains("rays") && j["watertight"].contains("slipped"));
    EXPECT_EQ(j["seed"].get<uint64_t>(), kStressDefaultSeed);
    EXPECT_TRUE(j["pass"].get<bool>());
    const std::string html = read_text(dir / "index.html");
    EXPECT_NE(html.find("PASS"), std::string::npos);
    EXPECT_NE(html.find("coplanar_half_angle_max_dev"), std::string::npos);
    fs::remove_all(dir);
}

TEST(StressCli, MissingRendererIsAnErrorEntryAndExitThree) {
    const fs::path dir = temp_dir("missing");
    const auto r = run_cli({"stress", "--scale", "0.01", "--renderers", "reference,povray",
                            "--povray", "/nonexistent/povray", "--out", dir.string()});
    EXPECT_EQ(r.exit_code, 3) << r.out;
    const json j = json::parse(read_text(dir / "stress.json"));
    ASSERT_TRUE(j["external"].contains("povray"));
    EXPECT_TRUE(j["external"]["povray"].contains("error")) << j["external"].dump();
    fs::remove_all(dir);
}

TEST(StressCli, UsageErrorsExitTwoAndWriteNothing) {
    const fs::path dir = temp_dir("usage");
    const auto r =
        run_cli({"stress", "--renderers", "reference,nope", "--out", (dir / "o").string()});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.out.find("unknown renderer 'nope'"), std::string::npos);
    EXPECT_FALSE(fs::exists(dir / "o" / "stress.json"));
    EXPECT_EQ(run_cli({"stress", "--scale", "0", "--out", (dir / "o").string()}).exit_code, 2);
    EXPECT_EQ(run_cli({"stress"}).exit_code, 2);  // --out is required
    fs::remove_all(dir);
}

}  // namespace
}  // namespace shadeval
