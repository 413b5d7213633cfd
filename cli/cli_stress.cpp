// `shadeval stress --out DIR`: the seeded stress run (reference/stress/stress.h), optionally over
// given scene files too, plus the adversarial subset rendered by POV-Ray and Blender.
// Writes DIR/stress.json and DIR/index.html; exit 0 when every stated bound holds, 1 when
// one fails (named on stderr), 3 when an external renderer is missing or failed, 2 on usage.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "cli/cli.h"
#include "compare/masks.h"
#include "compare/metrics.h"
#include "core/exit_codes.h"
#include "core/image_io.h"
#include "exporters/common/external.h"
#include "reference/render.h"
#include "reference/stress/stress.h"
#include "scene/loader.h"
#include "validate/differences.h"
#include "validate/gate.h"
#include "validate/renderers.h"

namespace shadeval {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct StressArgs {
    std::string out;
    std::vector<std::string> scenes;
    uint64_t seed = kStressDefaultSeed;
    double scale = 1.0;
    std::string renderers = "reference,povray,blender";
    std::string povray = "povray";
    std::string blender = "blender";
    double timeout = 600.0;
    int threads = 0;
    const CLI::App* cmd = nullptr;  // to ask which options were given
};

// The suite's interior tolerance (validate): beyond it, the renderer "breaks" on the scene.
constexpr double kExternalTolerance = 1e-4;

RgbImage as_rgb(const RenderResult& r) {
    return {r.width, r.height, r.rgb};
}

// One renderer over the adversarial subset; `failed` is set when it is missing or fails.
json run_external(const std::string& name, const StressArgs& a, bool& failed) {
    ExternalOptions opt;
    opt.povray = a.povray;
    opt.blender = a.blender;
    opt.timeout_seconds = a.timeout;
    opt.threads = a.threads;
    json scenes = json::array();
    for (const Scene& scene : stress_external_scenes()) {
        RenderOptions ro;
        ro.threads = a.threads;
        const RenderResult ref = render(scene, ro);
        const ExternalRender ext = render_external(*parse_renderer(name), scene, opt);
        json s = {{"scene", scene.name}, {"what", scene.description}};
        json diffs = json::array();
        for (const auto& d : ext.differences) diffs.push_back(d.id);
        s["differences"] = diffs;
        s["wall_seconds"] = ext.wall_seconds;
        if (ext.exit_code != kExitOk) {
            failed = true;
            std::fprintf(stderr, "shadeval stress: %s on %s: %s\n", name.c_str(),
                         scene.name.c_str(), ext.error.c_str());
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
        const RgbImage ref_rgb = as_rgb(ref);
        const PointwiseStats st =
            pointwise(ref_rgb, ext.image, &masks.interior, kExternalTolerance);
        // The same verdict as validate: over the gate only inside a scoped difference's
        // region and by its predicted size.
        ScopeInputs in{&scene, name, &ref_rgb, a.threads};
        std::vector<ScopedDifference> scoped = scope_differences(in, ext.differences);
        const Verdict v = judge(ref_rgb, ext.image, masks.interior, gate_for(scene, name), scoped);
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

// Scene files: float and double renders must be finite; float against double on interior
// pixels where both see the same object and shadows.
json run_scene_file(const fs::path& file, int threads, bool& bad_input, uint64_t& nonfinite) {
    LoadResult loaded = load_scene_file(file);
    if (!loaded) {
        std::fprintf(stderr, "%s\n", loaded.error.c_str());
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
    const PointwiseStats st = pointwise(as_rgb(rd), as_rgb(rf), &same, kExternalTolerance);
    return {{"file", file.string()},
            {"name", s.name},
            {"nan", nan},
            {"inf", inf},
            {"interior_pixels", st.pixels},
            {"float_vs_double_max_interior_error", st.max_abs},
            {"interior_pixels_flipped", flipped}};
}

int run_stress_command(const StressArgs& a) {
    std::vector<std::string> renderers;
    {
        std::stringstream ss(a.renderers);
        std::string r;
        while (std::getline(ss, r, ','))
            if (!r.empty()) {
                if (r != "reference" && r != "povray" && r != "blender") {
                    std::fprintf(stderr,
                                 "shadeval stress: unknown renderer '%s' (expected reference, "
                                 "povray, blender)\n",
                                 r.c_str());
                    return kExitUsageOrInput;
                }
                renderers.push_back(r);
            }
    }
    {
        const auto has = [&](const char* r) {
            return std::find(renderers.begin(), renderers.end(), r) != renderers.end();
        };
        std::string e = check_threads(a.threads);
        if (e.empty()) e = check_timeout(a.timeout);
        if (e.empty() && given(a.cmd, "--povray") && !has("povray"))
            e = "--povray does not apply: povray is not in --renderers";
        if (e.empty() && given(a.cmd, "--blender") && !has("blender"))
            e = "--blender does not apply: blender is not in --renderers";
        if (e.empty() && given(a.cmd, "--timeout") && !has("povray") && !has("blender"))
            e = "--timeout does not apply: no external renderer in --renderers";
        if (!e.empty()) {
            std::fprintf(stderr, "shadeval stress: %s\n", e.c_str());
            return kExitUsageOrInput;
        }
    }
    if (!(a.scale > 0) || !std::isfinite(a.scale)) {
        std::fprintf(stderr, "shadeval stress: --scale must be > 0, got %g\n", a.scale);
        return kExitUsageOrInput;
    }
    std::error_code ec;
    fs::create_directories(a.out, ec);
    if (ec) {
        std::fprintf(stderr, "shadeval stress: %s: cannot create the folder: %s\n", a.out.c_str(),
                     ec.message().c_str());
        return kExitUsageOrInput;
    }

    const auto start = std::chrono::steady_clock::now();
    StressOptions opt;
    opt.seed = a.seed;
    opt.scale = a.scale;
    opt.threads = a.threads;
    StressReport report = run_stress(opt);
    json& j = report.json;

    bool bad_input = false;
    uint64_t nonfinite = 0;
    if (!a.scenes.empty()) {
        json files = json::array();
        for (const auto& f : a.scenes)
            files.push_back(run_scene_file(f, a.threads, bad_input, nonfinite));
        j["scene_files"] = files;
        const bool ok = nonfinite == 0;
        report.bounds.push_back({"scene_files.nan_inf", double(nonfinite), 0, ok,
                                 "NaN/Inf in float or double renders of the given scenes"});
        j["bounds"].push_back({{"name", "scene_files.nan_inf"},
                               {"value", double(nonfinite)},
                               {"limit", 0},
                               {"pass", ok},
                               {"what", "NaN/Inf in float or double renders of the given scenes"}});
        j["pass"] = report.all_pass();
    }

    bool external_failed = false;
    for (const auto& r : renderers)
        if (r != "reference") j["external"][r] = run_external(r, a, external_failed);
    j["wall_seconds"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    const fs::path out(a.out);
    if (auto e = write_text_atomically(out / "stress.json", j.dump(2) + "\n"); !e.empty()) {
        std::fprintf(stderr, "shadeval stress: %s\n", e.c_str());
        return kExitUsageOrInput;
    }
    if (auto e = write_text_atomically(out / "index.html", stress_html(j)); !e.empty()) {
        std::fprintf(stderr, "shadeval stress: %s\n", e.c_str());
        return kExitUsageOrInput;
    }

    int code = kExitOk;
    for (const auto& b : report.bounds)
        if (!b.pass) {
            std::fprintf(stderr, "shadeval stress: bound failed: %s = %g (limit %g): %s\n",
                         b.name.c_str(), b.value, b.limit, b.what.c_str());
            code = kExitComparisonFailed;
        }
    if (external_failed) code = worst_exit(code, kExitRendererFailed);
    if (bad_input) code = worst_exit(code, kExitUsageOrInput);
    std::printf("stress: %llu cases, nan %llu, inf %llu, acne fraction %g, %s -> %s\n",
                (unsigned long long)j["cases"].get<uint64_t>(),
                (unsigned long long)j["nan"].get<uint64_t>(),
                (unsigned long long)j["inf"].get<uint64_t>(), j["acne_fraction"].get<double>(),
                code == kExitOk ? "PASS" : "FAIL", (out / "index.html").string().c_str());
    return code;
}

}  // namespace

Command add_stress_command(CLI::App& app) {
    auto args = std::make_shared<StressArgs>();
    CLI::App* cmd = app.add_subcommand(
        "stress",
        "Seeded adversarial and random cases (shading, geometry, shadows, precision, the notes' "
        "claims); writes DIR/stress.json and DIR/index.html");
    cmd->add_option("scenes", args->scenes,
                    "Scene files also rendered in float and double (finite, float vs double)");
    cmd->add_option("--out", args->out, "Output folder")->required();
    cmd->add_option("--seed", args->seed, "Seed of every generator")->capture_default_str();
    cmd->add_option("--scale", args->scale, "Multiplies every case count (0.01 for tests)")
        ->capture_default_str();
    cmd->add_option("--renderers", args->renderers,
                    "Comma-separated: reference (always run), povray, blender")
        ->capture_default_str();
    add_external_renderer_options(cmd, args->povray, args->blender, args->timeout,
                                  /*readable_checks=*/true);
    cmd->add_option("--threads", args->threads, "Worker threads (0: all cores)")
        ->capture_default_str();
    args->cmd = cmd;
    return [args] { return run_stress_command(*args); };
}

}  // namespace shadeval
