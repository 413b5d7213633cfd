// libFuzzer target: the scene loader on any bytes as JSON text. The scene is taken to live in
// the corpus's mesh folder, so "file" references such as "meshes/tri.obj" reach the OBJ reader.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "scene/loader.h"

#ifndef SHADEVAL_FUZZ_SCENE_DIR
#error "SHADEVAL_FUZZ_SCENE_DIR must name the folder OBJ references resolve against"
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const shadeval::LoadResult r =
        shadeval::load_scene_text(text, SHADEVAL_FUZZ_SCENE_DIR "/fuzz.json");
    // The loader's contract: a scene, or one non-empty message; never both, never neither.
    if (r.scene.has_value() == !r.error.empty()) std::abort();
    return 0;
}
