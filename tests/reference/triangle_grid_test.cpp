// The light buffer (reference/detail/triangle_grid.h) must answer every shadow ray exactly as the
// BVH does: the same triangle test on a superset of what that test accepts. Checked on random
// triangle soups against random and adversarial shadow rays (through shared edges and
// vertices, from points on triangles, from the light's own face planes), in both precisions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <vector>

#include <glm/geometric.hpp>

#include "reference/detail/bvh.h"
#include "reference/detail/triangle_grid.h"
#include "tests/seeded_uniform.h"

namespace shadeval {
namespace {

using GridUniform = test::SeededUniform;

// A bumpy closed torus (shared edges and vertices everywhere) plus loose triangles of every
// size, some crossing the light's axis planes, all around `centre`.
std::vector<BvhTriangle<double>> soup(GridUniform& uniform, const dvec3& centre, int u_segments,
                                      int v_segments, int loose) {
    std::vector<BvhTriangle<double>> out;
    auto vertex = [&](int i, int j) {
        const double a = 2 * M_PI * i / u_segments, b = 2 * M_PI * j / v_segments;
        const double r = 0.5 + 0.05 * std::sin(8 * a);
        return centre + dvec3((1.5 + r * std::cos(b)) * std::cos(a), r * std::sin(b),
                              (1.5 + r * std::cos(b)) * std::sin(a));
    };
    for (int i = 0; i < u_segments; ++i)
        for (int j = 0; j < v_segments; ++j) {
            const dvec3 p00 = vertex(i, j), p10 = vertex(i + 1, j), p01 = vertex(i, j + 1),
                        p11 = vertex(i + 1, j + 1);
            out.push_back({p00, p10, p11, 0, uint32_t(out.size())});
            out.push_back({p00, p11, p01, 0, uint32_t(out.size())});
        }
    for (int k = 0; k < loose; ++k) {
        const double size = k % 7 == 0 ? uniform(2, 6) : uniform(0.01, 0.6);
        const dvec3 p = centre + dvec3(uniform(-3, 3), uniform(-2, 2), uniform(-3, 3));
        auto corner = [&] {
            return p + size * dvec3(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
        };
        out.push_back({p, corner(), corner(), 1, uint32_t(k)});
    }
    return out;
}

template <typename T>
struct Counts {
    int queries = 0, occluded = 0, through_grid = 0, mismatches = 0;
};

template <typename T>
void check(const Bvh<T>& bvh, const TriangleGrid<T>& grid, const Ray<T>& ray, T t_max,
           uint32_t skip, Counts<T>& c, const char* what) {
    if (!(glm::length(ray.dir) > T(0.5))) return;  // a degenerate direction: not a shadow ray
    const bool expected = bvh.any(ray, t_max, skip), got = grid.any(bvh, ray, t_max, skip);
    ++c.queries;
    c.occluded += expected ? 1 : 0;
    const dvec3 o(ray.origin);
    c.through_grid += std::abs(o.x) + std::abs(o.y) + std::abs(o.z) <= grid.query_limit() ? 1 : 0;
    if (expected != got && ++c.mismatches <= 5)
        ADD_FAILURE() << what << ": BVH " << expected << ", grid " << got << " for origin (" << o.x
                      << ", " << o.y << ", " << o.z << "), skip " << skip;
}

// hull_from: TriangleGrid's (0: every face sorts its triangles by their hulls).
template <typename T>
void run(uint64_t seed, size_t hull_from = kHullGridTriangles) {
    using V = vec3t<T>;
    GridUniform uniform(seed);
    for (int trial = 0; trial < 6; ++trial) {
        const dvec3 centre(uniform(-20, 20), uniform(-5, 5), uniform(-40, -5));
        const auto source = soup(uniform, centre, 24 + 8 * trial, 10 + 2 * trial, 60);
        const Bvh<T> bvh(source);
        const auto& tris = bvh.triangles();
        // The light: a directional one, or a point light outside, inside the torus' tube
        // region, or on the axis plane of a vertex (so triangles straddle its cube's faces).
        const bool directional = trial % 3 == 0;
        dvec3 position = centre + dvec3(uniform(-6, 6), uniform(2, 6), uniform(-6, 6));
        if (trial % 3 == 2) position = centre + dvec3(0.3, 0.1, -0.2);
        if (trial == 4) position.x = double(tris[7].p0.x);
        const V light_pos(position);
        const V to_light(glm::normalize(dvec3(uniform(-1, 1), uniform(0.3, 1), uniform(-1, 1))));
        const TriangleGrid<T> grid =
            directional
                ? TriangleGrid<T>::directional(bvh, to_light, kTriangleGridMaxReferences, hull_from)
                : TriangleGrid<T>::point(bvh, light_pos, kTriangleGridMaxReferences, hull_from);
        ASSERT_FALSE(grid.empty());
        Counts<T> c;
        auto shoot = [&](const V& origin, uint32_t skip, const char* what) {
            if (directional) {
                check(bvh, grid, Ray<T>{origin, to_light}, std::numeric_limits<T>::infinity(), skip,
                      c, what);
            } else {
                const V to = light_pos - origin;  // as the renderer forms it
                const T dist = glm::length(to);
                if (dist > T(0)) check(bvh, grid, Ray<T>{origin, to / dist}, dist, skip, c, what);
            }
        };
        for (int q = 0; q < 4000; ++q) {
            const uint32_t i = uint32_t(uniform.index(tris.size()));
            const auto& t = tris[i];
            // A point on triangle i, skipping it (the renderer's shadow rays from hits).
            const T b1 = T(uniform(0, 1)), b2 = T(uniform(0, 1) * (1 - double(b1)));
            shoot((T(1) - b1 - b2) * t.p0 + b1 * t.p1 + b2 * t.p2, i, "from a triangle");
            // From a vertex, and from edge midpoints moved back along the ray, so that the
            // ray runs through a shared edge or vertex of its neighbours.
            shoot(t.p1, i, "from a vertex");
            const V mid = T(0.5) * (t.p0 + t.p2);
            const T back = T(uniform(0.01, 3));
            if (directional)
                shoot(mid - back * to_light, UINT32_MAX, "through an edge");
            else
                shoot(light_pos + (T(1) + back) * (mid - light_pos), UINT32_MAX, "through an edge");
            shoot(light_pos + (T(1) + back) * (t.p2 - light_pos), UINT32_MAX, "through a vertex");
            // Anywhere around, and far away (answered by the BVH).
            shoot(V(centre + dvec3(uniform(-5, 5), uniform(-3, 3), uniform(-5, 5))), UINT32_MAX,
                  "from around");
            if (q % 50 == 0)
                shoot(V(centre * 40.0 + dvec3(uniform(-50, 50), 0, uniform(-50, 50))), UINT32_MAX,
                      "from far away");
        }
        EXPECT_EQ(c.mismatches, 0) << "trial " << trial;
        // Not a vacuous agreement: both answers occur, and most queries use the grid.
        EXPECT_GT(c.occluded, 100) << "trial " << trial;
        EXPECT_GT(c.queries - c.occluded, 100) << "trial " << trial;
        EXPECT_GT(c.through_grid, c.queries * 9 / 10) << "trial " << trial;
    }
}

TEST(TriangleGrid, AgreesWithTheBvhInDouble) {
    run<double>(31);
}

TEST(TriangleGrid, AgreesWithTheBvhInFloat) {
    run<float>(32);
}

TEST(TriangleGrid, AgreesWithTheBvhWithHullsInDouble) {
    run<double>(33, 0);
}

TEST(TriangleGrid, AgreesWithTheBvhWithHullsInFloat) {
    run<float>(34, 0);
}

// Where rounding decides: rays that graze a lone triangle's corners, and origins level with
// its far (directional) or near (point) corner, within a few units in the last place. The
// corners are the grid's own bounds and depth cut-offs, so without the widening these
// queries would skip a triangle that the test accepts.
template <typename T>
void graze(uint64_t seed, size_t hull_from = kHullGridTriangles) {
    using V = vec3t<T>;
    GridUniform uniform(seed);
    int accepted_outside = 0;  // rays the test accepts past a corner (rounding in its favour)
    for (int trial = 0; trial < 40; ++trial) {
        const dvec3 c(uniform(-3, 3), uniform(-3, 3), uniform(-30, -3));
        const std::vector<BvhTriangle<double>> one = {
            {c + dvec3(uniform(-1, 0), uniform(-1, 0), uniform(-1, 1)),
             c + dvec3(uniform(0, 1), uniform(-1, 0), uniform(-1, 1)),
             c + dvec3(uniform(-1, 1), uniform(0, 1), uniform(-1, 1)), 0, 0}};
        const Bvh<T> bvh(one);
        const auto& t = bvh.triangles()[0];
        const bool directional = trial % 2 == 0;
        const V to_light(glm::normalize(dvec3(uniform(-1, 1), uniform(-1, 1), 1.0)));
        const V light(c + dvec3(uniform(-2, 2), uniform(-2, 2), 8.0));
        const TriangleGrid<T> grid =
            directional
                ? TriangleGrid<T>::directional(bvh, to_light, kTriangleGridMaxReferences, hull_from)
                : TriangleGrid<T>::point(bvh, light, kTriangleGridMaxReferences, hull_from);
        int mismatches = 0;
        for (const V& corner : {t.p0, t.p1, t.p2})
            for (int q = 0; q < 400; ++q) {
                // A point a few units in the last place from the corner, in any direction.
                const T ulp = std::numeric_limits<T>::epsilon() *
                              T(std::abs(double(corner.x)) + std::abs(double(corner.y)) +
                                std::abs(double(corner.z)));
                const V x = corner + T(uniform(0, 6)) * ulp *
                                         V(T(uniform(-1, 1)), T(uniform(-1, 1)), T(uniform(-1, 1)));
                Ray<T> ray;
                T t_max;
                if (directional) {
                    ray = {x - T(uniform(0, 2)) * to_light, to_light};
                    if (q % 2) ray.origin = x;  // level with the corner
                    t_max = std::numeric_limits<T>::infinity();
                } else {
                    const V origin =
                        q % 2 ? x : light + T(1 + uniform(0, 1)) * (x - light);  // level / behind
                    const V to = light - origin;
                    t_max = glm::length(to);
                    ray = {origin, to / t_max};
                }
                const bool expected = bvh.any(ray, t_max, UINT32_MAX);
                accepted_outside += expected ? 1 : 0;
                if (expected != grid.any(bvh, ray, t_max, UINT32_MAX)) ++mismatches;
            }
        EXPECT_EQ(mismatches, 0) << "trial " << trial << (directional ? " directional" : " point");
    }
    EXPECT_GT(accepted_outside, 1000);  // the corners are hit often: the check has teeth
}

TEST(TriangleGrid, GrazingRaysAgreeAtTheCornersInDouble) {
    graze<double>(41);
}

TEST(TriangleGrid, GrazingRaysAgreeAtTheCornersInFloat) {
    graze<float>(42);
}

TEST(TriangleGrid, GrazingRaysAgreeAtTheCornersWithHullsInDouble) {
    graze<double>(43, 0);
}

TEST(TriangleGrid, GrazingRaysAgreeAtTheCornersWithHullsInFloat) {
    graze<float>(44, 0);
}

// Primary rays through the camera's grid (closest): the same nearest hit as the BVH, the
// same triangle on ties (duplicated triangles of other objects at exactly the same t), the
// same barycentrics, from the grid's point (perspective) or along its direction
// (orthographic), through shared edges and vertices and past silhouettes.
template <typename T>
void nearest(uint64_t seed, size_t hull_from = kHullGridTriangles) {
    using V = vec3t<T>;
    GridUniform uniform(seed);
    for (int trial = 0; trial < 6; ++trial) {
        dvec3 centre(uniform(-5, 5), uniform(-5, 5), uniform(-30, -8));
        if (trial >= 4) centre = dvec3(0.2, -0.1, 1.5);  // the eye in the torus' tube
        auto source = soup(uniform, centre, 24 + 8 * trial, 10 + 2 * trial, 60);
        for (uint32_t k = 0; k < 40; ++k) {  // exact duplicates under other objects: ties
            BvhTriangle<double> copy = source[size_t(uniform.index(source.size()))];
            copy.object = k % 2 ? 0 : 2;
            copy.local = 1000 + k;
            source.push_back(copy);
        }
        const Bvh<T> bvh(source);
        const auto& tris = bvh.triangles();
        const bool ortho = trial % 2 == 1;
        const V forward(glm::normalize(centre + dvec3(uniform(-1, 1), uniform(-1, 1), 0)));
        const TriangleGrid<T> grid =
            ortho
                ? TriangleGrid<T>::directional(bvh, -forward, kTriangleGridMaxReferences, hull_from)
                : TriangleGrid<T>::point(bvh, V(0), kTriangleGridMaxReferences, hull_from);
        int queries = 0, hits = 0, mismatches = 0;
        auto shoot = [&](const V& target, const char* what) {
            Ray<T> ray;
            if (ortho) {  // from the plane through 0 across forward, as the camera's origins
                const V off = target - glm::dot(target, forward) * forward;
                ray = {off, forward};
            } else {
                ray = {V(0), glm::normalize(target)};
            }
            T ta = std::numeric_limits<T>::infinity(), tb = ta, a1 = 0, a2 = 0, c1 = 0, c2 = 0;
            uint32_t ia = UINT32_MAX, ib = UINT32_MAX;
            const bool fa = bvh.closest(ray, ta, ia, a1, a2);
            const bool fb = grid.closest(bvh, ray, tb, ib, c1, c2);
            ++queries;
            hits += fa ? 1 : 0;
            if ((fa != fb || (fa && (ta != tb || ia != ib || a1 != c1 || a2 != c2))) &&
                ++mismatches <= 5)
                ADD_FAILURE() << what << ": BVH " << fa << " t " << double(ta) << " #" << ia
                              << ", grid " << fb << " t " << double(tb) << " #" << ib;
        };
        for (int q = 0; q < 3000; ++q) {
            const auto& t = tris[size_t(uniform.index(tris.size()))];
            const T b1 = T(uniform(0, 1)), b2 = T(uniform(0, 1) * (1 - double(b1)));
            shoot((T(1) - b1 - b2) * t.p0 + b1 * t.p1 + b2 * t.p2, "at a triangle");
            shoot(t.p1, "at a vertex");
            shoot(T(0.5) * (t.p0 + t.p2), "at an edge");
            shoot(V(centre + dvec3(uniform(-5, 5), uniform(-4, 4), uniform(-5, 5))), "around");
        }
        // Away from the grid's point or against another direction: answered by the BVH.
        for (int q = 0; q < 50; ++q) {
            const Ray<T> off{V(dvec3(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1))),
                             V(glm::normalize(centre))};
            T ta = std::numeric_limits<T>::infinity(), tb = ta, a1, a2, c1, c2;
            uint32_t ia = 0, ib = 0;
            EXPECT_EQ(bvh.closest(off, ta, ia, a1, a2), grid.closest(bvh, off, tb, ib, c1, c2));
            EXPECT_EQ(ta, tb);
        }
        EXPECT_EQ(mismatches, 0) << "trial " << trial << (ortho ? " orthographic" : " perspective");
        EXPECT_GT(hits, queries / 2) << "trial " << trial;
        if (trial < 4) {  // else the eye is enclosed
            EXPECT_LT(hits, queries) << "trial " << trial;
        }
    }
}

TEST(TriangleGrid, NearestHitAgreesWithTheBvhInDouble) {
    nearest<double>(51);
}

TEST(TriangleGrid, NearestHitAgreesWithTheBvhInFloat) {
    nearest<float>(52);
}

TEST(TriangleGrid, NearestHitAgreesWithTheBvhWithHullsInDouble) {
    nearest<double>(53, 0);
}

TEST(TriangleGrid, NearestHitAgreesWithTheBvhWithHullsInFloat) {
    nearest<float>(54, 0);
}

// A light's grid over objects' bounds (its spheres and boxes): within the cost model's
// references (twice them below kFineGridBoxes objects), and every box a shadow ray from a
// point under a dense crowd meets (slab test, 0 < t < the light's distance) is in that ray's
// span before the depth where its scan stops.
TEST(TriangleGrid, BoxGridsHoldEveryBoxAShadowRayMeets) {
    EXPECT_EQ(box_grid_cost(1000).references, 2 * kGridReferencesPerBox);
    EXPECT_EQ(box_grid_cost(1000).cells, 2 * kGridCellsPerBox);
    EXPECT_EQ(box_grid_cost(kFineGridBoxes).references, kGridReferencesPerBox);
    GridUniform uniform(17);
    std::vector<GridBox> boxes;
    for (int i = 0; i < 3000; ++i) {  // about 3 per unit of ground: cells hold several
        const dvec3 c(uniform(-15, 15), 0, uniform(-15, 15));
        const double s = uniform(0.2, 0.7), h = uniform(0.3, 1.5);
        boxes.push_back({c - dvec3(s, 0, s), c + dvec3(s, h, s)});
    }
    auto meets = [&](const GridBox& b, const dvec3& o, const dvec3& d, double t_max) {
        double t0 = 0, t1 = t_max;
        for (int a = 0; a < 3; ++a) {
            if (d[a] == 0) {
                if (o[a] < b.lo[a] || o[a] > b.hi[a]) return false;
                continue;
            }
            double ta = (b.lo[a] - o[a]) / d[a], tb = (b.hi[a] - o[a]) / d[a];
            if (ta > tb) std::swap(ta, tb);
            t0 = std::max(t0, ta), t1 = std::min(t1, tb);
        }
        return t0 < t1;
    };
    const dvec3 to_light = glm::normalize(dvec3(0.4, 1, 0.5)), light(20, 50, 10);
    const auto directional = TriangleGrid<double>::directional_boxes(boxes, to_light);
    const auto point = TriangleGrid<double>::point_boxes(boxes, light);
    for (const auto* g : {&directional, &point}) {
        ASSERT_FALSE(g->empty());
        EXPECT_LE(double(g->entries()),
                  2 * kGridReferencesPerBox * double(boxes.size()) + 4096.0 * 6);
        EXPECT_GE(g->entries(), boxes.size());
    }
    int met = 0;
    for (int k = 0; k < 4000; ++k) {
        const dvec3 o(uniform(-16, 16), uniform(0, 0.5), uniform(-16, 16));
        for (const bool is_point : {false, true}) {
            const TriangleGrid<double>& g = is_point ? point : directional;
            const dvec3 d = is_point ? glm::normalize(light - o) : to_light;
            const double t_max =
                is_point ? glm::length(light - o) : std::numeric_limits<double>::infinity();
            // As the lanes ask (shadow_cells), this ray in lane 0 alone.
            RayLanes<double> rays;
            rays.ox[0] = o.x, rays.oy[0] = o.y, rays.oz[0] = o.z;
            rays.dx[0] = d.x, rays.dy[0] = d.y, rays.dz[0] = d.z;
            LaneInt<double> left[kRayLanes] = {1};
            TriangleGrid<double>::Cell cells[kRayLanes];
            ASSERT_TRUE(g.shadow_cells(rays, left, cells));
            const auto span = TriangleGrid<double>::span_at(cells[0]);
            std::vector<bool> listed(boxes.size(), false);
            for (auto* e = span.cell; e != span.cell_end && double(e->key) <= span.key; ++e)
                listed[e->triangle] = true;
            for (auto* e = span.all; e != span.all_end && double(e->key) <= span.key; ++e)
                listed[e->triangle] = true;
            for (uint32_t i = 0; i < boxes.size(); ++i)
                if (meets(boxes[i], o, d, t_max)) {
                    ++met;
                    ASSERT_TRUE(listed[i])
                        << "box " << i << (is_point ? " (point)" : " (directional)") << " ray "
                        << k;
                }
        }
    }
    EXPECT_GT(met, 1000);  // the rays do meet boxes
}

// A light's grid over spheres given as balls (GridBox::radius): each sphere's footprint is its
// ball's projection, not its bounds' corners'. Every sphere a shadow ray meets (0 < t < the
// light's distance) is in that ray's span before the depth where its scan stops, also for
// rays that graze it (passing its centre at r (1 - delta), delta down to 1e-12), from both
// lights; and the balls' spans list fewer spheres than the same spheres' bounds as boxes.
TEST(TriangleGrid, BallGridsHoldEverySphereAShadowRayMeets) {
    GridUniform uniform(23);
    std::vector<GridBox> balls, cubes;
    for (int i = 0; i < 3000; ++i) {
        const double r = uniform(0.2, 0.6);
        const dvec3 c(uniform(-15, 15), r + uniform(0, 1), uniform(-15, 15));
        balls.push_back({c - dvec3(r), c + dvec3(r), c, r});
        cubes.push_back({c - dvec3(r), c + dvec3(r)});
    }
    const dvec3 to_light = glm::normalize(dvec3(-0.4, 1, 0.5)), light(20, 50, 10);
    const auto directional = TriangleGrid<double>::directional_boxes(balls, to_light);
    const auto point = TriangleGrid<double>::point_boxes(balls, light);
    const auto directional_cubes = TriangleGrid<double>::directional_boxes(cubes, to_light);
    const auto point_cubes = TriangleGrid<double>::point_boxes(cubes, light);
    auto span_of = [](const TriangleGrid<double>& g, const dvec3& o, const dvec3& d) {
        RayLanes<double> rays;  // as the lanes ask (shadow_cells), this ray in lane 0 alone
        rays.ox[0] = o.x, rays.oy[0] = o.y, rays.oz[0] = o.z;
        rays.dx[0] = d.x, rays.dy[0] = d.y, rays.dz[0] = d.z;
        LaneInt<double> left[kRayLanes] = {1};
        TriangleGrid<double>::Cell cells[kRayLanes];
        EXPECT_TRUE(g.shadow_cells(rays, left, cells));
        std::vector<uint32_t> listed;
        const auto span = TriangleGrid<double>::span_at(cells[0]);
        for (auto* e = span.cell; e != span.cell_end && double(e->key) <= span.key; ++e)
            listed.push_back(e->triangle);
        for (auto* e = span.all; e != span.all_end && double(e->key) <= span.key; ++e)
            listed.push_back(e->triangle);
        return listed;
    };
    auto meets = [](const GridBox& b, const dvec3& o, const dvec3& d, double t_max) {
        const dvec3 oc = o - b.centre;
        const double half_b = glm::dot(oc, d), c = glm::dot(oc, oc) - b.radius * b.radius;
        const double disc = half_b * half_b - c;
        if (disc < 0) return false;
        const double t1 = -half_b + std::sqrt(disc);  // the far crossing
        return t1 > 0 && -half_b - std::sqrt(disc) < t_max;
    };
    size_t listed_balls = 0, listed_cubes = 0;
    int met = 0, grazing = 0;
    constexpr int kRays = 30000;
    for (int k = 0; k < kRays; ++k) {
        const bool is_point = k % 2 == 1;
        const TriangleGrid<double>& g = is_point ? point : directional;
        dvec3 o;
        if (k % 3 == 0) {  // from the ground under the crowd
            o = dvec3(uniform(-16, 16), uniform(0, 0.5), uniform(-16, 16));
        } else {  // grazing a sphere: through a point just inside its silhouette
            const GridBox& b = balls[size_t(k) % balls.size()];
            const dvec3 towards = is_point ? glm::normalize(light - b.centre) : to_light;
            const dvec3 helper = std::abs(towards.x) < 0.6 ? dvec3(1, 0, 0) : dvec3(0, 1, 0);
            const dvec3 e1 = glm::normalize(glm::cross(helper, towards)),
                        e2 = glm::cross(towards, e1);
            const double angle = uniform(0, 6.283185307179586);
            const double delta = std::pow(10.0, uniform(-12, -3));
            const dvec3 x =
                b.centre + b.radius * (1 - delta) * (std::cos(angle) * e1 + std::sin(angle) * e2);
            const dvec3 dir = is_point ? glm::normalize(light - x) : to_light;
            o = x - uniform(0.5, 3) * dir;
            ++grazing;
        }
        const dvec3 d = is_point ? glm::normalize(light - o) : to_light;
        const double t_max =
            is_point ? glm::length(light - o) : std::numeric_limits<double>::infinity();
        const std::vector<uint32_t> listed = span_of(g, o, d);
        std::vector<bool> in(balls.size(), false);
        for (uint32_t i : listed) in[i] = true;
        for (uint32_t i = 0; i < balls.size(); ++i)
            if (meets(balls[i], o, d, t_max)) {
                ++met;
                ASSERT_TRUE(in[i])
                    << "sphere " << i << (is_point ? " (point)" : " (directional)") << " ray " << k;
            }
        listed_balls += listed.size();
        listed_cubes += span_of(is_point ? point_cubes : directional_cubes, o, d).size();
    }
    EXPECT_GT(met, 2 * kRays / 3);  // the grazing rays meet their spheres
    EXPECT_EQ(grazing, 2 * kRays / 3);
    EXPECT_LT(double(listed_balls), 0.8 * double(listed_cubes));
    std::printf("[ balls    ] spheres listed per ray: balls %.2f, their bounds %.2f\n",
                double(listed_balls) / kRays, double(listed_cubes) / kRays);
}

// The grid does less work than the BVH would for the same answers only if cells stay small:
// every triangle lands in a few cells, not in all of them. And grids keep to a memory budget:
// the cost model's references per triangle, and a budget for all grids of a render.
TEST(TriangleGrid, CellsStaySmallWithinABudget) {
    GridUniform uniform(5);
    const Bvh<double> bvh(soup(uniform, dvec3(0, 0, -10), 64, 24, 0));
    const auto directional = TriangleGrid<double>::directional(bvh, dvec3(0, 1, 0));
    ASSERT_LT(bvh.triangles().size(), kFineGridTriangles);  // the fine budget: twice the refs
    EXPECT_LE(double(directional.entries()), triangle_grid_cost(bvh.triangles().size()).references *
                                                     double(bvh.triangles().size()) +
                                                 4096.0);
    EXPECT_EQ(triangle_grid_cost(bvh.triangles().size()).references,
              2 * kGridReferencesPerTriangle);
    EXPECT_EQ(triangle_grid_cost(kFineGridTriangles).references, kGridReferencesPerTriangle);
    EXPECT_LT(directional.entries(), 24 * bvh.triangles().size());
    EXPECT_GE(directional.entries(), bvh.triangles().size());
    const auto point = TriangleGrid<double>::point(bvh, dvec3(0, 5, -10));
    EXPECT_LT(point.entries(), 24 * bvh.triangles().size());
    EXPECT_GE(point.entries(), bvh.triangles().size());
    // Within a budget of references or not at all (then the BVH answers every ray).
    EXPECT_FALSE(
        TriangleGrid<double>::directional(bvh, dvec3(0, 1, 0), directional.entries()).empty());
    EXPECT_TRUE(
        TriangleGrid<double>::directional(bvh, dvec3(0, 1, 0), directional.entries() - 1).empty());
    EXPECT_FALSE(TriangleGrid<double>::point(bvh, dvec3(0, 5, -10), point.entries()).empty());
    EXPECT_TRUE(TriangleGrid<double>::point(bvh, dvec3(0, 5, -10), point.entries() - 1).empty());
}

// Thin diagonal slivers (a far terrain's triangles seen from its camera) cover little of their
// bounding rectangles. Sorted by their hulls they take fewer references per cell, so the
// same budget gives finer cells: a ray tests fewer of them. The answers stay the BVH's.
TEST(TriangleGrid, HullsGiveSliversFinerCellsWithinTheBudget) {
    GridUniform uniform(6);
    std::vector<BvhTriangle<double>> slivers;
    for (uint32_t k = 0; k < 3000; ++k) {
        const dvec3 p(uniform(-10, 10), uniform(-10, 10), uniform(-30, -20));
        const dvec3 along = uniform(1, 3) * glm::normalize(dvec3(1, uniform(0.5, 2), 0));
        const dvec3 across = uniform(0.01, 0.05) * dvec3(-along.y, along.x, 0);
        slivers.push_back({p, p + along, p + along + across, 0, k});
    }
    const Bvh<double> bvh(slivers);
    const double budget = triangle_grid_cost(slivers.size()).references * 3000.0 + 4096.0;
    for (const bool point : {false, true}) {
        auto grid = [&](size_t hull_from) {
            return point ? TriangleGrid<double>::point(bvh, dvec3(0.5, 0.2, 0),
                                                       kTriangleGridMaxReferences, hull_from)
                         : TriangleGrid<double>::directional(bvh, dvec3(0, 0, 1),
                                                             kTriangleGridMaxReferences, hull_from);
        };
        const auto rectangles = grid(SIZE_MAX), hulls = grid(0);
        EXPECT_LE(double(hulls.entries()), budget) << point;
        EXPECT_GT(double(hulls.cells()), 1.5 * double(rectangles.cells())) << point;
        int mismatches = 0, occluded = 0;
        for (int q = 0; q < 20000; ++q) {
            const dvec3 o(uniform(-12, 12), uniform(-12, 12), uniform(-40, -30));
            const dvec3 d = point ? glm::normalize(dvec3(0.5, 0.2, 0) - o) : dvec3(0, 0, 1);
            const double t_max = point ? glm::length(dvec3(0.5, 0.2, 0) - o)
                                       : std::numeric_limits<double>::infinity();
            const bool expected = bvh.any({o, d}, t_max, UINT32_MAX);
            occluded += expected ? 1 : 0;
            mismatches += expected != hulls.any(bvh, {o, d}, t_max, UINT32_MAX) ? 1 : 0;
        }
        EXPECT_EQ(mismatches, 0) << point;
        EXPECT_GT(occluded, 500) << point;
    }
}

}  // namespace
}  // namespace shadeval
