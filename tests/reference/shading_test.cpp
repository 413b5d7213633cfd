// The shading formulas, term by term, against hand-computed values, and the lecture notes'
// claims about the half vector on random configurations.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "reference/detail/shading.h"

namespace shadeval {
namespace {

using dv = vec3t<double>;

TEST(Fresnel, GlassAtNormalIncidenceIsFourPercent) {
    // F0 = ((1.5 - 1)/(1.5 + 1))^2 = (0.5/2.5)^2 = 0.04.
    EXPECT_DOUBLE_EQ(fresnel_f0(1.5), 0.04);
    EXPECT_NEAR(fresnel_schlick(1.0, 1.5), 0.04, 1e-15);
    // Exact at c = 1: g = sqrt(ior^2) = 1.5, a = 0.5/2.5, b = (2.5 - 1)/(0.5 + 1) = 1,
    // W = 0.5 * 0.04 * 2 = 0.04.
    EXPECT_NEAR(fresnel_exact(1.0, 1.5), 0.04, 1e-15);
}

TEST(Fresnel, GrazingIncidenceReflectsEverything) {
    // W(90 deg) = 1: c = 0. Schlick: F0 + (1 - F0) = 1. Exact: a = 1, b = -1, W = 1.
    for (double ior : {1.01, 1.33, 1.5, 2.4, 10.0}) {
        EXPECT_NEAR(fresnel_schlick(0.0, ior), 1.0, 1e-15) << ior;
        EXPECT_NEAR(fresnel_exact(0.0, ior), 1.0, 1e-15) << ior;
    }
    // c is clamped to [0, 1], so a negative N.L is grazing too.
    EXPECT_NEAR(fresnel_exact(-0.3, 1.5), 1.0, 1e-15);
}

TEST(Fresnel, ExactMatchesMeanOfSAndPReflectances) {
    // Independent form: Snell's law, Rs = ((c - n ct)/(c + n ct))^2, Rp = ((ct - n c)/(ct + n
    // c))^2.
    for (double ior : {1.2, 1.5, 2.0}) {
        for (double deg = 0.0; deg < 90.0; deg += 7.5) {
            const double c = std::cos(deg * M_PI / 180.0);
            const double s = std::sqrt(1.0 - c * c) / ior;
            const double ct = std::sqrt(1.0 - s * s);
            const double rs = std::pow((c - ior * ct) / (c + ior * ct), 2);
            const double rp = std::pow((ct - ior * c) / (ct + ior * c), 2);
            EXPECT_NEAR(fresnel_exact(c, ior), 0.5 * (rs + rp), 1e-14) << ior << " " << deg;
        }
    }
    // Schlick at 60 degrees, ior 1.5: 0.04 + 0.96 * 0.5^5 = 0.07.
    EXPECT_NEAR(fresnel_schlick(0.5, 1.5), 0.07, 1e-15);
}

TEST(Fresnel, NoneIsOne) {
    EXPECT_EQ(fresnel(FresnelModel::None, 0.3, 1.5), 1.0);
}

TEST(Specular, PhongReflectionVector) {
    // N = z, L at 45 degrees in the xz plane: R mirrors it, R = (-1, 0, 1)/sqrt2.
    const dv n(0, 0, 1), l = glm::normalize(dv(1, 0, 1));
    const double ndl = glm::dot(n, l);
    EXPECT_NEAR(phong_cosine(n, l, glm::normalize(dv(-1, 0, 1)), ndl), 1.0, 1e-15);
    EXPECT_NEAR(phong_cosine(n, l, n, ndl), std::sqrt(0.5), 1e-15);  // cos 45
    // Lobe: (cos 45)^40 = 0.5^20.
    EXPECT_NEAR(specular_lobe(phong_cosine(n, l, n, ndl), 40.0), std::pow(0.5, 20), 1e-18);
}

TEST(Specular, BlinnHalfVector) {
    const dv n(0, 0, 1), l = glm::normalize(dv(1, 0, 1)), v(0, 0, 1);
    const dv h = half_vector(n, l, v);
    // H bisects L and V: 22.5 degrees from N.
    EXPECT_NEAR(glm::dot(n, h), std::cos(M_PI / 8), 1e-15);
    // The degenerate case L + V = 0 gives H = N.
    EXPECT_EQ(half_vector(n, dv(1, 0, 0), dv(-1, 0, 0)), n);
}

TEST(Specular, ExponentZeroAndNegativeCosine) {
    EXPECT_EQ(specular_lobe(0.3, 0.0), 1.0);
    EXPECT_EQ(specular_lobe(-0.3, 0.0), 1.0);  // spec: n = 0 gives S = 1 where N.L > 0
    EXPECT_EQ(specular_lobe(-0.3, 2.0), 0.0);
    EXPECT_EQ(specular_lobe(0.999, 1e6), std::pow(0.999, 1e6));  // underflows to ~0, no NaN
    EXPECT_FALSE(std::isnan(specular_lobe(0.0, 1e6)));
}

// The notes: alpha = phi/2 when N, L, V are coplanar, alpha > phi/2 otherwise, where
// alpha = angle(N, H) and phi = angle(R, V). Angles from atan2(|a x b|, a.b).
struct NotesClaims {
    double coplanar_max_dev = 0.0;
    long noncoplanar_violations = 0;
    long cases = 0;
};

NotesClaims notes_half_angle_claims(uint64_t seed, int count) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g;
    auto random_unit = [&] { return glm::normalize(dv(g(rng), g(rng), g(rng))); };
    NotesClaims c;
    while (c.cases < count) {
        const dv n = random_unit();
        dv l = random_unit(), v = random_unit();
        const bool coplanar = (c.cases % 2) == 0;
        if (coplanar) {
            // Put L and V in a plane containing N.
            const dv t = glm::normalize(glm::cross(n, random_unit()));
            const double al = std::uniform_real_distribution<double>(-1.5, 1.5)(rng);
            const double av = std::uniform_real_distribution<double>(-1.5, 1.5)(rng);
            l = std::cos(al) * n + std::sin(al) * t;
            v = std::cos(av) * n + std::sin(av) * t;
        }
        const double ndl = glm::dot(n, l), ndv = glm::dot(n, v);
        if (!(ndl > 0.0 && ndv > 0.0)) continue;
        const dv r = 2.0 * ndl * n - l;
        const dv h = half_vector(n, l, v);
        const double phi = angle_between(r, v), alpha = angle_between(n, h);
        if (coplanar) {
            c.coplanar_max_dev = std::max(c.coplanar_max_dev, std::abs(alpha - phi / 2));
        } else if (alpha < phi / 2 - 1e-12) {
            ++c.noncoplanar_violations;
        }
        ++c.cases;
    }
    return c;
}

TEST(NotesClaims, HalfAngleIsHalfThePhongAngle) {
    const uint64_t seed = 20261214;
    const NotesClaims c = notes_half_angle_claims(seed, 200000);
    EXPECT_EQ(c.cases, 200000);
    EXPECT_LE(c.coplanar_max_dev, 1e-9) << "seed " << seed;
    EXPECT_EQ(c.noncoplanar_violations, 0) << "seed " << seed;
}

TEST(AngleBetween, StableAtSmallAndLargeAngles) {
    EXPECT_NEAR(angle_between(dv(1, 0, 0), dv(std::cos(1e-9), std::sin(1e-9), 0)), 1e-9, 1e-20);
    EXPECT_NEAR(angle_between(dv(1, 0, 0), dv(-1, 1e-9, 0)), M_PI - 1e-9, 1e-15);
}

}  // namespace
}  // namespace shadeval

