// The Blender translation record: the Cycles set-up shadeval_blender.py builds for each
// material and light, as data for the validation report. The formulas mirror the script's
// (named per entry); tests/exporters/translation_test.cpp pins them.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <glm/glm.hpp>

#include "exporters/blender/blender_export.h"
#include "exporters/common/translation_record.h"

namespace shadeval::blender {

using json = nlohmann::json;

namespace {

constexpr double kPi = 3.14159265358979323846;

// shadeval_blender.py's blinn_exponent: Phong's R.V lobe is close to Blinn's N.H lobe with
// four times the exponent.
double blinn_exponent(const Material& m) {
    return m.shininess * (m.specular == SpecularModel::Phong ? 4.0 : 1.0);
}

json material_record(const Scene& scene, const Material& m, bool physical) {
    const bool phong = m.specular == SpecularModel::Phong;
    const char* fresnel = fresnel_name(m.fresnel);
    const json spec = material_spec(m);
    json nodes;
    std::string why;
    if (!physical) {
        nodes = {{"ShaderNodeBsdfDiffuse",
                  {{"Roughness", 0.0},
                   {"Color", "(kd C max(0, N.L) + ks S F) I / max(N_g.L, 1e-6), per light pass"}}},
                 {"ShaderNodeEmission",
                  {{"Color", rgb_json(m.ka * m.color * scene.ambient)},
                   {"Strength", "Is Camera Ray (first pass only)"}}},
                 {"specular_lobe",
                  fmt::format("{} max(0, {})^{} from node math (ln(1-x) series near 1)",
                              phong ? "Phong" : "Blinn", phong ? "R.V" : "N.H", m.shininess)},
                 {"fresnel", fresnel}};
        why =
            "matched: the spec's whole term goes in as the Diffuse BSDF's colour, so "
            "Cycles' own N.L, 1/pi and shadow ray complete it; ambient as camera-ray "
            "emission";
    } else {
        const double n = blinn_exponent(m);
        const double roughness = std::pow(2.0 / (n + 2.0), 0.25);
        json glossy = {{"distribution", "GGX"}, {"Roughness", roughness}};
        if (m.fresnel == FresnelModel::None)
            glossy["Color"] = rgb_json(dvec3(m.ks));
        else
            glossy["Color"] = fmt::format("ks x Fresnel(IOR {})", m.ior);
        nodes = {
            {"ShaderNodeBsdfDiffuse", {{"Color", rgb_json(m.kd * m.color)}, {"Roughness", 0.0}}},
            {"ShaderNodeBsdfGlossy", glossy},
            {"ShaderNodeEmission",
             {{"Color", rgb_json(m.ka * m.color * scene.ambient)}, {"Strength", "Is Camera Ray"}}}};
        why = fmt::format(
            "physical: Diffuse kd C + GGX Glossy, roughness (2 / (n' + 2))^(1/4) = {:.6g} with "
            "n' = {:g}{}; a microfacet lobe, not the spec's: named as a difference",
            roughness, n, phong ? " (4 x the Phong exponent)" : "");
    }
    return {{"spec", spec}, {"cycles", nodes}, {"why", why}};
}

json light_record(const Scene& scene, const Light& l, bool physical) {
    const bool point = l.type == LightType::Point;
    const json spec = light_spec(l);
    json cycles = {
        {"type", point ? "POINT" : "SUN"}, {"cast_shadow", l.shadows}, {"max_bounces", 0}};
    if (point)
        cycles["shadow_soft_size"] = 0.0;
    else
        cycles["angle"] = 0.0;
    double energy = point ? 4.0 * kPi * kPi : kPi;
    std::string why;
    if (!physical) {
        cycles["color"] = rgb_json(dvec3(1.0));
        cycles["energy"] = energy;
        why = point ? "white, power 4 pi^2: Cycles' 1/(4 pi^2 d^2) cancels it, the colour "
                      "lives in the material"
                    : "white, strength pi: Cycles' 1/pi cancels it, the colour lives in the "
                      "material";
        if (point && l.falloff == Falloff::None) {
            cycles["node"] = "Light Falloff (Constant output, Strength 1, Smooth 0)";
            why += "; falloff none: the Light Falloff node's Constant output cancels 1/d^2";
        }
    } else {
        const dvec3 rad = l.radiance();
        const double peak = std::max({rad.x, rad.y, rad.z});
        cycles["color"] = peak > 0 ? rgb_json(rad / peak) : rgb_json(dvec3(0.0));
        energy *= peak;
        why = "the light itself, colour I / max(I), energy scaled by max(I)";
        if (point && l.falloff == Falloff::None) {
            const double d = glm::length(l.position - scene.camera.look_at);
            energy *= d * d;
            why += fmt::format(
                "; falloff none cannot be built: inverse-square, matched at the look-at point "
                "(x d^2, d = {:.6g})",
                d);
        }
        cycles["energy"] = energy;
    }
    return {{"spec", spec}, {"cycles", cycles}, {"why", why}};
}

}  // namespace

json translation(const Scene& scene, bool physical) {
    json out;
    out["renderer"] = physical ? "blender-physical" : "blender";
    out["mode"] = physical ? "physical" : "matched";
    out["materials"] = json::array();
    for (size_t i = 0; i < scene.materials.size(); ++i) {
        json r = material_record(scene, scene.materials[i], physical);
        r["index"] = i;
        r["name"] = scene.materials[i].name;
        out["materials"].push_back(r);
    }
    out["lights"] = json::array();
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        json r = light_record(scene, scene.lights[i], physical);
        r["index"] = i;
        out["lights"].push_back(r);
    }
    out["passes"] = physical ? json("one render, every light at once")
                             : json(fmt::format("one render per light ({}), summed; ambient and "
                                                "background in the first",
                                                std::max<size_t>(1, scene.lights.size())));
    return out;
}

}  // namespace shadeval::blender
