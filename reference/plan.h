// What a scene needs, decided once before rendering, so the hot loop skips the rest.
// Every skip leaves the image bit-identical to the unskipped render (tests/plan_test.cpp).
#pragma once

#include <string>
#include <vector>

#include "reference/scene.h"

namespace shadeval {

struct RenderPlan {
    struct LightPlan {
        bool trace_shadows = true;  // shadow rays toward this light
        bool constant_half =
            false;        // Blinn H is the same at every hit (ortho camera + directional)
        std::string why;  // the reason, for --explain
    };
    struct MaterialPlan {
        bool specular = true;  // ks > 0
        bool fresnel = true;   // fresnel != none
    };
    std::vector<LightPlan> lights;
    std::vector<MaterialPlan> materials;
    bool build_bvh = true;  // the scene has triangles

    // A readable summary, one decision a line.
    std::string explain(const Scene& scene) const;
};

// `skips = false` gives the plan that skips nothing (the comparison baseline for tests).
RenderPlan make_plan(const Scene& scene, bool skips = true);

}  // namespace shadeval
