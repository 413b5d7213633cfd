// The validation suite in scenes/: every scene file loads, is named after its file, says what
// it tests, and renders (double, at its own settings) to a finite image that shows something;
// the required topics are all present and each scene has the features its topic names.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include <glm/geometric.hpp>

#include "reference/render.h"
#include "scene/loader.h"
#include "scene/scene.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;

const fs::path kScenes = fs::path(SHADEVAL_SOURCE_DIR) / "scenes";

// The topics the suite must cover, one file each (file name = scene name + ".json").
const std::vector<std::string> kRequiredTopics = {
    "phong-lobe",          "blinn-lobe",       "phong-vs-blinn-4n",    "fresnel",
    "multi-light-colours", "point-falloff",    "plane-shadows",        "ortho-constant-h",
    "smooth-mesh-obj",     "grazing-light",    "camera-inside-sphere", "far-offset",
    "flat-mesh",           "boxes-and-samples"};

std::vector<fs::path> scene_files() {
    std::vector<fs::path> files;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(kScenes, ec))
        if (entry.is_regular_file() && entry.path().extension() == ".json")
            files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    return files;
}

bool is_identifier(const std::string& s) {
    return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-';
    });
}

Scene load_or_fail(const fs::path& file) {
    LoadResult r = load_scene_file(file);
    EXPECT_TRUE(r.scene.has_value()) << r.error;
    return r.scene ? *r.scene : Scene{};
}

bool scene_exists(const std::string& name) {
    return fs::is_regular_file(kScenes / (name + ".json"));
}

int64_t triangle_count(const Scene& scene, bool smooth_only) {
    int64_t n = 0;
    for (const Object& o : scene.objects)
        if (const auto* m = std::get_if<Mesh>(&o.shape); m && (m->smooth || !smooth_only))
            n += int64_t(m->triangles.size());
    return n;
}

// ---------------------------------------------------------------------------------------
// Every scene, one test each.

class SuiteScene : public ::testing::TestWithParam<fs::path> {};

TEST_P(SuiteScene, LoadsAndRenders) {
    const fs::path file = GetParam();
    const LoadResult loaded = load_scene_file(file);
    ASSERT_TRUE(loaded.scene.has_value()) << loaded.error;
    const Scene& scene = *loaded.scene;

    EXPECT_EQ(scene.name, file.stem().string()) << "the file must be named after the scene";
    EXPECT_TRUE(is_identifier(scene.name)) << "'" << scene.name << "' is not [a-z0-9-]+";
    EXPECT_FALSE(scene.description.empty()) << "the description says what the scene tests";
    EXPECT_FALSE(scene.objects.empty());

    RenderOptions options;
    options.precision = Precision::Double;
    const auto t0 = std::chrono::steady_clock::now();
    const RenderResult img = render(scene, options);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    RecordProperty("render_seconds", std::to_string(seconds));  // speed: see perf/

    ASSERT_EQ(img.width, scene.image.width);
    ASSERT_EQ(img.height, scene.image.height);
    const size_t pixels = size_t(img.width) * size_t(img.height);
    ASSERT_EQ(img.rgb.size(), pixels * 3);
    ASSERT_EQ(img.aux.id.size(), pixels);

    size_t bad = 0, negative = 0, hit = 0, not_background = 0;
    for (size_t p = 0; p < pixels; ++p) {
        bool differs = false;
        for (size_t c = 0; c < 3; ++c) {
            const float v = img.rgb[p * 3 + c];
            if (!std::isfinite(v)) ++bad;
            if (v < 0.0f) ++negative;
            if (double(v) != double(float(scene.background[int(c)]))) differs = true;
        }
        if (img.aux.id[p] != kNoObject) ++hit;
        if (differs) ++not_background;
    }
    EXPECT_EQ(bad, 0u) << "NaN or Inf values in the image";
    EXPECT_EQ(negative, 0u) << "negative radiance (every term of the model is >= 0)";
    EXPECT_GT(hit, 0u) << "every pixel is background: the camera sees nothing";
    EXPECT_GT(not_background, 0u) << "every pixel has the background colour";
}

