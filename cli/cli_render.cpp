// `shadeval render SCENE -o OUT.exr`: the reference image of a scene, plus its aux channels.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <unistd.h>

#include "cli/cli.h"
#include "core/exit_codes.h"
#include "core/image_io.h"
#include "core/renderer_id.h"
#include "exporters/common/external.h"
#include "reference/plan.h"
#include "reference/render.h"
#include "scene/loader.h"
#include "validate/renderers.h"

namespace shadeval {

namespace fs = std::filesystem;

namespace {

struct RenderArgs {
    std::string scene;
    std::string out;
    std::string renderer = "reference";
    RendererId id = RendererId::Reference;  // `renderer`, checked
    std::string precision = "double";
    int spp = 0;
    int threads = 0;
    std::string png;
    bool explain = false;
    bool adaptive = false;
    double adaptive_threshold = 1.0 / 256.0;
    std::string povray = "povray";
    std::string blender = "blender";
    double timeout = 600.0;
    std::string keep;
    std::string pov_aa;  // THRESHOLD:DEPTH
    double pov_aa_threshold = 0.0;
    int pov_aa_depth = 0;
    int samples = 0;
    const CLI::App* cmd = nullptr;  // to ask which options were given
};

// Options that do not apply to the chosen renderer or mode, and values out of range, are
// usage errors: "" when all is well, else the message.
std::string check_options(RenderArgs& a) {
    a.id = *parse_renderer(a.renderer);  // CLI::IsMember checked the name
    const bool reference = a.id == RendererId::Reference;
    const auto was = [&](const char* name) { return given(a.cmd, name); };
    if (auto e = check_threads(a.threads); !e.empty()) return e;
    if (was("--spp"))
        if (auto e = check_spp(a.spp, kMaxGridK); !e.empty()) return e;
    if (auto e = check_timeout(a.timeout); !e.empty()) return e;
    if (!(a.adaptive_threshold >= 0.0))
        return fmt::format("--adaptive-threshold must be >= 0, got {}", a.adaptive_threshold);
    if (was("--samples") && a.samples < 1)
        return fmt::format("--samples must be >= 1, got {}", a.samples);
    if (reference) {
        const std::pair<const char*, const char*> external_only[] = {
            {"--keep", "povray, blender or blender-physical"},
            {"--timeout", "povray, blender or blender-physical"},
            {"--povray", "povray"},
            {"--pov-aa", "povray"},
            {"--blender", "blender or blender-physical"},
            {"--samples", "blender-physical"}};
        for (const auto& [o, for_whom] : external_only)
            if (was(o))
                return fmt::format(
                    "{} does not apply to the reference renderer (it is for --renderer {})", o,
                    for_whom);
    } else {
        if (a.adaptive)
            return "--adaptive applies to the reference renderer only; " + a.renderer +
                   " renders the full k x k grid (for POV-Ray's adaptive anti-aliasing use "
                   "--pov-aa)";
        if (was("--precision"))
            return "--precision applies to the reference renderer only (" + a.renderer +
                   " computes in its own precision)";
        if (a.explain)
            return "--explain prints the reference renderer's plan; it does not apply to " +
                   a.renderer;
        if (a.id == RendererId::Povray && was("--blender"))
            return "--blender does not apply to --renderer povray";
        if (a.id != RendererId::Povray && was("--povray"))
            return "--povray does not apply to --renderer " + a.renderer;
        if (a.id != RendererId::Povray && was("--pov-aa"))
            return "--pov-aa applies to --renderer povray only";
        if (a.id != RendererId::BlenderPhysical && was("--samples"))
            return "--samples applies to --renderer blender-physical only (Cycles samples)";
    }
    if (was("--adaptive-threshold") && !a.adaptive)
        return "--adaptive-threshold applies only with --adaptive";
    if (!a.png.empty() && a.out.empty())
        return "--png needs -o OUT.exr: with --explain alone nothing is rendered";
    if (!a.png.empty()) {
        // The preview is a PNG beside the EXR, never one of the render's own files.
        const fs::path png = fs::absolute(a.png).lexically_normal();
        if (png.extension() != ".png")
            return fmt::format("--png must name a .png file, got {}", a.png);
        if (png == fs::absolute(a.out).lexically_normal() ||
            png == fs::absolute(aux_path_for(a.out)).lexically_normal())
            return fmt::format("--png {} is one of the render's own files (-o {} and its aux)",
                               a.png, a.out);
    }
    if (was("--pov-aa"))
        if (auto e = parse_pov_aa(a.pov_aa, a.pov_aa_threshold, a.pov_aa_depth); !e.empty())
            return e;
    return {};
}

// Progress on stderr when it is a terminal: a percentage, redrawn at most every 1 %.
class Progress {
  public:
    explicit Progress(bool enabled) : enabled_(enabled) {}
    void operator()(int done, int total) {
        if (!enabled_) return;
        const int pct = int(100LL * done / total);
        std::lock_guard<std::mutex> lock(mutex_);
        if (pct == last_) return;
        last_ = pct;
        std::fprintf(stderr, "\rrendering %3d%%", pct);
        if (done == total) std::fprintf(stderr, "\r              \r");
        std::fflush(stderr);
    }

