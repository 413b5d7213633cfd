// The triangle BVH (reference/detail/bvh.h) is one tree however it is built: from meshes with
// shared vertices or from a soup of the same triangles, on one thread or several, and the same
// as build_bvh_nodes over the triangles' boxes. Its triangles keep their vertices, ids and
// BVH order, which the tie rule, the shadow skip and the shading read.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include <tbb/task_arena.h>
#include <glm/geometric.hpp>

#include "reference/detail/bvh.h"
#include "reference/detail/parallel.h"

namespace shadeval {
namespace {

// A rippled torus of 2 * nu * nv triangles with shared vertices, plus one zero-area triangle.
struct Torus {
    std::vector<glm::dvec3> positions;
    std::vector<std::array<uint32_t, 3>> triangles;
    Torus(int nu, int nv, const glm::dvec3& centre) {
        for (int i = 0; i < nu; ++i)
            for (int j = 0; j < nv; ++j) {
                const double a = 2 * M_PI * i / nu, b = 2 * M_PI * j / nv;
                const double r = 0.4 + 0.03 * std::sin(7 * a) * std::cos(3 * b);
                positions.push_back(centre + glm::dvec3((1 + r * std::cos(b)) * std::cos(a),
                                                        r * std::sin(b),
                                                        (1 + r * std::cos(b)) * std::sin(a)));
            }
        auto v = [&](int i, int j) { return uint32_t((i % nu) * nv + j % nv); };
        for (int i = 0; i < nu; ++i)
            for (int j = 0; j < nv; ++j) {
                triangles.push_back({v(i, j), v(i, j + 1), v(i + 1, j + 1)});
                triangles.push_back({v(i, j), v(i + 1, j + 1), v(i + 1, j)});
            }
        triangles.push_back({0, 0, 1});  // zero area: never in the BVH
    }
};

template <typename T>
bool same_nodes(const Bvh<T>& a, const Bvh<T>& b) {
    const auto& x = a.nodes();
    const auto& y = b.nodes();
    if (x.size() != y.size()) return false;
    for (size_t i = 0; i < x.size(); ++i)
        if (x[i].lo != y[i].lo || x[i].hi != y[i].hi || x[i].offset != y[i].offset ||
            x[i].count != y[i].count || x[i].axis != y[i].axis)
            return false;
    return true;
}

template <typename T>
bool same_triangles(const Bvh<T>& a, const Bvh<T>& b) {
    if (a.triangles().size() != b.triangles().size()) return false;
    for (size_t i = 0; i < a.triangles().size(); ++i) {
        const BvhTriangle<T> s = a.triangles()[i], t = b.triangles()[i];
        if (s.p0 != t.p0 || s.p1 != t.p1 || s.p2 != t.p2 || s.object != t.object ||
            s.local != t.local)
            return false;
    }
    return true;
}

template <typename T>
void one_tree() {
    // Over kParallelItems (2^14) triangles, so that the build splits into halves built side by
    // side, whose nodes are spliced (also on one thread).
    const Torus a(160, 64, glm::dvec3(0.5, -0.25, -4)), b(24, 10, glm::dvec3(3, 0, -5));
    const glm::dvec3 eye(0.125, 0.5, 1);
    const std::vector<BvhMesh> meshes = {{a.positions, a.triangles, 1},
                                         {b.positions, b.triangles, 3}};

    Bvh<T> serial, parallel, no_tbb;
    tbb::task_arena(1).execute([&] { serial = Bvh<T>(meshes, eye); });
    tbb::task_arena(2).execute([&] { parallel = Bvh<T>(meshes, eye); });
    {  // a one-thread render's set-up: the halves one after the other, without oneTBB
        const detail::SerialScope scope(true);
        no_tbb = Bvh<T>(meshes, eye);
    }
    const size_t expected = a.triangles.size() - 1 + b.triangles.size() - 1;
    ASSERT_EQ(serial.triangles().size(), expected);
    EXPECT_TRUE(same_nodes(serial, parallel));
    EXPECT_TRUE(same_triangles(serial, parallel));
    EXPECT_TRUE(same_nodes(serial, no_tbb));
    EXPECT_TRUE(same_triangles(serial, no_tbb));
    EXPECT_FALSE(detail::serial_flag());  // the scope ended

    // The soup of the same triangles (eye-relative, each with vertices of its own).
    std::vector<BvhTriangle<double>> soup;
    for (const auto& [mesh, object] : {std::pair{&a, 1u}, std::pair{&b, 3u}})
        for (uint32_t t = 0; t + 1 < mesh->triangles.size(); ++t) {
            const auto& c = mesh->triangles[t];
            soup.push_back({mesh->positions[c[0]] - eye, mesh->positions[c[1]] - eye,
                            mesh->positions[c[2]] - eye, object, t});
        }
    const Bvh<T> from_soup(soup);
    EXPECT_TRUE(same_nodes(serial, from_soup));
    EXPECT_TRUE(same_triangles(serial, from_soup));

    // build_bvh_nodes over the triangles' boxes (as the BVH computes them, in T) builds the
    // same nodes, and orders the items as the BVH orders its triangles.
    std::vector<BvhBuildItem> items;
    for (uint32_t i = 0; i < soup.size(); ++i) {
        const glm::dvec3 p0(vec3t<T>(soup[i].p0)), p1(vec3t<T>(soup[i].p1)),
            p2(vec3t<T>(soup[i].p2));
        const glm::dvec3 lo = glm::min(p0, glm::min(p1, p2)), hi = glm::max(p0, glm::max(p1, p2));
        items.push_back({lo, hi, 0.5 * (lo + hi), i});
    }
    const std::vector<BvhNode<T>> nodes = build_bvh_nodes<T>(items);
    ASSERT_EQ(nodes.size(), serial.nodes().size());
    EXPECT_EQ(std::memcmp(nodes.data(), serial.nodes().data(), nodes.size() * sizeof(nodes[0])), 0);
    for (size_t i = 0; i < items.size(); ++i) {
        const BvhTriangle<T> t = serial.triangles()[i];
        ASSERT_EQ(t.local, soup[items[i].source].local) << i;
        ASSERT_EQ(t.object, soup[items[i].source].object) << i;
    }
}

TEST(Bvh, OneTreeHoweverBuiltInDouble) {
    one_tree<double>();
}

TEST(Bvh, OneTreeHoweverBuiltInFloat) {
    one_tree<float>();
}

// Nodes keep their bounds in float, rounded outward: every node's box holds every box below
// it in double, for coordinates float cannot hold exactly, tiny ones and ones beyond its
// range (where the bound becomes the largest float or an infinity); and a node costs 32 bytes.
TEST(Bvh, FloatNodeBoundsHoldTheirItemsInDouble) {
    static_assert(sizeof(BvhNode<double>) == 32 && sizeof(BvhNode<float>) == 32);
    std::vector<BvhBuildItem> items;
    uint64_t state = 12345;
    auto next = [&] {  // a small LCG: deterministic, spread over many binades
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        return double(state >> 11) * 0x1p-53;
    };
    for (uint32_t i = 0; i < 3000; ++i) {
        const double scale = i < 1000 ? 1.0 : (i < 2000 ? 1e-30 : 1e300);
        const glm::dvec3 c = scale * glm::dvec3(next() - 0.5, next() - 0.5, next() - 0.5) +
                             glm::dvec3(i < 1000 ? 0.1 * i : 0.0);
        const glm::dvec3 h = scale * 1e-3 * glm::dvec3(next(), next(), next());
        items.push_back({c - h, c + h, c, i});
    }
    const std::vector<BvhBuildItem> original = items;
    const std::vector<BvhNode<double>> nodes = build_bvh_nodes<double>(items);
    ASSERT_FALSE(nodes.empty());
    size_t checked = 0, inexact = 0;
    // Walk down: each leaf's items lie in every ancestor's box.
    std::vector<std::pair<uint32_t, std::vector<uint32_t>>> stack{{0u, {}}};
    while (!stack.empty()) {
        auto [i, ancestors] = stack.back();
        stack.pop_back();
        ancestors.push_back(i);
        const BvhNode<double>& n = nodes[i];
        if (n.count == 0) {
            stack.push_back({i + 1, ancestors});
            stack.push_back({n.offset, ancestors});
            continue;
        }
        for (uint32_t k = n.offset; k < n.offset + n.count; ++k) {
            const BvhBuildItem& it = items[k];
            for (uint32_t a : ancestors)
                for (int ax = 0; ax < 3; ++ax) {
                    ASSERT_LE(double(nodes[a].lo[ax]), it.lo[ax]) << "item " << it.source;
                    ASSERT_GE(double(nodes[a].hi[ax]), it.hi[ax]) << "item " << it.source;
                }
            inexact += double(float(it.lo.x)) != it.lo.x;
            ++checked;
        }
    }
    EXPECT_EQ(checked, original.size());
    EXPECT_GT(inexact, 2000u);  // the bounds really were rounded
}

// Shared vertices are stored once: a closed mesh costs its vertices plus 20 bytes a triangle.
TEST(Bvh, MeshVerticesAreShared) {
    const Torus a(64, 32, glm::dvec3(0, 0, -4));
    const Bvh<float> bvh({{a.positions, a.triangles, 0}}, glm::dvec3(0));
    EXPECT_LE(bvh.triangles().bytes(),
              a.positions.size() * sizeof(vec3t<float>) + 20 * bvh.triangles().size());
}

}  // namespace
}  // namespace shadeval
