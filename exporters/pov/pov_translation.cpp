// The POV-Ray translation record: what write() gives POV-Ray for each material and light,
// as data for the validation report (the values are the ones the .pov file holds).
#include <fmt/format.h>

#include "exporters/common/translation_record.h"
#include "exporters/pov/pov_writer.h"

namespace shadeval::pov {

using json = nlohmann::json;

Finish finish_for(const Material& m) {
    Finish f;
    if (m.specular == SpecularModel::Phong) {
        f.phong = m.ks;
        f.phong_size = m.shininess;
    } else {
        f.specular = m.ks;
        // roughness = 1/n; n = 0 (S = 1) becomes an exponent of 1e-300, which pow rounds to 1.
        f.roughness = m.shininess > 1e-300 ? 1.0 / m.shininess : 1e300;
    }
    return f;
}

json translation(const Scene& scene) {
    json out;
    out["renderer"] = "povray";
    out["materials"] = json::array();
    for (size_t i = 0; i < scene.materials.size(); ++i) {
        const Material& m = scene.materials[i];
        const Finish f = finish_for(m);
        const bool phong = m.specular == SpecularModel::Phong;
        const json spec = material_spec(m);
        json pov = {{"pigment", rgb_json(m.color)},
                    {"ambient", rgb_json(m.ka * scene.ambient)},
                    {"diffuse", m.kd},
                    {"brilliance", 1},
                    {"phong", f.phong},
                    {"phong_size", f.phong_size},
                    {"specular", f.specular},
                    {"roughness", f.roughness},
                    {"metallic", 0},
                    {"reflection", 0}};
        std::string why = phong ? fmt::format(
                                      "Phong (R.V)^n: phong {} / phong_size {} (n); "
                                      "specular 0",
                                      f.phong, f.phong_size)
                                : fmt::format(
                                      "Blinn (N.H)^n: specular {} / roughness 1/n = {:.6g}; "
                                      "phong 0",
                                      f.specular, f.roughness);
        why +=
            "; ambient is ka Ia (POV-Ray multiplies it by the pigment); the highlight is "
            "not tinted by the colour (metallic 0)";
        if (m.fresnel != FresnelModel::None)
            why +=
                "; POV-Ray's finish has no Fresnel term on phong/specular: named as a "
                "difference";
        out["materials"].push_back(
            {{"index", i}, {"name", m.name}, {"spec", spec}, {"pov", pov}, {"why", why}});
    }
    out["lights"] = json::array();
    const double far = parallel_light_distance(scene);
    const std::vector<Pass> ps = passes(scene);
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        const Light& l = scene.lights[i];
        int pass = 0;
        for (size_t p = 0; p < ps.size(); ++p)
            for (int li : ps[p].lights)
                if (size_t(li) == i) pass = int(p) + 1;
        const json spec = light_spec(l);
        json pov = {{"color", rgb_json(l.radiance())}, {"pass", pass}};
        std::string why;
        if (l.type == LightType::Directional) {
            pov["parallel"] = true;
            pov["distance"] = far;
            why = fmt::format(
                "parallel light placed {:.6g} from the eye along -direction, beyond every "
                "finite object (constant L)",
                far);
        } else {
            if (l.falloff == Falloff::None) {
                why = "point light without fade: constant radiance I";
            } else {
                const double fd = kInverseSquareFadeDistance;
                pov["fade_distance"] = fd;
                pov["fade_power"] = 2;
                pov["color_multiplier"] = 1.0 / (2 * fd * fd);
                why = fmt::format(
                    "inverse_square as fade_power 2, fade_distance {:g}, colour x 1/(2 fd^2): "
                    "I / (d^2 + fd^2), relative error fd^2/d^2",
                    fd);
            }
        }
        if (!l.shadows) why += "; shadows off: its pass gives every object no_shadow";
        out["lights"].push_back({{"index", i}, {"spec", spec}, {"pov", pov}, {"why", why}});
    }
    out["passes"] = json::array();
    for (const Pass& p : ps)
        out["passes"].push_back(
            {{"lights", p.lights}, {"shadows", p.shadows}, {"ambient", p.ambient}});
    return out;
}

}  // namespace shadeval::pov
