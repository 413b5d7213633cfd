// PrimaryCull's block lists (reference/detail/primary_cull.h) must give each lanes batch
// exactly the candidates that narrowing a walk of the object BVH gives: the same spheres and
// boxes, the same groups of lanes per entry, the same flags. Checked block by block on random
// crowds (objects on block edges, larger than the image, around and behind the eye, and a
// triangle), both cameras, image sizes that are not a multiple of the block, near and far
// from the origin, in both precisions; and a crowd whose lists would pass the budget must
// get none.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include "reference/detail/intersect.h"
#include "reference/detail/prepared.h"
#include "reference/detail/primary_cull.h"
#include "reference/plan.h"
#include "reference/render.h"
#include "scene/loader.h"
#include "tests/seeded_uniform.h"

namespace shadeval {
namespace {

constexpr int kCullBlock = 4;  // render.cpp's kBlock: 4 x 4 = kLanes pixels a batch

using CullUniform = test::SeededUniform;

Scene cull_scene(const std::string& json) {
    LoadResult r = load_scene_text(json, "cull.json");
    EXPECT_TRUE(r.scene.has_value()) << r.error;
    return r.scene ? *r.scene : Scene{};
}

// A crowd of `count` spheres and boxes around the look-at point (offset o): mostly small,
// every seventh large, a few around or behind the eye, a quarter in a column along the view
// (blocks that meet more than kListAtMost of them walk the BVH).
std::string crowd_json(CullUniform& u, int count, double o, bool ortho, int width, int height) {
    std::string objects = fmt::format(
        R"({{"type": "plane", "point": [{}, {}, {}], "normal": [0, 1, 0], "material": "m"}})", o,
        o - 2, o);
    for (int i = 0; i < count; ++i) {
        double x = u(-4, 4), y = u(-1.5, 1.5), z = u(-4, 2);
        const double r = i % 7 == 0 ? u(0.5, 2.5) : u(0.005, 0.2);
        if (i % 23 == 0) x = u(-0.3, 0.3), y = 1.0 + u(-0.3, 0.3), z = 6.0 + u(-1, 2);  // eye
        if (i % 4 == 1) x = u(-0.4, 0.4), y = u(-0.3, 0.3);  // a column down the view: deep
        if (i % 2)
            objects += fmt::format(
                R"(, {{"type": "sphere", "center": [{}, {}, {}], "radius": {}, "material": "m"}})",
                o + x, o + y, o + z, r);
        else
            objects += fmt::format(
                R"(, {{"type": "box", "min": [{}, {}, {}], "max": [{}, {}, {}], "material": "m"}})",
                o + x, o + y, o + z, o + x + r, o + y + 2 * r, o + z + r);
    }
    objects += fmt::format(  // a triangle over part of the image: the BVH flag varies
        R"(, {{"type": "mesh", "material": "m", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
              "triangles": [[0, 1, 2]], "transform": {{"translate": [{}, {}, {}]}}}})",
        o + 0.7, o + 0.2, o - 0.5);
    const std::string lens =
        ortho ? R"("type": "orthographic", "height": 6)" : R"("type": "perspective", "fov_y": 55)";
    return fmt::format(R"({{"format": "shadeval-scene/1", "name": "cull",
      "image": {{"width": {}, "height": {}}},
      "camera": {{{}, "position": [{}, {}, {}], "look_at": [{}, {}, {}]}},
      "lights": [{{"type": "directional", "direction": [-1, -2, -0.5]}}],
      "materials": {{"m": {{"kd": 0.6}}}},
      "objects": [{}]}})",
                       width, height, lens, o + 0.3, o + 1.0, o + 6.0, o, o, o, objects);
}

// A candidate list's boxes with their groups, by box.
std::vector<std::pair<uint32_t, uint8_t>> box_pairs(const detail::Candidates& c) {
    std::vector<std::pair<uint32_t, uint8_t>> out;
    for (size_t k = 0; k < c.boxes.size(); ++k)
        out.emplace_back(c.boxes[k], c.box_groups.empty() ? uint8_t(0xff) : c.box_groups[k]);
    std::sort(out.begin(), out.end());
    return out;
}

// A candidate list's spheres with their groups, by sphere.
std::vector<std::pair<uint32_t, uint8_t>> sphere_pairs(const detail::Candidates& c) {
    std::vector<std::pair<uint32_t, uint8_t>> out;
    for (size_t k = 0; k < c.spheres.size(); ++k)
        out.emplace_back(c.spheres[k],
                         c.sphere_groups.empty() ? uint8_t(0xff) : c.sphere_groups[k]);
    std::sort(out.begin(), out.end());
    return out;
}

