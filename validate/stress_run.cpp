// The parts of `shadeval stress` that run more than the reference (validate/stress_run.h).
#include "validate/stress_run.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "compare/masks.h"
#include "compare/metrics.h"
#include "core/exit_codes.h"
#include "exporters/blender/blender_server.h"
#include "reference/render.h"
#include "reference/stress/stress.h"
#include "scene/loader.h"
#include "validate/differences.h"
#include "validate/gate.h"
#include "validate/renderers.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// The suite's interior tolerance (validate): beyond it, the renderer "breaks" on the scene.
constexpr double kExternalTolerance = 1e-4;

}  // namespace

json stress_external(RendererId id, const ExternalOptions& options, const StressWarn& warn,
                     bool& failed) {
    const std::string name(renderer_name(id));
    json scenes = json::array();
    // One Blender process for all the scenes (exporters/blender/blender_server.h).
    BlenderServer blender;
    ExternalOptions opt = options;
    if (runs_blender(id)) opt.blender_server = &blender;
    for (const Scene& scene : stress_external_scenes()) {
        RenderOptions ro;
        ro.threads = opt.threads;
        const RenderResult ref = render(scene, ro);
        const ExternalRender ext = render_external(id, scene, opt);
        json s = {{"scene", scene.name}, {"what", scene.description}};
        json diffs = json::array();
        for (const auto& d : ext.differences) diffs.push_back(d.id);
        s["differences"] = diffs;
        s["wall_seconds"] = ext.wall_seconds;
        if (ext.exit_code != kExitOk) {
            failed = true;
            warn(fmt::format("{} on {}: {}", name, scene.name, ext.error));
            s["status"] = "error";
            s["error"] = ext.error;
            s["exit_code"] = ext.exit_code;
            scenes.push_back(s);
            // A missing executable fails every scene the same way: report it once.
            if (ext.error.find("not found") != std::string::npos)
                return {{"error", ext.error}, {"exit_code", ext.exit_code}, {"scenes", scenes}};
            continue;
        }
        const EdgeMasks masks = edge_masks(ref.aux);
        const RgbImage ref_rgb = static_cast<const RgbImage&>(ref);
        const PointwiseStats st =
            pointwise(ref_rgb, ext.image, &masks.interior, kExternalTolerance);
        // The same verdict as validate: over the gate only inside a scoped difference's
        // region and by its predicted size.
        ScopeInputs in{&scene, id, &ref_rgb, opt.threads};
        std::vector<ScopedDifference> scoped = scope_differences(in, ext.differences);
        const Verdict v = judge(ref_rgb, ext.image, masks.interior, gate_for(scene, id), scoped);
        s["verdict"] = v.status;
        s["verdict_reason"] = v.reason;
        json sized = json::array();
        diffs = json::array();
        for (const auto& d : scoped) {
            if (d.kind == ScopedDifference::Kind::Measurement) continue;
            diffs.push_back(d.id);
            sized.push_back({{"id", d.id},
                             {"pixels", d.pixels},
                             {"explained", d.explained},
                             {"max_error", d.max_error},
                             {"predicted", d.bounded() ? json(d.predicted) : json("unbounded")}});
        }
        s["differences"] = diffs;
        s["scoped_differences"] = sized;
        s["interior_pixels"] = st.pixels;
        s["max_interior_error"] = st.max_abs;
        s["max_interior_rel_error"] = st.max_rel;
        s["fail_fraction"] = st.fail_fraction;
        s["status"] = st.max_rel <= kExternalTolerance ? "agrees" : "breaks";
        scenes.push_back(s);
    }
    return {{"scenes", scenes}};
}

json stress_scene_file(const fs::path& file, int threads, const StressWarn& warn, bool& bad_input,
                       uint64_t& nonfinite) {
    LoadResult loaded = load_scene_file(file);
    if (!loaded) {
        warn(loaded.error);
        bad_input = true;
        return {{"file", file.string()}, {"error", loaded.error}};
    }
    const Scene& s = *loaded.scene;
    RenderOptions d, f;
    d.threads = f.threads = threads;
    f.precision = Precision::Float;
    const RenderResult rd = render(s, d), rf = render(s, f);
    uint64_t nan = 0, inf = 0;
    for (const auto* r : {&rd, &rf})
        for (float x : r->rgb) {
            nan += std::isnan(x) ? 1 : 0;
            inf += std::isinf(x) ? 1 : 0;
        }
    nonfinite += nan + inf;
    const EdgeMasks masks = edge_masks(rd.aux);
    Mask same = masks.interior;
    uint64_t flipped = 0;
    const size_t nc = size_t(rd.aux.shadow_channels);
    for (size_t p = 0; p < same.size(); ++p) {
        if (!same[p]) continue;
        const bool differs = rd.aux.id[p] != rf.aux.id[p] ||
                             !std::equal(rd.aux.shadow.begin() + std::ptrdiff_t(p * nc),
                                         rd.aux.shadow.begin() + std::ptrdiff_t((p + 1) * nc),
                                         rf.aux.shadow.begin() + std::ptrdiff_t(p * nc));
        if (differs) {
            same[p] = 0;
            ++flipped;
        }
    }
    const PointwiseStats st = pointwise(rd, rf, &same, kExternalTolerance);
    return {{"file", file.string()},
            {"name", s.name},
            {"nan", nan},
            {"inf", inf},
            {"interior_pixels", st.pixels},
            {"float_vs_double_max_interior_error", st.max_abs},
            {"interior_pixels_flipped", flipped}};
}

}  // namespace shadeval
