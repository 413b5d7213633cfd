// Wavefront OBJ reading for meshes: only v, vn and f, in double precision (spec, "Meshes").
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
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

// The whitespace-separated tokens of an OBJ or MTL statement's arguments (spaces and tabs,
// as tinyobjloader splits them).
std::vector<std::string_view> obj_tokens(std::string_view statement);

// Why a number token of an OBJ or MTL statement is not a finite decimal number ("nan is not
// finite; ...", "1e309 is too large for a double; ..."), or empty when it is one.
std::string obj_number_problem(std::string_view token);

}  // namespace shadeval