// Float against double on interior pixels: those whose 3x3 neighbourhood agrees in object,
// triangle and occlusion bits in the double render (the spec's edge rule, border excluded).
// A pixel whose float render sees another object or other shadows there is a "flip".
TEST_P(SuiteScene, FloatAgreesWithDoubleOnInteriorPixels) {
    const LoadResult loaded = load_scene_file(GetParam());
    ASSERT_TRUE(loaded.scene.has_value()) << loaded.error;
    const Scene& scene = *loaded.scene;
    RenderOptions f;
    f.precision = Precision::Float;
    const RenderResult a = render(scene), b = render(scene, f);
    const int w = a.width, h = a.height, nc = a.aux.shadow_channels;
    auto same = [&](const RenderResult& r, size_t p, size_t q) {
        if (r.aux.id[p] != r.aux.id[q] || r.aux.face[p] != r.aux.face[q]) return false;
        if (!r.aux.mixed.empty() && (r.aux.mixed[p] || r.aux.mixed[q])) return false;
        for (int c = 0; c < nc; ++c)
            if (r.aux.shadow[p * size_t(nc) + size_t(c)] !=
                r.aux.shadow[q * size_t(nc) + size_t(c)])
                return false;
        return true;
    };
    double max_err = 0.0;
    int flips = 0, interior = 0;
    for (int j = 1; j + 1 < h; ++j)
        for (int i = 1; i + 1 < w; ++i) {
            const size_t p = size_t(j) * size_t(w) + size_t(i);
            bool in = true;
            for (int dj = -1; dj <= 1 && in; ++dj)
                for (int di = -1; di <= 1 && in; ++di)
                    in = same(a, p, size_t(j + dj) * size_t(w) + size_t(i + di));
            if (!in) continue;
            ++interior;
            bool flipped = a.aux.id[p] != b.aux.id[p] || a.aux.face[p] != b.aux.face[p];
            for (int c = 0; c < nc; ++c)
                flipped = flipped || a.aux.shadow[p * size_t(nc) + size_t(c)] !=
                                         b.aux.shadow[p * size_t(nc) + size_t(c)];
            if (flipped) {
                ++flips;
                continue;
            }
            for (size_t c = 0; c < 3; ++c) {
                const double va = a.rgb[p * 3 + c], vb = b.rgb[p * 3 + c];
                max_err = std::max(max_err, std::abs(va - vb) / std::max(1.0, std::abs(va)));
            }
        }
    RecordProperty("float_max_rel_error", std::to_string(max_err));
    EXPECT_GT(interior, 0);
    // The stated bound for float: 2e-5 relative to max(1, |value|) on interior pixels.
    EXPECT_LE(max_err, 2e-5) << GetParam();
    // Known float limit (docs/conventions.md): a hit within float precision of a concave
    // mesh crease can be shadowed by its neighbour; no more than 1 in 10^4 interior pixels.
    EXPECT_LE(flips, interior / 10000) << GetParam() << ": " << flips << " of " << interior;
    std::fprintf(stderr, "%s: float vs double max %.3g over %d interior pixels, %d flips\n",
                 scene.name.c_str(), max_err, interior, flips);
}

std::string param_name(const ::testing::TestParamInfo<fs::path>& info) {
    std::string s = info.param.stem().string();
    for (char& c : s)
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9'))) c = '_';
    return s.empty() ? "unnamed" : s;
}

INSTANTIATE_TEST_SUITE_P(Suite, SuiteScene, ::testing::ValuesIn(scene_files()), param_name);
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(SuiteScene);

// ---------------------------------------------------------------------------------------
// The suite as a whole.

TEST(SuiteContents, HasEnoughScenesWithDistinctNames) {
    const auto files = scene_files();
    EXPECT_GE(files.size(), 10u) << "scenes/ holds " << files.size() << " scene files";
    std::set<std::string> names;
    for (const auto& f : files) {
        const LoadResult r = load_scene_file(f);
        if (r.scene) {
            EXPECT_TRUE(names.insert(r.scene->name).second) << r.scene->name;
        }
    }
}

TEST(SuiteContents, RequiredTopicsExist) {
    for (const auto& topic : kRequiredTopics) {
        SCOPED_TRACE(topic);
        const fs::path file = kScenes / (topic + ".json");
        ASSERT_TRUE(fs::is_regular_file(file)) << "missing required scene " << file;
        const LoadResult r = load_scene_file(file);
        ASSERT_TRUE(r.scene.has_value()) << r.error;
        EXPECT_EQ(r.scene->name, topic);
    }
}

