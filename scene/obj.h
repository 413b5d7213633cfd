// Wavefront OBJ reading for meshes: only v, vn and f, in double precision (spec, "Meshes").
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

namespace shadeval {

struct ObjMesh {
    std::vector<glm::dvec3> positions;
    std::vector<glm::dvec3> normals;                   // the file's vn, as given
    std::vector<std::array<uint32_t, 3>> triangles;    // position indices (fan-triangulated)
    std::vector<std::array<int64_t, 3>> normal_index;  // per corner, -1 when the corner has none
};

struct ObjResult {
    std::optional<ObjMesh> mesh;
    std::string error;  // "what went wrong", without the file name
};

ObjResult read_obj(const std::filesystem::path& path);

}  // namespace shadeval
