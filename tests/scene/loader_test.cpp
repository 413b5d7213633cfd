// Tests of the scene loader against docs/scene-format.md: defaults, every rejection
// (each message must name the file, the exact JSON path and what was expected), comments,
// OBJ reading, transforms and mesh normals.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include <unistd.h>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "scene/loader.h"
#include "scene/scene.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// The name every in-memory scene is loaded under; messages must contain it.
const fs::path kSceneName = fs::path("cases") / "loader-test.json";

::testing::AssertionResult ContainsText(const std::string& haystack, const std::string& needle) {
    if (haystack.find(needle) != std::string::npos) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure()
           << "expected the message to contain \"" << needle << "\", got \"" << haystack << "\"";
}

// A load error naming `file`, the exact JSON `path` (delimited: "...: PATH: ...", so
// "objects[2].center" does not match "objects[2].center[1]") and `word`.
::testing::AssertionResult IsLoadError(const LoadResult& r, const std::string& file,
                                       const std::string& path, const std::string& word) {
    if (r) return ::testing::AssertionFailure() << "expected a load error, but the scene loaded";
    if (r.error.empty()) return ::testing::AssertionFailure() << "load failed with no message";
    for (const std::string& part : {file + ":", ": " + path + ": ", word}) {
        auto a = ContainsText(r.error, part);
        if (!a) return a;
    }
    return ::testing::AssertionSuccess();
}

void ExpectVec(const dvec3& got, const dvec3& want, double tol = 1e-12) {
    EXPECT_NEAR(got.x, want.x, tol) << "x of (" << got.x << ", " << got.y << ", " << got.z << ")";
    EXPECT_NEAR(got.y, want.y, tol) << "y of (" << got.x << ", " << got.y << ", " << got.z << ")";
    EXPECT_NEAR(got.z, want.z, tol) << "z of (" << got.x << ", " << got.y << ", " << got.z << ")";
}

LoadResult Load(const json& j) {
    return load_scene_text(j.dump(), kSceneName);
}

// A fresh temporary folder, removed at the end of the test.
class TempDir {
  public:
    TempDir() {
        std::string tmpl = (fs::temp_directory_path() / "shadeval-loader-XXXXXX").string();
        if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
        path_ = tmpl;
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path_, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;

    const fs::path& path() const { return path_; }
    fs::path write(const fs::path& rel, const std::string& text) const {
        const fs::path p = path_ / rel;
        fs::create_directories(p.parent_path());
        std::ofstream(p, std::ios::binary) << text;
        return p;
    }

  private:
    fs::path path_;
};

// Minimal valid scene: only the required keys.
json MinimalScene() {
    return json::parse(R"({
        "format": "shadeval-scene/1",
        "name": "minimal",
        "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0],
                   "fov_y": 40}
    })");
}

// A valid scene with one of everything; error cases break one thing in it.
// objects: [0] plane, [1] box, [2] sphere, [3] inline mesh.
json BaseScene() {
    return json::parse(R"({
        "format": "shadeval-scene/1",
        "name": "loader-test",
        "image": {"width": 32, "height": 24, "samples_per_pixel": 1},
        "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0],
                   "up": [0, 1, 0], "fov_y": 40},
        "background": [0, 0, 0],
        "ambient": [0.1, 0.1, 0.1],
        "lights": [
            {"type": "directional", "direction": [0, -1, 0]},
            {"type": "point", "position": [0, 5, 0], "falloff": "none"}
        ],
        "materials": {"m": {"color": [1, 1, 1], "ka": 0.1, "kd": 0.7, "ks": 0.2}},
        "objects": [
            {"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"},
            {"type": "box", "min": [-1, -1, -1], "max": [1, 1, 1], "material": "m"},
            {"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"},
            {"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
             "triangles": [[0, 1, 2]], "material": "m"}
        ]
    })");
}

// A number that cannot be written in JSON by nlohmann (infinity) is spelled in the text:
// the edit puts kSentinel where it belongs and the dumped text gets `raw` instead.
constexpr double kSentinel = 987654.25;
const char* const kSentinelText = "987654.25";

// --------------------------------------------------------------------------------------
// Defaults
// --------------------------------------------------------------------------------------

TEST(LoaderDefaults, MinimalSceneGetsEveryDefault) {
    const LoadResult r = Load(MinimalScene());
    ASSERT_TRUE(r) << r.error;
    const Scene& s = *r.scene;
    EXPECT_EQ(s.name, "minimal");
    EXPECT_EQ(s.description, "");
    EXPECT_EQ(s.file, kSceneName);
    EXPECT_EQ(s.image.width, 320);
    EXPECT_EQ(s.image.height, 240);
    EXPECT_EQ(s.image.k, 1);
    EXPECT_EQ(s.image.samples_per_pixel(), 1);
    EXPECT_EQ(s.camera.type, CameraType::Perspective);
    EXPECT_DOUBLE_EQ(s.camera.fov_y, 40.0);
    ExpectVec(s.camera.position, {0, 0, 5}, 0.0);
    ExpectVec(s.camera.look_at, {0, 0, 0}, 0.0);
    ExpectVec(s.camera.up, {0, 1, 0}, 0.0);
    ExpectVec(s.background, dvec3(0.0), 0.0);
    ExpectVec(s.ambient, dvec3(0.0), 0.0);
    EXPECT_TRUE(s.lights.empty());
    EXPECT_TRUE(s.materials.empty());
    EXPECT_TRUE(s.objects.empty());
}

TEST(LoaderDefaults, LightMaterialAndMeshDefaults) {
    json j = MinimalScene();
    j["lights"] = json::parse(R"([{"type": "directional", "direction": [0, 0, -2]},
                                  {"type": "point", "position": [1, 2, 3]}])");
    j["materials"] = json::parse(R"({"plain": {}})");
    j["objects"] = json::parse(R"([{"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                                    "triangles": [[0, 1, 2]], "material": "plain"}])");
    const LoadResult r = Load(j);
    ASSERT_TRUE(r) << r.error;
    const Scene& s = *r.scene;
    ASSERT_EQ(s.lights.size(), 2u);
    for (const Light& l : s.lights) {
        ExpectVec(l.color, dvec3(1.0), 0.0);
        EXPECT_EQ(l.intensity, 1.0);
        EXPECT_EQ(l.falloff, Falloff::None);
        EXPECT_TRUE(l.shadows);
    }
    EXPECT_EQ(s.lights[0].type, LightType::Directional);
    ExpectVec(s.lights[0].direction, {0, 0, -1});  // normalised
    EXPECT_EQ(s.lights[1].type, LightType::Point);
    ExpectVec(s.lights[1].position, {1, 2, 3}, 0.0);

    ASSERT_EQ(s.materials.size(), 1u);
    const Material& m = s.materials[0];
    EXPECT_EQ(m.name, "plain");
    ExpectVec(m.color, dvec3(1.0), 0.0);
    EXPECT_EQ(m.ka, 0.0);
    EXPECT_EQ(m.kd, 1.0);
    EXPECT_EQ(m.ks, 0.0);
    EXPECT_EQ(m.shininess, 32.0);
    EXPECT_EQ(m.specular, SpecularModel::Phong);
    EXPECT_EQ(m.fresnel, FresnelModel::None);
    EXPECT_EQ(m.ior, 1.5);

    ASSERT_EQ(s.objects.size(), 1u);
    EXPECT_EQ(s.objects[0].material, 0);
    const Mesh* mesh = std::get_if<Mesh>(&s.objects[0].shape);
    ASSERT_NE(mesh, nullptr);
    EXPECT_TRUE(mesh->smooth);
    // Identity transform.
    ASSERT_EQ(mesh->positions.size(), 3u);
    ExpectVec(mesh->positions[1], {1, 0, 0}, 0.0);
    ExpectVec(mesh->positions[2], {0, 1, 0}, 0.0);
}