TEST(SuiteContents, SmoothMeshSceneHasAtLeast50000Triangles) {
    if (!scene_exists("smooth-mesh-obj")) GTEST_FAIL() << "smooth-mesh-obj.json is missing";
    const Scene s = load_or_fail(kScenes / "smooth-mesh-obj.json");
    EXPECT_GE(triangle_count(s, /*smooth_only=*/true), 50000);
    EXPECT_TRUE(fs::is_regular_file(kScenes / "meshes" / "make_torus.py"))
        << "the generator of the OBJ is part of the suite";
}

// The generated OBJ mixes triangles and quads, so the spec's fan rule is exercised, and has
// no vn lines, so its normals come from the facet-sum rule.
TEST(SuiteContents, TorusObjHasQuadsAndNoNormals) {
    std::ifstream in(kScenes / "meshes" / "bumpy_torus.obj");
    ASSERT_TRUE(in.good());
    std::string line;
    int triangles = 0, quads = 0, normals = 0;
    while (std::getline(in, line)) {
        if (line.rfind("vn ", 0) == 0) ++normals;
        if (line.rfind("f ", 0) != 0) continue;
        std::istringstream ls(line.substr(2));
        std::string corner;
        int corners = 0;
        while (ls >> corner) ++corners;
        if (corners == 3) ++triangles;
        if (corners == 4) ++quads;
    }
    EXPECT_GT(triangles, 0);
    EXPECT_GT(quads, 0);
    EXPECT_EQ(normals, 0);
}

// ---------------------------------------------------------------------------------------
// Each topic's scene has the features its name promises.

class SuiteTopic : public ::testing::Test {
  protected:
    Scene get(const std::string& name) {
        EXPECT_TRUE(scene_exists(name)) << name << ".json is missing";
        return scene_exists(name) ? load_or_fail(kScenes / (name + ".json")) : Scene{};
    }
    static const Material& mat(const Scene& s, const Object& o) {
        return s.materials[size_t(o.material)];
    }
    template <class T>
    static int count(const Scene& s) {
        return int(std::count_if(s.objects.begin(), s.objects.end(), [](const Object& o) {
            return std::holds_alternative<T>(o.shape);
        }));
    }
};

TEST_F(SuiteTopic, PhongAndBlinnLobes) {
    for (const auto& [name, model] : std::map<std::string, SpecularModel>{
             {"phong-lobe", SpecularModel::Phong}, {"blinn-lobe", SpecularModel::Blinn}}) {
        SCOPED_TRACE(name);
        const Scene s = get(name);
        ASSERT_GE(count<Sphere>(s), 1);
        bool found = false;
        for (const Object& o : s.objects)
            if (std::holds_alternative<Sphere>(o.shape) && mat(s, o).specular == model &&
                mat(s, o).ks > 0 && mat(s, o).shininess > 1)
                found = true;
        EXPECT_TRUE(found) << "a sphere with a specular lobe of the named model";
        EXPECT_FALSE(s.lights.empty());
    }
}

TEST_F(SuiteTopic, PhongVsBlinnUsesFourTimesTheExponent) {
    const Scene s = get("phong-vs-blinn-4n");
    std::vector<double> phong, blinn;
    for (const Object& o : s.objects) {
        if (!std::holds_alternative<Sphere>(o.shape)) continue;
        const Material& m = mat(s, o);
        (m.specular == SpecularModel::Phong ? phong : blinn).push_back(m.shininess);
    }
    bool pair = false;
    for (double n : phong)
        for (double b : blinn) pair = pair || (n > 0 && b == 4 * n);
    EXPECT_TRUE(pair) << "a Phong sphere with n beside a Blinn sphere with 4n";
}

TEST_F(SuiteTopic, FresnelHasSchlickAndExact) {
    const Scene s = get("fresnel");
    std::set<FresnelModel> models;
    for (const Object& o : s.objects) {
        const Material& m = mat(s, o);
        if (m.fresnel == FresnelModel::None) continue;
        models.insert(m.fresnel);
        EXPECT_EQ(m.ks, 1.0);
        EXPECT_EQ(m.ior, 1.5);
    }
    EXPECT_TRUE(models.count(FresnelModel::Schlick));
    EXPECT_TRUE(models.count(FresnelModel::Exact));
}

TEST_F(SuiteTopic, MultiLightColoursHasRedGreenBlue) {
    const Scene s = get("multi-light-colours");
    std::set<int> dominant;  // channel that dominates each light's colour
    for (const Light& l : s.lights) {
        const dvec3 c = l.color;
        for (int i = 0; i < 3; ++i)
            if (c[i] > 0 && c[i] >= 2 * c[(i + 1) % 3] && c[i] >= 2 * c[(i + 2) % 3])
                dominant.insert(i);
    }
    EXPECT_EQ(dominant.size(), 3u) << "a red, a green and a blue light";
}

