// The Blender exporter: the generated script's data, its immunity to injection, the runner's
// failures, and matched-mode renders of the suite against the reference.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "compare/highlights.h"
#include "compare/masks.h"
#include "exporters/blender/blender_export.h"
#include "exporters/blender/blender_server.h"
#include "exporters/common/external.h"
#include "reference/render.h"
#include "scene/loader.h"
#include "tests/test_util.h"
#include "validate/renderers.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path fresh_dir(const std::string& name) {
    const fs::path dir = fs::temp_directory_path() / ("shadeval-blender-test-" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

Scene load_text(const std::string& text) {
    LoadResult r = load_scene_text(text, "test.json");
    EXPECT_TRUE(r) << r.error;
    return r ? *r.scene : Scene{};
}

// The JSON the script decodes: the base64 between the quotes of b64decode("...").
json embedded_json(const std::string& script) {
    const std::string open = "b64decode(\"";
    const size_t a = script.find(open) + open.size();
    const size_t b = script.find('"', a);
    return json::parse(blender::base64_decode(script.substr(a, b - a)));
}

dvec3 as_vec(const json& j) {
    return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

const char* kFarScene = R"({
  "format": "shadeval-scene/1", "name": "far",
  "image": {"width": 40, "height": 30},
  "camera": {"type": "perspective", "position": [100000, 100003, 100007],
             "look_at": [100000, 100000, 100000], "fov_y": 45},
  "lights": [{"type": "point", "position": [100001, 100005, 100006]},
             {"type": "directional", "direction": [1, -1, 0], "intensity": 0.5}],
  "materials": {"m": {"color": [0.5, 0.25, 0.125], "ks": 0.5, "shininess": 7,
                      "specular": "blinn", "fresnel": "exact", "ior": 1.7}},
  "objects": [{"type": "sphere", "center": [99998.7, 100000.9, 100000], "radius": 0.9,
               "material": "m"},
              {"type": "plane", "point": [100000, 100000, 100000], "normal": [0, 1, 0], "material": "m"},
              {"type": "plane", "point": [100000, 100000, 99997], "normal": [0, 1, 2],
               "material": "m"},
              {"type": "box", "min": [100000.6, 100000, 99999.4], "max": [100001.8, 100001.2,
               100000.6], "material": "m"}]
})";

