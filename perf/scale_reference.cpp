// scale_reference: the scale sweep's reference run (perf/scale_sweep.cpp), a program of its
// own so that its peak memory is the renderer's: it links the scene and the reference only,
// not the image files (core's shadeval_image_io), which with Debian's OpenImageIO load 261
// shared libraries and some 120 MB before main(). The sweep measures `shadeval render` as well.
//
//   scale_reference SCENE RESULT.json
//
// Loads SCENE, renders it on one thread in double at 1 spp (whatever the scene asks, as the
// sweep's POV-Ray runs do), and writes the load time, render()'s wall time, the pixel loops'
// time and the ray counts to RESULT.json.
// Exit 0, or 2 on a usage or input error (the message names the file).
#include <chrono>
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "core/atomic_files.h"
#include "core/exit_codes.h"
#include "core/fresh_memory.h"
#include "reference/render.h"
#include "scene/loader.h"

int main(int argc, char** argv) {
    shadeval::use_huge_pages_for_the_heap();  // as `shadeval` does first (cli/main.cpp)
    if (argc != 3) {
        std::fprintf(stderr, "usage: scale_reference SCENE RESULT.json\n");
        return shadeval::kExitUsageOrInput;
    }
    auto since = [](std::chrono::steady_clock::time_point t0) {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    const auto t0 = std::chrono::steady_clock::now();
    shadeval::LoadResult loaded = shadeval::load_scene_file(argv[1]);
    const double load = since(t0);
    if (!loaded) {
        std::fprintf(stderr, "%s\n", loaded.error.c_str());
        return shadeval::kExitUsageOrInput;
    }
    shadeval::RenderOptions o;
    o.precision = shadeval::Precision::Double;
    o.threads = 1;
    o.grid_k = 1;
    const auto t1 = std::chrono::steady_clock::now();
    const shadeval::RenderResult r = shadeval::render(*loaded.scene, o);
    const double wall = since(t1);
    const nlohmann::json out = {{"load_s", load},
                                {"render_s", wall},
                                {"loop_s", r.stats.loop_seconds},
                                {"primary_rays", r.stats.primary_rays},
                                {"shadow_rays", r.stats.shadow_rays},
                                {"width", r.width},
                                {"height", r.height}};
    if (auto e = shadeval::write_text_atomically(argv[2], out.dump(2) + "\n"); !e.empty()) {
        std::fprintf(stderr, "%s\n", e.c_str());
        return shadeval::kExitUsageOrInput;
    }
    return shadeval::kExitOk;
}
