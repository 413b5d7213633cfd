// The slab estimate (detail/geometry.h: box_slab_estimate, slab_surely_not_nearer) may rule a
// box out of a closest-hit query only where box_span_lane's exact crossings would not take
// it. The hard rays are those through a box's edges and corners (entry = exit) and those
// starting on a face (a crossing at t = 0), where the estimate's rounding decides.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <glm/geometric.hpp>

#include "reference/detail/geometry.h"
#include "reference/detail/intersect.h"
#include "tests/seeded_uniform.h"

namespace shadeval {
namespace {

struct SlabCounts {
    int taken = 0;       // rays the exact test takes (a hit nearer than best, or tied)
    int ruled_out = 0;   // rays the estimate rules out
    int unmargined = 0;  // taken rays that the estimate without its margin would rule out
};

template <typename T>
SlabCounts check_random_boxes(uint64_t seed) {
    using V = vec3t<T>;
    test::SeededUniform u(seed);
    SlabCounts c;
    constexpr T inf = std::numeric_limits<T>::infinity();
    for (int trial = 0; trial < 200000; ++trial) {
        const double scale = std::pow(10.0, u(-2, 4)), offset = trial % 3 ? 0.0 : u(-1e4, 1e4);
        V lo(T(offset + u(-1, 1) * scale), T(u(-1, 1) * scale), T(offset + u(-1, 1) * scale));
        V size(T(u(0, 1) * scale), T(u(0, 1) * scale), T(u(0, 1) * scale));
        if (trial % 7 == 0) size[trial % 3] = T(0);  // a flat box
        const V hi = lo + size;
        // A target on an edge or a corner of the box (entry = exit), on a face, or near it.
        V target;
        for (int a = 0; a < 3; ++a) target[a] = u(0, 1) < 0.5 ? lo[a] : hi[a];
        const int free_axis = u.index(4);  // 3: a corner
        if (free_axis < 3) target[free_axis] = T(lo[free_axis] + u(0, 1) * size[free_axis]);
        if (trial % 5 == 1) target += V(T(u(-1e-6, 1e-6) * scale));
        V origin(T(offset + u(-3, 3) * scale), T(u(-3, 3) * scale), T(offset + u(-3, 3) * scale));
        if (trial % 11 == 0) origin = target;  // on the box: a crossing at t = 0
        if (trial % 11 == 0) target = origin + V(T(u(-1, 1)), T(u(-1, 1)), T(u(-1, 1)));
        const V d = glm::normalize(target - origin);
        if (!(std::isfinite(d.x) && std::isfinite(d.y) && std::isfinite(d.z))) continue;
        T tn, tf;
        LaneInt<T> an, af;
        const bool span =
            box_span_lane(origin.x, origin.y, origin.z, d.x, d.y, d.z, lo, hi, tn, tf, an, af);
        const T t = tn > T(0) ? tn : tf;
        const bool hit = span && t > T(0) && t < inf;
        // The best t so far: none, exactly the box's, just either side of it, or anywhere.
        T best = inf;
        switch (trial % 4) {
            case 1:
                best = t;
                break;
            case 2:
                best = std::nextafter(t, trial % 8 < 4 ? T(0) : inf);
                break;
            case 3:
                best = T(u(0, 4) * scale);
                break;
        }
        const bool taken = hit && t <= best;  // t == best: the tie rule may take it
        T near, far, margin;
        box_slab_estimate(origin.x, origin.y, origin.z, T(1) / d.x, T(1) / d.y, T(1) / d.z, lo, hi,
                          near, far, margin);
        const bool out = slab_surely_not_nearer(near, far, margin, best);
        EXPECT_FALSE(taken && out) << "trial " << trial << " t " << t << " best " << best
                                   << " near " << near << " far " << far << " margin " << margin;
        c.taken += taken;
        c.ruled_out += out;
        c.unmargined += taken && slab_surely_not_nearer(near, far, T(0), best);
        if (d.x == T(0) || d.y == T(0) || d.z == T(0)) {
            EXPECT_EQ(margin, inf) << "trial " << trial;
        }
    }
    return c;
}

TEST(SlabEstimate, RulesOutOnlyBoxesTheExactTestWouldNotTake) {
    for (uint64_t seed : {1u, 2u}) {
        const SlabCounts d = check_random_boxes<double>(seed), f = check_random_boxes<float>(seed);
        // It does rule boxes out, and its margin matters: without it, rays that the exact
        // test takes would be ruled out.
        EXPECT_GT(d.ruled_out, 20000);
        EXPECT_GT(f.ruled_out, 20000);
        EXPECT_GT(d.taken, 20000);
        EXPECT_GT(d.unmargined, 10);
        EXPECT_GT(f.unmargined, 10);
    }
}

// A ray parallel to a slab (a zero direction component: an infinite reciprocal) rules
// nothing out, whatever the origin: box_span decides it.
TEST(SlabEstimate, ZeroDirectionComponentRulesNothingOut) {
    const dvec3 lo(0, 0, 0), hi(1, 1, 1);
    double near, far, margin;
    for (double ox : {0.0, 0.5, 1.0, 2.0}) {
        box_slab_estimate(ox, -1.0, 0.5, 1.0 / 0.0, 1.0, 1.0 / 0.0, lo, hi, near, far, margin);
        EXPECT_EQ(margin, std::numeric_limits<double>::infinity()) << ox;
        EXPECT_FALSE(slab_surely_not_nearer(near, far, margin, 0.5)) << ox;
    }
    // An ordinary miss is ruled out: the ray passes beside the box.
    box_slab_estimate(3.0, -1.0, 0.5, 1.0 / 0.1, 1.0 / 0.99, 1.0 / 0.1, lo, hi, near, far, margin);
    EXPECT_TRUE(slab_surely_not_nearer(near, far, margin, 1e300));
}

using detail::BoxP;
using detail::kAllGroups;
using detail::kLaneGroup;
using detail::kLanes;

// box_left_behind (detail/intersect.h) may rule a box out of a shadow ray's test only where
// box_span finds no crossing at t > 0. The hard rays start on a face, an edge or a corner (on
// lattice points) or run parallel to a face (a zero direction component): a ray along a face
// it starts on still meets the box ahead, so a test of the direction that let zero count as
// "away" would fail here.
template <typename T>
int check_left_behind(uint64_t seed, int& ahead) {
    using V = vec3t<T>;
    test::SeededUniform u(seed);
    int ruled_out = 0;
    for (int trial = 0; trial < 200000; ++trial) {
        BoxP<T> b{};
        for (int a = 0; a < 3; ++a) {
            b.lo[a] = T(u.index(5) - 2);
            b.hi[a] = b.lo[a] + T(u.index(3));  // 0: a flat box
        }
        V o, d;
        for (int a = 0; a < 3; ++a) {
            o[a] = trial % 2 ? T(u.index(9) - 4) * T(0.5) : T(u(-3, 3));
            d[a] = trial % 3 ? T(u.index(5) - 2) : T(u(-1, 1));
        }
        if (trial % 4 == 0)  // toward a point of the box: on it, or through it
            for (int a = 0; a < 3; ++a)
                d[a] = b.lo[a] + (b.hi[a] - b.lo[a]) * T(u.index(3)) * T(0.5) - o[a];
        if (d == V(T(0))) continue;
        d = glm::normalize(d);
        T tn, tf;
        int an, af;
        const bool span = box_span(Ray<T>{o, d}, b.lo, b.hi, tn, tf, an, af);
        const bool crosses_ahead = span && (tn > T(0) || tf > T(0));
        const bool behind = box_left_behind(Ray<T>{o, d}, b);
        EXPECT_FALSE(behind && crosses_ahead)
            << "trial " << trial << " o (" << o.x << ", " << o.y << ", " << o.z << ") d (" << d.x
            << ", " << d.y << ", " << d.z << ")";
        ruled_out += behind;
        ahead += crosses_ahead;
        // The lanes' form gives each lane the scalar answer.
        RayLanes<T> rays;
        for (int l = 0; l < kLanes; ++l) {
            const V ol = l % 2 ? o : o + V(T(l));
            rays.ox[l] = ol.x, rays.oy[l] = ol.y, rays.oz[l] = ol.z;
            rays.dx[l] = d.x, rays.dy[l] = d.y, rays.dz[l] = d.z;
        }
        LaneInt<T> missed[kLanes] = {};
        const unsigned live = box_left_behind_live_groups(rays, b, missed, kAllGroups<T>);
        unsigned expect_live = 0;
        for (int l = 0; l < kLanes; ++l) {
            const bool lane_behind = box_left_behind(rays.ray(l), b);
            EXPECT_EQ(missed[l] != 0, lane_behind) << "trial " << trial << " lane " << l;
            if (!lane_behind) expect_live |= 1u << (l / kLaneGroup<T>);
        }
        EXPECT_EQ(live, expect_live) << "trial " << trial;
    }
    return ruled_out;
}

TEST(BoxLeftBehind, RulesOutOnlyBoxesWithNoCrossingAhead) {
    for (uint64_t seed : {1u, 2u}) {
        int ahead_d = 0, ahead_f = 0;
        const int d = check_left_behind<double>(seed, ahead_d);
        const int f = check_left_behind<float>(seed, ahead_f);
        // Both outcomes are common: it rules boxes out, and many rays still meet theirs.
        EXPECT_GT(d, 40000) << ahead_d;
        EXPECT_GT(f, 40000) << ahead_f;
        EXPECT_GT(ahead_d, 20000) << d;
        EXPECT_GT(ahead_f, 20000) << f;
    }
}

// A shadow ray from a box's roof toward a high light: its own box and every lower box beside it
// are left behind; a taller box beside it is not.
TEST(BoxLeftBehind, RoofRaysLeaveLowerBoxesBehind) {
    auto box = [](dvec3 lo, dvec3 hi) {
        BoxP<double> b{};
        b.lo = lo;
        b.hi = hi;
        return b;
    };
    const Ray<double> ray{dvec3(0.5, 2.0, 0.5), glm::normalize(dvec3(1, 1, 0.2))};
    EXPECT_TRUE(box_left_behind(ray, box(dvec3(0, 0, 0), dvec3(1, 2, 1))));    // its own
    EXPECT_TRUE(box_left_behind(ray, box(dvec3(1, 0, 0), dvec3(2, 1.5, 1))));  // lower
    EXPECT_FALSE(box_left_behind(ray, box(dvec3(1, 0, 0), dvec3(2, 3, 1))));   // taller
    // Along the roof (no rise): the box beside at the same height is met at its edge (box_span
    // counts the touching crossing), so it is not left behind.
    const Ray<double> flat{dvec3(0.5, 2.0, 0.5), dvec3(1, 0, 0)};
    EXPECT_FALSE(box_left_behind(flat, box(dvec3(1, 0, 0), dvec3(2, 2, 1))));
}

}  // namespace
}  // namespace shadeval
