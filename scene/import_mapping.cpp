// The mapping rules of docs/import.md. Each rule picks the closest representable value and,
// where that is not exact, names an ImportDifference with the file's numbers.
#include "scene/import_mapping.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <glm/geometric.hpp>

namespace shadeval {

namespace {

// Two colours are the same when no component differs by more than this (files write 3 to 6
// decimals; assimp stores floats).
constexpr double kColourTolerance = 1e-6;

double max_component(const dvec3& c) {
    return std::max({c.x, c.y, c.z});
}
double mean_component(const dvec3& c) {
    return (c.x + c.y + c.z) / 3.0;
}
double max_abs_difference(const dvec3& a, const dvec3& b) {
    const dvec3 d = glm::abs(a - b);
    return std::max({d.x, d.y, d.z});
}
bool is_black(const dvec3& c) {
    return max_component(glm::abs(c)) <= 0.0;
}

nlohmann::ordered_json vec_json(const dvec3& v) {
    return {v.x, v.y, v.z};
}
std::string vec_text(const dvec3& v) {
    return fmt::format("({:.6g}, {:.6g}, {:.6g})", v.x, v.y, v.z);
}

// The least-squares factor k >= 0 with k * basis closest to target (0 for a zero basis).
double fit_factor(const dvec3& basis, const dvec3& target) {
    const double bb = glm::dot(basis, basis);
    if (!(bb > 0.0)) return 0.0;
    return std::max(0.0, glm::dot(basis, target) / bb);
}

ImportDifference difference(std::string id, std::string detail, nlohmann::ordered_json data) {
    ImportDifference d;
    d.id = std::move(id);
    d.detail = std::move(detail);
    d.data = std::move(data);
    return d;
}

const char* shading_name(int model) {
    switch (model) {
        case 1:
            return "flat";
        case 2:
            return "gouraud (lambert)";
        case 3:
            return "phong";
        case 4:
            return "blinn";
        case 5:
            return "toon";
        case 6:
            return "oren-nayar";
        case 7:
            return "minnaert";
        case 8:
            return "cook-torrance";
        case 9:
            return "no shading (constant)";
        case 10:
            return "fresnel";
        case 11:
            return "pbr";
        default:
            return "none given";
    }
}

// What MTL illum 3..10 add on top of illum 2 (the MTL definition), none of it representable.
const char* mtl_illum_extra(int illum) {
    switch (illum) {
        case 3:
            return "ray-traced reflection";
        case 4:
            return "glass transparency and ray-traced reflection";
        case 5:
            return "Fresnel ray-traced reflection";
        case 6:
            return "refraction and ray-traced reflection";
        case 7:
            return "Fresnel refraction and ray-traced reflection";
        case 8:
            return "reflection";
        case 9:
            return "glass transparency";
        case 10:
            return "shadows cast onto invisible surfaces";
        default:
            return "an illumination model outside MTL's 0..10";
    }
}

}  // namespace

const std::vector<MappingRule>& import_mapping_table() {
    static const std::vector<MappingRule> table = {
        {"diffuse", "MTL Kd; COLLADA <diffuse> colour", "color, kd",
         "D = diffuse (x the diffuse texture's mean, x the mean vertex colour); kd = max(D), "
         "color = D / kd (white when D is black)"},
        {"ambient", "MTL Ka; COLLADA <ambient>", "ka",
         "least-squares ka >= 0 with ka color Ia closest to Ka Ia (Ia the scene's ambient); "
         "with no ambient light, ka color closest to Ka"},
        {"emission", "MTL Ke; COLLADA <emission>", "ka",
         "a constant term like the ambient one: the least-squares fit of Ke to color Ia is "
         "added to ka (needs an ambient light)"},
        {"specular", "MTL Ks; COLLADA <specular> (x assimp's shininess strength)", "ks",
         "ks = mean of the three components (the white highlight closest to the coloured one)"},
        {"shininess", "MTL Ns; COLLADA <shininess>", "shininess",
         "copied: both files define it as the exponent of their own highlight term, the one "
         "`specular` names; negative becomes 0"},
        {"model", "MTL illum; COLLADA <phong>/<blinn>/<lambert>/<constant>", "specular, ks",
         "MTL illum 1 and 2: blinn (MTL's highlight is (N.H)^Ns); COLLADA phong: phong, "
         "blinn: blinn, lambert: ks = 0; MTL illum 0 and COLLADA constant: unlit (kd = ks = 0, "
         "the colour through ka)"},
        {"opacity", "MTL d / Tr; COLLADA <transparent>, <transparency>", "(none)",
         "opaque; below 1 is the difference transparency"},
        {"camera", "COLLADA perspective xfov/yfov/aspect_ratio, orthographic xmag/ymag", "camera",
         "--camera from-file: the first camera with its node transform; fov_y = 2 atan(tan(xfov/2) "
         "/ aspect); orthographic height = 2 x assimp's half width / aspect"},
        {"directional-light", "COLLADA <directional>", "lights[] directional",
         "direction = the node's -z; color x intensity = the light's colour"},
        {"point-light", "COLLADA <point> (constant, linear, quadratic attenuation)",
         "lights[] point",
         "falloff none when only the constant term is set (intensity / c), "
         "inverse_square when only the quadratic one is (intensity / q), else the closer of the "
         "two matched at the model's centre"},
        {"ambient-light", "COLLADA <ambient>", "ambient", "the sum of the ambient lights' colours"},
        {"geometry", "meshes of every node", "objects[] mesh (file)",
         "world space (the node transforms applied), triangulated by assimp; with normals: "
         "smooth with the file's normals, without: flat"},
    };
    return table;
}

const std::vector<std::string>& import_difference_ids() {
    static const std::vector<std::string> ids = {
        "coloured-specular", "ambient-colour",    "emission",      "unlit",
        "texture",           "vertex-colours",    "transparency",  "reflection",
        "mtl-illum-1",       "mtl-illum",         "shading-model", "spot-light",
        "area-light",        "light-attenuation", "light-invalid", "camera-aspect"};
    return ids;
}

std::pair<dvec3, double> split_colour(const dvec3& c) {
    const double m = max_component(c);
    if (!(m > 0.0)) return {dvec3(1.0), 0.0};
    return {c / m, m};
}

MappedMaterial map_material(const SourceMaterial& in, const dvec3& ia) {
    MappedMaterial out;
    Material& m = out.material;
    m.name = in.name;
    auto& rec = out.mapping;
    rec["diffuse"] = vec_json(in.diffuse);
    rec["ambient"] = vec_json(in.ambient);
    rec["specular"] = vec_json(in.specular);
    rec["emissive"] = vec_json(in.emissive);
    rec["shininess"] = in.shininess;
    if (in.shininess_strength != 1.0) rec["shininess_strength"] = in.shininess_strength;
    if (in.illum) rec["illum"] = *in.illum;
    rec["shading_model"] = shading_name(in.shading_model);
    if (in.opacity != 1.0) rec["opacity"] = in.opacity;

    // The diffuse colour D, with what the scene cannot vary across the surface averaged.
    dvec3 d = in.diffuse;
    if (!in.diffuse_texture.empty()) {
        std::string used;
        if (in.diffuse_texture_mean) {
            d *= *in.diffuse_texture_mean;
            used = fmt::format("its mean linear colour {} times the diffuse colour {}",
                               vec_text(*in.diffuse_texture_mean), vec_text(in.diffuse));
        } else {
            used = fmt::format("the diffuse colour {} ({})", vec_text(in.diffuse),
                               in.diffuse_texture_error);
        }
        nlohmann::ordered_json data;
        data["file_value"] = in.textures;
        if (in.diffuse_texture_mean) data["texture_mean"] = vec_json(*in.diffuse_texture_mean);
        data["used"] = vec_json(d);
        out.differences.push_back(
            difference("texture",
                       fmt::format("diffuse texture {} is not representable; used {}",
                                   in.diffuse_texture, used),
                       std::move(data)));
    }
    std::vector<std::string> other_textures;
    for (const auto& t : in.textures)
        if (t.rfind("diffuse:", 0) != 0) other_textures.push_back(t);
    if (!other_textures.empty()) {
        std::string list;
        for (const auto& t : other_textures) list += (list.empty() ? "" : ", ") + t;
        nlohmann::ordered_json data;
        data["file_value"] = other_textures;
        data["used"] = "the constant values";
        out.differences.push_back(difference(
            "texture",
            fmt::format("textures not representable, the constant values used: {}", list),
            std::move(data)));
    }
    if (in.vertex_colour_mean) {
        d *= *in.vertex_colour_mean;
        nlohmann::ordered_json data;
        data["file_value"] = vec_json(*in.vertex_colour_mean);
        data["used"] = vec_json(d);
        out.differences.push_back(difference(
            "vertex-colours",
            fmt::format("per-vertex colours are not representable; their mean {} multiplies the "
                        "diffuse colour, giving {}",
                        vec_text(*in.vertex_colour_mean), vec_text(d)),
            std::move(data)));
    }

    const bool unlit =
        (in.format == SourceFormat::Mtl && in.illum && *in.illum == 0) || in.shading_model == 9;
    const bool has_ambient_light = !is_black(ia);
    if (unlit) {
        // A constant colour K, independent of the lights: I = ka color Ia with kd = ks = 0.
        const dvec3 k = in.format == SourceFormat::Mtl || is_black(in.emissive) ? d : in.emissive;
        auto [c, kmax] = split_colour(k);
        m.color = c;
        m.kd = 0.0;
        m.ks = 0.0;
        m.shininess = std::max(0.0, in.shininess);
        m.specular = SpecularModel::Phong;
        if (has_ambient_light) {
            m.ka = fit_factor(c * ia, k);
            const double resid = max_abs_difference(m.ka * c * ia, k);
            if (resid > kColourTolerance) {
                nlohmann::ordered_json data;
                data["file_value"] = vec_json(k);
                data["used"] = vec_json(m.ka * c * ia);
                out.differences.push_back(difference(
                    "unlit",
                    fmt::format("unlit colour {} rendered as ka color Ia = {} (the ambient light "
                                "{} is not grey); largest error {:.6g}",
                                vec_text(k), vec_text(m.ka * c * ia), vec_text(ia), resid),
                    std::move(data)));
            }
        } else {
            m.ka = kmax;
            nlohmann::ordered_json data;
            data["file_value"] = vec_json(k);
            data["used"] = "black (no ambient light)";
            out.differences.push_back(difference(
                "unlit",
                fmt::format("unlit colour {} needs an ambient light to be represented (ka color "
                            "Ia); the scene has none, so it renders black (ka = {:.6g} is right "
                            "for ambient 1)",
                            vec_text(k), kmax),
                std::move(data)));
        }
        return out;
    }

    auto [c, kd] = split_colour(d);
    if (kd == 0.0 && !is_black(in.ambient)) c = split_colour(in.ambient).first;
    m.color = c;
    m.kd = kd;

    // The constant terms: ambient colour x Ia, and the emission.
    const dvec3 basis = has_ambient_light ? c * ia : c;
    const dvec3 ambient_target = has_ambient_light ? in.ambient * ia : in.ambient;
    const double ka_ambient = fit_factor(basis, ambient_target);
    const double ambient_resid = max_abs_difference(ka_ambient * basis, ambient_target);
    m.ka = ka_ambient;
    if (ambient_resid > kColourTolerance) {
        nlohmann::ordered_json data;
        data["file_value"] = vec_json(in.ambient);
        data["used"] = vec_json(ka_ambient * c);
        out.differences.push_back(difference(
            "ambient-colour",
            fmt::format("ambient colour {} is not proportional to the diffuse colour; used ka "
                        "color = {} (ka = {:.6g}); largest error of the ambient term {:.6g}",
                        vec_text(in.ambient), vec_text(ka_ambient * c), ka_ambient, ambient_resid),
            std::move(data)));
    }
    if (!is_black(in.emissive)) {
        nlohmann::ordered_json data;
        data["file_value"] = vec_json(in.emissive);
        if (has_ambient_light) {
            const double ka_e = fit_factor(basis, in.emissive);
            m.ka += ka_e;
            data["used"] = vec_json(ka_e * basis);
            out.differences.push_back(difference(
                "emission",
                fmt::format("emission {} rendered as the constant term ka color Ia: ka += {:.6g} "
                            "(largest error {:.6g})",
                            vec_text(in.emissive), ka_e,
                            max_abs_difference(ka_e * basis, in.emissive)),
                std::move(data)));
        } else {
            data["used"] = "none (no ambient light)";
            out.differences.push_back(
                difference("emission",
                           fmt::format("emission {} not rendered: it would need an ambient light",
                                       vec_text(in.emissive)),
                           std::move(data)));
        }
    }

    // The highlight.
    const dvec3 s = in.specular * in.shininess_strength;
    bool highlight = true;
    if (in.format == SourceFormat::Mtl) {
        m.specular = SpecularModel::Blinn;
        const int illum = in.illum.value_or(2);
        if (illum == 1 && !is_black(s)) {
            nlohmann::ordered_json data;
            data["file_value"] = 1;
            data["used"] = "illum 2 (the Ks highlight)";
            out.differences.push_back(difference(
                "mtl-illum-1",
                fmt::format("illum 1 (also assimp's value for a material without an illum line) "
                            "has no highlight in the MTL definition; its Ks {} is used as illum 2, "
                            "as common viewers do",
                            vec_text(s)),
                std::move(data)));
        } else if (illum >= 3) {
            nlohmann::ordered_json data;
            data["file_value"] = illum;
            data["used"] = "illum 2";
            out.differences.push_back(difference(
                "mtl-illum",
                fmt::format("illum {} adds {}, which local illumination cannot show; rendered as "
                            "illum 2",
                            illum, mtl_illum_extra(illum)),
                std::move(data)));
        }
    } else {
        switch (in.shading_model) {
            case 4:
                m.specular = SpecularModel::Blinn;
                break;
            case 3:
            case 0:
                m.specular = SpecularModel::Phong;
                break;
            case 2:
                // COLLADA <lambert>: no highlight term at all.
                m.specular = SpecularModel::Phong;
                highlight = false;
                break;
            default: {
                m.specular = SpecularModel::Phong;
                nlohmann::ordered_json data;
                data["file_value"] = shading_name(in.shading_model);
                data["used"] = "phong";
                out.differences.push_back(difference(
                    "shading-model",
                    fmt::format("shading model {} is not representable; rendered as phong with the "
                                "file's colours",
                                shading_name(in.shading_model)),
                    std::move(data)));
            }
        }
    }
    m.ks = highlight ? std::max(0.0, mean_component(s)) : 0.0;
    if (highlight && max_abs_difference(s, dvec3(m.ks)) > kColourTolerance) {
        nlohmann::ordered_json data;
        data["file_value"] = vec_json(s);
        data["used"] = m.ks;
        out.differences.push_back(difference(
            "coloured-specular",
            fmt::format("specular colour {} is not grey; used ks = {:.6g} (the mean), largest "
                        "error {:.6g}",
                        vec_text(s), m.ks, max_abs_difference(s, dvec3(m.ks))),
            std::move(data)));
    }
    m.shininess = std::isfinite(in.shininess) ? std::max(0.0, in.shininess) : 0.0;

    if (in.opacity < 1.0) {
        nlohmann::ordered_json data;
        data["file_value"] = in.opacity;
        data["used"] = 1.0;
        out.differences.push_back(difference(
            "transparency",
            fmt::format("opacity {:.6g} is not representable; rendered opaque", in.opacity),
            std::move(data)));
    }
    if (in.reflectivity > 0.0 && max_component(in.reflective) > 0.0) {
        nlohmann::ordered_json data;
        data["file_value"] = {{"reflective", vec_json(in.reflective)},
                              {"reflectivity", in.reflectivity}};
        data["used"] = "none";
        out.differences.push_back(difference(
            "reflection",
            fmt::format("reflection {} x {:.6g} is not representable (local illumination only); "
                        "none rendered",
                        vec_text(in.reflective), in.reflectivity),
            std::move(data)));
    }
    return out;
}

MappedLight map_light(const SourceLight& in, double reference_distance) {
    MappedLight out;
    auto [colour, intensity] = split_colour(in.colour);
    if (in.type == SourceLightType::Ambient) {
        out.ambient = glm::max(in.colour, dvec3(0.0));
        return out;
    }
    if (in.type == SourceLightType::Other) {
        nlohmann::ordered_json data;
        data["used"] = "none";
        out.differences.push_back(
            difference("light-invalid", "light of an unknown type: not imported", std::move(data)));
        return out;
    }
    if (intensity == 0.0) return out;  // black: contributes nothing, exactly
    Light l;
    l.color = colour;
    l.intensity = intensity;
    l.shadows = true;
    if (in.type == SourceLightType::Directional) {
        const double len = glm::length(in.direction);
        if (!(len > 0.0) || !std::isfinite(len)) {
            nlohmann::ordered_json data;
            data["file_value"] = vec_json(in.direction);
            data["used"] = "none";
            out.differences.push_back(
                difference("light-invalid", "directional light without a direction: not imported",
                           std::move(data)));
            return out;
        }
        l.type = LightType::Directional;
        l.direction = in.direction / len;
        out.light = l;
        return out;
    }
    l.type = LightType::Point;
    l.position = in.position;
    const double c = in.att_constant, lin = in.att_linear, q = in.att_quadratic;
    const double d0 = reference_distance > 0.0 ? reference_distance : 1.0;
    const double denom = c + lin * d0 + q * d0 * d0;
    if (lin == 0.0 && q == 0.0 && c > 0.0) {
        l.falloff = Falloff::None;
        l.intensity = intensity / c;
    } else if (c == 0.0 && lin == 0.0 && q > 0.0) {
        l.falloff = Falloff::InverseSquare;
        l.intensity = intensity / q;
    } else if (denom > 0.0 && std::isfinite(denom)) {
        const bool square = q * d0 * d0 >= c + lin * d0;
        l.falloff = square ? Falloff::InverseSquare : Falloff::None;
        l.intensity = square ? intensity * d0 * d0 / denom : intensity / denom;
        nlohmann::ordered_json data;
        data["file_value"] = {{"constant", c}, {"linear", lin}, {"quadratic", q}};
        data["used"] = {{"falloff", square ? "inverse_square" : "none"},
                        {"intensity", l.intensity},
                        {"matched_at_distance", d0}};
        out.differences.push_back(difference(
            "light-attenuation",
            fmt::format("attenuation 1/({:.6g} + {:.6g} d + {:.6g} d^2) is not representable; "
                        "used falloff {} with intensity {:.6g}, equal at d = {:.6g} (the model's "
                        "centre)",
                        c, lin, q, square ? "inverse_square" : "none", l.intensity, d0),
            std::move(data)));
    } else {
        nlohmann::ordered_json data;
        data["file_value"] = {{"constant", c}, {"linear", lin}, {"quadratic", q}};
        data["used"] = {{"falloff", "none"}, {"intensity", intensity}};
        out.differences.push_back(difference(
            "light-attenuation",
            fmt::format("attenuation 1/({:.6g} + {:.6g} d + {:.6g} d^2) is not positive at the "
                        "model's centre; used falloff none with the light's intensity {:.6g}",
                        c, lin, q, intensity),
            std::move(data)));
    }
    if (in.type == SourceLightType::Spot) {
        nlohmann::ordered_json data;
        data["file_value"] = {{"inner_cone_deg", in.inner_cone_deg},
                              {"outer_cone_deg", in.outer_cone_deg}};
        data["used"] = "point light (no cone)";
        out.differences.push_back(difference(
            "spot-light",
            fmt::format("spot light (cone {:.6g} to {:.6g} degrees) rendered as a point light at "
                        "the same place: no cone",
                        in.inner_cone_deg, in.outer_cone_deg),
            std::move(data)));
    } else if (in.type == SourceLightType::Area) {
        nlohmann::ordered_json data;
        data["used"] = "point light";
        out.differences.push_back(difference(
            "area-light", "area light rendered as a point light at its position: hard shadows",
            std::move(data)));
    }
    out.light = l;
    return out;
}

}  // namespace shadeval
