#include "reference/plan.h"

#include <fmt/format.h>
#include <glm/geometric.hpp>

namespace shadeval {

namespace {

bool eye_inside(const Shape& shape, const dvec3& eye) {
    if (const auto* s = std::get_if<Sphere>(&shape))
        return glm::length(eye - s->center) <= s->radius;
    if (const auto* b = std::get_if<Box>(&shape))
        return eye.x >= b->min.x && eye.x <= b->max.x && eye.y >= b->min.y && eye.y <= b->max.y &&
               eye.z >= b->min.z && eye.z <= b->max.z;
    return false;
}

// Can a shadow ray from a visible point of this lone object meet the object again?
// A plane: never (its only crossing is at P). A sphere or box seen from outside: a point
// seen from outside with N.L > 0 sends its shadow ray out of a convex solid, which it never
// re-enters; points with N.L <= 0 get no light anyway. For an orthographic camera the
// "eye" is the whole image plane, so we only claim this for perspective cameras.
// Meshes are never claimed (a smooth mesh shadows itself by the spec's rule).
std::string lone_object_cannot_self_shadow(const Scene& scene) {
    if (scene.objects.size() != 1) return {};
    const Shape& shape = scene.objects[0].shape;
    if (std::holds_alternative<Plane>(shape)) return "the only object is a plane";
    if (scene.camera.type != CameraType::Perspective) return {};
    if (std::holds_alternative<Sphere>(shape) && !eye_inside(shape, scene.camera.position))
        return "the only object is a sphere seen from outside";
    if (std::holds_alternative<Box>(shape) && !eye_inside(shape, scene.camera.position))
        return "the only object is a box seen from outside";
    return {};
}

}  // namespace

RenderPlan make_plan(const Scene& scene, bool skips) {
    return make_plan(scene, skips ? Skips{} : Skips::none());
}

RenderPlan make_plan(const Scene& scene, const Skips& skips) {
    RenderPlan plan;
    const std::string lone =
        skips.shadow_rays ? lone_object_cannot_self_shadow(scene) : std::string();
    const bool ortho = scene.camera.type == CameraType::Orthographic;
    for (const auto& light : scene.lights) {
        RenderPlan::LightPlan lp;
        if (!light.shadows) {
            lp.trace_shadows = false;
            lp.why = "shadows: false";
        } else if (scene.objects.empty()) {
            lp.trace_shadows = !skips.shadow_rays;
            lp.why = skips.shadow_rays ? "no objects" : "skips disabled";
        } else if (!lone.empty()) {
            lp.trace_shadows = false;
            lp.why = lone;
        } else {
            lp.why = "occluders possible";
        }
        lp.constant_half = skips.constant_half && ortho && light.type == LightType::Directional;
        plan.lights.push_back(lp);
    }
    for (const auto& m : scene.materials)
        plan.materials.push_back({!skips.material_terms || m.ks > 0.0,
                                  !skips.material_terms || m.fresnel != FresnelModel::None});
    bool any_mesh = false;
    size_t bounded = 0;  // spheres and boxes
    for (const auto& o : scene.objects) {
        any_mesh = any_mesh || std::holds_alternative<Mesh>(o.shape);
        bounded += std::holds_alternative<Sphere>(o.shape) || std::holds_alternative<Box>(o.shape);
    }
    plan.build_bvh = !skips.bvh || any_mesh;
    plan.object_bvh = skips.object_bvh && bounded >= kObjectBvhMinPrimitives;
    plan.object_grids = plan.object_bvh && bounded >= kObjectGridMinPrimitives &&
                        double(bounded) >= kObjectGridMinPerPixel * double(scene.image.width) *
                                               double(scene.image.height);
    return plan;
}

std::string RenderPlan::explain(const Scene& scene) const {
    std::string out = fmt::format("plan for scene '{}':\n", scene.name);
    for (size_t i = 0; i < lights.size(); ++i) {
        const auto& l = lights[i];
        out += fmt::format("  light {} ({}): shadow rays {} ({}){}\n", i,
                           scene.lights[i].type == LightType::Directional ? "directional" : "point",
                           l.trace_shadows ? "traced" : "skipped", l.why,
                           l.constant_half ? "; constant half vector (orthographic camera)" : "");
    }
    for (size_t i = 0; i < materials.size(); ++i) {
        const auto& m = materials[i];
        out += fmt::format("  material '{}': specular {}, fresnel {}\n", scene.materials[i].name,
                           m.specular ? "computed" : "skipped (ks = 0)",
                           m.fresnel ? "computed" : "skipped (none: W = 1)");
    }
    out += fmt::format("  BVH: {}\n", build_bvh ? "built" : "skipped (no meshes)");
    out += fmt::format("  spheres and boxes: {}\n",
                       object_bvh ? fmt::format("in a BVH ({} or more)", kObjectBvhMinPrimitives)
                                  : fmt::format("tested one by one (fewer than {}, or disabled)",
                                                kObjectBvhMinPrimitives));
    if (object_grids)
        out += fmt::format(
            "  their shadow rays: through each light's grid of them ({} or more, {} or more per "
            "pixel)\n",
            kObjectGridMinPrimitives, kObjectGridMinPerPixel);
    return out;
}

}  // namespace shadeval
