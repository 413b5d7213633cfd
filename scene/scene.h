// The scene model: exactly what docs/scene-format.md describes, after loading.
// Everything here is in world space and double precision; the renderer derives its own
// eye-relative, precision-specific copy in prepare().
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <variant>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "core/limits.h"

namespace shadeval {

using dvec3 = glm::dvec3;

struct ImageSettings {
    int width = 320;
    int height = 240;
    int k = 1;  // samples_per_pixel = k * k, a k x k grid per pixel

    int samples_per_pixel() const { return k * k; }
    double aspect() const { return double(width) / double(height); }
};

enum class CameraType { Perspective, Orthographic };

struct Camera {
    CameraType type = CameraType::Perspective;
    dvec3 position{0.0};
    dvec3 look_at{0.0, 0.0, -1.0};
    dvec3 up{0.0, 1.0, 0.0};
    double fov_y = 0.0;   // degrees, perspective only
    double height = 0.0;  // world units, orthographic only

    // The spec's basis: f = normalize(look_at - position), r = normalize(f x up), u = r x f.
    dvec3 forward() const;
    dvec3 right() const;
    dvec3 true_up() const;
};

enum class LightType { Directional, Point };
enum class Falloff { None, InverseSquare };

struct Light {
    LightType type = LightType::Directional;
    dvec3 direction{0.0, -1.0, 0.0};  // directional: unit, the way the light travels
    dvec3 position{0.0};              // point
    dvec3 color{1.0};
    double intensity = 1.0;
    Falloff falloff = Falloff::None;
    bool shadows = true;

    dvec3 radiance() const { return intensity * color; }  // I_L before falloff
};

enum class SpecularModel { Phong, Blinn };
enum class FresnelModel { None, Schlick, Exact };

struct Material {
    std::string name;
    dvec3 color{1.0};
    double ka = 0.0, kd = 1.0, ks = 0.0;
    double shininess = 32.0;
    SpecularModel specular = SpecularModel::Phong;
    FresnelModel fresnel = FresnelModel::None;
    double ior = 1.5;
};

struct Sphere {
    dvec3 center{0.0};
    double radius = 1.0;
};

struct Plane {
    dvec3 point{0.0};
    dvec3 normal{0.0, 1.0, 0.0};  // unit
};

struct Box {
    dvec3 min{-1.0}, max{1.0};
};

// A triangle mesh, already in world space (transform applied).
struct Mesh {
    std::vector<dvec3> positions;
    std::vector<std::array<uint32_t, 3>> triangles;  // indices into positions
    bool smooth = true;
    // Smooth meshes only: world-space corner normals and, per triangle, the index of each
    // corner's normal in `normals`. All are unit (zero only at corners of zero-area
    // triangles, which are never hit): given normals (OBJ vn, inline) through the inverse
    // transpose, normalised; computed ones the normalised per-vertex sums of the facet cross
    // products, or, where a vertex's sum is zero, the triangle's unit facet normal at that
    // corner (docs/scene-format.md, "Meshes").
    std::vector<dvec3> normals;
    std::vector<std::array<uint32_t, 3>> normal_indices;
};

using Shape = std::variant<Sphere, Plane, Box, Mesh>;

struct Object {
    Shape shape;
    int material = 0;  // index into Scene::materials
};

struct Scene {
    std::filesystem::path file;  // where it was loaded from (may be empty)
    std::string name;
    std::string description;
    ImageSettings image;
    Camera camera;
    dvec3 background{0.0};
    dvec3 ambient{0.0};
    std::vector<Light> lights;
    std::vector<Material> materials;
    std::vector<Object> objects;
    nlohmann::json validation;  // opaque to renderers
};

// Limits that keep a hostile or mistaken file from exhausting memory (docs/limits.md says
// what each costs). Every one is checked before the memory it bounds is allocated.
// kMaxImageSide and kMaxPixels: core/limits.h.
inline constexpr int kMaxGridK = 64;  // samples_per_pixel <= 4096
// POV-Ray and Blender render the k x k grid as one (width k) x (height k) image.
inline constexpr int64_t kMaxExternalPixels = int64_t(1) << 24;
inline constexpr int64_t kMaxLights = 256;                        // shadow bits per pixel
inline constexpr int64_t kMaxTriangles = 10'000'000;              // per scene
inline constexpr int64_t kMaxSceneFileBytes = int64_t(64) << 20;  // the JSON file
inline constexpr int64_t kMaxObjFileBytes = int64_t(256) << 20;   // each OBJ file
// Arrays and objects nested deeper in a scene file are an error (before anything recurses).
inline constexpr int kMaxJsonDepth = 256;
// The analytic bound on any pixel (ka C Ia + sum_i I_Li (kd C + ks), or the background)
// must stay below this, so float32 output (and float arithmetic) has headroom: FLT_MAX / 16.
inline constexpr double kMaxRadiance = double(std::numeric_limits<float>::max()) / 16.0;

}  // namespace shadeval