TEST(LoaderValues, EveryGivenValueIsKept) {
    const LoadResult r = load_scene_text(R"({
        "format": "shadeval-scene/1",
        "name": "all-values-0",
        "description": "every key given",
        "image": {"width": 64, "height": 16, "samples_per_pixel": 9},
        "camera": {"type": "orthographic", "position": [1, 2, 3], "look_at": [1, 2, 0],
                   "up": [0, 2, 0], "height": 4.5},
        "background": [0.1, 0.2, 0.3],
        "ambient": [0.4, 0.5, 0.6],
        "lights": [
            {"type": "directional", "direction": [3, 0, 4], "color": [0.5, 0.25, 1],
             "intensity": 2, "shadows": false},
            {"type": "point", "position": [4, 6, 5], "color": [1, 0.9, 0.8], "intensity": 0.5,
             "falloff": "inverse_square", "shadows": true}
        ],
        "materials": {
            "red":  {"color": [0.8, 0.2, 0.2], "ka": 0.1, "kd": 0.7, "ks": 0.5,
                     "shininess": 40, "specular": "phong", "fresnel": "none"},
            "blue": {"color": [0.2, 0.3, 0.8], "ka": 0.1, "kd": 0.7, "ks": 1, "shininess": 0,
                     "specular": "blinn", "fresnel": "schlick", "ior": 1.33},
            "glass": {"fresnel": "exact", "ior": 2.5}
        },
        "objects": [
            {"type": "sphere", "center": [-1.5, 0, 0], "radius": 0.25, "material": "blue"},
            {"type": "plane", "point": [0, -1, 0], "normal": [0, 0, -7], "material": "red"},
            {"type": "box", "min": [1, -1, -0.5], "max": [2, 0, 0.5], "material": "glass"},
            {"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
             "triangles": [[0, 1, 2]], "smooth": false, "material": "red"}
        ],
        "validation": {"tolerance": 1e-4}
    })",
                                         kSceneName);
    ASSERT_TRUE(r) << r.error;
    const Scene& s = *r.scene;
    EXPECT_EQ(s.name, "all-values-0");
    EXPECT_EQ(s.description, "every key given");
    EXPECT_EQ(s.image.width, 64);
    EXPECT_EQ(s.image.height, 16);
    EXPECT_EQ(s.image.k, 3);
    EXPECT_EQ(s.camera.type, CameraType::Orthographic);
    EXPECT_EQ(s.camera.height, 4.5);
    ExpectVec(glm::normalize(s.camera.up), {0, 1, 0});  // a hint: any positive multiple
    ExpectVec(s.background, {0.1, 0.2, 0.3}, 0.0);
    ExpectVec(s.ambient, {0.4, 0.5, 0.6}, 0.0);
    ASSERT_EQ(s.lights.size(), 2u);
    ExpectVec(s.lights[0].direction, {0.6, 0, 0.8});
    ExpectVec(s.lights[0].color, {0.5, 0.25, 1}, 0.0);
    EXPECT_EQ(s.lights[0].intensity, 2.0);
    EXPECT_FALSE(s.lights[0].shadows);
    EXPECT_EQ(s.lights[1].falloff, Falloff::InverseSquare);
    EXPECT_EQ(s.lights[1].intensity, 0.5);
    EXPECT_TRUE(s.lights[1].shadows);

    ASSERT_EQ(s.materials.size(), 3u);
    auto mat = [&](const std::string& name) -> const Material& {
        for (const auto& m : s.materials)
            if (m.name == name) return m;
        ADD_FAILURE() << "no material " << name;
        return s.materials[0];
    };
    EXPECT_EQ(mat("red").shininess, 40.0);
    EXPECT_EQ(mat("red").ks, 0.5);
    EXPECT_EQ(mat("blue").specular, SpecularModel::Blinn);
    EXPECT_EQ(mat("blue").fresnel, FresnelModel::Schlick);
    EXPECT_EQ(mat("blue").ior, 1.33);
    EXPECT_EQ(mat("blue").shininess, 0.0);
    EXPECT_EQ(mat("glass").fresnel, FresnelModel::Exact);
    EXPECT_EQ(mat("glass").ior, 2.5);

    ASSERT_EQ(s.objects.size(), 4u);
    EXPECT_EQ(s.materials[size_t(s.objects[0].material)].name, "blue");
    EXPECT_EQ(s.materials[size_t(s.objects[1].material)].name, "red");
    EXPECT_EQ(s.materials[size_t(s.objects[2].material)].name, "glass");
    const auto& sphere = std::get<Sphere>(s.objects[0].shape);
    EXPECT_EQ(sphere.radius, 0.25);
    ExpectVec(sphere.center, {-1.5, 0, 0}, 0.0);
    ExpectVec(std::get<Plane>(s.objects[1].shape).normal, {0, 0, -1});  // normalised
    ExpectVec(std::get<Box>(s.objects[2].shape).min, {1, -1, -0.5}, 0.0);
    ExpectVec(std::get<Box>(s.objects[2].shape).max, {2, 0, 0.5}, 0.0);
    EXPECT_FALSE(std::get<Mesh>(s.objects[3].shape).smooth);
    EXPECT_EQ(s.validation, json::parse(R"({"tolerance": 1e-4})"));
}

TEST(LoaderValues, IntegralFloatsAreIntegers) {
    json j = MinimalScene();
    j["image"] = {{"width", 320.0}, {"height", 16384}, {"samples_per_pixel", 4096}};
    const LoadResult r = Load(j);
    ASSERT_TRUE(r) << r.error;
    EXPECT_EQ(r.scene->image.width, 320);
    EXPECT_EQ(r.scene->image.height, 16384);
    EXPECT_EQ(r.scene->image.k, 64);
}

TEST(LoaderValues, BoundaryValuesThatAreAllowed) {
    json j = BaseScene();
    j["image"] = {{"width", 1}, {"height", 1}};
    j["camera"]["fov_y"] = 179.9;
    j["materials"]["m"] = {{"ka", 0},        {"kd", 0},       {"ks", 0},
                           {"shininess", 0}, {"ior", 1.0001}, {"color", {0, 0, 0}}};
    j["lights"][0]["intensity"] = 0;
    j["lights"][0]["color"] = {0, 0, 0};
    j["objects"][2]["radius"] = 1e-9;
    j["objects"][3]["transform"] = {{"scale", {-1, 2, -3}}};
    const LoadResult r = Load(j);
    EXPECT_TRUE(r) << r.error;
}

// --------------------------------------------------------------------------------------
// Comments
// --------------------------------------------------------------------------------------

TEST(LoaderComments, UnderscoreKeysAreIgnoredAtEveryLevel) {
    const std::string text = R"({
        "_comment": "root", "_n": -1, "_obj": {"anything": [1, 2]},
        "format": "shadeval-scene/1",
        "name": "comments",
        "image": {"_c": "image", "width": 8, "height": 8},
        "camera": {"_c": "camera", "_fov_y": 1, "_height": 0, "type": "perspective",
                   "position": [0, 0, 5], "look_at": [0, 0, 0], "fov_y": 40},
        "lights": [{"_c": "light", "_falloff": "bogus", "type": "directional",
                    "direction": [0, -1, 0]},
                   {"_": 0, "type": "point", "position": [0, 1, 0]}],
        "materials": {"_note": "not a material", "_m": 5,
                      "m": {"_c": "material", "_roughness": 1, "kd": 0.5}},
        "objects": [
            {"_c": "sphere", "_transform": {}, "type": "sphere", "center": [0, 0, 0],
             "radius": 1, "material": "m"},
            {"_c": "mesh", "type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
             "triangles": [[0, 1, 2]], "material": "m",
             "transform": {"_c": "transform", "_shear": 1, "scale": 2}}
        ]
    })";
    const LoadResult r = load_scene_text(text, kSceneName);
    ASSERT_TRUE(r) << r.error;
    const Scene& s = *r.scene;
    EXPECT_EQ(s.image.width, 8);
    EXPECT_EQ(s.lights.size(), 2u);
    ASSERT_EQ(s.materials.size(), 1u);  // "_note" and "_m" are comments, not materials
    EXPECT_EQ(s.materials[0].name, "m");
    EXPECT_EQ(s.materials[0].kd, 0.5);
    ASSERT_EQ(s.objects.size(), 2u);
    ExpectVec(std::get<Mesh>(s.objects[1].shape).positions[1], {2, 0, 0}, 0.0);
}

// --------------------------------------------------------------------------------------
// Malformed JSON: FILE:LINE:COL
// --------------------------------------------------------------------------------------

TEST(LoaderMalformed, InvalidCharacterReportsLineAndColumn) {
    // '@' is on line 3, column 11.
    const std::string text = "{\n  \"format\": \"shadeval-scene/1\",\n  \"name\": @\n}\n";
    const LoadResult r = load_scene_text(text, kSceneName);
    ASSERT_FALSE(r);
    EXPECT_TRUE(ContainsText(r.error, kSceneName.string() + ":3:11:"));
    EXPECT_TRUE(ContainsText(r.error, "JSON"));
}

TEST(LoaderMalformed, TrailingCommaReportsLineAndColumn) {
    // The '}' after the trailing comma is on line 3, column 1.
    const std::string text = "{\n  \"format\": \"shadeval-scene/1\",\n}\n";
    const LoadResult r = load_scene_text(text, kSceneName);
    ASSERT_FALSE(r);
    EXPECT_TRUE(ContainsText(r.error, kSceneName.string() + ":3:1:"));
    EXPECT_TRUE(ContainsText(r.error, "malformed"));
}

// JSON leaves repeated keys to the reader and nlohmann keeps the last: a second "name", or a
// second material of one name, silently replaced the first. A scene names each key once.
TEST(LoaderMalformed, RepeatedKeysAreErrorsWithTheirPath) {
    const std::string name_twice = R"({"format": "shadeval-scene/1", "name": "one", "name": "other",
        "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0], "fov_y": 40}})";
    EXPECT_TRUE(IsLoadError(load_scene_text(name_twice, kSceneName), kSceneName.string(), "name",
                            "the key appears twice"));
    const std::string material_twice = R"({"format": "shadeval-scene/1", "name": "m",
        "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0], "fov_y": 40},
        "materials": {"exact": {"kd": 0.5}, "exact": {"kd": 0.9}}})";
    EXPECT_TRUE(IsLoadError(load_scene_text(material_twice, kSceneName), kSceneName.string(),
                            "materials.exact", "expected each key once"));
    // The same key in two different objects is fine.
    json ok = MinimalScene();
    ok["lights"] = json::array({{{"type", "directional"}, {"direction", {0, -1, 0}}},
                                {{"type", "directional"}, {"direction", {0, -1, 1}}}});
    EXPECT_TRUE(Load(ok)) << Load(ok).error;
}

// A key with a newline, a quote or nothing in it is quoted in the path, so the message
// stays on one line and shows the key.
TEST(LoaderMalformed, OddKeysAreQuotedInThePath) {
    json j = BaseScene();
    j["materials"]["a\nb\"c"] = {{"fresnel", "sometimes"}};
    j["materials"][""] = {{"kd", 0.5}};
    LoadResult r = Load(j);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error.find('\n'), std::string::npos) << r.error;
    EXPECT_TRUE(ContainsText(r.error, R"(materials[""])") ||
                ContainsText(r.error, R"(materials["a\nb\"c"].fresnel)"))
        << r.error;
    j["materials"].erase("");
    r = Load(j);
    EXPECT_TRUE(
        IsLoadError(r, kSceneName.string(), R"(materials["a\nb\"c"].fresnel)", "sometimes"));
}

TEST(LoaderMalformed, EmptyText) {
    const LoadResult r = load_scene_text("", kSceneName);
    ASSERT_FALSE(r);
    EXPECT_TRUE(ContainsText(r.error, kSceneName.string() + ":1:1:"));
}

TEST(LoaderMalformed, RootIsNotAnObject) {
    const LoadResult r = load_scene_text("[1, 2, 3]", kSceneName);
    ASSERT_FALSE(r);
    EXPECT_TRUE(ContainsText(r.error, kSceneName.string() + ": "));
    EXPECT_TRUE(ContainsText(r.error, "object"));
}

