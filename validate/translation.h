// The report's translation record of one renderer: how the exporter mapped the scene's
// materials and lights (exporters/pov, exporters/blender give it as data); null for the
// reference and the baseline, which translate nothing.
#pragma once

#include <nlohmann/json.hpp>

#include "core/renderer_id.h"
#include "scene/scene.h"

namespace shadeval {

nlohmann::json translation_record(RendererId renderer, const Scene& scene);

}  // namespace shadeval