TEST(BlenderExport, EmbeddedJsonHoldsTheSceneRelativeToTheEye) {
    const Scene scene = load_text(kFarScene);
    const json j = embedded_json(blender::script_text(scene, 2));
    const dvec3 eye = scene.camera.position;
    EXPECT_EQ(j["name"], "far");
    EXPECT_EQ(j["k"], 2);
    EXPECT_EQ(as_vec(j["eye"]), eye);
    EXPECT_EQ(as_vec(j["camera"]["forward"]), scene.camera.forward());
    EXPECT_EQ(as_vec(j["camera"]["up"]), scene.camera.true_up());
    EXPECT_EQ(j["camera"]["fov_y"], 45.0);
    // Eye subtracted in double, before any float32: exactly these numbers.
    EXPECT_EQ(as_vec(j["objects"][0]["center"]), dvec3(1e5 - 1.3, 1e5 + 0.9, 1e5) - eye);
    EXPECT_EQ(j["objects"][0]["radius"], 0.9);
    EXPECT_FALSE(j["objects"][0]["camera_inside"]);
    EXPECT_EQ(as_vec(j["lights"][0]["position"]), dvec3(1e5 + 1, 1e5 + 5, 1e5 + 6) - eye);
    EXPECT_EQ(j["lights"][0]["falloff"], "none");
    EXPECT_EQ(as_vec(j["lights"][1]["direction"]), glm::normalize(dvec3(1, -1, 0)));
    EXPECT_EQ(as_vec(j["lights"][1]["radiance"]), dvec3(0.5));
    const json& m = j["materials"][0];
    EXPECT_EQ(as_vec(m["color"]), dvec3(0.5, 0.25, 0.125));
    EXPECT_EQ(m["specular"], "blinn");
    EXPECT_EQ(m["fresnel"], "exact");
    EXPECT_EQ(m["ior"], 1.7);
    // Planes: every ring vertex on the plane; axis-aligned ones exactly (one float for y).
    for (int i : {1, 2}) {
        const Plane& plane = std::get<Plane>(scene.objects[size_t(i)].shape);
        const auto& pos = j["objects"][i]["positions"];
        ASSERT_GT(pos.size(), 12u);
        double reach = 0.0;
        for (size_t v = 0; v < pos.size(); v += 3) {
            const dvec3 p(pos[v].get<double>(), pos[v + 1].get<double>(), pos[v + 2].get<double>());
            EXPECT_NEAR(glm::dot(p - (plane.point - eye), plane.normal), 0.0,
                        1e-14 * std::max(1.0, glm::length(p)));
            if (i == 1) {
                EXPECT_EQ(p.y, -3.0);
            }
            reach = std::max(reach, glm::length(p));
        }
        EXPECT_GT(reach, 1e6);  // beyond the last pixel above the horizon
    }
    // The box: 8 corners relative to the eye, 12 outward triangles.
    const auto& box = j["objects"][3];
    EXPECT_EQ(box["triangles"].size(), 36u);
    EXPECT_EQ(box["positions"][0], 1e5 + 0.6 - eye.x);
    EXPECT_EQ(box["positions"][21], 1e5 + 1.8 - eye.x);
}

TEST(BlenderExport, SmoothMeshCarriesCornerNormals) {
    const Scene scene = load_text(R"({
      "format": "shadeval-scene/1", "name": "tri",
      "camera": {"type": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0],
                 "height": 2},
      "materials": {"m": {}},
      "objects": [{"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                   "triangles": [[0, 1, 2]], "normals": [[0, 0, 1], [0, 1, 1], [1, 0, 1]],
                   "material": "m"}]})");
    const json j = embedded_json(blender::script_text(scene, 1));
    const json& mesh = j["objects"][0];
    EXPECT_TRUE(mesh["smooth"]);
    EXPECT_EQ(mesh["positions"][3], 1.0);
    EXPECT_EQ(mesh["positions"][5], -5.0);  // z - eye.z
    ASSERT_EQ(mesh["corner_normals"].size(), 9u);
    EXPECT_NEAR(mesh["corner_normals"][4].get<double>(), std::sqrt(0.5), 1e-15);
    EXPECT_EQ(j["camera"]["height"], 2.0);
}

// Physical mode samples to a noise target (Cycles' adaptive sampling), the old fixed count
// per output pixel being the cap; an explicit count (the bench's points) is fixed.
TEST(BlenderExport, PhysicalSamplingIsANoiseTargetUnlessACountIsGiven) {
    using V = std::vector<std::string>;
    EXPECT_EQ(blender::physical_sampling(1, {}),
              (V{"--samples", "128", "--adaptive-threshold", "0.02", "--min-samples", "16"}));
    EXPECT_EQ(blender::physical_sampling(2, {}),
              (V{"--samples", "32", "--adaptive-threshold", "0.02", "--min-samples", "16"}));
    // k = 3: ceil(128 / 9) = 15, raised to 16, so every pixel gets the 16.
    EXPECT_EQ(blender::physical_sampling(3, {}),
              (V{"--samples", "16", "--adaptive-threshold", "0.02", "--min-samples", "16"}));
    EXPECT_EQ(blender::physical_sampling(1, 256), (V{"--samples", "256"}));
}

