// What both renderers' translation records (the report's "how was this scene translated")
// share: the scene's own material, as the spec states it, beside which each renderer lists
// what it was given.
#pragma once

#include <nlohmann/json.hpp>

#include "scene/scene.h"

namespace shadeval {

// [r, g, b]
nlohmann::json rgb_json(const dvec3& v);

// "none", "schlick" or "exact": the scene format's spelling.
const char* fresnel_name(FresnelModel f);

// The material as the scene gives it: color, ka, kd, ks, shininess, specular ("phong" or
// "blinn"), fresnel, and ior when a Fresnel model is on.
nlohmann::json material_spec(const Material& m);

// The light as the scene gives it: type ("point" or "directional"), radiance, shadows, and
// position and falloff (point) or direction (directional).
nlohmann::json light_spec(const Light& l);

}  // namespace shadeval
