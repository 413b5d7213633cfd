// `shadeval render SCENE -o OUT.exr`: the reference image of a scene, plus its aux channels.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include <fmt/format.h>
#include <unistd.h>

#include "exporters/external.h"
#include "reference/cli.h"
#include "reference/exit_codes.h"
#include "reference/image_io.h"
#include "reference/loader.h"
#include "reference/plan.h"
#include "reference/render.h"

namespace shadeval {

namespace {

struct RenderArgs {
    std::string scene;
    std::string out;
    std::string renderer = "reference";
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
    std::vector<double> pov_aa;  // THRESHOLD, DEPTH
    int samples = 0;
};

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
int run_external(const RenderArgs& a, const Scene& scene, std::optional<int> grid_k) {
    ExternalOptions opt;
    opt.povray = a.povray;
    opt.blender = a.blender;
    opt.timeout_seconds = a.timeout;
    opt.threads = a.threads;
    opt.grid_k = grid_k;
    opt.keep_dir = a.keep;
    if (a.pov_aa.size() == 2) {
        opt.pov_aa_threshold = a.pov_aa[0];
        opt.pov_aa_depth = int(a.pov_aa[1]);
    }
    if (a.samples > 0) opt.samples = a.samples;
    const ExternalRender r = a.renderer == "povray"
                                 ? render_povray(scene, opt)
                                 : render_blender(scene, opt, a.renderer == "blender-physical");
    for (const auto& d : r.differences)
        std::fprintf(stderr, "model difference [%s]: %s\n", d.id.c_str(), d.detail.c_str());
    if (r.exit_code != kExitOk) {
        std::fprintf(stderr, "shadeval render: %s\n", r.error.c_str());
        return r.exit_code;
    }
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

int run_render(const RenderArgs& a) {
    if (a.out.empty() && !a.explain) {
        std::fprintf(stderr, "shadeval render: -o OUT.exr is required\n");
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
    if (a.spp > 0) {
        const int k = int(std::lround(std::sqrt(double(a.spp))));
        if (k * k != a.spp || k > kMaxGridK) {
            std::fprintf(stderr,
                         "shadeval render: --spp must be a square number k*k with k <= %d, got "
                         "%d\n",
                         kMaxGridK, a.spp);
            return kExitUsageOrInput;
        }
        opt.grid_k = k;
    } else if (a.adaptive) {
        opt.grid_k = std::max(scene.image.k, 4);  // adaptive needs a grid to refine into
    }

    if (a.renderer != "reference") {
        if (a.out.empty()) {
            std::fprintf(stderr, "shadeval render: -o OUT.exr is required\n");
            return kExitUsageOrInput;
        }
        return run_external(a, scene, opt.grid_k);
    }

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

    WriteRequest req;
    req.exr = a.out;
    req.png_preview = a.png;
    if (auto err = write_render(image, req); !err.empty()) {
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
        ->check(CLI::IsMember({"reference", "povray", "blender", "blender-physical"}))
        ->capture_default_str();
    cmd->add_option("--precision", args->precision, "Arithmetic of the reference renderer")
        ->check(CLI::IsMember({"double", "float"}))
        ->capture_default_str();
    cmd->add_option("--spp", args->spp,
                    "Samples per pixel, a square k*k (overrides image.samples_per_pixel)")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--threads", args->threads, "Worker threads (0: all cores)")
        ->check(CLI::NonNegativeNumber)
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
                    "Value spread that triggers refinement in --adaptive")
        ->check(finite_number(0.0, 1e300))
        ->capture_default_str();
    add_external_renderer_options(cmd, args->povray, args->blender, args->timeout);
    cmd->add_option("--pov-aa", args->pov_aa,
                    "POV-Ray: adaptive anti-aliasing THRESHOLD,DEPTH (+AM2 +A<t> +R<d>) in place "
                    "of -A")
        ->delimiter(',')
        ->expected(2)
        ->check(finite_number(0.0, 1e300));
    cmd->add_option("--samples", args->samples,
                    "Blender physical mode: Cycles samples per rendered pixel (default: about "
                    "128 per output pixel)")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--keep", args->keep,
                    "Keep the exported files and the renderer's log in this folder");
    return [args] { return run_render(*args); };
}

}  // namespace shadeval