// Every sample's ray that meets a listed sphere or box meets it at t >= its near depth (the
// lanes end a list there), and the lists come nearest first. Returns the crossings checked.
template <typename T>
int expect_near_depths_hold(const detail::Prepared<T>& prep, const CameraRays& rays,
                            const detail::Candidates& c, int n, const double* x, const double* y,
                            const std::string& at) {
    int checked = 0;
    for (size_t k = 1; k < c.spheres.size(); ++k)
        EXPECT_LE(c.sphere_near[c.spheres[k - 1]], c.sphere_near[c.spheres[k]]) << at;
    for (size_t k = 1; k < c.boxes.size(); ++k)
        EXPECT_LE(c.box_near[c.boxes[k - 1]], c.box_near[c.boxes[k]]) << at;
    for (int l = 0; l < n; ++l) {
        const CameraRay w = rays.eye_relative(x[l], y[l]);
        const Ray<T> ray{vec3t<T>(w.origin), vec3t<T>(w.dir)};
        for (uint32_t i : c.spheres) {
            T t0, t1;
            if (!detail::intersect(ray, prep.spheres[i], t0, t1)) continue;
            const T t = t0 > T(0) ? t0 : t1;
            if (!(t > T(0))) continue;
            EXPECT_GE(t, T(c.sphere_near[i])) << at << " sphere " << i;
            ++checked;
        }
        for (uint32_t i : c.boxes) {
            T tn, tf;
            int an, af;
            if (!detail::intersect(ray, prep.boxes[i], tn, tf, an, af)) continue;
            const T t = tn > T(0) ? tn : tf;
            if (!(t > T(0))) continue;
            EXPECT_GE(t, T(c.box_near[i])) << at << " box " << i;
            ++checked;
        }
    }
    return checked;
}

// Every block's batch, as render.cpp's centre_rows lays it out, through block_lanes and
// through the walk of its tile narrowed: the same lists. Returns the blocks compared.
template <typename T>
int expect_blocks_match_walk(const Scene& scene, const std::string& what, int& walked_total) {
    const detail::Prepared<T> prep(scene, make_plan(scene), true);
    const detail::PrimaryCull<T> blocks(scene, prep, true, kCullBlock), walk(scene, prep, true);
    EXPECT_TRUE(blocks.has_blocks()) << what;
    EXPECT_FALSE(walk.has_blocks()) << what;
    if (!blocks.has_blocks()) return 0;
    const int w = scene.image.width, h = scene.image.height;
    const CameraRays rays(scene);
    int compared = 0, with_bvh = 0, walked = 0, crossings = 0;
    detail::Candidates tile, from_walk, from_blocks;
    for (int j0 = 0; j0 < h; j0 += kCullBlock)
        for (int i0 = 0; i0 < w; i0 += kCullBlock) {
            const int j1 = std::min(h, j0 + kCullBlock), i1 = std::min(w, i0 + kCullBlock);
            const int t0 = i0 - i0 % (4 * kCullBlock);
            walk.candidates(t0, std::min(w, t0 + 4 * kCullBlock), j0, j1, tile);
            double x[detail::kLanes], y[detail::kLanes];
            int n = 0;
            for (int j = j0; j < j1; ++j)
                for (int i = i0; i < i1; ++i) x[n] = i + 0.5, y[n++] = j + 0.5;
            walk.narrow_lanes(tile, n, x, y, from_walk);
            blocks.block_lanes(i0 / kCullBlock, j0 / kCullBlock, n, x, y, from_blocks);
            const std::string at = fmt::format("{}: block at ({}, {})", what, i0, j0);
            if (from_blocks.objects) {  // walked (kListAtMost): no lists, the BVH flag as ever
                EXPECT_TRUE(from_blocks.spheres.empty() && from_blocks.boxes.empty()) << at;
                EXPECT_EQ(from_blocks.bvh, from_walk.bvh) << at;
                EXPECT_FALSE(from_walk.spheres.empty() && from_walk.boxes.empty()) << at;
                ++walked;
                continue;
            }
            // A block lists its spheres and boxes nearest the eye first (the walk: by index),
            // each with the same groups: the same (primitive, groups) pairs.
            EXPECT_EQ(sphere_pairs(from_blocks), sphere_pairs(from_walk)) << at;
            EXPECT_EQ(box_pairs(from_blocks), box_pairs(from_walk)) << at;
            EXPECT_TRUE(from_walk.sphere_near == nullptr && from_walk.box_near == nullptr) << at;
            EXPECT_TRUE(from_blocks.sphere_near != nullptr && from_blocks.box_near != nullptr)
                << at;
            crossings += expect_near_depths_hold(prep, rays, from_blocks, n, x, y, at);
            EXPECT_EQ(from_blocks.bvh, from_walk.bvh) << at;
            EXPECT_EQ(from_blocks.objects, from_walk.objects) << at;
            compared += !from_walk.spheres.empty() || !from_walk.boxes.empty();
            with_bvh += from_walk.bvh;
        }
    EXPECT_GT(with_bvh, 0) << what;
    EXPECT_LT(with_bvh, (w / kCullBlock) * (h / kCullBlock)) << what;
    EXPECT_EQ(size_t(walked), blocks.walked_blocks()) << what;
    EXPECT_GT(crossings, 1000) << what;  // the near depths were tested against real hits
    walked_total += walked;
    return compared;
}

