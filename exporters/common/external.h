// Rendering a scene with an external renderer (POV-Ray, Blender) and reading its image back,
// so it can be compared pixel by pixel with the reference.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"
#include "scene/scene.h"

namespace shadeval {

class BlenderServer;  // exporters/blender/blender_server.h

// Something the external renderer cannot represent exactly, named so that reports can show
// it (machine-readable `id`, e.g. "fresnel-highlights"; readable `detail`).
// Where it acts and by how much is computed by the validation from the scene and the
// reference (validate/differences.h), except for a difference that acts on every pixel by a
// bound the exporter knows (16-bit quantisation): `global_bound`, a bound on |delta| of each
// value.
struct ModelDifference {
    std::string id;
    std::string detail;
    std::optional<double> global_bound;

    ModelDifference() = default;
    ModelDifference(std::string id_, std::string detail_,
                    std::optional<double> global_bound_ = std::nullopt)
        : id(std::move(id_)), detail(std::move(detail_)), global_bound(global_bound_) {}
};

struct ExternalOptions {
    std::string povray = "povray";  // executable name (found on PATH) or path
    std::string blender = "blender";
    double timeout_seconds = 600.0;
    int threads = 0;                 // 0: all cores
    std::optional<int> grid_k;       // overrides image.samples_per_pixel = k * k
    std::filesystem::path keep_dir;  // where to keep the exported files and logs; empty:
                                     // a temporary folder, removed afterwards
    // POV-Ray: adaptive anti-aliasing (+AM2 +A<threshold> +R<depth>, jitter off) in place of
    // -A, on top of the k x k grid; depth 0: off (-A).
    double pov_aa_threshold = 0.3;
    int pov_aa_depth = 0;
    // Blender physical mode: Cycles samples per rendered pixel of the k-times-larger image,
    // every pixel the same; none: the noise target below, with about 128 samples per output
    // pixel as the cap (exporters/blender/blender_run.cpp physical_sampling).
    std::optional<int> samples;
    // Blender: the run's one Blender process (validate, stress) that renders this job; null:
    // a Blender process of its own for this render.
    BlenderServer* blender_server = nullptr;
};

struct ExternalRender {
    int exit_code = 0;  // core/exit_codes.h: 0 ok, 2 input error, 3 renderer failed
    std::string error;  // "povray not found (install the Debian package povray)", ...
    RgbImage image;     // float RGB, linear, the reference's size
    std::vector<ModelDifference> differences;
    double wall_seconds = 0.0;   // the whole job: export, renderer process(es), read-back
    double trace_seconds = 0.0;  // the renderer's own reported render time, when it has one
};

// What POV-Ray's runner needs from the reference to scale radiance into its 16-bit PNGs.
// The caller supplies it (validate/renderers.h: exporters never run the reference) as two
// questions the runner asks only when it needs the answer: after its input checks pass, and
// the second only for hand-run files (export, or a --keep folder) of a scene where
// pov::needs_sample_maximum holds. Each may render the reference, so neither is asked
// twice.
struct ImageMaxima {
    double surfaces = 0.0, background = 0.0;
};
struct PovScaleHint {
    // The largest value of the reference image (float, one sample per pixel) over surface
    // pixels and over background pixels.
    std::function<ImageMaxima()> image_maxima;
    // The largest value at the sample positions POV-Ray traces at grid k (the k-times-larger
    // image, one ray per pixel centre).
    std::function<double(int k)> sample_maximum;
};

// exporters/pov/
ExternalRender render_povray(const Scene& scene, const ExternalOptions& options,
                             const PovScaleHint& hint);
// exporters/blender/ (physical = false: the matched mode; true: the physical mode)
ExternalRender render_blender(const Scene& scene, const ExternalOptions& options, bool physical);

// `shadeval export`: writes the standalone files into `dir`; returns an error message or "".
std::string export_povray(const Scene& scene, const std::filesystem::path& dir,
                          const PovScaleHint& hint);
std::string export_blender(const Scene& scene, const std::filesystem::path& dir);

}  // namespace shadeval
