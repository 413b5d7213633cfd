#include "validate/renderers.h"

#include <algorithm>
#include <cassert>
#include <chrono>

#include <fmt/format.h>

#include "compare/highlights.h"
#include "exporters/pov/pov_writer.h"

namespace shadeval {

namespace {

RenderOptions float_one_sample(int threads) {
    RenderOptions opt;
    opt.precision = Precision::Float;
    opt.threads = threads;
    opt.grid_k = 1;
    return opt;
}

// Physical mode: how far its highlights are from the reference's, as numbers.
void add_highlight_measurement(const Scene& scene, std::optional<int> grid_k, ExternalRender& r) {
    RenderOptions opt;
    opt.grid_k = grid_k;
    const auto c =
        compare_highlights(r.image, render(scene, opt), diffuse_reference(scene, grid_k));
    if (!c) return;
    r.differences.push_back(
        {"highlight-measured",
         fmt::format("peak shift {:.2f} px, peak height x{:.3f}, half-peak width x{:.3f}, "
                     "energy x{:.3f} (physical / reference, specular luminance over the ks = 0 "
                     "reference)",
                     c->shift_px, c->peak_ratio, c->width_ratio, c->energy_ratio)});
}

}  // namespace

PovScaleHint pov_scale_hint(const Scene& scene, int threads) {
    PovScaleHint hint;
    hint.image_maxima = [&scene, threads] {
        ImageMaxima m;
        const RenderResult r = render(scene, float_one_sample(threads));
        for (size_t i = 0; i < r.aux.id.size(); ++i) {
            double& into = r.aux.id[i] == kNoObject ? m.background : m.surfaces;
            for (size_t c = 0; c < 3; ++c) into = std::max(into, double(r.rgb[i * 3 + c]));
        }
        return m;
    };
    hint.sample_maximum = [&scene](int k) {
        Scene samples = scene;
        samples.image.width *= k;
        samples.image.height *= k;
        samples.image.k = 1;
        const RenderResult r = render(samples, float_one_sample(0));
        double max = 0.0;
        for (float v : r.rgb) max = std::max(max, double(v));
        return max;
    };
    return hint;
}

RenderResult diffuse_reference(const Scene& scene, std::optional<int> grid_k) {
    Scene copy = scene;
    for (Material& m : copy.materials) m.ks = 0.0;
    RenderOptions opt;
    opt.grid_k = grid_k;
    return render(copy, opt);
}

ExternalRender render_external(RendererId id, const Scene& scene, const ExternalOptions& options) {
    switch (id) {
        case RendererId::Povray:
            return render_povray(scene, options, pov_scale_hint(scene, options.threads));
        case RendererId::Blender:
            return render_blender(scene, options, false);
        case RendererId::BlenderPhysical: {
            // The measurement is part of the job's wall time, as the exporter's own work is.
            const auto start = std::chrono::steady_clock::now();
            ExternalRender r = render_blender(scene, options, true);
            if (r.exit_code == 0) add_highlight_measurement(scene, options.grid_k, r);
            r.wall_seconds =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            return r;
        }
        case RendererId::Reference:
            break;
    }
    assert(false && "render_external: the reference is render()");
    ExternalRender r;
    r.exit_code = 2;
    r.error = "render_external: the reference is not an external renderer";
    return r;
}

std::string export_scene(RendererId id, const Scene& scene, const std::filesystem::path& dir) {
    switch (id) {
        case RendererId::Povray:
            return export_povray(scene, dir, pov_scale_hint(scene, 0));
        case RendererId::Blender:
            return export_blender(scene, dir);
        case RendererId::BlenderPhysical:
        case RendererId::Reference:
            break;
    }
    return fmt::format("export: no exporter for {}", renderer_name(id));
}

}  // namespace shadeval