TEST(LoaderFile, MissingSceneFileNamesIt) {
    TempDir dir;
    const fs::path p = dir.path() / "absent.json";
    const LoadResult r = load_scene_file(p);
    ASSERT_FALSE(r);
    EXPECT_TRUE(ContainsText(r.error, p.string()));
}

TEST(LoaderFile, ErrorsFromAFileNameThatFile) {
    TempDir dir;
    json j = BaseScene();
    j["objects"][2]["radius"] = -1;
    const fs::path p = dir.write("broken.json", j.dump(2));
    const LoadResult r = load_scene_file(p);
    EXPECT_TRUE(IsLoadError(r, p.string(), "objects[2].radius", "> 0"));
    EXPECT_FALSE(r.scene.has_value());
}

// --------------------------------------------------------------------------------------
// Rejections, one per case: FILE: PATH: expected ...
// --------------------------------------------------------------------------------------

struct ErrorCase {
    std::string name;
    std::function<void(json&)> edit;
    std::string path;      // the exact JSON path in the message
    std::string word;      // part of what was expected
    std::string raw = {};  // when set: replaces kSentinelText in the dumped text
};

void PrintTo(const ErrorCase& c, std::ostream* os) {
    *os << c.name;
}

class LoaderRejects : public ::testing::TestWithParam<ErrorCase> {};

TEST_P(LoaderRejects, WithFileAndPath) {
    const ErrorCase& c = GetParam();
    json j = BaseScene();
    c.edit(j);
    std::string text = j.dump(2);
    if (!c.raw.empty()) {
        const auto at = text.find(kSentinelText);
        ASSERT_NE(at, std::string::npos) << "the edit did not place the sentinel";
        text.replace(at, std::string(kSentinelText).size(), c.raw);
    }
    const LoadResult r = load_scene_text(text, kSceneName);
    EXPECT_TRUE(IsLoadError(r, kSceneName.string(), c.path, c.word));
}

// Shorthands for the edits.
json& obj(json& j, size_t i) {
    return j["objects"][i];
}
json& light(json& j, size_t i) {
    return j["lights"][i];
}
json& mat(json& j) {
    return j["materials"]["m"];
}
void ortho(json& j) {
    j["camera"] = {
        {"type", "orthographic"}, {"position", {0, 0, 5}}, {"look_at", {0, 0, 0}}, {"height", 2}};
}
void file_mesh(json& j, const std::string& file) {
    obj(j, 3).erase("vertices");
    obj(j, 3).erase("triangles");
    obj(j, 3)["file"] = file;
}

