#include "exporters/common/translation_record.h"

namespace shadeval {

nlohmann::json rgb_json(const dvec3& v) {
    return nlohmann::json::array({v.x, v.y, v.z});
}

const char* fresnel_name(FresnelModel f) {
    return f == FresnelModel::None ? "none" : f == FresnelModel::Schlick ? "schlick" : "exact";
}

nlohmann::json material_spec(const Material& m) {
    nlohmann::json spec = {{"color", rgb_json(m.color)},
                           {"ka", m.ka},
                           {"kd", m.kd},
                           {"ks", m.ks},
                           {"shininess", m.shininess},
                           {"specular", m.specular == SpecularModel::Phong ? "phong" : "blinn"},
                           {"fresnel", fresnel_name(m.fresnel)}};
    if (m.fresnel != FresnelModel::None) spec["ior"] = m.ior;
    return spec;
}

nlohmann::json light_spec(const Light& l) {
    const bool point = l.type == LightType::Point;
    nlohmann::json spec = {{"type", point ? "point" : "directional"},
                           {"radiance", rgb_json(l.radiance())},
                           {"shadows", l.shadows}};
    if (point) {
        spec["position"] = rgb_json(l.position);
        spec["falloff"] = l.falloff == Falloff::None ? "none" : "inverse_square";
    } else {
        spec["direction"] = rgb_json(l.direction);
    }
    return spec;
}

}  // namespace shadeval
