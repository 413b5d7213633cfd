// The translation records (the report's "how was this scene mapped"): POV-Ray's finish and
// light_source values as the .pov file holds them, and the Cycles parameters of both Blender
// modes as shadeval_blender.py computes them from the scene.
#include <cmath>
#include <sstream>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "exporters/blender/blender_export.h"
#include "exporters/pov/pov_writer.h"
#include "scene/loader.h"

namespace shadeval {
namespace {

constexpr double kPi = 3.14159265358979323846;

Scene load_translation_text(const std::string& text) {
    LoadResult r = load_scene_text(text, "test.json");
    EXPECT_TRUE(r) << r.error;
    return r ? *r.scene : Scene{};
}

const char* kScene = R"({"format": "shadeval-scene/1", "name": "t",
    "image": {"width": 8, "height": 6},
    "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0], "fov_y": 40},
    "ambient": [0.2, 0.2, 0.2], "background": [0, 0, 0],
    "lights": [{"type": "directional", "direction": [0, -1, 0], "intensity": 0.9},
               {"type": "point", "position": [0, 3, 4], "color": [0.5, 1, 0.25], "intensity": 2,
                "falloff": "inverse_square", "shadows": false},
               {"type": "point", "position": [0, 0, 3], "intensity": 1.5}],
    "materials": {
      "p": {"color": [0.8, 0.2, 0.1], "ka": 0.3, "kd": 0.7, "ks": 0.5, "shininess": 20},
      "b": {"color": [0.1, 0.2, 0.9], "kd": 0.6, "ks": 0.25, "shininess": 50,
            "specular": "blinn", "fresnel": "schlick", "ior": 1.4}},
    "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "p"},
                {"type": "sphere", "center": [2, 0, 0], "radius": 1, "material": "b"}]})";

const nlohmann::json& material(const nlohmann::json& t, const std::string& name) {
    for (const auto& m : t["materials"])
        if (m["name"] == name) return m;
    ADD_FAILURE() << "no material " << name << " in " << t.dump(2);
    static const nlohmann::json none;
    return none;
}

TEST(PovTranslation, FinishValuesAreTheOnesTheFileHolds) {
    const Scene s = load_translation_text(kScene);
    const nlohmann::json t = pov::translation(s);
    const auto& p = material(t, "p")["pov"];
    EXPECT_EQ(p["phong"], 0.5);
    EXPECT_EQ(p["phong_size"], 20.0);
    EXPECT_EQ(p["specular"], 0.0);
    const auto& b = material(t, "b")["pov"];
    EXPECT_EQ(b["phong"], 0.0);
    EXPECT_EQ(b["specular"], 0.25);
    EXPECT_DOUBLE_EQ(b["roughness"].get<double>(), 1.0 / 50.0);
    EXPECT_NE(material(t, "b")["why"].get<std::string>().find("Fresnel"), std::string::npos);
    // The record and the .pov text agree value for value (both come from pov::finish_for).
    std::ostringstream pov;
    pov::write(s, pov);
    for (const auto& m : t["materials"]) {
        const std::string finish = fmt::format(
            "    phong {:.17g}\n    phong_size {:.17g}\n    specular {:.17g}\n    roughness "
            "{:.17g}\n",
            m["pov"]["phong"].get<double>(), m["pov"]["phong_size"].get<double>(),
            m["pov"]["specular"].get<double>(), m["pov"]["roughness"].get<double>());
        EXPECT_NE(pov.str().find(finish), std::string::npos) << finish << pov.str();
    }
}

TEST(PovTranslation, LightsParallelAndFade) {
    const nlohmann::json t = pov::translation(load_translation_text(kScene));
    ASSERT_EQ(t["lights"].size(), 3u);
    EXPECT_EQ(t["lights"][0]["pov"]["parallel"], true);
    const auto& fade = t["lights"][1]["pov"];
    EXPECT_EQ(fade["fade_distance"], pov::kInverseSquareFadeDistance);
    EXPECT_EQ(fade["fade_power"], 2);
    EXPECT_DOUBLE_EQ(fade["color_multiplier"].get<double>(),
                     1.0 / (2 * pov::kInverseSquareFadeDistance * pov::kInverseSquareFadeDistance));
    EXPECT_FALSE(t["lights"][2]["pov"].contains("fade_distance"));
    // Shadows differ: two passes, the shadowless light in the second.
    ASSERT_EQ(t["passes"].size(), 2u);
    EXPECT_EQ(t["lights"][1]["pov"]["pass"], 2);
    EXPECT_EQ(t["lights"][0]["pov"]["pass"], 1);
}

TEST(BlenderTranslation, PhysicalGlossyRoughnessAndLightEnergy) {
    const Scene s = load_translation_text(kScene);
    const nlohmann::json t = blender::translation(s, true);
    EXPECT_EQ(t["mode"], "physical");
    // Phong n = 20 is Blinn 4n = 80: roughness (2 / 82)^(1/4).
    EXPECT_DOUBLE_EQ(material(t, "p")["cycles"]["ShaderNodeBsdfGlossy"]["Roughness"].get<double>(),
                     std::pow(2.0 / 82.0, 0.25));
    EXPECT_DOUBLE_EQ(material(t, "b")["cycles"]["ShaderNodeBsdfGlossy"]["Roughness"].get<double>(),
                     std::pow(2.0 / 52.0, 0.25));
    EXPECT_DOUBLE_EQ(material(t, "p")["cycles"]["ShaderNodeBsdfDiffuse"]["Color"][0].get<double>(),
                     0.7 * 0.8);
    // Sun: pi x peak; inverse-square point: 4 pi^2 x peak, colour over the peak; falloff none:
    // also x d^2 to the look-at point (d = 3).
    EXPECT_DOUBLE_EQ(t["lights"][0]["cycles"]["energy"].get<double>(), kPi * 0.9);
    EXPECT_DOUBLE_EQ(t["lights"][1]["cycles"]["energy"].get<double>(), 4 * kPi * kPi * 2.0);
    EXPECT_EQ(t["lights"][1]["cycles"]["color"][2], 0.25);
    EXPECT_DOUBLE_EQ(t["lights"][2]["cycles"]["energy"].get<double>(), 4 * kPi * kPi * 1.5 * 9.0);
    EXPECT_EQ(t["lights"][1]["cycles"]["cast_shadow"], false);
}

TEST(BlenderTranslation, MatchedLightsAreWhiteAndCancelled) {
    const nlohmann::json t = blender::translation(load_translation_text(kScene), false);
    EXPECT_EQ(t["mode"], "matched");
    EXPECT_DOUBLE_EQ(t["lights"][0]["cycles"]["energy"].get<double>(), kPi);
    EXPECT_DOUBLE_EQ(t["lights"][1]["cycles"]["energy"].get<double>(), 4 * kPi * kPi);
    EXPECT_EQ(t["lights"][1]["cycles"]["color"], nlohmann::json::array({1.0, 1.0, 1.0}));
    EXPECT_FALSE(t["lights"][1]["cycles"].contains("node"));  // inverse-square: Cycles' own
    EXPECT_TRUE(t["lights"][2]["cycles"].contains("node"));   // falloff none: Light Falloff
    EXPECT_DOUBLE_EQ(material(t, "p")["cycles"]["ShaderNodeEmission"]["Color"][0].get<double>(),
                     0.3 * 0.8 * 0.2);
}

}  // namespace
}  // namespace shadeval
