// The lecture notes' claims (documented in docs/stress.md), for N.L > 0 and N.V > 0 with
// angles from atan2(|a x b|, a.b): angle(N, H) = phi/2 when N, L, V are coplanar, and
// >= phi/2 otherwise (phi = angle(R, V)); and the rule of thumb that Blinn with exponent 4n
// looks like Phong with n.
#include <cmath>

#include "reference/detail/shading.h"
#include "reference/stress/stress_internal.h"

namespace shadeval {

void HalfAngleClaims::merge(const HalfAngleClaims& o) {
    coplanar_cases += o.coplanar_cases;
    noncoplanar_cases += o.noncoplanar_cases;
    if (o.coplanar_half_angle_max_dev > coplanar_half_angle_max_dev ||
        o.noncoplanar_min_margin < noncoplanar_min_margin)
        if (!o.worst.empty()) worst = o.worst;
    coplanar_half_angle_max_dev =
        std::max(coplanar_half_angle_max_dev, o.coplanar_half_angle_max_dev);
    noncoplanar_violations += o.noncoplanar_violations;
    noncoplanar_min_margin = std::min(noncoplanar_min_margin, o.noncoplanar_min_margin);
}

namespace stress {
namespace {

constexpr double kViolationSlack = 1e-12;  // the issue's: below phi/2 - 1e-12 is a violation

void claims_chunk(std::mt19937_64& rng, uint64_t begin, uint64_t end, const HalfVectorFn& half,
                  HalfAngleClaims& c) {
    for (uint64_t i = begin; i < end; ++i) {
        const dvec n = random_unit(rng);
        const dvec t = any_perpendicular(n, rng), s = glm::cross(n, t);
        const bool coplanar = i % 2 == 0;
        const int kind = int((i / 2) % 4);
        // Directions at polar angle a from N (a in (0, pi/2) keeps N.L > 0), azimuth b.
        auto dir = [&](double a, double b) {
            return glm::normalize(std::cos(a) * n +
                                  std::sin(a) * (std::cos(b) * t + std::sin(b) * s));
        };
        const double graze = M_PI / 2 - log_uniform(rng, -9, -1);
        double al = uniform(rng, 0.0, M_PI / 2), av = uniform(rng, 0.0, M_PI / 2);
        double bl = 0, bv = M_PI;   // coplanar: L and V in the plane spanned by N and t
        if (kind == 1) al = graze;  // grazing light
        if (kind == 2) {            // V near the mirror direction
            av = al + (rng() & 1 ? 1 : -1) * log_uniform(rng, -9, -1);
            if (av < 0) av = -av, bv = 0;
        }
        if (kind == 3) av = graze;  // grazing view
        if (!coplanar) {
            bl = uniform(rng, 0, 2 * M_PI);
            // Random, nearly coplanar (out of plane by 1e-9..1e-1 rad), grazing, L near V.
            bv = kind == 1   ? bl + M_PI + (rng() & 1 ? 1 : -1) * log_uniform(rng, -9, -1)
                 : kind == 2 ? bl + log_uniform(rng, -6, -1)
                             : uniform(rng, 0, 2 * M_PI);
            if (kind == 2) av = al + uniform(rng, -0.01, 0.01);
        }
        const dvec l = dir(al, bl), v = dir(av, bv);
        const double ndl = glm::dot(n, l), ndv = glm::dot(n, v);
        if (!(ndl > 0.0 && ndv > 0.0)) continue;
        const dvec r = 2.0 * ndl * n - l;
        const dvec h = half ? half(n, l, v) : half_vector(n, l, v);
        const double phi = angle_between(r, v), alpha = angle_between(n, h);
        if (coplanar) {
            ++c.coplanar_cases;
            const double dev = std::abs(alpha - phi / 2);
            if (dev > c.coplanar_half_angle_max_dev) {
                c.coplanar_half_angle_max_dev = dev;
                c.worst = {n.x, n.y, n.z, l.x, l.y, l.z, v.x, v.y, v.z};
            }
        } else {
            ++c.noncoplanar_cases;
            const double margin = alpha - phi / 2;
            if (margin < -kViolationSlack) ++c.noncoplanar_violations;
            if (margin < c.noncoplanar_min_margin) {
                c.noncoplanar_min_margin = margin;
                c.worst = {n.x, n.y, n.z, l.x, l.y, l.z, v.x, v.y, v.z};
            }
        }
    }
}

// Blinn with 4n against Phong with n where the claim makes alpha = phi/2 exactly (coplanar):
// cos(phi/2)^(4n) - max(0, cos phi)^n over phi in [0, pi). For large n both are about
// exp(-n phi^2 / 2) and the difference is exp(-x) x^2 / (4n) at x = n phi^2 / 2, largest
// (e^-2 / n = 0.135 / n) at x = 2; at n = 1 it is (1 - cos phi)^2 / 4, 0.25 at 90 degrees.
nlohmann::json blinn_phong_4n(double& worst_n_times_diff) {
    nlohmann::json rows = nlohmann::json::array();
    worst_n_times_diff = 0;
    for (double n : {1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1e3, 1e4, 1e5, 1e6}) {
        double max_diff = 0, at = 0;
        // Fine where the lobes live (phi ~ 1/sqrt(n)), then out to pi.
        const int steps = 20000;
        for (int i = 0; i <= steps; ++i) {
            const double phi = i < steps / 2 ? (double(i) / (steps / 2)) * 8.0 / std::sqrt(n)
                                             : M_PI * double(i - steps / 2) / (steps / 2);
            if (phi >= M_PI) continue;
            const double blinn = std::pow(std::cos(phi / 2), 4 * n);
            const double phong = std::pow(std::max(0.0, std::cos(phi)), n);
            const double d = std::abs(blinn - phong);
            if (d > max_diff) max_diff = d, at = phi;
        }
        worst_n_times_diff = std::max(worst_n_times_diff, n * max_diff);
        rows.push_back({{"n", n},
                        {"max_abs_diff", max_diff},
                        {"at_phi_rad", at},
                        {"n_times_max_diff", n * max_diff}});
    }
    return rows;
}

// The same rule off the plane, where alpha > phi/2 makes Blinn narrower: the largest
// difference on random configurations with N.L, N.V > 0.
double blinn_phong_4n_noncoplanar(uint64_t seed, uint64_t count, double n) {
    std::mt19937_64 rng(chunk_seed(seed, 22, uint64_t(n)));
    double max_diff = 0;
    for (uint64_t i = 0; i < count; ++i) {
        const dvec nn = random_unit(rng);
        dvec l = random_unit(rng), v = random_unit(rng);
        if (glm::dot(nn, l) < 0) l = -l;
        if (glm::dot(nn, v) < 0) v = -v;
        const double ndl = glm::dot(nn, l);
        const double blinn = std::pow(std::max(0.0, glm::dot(nn, half_vector(nn, l, v))), 4 * n);
        const double phong = std::pow(std::max(0.0, phong_cosine(nn, l, v, ndl)), n);
        max_diff = std::max(max_diff, std::abs(blinn - phong));
    }
    return max_diff;
}

}  // namespace
}  // namespace stress

HalfAngleClaims check_half_angle_claims(uint64_t seed, uint64_t count, const HalfVectorFn& half) {
    return stress::run_chunks<HalfAngleClaims>(
        seed, 2, count, 4096,
        [&](std::mt19937_64& rng, uint64_t b, uint64_t e, HalfAngleClaims& c) {
            stress::claims_chunk(rng, b, e, half, c);
        });
}

namespace stress {

Part claims_part(const StressOptions& o) {
    Part p;
    const uint64_t count = scaled(o.scale, 400'000, 256);
    const HalfAngleClaims c = check_half_angle_claims(o.seed, count);
    double n_times_diff = 0;
    const nlohmann::json rule = blinn_phong_4n(n_times_diff);
    nlohmann::json off_plane = nlohmann::json::array();
    const uint64_t random_count = scaled(o.scale, 20'000, 200);
    for (double n : {1.0, 10.0, 100.0, 1000.0})
        off_plane.push_back(
            {{"n", n}, {"max_abs_diff", blinn_phong_4n_noncoplanar(o.seed, random_count, n)}});
    p.cases = c.coplanar_cases + c.noncoplanar_cases + 4 * random_count;
    p.json = {{"coplanar_half_angle_max_dev", c.coplanar_half_angle_max_dev},
              {"noncoplanar_violations", c.noncoplanar_violations},
              {"coplanar_cases", c.coplanar_cases},
              {"noncoplanar_cases", c.noncoplanar_cases},
              {"noncoplanar_min_margin_rad", c.noncoplanar_min_margin},
              {"worst_inputs", c.worst},
              {"blinn_phong4n",
               {{"coplanar", rule},
                {"max_n_times_abs_diff", n_times_diff},
                {"noncoplanar_random", off_plane},
                {"note",
                 "coplanar: alpha = phi/2 exactly, so Blinn(4n) - Phong(n) is the rule's own "
                 "error, <= 0.25/n; off the plane Blinn is narrower (alpha > phi/2)"}}}};
    p.bounds.push_back({"claims.coplanar_half_angle_max_dev", c.coplanar_half_angle_max_dev, 1e-9,
                        c.coplanar_half_angle_max_dev <= 1e-9,
                        "|angle(N,H) - phi/2| for coplanar N, L, V (rad)"});
    p.bounds.push_back({"claims.noncoplanar_violations", double(c.noncoplanar_violations), 0,
                        c.noncoplanar_violations == 0,
                        "cases with angle(N,H) < phi/2 - 1e-12 off the plane"});
    p.bounds.push_back({"claims.blinn_phong4n.max_n_times_abs_diff", n_times_diff, 0.25 + 1e-12,
                        n_times_diff <= 0.25 + 1e-12,
                        "n * max |cos(phi/2)^(4n) - cos(phi)^n| (coplanar)"});
    return p;
}

}  // namespace stress
}  // namespace shadeval
