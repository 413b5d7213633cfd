// `shadeval render --renderer blender|blender-physical`: export, run Blender headless, read
// the EXR back.
#include <algorithm>
#include <chrono>
#include <regex>

#include <fmt/format.h>

#include "core/exit_codes.h"
#include "core/image_io.h"
#include "core/process.h"
#include "exporters/blender/blender_export.h"
#include "exporters/blender/blender_server.h"
#include "exporters/common/external.h"
#include "exporters/common/job_dir.h"
#include "exporters/common/log_timing.h"
#include "exporters/common/readback.h"

namespace shadeval {

namespace fs = std::filesystem;

namespace {

// What the matched mode cannot make exact, and what the physical mode changes by design.
std::vector<ModelDifference> model_differences(const Scene& scene, bool physical) {
    std::vector<ModelDifference> out;
    if (!physical) {
        out.push_back({"blender-float32",
                       "Cycles intersects and shades in float32 (geometry recentred on the eye "
                       "in double first); expected error ~1e-5 on interior pixels"});
        return out;
    }
    bool phong = false, fresnel = false, specular = false;
    for (const Material& m : scene.materials) {
        phong |= m.specular == SpecularModel::Phong && m.ks > 0.0;
        fresnel |= m.fresnel != FresnelModel::None && m.ks > 0.0;
        specular |= m.ks > 0.0;
    }
    if (specular)
        out.push_back({"glossy-ggx-lobe",
                       "specular is Cycles' Glossy BSDF (GGX, energy-normalised microfacet lobe, "
                       "roughness (2/(n+2))^(1/4)) instead of ks*cos^n: the highlight's peak "
                       "height, width and total energy differ"});
    if (phong)
        out.push_back({"phong-as-blinn-4n",
                       "a Phong (R.V)^n lobe is rendered as a Blinn-equivalent lobe of exponent "
                       "4n: the highlight's shape and position differ away from the mirror "
                       "configuration"});
    if (fresnel)
        out.push_back({"fresnel-view-angle",
                       "Fresnel is the Fresnel node (dielectric, at the viewing angle) times the "
                       "Glossy colour, not W(theta) at the light's incidence angle"});
    for (const Light& l : scene.lights)
        if (l.type == LightType::Point && l.falloff == Falloff::None) {
            out.push_back({"point-light-inverse-square",
                           "falloff none is not physical: the point light is inverse-square, "
                           "matched to I at the camera's look_at distance"});
            break;
        }
    const bool inside =
        std::any_of(scene.objects.begin(), scene.objects.end(), [&](const Object& o) {
            const Sphere* s = std::get_if<Sphere>(&o.shape);
            return s != nullptr && blender::camera_inside(*s, scene.camera);
        });
    if (inside)
        out.push_back({"inside-sphere-facets",
                       "a sphere the camera is inside is a 512 x 256 flat-shaded UV-sphere mesh "
                       "(Cycles culls a point-cloud sphere's back faces); only matched mode "
                       "corrects it to the exact sphere in nodes"});
    if (scene.lights.size() > 1)
        out.push_back({"sampled-lights",
                       "Cycles picks one light per sample: several lights add Monte Carlo "
                       "noise"});
    return out;
}

// The script prints "shadeval: NAME MODE: render X s, total Y s".
double render_seconds_from_log(const fs::path& log) {
    static const std::regex line(R"(shadeval: \S+ \S+: render ([0-9.]+) s)");
    return seconds_from_log(log, line);
}

ExternalRender fail(ExternalRender r, int code, std::string error) {
    r.exit_code = code;
    r.error = std::move(error);
    return r;
}

}  // namespace

std::vector<std::string> blender::physical_sampling(int k, std::optional<int> samples) {
    // A fixed count when asked for one (the bench's points): every pixel gets it.
    if (samples) return {"--samples", std::to_string(*samples)};
    // The noise target: Cycles samples a pixel until its noise estimate is under the
    // threshold, checking every 16 samples after the first kPhysicalMinSamples; the cap is
    // about 128 samples per output pixel (the k x k grid already supplies k^2 of them).
    const int cap = std::max(16, (128 + k * k - 1) / (k * k));
    return {"--samples",
            std::to_string(cap),
            "--adaptive-threshold",
            fmt::format("{}", kPhysicalNoiseThreshold),
            "--min-samples",
            std::to_string(std::min(cap, kPhysicalMinSamples))};
}

namespace {

// The one-shot path: a Blender process of its own for this render.
ExternalRender render_one_shot(const Scene& scene, const ExternalOptions& options, int k,
                               bool physical, const std::vector<std::string>& mode_args,
                               ExternalRender r) {
    JobDir dir;
    if (auto err = dir.open(options.keep_dir, "blender"); !err.empty())
        return fail(r, kJobDirExit, err);

    const std::string exr_name = scene.name + (physical ? ".physical.exr" : ".matched.exr");
    const std::string log_name = scene.name + ".blender.log";
    const fs::path script = dir.path() / (scene.name + ".py");
    const fs::path exr = dir.path() / exr_name;
    if (auto err = write_text_atomically(script, blender::script_text(scene, k)); !err.empty())
        return fail(r, kJobDirExit, err);
    if (auto err = dir.remove_outputs({log_name, exr_name}); !err.empty())
        return fail(r, kJobDirExit, err);
    // -t and --python-exit-code must come before -P: flags after it are not seen in time.
    std::vector<std::string> argv = {options.blender,      "-b", "--factory-startup",
                                     "-noaudio",           "-t", std::to_string(options.threads),
                                     "--python-exit-code", "1",  "-P",
                                     script.string(),      "--", "--output",
                                     exr.string()};
    argv.insert(argv.end(), mode_args.begin(), mode_args.end());
    const fs::path log = dir.path() / log_name;
    std::string tmp_env;
    if (auto err = job_tmpdir(dir.path(), tmp_env); !err.empty()) return fail(r, kJobDirExit, err);
    const ProcessResult run =
        run_process(argv, dir.path(), log, options.timeout_seconds, 15, {tmp_env});
    if (!run.start_error.empty())
        return fail(r, kExitRendererFailed,
                    fmt::format("--blender {}: {}", options.blender, run.start_error));
    if (!run.ok()) return fail(r, kExitRendererFailed, run.describe("blender"));

    // Exit 0 proves nothing: the image must be there, whole, of the scene's size and finite.
    if (auto err = read_render_back(exr, scene.image.width, scene.image.height, r.image);
        !err.empty())
        return fail(r, kExitRendererFailed,
                    "blender exited 0 but " + err +
                        (run.log_tail.empty() ? std::string() : ":\n" + run.log_tail));
    r.trace_seconds = render_seconds_from_log(log);
    return r;
}

}  // namespace

ExternalRender render_blender(const Scene& scene, const ExternalOptions& options, bool physical) {
    const auto start = std::chrono::steady_clock::now();
    ExternalRender r;
    r.differences = model_differences(scene, physical);
    const int k = options.grid_k.value_or(scene.image.k);
    if (auto e = check_external_size(scene, k, physical ? "blender-physical" : "blender");
        !e.empty())
        return fail(r, kExitUsageOrInput, e);
    if (auto e = executable_problem("--blender", options.blender, "blender"); !e.empty())
        return fail(r, kExitRendererFailed, e);
    std::vector<std::string> mode_args = {"--mode", physical ? "physical" : "matched"};
    if (physical)
        for (auto& a : blender::physical_sampling(k, options.samples)) mode_args.push_back(a);

    if (options.blender_server != nullptr && options.keep_dir.empty()) {
        BlenderJob job;
        job.name = scene.name;
        job.scene = blender::scene_json(scene, k);
        job.args = mode_args;
        job.width = scene.image.width;
        job.height = scene.image.height;
        job.timeout_seconds = options.timeout_seconds;
        BlenderJobResult j = options.blender_server->render(options.blender, options.threads, job);
        if (j.exit_code != kExitOk) return fail(r, j.exit_code, std::move(j.error));
        r.image = std::move(j.image);
        r.trace_seconds = j.render_seconds;
    } else {
        r = render_one_shot(scene, options, k, physical, mode_args, std::move(r));
        if (r.exit_code != kExitOk) return r;
    }
    r.wall_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
}

}  // namespace shadeval
