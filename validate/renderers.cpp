#include "validate/renderers.h"

#include <algorithm>
#include <cassert>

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

PovScaleHint pov_scale_hint(const Scene& scene, int threads, std::optional<int> sample_grid_k) {
    PovScaleHint hint;
    const RenderResult r = render(scene, float_one_sample(threads));
    for (size_t i = 0; i < r.aux.id.size(); ++i) {
        double& into = r.aux.id[i] == kNoObject ? hint.background_max : hint.surface_max;
        for (size_t c = 0; c < 3; ++c) into = std::max(into, double(r.rgb[i * 3 + c]));
    }
    if (sample_grid_k && pov::needs_sample_maximum(scene)) {
        Scene samples = scene;
        samples.image.width *= *sample_grid_k;
        samples.image.height *= *sample_grid_k;
        samples.image.k = 1;
        const RenderResult s = render(samples, float_one_sample(0));
        for (float v : s.rgb) hint.sample_max = std::max(hint.sample_max, double(v));
    }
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
        case RendererId::Povray: {
            // The sample-grid maximum only serves the hand files of a --keep folder.
            const int k = options.grid_k.value_or(scene.image.k);
            const std::optional<int> grid =
                options.keep_dir.empty() ? std::nullopt : std::optional<int>(k);
            return render_povray(scene, options, pov_scale_hint(scene, options.threads, grid));
        }
        case RendererId::Blender:
            return render_blender(scene, options, false);
        case RendererId::BlenderPhysical: {
            ExternalRender r = render_blender(scene, options, true);
            if (r.exit_code == 0) add_highlight_measurement(scene, options.grid_k, r);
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
            return export_povray(scene, dir, pov_scale_hint(scene, 0, scene.image.k));
        case RendererId::Blender:
            return export_blender(scene, dir);
        case RendererId::BlenderPhysical:
        case RendererId::Reference:
            break;
    }
    return fmt::format("export: no exporter for {}", renderer_name(id));
}

}  // namespace shadeval
