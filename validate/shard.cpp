#include "validate/shard.h"

#include <algorithm>
#include <numeric>

#include <fmt/format.h>

#include "core/hash.h"

namespace shadeval {

std::string parse_shard(const std::string& text, int& k, int& n) {
    const size_t slash = text.find('/');
    auto number = [](const std::string& s, int& v) {
        if (s.empty() || s.size() > 6 || s.find_first_not_of("0123456789") != std::string::npos)
            return false;
        v = std::stoi(s);
        return true;
    };
    int kk = 0, nn = 0;
    if (slash == std::string::npos || !number(text.substr(0, slash), kk) ||
        !number(text.substr(slash + 1), nn))
        return fmt::format("--shard must be K/N (e.g. 0/4), got '{}'", text);
    if (nn < 1 || kk >= nn)
        return fmt::format("--shard must be K/N with 0 <= K < N, got {}/{}", kk, nn);
    k = kk;
    n = nn;
    return {};
}

double predicted_cost(const Scene* scene, RendererId id) {
    // Rough guesses, not fitted to measurements: seconds of start-up, and seconds per
    // pixel-sample-light. Only their ratios matter to the split (docs/distributed.md).
    struct Rate {
        double start, per_sample;
    };
    auto rate = [](RendererId r) -> Rate {
        switch (r) {
            case RendererId::Reference:
                return {0.01, 2e-7};
            case RendererId::Povray:
                return {0.3, 3e-7};
            case RendererId::Blender:
                return {3.0, 2e-6};
            case RendererId::BlenderPhysical:
                return {4.0, 2e-5};
        }
        return {1.0, 1e-6};
    };
    if (scene == nullptr) return 0.01;
    const double work = double(scene->image.width) * double(scene->image.height) *
                        double(scene->image.samples_per_pixel()) * double(1 + scene->lights.size());
    auto cost = [&](RendererId r) { return rate(r).start + rate(r).per_sample * work; };
    return id == RendererId::Reference ? cost(id) : cost(id) + cost(RendererId::Reference);
}

ShardPlan plan_shards(const std::vector<std::filesystem::path>& files,
                      const std::vector<const Scene*>& scenes,
                      const std::vector<RendererId>& renderers, int n) {
    ShardPlan plan;
    plan.n = std::max(1, n);
    plan.load.assign(size_t(plan.n), 0.0);
    std::vector<RendererId> order = {RendererId::Reference};
    for (const RendererId id : renderers)
        if (id != RendererId::Reference) order.push_back(id);
    for (size_t s = 0; s < files.size(); ++s)
        for (const RendererId id : order)
            plan.jobs.push_back({s, id, predicted_cost(scenes[s], id), 0});
    std::vector<size_t> by_cost(plan.jobs.size());
    std::iota(by_cost.begin(), by_cost.end(), size_t(0));
    std::stable_sort(by_cost.begin(), by_cost.end(),
                     [&](size_t a, size_t b) { return plan.jobs[a].cost > plan.jobs[b].cost; });
    for (const size_t j : by_cost) {
        const auto least = std::min_element(plan.load.begin(), plan.load.end());
        plan.jobs[j].shard = int(least - plan.load.begin());
        *least += plan.jobs[j].cost;
    }
    Hash h;
    h.add("shadeval-shard-plan/1");
    h.add(std::to_string(plan.n));
    for (const auto& j : plan.jobs) {
        h.add(files[j.scene].string());
        h.add(std::string(renderer_name(j.renderer)));
        h.add(std::to_string(j.shard));
    }
    plan.hash = h.hex();
    return plan;
}

}  // namespace shadeval