TEST(BlenderExport, Base64RoundTrips) {
    const std::string binary("\xff\x00\x80 \"'\\", 7);
    for (const std::string& s : {std::string(), std::string("a"), std::string("ab"),
                                 std::string("abc"), std::string("abcd"), binary})
        EXPECT_EQ(blender::base64_decode(blender::base64_encode(s)), s);
    EXPECT_EQ(blender::base64_encode("Man"), "TWFu");
    EXPECT_EQ(blender::base64_encode("Ma"), "TWE=");
}

// The script is exporters/blender/shadeval_blender.py, embedded byte for byte at build time,
// with the one placeholder that script_text fills in (and nothing else changed).
TEST(BlenderExport, TemplateIsTheEmbeddedSourceFile) {
    const std::string source =
        test::read_text(SHADEVAL_SOURCE_DIR "/exporters/blender/shadeval_blender.py");
    ASSERT_FALSE(source.empty());
    EXPECT_EQ(std::string(blender::kScriptTemplate), source);
    const std::string marker = "@SCENE_BASE64@";
    const size_t at = source.find(marker);
    ASSERT_NE(at, std::string::npos);
    EXPECT_EQ(source.find(marker, at + 1), std::string::npos) << "the placeholder is unique";
    const Scene scene = load_text(kFarScene);
    const std::string script = blender::script_text(scene, 2);
    const std::string data = blender::base64_encode(blender::scene_json(scene, 2).dump());
    EXPECT_EQ(script, source.substr(0, at) + data + source.substr(at + marker.size()));
}

// A scene string that would run code if it were spliced into the script as text.
TEST(BlenderExport, SceneStringsCannotInjectPython) {
    const fs::path dir = fresh_dir("inject");
    const fs::path marker = dir / "MARKER";
    const std::string payload =
        "\"\"\" ''' \\ \n\r\n\")\n__import__('os').system('touch " + marker.string() + "')\n#";
    json scene_json = json::parse(R"({
      "format": "shadeval-scene/1", "name": "inject", "image": {"width": 8, "height": 6},
      "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0],
                 "fov_y": 40},
      "materials": {"m": {}},
      "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}]})");
    scene_json["description"] = payload;
    const Scene scene = load_text(scene_json.dump());
    ASSERT_EQ(scene.description, payload);
    ASSERT_EQ(export_scene(RendererId::Blender, scene, dir), "");
    std::ifstream in(dir / "inject.py");
    const std::string script((std::istreambuf_iterator<char>(in)), {});
    EXPECT_EQ(script.find("__import__"), std::string::npos);
    EXPECT_EQ(embedded_json(script)["description"], payload);

    std::string log;
    const int code = test::run_shell(
        "blender -b --factory-startup -noaudio --python-exit-code 1 -P " +
            (dir / "inject.py").string() + " -- --output " + (dir / "out.exr").string(),
        log);
    EXPECT_EQ(code, 0) << log;
    EXPECT_TRUE(fs::exists(dir / "out.exr")) << log;
    EXPECT_FALSE(fs::exists(marker));
}

// Without --output the script renders nothing: it builds the scene with every light and
// saves a .blend beside itself (one Blender start, run from another folder).
TEST(BlenderExport, WithoutOutputBuildsAndSavesTheBlend) {
    const fs::path dir = fresh_dir("build-only");
    const fs::path elsewhere = fresh_dir("build-only-cwd");
    const Scene scene = load_text(R"({
      "format": "shadeval-scene/1", "name": "two-lights", "image": {"width": 8, "height": 6},
      "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0],
                 "fov_y": 40},
      "lights": [{"type": "directional", "direction": [-1, -1, -1]},
                 {"type": "point", "position": [2, 2, 2], "shadows": false}],
      "materials": {"m": {"ks": 0.5}},
      "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}]})");
    ASSERT_EQ(export_scene(RendererId::Blender, scene, dir), "");
    std::string log;
    const int code = test::run_shell("cd " + elsewhere.string() +
                                         " && blender -b --factory-startup -noaudio "
                                         "--python-exit-code 1 -P " +
                                         (dir / "two-lights.py").string(),
                                     log);
    EXPECT_EQ(code, 0) << log;
    const fs::path blend = dir / "two-lights.blend";
    ASSERT_TRUE(fs::is_regular_file(blend)) << log;
    std::ifstream in(blend, std::ios::binary);
    char magic[7] = {};
    in.read(magic, 7);
    EXPECT_EQ(std::string(magic, 7), "BLENDER");  // an uncompressed .blend
    EXPECT_GT(fs::file_size(blend), 10000u);
    EXPECT_NE(log.find("built with 2 light(s), saved " + blend.string() + " (nothing rendered)"),
              std::string::npos)
        << log;
    // Nothing rendered: no image in either folder.
    for (const fs::path& d : {dir, elsewhere})
        for (const auto& f : fs::directory_iterator(d))
            EXPECT_NE(f.path().extension(), ".exr") << f.path();
}

