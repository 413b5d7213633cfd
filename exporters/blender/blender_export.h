// The Blender exporter's internals, shared by the exporter, the runner and the tests.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scene/scene.h"

namespace shadeval::blender {

// The scene as the generated script reads it: everything relative to the eye (subtracted in
// double here, so float32 in Blender stays accurate far from the origin), materials as a
// list, meshes as flat arrays, `k` the grid (render at k x the resolution, box-average).
nlohmann::json scene_json(const Scene& scene, int k);

// The standalone Python script: the fixed template (shadeval_blender.py) plus one line that
// holds scene_json as base64, so no scene string can reach Python as code.
std::string script_text(const Scene& scene, int k);

// The same script for `--serve FD` (blender_server.h): no scene of its own (SCENE is null);
// each job names a file that holds scene_json.
std::string server_script_text();

// Whether primary rays can start inside the sphere (perspective: the eye is inside;
// orthographic: the sphere crosses the image plane). Cycles culls a point-cloud sphere's
// back faces, so such a sphere is exported as a fine mesh instead.
bool camera_inside(const Sphere& s, const Camera& camera);

// How the scene is built in Cycles (the report's translation record): per material the node
// set-up and its parameters, per light the Cycles light, for the matched mode (the spec's
// terms as a Diffuse BSDF colour per light pass) or the physical one (Diffuse + GGX Glossy,
// what a Blender user builds). The numbers are the ones shadeval_blender.py sets from
// scene_json: build_matched_material, build_physical_material, blinn_exponent, build_light.
nlohmann::json translation(const Scene& scene, bool physical);

// Physical mode's noise target: Cycles' adaptive-sampling threshold, and the samples every
// pixel gets before it may stop. 0.02 keeps the noise near 1 % of the value (RMS over lit
// pixels, multi-light-colours; 0.7 % at the fixed 128 samples it replaces), below what the
// highlight numbers (3 significant figures) resolve; a pixel without noise (one light) stops
// at 16 samples. docs/blender.md: the measurements.
inline constexpr double kPhysicalNoiseThreshold = 0.02;
inline constexpr int kPhysicalMinSamples = 16;

// The script's sampling arguments in physical mode at grid k: `samples` fixed per pixel when
// given, else the noise target with about 128 samples per output pixel as the cap.
std::vector<std::string> physical_sampling(int k, std::optional<int> samples);

// Standard base64 (RFC 4648, with padding); exposed for the tests.
std::string base64_encode(const std::string& bytes);
std::string base64_decode(const std::string& text);

// The Python template: exporters/blender/shadeval_blender.py, embedded at build time
// (exporters/CMakeLists.txt); "@SCENE_BASE64@", once in it, is replaced by the data.
extern const char* const kScriptTemplate;

}  // namespace shadeval::blender
