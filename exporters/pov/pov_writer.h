// The POV-Ray 3.7 exporter: a scene as one standalone, commented .pov file (and an .ini), plus
// the model differences POV-Ray cannot represent. It writes text only and parses nothing.
//
// The file renders by hand (`povray DIR/NAME.ini`, from any folder). Two identifiers, each
// declared with a default so that the command line (or the .ini) may override them:
//   Shadeval_Scale  every radiance (lights, ambient, background) is multiplied by it; the
//                   runner and the .ini render with 1/K and the reader multiplies by K, to
//                   stay inside the 16-bit PNG's [0, 1] (the model is linear in every radiance).
//   Shadeval_Pass   0 (default) renders all lights at once; 1..N renders one light group of
//                   passes() alone. Summing the passes is the scene (needed when lights differ
//                   in `shadows`, since POV-Ray's `shadowless` would also drop highlights).
//                   Undeclared in an animation, it is the frame number: the .ini renders
//                   pass p as frame p (NAME1.png, NAME2.png).
#pragma once

#include <filesystem>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "exporters/common/external.h"
#include "scene/scene.h"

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

// A material's POV-Ray finish highlight: Phong (R.V)^n as phong ks / phong_size n with
// specular 0; Blinn (N.H)^n as specular ks / roughness 1/n with phong 0. The unused pair gets
// POV-Ray's defaults (phong_size 40, roughness 0.05), which then weigh nothing.
struct Finish {
    double phong = 0.0, phong_size = 40.0, specular = 0.0, roughness = 0.05;
};
Finish finish_for(const Material& m);

// How the scene was translated (the report's translation record): per material the finish
// (pigment, ambient, diffuse, phong, phong_size, specular, roughness), per light the
// light_source (parallel or point, colour, fade_distance/fade_power), the passes, and per
// entry what the spec asks for and why POV-Ray is given this.
nlohmann::json translation(const Scene& scene);

// `text` made safe for a `//` comment: control characters (newlines included) and non-ASCII
// bytes become spaces or '?', and comment delimiters are broken up, so no input can end the
// comment and start a directive.
std::string comment_safe(std::string_view text);

// The exported files' stem: the scene's name when it is a valid identifier ([a-z0-9-]+, as
// the loader guarantees), else "scene", so that no name can reach outside the folder.
std::string file_stem(const Scene& scene);

// ka C Ia + sum_i I_i (kd C + ks) over materials, and the background, times 1.05: no pixel
// exceeds it (W <= 1, S <= 1, N.L <= 1, and POV-Ray's own differences only lower a value)
// unless an inverse_square light comes closer than distance 1 to a surface.
double analytic_bound(const Scene& scene);
// Whether the hand-run scale needs the reference's maximum at POV-Ray's sample positions
// (PovScaleHint::sample_maximum): the analytic bound does not bound inverse-square lights.
bool needs_sample_maximum(const Scene& scene);

// The .pov text (see the top of this file). `hand_scale` > 0 is the K the .ini renders with,
// recorded in a comment.
void write(const Scene& scene, std::ostream& out, double hand_scale = 0.0);

// What a hand run of the .ini needs: the folder's absolute path (POV-Ray resolves relative
// paths in an .ini against the current folder, not the .ini's) and the scale K: the .ini
// declares Shadeval_Scale = 1/K, so radiance = PNG value x K.
struct HandRender {
    std::filesystem::path dir;  // absolute
    double scale = 1.0;
};

// "" or why `path` cannot be written as a value in a POV-Ray .ini (a '"', ';' or control
// character; POV-Ray's own command line also splits at spaces, see docs/povray.md).
std::string ini_path_problem(const std::filesystem::path& path);

// The images `povray NAME.ini` writes, one per pass (names relative to the folder): NAME.png
// for one pass; NAME1.png, NAME2.png when the passes are rendered as animation frames.
std::vector<std::string> pass_images(const Scene& scene);

// The .ini: absolute input and output paths, image size (times the grid's k), 16-bit linear
// PNG, no display, Declare=Shadeval_Scale=1/K, and with several passes Initial_Frame=1,
// Final_Frame=N so that one run renders them all.
void write_ini(const Scene& scene, const HandRender& hand, std::ostream& out);

// NAME.shadeval.json, what `shadeval readback` reads: {"format": "shadeval-povray-export/1",
// "scene", "width", "height", "k", "scale", "ini", "pov", "passes": [{"image", "lights",
// "shadows", "ambient"}]}; images relative to the folder.
std::string sidecar_json(const Scene& scene, double scale);
inline constexpr const char* kSidecarFormat = "shadeval-povray-export/1";
inline constexpr const char* kSidecarSuffix = ".shadeval.json";

}  // namespace shadeval::pov