// Objects whose shader graphs are the same share one Blender material (a crowd builds a few
// graphs, not one per object): here two scene materials on five objects, one smooth mesh,
// give three, named after the first object of each. The spheres of one material are one
// point cloud, one object.
TEST(BlenderExport, ObjectsShareAMaterialWhereTheirGraphsAreTheSame) {
    const fs::path dir = fresh_dir("shared-materials");
    const Scene scene = load_text(R"({
      "format": "shadeval-scene/1", "name": "shared", "image": {"width": 8, "height": 6},
      "camera": {"type": "perspective", "position": [0, 1, 8], "look_at": [0, 0, 0],
                 "fov_y": 40},
      "lights": [{"type": "directional", "direction": [-1, -1, -1]}],
      "materials": {"m0": {"ks": 0.5}, "m1": {"color": [0.2, 0.8, 0.2]}},
      "objects": [{"type": "sphere", "center": [-2, 0, 0], "radius": 0.5, "material": "m0"},
                  {"type": "box", "min": [-1, 0, 0], "max": [-0.5, 1, 0.5], "material": "m1"},
                  {"type": "sphere", "center": [0, 0, 0], "radius": 0.5, "material": "m1"},
                  {"type": "box", "min": [1, 0, 0], "max": [1.5, 1, 0.5], "material": "m0"},
                  {"type": "mesh", "smooth": true, "material": "m0",
                   "vertices": [[2, 0, 0], [3, 0, 0], [2, 1, 0], [2, 0, 1]],
                   "normals": [[0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 1]],
                   "triangles": [[0, 1, 2], [0, 3, 1]]}]})");
    ASSERT_EQ(export_scene(RendererId::Blender, scene, dir), "");
    std::string log;
    ASSERT_EQ(
        test::run_shell("cd " + dir.string() +
                            " && blender -b --factory-startup -noaudio --python-exit-code 1 "
                            "-P shared.py && blender -b --factory-startup -noaudio shared.blend "
                            "--python-expr \"import bpy; print('materials:', "
                            "' '.join(sorted(m.name for m in bpy.data.materials))); "
                            "print('objects:', ' '.join(sorted(o.name for o in "
                            "bpy.data.objects if o.type == 'MESH')))\"",
                        log),
        0)
        << log;
    EXPECT_NE(log.find("materials: object0-sphere object1-box object4-mesh\n"), std::string::npos)
        << log;
    EXPECT_NE(log.find("objects: object1-box object3-box object4-mesh spheres-m0 spheres-m1\n"),
              std::string::npos)
        << log;
}

TEST(BlenderRunner, MissingBlenderIsExit3WithTheHint) {
    const test::RunResult run = test::run_shadeval(
        {"render", "--renderer", "blender", SHADEVAL_SOURCE_DIR "/scenes/blinn-lobe.json", "-o",
         (fresh_dir("missing") / "o.exr").string(), "--blender", "/nonexistent"},
        {.merge_stderr = true});
    const std::string& out = run.out;
    EXPECT_EQ(run.exit_code, 3);
    // An explicit path: the path and the reason, not the package hint.
    EXPECT_NE(out.find("--blender /nonexistent: not found (No such file or directory)"),
              std::string::npos)
        << out;
    EXPECT_EQ(out.find("Debian package"), std::string::npos) << out;
}

