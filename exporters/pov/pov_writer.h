// The POV-Ray 3.7 exporter: a scene as one standalone, commented .pov file (and an .ini), plus
// the model differences POV-Ray cannot represent. It writes text only and parses nothing.
//
// The file renders by hand (`povray NAME.ini`). Two identifiers, each declared with a default
// so that the command line may override them:
//   Shadeval_Scale  every radiance (lights, ambient, background) is multiplied by it; the
//                   runner renders with 1/k and rescales to keep 16-bit precision (the model is
//                   linear in every radiance).
//   Shadeval_Pass   0 (default) renders all lights at once; 1..N renders one light group of
//                   passes() alone. Summing the passes is the scene (needed when lights differ
//                   in `shadows`, since POV-Ray's `shadowless` would also drop highlights).
#pragma once

#include <filesystem>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "exporters/external.h"
#include "reference/scene.h"

namespace shadeval::pov {

// One POV-Ray render: a group of lights that agree in `shadows`; the first pass also carries
// the ambient term and the background.
struct Pass {
    std::vector<int> lights;  // indices into Scene::lights
    bool shadows = true;      // false: every object gets `no_shadow`
    bool ambient = false;     // ambient term and background in this pass
};

// The passes whose sum is the scene: one for the lights with shadows, one for those without
// (either may be absent); a scene without lights gets one pass with the ambient term only.
std::vector<Pass> passes(const Scene& scene);

// Everything in `scene` that POV-Ray 3.7 computes differently from the spec (ids are stable;
// see docs/povray.md). Empty when the export is exact up to POV-Ray's float arithmetic.
std::vector<ModelDifference> model_differences(const Scene& scene);

// Where a directional light's `parallel` source sits: this far from the eye along -direction,
// beyond every finite object (shadow rays to it stop at the projected distance).
double parallel_light_distance(const Scene& scene);

// The fade_distance used for inverse_square lights: fade_power 2 gives
// 2 / (1 + (d/fd)^2) = 2 fd^2 / (fd^2 + d^2); the colour is multiplied by 1 / (2 fd^2), so the
// light falls off as I / (d^2 + fd^2), relative error fd^2 / d^2 against I / d^2.
inline constexpr double kInverseSquareFadeDistance = 1e-5;

// `text` made safe for a `//` comment: control characters (newlines included) and non-ASCII
// bytes become spaces or '?', and comment delimiters are broken up, so no input can end the
// comment and start a directive.
std::string comment_safe(std::string_view text);

// The exported files' stem: the scene's name when it is a valid identifier ([a-z0-9-]+, as
// the loader guarantees), else "scene", so that no name can reach outside the folder.
std::string file_stem(const Scene& scene);

// The .pov text (see the top of this file).
void write(const Scene& scene, std::ostream& out);

// The .ini: image size (times the grid's k), 16-bit linear PNG, no display, one section per
// pass ([pass1], ...) when there is more than one.
void write_ini(const Scene& scene, const std::string& pov_file, std::ostream& out);

}  // namespace shadeval::pov
