// What a scene needs, decided once before rendering, so the hot loop skips the rest.
// Every skip leaves the image bit-identical to the unskipped render
// (tests/reference/render_test.cpp, RenderPlanSkips).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "scene/scene.h"

namespace shadeval {

// Below this many triangles the BVH in lanes is the faster (detail/lanes.h): a span's rays
// cross its few boxes together. Measured, interleaved A/B (light grids): flat-mesh's 20
// triangles x0.95 with grids; a 60-triangle torus x1.06, 3,200 x1.20, 51,200 x1.31.
inline constexpr size_t kTriangleGridMinTriangles = 32;

// From this many spheres and boxes on, they are walked in a BVH of their own
// (detail/object_bvh.h); fewer are tested one by one, cheaper than a walk.
inline constexpr size_t kObjectBvhMinPrimitives = 8;
// From this many, and at least kObjectGridMinPerPixel of them per pixel (and with their
// BVH), the shadow rays in lanes find the spheres and boxes that can block them in each
// light's grid of their bounds (detail/triangle_grid.h): where the objects are a few pixels
// wide or less, a batch's lanes start on different objects and share little of a BVH walk.
// Measured on the scale sweep's crowds (render loop, min of 5, against the walk): 10^4
// objects (0.058 per pixel) x1.15, 10^5 x1.31; 10^3 (0.006 per pixel) x0.96, so none there.
inline constexpr size_t kObjectGridMinPrimitives = 64;
inline constexpr double kObjectGridMinPerPixel = 0.02;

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
    bool build_bvh = true;    // the scene has triangles
    bool object_bvh = false;  // spheres and boxes in a BVH (kObjectBvhMinPrimitives or more)
    // and their shadow rays through each light's grid of them (kObjectGridMinPrimitives and
    // kObjectGridMinPerPixel)
    bool object_grids = false;

    // A readable summary, one decision a line.
    std::string explain(const Scene& scene) const;
};

// Which skips may be taken, one switch each (all on by default), so each can be timed and
// checked against its absence (`shadeval bench`).
struct Skips {
    bool shadow_rays = true;     // no shadow rays where nothing can occlude (lone object...)
    bool constant_half = true;   // Blinn H precomputed (orthographic camera, directional light)
    bool material_terms = true;  // no specular term where ks = 0, no Fresnel where none
    bool bvh = true;             // no BVH without meshes
    bool primary_culling =
        true;  // primary rays test only what their span can hit (detail/primary_cull.h)
    bool ray_batches = true;     // rays 16 at a time in SIMD lanes: hits, shading, shadows
    bool triangle_grids = true;  // rays meet the meshes through the camera's and lights'
                                 // grids of triangles (triangle_grid.h), not the BVH
    bool object_bvh = true;      // spheres and boxes walked in a BVH (kObjectBvhMinPrimitives
                                 // or more), not tested one by one
    static Skips none() { return {false, false, false, false, false, false, false, false}; }
};

RenderPlan make_plan(const Scene& scene, const Skips& skips);
// `skips = false` gives the plan that skips nothing (the comparison baseline for tests).
RenderPlan make_plan(const Scene& scene, bool skips = true);

}  // namespace shadeval