const std::vector<ErrorCase> kErrorCases = {
    // --- unknown keys ---
    {"UnknownRootKey", [](json& j) { j["bogus"] = 1; }, "bogus", "unknown"},
    {"UnknownImageKey", [](json& j) { j["image"]["depth"] = 3; }, "image.depth", "unknown"},
    {"UnknownCameraKey", [](json& j) { j["camera"]["zoom"] = 2; }, "camera.zoom", "expected"},
    {"UnknownLightKey", [](json& j) { light(j, 1)["radius"] = 1; }, "lights[1].radius", "expected"},
    {"UnknownMaterialKey", [](json& j) { mat(j)["roughness"] = 1; }, "materials.m.roughness",
     "unknown"},
    {"UnknownObjectKey", [](json& j) { obj(j, 2)["colour"] = 1; }, "objects[2].colour", "expected"},
    {"UnknownTransformKey",
     [](json& j) {
         obj(j, 3)["transform"] = {{"shear", 1}};
     },
     "objects[3].transform.shear", "unknown"},
    // --- known keys that do not apply ---
    {"FovYOnOrthographic",
     [](json& j) {
         ortho(j);
         j["camera"]["fov_y"] = 40;
     },
     "camera.fov_y", "apply"},
    {"HeightOnPerspective", [](json& j) { j["camera"]["height"] = 2; }, "camera.height", "apply"},
    {"FalloffOnDirectional", [](json& j) { light(j, 0)["falloff"] = "none"; }, "lights[0].falloff",
     "apply"},
    {"PositionOnDirectional",
     [](json& j) {
         light(j, 0)["position"] = {0, 1, 0};
     },
     "lights[0].position", "apply"},
    {"DirectionOnPoint",
     [](json& j) {
         light(j, 1)["direction"] = {0, 1, 0};
     },
     "lights[1].direction", "apply"},
    {"TransformOnSphere", [](json& j) { obj(j, 2)["transform"] = json::object(); },
     "objects[2].transform", "apply"},
    {"RadiusOnBox", [](json& j) { obj(j, 1)["radius"] = 1; }, "objects[1].radius", "apply"},
    {"SmoothOnPlane", [](json& j) { obj(j, 0)["smooth"] = true; }, "objects[0].smooth", "apply"},
    {"FileAndVerticesOnMesh", [](json& j) { obj(j, 3)["file"] = "x.obj"; }, "objects[3].vertices",
     "not both"},
    {"FileAndTrianglesOnMesh",
     [](json& j) {
         file_mesh(j, "x.obj");
         obj(j, 3)["triangles"] = {{0, 1, 2}};
     },
     "objects[3].triangles", "apply"},
    // --- wrong types ---
    {"StringForNumber", [](json& j) { obj(j, 2)["radius"] = "1"; }, "objects[2].radius", "number"},
    {"StringForFovY", [](json& j) { j["camera"]["fov_y"] = "40"; }, "camera.fov_y", "number"},
    {"NumberForBool", [](json& j) { light(j, 0)["shadows"] = 1; }, "lights[0].shadows",
     "true or false"},
    {"NumberForSmooth", [](json& j) { obj(j, 3)["smooth"] = 0; }, "objects[3].smooth",
     "true or false"},
    {"TwoElementVector",
     [](json& j) {
         obj(j, 2)["center"] = {0, 0};
     },
     "objects[2].center", "3 numbers"},
    {"FourElementVector",
     [](json& j) {
         j["camera"]["position"] = {0, 0, 5, 1};
     },
     "camera.position", "3 numbers"},
    {"NumberForVector", [](json& j) { j["background"] = 0; }, "background", "3 numbers"},
    {"StringInVector",
     [](json& j) {
         light(j, 0)["direction"] = {0, "-1", 0};
     },
     "lights[0].direction[1]", "number"},
    {"StringForInteger", [](json& j) { j["image"]["width"] = "320"; }, "image.width", "integer"},
    {"FractionForInteger", [](json& j) { j["image"]["height"] = 240.5; }, "image.height",
     "integer"},
    {"NumberForName", [](json& j) { j["name"] = 5; }, "name", "string"},
    {"NumberForDescription", [](json& j) { j["description"] = 5; }, "description", "string"},
    {"NumberForMaterialName", [](json& j) { obj(j, 2)["material"] = 1; }, "objects[2].material",
     "string"},
    {"ImageNotAnObject",
     [](json& j) {
         j["image"] = {320, 240};
     },
     "image", "object"},
    {"CameraNotAnObject", [](json& j) { j["camera"] = "perspective"; }, "camera", "object"},
    {"LightsNotAnArray", [](json& j) { j["lights"] = json::object(); }, "lights", "array"},
    {"LightNotAnObject", [](json& j) { light(j, 1) = 3; }, "lights[1]", "object"},
    {"MaterialsNotAnObject", [](json& j) { j["materials"] = json::array(); }, "materials",
     "object"},
    {"MaterialNotAnObject", [](json& j) { mat(j) = 1; }, "materials.m", "object"},
    {"ObjectsNotAnArray", [](json& j) { j["objects"] = 1; }, "objects", "array"},
    {"ObjectNotAnObject", [](json& j) { obj(j, 1) = "box"; }, "objects[1]", "object"},
    {"ValidationNotAnObject", [](json& j) { j["validation"] = 1; }, "validation", "object"},
    {"UnknownCameraType", [](json& j) { j["camera"]["type"] = "fisheye"; }, "camera.type",
     "perspective"},
    {"UnknownLightType", [](json& j) { light(j, 0)["type"] = "spot"; }, "lights[0].type",
     "directional"},
    {"UnknownObjectType", [](json& j) { obj(j, 1)["type"] = "cone"; }, "objects[1].type", "sphere"},
    {"UnknownSpecular", [](json& j) { mat(j)["specular"] = "ward"; }, "materials.m.specular",
     "blinn"},
    {"UnknownFresnel", [](json& j) { mat(j)["fresnel"] = "yes"; }, "materials.m.fresnel",
     "schlick"},
    {"UnknownFalloff", [](json& j) { light(j, 1)["falloff"] = "linear"; }, "lights[1].falloff",
     "inverse_square"},
    {"BoolForSpecular", [](json& j) { mat(j)["specular"] = true; }, "materials.m.specular",
     "phong"},
    {"StringForScale",
     [](json& j) {
         obj(j, 3)["transform"] = {{"scale", "big"}};
     },
     "objects[3].transform.scale", "number"},
    {"TwoElementScale",
     [](json& j) {
         obj(j, 3)["transform"] = {{"scale", {1, 2}}};
     },
     "objects[3].transform.scale", "3 numbers"},
    {"StringForFile",
     [](json& j) {
         file_mesh(j, "x");
         obj(j, 3)["file"] = 3;
     },
     "objects[3].file", "string"},
    {"TriangleOfTwo",
     [](json& j) {
         obj(j, 3)["triangles"] = {{0, 1}};
     },
     "objects[3].triangles[0]", "[i, j, k]"},
    {"VerticesNotAnArray", [](json& j) { obj(j, 3)["vertices"] = 1; }, "objects[3].vertices",
     "array"},
    // --- out of range ---
    {"RadiusZero", [](json& j) { obj(j, 2)["radius"] = 0; }, "objects[2].radius", "> 0"},
    {"RadiusNegative", [](json& j) { obj(j, 2)["radius"] = -1; }, "objects[2].radius", "> 0"},
    {"FovYZero", [](json& j) { j["camera"]["fov_y"] = 0; }, "camera.fov_y", "(0, 180)"},
    {"FovY180", [](json& j) { j["camera"]["fov_y"] = 180; }, "camera.fov_y", "(0, 180)"},
    {"FovYNegative", [](json& j) { j["camera"]["fov_y"] = -10; }, "camera.fov_y", "(0, 180)"},
    {"IorOne", [](json& j) { mat(j)["ior"] = 1; }, "materials.m.ior", "> 1"},
    {"IorHalf", [](json& j) { mat(j)["ior"] = 0.5; }, "materials.m.ior", "> 1"},
    {"OrthoHeightZero",
     [](json& j) {
         ortho(j);
         j["camera"]["height"] = 0;
     },
     "camera.height", "> 0"},
    {"OrthoHeightNegative",
     [](json& j) {
         ortho(j);
         j["camera"]["height"] = -2;
     },
     "camera.height", "> 0"},
    {"WidthZero", [](json& j) { j["image"]["width"] = 0; }, "image.width", "1..16384"},
    {"Width16385", [](json& j) { j["image"]["width"] = 16385; }, "image.width", "1..16384"},
    {"HeightZero", [](json& j) { j["image"]["height"] = 0; }, "image.height", "1..16384"},
    {"Height16385", [](json& j) { j["image"]["height"] = 16385; }, "image.height", "1..16384"},
    {"WidthNegative", [](json& j) { j["image"]["width"] = -320; }, "image.width", "1..16384"},
    {"SamplesNotSquare", [](json& j) { j["image"]["samples_per_pixel"] = 2; },
     "image.samples_per_pixel", "square"},
    {"SamplesTwelve", [](json& j) { j["image"]["samples_per_pixel"] = 12; },
     "image.samples_per_pixel", "square"},
    {"SamplesZero", [](json& j) { j["image"]["samples_per_pixel"] = 0; }, "image.samples_per_pixel",
     "integer"},
    {"NegativeMaterialColour",
     [](json& j) {
         mat(j)["color"] = {1, -0.1, 1};
     },
     "materials.m.color[1]", ">= 0"},
    {"NegativeLightColour",
     [](json& j) {
         light(j, 0)["color"] = {1, 1, -1};
     },
     "lights[0].color[2]", ">= 0"},
    {"NegativeBackground",
     [](json& j) {
         j["background"] = {-0.5, 0, 0};
     },
     "background[0]", ">= 0"},
    {"NegativeAmbient",
     [](json& j) {
         j["ambient"] = {0, -0.01, 0};
     },
     "ambient[1]", ">= 0"},
    {"NegativeKa", [](json& j) { mat(j)["ka"] = -0.1; }, "materials.m.ka", ">= 0"},
    {"NegativeKd", [](json& j) { mat(j)["kd"] = -1; }, "materials.m.kd", ">= 0"},
    {"NegativeKs", [](json& j) { mat(j)["ks"] = -0.5; }, "materials.m.ks", ">= 0"},
    {"NegativeIntensity", [](json& j) { light(j, 1)["intensity"] = -1; }, "lights[1].intensity",
     ">= 0"},
    {"NegativeShininess", [](json& j) { mat(j)["shininess"] = -1; }, "materials.m.shininess",
     ">= 0"},
    {"ZeroPlaneNormal",
     [](json& j) {
         obj(j, 0)["normal"] = {0, 0, 0};
     },
     "objects[0].normal", "non-zero"},
    {"ZeroDirection",
     [](json& j) {
         light(j, 0)["direction"] = {0, 0, 0};
     },
     "lights[0].direction", "non-zero"},
    {"ZeroUp",
     [](json& j) {
         j["camera"]["up"] = {0, 0, 0};
     },
     "camera.up", "non-zero"},
    {"BoxMinEqualsMax",
     [](json& j) {
         obj(j, 1)["max"] = {1, -1, 1};
     },
     "objects[1].max", "min < max"},
    {"BoxMinAboveMax",
     [](json& j) {
         obj(j, 1)["min"] = {-1, -1, 2};
     },
     "objects[1].max", "min < max"},
    {"ScaleZero",
     [](json& j) {
         obj(j, 3)["transform"] = {{"scale", 0}};
     },
     "objects[3].transform.scale", "non-zero"},
    {"ScaleComponentZero",
     [](json& j) {
         obj(j, 3)["transform"] = {{"scale", {1, 0, 1}}};
     },
     "objects[3].transform.scale", "non-zero"},
    // --- references and geometry ---
    {"UnknownMaterialName", [](json& j) { obj(j, 2)["material"] = "gold"; }, "objects[2].material",
     "unknown material"},
    {"CommentMaterialIsNotAMaterial",
     [](json& j) {
         j["materials"]["_gold"] = json::object();
         obj(j, 2)["material"] = "_gold";
     },
     "objects[2].material", "unknown material"},
    {"CameraPositionEqualsLookAt",
     [](json& j) {
         j["camera"]["look_at"] = {0, 0, 5};
     },
     "camera.look_at", "different"},
    {"CameraUpParallelToView",
     [](json& j) {
         j["camera"]["up"] = {0, 0, 1};
     },
     "camera.up", "parallel"},
    {"CameraUpAntiParallelToView",
     [](json& j) {
         j["camera"]["up"] = {0, 0, -3};
     },
     "camera.up", "parallel"},
    {"TriangleIndexOutOfRange",
     [](json& j) {
         obj(j, 3)["triangles"] = {{0, 1, 3}};
     },
     "objects[3].triangles[0][2]", "0..2"},
    {"TriangleIndexNegative",
     [](json& j) {
         obj(j, 3)["triangles"] = {{0, 1, 2}, {-1, 0, 1}};
     },
     "objects[3].triangles[1][0]", "0..2"},
    {"TriangleIndexFraction",
     [](json& j) {
         obj(j, 3)["triangles"] = {{0, 1.5, 2}};
     },
     "objects[3].triangles[0][1]", "integer"},
    {"NormalsCountMismatch",
     [](json& j) {
         obj(j, 3)["normals"] = {{0, 0, 1}, {0, 0, 1}};
     },
     "objects[3].normals", "one normal per vertex"},
    {"ZeroInlineNormalOnSmoothMesh",
     [](json& j) {
         obj(j, 3)["normals"] = {{0, 0, 1}, {0, 0, 0}, {0, 0, 1}};
     },
     "objects[3].normals[1]", "zero length"},
    {"MeshWithoutGeometry",
     [](json& j) {
         obj(j, 3).erase("vertices");
         obj(j, 3).erase("triangles");
     },
     "objects[3]", "file"},
    // --- missing required keys ---
    {"MissingFormat", [](json& j) { j.erase("format"); }, "format", "missing"},
    {"MissingName", [](json& j) { j.erase("name"); }, "name", "missing"},
    {"MissingCamera", [](json& j) { j.erase("camera"); }, "camera", "missing"},
    {"MissingCameraType", [](json& j) { j["camera"].erase("type"); }, "camera.type", "missing"},
    {"MissingFovY", [](json& j) { j["camera"].erase("fov_y"); }, "camera.fov_y", "missing"},
    {"MissingOrthoHeight",
     [](json& j) {
         ortho(j);
         j["camera"].erase("height");
     },
     "camera.height", "missing"},
    {"MissingCameraPosition", [](json& j) { j["camera"].erase("position"); }, "camera.position",
     "missing"},
    {"MissingCameraLookAt", [](json& j) { j["camera"].erase("look_at"); }, "camera.look_at",
     "missing"},
    {"MissingLightType", [](json& j) { light(j, 0).erase("type"); }, "lights[0].type", "missing"},
    {"MissingDirection", [](json& j) { light(j, 0).erase("direction"); }, "lights[0].direction",
     "missing"},
    {"MissingPointPosition", [](json& j) { light(j, 1).erase("position"); }, "lights[1].position",
     "missing"},
    {"MissingSphereRadius", [](json& j) { obj(j, 2).erase("radius"); }, "objects[2].radius",
     "missing"},
    {"MissingSphereCenter", [](json& j) { obj(j, 2).erase("center"); }, "objects[2].center",
     "missing"},
    {"MissingPlaneNormal", [](json& j) { obj(j, 0).erase("normal"); }, "objects[0].normal",
     "missing"},
    {"MissingBoxMin", [](json& j) { obj(j, 1).erase("min"); }, "objects[1].min", "missing"},
    {"MissingObjectType", [](json& j) { obj(j, 1).erase("type"); }, "objects[1].type", "missing"},
    {"MissingObjectMaterial", [](json& j) { obj(j, 2).erase("material"); }, "objects[2].material",
     "missing"},
    {"MissingMeshMaterial", [](json& j) { obj(j, 3).erase("material"); }, "objects[3].material",
     "missing"},
    {"MissingTriangles", [](json& j) { obj(j, 3).erase("triangles"); }, "objects[3].triangles",
     "missing"},
    // --- format and name ---
    {"WrongFormatVersion", [](json& j) { j["format"] = "shadeval-scene/2"; }, "format",
     "shadeval-scene/1"},
    {"WrongFormatType", [](json& j) { j["format"] = 1; }, "format", "shadeval-scene/1"},
    {"NameUppercase", [](json& j) { j["name"] = "Loader-Test"; }, "name", "[a-z0-9-]+"},
    {"NameWithSpace", [](json& j) { j["name"] = "loader test"; }, "name", "[a-z0-9-]+"},
    {"NameEmpty", [](json& j) { j["name"] = ""; }, "name", "[a-z0-9-]+"},
    {"NameUnderscore", [](json& j) { j["name"] = "loader_test"; }, "name", "[a-z0-9-]+"},
    {"NameNonAscii", [](json& j) { j["name"] = "caf\xc3\xa9"; }, "name", "[a-z0-9-]+"},
    // --- numbers that overflow to infinity ---
    {"InfiniteRadius", [](json& j) { obj(j, 2)["radius"] = kSentinel; }, "objects[2].radius",
     "finite", "1e999"},
    {"NegativeInfiniteCentre", [](json& j) { obj(j, 2)["center"] = {0, kSentinel, 0}; },
     "objects[2].center[1]", "finite", "-1e999"},
    {"InfiniteFovY", [](json& j) { j["camera"]["fov_y"] = kSentinel; }, "camera.fov_y", "finite",
     "1e999"},
    {"InfiniteWidth", [](json& j) { j["image"]["width"] = kSentinel; }, "image.width", "finite",
     "1e999"},
    {"InfiniteIntensity", [](json& j) { light(j, 1)["intensity"] = kSentinel; },
     "lights[1].intensity", "finite", "1e999"},
    {"InfiniteColour", [](json& j) { mat(j)["color"] = {kSentinel, 0, 0}; }, "materials.m.color[0]",
     "finite", "1e999"},
    {"InfiniteKa", [](json& j) { mat(j)["ka"] = kSentinel; }, "materials.m.ka", "finite", "1e999"},
    {"InfiniteVertex",
     [](json& j) { obj(j, 3)["vertices"] = {{0, 0, 0}, {kSentinel, 0, 0}, {0, 1, 0}}; },
     "objects[3].vertices[1][0]", "finite", "1e999"},
    {"InfiniteTranslate",
     [](json& j) { obj(j, 3)["transform"] = {{"translate", {0, 0, kSentinel}}}; },
     "objects[3].transform.translate[2]", "finite", "1e999"},
    {"InfiniteScale", [](json& j) { obj(j, 3)["transform"] = {{"scale", kSentinel}}; },
     "objects[3].transform.scale", "finite", "1e999"},
    {"InfiniteBackground", [](json& j) { j["background"] = {0, 0, kSentinel}; }, "background[2]",
     "finite", "1e999"},
    // Spec: "Every number must be finite" -- the validation block included.
    {"InfiniteValidationNumber", [](json& j) { j["validation"] = {{"tolerance", kSentinel}}; },
     "validation.tolerance", "finite", "1e999"},
    // --- OBJ paths (no file needed: rejected before or at reading) ---
    {"ObjMissingFile", [](json& j) { file_mesh(j, "meshes/absent.obj"); }, "objects[3].file",
     "absent.obj"},
    {"ObjAbsolutePath", [](json& j) { file_mesh(j, "/tmp/shadeval-absent.obj"); },
     "objects[3].file", "relative"},
    {"ObjEmptyPath", [](json& j) { file_mesh(j, ""); }, "objects[3].file", "relative"},
    {"ObjParentPath", [](json& j) { file_mesh(j, "../tri.obj"); }, "objects[3].file", "leaves"},
    {"ObjDotDotEscapesAfterDescending", [](json& j) { file_mesh(j, "meshes/../../tri.obj"); },
     "objects[3].file", "leaves"},
    {"ObjDotSlashParent", [](json& j) { file_mesh(j, "./../cases/tri.obj"); }, "objects[3].file",
     "leaves"},
};

