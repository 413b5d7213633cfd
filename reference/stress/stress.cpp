// run_stress: the parts (formulas, claims, geometry, rendered scenes) in one TBB arena,
// assembled into stress.json with every stated bound; and the scenes POV-Ray and Blender
// also render.
#include "reference/stress/stress.h"

#include <chrono>
#include <string>
#include <utility>

#include <tbb/task_arena.h>

#include "reference/stress/stress_internal.h"

namespace shadeval {

bool StressReport::all_pass() const {
    for (const auto& b : bounds)
        if (!b.pass) return false;
    return true;
}

StressReport run_stress(const StressOptions& o) {
    using clock = std::chrono::steady_clock;
    stress::Part formulas, claims, geometry, scenes;
    nlohmann::json seconds;
    tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
    arena.execute([&] {
        auto timed = [&](const char* name, auto fn) {
            const auto t0 = clock::now();
            auto part = fn(o);
            seconds[name] = std::chrono::duration<double>(clock::now() - t0).count();
            return part;
        };
        formulas = timed("shading", stress::formulas_part);
        claims = timed("claims", stress::claims_part);
        geometry = timed("geometry", stress::geometry_part);
        scenes = timed("shadows", stress::scenes_part);
    });

    StressReport r;
    FiniteCount finite;
    uint64_t cases = 0;
    for (const auto* p : {&formulas, &claims, &geometry, &scenes}) {
        finite.merge(p->finite);
        cases += p->cases;
        r.bounds.insert(r.bounds.end(), p->bounds.begin(), p->bounds.end());
    }
    r.bounds.push_back(
        {"nan", double(finite.nan), 0, finite.nan == 0, "NaN anywhere in float or double results"});
    r.bounds.push_back(
        {"inf", double(finite.inf), 0, finite.inf == 0, "Inf anywhere in float or double results"});

    // max_rel_error per precision: the largest relative error over the formulas (each
    // against max(|ref|, its floor)); per formula, with ULPs, in "errors".
    nlohmann::json max_rel, per_formula;
    for (const char* prec : {"float", "double"}) {
        double worst = 0;
        for (const auto& [name, stat] : formulas.json[prec].items()) {
            if (!stat.is_object() || !stat.contains("max_rel")) continue;
            per_formula[prec][name] = stat;
            // The end-to-end term is held to its own sensitivity instead (its absolute error
            // follows the lobe's conditioning: c^n for n < 1 jumps at c = 0).
            if (name != "shade_term") worst = std::max(worst, stat["max_rel"].get<double>());
        }
        const auto& st = geometry.json["sphere"][prec]["t_error_scene_scale"];
        per_formula[prec]["sphere_t"] = st;
        worst = std::max(worst, st["max_rel"].get<double>());
        max_rel[prec] = worst;
    }

    nlohmann::json bounds = nlohmann::json::array();
    for (const auto& b : r.bounds)
        bounds.push_back({{"name", b.name},
                          {"value", b.value},
                          {"limit", b.limit},
                          {"pass", b.pass},
                          {"what", b.what}});
    const auto& acne = scenes.json["acne_fraction"];
    r.json = {
        {"format", "shadeval-stress/1"},
        {"seed", o.seed},
        {"scale", o.scale},
        {"cases", cases},
        {"nan", finite.nan},
        {"inf", finite.inf},
        {"acne_fraction", acne["overall"]},
        {"acne", acne},
        {"max_rel_error", max_rel},
        {"errors", per_formula},
        {"claims", claims.json},
        {"watertight", geometry.json["watertight"]},
        {"leaking", scenes.json["leaking"]},
        {"float_stated_range", scenes.json["float_stated_range"]},
        {"shading", formulas.json},
        {"geometry", geometry.json},
        {"categories",
         {{"shading", formulas.cases},
          {"claims", claims.cases},
          {"geometry", geometry.cases},
          {"shadows", scenes.cases}}},
        {"renders", {{"count", scenes.json["renders"]}, {"image_side", scenes.json["image_side"]}}},
        {"bounds", bounds},
        {"pass", r.all_pass()},
        {"timing_seconds", seconds},
        {"external", nlohmann::json::object()}};
    return r;
}

namespace {

Material external_material(std::string name) {
    Material m;
    m.name = std::move(name);
    m.color = dvec3(0.8, 0.6, 0.4);
    m.ka = 1;
    m.kd = 0.6;
    m.ks = 0.6;
    m.shininess = 40;
    return m;
}

Scene external_base(const std::string& name, const std::string& what, const dvec3& offset) {
    Scene s;
    s.name = name;
    s.description = what;
    s.image.width = 64;
    s.image.height = 48;
    s.camera.type = CameraType::Perspective;
    s.camera.position = offset + dvec3(0, 1.5, 5);
    s.camera.look_at = offset + dvec3(0, 0, 0);
    s.camera.fov_y = 40;
    s.ambient = dvec3(0.05);
    s.materials.push_back(external_material("m"));
    return s;
}

void sphere_on_plane(Scene& s, const dvec3& offset) {
    s.objects.push_back({Sphere{offset + dvec3(0, 0, 0), 1.0}, 0});
    s.objects.push_back({Plane{offset + dvec3(0, -1, 0), dvec3(0, 1, 0)}, 0});
}

}  // namespace

std::vector<Scene> stress_external_scenes() {
    std::vector<Scene> out;
    const dvec3 zero(0.0);
    {  // POV-Ray's cutoff and Blender's float32 pow: a very sharp highlight.
        Scene s =
            external_base("stress-sharp-highlight",
                          "Phong n = 1e4 and Blinn n = 4e4 spheres: lobes 0.01 rad wide", zero);
        s.materials[0].shininess = 1e4;
        Material b = external_material("b");
        b.specular = SpecularModel::Blinn;
        b.shininess = 4e4;
        s.materials.push_back(b);
        s.objects.push_back({Sphere{dvec3(-1.1, 0, 0), 1.0}, 0});
        s.objects.push_back({Sphere{dvec3(1.1, 0, 0), 1.0}, 1});
        s.lights.push_back({LightType::Directional, glm::normalize(dvec3(-0.3, -0.5, -1)), zero,
                            dvec3(1.0), 1.0, Falloff::None, true});
        out.push_back(s);
    }
    {  // Grazing light on a plane and a sphere: N.L down to ~1e-3.
        Scene s = external_base("stress-grazing-light", "Sun 0.06 degrees above a plane", zero);
        sphere_on_plane(s, zero);
        s.lights.push_back({LightType::Directional, glm::normalize(dvec3(1, -0.001, -0.2)), zero,
                            dvec3(1.0), 1.0, Falloff::None, true});
        out.push_back(s);
    }
    for (double offset : {1e5, 1e7}) {  // float32 far from the origin; POV-Ray's tolerances
        const dvec3 off(offset, -offset, offset);
        Scene s =
            external_base(offset > 1e6 ? "stress-far-1e7" : "stress-far-1e5",
                          "Sphere resting on a plane (contact shadow) far from the origin", off);
        sphere_on_plane(s, off);
        s.lights.push_back({LightType::Directional, glm::normalize(dvec3(-0.4, -1, -0.3)), zero,
                            dvec3(1.0), 1.0, Falloff::None, true});
        s.lights.push_back({LightType::Point, dvec3(0, -1, 0), off + dvec3(2, 4, 3), dvec3(0.5),
                            1.0, Falloff::None, true});
        out.push_back(s);
    }
    // The eye 1e4 and 2e7 radii from a unit sphere, narrow fields of view: float32 far from
    // the eye (Blender), and POV-Ray's horizon (hits beyond 1e7 from the eye are ignored).
    for (double dist : {1e4, 2e7}) {
        Scene s = external_base(dist > 1e6 ? "stress-eye-far-2e7" : "stress-eye-far-1e4",
                                "Unit sphere far from the eye, seen through a narrow field of view",
                                zero);
        s.camera.position = dvec3(0, 0, dist);
        s.camera.look_at = zero;
        s.camera.fov_y = 2 * std::atan(1.5 / dist) * 180 / M_PI;
        s.objects.push_back({Sphere{zero, 1.0}, 0});
        s.lights.push_back({LightType::Directional, glm::normalize(dvec3(-1, -1, -1)), zero,
                            dvec3(1.0), 1.0, Falloff::None, true});
        out.push_back(s);
    }
    return out;
}

}  // namespace shadeval
