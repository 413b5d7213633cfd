// One dispatch over the renderers (core/renderer_id.h): what every command that renders with
// POV-Ray or Blender calls. It adds what only the reference can supply to the exporters'
// jobs: POV-Ray's radiance-scale hint, and physical mode's highlight measurement.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "core/renderer_id.h"
#include "exporters/common/external.h"
#include "reference/render.h"
#include "scene/scene.h"

namespace shadeval {

// POV-Ray's hint: float reference renders of `scene` (which must outlive the hint), at one
// sample per pixel for the image maxima, and at the k-times-larger grid for the sample
// maximum.
PovScaleHint pov_scale_hint(const Scene& scene, int threads);

// The reference of `scene` without its specular terms (every ks = 0), at grid k.
RenderResult diffuse_reference(const Scene& scene, std::optional<int> grid_k);

// Renders `scene` with the external renderer `id` (not RendererId::Reference: that is
// render()). Blender physical adds the "highlight-measured" difference.
ExternalRender render_external(RendererId id, const Scene& scene, const ExternalOptions& options);

// `shadeval export --to povray|blender`: the standalone files in `dir`; "" or the error.
std::string export_scene(RendererId id, const Scene& scene, const std::filesystem::path& dir);

}  // namespace shadeval