TEST(BlenderRunner, FailingBlenderIsExit3WithTheLogTail) {
    const fs::path dir = fresh_dir("failing");
    const fs::path fake = dir / "fake-blender";
    {
        std::ofstream f(fake);
        f << "#!/bin/sh\necho starting\necho 'Error: something broke in the scene' >&2\nexit 1\n";
    }
    fs::permissions(fake, fs::perms::owner_all);
    const test::RunResult run = test::run_shadeval(
        {"render", "--renderer", "blender", SHADEVAL_SOURCE_DIR "/scenes/blinn-lobe.json", "-o",
         (dir / "o.exr").string(), "--blender", fake.string()},
        {.merge_stderr = true});
    const std::string& out = run.out;
    EXPECT_EQ(run.exit_code, 3);
    EXPECT_NE(out.find("Error: something broke in the scene"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(dir / "o.exr"));
}

// A relative TMPDIR: Blender runs inside the job folder and is handed the script's path, so
// the folder is absolute (exporters/common/job_dir.h); before, the script was not found.
TEST(BlenderRunner, RelativeTmpdirStillHandsBlenderTheScript) {
    const fs::path dir = fresh_dir("relative-tmpdir");
    fs::create_directories(dir / "reltmp");
    const fs::path fake = dir / "fake-blender";
    {
        std::ofstream f(fake);
        f << "#!/bin/sh\nprev=\nfor a in \"$@\"; do\n"
             "  if [ \"$prev\" = -P ]; then [ -f \"$a\" ] || { echo \"no script $a\"; exit 1; }; "
             "fi\n"
             "  prev=$a\ndone\necho \"script found\"\nexit 0\n";
    }
    fs::permissions(fake, fs::perms::owner_all);
    std::string out;
    const int code = test::run_shell(
        "cd " + test::shell_quote(dir.string()) + " && TMPDIR=reltmp " +
            SHADEVAL_BINARY " render --renderer blender " +
            SHADEVAL_SOURCE_DIR "/scenes/blinn-lobe.json -o o.exr " + "--blender " + fake.string(),
        out);
    // The fake writes no image: exit 3 for that, not for a missing script.
    EXPECT_EQ(code, 3) << out;
    EXPECT_EQ(out.find("no script"), std::string::npos) << out;
    EXPECT_NE(out.find("script found"), std::string::npos) << out;
    EXPECT_NE(out.find("no image was written"), std::string::npos) << out;
    EXPECT_TRUE(fs::is_empty(dir / "reltmp")) << "the job folder is removed";
}

// Interior pixels (the spec's "Interior and edge pixels"): off the border, the same object,
// face and shadow bits over the 3 x 3 neighbourhood, and (k > 1) no mixed samples.
std::vector<bool> interior_mask(const RenderResult& ref) {
    const Mask m = edge_masks(ref.aux).interior;  // compare/masks.h: the spec's rule
    return std::vector<bool>(m.begin(), m.end());
}

struct Agreement {
    double max_error = 0.0;  // |blender - ref| / max(1, |ref|) over interior channels
    size_t interior = 0, over = 0;
};

Agreement compare_interior(const RenderResult& ref, const RgbImage& test, double tolerance) {
    Agreement a;
    const std::vector<bool> mask = interior_mask(ref);
    for (size_t i = 0; i < mask.size(); ++i) {
        if (!mask[i]) continue;
        ++a.interior;
        double worst = 0.0;
        for (size_t c = 0; c < 3; ++c) {
            const double r = ref.rgb[3 * i + c], t = test.rgb[3 * i + c];
            worst = std::max(worst, std::abs(t - r) / std::max(1.0, std::abs(r)));
        }
        a.max_error = std::max(a.max_error, worst);
        if (worst > tolerance) ++a.over;
    }
    return a;
}

class BlenderMatched : public testing::TestWithParam<std::string> {};

TEST_P(BlenderMatched, InteriorPixelsAgreeWithTheReference) {
    const fs::path file = fs::path(SHADEVAL_SOURCE_DIR) / "scenes" / (GetParam() + ".json");
    LoadResult loaded = load_scene_file(file);
    ASSERT_TRUE(loaded) << loaded.error;
    const Scene& scene = *loaded.scene;
    ExternalOptions opt;
    opt.timeout_seconds = 120;
    const ExternalRender blender = render_external(RendererId::Blender, scene, opt);
    ASSERT_EQ(blender.exit_code, 0) << blender.error;
    const RenderResult ref = render(scene);
    ASSERT_EQ(blender.image.width, ref.width);
    ASSERT_EQ(blender.image.height, ref.height);
    constexpr double kTolerance = 1e-4;
    const Agreement a = compare_interior(ref, blender.image, kTolerance);
    std::printf(
        "[ blender  ] %-22s max interior error %.2e, %zu of %zu interior over %.0e; "
        "blender render %.2f s, wall %.2f s\n",
        scene.name.c_str(), a.max_error, a.over, a.interior, kTolerance, blender.trace_seconds,
        blender.wall_seconds);
    EXPECT_GT(a.interior, size_t(ref.width * ref.height) / 4);
    // The issue allows 0.1 % of interior pixels over; the export does better: none.
    EXPECT_EQ(a.over, 0u) << "max error " << a.max_error;
    EXPECT_LT(a.max_error, kTolerance);
}

INSTANTIATE_TEST_SUITE_P(BlenderSuite, BlenderMatched,
                         testing::Values("blinn-lobe", "phong-lobe", "fresnel", "point-falloff",
                                         "multi-light-colours", "plane-shadows", "far-offset",
                                         "ortho-constant-h", "grazing-light", "phong-vs-blinn-4n",
                                         "boxes-and-samples", "flat-mesh", "smooth-mesh-obj",
                                         "camera-inside-sphere"),
                         [](const testing::TestParamInfo<std::string>& param_info) {
                             std::string s = param_info.param;
                             for (char& c : s)
                                 if (c == '-') c = '_';
                             return s;
                         });

Scene suite_scene(const std::string& name) {
    LoadResult loaded =
        load_scene_file(fs::path(SHADEVAL_SOURCE_DIR) / "scenes" / (name + ".json"));
    EXPECT_TRUE(loaded) << loaded.error;
    return loaded ? *loaded.scene : Scene{};
}

bool has_difference(const ExternalRender& r, const std::string& id) {
    return std::any_of(r.differences.begin(), r.differences.end(),
                       [&](const ModelDifference& d) { return d.id == id; });
}

// blinn-lobe: the light sits beside the camera, so the Blinn and GGX lobes both peak at the
// half-vector point; an energy-normalised lobe of this exponent is taller than ks cos^n.
TEST(BlenderPhysical, HighlightPeakWhereTheReferenceHasIt) {
    const Scene scene = suite_scene("blinn-lobe");
    ExternalOptions opt;
    opt.timeout_seconds = 120;
    const ExternalRender r = render_external(RendererId::BlenderPhysical, scene, opt);
    ASSERT_EQ(r.exit_code, 0) << r.error;
    EXPECT_TRUE(has_difference(r, "glossy-ggx-lobe"));
    EXPECT_TRUE(has_difference(r, "highlight-measured"));
    EXPECT_FALSE(has_difference(r, "phong-as-blinn-4n"));
    const auto c = compare_highlights(r.image, render(scene), diffuse_reference(scene, {}));
    ASSERT_TRUE(c.has_value());
    std::printf("[ physical ] blinn-lobe: shift %.2f px, peak x%.2f, width x%.2f, energy x%.2f\n",
                c->shift_px, c->peak_ratio, c->width_ratio, c->energy_ratio);
    EXPECT_LE(c->shift_px, 1.0);
    EXPECT_GT(c->peak_ratio, 1.0);
    EXPECT_GT(c->width_ratio, 0.0);
}

// Several lights (sampled), a falloff-none point light and Phong: each named.
TEST(BlenderPhysical, NamesItsDifferences) {
    const Scene scene = suite_scene("multi-light-colours");
    ExternalOptions opt;
    opt.timeout_seconds = 120;
    const ExternalRender r = render_external(RendererId::BlenderPhysical, scene, opt);
    ASSERT_EQ(r.exit_code, 0) << r.error;
    for (const auto& d : r.differences)
        std::printf("[ physical ] [%s] %s\n", d.id.c_str(), d.detail.c_str());
    EXPECT_TRUE(has_difference(r, "sampled-lights"));
    EXPECT_TRUE(has_difference(r, "glossy-ggx-lobe"));
    EXPECT_EQ(r.image.width, scene.image.width);
}

// ---- one Blender process for many renders (exporters/blender/blender_server.h) ---------

bool same_bits(const RgbImage& a, const RgbImage& b) {
    return a.width == b.width && a.height == b.height && a.rgb.size() == b.rgb.size() &&
           std::memcmp(a.rgb.data(), b.rgb.data(), a.rgb.size() * sizeof(float)) == 0;
}

ExternalOptions served_by(BlenderServer& server, std::optional<int> samples = {}) {
    ExternalOptions opt;
    opt.timeout_seconds = 120;
    opt.samples = samples;
    opt.blender_server = &server;
    return opt;
}

// The server's images are the per-scene path's, bit for bit: matched mode's passes (one
// and three lights, a smooth mesh) and a physical render, in one Blender process.
TEST(BlenderServer, SameImagesAsAProcessPerScene) {
    BlenderServer server;
    struct Case {
        const char* scene;
        RendererId id;
    };
    for (const Case c :
         {Case{"blinn-lobe", RendererId::Blender}, Case{"multi-light-colours", RendererId::Blender},
          Case{"smooth-mesh-obj", RendererId::Blender},
          Case{"multi-light-colours", RendererId::BlenderPhysical}}) {
        const Scene scene = suite_scene(c.scene);
        ExternalOptions served = served_by(server, 8);  // few samples: quick, noisy
        ExternalOptions own = served;
        own.blender_server = nullptr;
        const ExternalRender a = render_external(c.id, scene, own);
        const ExternalRender b = render_external(c.id, scene, served);
        ASSERT_EQ(a.exit_code, 0) << a.error;
        ASSERT_EQ(b.exit_code, 0) << b.error;
        EXPECT_TRUE(same_bits(a.image, b.image)) << c.scene << " " << renderer_name(c.id);
        std::printf("[ server   ] %-20s %-16s own process %.2f s, served %.2f s\n", c.scene,
                    std::string(renderer_name(c.id)).c_str(), a.wall_seconds, b.wall_seconds);
    }
    EXPECT_EQ(server.starts(), 1);
}

// Each job starts from Blender's factory state: A, then B (other objects, lights, mode and
// sampling), then A again gives A's image bit for bit, and B's is another image.
TEST(BlenderServer, NoJobLeaksIntoTheNext) {
    BlenderServer server;
    const Scene a = suite_scene("multi-light-colours");
    const Scene b = suite_scene("smooth-mesh-obj");
    const ExternalRender a1 = render_external(RendererId::BlenderPhysical, a, served_by(server, 8));
    const ExternalRender b1 = render_external(RendererId::Blender, b, served_by(server));
    const ExternalRender a2 = render_external(RendererId::BlenderPhysical, a, served_by(server, 8));
    ASSERT_EQ(a1.exit_code, 0) << a1.error;
    ASSERT_EQ(b1.exit_code, 0) << b1.error;
    ASSERT_EQ(a2.exit_code, 0) << a2.error;
    EXPECT_TRUE(same_bits(a1.image, a2.image));
    EXPECT_FALSE(same_bits(a1.image, b1.image));
    EXPECT_EQ(server.starts(), 1);
}

// A stand-in job server (fd 3 answers) in `dir`, running `body` per job with $id and $out.
fs::path fake_server(const fs::path& dir, const std::string& name, const std::string& body) {
    const fs::path p = dir / name;
    std::ofstream(p)
        << "#!/bin/sh\necho \"FAKE: started\"\n"
           "while IFS= read -r line; do\n"
           "  id=$(printf '%s\\n' \"$line\" | sed -n 's/.*\"id\":\\([0-9]*\\).*/\\1/p')\n"
        << body << "\ndone\n";
    fs::permissions(p, fs::perms::owner_all);
    return p;
}

// A crash fails the job it was running, named with the signal and what it printed; the next
// job starts Blender again. A hang is a timeout of its job; an answer that is not the job's
// is an error too.
TEST(BlenderServer, CrashTimeoutAndWrongAnswerFailTheirJob) {
    const fs::path dir = fresh_dir("server-faults");
    const Scene scene = suite_scene("blinn-lobe");
    BlenderServer server;
    ExternalOptions opt = served_by(server);
    opt.blender =
        fake_server(dir, "crash", "  echo \"FAKE: crashing on job $id\"\n  kill -SEGV $$").string();
    for (int job = 1; job <= 2; ++job) {
        const ExternalRender r = render_external(RendererId::Blender, scene, opt);
        EXPECT_EQ(r.exit_code, 3);
        EXPECT_EQ(r.error.rfind("blender was killed by signal 11:\n", 0), 0u) << r.error;
        EXPECT_NE(r.error.find("FAKE: crashing on job " + std::to_string(job)), std::string::npos)
            << r.error;
        EXPECT_NE(r.error.find("FAKE: started"), std::string::npos) << r.error;
    }
    EXPECT_EQ(server.starts(), 2);

    opt.blender = fake_server(dir, "hang", "  echo \"FAKE: hanging\"\n  sleep 30").string();
    opt.timeout_seconds = 1;
    const auto t0 = std::chrono::steady_clock::now();
    ExternalRender r = render_external(RendererId::Blender, scene, opt);
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
    EXPECT_EQ(r.exit_code, 3);
    EXPECT_EQ(r.error.rfind("blender timed out after 1 s", 0), 0u) << r.error;
    EXPECT_NE(r.error.find("FAKE: hanging"), std::string::npos) << r.error;

    opt.timeout_seconds = 30;
    opt.blender = fake_server(dir, "wrong", "  echo '{\"id\": 999, \"ok\": true}' >&3").string();
    r = render_external(RendererId::Blender, scene, opt);
    EXPECT_EQ(r.exit_code, 3);
    EXPECT_NE(r.error.find("blender answered the job with '{\"id\": 999"), std::string::npos)
        << r.error;

    opt.blender = fake_server(dir, "refuse",
                              "  echo 'Traceback: FAKE'\n"
                              "  printf '{\"id\":%s,\"ok\":false,\"error\":\"KeyError: x\"}\\n' "
                              "\"$id\" >&3")
                      .string();
    r = render_external(RendererId::Blender, scene, opt);
    EXPECT_EQ(r.exit_code, 3);
    EXPECT_EQ(r.error.rfind("blender could not render blinn-lobe: KeyError: x:\n", 0), 0u)
        << r.error;
    EXPECT_NE(r.error.find("Traceback: FAKE"), std::string::npos) << r.error;
}

}  // namespace
}  // namespace shadeval