TEST_F(SuiteTopic, PointFalloffHasBothFalloffs) {
    const Scene s = get("point-falloff");
    bool inv = false, none = false;
    for (const Light& l : s.lights) {
        if (l.type != LightType::Point) continue;
        inv = inv || l.falloff == Falloff::InverseSquare;
        none = none || l.falloff == Falloff::None;
    }
    EXPECT_TRUE(inv);
    EXPECT_TRUE(none);
    EXPECT_GE(count<Plane>(s), 1);
    EXPECT_GE(count<Sphere>(s), 1);
}

TEST_F(SuiteTopic, PlaneShadowsAndFarOffset) {
    for (const char* name : {"plane-shadows", "far-offset"}) {
        SCOPED_TRACE(name);
        const Scene s = get(name);
        EXPECT_GE(count<Plane>(s), 1);
        EXPECT_GE(count<Sphere>(s), 1);
        EXPECT_GE(count<Box>(s), 1);
        const auto shadowless = std::count_if(s.lights.begin(), s.lights.end(),
                                              [](const Light& l) { return !l.shadows; });
        EXPECT_EQ(shadowless, 1) << "one light with shadows: false";
        EXPECT_LT(shadowless, std::ptrdiff_t(s.lights.size())) << "and one casting shadows";
    }
    const Scene far = get("far-offset");
    EXPECT_GE(glm::length(far.camera.position), 5e4);
    for (const Object& o : far.objects)
        if (const auto* sp = std::get_if<Sphere>(&o.shape)) {
            EXPECT_GE(glm::length(sp->center), 5e4);
        }
}

TEST_F(SuiteTopic, OrthoConstantHalfVector) {
    const Scene s = get("ortho-constant-h");
    EXPECT_EQ(s.camera.type, CameraType::Orthographic);
    ASSERT_FALSE(s.lights.empty());
    for (const Light& l : s.lights) EXPECT_EQ(l.type, LightType::Directional);
    bool blinn = false;
    for (const Object& o : s.objects) blinn = blinn || mat(s, o).specular == SpecularModel::Blinn;
    EXPECT_TRUE(blinn);
}

TEST_F(SuiteTopic, GrazingLightIsNearlyParallelToAPlane) {
    const Scene s = get("grazing-light");
    bool grazing = false;
    for (const Object& o : s.objects) {
        const auto* pl = std::get_if<Plane>(&o.shape);
        if (!pl) continue;
        for (const Light& l : s.lights) {
            if (l.type != LightType::Directional) continue;
            const double ndotl = -glm::dot(pl->normal, glm::normalize(l.direction));
            grazing = grazing || (ndotl > 0 && ndotl < 0.1);
        }
    }
    EXPECT_TRUE(grazing) << "a directional light with 0 < N.L < 0.1 on a plane";
}

TEST_F(SuiteTopic, CameraAndLightInsideASphere) {
    const Scene s = get("camera-inside-sphere");
    bool inside = false;
    for (const Object& o : s.objects) {
        const auto* sp = std::get_if<Sphere>(&o.shape);
        if (!sp || glm::length(s.camera.position - sp->center) >= sp->radius) continue;
        for (const Light& l : s.lights)
            inside = inside || (l.type == LightType::Point &&
                                glm::length(l.position - sp->center) < sp->radius);
    }
    EXPECT_TRUE(inside) << "the camera and a point light inside one sphere";
}

TEST_F(SuiteTopic, FlatMeshIsFlatAndTransformed) {
    const Scene s = get("flat-mesh");
    EXPECT_GT(triangle_count(s, /*smooth_only=*/false), 0);
    EXPECT_EQ(triangle_count(s, /*smooth_only=*/true), 0) << "every mesh has smooth: false";
    // The transform is checked in the JSON itself: the loaded mesh is already in world space.
    std::ifstream in(kScenes / "flat-mesh.json");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (const char* key : {"\"transform\"", "\"scale\"", "\"rotate\"", "\"translate\""})
        EXPECT_NE(text.find(key), std::string::npos) << key;
}

TEST_F(SuiteTopic, BoxesAndSamplesSupersamples) {
    const Scene s = get("boxes-and-samples");
    EXPECT_GE(s.image.k, 2);
    EXPECT_GE(count<Box>(s), 2);
}

}  // namespace
}  // namespace shadeval
