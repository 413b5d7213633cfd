// The numbers assimp reads from an OBJ model and its MTL files without a word about them:
// it turns "nan" into NaN and "1e309" into infinity, which import would otherwise have to
// zero or skip silently. Read line by line here, so that the messages can name file:line.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace shadeval {

struct ObjNumbers {
    // "FILE.mtl:LINE: Kd nan 0 0: nan is not finite; expected a finite number": the first
    // MTL value (colours Ka Kd Ks Ke Tf, scalars Ns Ni d Tr and the PBR extensions) that is
    // not a finite number. Empty when there is none (or the model has no readable MTL).
    std::string mtl_error;
    // The OBJ's vertex statements (v) with a non-finite coordinate: how many, and the first
    // as "FILE.obj:LINE: nan is not finite" (assimp keeps such vertices; import skips the
    // triangles that use them).
    int64_t nonfinite_vertices = 0;
    std::string first_nonfinite_vertex;
};

// For an .obj model: its own v statements and every MTL file its mtllib statements name
// (relative to the model's folder, as assimp resolves them; missing ones are assimp's
// warning, not checked here).
ObjNumbers check_obj_numbers(const std::filesystem::path& model);

}  // namespace shadeval
