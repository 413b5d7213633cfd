// How an imported model's materials, lights and camera become shadeval-scene/1 values: the
// mapping table of docs/import.md as code. Pure functions of plain structs, so the rules are
// tested without assimp (scene/import_assimp.cpp fills the structs from assimp's scene).
//
// Nothing the scene format cannot represent is dropped silently: each such feature becomes an
// ImportDifference (an id of kImportDifferenceIds, the objects it concerns, the file's values
// and the value used instead), written into the scene's "_import" block.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scene/scene.h"

namespace shadeval {

// One row of the mapping table (docs/import.md lists every id; a test checks that).
struct MappingRule {
    std::string id;    // e.g. "diffuse"
    std::string from;  // what the file says (MTL / COLLADA / assimp)
    std::string to;    // the shadeval-scene/1 key
    std::string rule;  // how the value is computed
};
const std::vector<MappingRule>& import_mapping_table();

// The ids of named import differences (docs/import.md explains each).
const std::vector<std::string>& import_difference_ids();

// Something the scene cannot represent exactly: `id` from import_difference_ids(), readable
// `detail` with the numbers, and machine-readable `data` (the file's value, the value used).
struct ImportDifference {
    std::string id;
    std::string detail;
    nlohmann::ordered_json data = nlohmann::ordered_json::object();
    std::vector<std::string> materials;  // material names it concerns (filled by the caller)
    std::vector<std::string> lights;     // light names it concerns
};

enum class SourceFormat { Mtl, Collada, Other };

// A material as the file gives it (assimp's keys; the defaults are assimp's when a key is
// absent). Colours are linear RGB as written in the file.
struct SourceMaterial {
    std::string name;
    SourceFormat format = SourceFormat::Other;
    dvec3 diffuse{0.6}, ambient{0.0}, specular{0.0}, emissive{0.0};
    double shininess = 0.0;
    double shininess_strength = 1.0;  // assimp's $mat.shinpercent, a factor on the specular
    double opacity = 1.0;
    dvec3 reflective{0.0};
    double reflectivity = 0.0;
    std::optional<int> illum;  // MTL's illum (assimp: 1 when the file has no illum line)
    // assimp's aiShadingMode (1 flat, 2 Gouraud = COLLADA lambert, 3 phong, 4 blinn,
    // 9 no shading = COLLADA constant, ...); 0 when absent.
    int shading_model = 0;
    // Textures: "diffuse: duckCM.tga", "normals: n.png", ... The diffuse texture's mean
    // linear colour when it could be read (the closest constant colour).
    std::vector<std::string> textures;
    std::string diffuse_texture;
    std::optional<dvec3> diffuse_texture_mean;
    std::string diffuse_texture_error;  // why it could not be read
    // Per-vertex colours of the mesh that uses this material: their mean.
    std::optional<dvec3> vertex_colour_mean;
};

struct MappedMaterial {
    Material material;
    std::vector<ImportDifference> differences;
    // Per key of the result, the file values it came from (the "_import.materials" record).
    nlohmann::ordered_json mapping = nlohmann::ordered_json::object();
};

// `scene_ambient` is the scene's I_a (the file's ambient light, or the default rig's): the
// material's constant term (ambient colour x I_a, emission, an unlit colour) is fitted as
// ka * color * I_a.
MappedMaterial map_material(const SourceMaterial& in, const dvec3& scene_ambient);

enum class SourceLightType { Directional, Point, Spot, Ambient, Area, Other };

// A light in world space (the node transform applied). colour is assimp's mColorDiffuse
// (the file's colour times its intensity); attenuation 1 / (c + l d + q d^2).
struct SourceLight {
    std::string name;
    SourceLightType type = SourceLightType::Point;
    dvec3 position{0.0}, direction{0.0, 0.0, -1.0};
    dvec3 colour{1.0};
    double att_constant = 1.0, att_linear = 0.0, att_quadratic = 0.0;
    double inner_cone_deg = 360.0, outer_cone_deg = 360.0;  // full angles, spot lights
};

struct MappedLight {
    std::optional<Light> light;  // none: an ambient light (added to `ambient`) or black
    dvec3 ambient{0.0};          // the light's contribution to the scene's ambient
    std::vector<ImportDifference> differences;
};

// `reference_distance`: the distance at which an attenuation that cannot be represented is
// matched (the distance from the light to the model's centre).
MappedLight map_light(const SourceLight& in, double reference_distance);

// Splits a colour into (color with max component 1, intensity = max component); black gives
// (white, 0).
std::pair<dvec3, double> split_colour(const dvec3& c);

}  // namespace shadeval