INSTANTIATE_TEST_SUITE_P(LoaderSpec, LoaderRejects, ::testing::ValuesIn(kErrorCases),
                         [](const ::testing::TestParamInfo<ErrorCase>& case_info) {
                             return case_info.param.name;
                         });

// A finite, non-zero direction is valid even when its squared length overflows a double.
TEST(LoaderEdge, HugeFiniteDirectionIsAccepted) {
    json j = BaseScene();
    light(j, 0)["direction"] = {1e300, 1e300, 1e300};
    const LoadResult r = Load(j);
    ASSERT_TRUE(r) << r.error;
    ExpectVec(r.scene->lights[0].direction, dvec3(1.0 / std::sqrt(3.0)));
}

TEST(LoaderEdge, ScalarScaleAppliesToEveryAxis) {
    json j = BaseScene();
    obj(j, 3)["transform"] = {{"scale", -2}};
    const LoadResult r = Load(j);
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = std::get<Mesh>(r.scene->objects[3].shape);
    ExpectVec(m.positions[1], {-2, 0, 0}, 0.0);
    ExpectVec(m.positions[2], {0, -2, 0}, 0.0);
}

// --------------------------------------------------------------------------------------
// Meshes
// --------------------------------------------------------------------------------------

// Scene text with one mesh object (given as JSON, merged with the material).
std::string MeshScene(const json& mesh) {
    json j = MinimalScene();
    j["name"] = "mesh-test";
    j["materials"] = {{"m", json::object()}};
    json o = mesh;
    o["type"] = "mesh";
    o["material"] = "m";
    j["objects"] = json::array({o});
    return j.dump(2);
}

class LoaderMesh : public ::testing::Test {
  protected:
    TempDir dir_;

    // Writes OBJ files (rel path -> text) and a scene.json with the mesh; loads the file.
    LoadResult LoadObj(const std::string& obj_text, json mesh, const fs::path& rel = "m.obj") {
        dir_.write(rel, obj_text);
        if (!mesh.contains("file")) mesh["file"] = rel.generic_string();
        return load_scene_file(dir_.write("scene.json", MeshScene(mesh)));
    }
    static const Mesh& TheMesh(const LoadResult& r) {
        return std::get<Mesh>(r.scene->objects.at(0).shape);
    }
    // The normal at corner c of triangle t.
    static dvec3 CornerNormal(const Mesh& m, size_t t, size_t c) {
        return m.normals.at(m.normal_indices.at(t)[c]);
    }
};

using Tri = std::array<uint32_t, 3>;

TEST_F(LoaderMesh, PolygonsAreFanTriangulatedInFileOrder) {
    const std::string obj =
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 0\nv 3 0 0\nv 3 1 0\n"
        "f 1 2 3 4\n"    // quad -> (0,1,2) (0,2,3)
        "f 2 6 7 3 5\n"  // pentagon -> (1,5,6) (1,6,2) (1,2,4)
        "f 1 3 5\n";     // triangle -> (0,2,4)
    const LoadResult r = LoadObj(obj, {{"smooth", false}});
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = TheMesh(r);
    const std::vector<Tri> want = {{0, 1, 2}, {0, 2, 3}, {1, 5, 6},
                                   {1, 6, 2}, {1, 2, 4}, {0, 2, 4}};
    EXPECT_EQ(m.triangles, want);
    EXPECT_EQ(m.positions.size(), 7u);
    EXPECT_FALSE(m.smooth);
    EXPECT_TRUE(m.normals.empty());
    EXPECT_TRUE(m.normal_indices.empty());
}

TEST_F(LoaderMesh, PositionsAreReadInDoublePrecision) {
    const LoadResult r =
        LoadObj("v 0.1 0.2 0.3\nv 1.0000000001 0 0\nv 0 1 0\nf 1 2 3\n", json::object());
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = TheMesh(r);
    // Float would be off by ~1e-9; double by at most an ulp or so.
    EXPECT_NEAR(m.positions[0].x, 0.1, 1e-16);
    EXPECT_NEAR(m.positions[0].y, 0.2, 1e-16);
    EXPECT_NEAR(m.positions[0].z, 0.3, 1e-16);
    EXPECT_NEAR(m.positions[1].x, 1.0000000001, 1e-15);
}

TEST_F(LoaderMesh, NegativeIndicesCountBackFromTheEnd) {
    const std::string obj =
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
        "vn 0 0 1\nvn 0 0 2\n"
        "f -4//-2 -3//-1 -2//-2\n"   // (0,1,2)
        "f -1//-1 -4//-2 -2//-1\n";  // (3,0,2)
    const LoadResult r = LoadObj(obj, json::object());
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = TheMesh(r);
    const std::vector<Tri> want = {{0, 1, 2}, {3, 0, 2}};
    EXPECT_EQ(m.triangles, want);
    ASSERT_EQ(m.normal_indices.size(), 2u);
    for (size_t t = 0; t < 2; ++t)
        for (size_t c = 0; c < 3; ++c) ExpectVec(CornerNormal(m, t, c), {0, 0, 1});
}

TEST_F(LoaderMesh, OtherStatementsAreIgnored) {
    const std::string obj =
        "# a comment\nmtllib absent.mtl\no first\ng group\ns 1\nusemtl red\n"
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\n"
        "vn 0 0 1\n"
        "f 1/1 2/2 3/3\n"
        "o second\ng other\ns off\nusemtl blue\n"
        "f 1/1/1 3/3/1 4/2/1\n";
    const LoadResult r = LoadObj(obj, {{"smooth", false}});
    ASSERT_TRUE(r) << r.error;
    const std::vector<Tri> want = {{0, 1, 2}, {0, 2, 3}};
    EXPECT_EQ(TheMesh(r).triangles, want);
}

TEST_F(LoaderMesh, VnUsedWhenEveryCornerHasOneAndNormalised) {
    const std::string obj =
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
        "vn 0 0 2\nvn 0 3 3\nvn 5 0 0\n"
        "f 1//1 2//2 3//3\n"
        "f 2//3 4//1 3//2\n";
    // Inline normals are given too, but lose to a complete set of vn.
    const LoadResult r = LoadObj(obj, {{"normals", {{1, 0, 0}, {1, 0, 0}, {1, 0, 0}, {1, 0, 0}}}});
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = TheMesh(r);
    ASSERT_TRUE(m.smooth);
    ASSERT_EQ(m.normal_indices.size(), 2u);
    const dvec3 n1{0, 0, 1}, n2 = dvec3(0, 1, 1) / std::sqrt(2.0), n3{1, 0, 0};
    ExpectVec(CornerNormal(m, 0, 0), n1);
    ExpectVec(CornerNormal(m, 0, 1), n2);
    ExpectVec(CornerNormal(m, 0, 2), n3);
    ExpectVec(CornerNormal(m, 1, 0), n3);
    ExpectVec(CornerNormal(m, 1, 1), n1);
    ExpectVec(CornerNormal(m, 1, 2), n2);
}

TEST_F(LoaderMesh, PartialVnFallsBackToInlineNormals) {
    const std::string obj =
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 1 0 0\n"
        "f 1//1 2//1 3//1\n"
        "f 2 4 3\n";  // no vn here: the vn are not used at all
    const LoadResult r = LoadObj(obj, {{"normals", {{0, 0, 2}, {0, 3, 0}, {4, 0, 0}, {0, 0, -1}}}});
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = TheMesh(r);
    EXPECT_EQ(m.normal_indices, m.triangles);
    ASSERT_EQ(m.normals.size(), 4u);
    ExpectVec(m.normals[0], {0, 0, 1});
    ExpectVec(m.normals[1], {0, 1, 0});
    ExpectVec(m.normals[2], {1, 0, 0});
    ExpectVec(m.normals[3], {0, 0, -1});
}

