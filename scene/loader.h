// Scene loader: JSON text (and the OBJ files it names) -> Scene, validated against the spec.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/mat3x3.hpp>

#include "scene/scene.h"

namespace shadeval {

// Either a scene or one message of the form "FILE: JSON.PATH: expected ..., got ..."
// (or "FILE:LINE:COL: ..." for malformed JSON). Libraries return errors; main() exits.
struct LoadResult {
    std::optional<Scene> scene;
    std::string error;

    explicit operator bool() const { return scene.has_value(); }
};

LoadResult load_scene_file(const std::filesystem::path& path);

// The scene files named by `inputs`: each a scene file, or a folder whose *.json files are
// taken in name order. Empty, with `error` set, when an input does not exist or nothing is
// found.
std::vector<std::filesystem::path> scene_files(const std::vector<std::string>& inputs,
                                               std::string& error);

// `path` names the file in messages and anchors relative OBJ paths.
LoadResult load_scene_text(std::string_view text, const std::filesystem::path& path);

// Every key the loader accepts, per kind of thing ("mesh keys": type, material, file, ...),
// and every value of its choices ("falloff values": none, inverse_square), so a test can
// check that docs/scene-format.md names each one.
struct KeyList {
    std::string where;
    std::vector<std::string> keys;
};
std::vector<KeyList> accepted_keys();

// world_from_object = T * Rz(rz) * Ry(ry) * Rx(rx) * S, angles in degrees (spec, "Meshes").
struct MeshTransform {
    dvec3 scale{1.0};
    dvec3 rotate_deg{0.0};
    dvec3 translate{0.0};
};
// The linear part M = Rz Ry Rx S, column-major like GLM: apply as M * p + translate.
glm::dmat3 linear_part(const MeshTransform& t);

}  // namespace shadeval