  private:
    bool enabled_;
    int last_ = -1;
    std::mutex mutex_;
};

// POV-Ray or Blender: export, run headless, read back into OUT.exr (R, G, B float32).
// NaN and Inf values in a render: the spec's pixels are finite, so an image holding them
// (radiance past float32's range) is refused rather than written.
size_t nonfinite_values(const RgbImage& image) {
    return size_t(std::count_if(image.rgb.begin(), image.rgb.end(),
                                [](float v) { return !std::isfinite(v); }));
}

int refuse_nonfinite(const std::string& scene, size_t bad) {
    std::fprintf(stderr,
                 "shadeval render: %s: the render has %zu NaN/Inf values (radiance beyond "
                 "float32's range; lower the lights' intensity): nothing written\n",
                 scene.c_str(), bad);
    return kExitUsageOrInput;
}

int run_external(const RenderArgs& a, const Scene& scene, std::optional<int> grid_k) {
    ExternalOptions opt;
    opt.povray = a.povray;
    opt.blender = a.blender;
    opt.timeout_seconds = a.timeout;
    opt.threads = a.threads;
    opt.grid_k = grid_k;
    opt.keep_dir = a.keep;
    if (a.pov_aa_depth > 0) {
        opt.pov_aa_threshold = a.pov_aa_threshold;
        opt.pov_aa_depth = a.pov_aa_depth;
    }
    if (a.samples > 0) opt.samples = a.samples;
    const ExternalRender r = render_external(a.id, scene, opt);
    for (const auto& d : r.differences)
        std::fprintf(stderr, "model difference [%s]: %s\n", d.id.c_str(), d.detail.c_str());
    if (r.exit_code != kExitOk) {
        std::fprintf(stderr, "shadeval render: %s\n", r.error.c_str());
        return r.exit_code;
    }
    // An external render has no aux file: one beside OUT.exr is an earlier (reference)
    // render's, which `compare` would take as this image's mask. Removed first, so that the
    // new image is never seen beside it.
    const fs::path stale_aux = aux_path_for(a.out);
    std::error_code ec;
    if (fs::is_regular_file(stale_aux, ec)) {
        fs::remove(stale_aux, ec);
        if (ec) {
            std::fprintf(stderr,
                         "shadeval render: cannot remove %s, an earlier render's aux file that "
                         "this %s image has none of: %s\n",
                         stale_aux.c_str(), a.renderer.c_str(), ec.message().c_str());
            return kExitUsageOrInput;
        }
        std::fprintf(stderr,
                     "shadeval render: removed %s (an earlier render's aux file; %s writes "
                     "none)\n",
                     stale_aux.c_str(), a.renderer.c_str());
    }
    if (const size_t bad = nonfinite_values(r.image); bad > 0)
        return refuse_nonfinite(a.scene, bad);
    if (auto err = write_rgb_exr(a.out, r.image); !err.empty()) {
        std::fprintf(stderr, "shadeval render: %s\n", err.c_str());
        return kExitUsageOrInput;
    }
    if (!a.png.empty())
        if (auto err = write_png_preview(a.png, r.image); !err.empty()) {
            std::fprintf(stderr, "shadeval render: %s\n", err.c_str());
            return kExitUsageOrInput;
        }
    std::fprintf(stdout, "%s: %dx%d, %s, %.3f s (renderer's own time %.3f s) -> %s\n",
                 scene.name.c_str(), r.image.width, r.image.height, a.renderer.c_str(),
                 r.wall_seconds, r.trace_seconds, a.out.c_str());
    return kExitOk;
}

int run_render(RenderArgs& a) {
    if (a.out.empty() && !a.explain) {
        std::fprintf(stderr, "shadeval render: -o OUT.exr is required\n");
        return kExitUsageOrInput;
    }
    if (auto e = check_options(a); !e.empty()) {
        std::fprintf(stderr, "shadeval render: %s\n", e.c_str());
        return kExitUsageOrInput;
    }
    LoadResult loaded = load_scene_file(a.scene);
    if (!loaded) {
        std::fprintf(stderr, "%s\n", loaded.error.c_str());
        return kExitUsageOrInput;
    }
    const Scene& scene = *loaded.scene;

    RenderOptions opt;
    opt.precision = a.precision == "float" ? Precision::Float : Precision::Double;
    opt.threads = a.threads;
    opt.adaptive = a.adaptive;
    opt.adaptive_threshold = a.adaptive_threshold;
    if (given(a.cmd, "--spp")) {
        opt.grid_k = int(std::lround(std::sqrt(double(a.spp))));  // a square (check_options)
    } else if (a.adaptive) {
        opt.grid_k = std::max(scene.image.k, 4);  // adaptive needs a grid to refine into
    }

    if (is_external(a.id)) return run_external(a, scene, opt.grid_k);

    if (a.explain) {
        std::fputs(make_plan(scene).explain(scene).c_str(), stdout);
        const int k = opt.grid_k.value_or(scene.image.k);
        std::fprintf(stdout, "  sampling: %d x %d grid per pixel%s; precision %s\n", k, k,
                     a.adaptive ? " where needed (adaptive), else the centre" : "",
                     a.precision.c_str());
        if (a.out.empty()) return kExitOk;
    }

    auto progress = std::make_shared<Progress>(::isatty(2) == 1);
    opt.progress = [progress](int done, int total) { (*progress)(done, total); };
    const auto start = std::chrono::steady_clock::now();
    const RenderResult image = render(scene, opt);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    if (const size_t bad = nonfinite_values(image); bad > 0) return refuse_nonfinite(a.scene, bad);
    WriteRequest req;
    req.exr = a.out;
    req.png_preview = a.png;
    if (auto err = write_render(image, image.aux, req); !err.empty()) {
        std::fprintf(stderr, "shadeval render: %s\n", err.c_str());
        return kExitUsageOrInput;
    }
    std::fprintf(stdout,
                 "%s: %dx%d, %s, %.3f s (render loop %.3f s), %llu primary + %llu shadow rays "
                 "-> %s\n",
                 scene.name.c_str(), image.width, image.height, a.precision.c_str(), seconds,
                 image.stats.loop_seconds, (unsigned long long)image.stats.primary_rays,
                 (unsigned long long)image.stats.shadow_rays, a.out.c_str());
    return kExitOk;
}

}  // namespace

Command add_render_command(CLI::App& app) {
    auto args = std::make_shared<RenderArgs>();
    CLI::App* cmd = app.add_subcommand("render",
                                       "Render a scene to OUT.exr (R, G, B float32, "
                                       "linear) and OUT.aux.exr (edge-mask data)");
    cmd->add_option("scene", args->scene, "Scene file (shadeval-scene/1 JSON)")->required();
    cmd->add_option("-o,--output", args->out, "Output EXR path (OUT.aux.exr is written beside it)")
        ->check([](const std::string& s) {
            return s.size() > 4 && s.substr(s.size() - 4) == ".exr" ? std::string()
                                                                    : "must end in .exr";
        });
    cmd->add_option("--renderer", args->renderer, "Which renderer")
        ->check(CLI::IsMember(renderer_names()))
        ->capture_default_str();
    cmd->add_option("--precision", args->precision, "Arithmetic of the reference renderer")
        ->check(CLI::IsMember({"double", "float"}))
        ->capture_default_str();
    cmd->add_option("--spp", args->spp,
                    "Samples per pixel, a square k*k (overrides image.samples_per_pixel)");
    cmd->add_option("--threads", args->threads, "Worker threads (0: all cores)")
        ->capture_default_str();
    cmd->add_option("--png", args->png, "Also write an sRGB PNG preview here");
    cmd->add_flag("--explain", args->explain,
                  "Print the render plan (what this scene skips, and why); renders too if -o "
                  "is given");
    cmd->add_flag("--adaptive", args->adaptive,
                  "Adaptive supersampling: the k x k grid (--spp, default 16) only where a "
                  "pixel's 3x3 neighbourhood differs in object, triangle or shadows, or spreads "
                  "by more than --adaptive-threshold; elsewhere the pixel centre");
    cmd->add_option("--adaptive-threshold", args->adaptive_threshold,
                    "Value spread that triggers refinement in --adaptive (>= 0)")
        ->check(finite_number(0.0, 1e300))
        ->capture_default_str();
    add_external_renderer_options(cmd, args->povray, args->blender, args->timeout,
                                  /*readable_checks=*/true);
    cmd->add_option("--pov-aa", args->pov_aa,
                    "POV-Ray: adaptive anti-aliasing THRESHOLD:DEPTH (+AM2 +A<t> +R<d>, threshold "
                    "0..3, depth 1..9) in place of -A");
    cmd->add_option("--samples", args->samples,
                    "Blender physical mode: Cycles samples for every rendered pixel (default: "
                    "adaptive sampling to a noise threshold of 0.02, at most about 128 per "
                    "output pixel)");
    cmd->add_option("--keep", args->keep,
                    "Keep the exported files and the renderer's log in this folder");
    args->cmd = cmd;
    return [args] { return run_render(*args); };
}

}  // namespace shadeval