TEST(PrimaryCullBlocks, SameCandidatesAsTheWalkOnRandomCrowds) {
    CullUniform u(20261225);
    int compared = 0, walked = 0;
    for (int trial = 0; trial < 8; ++trial) {
        const double offset =
            trial % 4 == 0 ? 0.0 : (trial % 4 == 1 ? 1e4 : (trial % 4 == 2 ? 1e6 : -3e5));
        const bool ortho = trial % 2 == 1;
        const int width = 61 + 7 * trial, height = 45 + 3 * trial;  // not all multiples of 4
        const Scene s = cull_scene(crowd_json(u, 900 + 120 * trial, offset, ortho, width, height));
        const std::string what = fmt::format("trial {} ({}, offset {})", trial,
                                             ortho ? "orthographic" : "perspective", offset);
        compared += expect_blocks_match_walk<double>(s, what + " double", walked);
        compared += expect_blocks_match_walk<float>(s, what + " float", walked);
    }
    EXPECT_GT(compared, 2000);  // blocks with candidates, so the lists were really compared
    EXPECT_GT(walked, 0);       // and some blocks past kListAtMost, that walk instead
}

// `count` spheres that each cover the whole image, at width x height.
Scene covering_spheres(int count, int width, int height) {
    std::string objects;
    for (int i = 0; i < count; ++i)
        objects += fmt::format(
            R"({}{{"type": "sphere", "center": [{}, 0, {}], "radius": 3, "material": "m"}})",
            i ? ", " : "", 0.001 * i, -0.002 * i);
    return cull_scene(fmt::format(R"({{"format": "shadeval-scene/1", "name": "budget",
      "image": {{"width": {}, "height": {}}},
      "camera": {{"type": "perspective", "position": [0, 0, 6], "look_at": [0, 0, 0], "fov_y": 30}},
      "lights": [{{"type": "point", "position": [2, 5, 9]}}],
      "materials": {{"m": {{"kd": 0.6, "ks": 0.3}}}},
      "objects": [{}]}})",
                                  width, height, objects));
}

void expect_lanes_match_one_at_a_time(const Scene& scene) {
    RenderOptions lanes, one_at_a_time;
    lanes.threads = one_at_a_time.threads = 1;
    one_at_a_time.skip.ray_batches = false;
    const RenderResult a = render(scene, lanes), b = render(scene, one_at_a_time);
    EXPECT_EQ(a.rgb, b.rgb);
    EXPECT_EQ(a.aux.id, b.aux.id);
    EXPECT_EQ(a.aux.shadow, b.aux.shadow);
}

// Lists within kListAtMost per block but past kBlockBudget references in all: no block lists,
// and the lanes batches narrow the walk's lists as before, the image still that of one ray at
// a time. 640 x 576 is 23040 blocks: 48 covering spheres make 1.1 million references.
TEST(PrimaryCullBlocks, NoBlockListsPastTheBudget) {
    const Scene over = covering_spheres(48, 640, 576), under = covering_spheres(45, 640, 576);
    const detail::Prepared<double> over_prep(over, make_plan(over), true);
    const detail::Prepared<double> under_prep(under, make_plan(under), true);
    EXPECT_FALSE(detail::PrimaryCull<double>(over, over_prep, true, kCullBlock).has_blocks());
    const detail::PrimaryCull<double> listed(under, under_prep, true, kCullBlock);
    EXPECT_TRUE(listed.has_blocks());
    EXPECT_EQ(listed.walked_blocks(), 0u);
    expect_lanes_match_one_at_a_time(over);
}

// More than kListAtMost primitives over every block: every block walks the object BVH (and
// holds no references, so this is within any budget), the image that of one ray at a time.
TEST(PrimaryCullBlocks, LongListsWalkTheObjectBvh) {
    constexpr int kDeep = int(detail::PrimaryCull<double>::kListAtMost) + 1;
    const Scene deep = covering_spheres(kDeep, 96, 64);
    const detail::Prepared<double> prep(deep, make_plan(deep), true);
    const detail::PrimaryCull<double> cull(deep, prep, true, kCullBlock);
    EXPECT_TRUE(cull.has_blocks());
    EXPECT_EQ(cull.walked_blocks(), size_t(96 / kCullBlock) * size_t(64 / kCullBlock));
    expect_lanes_match_one_at_a_time(deep);
    // A random crowd, some of its blocks walked and most listed.
    CullUniform u(7);
    const Scene mixed = cull_scene(crowd_json(u, 2400, 0.0, false, 96, 72));
    const detail::Prepared<double> mixed_prep(mixed, make_plan(mixed), true);
    const detail::PrimaryCull<double> mixed_cull(mixed, mixed_prep, true, kCullBlock);
    EXPECT_GT(mixed_cull.walked_blocks(), 0u);
    EXPECT_LT(mixed_cull.walked_blocks(), size_t(24 * 18) / 2);
    expect_lanes_match_one_at_a_time(mixed);
}

}  // namespace
}  // namespace shadeval