TEST_F(LoaderMesh, PartialVnAndNoInlineNormalsFallBackToFacetSums) {
    const std::string obj =
        "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nv 0 0 1\nvn 1 0 0\n"
        "f 1//1 2//1 3//1 4//1\n"  // (0,1,2) (0,2,3): crosses (0,0,2), (0,0,2)
        "f 1 5 2\n";               // (0,4,1): (0,0,1) x (2,0,0) = (0,2,0)
    const LoadResult r = LoadObj(obj, json::object());
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = TheMesh(r);
    EXPECT_EQ(m.normal_indices, m.triangles);
    ASSERT_EQ(m.normals.size(), 5u);
    // The sums (0,2,4), (0,2,2), (0,0,4), (0,0,2), (0,2,0), normalised.
    ExpectVec(m.normals[0], dvec3(0, 1, 2) / std::sqrt(5.0));
    ExpectVec(m.normals[1], dvec3(0, 1, 1) / std::sqrt(2.0));
    ExpectVec(m.normals[2], {0, 0, 1});
    ExpectVec(m.normals[3], {0, 0, 1});
    ExpectVec(m.normals[4], {0, 1, 0});
}

TEST(LoaderMeshInline, FacetSumsAreNormalisedWorldSpaceCrossProducts) {
    // Object space: v0 (0,0,0), v1 (1,0,0), v2 (0,1,0), v3 (0,0,1); triangles (0,1,2), (0,3,1).
    // World: scale 2, then Rz(90): (x, y, z) -> (-y, x, z), then translate (5, 6, 7):
    // v0 (5,6,7), v1 (5,8,7), v2 (3,6,7), v3 (5,6,9).
    // Crosses: (v1-v0)x(v2-v0) = (0,2,0)x(-2,0,0) = (0,0,4); (v3-v0)x(v1-v0) =
    // (0,0,2)x(0,2,0) = (-4,0,0). Sums: v0 (-4,0,4), v1 (-4,0,4), v2 (0,0,4), v3 (-4,0,0),
    // normalised.
    json j = json::parse(MeshScene(json::parse(R"({
        "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
        "triangles": [[0, 1, 2], [0, 3, 1]],
        "transform": {"scale": 2, "rotate": [0, 0, 90], "translate": [5, 6, 7]}})")));
    const LoadResult r = Load(j);
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = std::get<Mesh>(r.scene->objects[0].shape);
    ExpectVec(m.positions[0], {5, 6, 7});
    ExpectVec(m.positions[1], {5, 8, 7});
    ExpectVec(m.positions[2], {3, 6, 7});
    ExpectVec(m.positions[3], {5, 6, 9});
    EXPECT_EQ(m.normal_indices, m.triangles);
    ASSERT_EQ(m.normals.size(), 4u);
    const double h = 1.0 / std::sqrt(2.0);
    ExpectVec(m.normals[0], {-h, 0, h}, 1e-12);
    ExpectVec(m.normals[1], {-h, 0, h}, 1e-12);
    ExpectVec(m.normals[2], {0, 0, 1}, 1e-12);
    ExpectVec(m.normals[3], {-1, 0, 0}, 1e-12);
}

TEST(LoaderMeshInline, NonUniformScaleWeighsFacetsByWorldArea) {
    // Scale [1, 2, 4]: world v0 (0,0,0), v1 (1,0,0), v2 (0,2,0), v3 (0,0,4). Facet crosses:
    // A (0,1,2): (1,0,0)x(0,2,0) = (0,0,2); B (0,3,1): (0,0,4)x(1,0,0) = (0,4,0);
    // C (0,2,3): (0,2,0)x(0,0,4) = (8,0,0). Sums: v0 A+B+C = (8,4,2), v1 A+B = (0,4,2),
    // v2 A+C = (8,0,2), v3 B+C = (8,4,0); each normalised. (Unnormalised, as before, the
    // sums' lengths 9.17, 4.47, 8.25, 8.94 would weight the interpolation: at A's centroid
    // normalize((16,8,6)) = (0.848, 0.424, 0.318) instead of (0.753, 0.544, 0.371).)
    json j = json::parse(MeshScene(json::parse(R"({
        "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
        "triangles": [[0, 1, 2], [0, 3, 1], [0, 2, 3]],
        "transform": {"scale": [1, 2, 4]}})")));
    const LoadResult r = Load(j);
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = std::get<Mesh>(r.scene->objects[0].shape);
    EXPECT_EQ(m.normal_indices, m.triangles);
    ASSERT_EQ(m.normals.size(), 4u);
    ExpectVec(m.normals[0], dvec3(8, 4, 2) / std::sqrt(84.0), 1e-15);
    ExpectVec(m.normals[1], dvec3(0, 4, 2) / std::sqrt(20.0), 1e-15);
    ExpectVec(m.normals[2], dvec3(8, 0, 2) / std::sqrt(68.0), 1e-15);
    ExpectVec(m.normals[3], dvec3(8, 4, 0) / std::sqrt(80.0), 1e-15);
    for (const dvec3& n : m.normals) EXPECT_NEAR(glm::length(n), 1.0, 1e-15);
    // The interpolated shading normal at A's centroid, as the renderer forms it.
    const dvec3 ns = glm::normalize(m.normals[0] + m.normals[1] + m.normals[2]);
    ExpectVec(ns, {0.75289, 0.54367, 0.37092}, 1e-5);
}

TEST(LoaderMeshInline, ZeroSumVertexTakesEachTrianglesFacetNormal) {
    // v0..v2 get two opposite facets that cancel: each corner takes its own triangle's unit
    // facet normal, (0,0,1) for (0,1,2) and (0,0,-1) for (0,2,1). v3 is used by no triangle.
    json j = json::parse(MeshScene(json::parse(R"({
        "vertices": [[0, 0, 0], [2, 0, 0], [0, 3, 0], [5, 5, 5]],
        "triangles": [[0, 1, 2], [0, 2, 1]]})")));
    const LoadResult r = Load(j);
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = std::get<Mesh>(r.scene->objects[0].shape);
    ASSERT_EQ(m.normal_indices.size(), 2u);
    for (size_t c = 0; c < 3; ++c) {
        ExpectVec(m.normals.at(m.normal_indices[0][c]), {0, 0, 1}, 0.0);
        ExpectVec(m.normals.at(m.normal_indices[1][c]), {0, 0, -1}, 0.0);
    }
}

TEST(LoaderMeshInline, TransformIsTranslateRzRyRxScale) {
    // p = (1,2,3); S [2,3,4] -> (2,6,12); Rx(90) -> (2,-12,6); Ry(90) -> (6,-12,-2);
    // Rz(90) -> (12,6,-2); + T (10,20,30) -> (22,26,28).
    // q = (0,1,0) with the spec's torus transform: scale 0.5, rotate [90,0,0],
    // translate [0,-0.6,1.5]: S -> (0,0.5,0); Rx(90) -> (0,0,0.5); -> (0,-0.6,2.0).
    json j = json::parse(MeshScene(json::parse(R"({
        "vertices": [[1, 2, 3], [0, 0, 0], [1, 0, 0]], "triangles": [[0, 1, 2]],
        "transform": {"scale": [2, 3, 4], "rotate": [90, 90, 90], "translate": [10, 20, 30]}})")));
    j["objects"].push_back(json::parse(R"({"type": "mesh", "material": "m",
        "vertices": [[0, 1, 0], [0, 0, 0], [1, 0, 0]], "triangles": [[0, 1, 2]],
        "transform": {"scale": 0.5, "rotate": [90, 0, 0], "translate": [0, -0.6, 1.5]}})"));
    const LoadResult r = Load(j);
    ASSERT_TRUE(r) << r.error;
    const Mesh& a = std::get<Mesh>(r.scene->objects[0].shape);
    ExpectVec(a.positions[0], {22, 26, 28});
    ExpectVec(a.positions[1], {10, 20, 30});
    ExpectVec(a.positions[2], {10, 20, 28});  // (1,0,0) -> S (2,0,0) -> Ry (0,0,-2) -> Rz same
    const Mesh& b = std::get<Mesh>(r.scene->objects[1].shape);
    ExpectVec(b.positions[0], {0, -0.6, 2.0});

    // The public helper agrees.
    MeshTransform t;
    t.scale = {2, 3, 4};
    t.rotate_deg = {90, 90, 90};
    ExpectVec(linear_part(t) * dvec3(1, 2, 3), {12, 6, -2});
}

TEST(LoaderMeshInline, SingleRotationsAreRightHanded) {
    auto rotated = [](dvec3 deg, dvec3 p) {
        MeshTransform t;
        t.rotate_deg = deg;
        return linear_part(t) * p;
    };
    ExpectVec(rotated({90, 0, 0}, {0, 1, 0}), {0, 0, 1});
    ExpectVec(rotated({0, 90, 0}, {0, 0, 1}), {1, 0, 0});
    ExpectVec(rotated({0, 0, 90}, {1, 0, 0}), {0, 1, 0});
    ExpectVec(rotated({0, 0, 30}, {1, 0, 0}), {std::sqrt(3.0) / 2, 0.5, 0});
}

TEST(LoaderMeshInline, GivenNormalsGoThroughTheInverseTransposeAndAreNormalised) {
    // M = Rz(90) * diag(1, 2, 1); M^-T = Rz(90) * diag(1, 1/2, 1).
    // (1,1,0) -> (1,0.5,0) -> (-0.5,1,0) -> (-1,2,0)/sqrt(5); (0,0,5) -> (0,0,1);
    // (1,0,0) -> (1,0,0) -> (0,1,0).
    json j = json::parse(MeshScene(json::parse(R"({
        "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [[0, 1, 2]],
        "normals": [[1, 1, 0], [0, 0, 5], [1, 0, 0]],
        "transform": {"scale": [1, 2, 1], "rotate": [0, 0, 90], "translate": [1, 1, 1]}})")));
    const LoadResult r = Load(j);
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = std::get<Mesh>(r.scene->objects[0].shape);
    ASSERT_EQ(m.normals.size(), 3u);
    EXPECT_EQ(m.normal_indices, m.triangles);
    ExpectVec(m.normals[0], dvec3(-1, 2, 0) / std::sqrt(5.0));
    ExpectVec(m.normals[1], {0, 0, 1});
    ExpectVec(m.normals[2], {0, 1, 0});
    for (const dvec3& n : m.normals) EXPECT_NEAR(glm::length(n), 1.0, 1e-15);
}

TEST_F(LoaderMesh, ObjNormalsGoThroughTheInverseTranspose) {
    const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 1 1 0\nf 1//1 2//1 3//1\n";
    const LoadResult r = LoadObj(obj, {{"transform", {{"scale", {1, 2, 1}}}}});
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = TheMesh(r);
    for (size_t c = 0; c < 3; ++c)
        ExpectVec(CornerNormal(m, 0, c), dvec3(2, 1, 0) / std::sqrt(5.0));
}

TEST(LoaderMeshInline, FlatMeshesKeepNoNormals) {
    // Given normals are ignored when flat, even a zero one.
    json j = json::parse(MeshScene(json::parse(R"({
        "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [[0, 1, 2]],
        "normals": [[0, 0, 1], [0, 0, 0], [0, 0, 1]], "smooth": false})")));
    const LoadResult r = Load(j);
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = std::get<Mesh>(r.scene->objects[0].shape);
    EXPECT_FALSE(m.smooth);
    EXPECT_TRUE(m.normals.empty());
    EXPECT_TRUE(m.normal_indices.empty());
}

TEST_F(LoaderMesh, FlatObjMeshIgnoresZeroVn) {
    const LoadResult r =
        LoadObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nf 1//1 2//1 3//1\n", {{"smooth", false}});
    ASSERT_TRUE(r) << r.error;
    EXPECT_TRUE(TheMesh(r).normals.empty());
    EXPECT_TRUE(TheMesh(r).normal_indices.empty());
}

TEST_F(LoaderMesh, ZeroLengthVnInASmoothMeshIsAnError) {
    const LoadResult r = LoadObj(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 0\nf 1//1 2//2 3//1\n", json::object());
    EXPECT_TRUE(
        IsLoadError(r, (dir_.path() / "scene.json").string(), "objects[0].file", "zero length"));
}

TEST_F(LoaderMesh, ObjVertexIndexOutOfRangeIsAnError) {
    const LoadResult r = LoadObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", json::object());
    EXPECT_TRUE(
        IsLoadError(r, (dir_.path() / "scene.json").string(), "objects[0].file", "out of range"));
}

TEST_F(LoaderMesh, ObjNormalIndexOutOfRangeIsAnError) {
    const LoadResult r =
        LoadObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n", json::object());
    EXPECT_TRUE(
        IsLoadError(r, (dir_.path() / "scene.json").string(), "objects[0].file", "out of range"));
}

TEST_F(LoaderMesh, MissingObjIsAnErrorNamingTheFile) {
    const LoadResult r =
        load_scene_file(dir_.write("scene.json", MeshScene({{"file", "meshes/absent.obj"}})));
    EXPECT_TRUE(
        IsLoadError(r, (dir_.path() / "scene.json").string(), "objects[0].file", "absent.obj"));
}

TEST_F(LoaderMesh, ObjPathIsRelativeToTheSceneFileFolder) {
    dir_.write("sub/meshes/tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    dir_.write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\n");  // a decoy
    const LoadResult r =
        load_scene_file(dir_.write("sub/scene.json", MeshScene({{"file", "meshes/tri.obj"}})));
    ASSERT_TRUE(r) << r.error;
    EXPECT_EQ(TheMesh(r).triangles.size(), 1u);
}

TEST_F(LoaderMesh, PathsThatStayInsideTheFolderAreAllowed) {
    dir_.write("meshes/tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    dir_.write("..tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");  // a name, not ".."
    for (const char* p : {"meshes/tri.obj", "./meshes/tri.obj", "meshes/../meshes/tri.obj",
                          "meshes/../..tri.obj", "..tri.obj"}) {
        const LoadResult r = load_scene_file(dir_.write("scene.json", MeshScene({{"file", p}})));
        EXPECT_TRUE(r) << p << ": " << r.error;
    }
}

TEST_F(LoaderMesh, ParentPathIsRejectedEvenWhenTheFileExists) {
    dir_.write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const fs::path scene = dir_.write("sub/scene.json", MeshScene({{"file", "../tri.obj"}}));
    const LoadResult r = load_scene_file(scene);
    EXPECT_TRUE(IsLoadError(r, scene.string(), "objects[0].file", "leaves"));
}

// --------------------------------------------------------------------------------------
// Strict inputs: empty and degenerate meshes, OBJ text and numbers, radiance, nesting
// --------------------------------------------------------------------------------------

TEST(LoaderStrict, InlineMeshWithNoTrianglesIsAnError) {
    const LoadResult r = Load(json::parse(MeshScene(
        {{"vertices", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}}, {"triangles", json::array()}})));
    EXPECT_TRUE(IsLoadError(r, kSceneName.string(), "objects[0].triangles",
                            "expected at least one triangle"));
}

TEST(LoaderStrict, InlineMeshOfZeroAreaTrianglesIsAnError) {
    // Collinear corners, and a repeated vertex: neither can be hit.
    const LoadResult r =
        Load(json::parse(MeshScene({{"vertices", {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {0, 1, 0}}},
                                    {"triangles", {{0, 1, 2}, {3, 3, 0}}},
                                    {"transform", {{"scale", {1, 2, 3}}}}})));
    EXPECT_TRUE(IsLoadError(r, kSceneName.string(), "objects[0].triangles",
                            "all 2 triangles of the mesh have zero area"));
}

TEST(LoaderStrict, OneTriangleWithAreaIsEnough) {
    const LoadResult r =
        Load(json::parse(MeshScene({{"vertices", {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {0, 1, 0}}},
                                    {"triangles", {{0, 1, 2}, {0, 1, 3}}}})));
    ASSERT_TRUE(r) << r.error;
    EXPECT_EQ(std::get<Mesh>(r.scene->objects[0].shape).triangles.size(), 2u);
}

// OBJ files that were silently read as nothing, as zeros or with triangles dropped.
struct ObjCase {
    std::string name, text, word;
};
void PrintTo(const ObjCase& c, std::ostream* os) {
    *os << c.name;
}
class LoaderObjRejects : public ::testing::TestWithParam<ObjCase> {};

TEST_P(LoaderObjRejects, NamingTheFileThePathAndTheLine) {
    TempDir dir;
    const ObjCase& c = GetParam();
    dir.write("m.obj", c.text);
    const fs::path scene = dir.write("scene.json", MeshScene({{"file", "m.obj"}}));
    const LoadResult r = load_scene_file(scene);
    EXPECT_TRUE(IsLoadError(r, scene.string(), "objects[0].file", c.word));
    EXPECT_TRUE(ContainsText(r.error, "m.obj"));
}

const std::string kTri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

// `count` copies of `line`: the OBJ checker reads 1 MiB blocks of whole lines, so files past
// a block must count their lines on across the blocks' edges.
std::string Repeat(const std::string& line, size_t count) {
    std::string s;
    s.reserve(line.size() * count);
    for (size_t i = 0; i < count; ++i) s += line;
    return s;
}
// A comment line, then CR LF lines, the CR of one of them the first block's last byte
// (index 2^20 - 1) and its LF the next block's first.
std::string CrLfAcrossTheBlockEdge() {
    const size_t block = size_t(1) << 20, line = 9;  // "v 0 0 0\r\n"
    const size_t first = block - 8 - line * 116000;  // CR of line 116001 at block - 1
    return "#" + std::string(first - 3, 'x') + "\r\n" + Repeat("v 0 0 0\r\n", 130000) +
           "v 0 nan 0\r\n";
}

INSTANTIATE_TEST_SUITE_P(
    LoaderStrict, LoaderObjRejects,
    ::testing::Values(
        ObjCase{"Empty", "", "no faces; expected at least one triangle"},
        ObjCase{"OnlyComments", "# nothing\nv 0 0 0\n", "no faces"},
        ObjCase{"TwoCornerFace", kTri + "f 1 2\n",
                "line 4: a face with 2 corners; expected at least 3"},
        ObjCase{"OneCornerFace", kTri + "f 1 2 3\nf 1\n", "line 5: a face with 1 corner;"},
        ObjCase{"NanCoordinate", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n",
                "line 2: nan is not finite"},
        ObjCase{"InfCoordinate", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n",
                "line 3: inf is not finite"},
        ObjCase{"WordCoordinate", "v 0 0 0\nv 1 abc 0\nv 0 1 0\nf 1 2 3\n",
                "line 2: \"abc\" is not a number"},
        ObjCase{"HugeCoordinate", "v 0 0 0\nv 1e999 0 0\nv 0 1 0\nf 1 2 3\n",
                "line 2: 1e999 is too large for a double"},
        ObjCase{"TrailingJunk", "v 0 0 0\nv 1,5 0 0\nv 0 1 0\nf 1 2 3\n",
                "line 2: \"1,5\" is not a number"},
        ObjCase{"TwoCoordinates", "v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
                "line 1: v with 2 numbers; expected v x y z"},
        ObjCase{"NanNormal", kTri + "vn 0 nan 1\nf 1//1 2//1 3//1\n", "line 4: nan is not finite"},
        ObjCase{"ShortNormal", kTri + "vn 0 1\nf 1//1 2//1 3//1\n", "line 4: vn with 2 numbers"},
        ObjCase{"BadCorner", kTri + "f 1 2 x\n", "line 4: face corner \"x\""},
        ObjCase{"ZeroIndex", kTri + "f 1 2 0\n", "line 4: face corner \"0\""},
        // tinyobjloader wrapped these into int: 4294967299 read as 3, 2^64 + 3 as -1.
        ObjCase{"IndexPast32Bits", kTri + "f 1 2 4294967299\n",
                "line 4: face corner \"4294967299\""},
        ObjCase{"IndexPast64Bits", kTri + "f 1 2 99999999999999999999\n",
                "line 4: face corner \"99999999999999999999\""},
        ObjCase{"NegativeIndexPast32Bits", kTri + "f 1 2 -4294967295\n",
                "line 4: face corner \"-4294967295\""},
        ObjCase{"BareFace", kTri + "f 1 2 3\nf\n", "line 5: a face with no corners"},
        ObjCase{"Utf16WithBom",
                std::string("\xFF\xFEv\0 \0"
                            "0\0 \0"
                            "0\0 \0"
                            "0\0\n\0",
                            18),
                "the file is UTF-16"},
        ObjCase{"Utf16WithoutBom",
                std::string("v\0 \0"
                            "0\0 \0"
                            "0\0 \0"
                            "0\0\n\0",
                            16),
                "line 1: a NUL byte"},
        ObjCase{"NulByte", kTri + std::string("f 1 2 3\0\n", 9), "line 4: a NUL byte"},
        ObjCase{"Latin1Comment", "# caf\xE9\n" + kTri + "f 1 2 3\n",
                "line 1: byte 0xE9 is not UTF-8"},
        ObjCase{"Utf8Bom", "\xEF\xBB\xBF" + kTri + "f 1 2 3\n", "UTF-8 byte-order mark"},
        ObjCase{"OnlyZeroAreaFaces", kTri + "v 2 0 0\nf 1 2 4\nf 1 1 3\n",
                "all 2 triangles of the mesh in OBJ file"},
        ObjCase{"ErrorPastTheFirstBlock", Repeat("v 0 0 0\n", 150000) + "v 1 nan 0\n",
                "line 150001: nan is not finite"},
        ObjCase{"CrLfAcrossTheBlockEdge", CrLfAcrossTheBlockEdge(),
                "line 130002: nan is not finite"},
        ObjCase{"LoneCrPastTheFirstBlock", Repeat("v 0 0 0\r", 150000) + "v 0 inf 0\r",
                "line 150001: inf is not finite"},
        ObjCase{"LastLineWithoutEnd", Repeat("v 0 0 0\n", 140000) + "f 1 2",
                "line 140001: a face with 2 corners"}),
    [](const ::testing::TestParamInfo<ObjCase>& case_info) { return case_info.param.name; });

TEST_F(LoaderMesh, Utf8CommentsCrLfAndLoneCrAreText) {
    // Line ends as tinyobjloader reads them; UTF-8 in a comment; + signs and exponents.
    const LoadResult r =
        LoadObj("# caf\xC3\xA9 \xE2\x9C\x93\r\nv 0 0 0\rv +1e0 0 0 # x\nv 0 1.0E+0 0\r\nf 1 2 3\n",
                json::object());
    ASSERT_TRUE(r) << r.error;
    const Mesh& m = TheMesh(r);
    ASSERT_EQ(m.positions.size(), 3u);
    ExpectVec(m.positions[1], {1, 0, 0}, 0.0);
    ExpectVec(m.positions[2], {0, 1, 0}, 0.0);
    EXPECT_EQ(m.triangles.size(), 1u);
}

TEST_F(LoaderMesh, TinyNumbersUnderflowAndAreAccepted) {
    const LoadResult r = LoadObj("v 0 0 1e-400\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", json::object());
    ASSERT_TRUE(r) << r.error;
    EXPECT_EQ(TheMesh(r).positions[0].z, 0.0);
}

TEST(LoaderStrict, RadianceOverflowingFloatNamesTheLightAndTheObject) {
    json j = BaseScene();
    j["lights"][1]["intensity"] = 1e308;
    const LoadResult r = Load(j);
    EXPECT_TRUE(IsLoadError(r, kSceneName.string(), "lights[1]", "on objects[0] (material \"m\")"));
    EXPECT_TRUE(ContainsText(r.error, "FLT_MAX/16"));
}

TEST(LoaderStrict, RadianceBoundSumsTheLights) {
    // Each light alone is 1.5e37 (kd 0.7 + ks 0.2 = 0.9, color 1): under FLT_MAX/16 = 2.13e37;
    // the two together, 2.7e37, are over it. The message names the larger one.
    json j = BaseScene();
    j["lights"][0]["intensity"] = 1.6e37;
    j["lights"][1]["intensity"] = 1.4e37;
    EXPECT_TRUE(IsLoadError(Load(j), kSceneName.string(), "lights[0]", "can reach 2.7e+37"));
    j["lights"][0]["intensity"] = 1.0e37;
    j["lights"][1]["intensity"] = 1.0e37;  // 1.8e37 + ambient 0.01
    EXPECT_TRUE(Load(j)) << Load(j).error;
}

TEST(LoaderStrict, AmbientAndBackgroundOverflowingFloatAreErrors) {
    json j = BaseScene();
    j["ambient"] = {1e300, 0, 0};
    EXPECT_TRUE(IsLoadError(Load(j), kSceneName.string(), "ambient", "in channel R"));
    j = BaseScene();
    j["background"] = {0, 0, 1e38};
    EXPECT_TRUE(IsLoadError(Load(j), kSceneName.string(), "background[2]", "FLT_MAX/16"));
}

// `depth` nested arrays around `inner`: "[[...inner...]]".
std::string Nested(size_t depth, const std::string& inner = "1") {
    return std::string(depth, '[') + inner + std::string(depth, ']');
}

TEST(LoaderStrict, DeepNestingIsAnErrorOnEveryField) {
    // 10^5 levels used to overflow the stack when the message dumped the value.
    const std::string deep = Nested(100000);
    const std::string base = R"({"format": "shadeval-scene/1", "name": "deep",
      "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0], "fov_y": 40},
      )";
    struct Case {
        std::string text, path;
    };
    const std::vector<Case> cases = {
        {base + "\"description\": " + deep + "}", "description[0][0][0]..."},
        {R"({"format": "shadeval-scene/1", "name": )" + deep + "}", "name[0][0][0]..."},
        {base + "\"objects\": " + deep + "}", "objects[0][0][0]..."},
        {base + "\"validation\": {\"_x\": " + deep + "}}", "validation._x[0][0]..."},
        {base + "\"image\": {\"width\": " + deep + "}}", "image.width[0][0]..."},
        {base + "\"_comment\": " + deep + "}", "_comment[0][0][0]..."},
        {deep, "[0][0][0][0]..."},
    };
    for (const auto& c : cases) {
        const LoadResult r = load_scene_text(c.text, kSceneName);
        EXPECT_TRUE(IsLoadError(r, kSceneName.string(), c.path, "nested more than 256 deep"));
    }
}

TEST(LoaderStrict, NestingUpTo256LevelsIsAccepted) {
    // The root object is level 1, "validation" 2, so 254 arrays inside reach level 256 (in
    // a `_` comment key, the one place of a validation object that takes any value).
    json j = MinimalScene();
    const std::string ok = j.dump().substr(0, j.dump().size() - 1) +
                           ", \"validation\": {\"_x\": " + Nested(254) + "}}";
    const LoadResult r = load_scene_text(ok, kSceneName);
    EXPECT_TRUE(r) << r.error;
    const std::string over = j.dump().substr(0, j.dump().size() - 1) +
                             ", \"validation\": {\"_x\": " + Nested(255) + "}}";
    EXPECT_TRUE(IsLoadError(load_scene_text(over, kSceneName), kSceneName.string(),
                            "validation._x[0][0]...", "nested more than 256 deep"));
}

// --------------------------------------------------------------------------------------
// docs/scene-format.md names every key and value the loader accepts
// --------------------------------------------------------------------------------------

TEST(LoaderDocs, SceneFormatDocNamesEveryAcceptedKeyAndValue) {
    std::ifstream in(fs::path(SHADEVAL_SOURCE_DIR) / "docs" / "scene-format.md");
    ASSERT_TRUE(in.good()) << "docs/scene-format.md is missing";
    const std::string doc{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    const std::vector<KeyList> lists = accepted_keys();
    size_t keys = 0;
    for (const KeyList& l : lists) {
        EXPECT_FALSE(l.keys.empty()) << l.where;
        for (const std::string& k : l.keys) {
            ++keys;
            EXPECT_NE(doc.find("`" + k + "`"), std::string::npos)
                << l.where << ": `" << k << "` is not in docs/scene-format.md";
        }
    }
    // The tables the loader checks with: 12 kinds of keys and 6 choices, 81 names in all.
    EXPECT_EQ(lists.size(), 18u);
    EXPECT_EQ(keys, 81u);
    // A key the loader does not accept must not be what makes this pass.
    EXPECT_EQ(doc.find("`samples`"), std::string::npos);
}

}  // namespace
}  // namespace shadeval

namespace shadeval {
namespace {

TEST(LoaderObjPath, SymlinkLeavingTheSceneFolderIsRejected) {
    namespace fs = std::filesystem;
    char tmpl[] = "/tmp/shadeval-symlink-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const fs::path root(tmpl);
    fs::create_directories(root / "scene");
    {
        std::ofstream obj(root / "outside.obj");
        obj << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    }
    fs::create_directory_symlink("..", root / "scene" / "up");
    const std::string text = R"({"format": "shadeval-scene/1", "name": "s",
      "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0], "fov_y": 40},
      "materials": {"m": {}},
      "objects": [{"type": "mesh", "file": "up/outside.obj", "material": "m"}]})";
    const LoadResult r = load_scene_text(text, root / "scene" / "s.json");
    EXPECT_FALSE(r);
    EXPECT_NE(r.error.find("objects[0].file"), std::string::npos) << r.error;
    EXPECT_NE(r.error.find("leaves the scene file's folder"), std::string::npos) << r.error;
    fs::remove_all(root);
}

}  // namespace
}  // namespace shadeval