namespace shadeval {
namespace {

TEST(Specular, IntegerPowerMatchesPow) {
    // Relative error bound: about n/2 roundings (see integer_power), at most n * eps.
    for (unsigned n : {0u, 1u, 2u, 7u, 40u, 64u, 120u, 1000u, 4096u})
        for (double x : {0.0, 0.1, 0.5, 0.9, 0.999, 0.99999, 1.0}) {
            const double want = std::pow(x, double(n));
            EXPECT_LE(std::abs(integer_power(x, n) - want), (n + 1) * 1.2e-16 * want)
                << x << "^" << n;
            if (n > 64) continue;  // float uses it up to n = 64
            const float wantf = std::pow(float(x), float(n));
            EXPECT_LE(std::abs(integer_power(float(x), n) - wantf), float(n + 1) * 6e-8f * wantf)
                << x << "^" << n;
        }
    EXPECT_EQ(integer_power(0.0, 0u), 1.0);  // 0^0 = 1: the spec's S = 1 for n = 0
    EXPECT_EQ(integer_exponent<double>(40.0), 40);
    EXPECT_EQ(integer_exponent<double>(4096.0), 4096);
    EXPECT_EQ(integer_exponent<double>(40.5), -1);
    EXPECT_EQ(integer_exponent<double>(1e6), -1);
    EXPECT_EQ(integer_exponent<float>(64.0), 64);
    EXPECT_EQ(integer_exponent<float>(65.0), -1);
}

}  // namespace
}  // namespace shadeval
