#include "validate/bench_optimisations.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <string>
#include <variant>
#include <vector>

#include <fmt/format.h>

#include "compare/metrics.h"
#include "reference/plan.h"
#include "reference/render.h"
#include "validate/bench.h"
#include "validate/timing.h"

namespace shadeval {

using json = nlohmann::json;

namespace {

// The skips of make_plan that apply to this scene (against the plan that skips nothing).
std::vector<std::string> applicable_skips(const Scene& scene) {
    const RenderPlan on = make_plan(scene, true), off = make_plan(scene, false);
    std::vector<std::string> out;
    for (size_t i = 0; i < on.lights.size(); ++i) {
        if (!on.lights[i].trace_shadows && off.lights[i].trace_shadows)
            out.push_back(fmt::format("light {}: shadow rays skipped ({})", i, on.lights[i].why));
        if (on.lights[i].constant_half)
            out.push_back(fmt::format("light {}: constant half vector", i));
    }
    for (size_t i = 0; i < on.materials.size(); ++i) {
        if (!on.materials[i].specular)
            out.push_back(
                fmt::format("material '{}': specular skipped (ks = 0)", scene.materials[i].name));
        if (!on.materials[i].fresnel && on.materials[i].specular)
            out.push_back(
                fmt::format("material '{}': fresnel skipped (none)", scene.materials[i].name));
    }
    if (!on.build_bvh) out.push_back("no BVH (no meshes)");
    return out;
}

// One switch of Skips, and what it changes in this scene (empty: it does not apply).
struct SkipSwitch {
    std::string name;
    bool Skips::*member;
    std::vector<std::string> (*applies)(const Scene& scene, const Skips& without);
};

// What `without` (all skips but one) changes against the full plan, in applicable_skips' words.
std::vector<std::string> plan_changes(const Scene& scene, const Skips& without) {
    const RenderPlan on = make_plan(scene, Skips{}), off = make_plan(scene, without);
    std::vector<std::string> out;
    for (size_t i = 0; i < on.lights.size(); ++i) {
        if (on.lights[i].trace_shadows != off.lights[i].trace_shadows)
            out.push_back(fmt::format("light {}: shadow rays skipped ({})", i, on.lights[i].why));
        if (on.lights[i].constant_half != off.lights[i].constant_half)
            out.push_back(fmt::format("light {}: constant half vector", i));
    }
    for (size_t i = 0; i < on.materials.size(); ++i)
        if (on.materials[i].specular != off.materials[i].specular ||
            on.materials[i].fresnel != off.materials[i].fresnel)
            out.push_back(fmt::format("material '{}': {} skipped", scene.materials[i].name,
                                      on.materials[i].specular ? "fresnel" : "specular"));
    if (on.build_bvh != off.build_bvh) out.push_back("no BVH (no meshes)");
    return out;
}

std::vector<std::string> culling_applies(const Scene& scene, const Skips&) {
    for (const auto& o : scene.objects)
        if (!std::holds_alternative<Plane>(o.shape))
            return {
                "primary rays test only the spheres, boxes and BVH their 16-pixel span can hit"};
    return {};
}

std::vector<std::string> lanes_apply(const Scene&, const Skips&) {
    return {
        "primary rays, their hits, (inside one object) their shading and shadow rays 16 at a "
        "time, in SIMD lanes"};
}

std::vector<std::string> grids_apply(const Scene& scene, const Skips&) {
    size_t triangles = 0;
    for (const auto& o : scene.objects)
        if (const auto* m = std::get_if<Mesh>(&o.shape)) triangles += m->triangles.size();
    if (triangles < kTriangleGridMinTriangles) return {};
    return {
        "primary and shadow rays test the triangles of their cell in the camera's and each "
        "light's grid (triangle_grid.h) instead of walking the BVH"};
}

std::vector<std::string> objects_apply(const Scene& scene, const Skips&) {
    if (!make_plan(scene).object_bvh) return {};
    return {fmt::format(
        "primary and shadow rays walk a BVH of the spheres and boxes ({} or more) instead of "
        "testing each",
        kObjectBvhMinPrimitives)};
}

const std::vector<SkipSwitch>& skip_switches() {
    static const std::vector<SkipSwitch> switches = {
        {"shadow rays skipped", &Skips::shadow_rays, plan_changes},
        {"constant half vector", &Skips::constant_half, plan_changes},
        {"material terms skipped", &Skips::material_terms, plan_changes},
        {"no BVH", &Skips::bvh, plan_changes},
        {"primary-ray culling", &Skips::primary_culling, culling_applies},
        {"rays in lanes", &Skips::ray_batches, lanes_apply},
        {"triangle grids", &Skips::triangle_grids, grids_apply},
        {"sphere and box BVH", &Skips::object_bvh, objects_apply}};
    return switches;
}

// In-process timing of render() (set-up included: the BVH skip is set-up time), the two
// option sets alternated, median of `runs` each.
struct AB {
    double a_s, b_s;
    RenderResult a, b;
};
AB time_ab(const Scene& scene, const RenderOptions& a, const RenderOptions& b, int runs) {
    AB out;
    std::vector<double> ta, tb;
    for (int i = 0; i < runs; ++i) {
        auto t0 = std::chrono::steady_clock::now();
        out.a = render(scene, a);
        ta.push_back(seconds_since(t0));
        t0 = std::chrono::steady_clock::now();
        out.b = render(scene, b);
        tb.push_back(seconds_since(t0));
    }
    out.a_s = median(ta);
    out.b_s = median(tb);
    return out;
}

bool same_bits(const RenderResult& a, const RenderResult& b) {
    return a.rgb.size() == b.rgb.size() &&
           std::memcmp(a.rgb.data(), b.rgb.data(), a.rgb.size() * sizeof(float)) == 0;
}

}  // namespace

json bench_optimisations_json(const Scene& scene, const RgbImage& truth, const EdgeMasks& masks,
                              int threads, int runs) {
    json out = json::array();
    RenderOptions base;
    base.threads = threads;
    base.grid_k = 4;  // 16 spp: long enough to time, the bench's middle setting
    // Each skip that applies against the same render with only that skip switched off,
    // then all of them together against the plan that skips nothing.
    auto time_skip = [&](const std::string& name, const RenderOptions& without,
                         const json& details) {
        const AB r = time_ab(scene, without, base, runs);
        const PointwiseStats d = pointwise(r.a, r.b);
        out.push_back({{"name", name},
                       {"skips", details},
                       {"setting", "double 16 spp"},
                       {"time_without_s", r.a_s},
                       {"time_with_s", r.b_s},
                       {"speedup", r.a_s / std::max(1e-9, r.b_s)},
                       {"bit_identical", same_bits(r.a, r.b)},
                       {"max_abs_diff", d.max_abs},
                       {"method", fmt::format("in-process render(), median of {}", runs)}});
    };
    for (const SkipSwitch& sw : skip_switches()) {
        RenderOptions without = base;
        without.skip.*sw.member = false;
        const std::vector<std::string> applies = sw.applies(scene, without.skip);
        if (!applies.empty()) time_skip(sw.name, without, applies);
    }
    const std::vector<std::string> skips = applicable_skips(scene);
    if (!skips.empty()) {
        RenderOptions none = base;
        none.skips = false;
        time_skip("plan skips", none, skips);
    }
    for (int k : {4, 8}) {
        RenderOptions grid = base, adaptive = base;
        grid.grid_k = adaptive.grid_k = k;
        adaptive.adaptive = true;
        const AB r = time_ab(scene, grid, adaptive, runs);
        const RgbImage g = r.a, ad = r.b;
        const BenchErrors eg = bench_errors(truth, g, masks), ea = bench_errors(truth, ad, masks);
        out.push_back({{"name", "adaptive AA"},
                       {"setting", fmt::format("double {} spp", k * k)},
                       {"time_without_s", r.a_s},
                       {"time_with_s", r.b_s},
                       {"speedup", r.a_s / std::max(1e-9, r.b_s)},
                       {"bit_identical", same_bits(r.a, r.b)},
                       {"max_abs_diff", pointwise(g, ad).max_abs},
                       {"max_abs_diff_interior", pointwise(g, ad, &masks.interior).max_abs},
                       {"supersampled_pixels", r.b.stats.supersampled_pixels},
                       {"rmse_without", eg.rmse},
                       {"rmse_with", ea.rmse},
                       {"method", fmt::format("in-process render(), median of {}", runs)}});
    }
    return out;
}

}  // namespace shadeval
