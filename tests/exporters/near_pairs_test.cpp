// NearPairs (exporters/pov/near_pairs.h) gives exactly the pairs a test of every pair gives, on
// layouts that defeat a sweep along one axis or a grid of cells: long rows along each axis
// whose gaps straddle the tolerance (so that cell boundaries fall inside gaps that count),
// piles of coincident boxes, boxes spanning more than kMaxCells cells, points, empty bounds
// and planes, far from the origin or not, in a shuffled order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "exporters/pov/near_pairs.h"

namespace shadeval::pov {
namespace {

struct Layout {
    std::vector<Bounds> bounds;
    std::vector<bool> bounded;
};

Layout make_layout(uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double offset = seed % 2 ? 0.0 : 1e6;  // far from the origin: the relative widening
    Layout out;
    auto add = [&](dvec3 lo, dvec3 hi) {
        Bounds b;
        b.add(lo + offset);
        b.add(hi + offset);
        out.bounds.push_back(b);
        out.bounded.push_back(true);
    };
    // Gaps on both sides of the widened tolerance, 2e-3 plus 1e-9 of the largest coordinate
    // (about offset + 1000 here, near enough for a margin of 1e-3 relative).
    const double w = 2e-3 + 1e-9 * (offset + 1000.0);
    const double gaps[] = {0.0, 5e-4, w * (1.0 - 1e-3), w * (1.0 + 1e-3), 2.0 * w, 3.0 * w, 0.3};
    for (int axis = 0; axis < 3; ++axis) {
        dvec3 at(0.0, 0.0, 0.0);
        at[(axis + 1) % 3] = 10.0 * axis;
        for (int k = 0; k < 700; ++k) {
            dvec3 size(1.0);
            add(at, at + size);
            at[axis] += 1.0 + gaps[rng() % 7];
        }
    }
    for (int k = 0; k < 40; ++k) add(dvec3(-5.0, 3.0, -5.0), dvec3(-4.5, 3.5, -4.5));  // a pile
    for (int k = 0; k < 20; ++k) {                                                     // points
        const dvec3 p(-20.0 + 40.0 * unit(rng), -2.0, -20.0 + 40.0 * unit(rng));
        add(p, p);
    }
    add(dvec3(-800.0, -2.0, -800.0), dvec3(800.0, -1.0, 800.0));   // wider than kMaxCells cells
    add(dvec3(-3.0, -1.0 - 1.5e-3, -3.0), dvec3(3.0, -0.5, 3.0));  // just under the slab's top
    add(dvec3(-1.0, -50.0, 700.0), dvec3(0.0, 50.0, 700.5));       // a wall
    for (int k = 0; k < 200; ++k) {                                // scattered boxes of many sizes
        const dvec3 lo(-30.0 + 60.0 * unit(rng), -2.0 + 4.0 * unit(rng), -30.0 + 700.0 * unit(rng));
        add(lo, lo + dvec3(std::pow(10.0, -3.0 + 4.0 * unit(rng))));
    }
    for (int k = 0; k < 3; ++k) {  // empty bounds (an empty mesh's), and planes
        out.bounds.emplace_back();
        out.bounded.push_back(true);
        out.bounds.emplace_back();
        out.bounded.push_back(false);
    }
    std::vector<size_t> order(out.bounds.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);
    Layout shuffled;
    for (size_t i : order) {
        shuffled.bounds.push_back(out.bounds[i]);
        shuffled.bounded.push_back(out.bounded[i]);
    }
    return shuffled;
}

TEST(NearPairs, SameAsTestingEveryPair) {
    for (uint32_t seed = 1; seed <= 4; ++seed) {
        const Layout l = make_layout(seed);
        NearPairs pairs(l.bounds, l.bounded, 1e-3);
        const double w = pairs.widened();
        double size = 1.0;
        for (const Bounds& b : l.bounds)
            if (std::isfinite(b.lo.x))
                for (int a = 0; a < 3; ++a)
                    size = std::max({size, std::abs(b.lo[a]), std::abs(b.hi[a])});
        EXPECT_DOUBLE_EQ(w, 2e-3 + 1e-9 * size);
        auto finite = [&](size_t i) {
            return std::isfinite(l.bounds[i].lo.x) && std::isfinite(l.bounds[i].hi.x);
        };
        const auto n = uint32_t(l.bounds.size());
        size_t total = 0;
        std::vector<uint32_t> got, expected;
        for (uint32_t i = 0; i < n; ++i) {
            expected.clear();
            for (uint32_t j = i + 1; j < n; ++j) {
                bool near = !l.bounded[i] || !l.bounded[j];
                if (!near && finite(i) && finite(j)) {
                    near = true;
                    for (int a = 0; a < 3; ++a)
                        near = near && l.bounds[i].lo[a] <= l.bounds[j].hi[a] + w &&
                               l.bounds[j].lo[a] <= l.bounds[i].hi[a] + w;
                }
                if (near) expected.push_back(j);
            }
            pairs.partners(i, got);
            ASSERT_EQ(got, expected) << "seed " << seed << " object " << i;
            for (uint32_t j : got) total += l.bounded[i] && l.bounded[j];
        }
        // The bounded pairs: the rows' touching neighbours, the pile, the slab's contacts.
        EXPECT_GT(total, 1000u) << "seed " << seed;
    }
}

}  // namespace
}  // namespace shadeval::pov
