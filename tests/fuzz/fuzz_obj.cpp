// libFuzzer target: the OBJ reader (scene/obj.h) on any bytes as a .obj file.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "scene/obj.h"
#include "tests/fuzz/fuzz_input_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static shadeval::fuzz::InputFile file(".obj");
    const shadeval::ObjResult r = shadeval::read_obj(file.write(data, size));
    if (r.mesh.has_value() == !r.error.empty()) std::abort();
    if (r.mesh) {
        // What the loader relies on: every index the reader hands out is in range.
        const auto npos = r.mesh->positions.size();
        const auto nnrm = int64_t(r.mesh->normals.size());
        if (r.mesh->triangles.size() != r.mesh->normal_index.size()) std::abort();
        for (const auto& t : r.mesh->triangles)
            for (const auto v : t)
                if (v >= npos) std::abort();
        for (const auto& t : r.mesh->normal_index)
            for (const auto n : t)
                if (n < -1 || n >= nnrm) std::abort();
    }
    return 0;
}
