// The shard plan (validate/shard.h) and the names of cache temporaries (validate/cache_store.h).
#include <algorithm>
#include <set>

#include <gtest/gtest.h>

#include "validate/cache_store.h"
#include "validate/shard.h"

namespace shadeval {
namespace {

Scene scene_of(int w, int h, int k, int lights) {
    Scene s;
    s.image.width = w;
    s.image.height = h;
    s.image.k = k;
    s.lights.resize(size_t(lights));
    return s;
}

TEST(ShardPlan, EveryJobOnceBalancedAndDeterministic) {
    std::vector<Scene> scenes;
    std::vector<std::filesystem::path> files;
    for (int i = 0; i < 10; ++i) {
        scenes.push_back(scene_of(64 + 32 * i, 48 + 24 * i, 1 + i % 3, 1 + i % 4));
        files.emplace_back("scenes/s" + std::to_string(i) + ".json");
    }
    std::vector<const Scene*> ptrs;
    for (const auto& s : scenes) ptrs.push_back(&s);
    const std::vector<RendererId> renderers = {RendererId::Reference, RendererId::Povray,
                                               RendererId::Blender};
    const ShardPlan a = plan_shards(files, ptrs, renderers, 3);
    ASSERT_EQ(a.jobs.size(), 30u);
    std::set<std::pair<size_t, RendererId>> seen;
    std::vector<double> load(3, 0.0);
    for (const auto& j : a.jobs) {
        EXPECT_TRUE(seen.insert({j.scene, j.renderer}).second);
        ASSERT_GE(j.shard, 0);
        ASSERT_LT(j.shard, 3);
        load[size_t(j.shard)] += j.cost;
    }
    for (size_t k = 0; k < 3; ++k) EXPECT_NEAR(load[k], a.load[k], 1e-9 * a.load[k]);
    // LPT: the spread is at most the largest job.
    double largest = 0;
    for (const auto& j : a.jobs) largest = std::max(largest, j.cost);
    const auto [lo, hi] = std::minmax_element(a.load.begin(), a.load.end());
    EXPECT_LE(*hi - *lo, largest);
    // The same inputs give the same plan; another scene set or N another hash.
    EXPECT_EQ(plan_shards(files, ptrs, renderers, 3).hash, a.hash);
    EXPECT_NE(plan_shards(files, ptrs, renderers, 4).hash, a.hash);
    files[3] = "scenes/other.json";
    EXPECT_NE(plan_shards(files, ptrs, renderers, 3).hash, a.hash);
}

TEST(ShardPlan, CostGrowsWithPixelsSamplesLights) {
    const Scene small = scene_of(64, 48, 1, 1), wide = scene_of(128, 96, 1, 1),
                grid = scene_of(64, 48, 2, 1), lit = scene_of(64, 48, 1, 3);
    for (const RendererId id : kAllRenderers) {
        EXPECT_GT(predicted_cost(&wide, id), predicted_cost(&small, id));
        EXPECT_GT(predicted_cost(&grid, id), predicted_cost(&small, id));
        EXPECT_GT(predicted_cost(&lit, id), predicted_cost(&small, id));
    }
    EXPECT_GT(predicted_cost(&small, RendererId::BlenderPhysical),
              predicted_cost(&small, RendererId::Povray));
}

TEST(ShardPlan, ParseShard) {
    int k = -1, n = -1;
    EXPECT_EQ(parse_shard("2/5", k, n), "");
    EXPECT_EQ(k, 2);
    EXPECT_EQ(n, 5);
    EXPECT_EQ(parse_shard("5/5", k, n), "--shard must be K/N with 0 <= K < N, got 5/5");
    EXPECT_EQ(parse_shard("0/0", k, n), "--shard must be K/N with 0 <= K < N, got 0/0");
    EXPECT_EQ(parse_shard("x/2", k, n), "--shard must be K/N (e.g. 0/4), got 'x/2'");
    EXPECT_EQ(parse_shard("3", k, n), "--shard must be K/N (e.g. 0/4), got '3'");
    EXPECT_EQ(k, 2);  // unchanged by a refusal
}

TEST(CacheStore, TempOwner) {
    EXPECT_EQ(temp_owner(".image.aux.tmp123-4.exr").pid, 123);
    EXPECT_EQ(temp_owner(".image.aux.tmp123-4.exr").host, "");
    EXPECT_EQ(temp_owner(".stage-node7-99-0-reference-abc").pid, 99);
    EXPECT_EQ(temp_owner(".stage-node7-99-0-reference-abc").host, "node7");
    EXPECT_EQ(temp_owner(".trash-h-5-2-povray-abc").pid, 5);
    EXPECT_EQ(temp_owner("povray-abc").pid, 0);
    EXPECT_EQ(temp_owner("meta.json").pid, 0);
    EXPECT_EQ(temp_owner(".shadeval-lock").pid, 0);
}

}  // namespace
}  // namespace shadeval
