// The POV-Ray exporter: the exported text element by element, injection safety, the runner's
// failure modes, and every suite scene rendered by POV-Ray against the reference on interior
// pixels. POV-Ray is installed in CI: these tests run there and are never skipped.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "compare/masks.h"
#include "core/exit_codes.h"
#include "core/image_io.h"
#include "core/process.h"
#include "exporters/common/external.h"
#include "exporters/pov/pov_writer.h"
#include "reference/render.h"
#include "scene/loader.h"
#include "tests/test_util.h"
#include "validate/renderers.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;

Scene load_pov_text(const std::string& text) {
    LoadResult r = load_scene_text(text, "test.json");
    EXPECT_TRUE(r) << r.error;
    return r ? *r.scene : Scene{};
}

Scene load_suite(const std::string& name) {
    LoadResult r = load_scene_file(fs::path(SHADEVAL_SOURCE_DIR) / "scenes" / (name + ".json"));
    EXPECT_TRUE(r) << r.error;
    return r ? *r.scene : Scene{};
}

std::string pov_text(const Scene& s) {
    std::ostringstream out;
    pov::write(s, out);
    return out.str();
}

bool contains(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
}

std::string num(double v) {
    return fmt::format("{:.17g}", v);
}
std::string vec(const dvec3& v) {
    return fmt::format("<{}, {}, {}>", num(v.x), num(v.y), num(v.z));
}

bool has_difference(const std::vector<ModelDifference>& ds, const std::string& id) {
    for (const auto& d : ds)
        if (d.id == id) return true;
    return false;
}

class PovRun : public ::testing::Test {
  protected:
    void SetUp() override {
        char tmpl[] = "/tmp/shadeval-povtest-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path dir_;
};

// A small scene with one of everything; `extra` goes into the top level.
std::string small_scene(const std::string& camera, const std::string& extra = "") {
    return R"({"format": "shadeval-scene/1", "name": "small", )" + extra +
           R"( "image": {"width": 40, "height": 30},
        "camera": )" +
           camera + R"(,
        "ambient": [0.2, 0.3, 0.4], "background": [0.1, 0.2, 0.3],
        "lights": [{"type": "directional", "direction": [-1, -2, -1], "intensity": 0.9},
                   {"type": "point", "position": [3, 4, 5], "color": [0.5, 0.6, 0.7],
                    "shadows": false}],
        "materials": {
          "p": {"color": [0.8, 0.2, 0.1], "ka": 0.3, "kd": 0.7, "ks": 0.5, "shininess": 40},
          "b": {"color": [0.1, 0.2, 0.9], "ka": 1, "kd": 0.6, "ks": 0.25, "shininess": 64,
                "specular": "blinn"}},
        "objects": [
          {"type": "sphere", "center": [0, 1, 0], "radius": 1, "material": "p"},
          {"type": "plane", "point": [0, -1, 0], "normal": [0, 2, 0], "material": "b"},
          {"type": "box", "min": [1, -1, -1], "max": [2, 0, 1], "material": "b"},
          {"type": "mesh", "vertices": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]],
           "triangles": [[0,1,2],[0,2,3],[0,3,1]], "smooth": true, "material": "p"},
          {"type": "mesh", "vertices": [[0,0,0],[1,0,0],[0,1,0]], "triangles": [[0,1,2]],
           "smooth": false, "material": "p"}]})";
}

const char* kPerspective =
    R"({"type": "perspective", "position": [1, 2, 8], "look_at": [0, 0.5, 0], "fov_y": 40})";
const char* kOrtho =
    R"({"type": "orthographic", "position": [1, 2, 8], "look_at": [0, 0.5, 0], "height": 3.5})";

// ---- The exported text ----

TEST(PovExport, HeaderVersionGammaAndScale) {
    const std::string t = pov_text(load_pov_text(small_scene(kPerspective)));
    EXPECT_TRUE(contains(t, "\n#version 3.7;\n"));
    EXPECT_TRUE(contains(t, "global_settings { assumed_gamma 1.0 ambient_light rgb 1 }"));
    EXPECT_TRUE(contains(t, "#ifndef (Shadeval_Scale) #declare Shadeval_Scale = 1; #end"));
    EXPECT_TRUE(contains(t,
                         "#ifndef (Shadeval_Background_Scale)\n  #declare "
                         "Shadeval_Background_Scale = Shadeval_Scale;\n#end\n"));
    // Two passes: undeclared in an animation (the .ini's frames), the pass is the frame.
    EXPECT_TRUE(contains(t,
                         "#ifndef (Shadeval_Pass)\n  #if (clock_on) #declare Shadeval_Pass = "
                         "frame_number;\n  #else #declare Shadeval_Pass = 0; #end\n#end\n"));
    EXPECT_TRUE(contains(t, "// scene: small\n"));
}

// The camera's numbers are the notes' mapping of the spec's basis, relative to the eye.
TEST(PovExport, PerspectiveCamera) {
    const Scene s = load_pov_text(small_scene(kPerspective));
    const std::string t = pov_text(s);
    const double tan_half = std::tan(40.0 * (3.14159265358979323846 / 360.0));
    const dvec3 f = s.camera.forward(), r = s.camera.right(), u = s.camera.true_up();
    EXPECT_TRUE(contains(t, "  perspective\n  location <0, 0, 0>\n  direction " +
                                vec(f / (2.0 * tan_half)) + "\n  right " + vec(r * (40.0 / 30.0)) +
                                "\n  up " + vec(u) + "\n"))
        << t.substr(0, 3000);
}

TEST(PovExport, OrthographicCamera) {
    const Scene s = load_pov_text(small_scene(kOrtho));
    const std::string t = pov_text(s);
    const dvec3 f = s.camera.forward(), r = s.camera.right(), u = s.camera.true_up();
    EXPECT_TRUE(contains(t, "  orthographic\n  location <0, 0, 0>\n  direction " + vec(f) +
                                "\n  right " + vec(r * (40.0 / 30.0 * 3.5)) + "\n  up " +
                                vec(u * 3.5) + "\n"));
}

// Geometry relative to the eye [1, 2, 8]; the plane as N.x = d with N unit.
TEST(PovExport, ShapesRelativeToTheEye) {
    const std::string t = pov_text(load_pov_text(small_scene(kPerspective)));
    EXPECT_TRUE(contains(t, "sphere {\n  <-1, -1, -8>, 1\n"));
    EXPECT_TRUE(contains(t, "plane {\n  <0, 1, 0>, -3\n"));  // y = -1 minus eye y 2
    EXPECT_TRUE(contains(t, "box {\n  <0, -3, -9>, <1, -2, -7>\n"));
    // Materials in name order: 0 is "b", 1 is "p".
    EXPECT_TRUE(contains(t, "  <-1, -1, -8>, 1\n  texture { Shadeval_Material_1 }"));
    EXPECT_TRUE(contains(t, "  <0, 1, 0>, -3\n  texture { Shadeval_Material_0 }"));
}

TEST(PovExport, FarOffsetIsWrittenSmall) {
    const std::string t = pov_text(load_suite("far-offset"));
    // Ball centre [99998.7, 100000.9, 100000] minus eye [100000, 100003, 100007], in double.
    EXPECT_TRUE(contains(
        t, "sphere {\n  " + vec(dvec3(99998.7, 100000.9, 100000) - dvec3(100000, 100003, 100007)) +
               ", 0.90000000000000002\n"));
    // No number near 1e5 outside the comments.
    const std::regex big(R"((^|[<, ])-?(9999[0-9]|10000[0-9]))");
    std::istringstream in(t);
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("//", 0) != 0) {
            EXPECT_FALSE(std::regex_search(line, big)) << line;
        }
}

// Phong: phong ks, phong_size n, specular 0. Blinn: specular ks, roughness 1/n, phong 0.
// ambient ka * Ia (POV multiplies it by C), diffuse kd, and nothing left to POV's defaults.
TEST(PovExport, FinishValues) {
    const std::string t = pov_text(load_pov_text(small_scene(kPerspective)));
    EXPECT_TRUE(contains(t,
                         "#declare Shadeval_Material_1 = texture {\n"
                         "  pigment { rgb <0.80000000000000004, 0.20000000000000001, "
                         "0.10000000000000001> }\n"
                         "  finish {\n    ambient rgb " +
                             vec(0.3 * dvec3(0.2, 0.3, 0.4)) +
                             " * (Shadeval_Scale * Shadeval_Ambient)\n"
                             "    emission 0\n    diffuse 0.69999999999999996\n"
                             "    brilliance 1\n    crand 0\n"
                             "    phong 0.5\n    phong_size 40\n"
                             "    specular 0\n    roughness 0.050000000000000003\n"
                             "    metallic 0\n    reflection { 0 }\n  }\n}\n"))
        << t;
    EXPECT_TRUE(contains(t,
                         "    phong 0\n    phong_size 40\n    specular 0.25\n"
                         "    roughness 0.015625\n"));
}

TEST(PovExport, LightsAndPasses) {
    const Scene s = load_pov_text(small_scene(kPerspective));
    const std::string t = pov_text(s);
    // The sun: parallel, far along -direction, aimed at the eye; the point light relative.
    const double far = pov::parallel_light_distance(s);
    EXPECT_GE(far, 1e6);
    EXPECT_TRUE(contains(t, "light_source {\n  " + vec(-far * glm::normalize(dvec3(-1, -2, -1))) +
                                "\n  color rgb <0.90000000000000002, 0.90000000000000002, "
                                "0.90000000000000002> * Shadeval_Scale\n  parallel\n"
                                "  point_at <0, 0, 0>\n}\n"));
    EXPECT_TRUE(contains(t, "light_source {\n  <2, 2, -3>\n"));
    EXPECT_FALSE(contains(t, "shadowless"));
    // Mixed shadows: two passes, the sun in 1, the fill in 2 where nothing casts shadows.
    const auto ps = pov::passes(s);
    ASSERT_EQ(ps.size(), 2u);
    EXPECT_EQ(ps[0].lights, std::vector<int>{0});
    EXPECT_TRUE(ps[0].ambient && ps[0].shadows);
    EXPECT_EQ(ps[1].lights, std::vector<int>{1});
    EXPECT_TRUE(!ps[1].ambient && !ps[1].shadows);
    EXPECT_TRUE(contains(t, "#declare Shadeval_No_Shadow = (Shadeval_Pass = 2);"));
    EXPECT_TRUE(
        contains(t, "#if (Shadeval_Pass = 0 | Shadeval_Pass = 2)\nlight_source {\n  <2, 2"));
    EXPECT_TRUE(
        contains(t,
                 "background { rgb <0.10000000000000001, 0.20000000000000001, "
                 "0.29999999999999999> * (Shadeval_Background_Scale * Shadeval_Ambient) }"));
}

TEST(PovExport, SinglePassWhenShadowsAgree) {
    const auto ps = pov::passes(load_suite("multi-light-colours"));
    ASSERT_EQ(ps.size(), 1u);
    EXPECT_EQ(ps[0].lights.size(), 3u);
    EXPECT_TRUE(contains(pov_text(load_suite("multi-light-colours")),
                         "#declare Shadeval_No_Shadow = false;"));
}

TEST(PovExport, InverseSquareIsCompensatedFade) {
    const std::string t = pov_text(load_suite("point-falloff"));
    EXPECT_TRUE(contains(t, "* (" + num(1.0 / (2 * 1e-5 * 1e-5)) +
                                " * Shadeval_Scale)\n"
                                "  fade_distance 1.0000000000000001e-05\n  fade_power 2\n"));
}

// mesh2 counts: smooth meshes carry their corner normals, flat ones none.
TEST(PovExport, Mesh2Counts) {
    const std::string t = pov_text(load_pov_text(small_scene(kPerspective)));
    EXPECT_TRUE(contains(t, "mesh2 {\n  vertex_vectors {\n    4,\n    <-1, -2, -8>,"));
    EXPECT_TRUE(contains(t, "  normal_vectors {\n    4,\n"));
    EXPECT_TRUE(contains(t, "  face_indices {\n    3,\n    <0, 1, 2>,\n    <0, 2, 3>,\n"));
    EXPECT_TRUE(contains(t, "  normal_indices {\n    3,\n"));
    EXPECT_TRUE(contains(t,
                         "mesh2 {\n  vertex_vectors {\n    3,\n    <-1, -2, -8>,\n    "
                         "<0, -2, -8>,\n    <-1, -1, -8>\n  }\n  face_indices {\n    1,\n"));
    const std::string torus = pov_text(load_suite("smooth-mesh-obj"));
    EXPECT_TRUE(contains(torus, "  face_indices {\n    51200,\n"));
}

// Only our own directives start a line with '#'; the scene's words stay inside comments.
TEST(PovExport, ScenesCannotInjectDirectives) {
    Scene s = load_pov_text(small_scene(kPerspective));
    s.description = "line one\n#declare X = 1;\r#fopen F \"m\" write */ /* x\n#end\x0b#system";
    s.materials[0].name = "evil\n#include \"/etc/passwd\"";
    const std::string t = pov_text(s);
    std::istringstream in(t);
    std::string line;
    const std::regex ours(R"(^#(version|ifndef|declare Shadeval_|if \(|end|include never))");
    while (std::getline(in, line)) {
        EXPECT_EQ(line.find('\r'), std::string::npos);
        if (!line.empty() && line[0] == '#') {
            EXPECT_TRUE(std::regex_search(line, ours)) << line;
        }
        if (line.rfind("//", 0) == 0) {
            EXPECT_FALSE(contains(line, "*/")) << line;
            EXPECT_FALSE(contains(line, "/*")) << line;
        }
    }
    EXPECT_TRUE(contains(t, "// description: line one #declare X = 1; #fopen F"));
    EXPECT_EQ(pov::comment_safe("a*/b/*c\nd\xc3\xa9"), "a* b/ c d??");
    // A name that is not an identifier never becomes a path.
    EXPECT_EQ(pov::file_stem(s), "small");
    s.name = "../../etc/x\n#declare";
    EXPECT_EQ(pov::file_stem(s), "scene");
}

// ---- Running POV-Ray ----

// A description that tries to open a file with a directive, rendered by POV-Ray: the marker
// must not appear. The same directive outside a comment does create it (the control).
TEST_F(PovRun, PovInjectionRenderCreatesNoFile) {
    Scene s = load_pov_text(small_scene(kPerspective));
    const std::string attack = "#fopen Shadeval_F \"marker.txt\" write #fclose Shadeval_F\n";
    s.description = "*/\n" + attack + "/* \n#declare Shadeval_Scale = 0;\n" + attack;
    s.materials[0].name = "\r" + attack;
    ExternalOptions opt;
    opt.keep_dir = dir_;
    const ExternalRender r = render_external(RendererId::Povray, s, opt);
    ASSERT_EQ(r.exit_code, kExitOk) << r.error;
    EXPECT_FALSE(fs::exists(dir_ / "marker.txt"));
    double sum = 0.0;
    for (float v : r.image.rgb) sum += v;
    EXPECT_GT(sum, 0.0);  // the injected "Shadeval_Scale = 0" did not take effect either

    std::ofstream(dir_ / "control.pov") << "#version 3.7;\n" << attack;
    const ProcessResult p =
        run_process({"povray", "-D", "-V", "+W8", "+H8", "+Icontrol.pov", "-Ocontrol.png"}, dir_,
                    dir_ / "control.log", 60);
    EXPECT_TRUE(fs::exists(dir_ / "marker.txt")) << p.describe("povray");
}

TEST_F(PovRun, PovMissingExecutable) {
    ExternalOptions opt;
    opt.povray = "/nonexistent";
    const ExternalRender r =
        render_external(RendererId::Povray, load_pov_text(small_scene(kPerspective)), opt);
    EXPECT_EQ(r.exit_code, kExitRendererFailed);
    EXPECT_EQ(r.error, "--povray /nonexistent: not found (No such file or directory)");

    // Through the CLI: exit 3, the message, no output file.
    const fs::path scene = dir_ / "small.json";
    std::ofstream(scene) << small_scene(kPerspective);
    const test::RunResult run =
        test::run_shadeval({"render", "--renderer", "povray", scene.string(), "-o",
                            (dir_ / "out.exr").string(), "--povray", "/nonexistent"},
                           {.merge_stderr = true});
    EXPECT_EQ(run.exit_code, kExitRendererFailed);
    EXPECT_TRUE(contains(run.out, "--povray /nonexistent: not found (No such file or directory)"))
        << run.out;
    EXPECT_FALSE(fs::exists(dir_ / "out.exr"));
}

TEST_F(PovRun, PovFailureReportsTheLogTail) {
    const fs::path fake = dir_ / "fake-povray";
    std::ofstream(fake) << "#!/bin/sh\necho 'Parse Error: something broke'\necho 'last line' >&2\n"
                           "exit 1\n";
    ::chmod(fake.c_str(), 0755);
    ExternalOptions opt;
    opt.povray = fake.string();
    const ExternalRender r =
        render_external(RendererId::Povray, load_pov_text(small_scene(kPerspective)), opt);
    EXPECT_EQ(r.exit_code, kExitRendererFailed);
    EXPECT_TRUE(contains(r.error, "povray exited 1")) << r.error;
    EXPECT_TRUE(contains(r.error, "Parse Error: something broke\nlast line")) << r.error;

    // Through the CLI: exit 3 and the same lines on stderr, no output file.
    const fs::path scene = dir_ / "small.json";
    std::ofstream(scene) << small_scene(kPerspective);
    const test::RunResult run =
        test::run_shadeval({"render", "--renderer", "povray", scene.string(), "-o",
                            (dir_ / "out.exr").string(), "--povray", fake.string()},
                           {.merge_stderr = true});
    EXPECT_EQ(run.exit_code, kExitRendererFailed);
    EXPECT_TRUE(contains(run.out, "Parse Error: something broke\nlast line")) << run.out;
    EXPECT_FALSE(fs::exists(dir_ / "out.exr"));
}

TEST_F(PovRun, PovExportWritesPovAndIni) {
    const Scene s = load_suite("boxes-and-samples");
    ASSERT_EQ(export_scene(RendererId::Povray, s, dir_ / "out"), "");
    EXPECT_TRUE(fs::exists(dir_ / "out" / "boxes-and-samples.pov"));
    std::stringstream ini;
    ini << std::ifstream(dir_ / "out" / "boxes-and-samples.ini").rdbuf();
    EXPECT_TRUE(contains(ini.str(), "Width=720\nHeight=540\n")) << ini.str();
    EXPECT_TRUE(contains(ini.str(), "File_Gamma=1.0\n"));
    // Renders by hand with the ini alone.
    const ProcessResult p = run_process({"povray", "boxes-and-samples.ini", "+W72", "+H54"},
                                        dir_ / "out", dir_ / "log", 120);
    EXPECT_TRUE(p.ok()) << p.describe("povray");
    EXPECT_TRUE(fs::exists(dir_ / "out" / "boxes-and-samples.png"));
}

float max_value(const RgbImage& img) {
    float m = 0.0f;
    for (float v : img.rgb) m = std::max(m, v);
    return m;
}

// Issue 14: a user's `povray DIR/NAME.ini`, run from another folder, renders every pass
// without clipping, and `shadeval readback` turns it into the scene's image: the same as
// `shadeval render --renderer povray` within the two renders' 16-bit quantisation.
TEST_F(PovRun, HandRunFromAnotherFolderReadsBackAsTheRender) {
    // Lights that differ in `shadows` (two passes), k = 2 (4 spp), radiances above 1.
    std::string text = small_scene(kPerspective);
    text.replace(text.find(R"("width": 40, "height": 30})"), 26,
                 R"("width": 40, "height": 30, "samples_per_pixel": 4})");
    text.replace(text.find(R"("intensity": 0.9)"), 16, R"("intensity": 3.5)");
    const Scene s = load_pov_text(text);
    ASSERT_EQ(s.image.k, 2);
    ASSERT_EQ(pov::passes(s).size(), 2u);
    const RenderResult ref = render(s);
    // The old default (Shadeval_Scale = 1) would have clipped these.
    ASSERT_GT(max_value(RgbImage{ref.width, ref.height, ref.rgb}), 1.5f);
    std::ofstream(dir_ / "small.json") << text;
    fs::create_directories(dir_ / "elsewhere");

    test::RunResult run = test::run_shadeval(
        {"export", (dir_ / "small.json").string(), "--to", "povray", "-o", (dir_ / "exp").string()},
        {.merge_stderr = true});
    ASSERT_EQ(run.exit_code, kExitOk) << run.out;
    std::ifstream side(dir_ / "exp" / "small.shadeval.json");
    const nlohmann::json j = nlohmann::json::parse(side);
    EXPECT_EQ(j["format"], "shadeval-povray-export/1");
    EXPECT_EQ(j["k"], 2);
    ASSERT_EQ(j["passes"].size(), 2u);
    EXPECT_EQ(j["passes"][0]["image"], "small1.png");
    EXPECT_EQ(j["passes"][1]["image"], "small2.png");
    const double scale = j["scale"].get<double>();
    EXPECT_DOUBLE_EQ(scale, pov::analytic_bound(s));
    std::stringstream ini, pov;
    ini << std::ifstream(dir_ / "exp" / "small.ini").rdbuf();
    pov << std::ifstream(dir_ / "exp" / "small.pov").rdbuf();
    EXPECT_TRUE(contains(ini.str(), fmt::format("Declare=Shadeval_Scale={:.17g}\n", 1.0 / scale)));
    EXPECT_TRUE(contains(ini.str(), "Initial_Frame=1\nFinal_Frame=2\n")) << ini.str();
    EXPECT_TRUE(contains(pov.str(), fmt::format("K = {:.17g}", scale))) << pov.str();

    // POV-Ray itself, from another folder, the .ini alone.
    const ProcessResult p = run_process({"povray", (dir_ / "exp" / "small.ini").string()},
                                        dir_ / "elsewhere", dir_ / "hand.log", 300);
    ASSERT_TRUE(p.ok()) << p.describe("povray");
    EXPECT_TRUE(fs::is_empty(dir_ / "elsewhere"));
    for (const char* name : {"small1.png", "small2.png"}) {
        RgbImage img;
        ASSERT_EQ(read_rgb(dir_ / "exp" / name, img), "");
        EXPECT_EQ(img.width, 80);
        EXPECT_EQ(img.height, 60);
        EXPECT_LT(max_value(img), 1.0f) << name << " reaches the PNG's maximum: clipped";
    }

    run = test::run_shadeval(
        {"readback", (dir_ / "exp").string(), "-o", (dir_ / "hand.exr").string()},
        {.cwd = dir_ / "elsewhere", .merge_stderr = true});
    ASSERT_EQ(run.exit_code, kExitOk) << run.out;
    run = test::run_shadeval({"render", "--renderer", "povray", (dir_ / "small.json").string(),
                              "-o", (dir_ / "render.exr").string()},
                             {.merge_stderr = true});
    ASSERT_EQ(run.exit_code, kExitOk) << run.out;
    RgbImage hand, rendered;
    ASSERT_EQ(read_rgb(dir_ / "hand.exr", hand), "");
    ASSERT_EQ(read_rgb(dir_ / "render.exr", rendered), "");
    ASSERT_EQ(hand.width, 40);
    ASSERT_EQ(hand.height, 30);
    ASSERT_EQ(hand.rgb.size(), rendered.rgb.size());
    double max_diff = 0.0, max_ref = 0.0;
    for (size_t i = 0; i < hand.rgb.size(); ++i) {
        max_diff = std::max(max_diff, std::abs(double(hand.rgb[i]) - double(rendered.rgb[i])));
        max_ref = std::max(max_ref, std::abs(double(hand.rgb[i]) - double(ref.rgb[i])));
    }
    // Each pass rounds to 1/65535 of its scale; the runner's scale is at most the analytic
    // bound (its retry uses it), so both sides are within 2 passes x 0.5/65535 x K.
    const double quantisation = 2.0 * (2.0 * 0.5 / 65535.0 * scale);
    std::printf(
        "[ hand run ] scale %.4g, readback vs render max |diff| %.3g (bound %.3g), vs "
        "reference %.3g\n",
        scale, max_diff, quantisation, max_ref);
    EXPECT_LE(max_diff, quantisation);
    EXPECT_LT(max_diff, 2e-4);

    // A missing pass and a wrong-sized one: exit 2, both named, no image written.
    fs::remove(dir_ / "exp" / "small2.png");
    ASSERT_EQ(write_png_preview(dir_ / "exp" / "small1.png",
                                RgbImage{4, 3, std::vector<float>(36, 0.5f)}),
              "");
    run = test::run_shadeval(
        {"readback", (dir_ / "exp").string(), "-o", (dir_ / "again.exr").string()},
        {.merge_stderr = true});
    EXPECT_EQ(run.exit_code, kExitUsageOrInput);
    EXPECT_TRUE(contains(run.out, (dir_ / "exp" / "small2.png").string() + ": missing")) << run.out;
    EXPECT_TRUE(contains(run.out, "small1.png: the image is 4x3, expected 80x60")) << run.out;
    EXPECT_FALSE(fs::exists(dir_ / "again.exr"));
}

// ---- Against the reference ----

// The spec's interior pixels from the reference's aux channels.
std::vector<bool> interior(const RenderResult& ref) {
    const Mask m = edge_masks(ref.aux).interior;  // compare/masks.h: the spec's rule
    return std::vector<bool>(m.begin(), m.end());
}

struct PovAgreement {
    double max_rel = 0.0;  // max |pov - ref| / max(1, |ref|) over interior pixels
    int worst_x = -1, worst_y = -1;
    size_t interior = 0, over = 0;  // interior pixels, and those above 1e-4
};

PovAgreement agree(const RenderResult& ref, const RgbImage& pov) {
    PovAgreement a;
    const std::vector<bool> in = interior(ref);
    for (size_t i = 0; i < in.size(); ++i) {
        if (!in[i]) continue;
        ++a.interior;
        double worst = 0.0;
        for (size_t c = 0; c < 3; ++c) {
            const double r = ref.rgb[i * 3 + c];
            worst = std::max(worst, std::abs(double(pov.rgb[i * 3 + c]) - r) / std::max(1.0, r));
        }
        if (worst > 1e-4) ++a.over;
        if (worst > a.max_rel) {
            a.max_rel = worst;
            a.worst_x = int(i % size_t(ref.width));
            a.worst_y = int(i / size_t(ref.width));
        }
    }
    return a;
}

// Differences that make interior pixels differ by design (the others are tolerance effects
// confined to contact points, horizons and creases, which the comparison must survive).
bool changes_shading(const ModelDifference& d) {
    return d.id == "fresnel-highlights" || d.id == "shininess-zero" ||
           d.id == "mesh-normal-lengths";
}

class PovSuite : public ::testing::TestWithParam<std::string> {};

TEST_P(PovSuite, InteriorPixelsAgreeWithTheReference) {
    const Scene s = load_suite(GetParam());
    const RenderResult ref = render(s);
    const ExternalRender pov = render_external(RendererId::Povray, s, ExternalOptions{});
    ASSERT_EQ(pov.exit_code, kExitOk) << pov.error;
    ASSERT_EQ(pov.image.width, ref.width);
    ASSERT_EQ(pov.image.height, ref.height);
    const PovAgreement a = agree(ref, pov.image);
    bool by_design = false;
    std::string ids;
    for (const auto& d : pov.differences) {
        by_design |= changes_shading(d);
        ids += " " + d.id;
    }
    std::printf(
        "[ pov      ] %-22s max interior error %.3g at (%d, %d), %zu of %zu interior "
        "pixels > 1e-4, trace %.3f s, differences:%s\n",
        GetParam().c_str(), a.max_rel, a.worst_x, a.worst_y, a.over, a.interior, pov.trace_seconds,
        ids.empty() ? " none" : ids.c_str());
    EXPECT_GT(pov.trace_seconds, 0.0);
    EXPECT_GT(a.interior, ref.rgb.size() / 3 / 4);
    if (by_design) {
        EXPECT_GT(a.max_rel, 1e-4) << "a named difference that changes nothing";
    } else {
        EXPECT_LE(a.max_rel, 1e-4);
    }
}

std::vector<std::string> suite_scenes() {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(fs::path(SHADEVAL_SOURCE_DIR) / "scenes"))
        if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
    std::sort(names.begin(), names.end());
    return names;
}

INSTANTIATE_TEST_SUITE_P(PovScenes, PovSuite, ::testing::ValuesIn(suite_scenes()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                             std::string n = p.param;
                             for (char& c : n)
                                 if (c == '-') c = '_';
                             return n;
                         });

struct Compared {
    PovAgreement agreement;
    ExternalRender pov;
};
Compared compare_with_reference(const Scene& s) {
    Compared c;
    const RenderResult ref = render(s);
    c.pov = render_external(RendererId::Povray, s, ExternalOptions{});
    EXPECT_EQ(c.pov.exit_code, kExitOk) << c.pov.error;
    if (c.pov.exit_code == kExitOk) c.agreement = agree(ref, c.pov.image);
    return c;
}

// The mesh2 mapping itself is exact, and the loader's corner normals are unit (computed
// ones the normalised facet sums), as POV-Ray uses them: the torus agrees like every other
// scene, with no mesh-normal-lengths difference.
TEST(PovMesh, SmoothMeshWithUnitNormalsAgrees) {
    const Scene s = load_suite("smooth-mesh-obj");
    for (const auto& o : s.objects) {
        if (const auto* m = std::get_if<Mesh>(&o.shape)) {
            for (const auto& n : m->normals) ASSERT_NEAR(glm::length(n), 1.0, 1e-15);
        }
    }
    EXPECT_FALSE(has_difference(pov::model_differences(s), "mesh-normal-lengths"));
    const Compared c = compare_with_reference(s);
    std::printf("[ pov      ] torus, unit normals: max interior error %.3g\n", c.agreement.max_rel);
    EXPECT_LE(c.agreement.max_rel, 1e-4);
}

// shininess 0: Blinn's roughness 1e300 gives S = 1 exactly; Phong loses the highlight where
// R.V <= 0, a named difference that shows.
TEST(PovMaterials, ShininessZero) {
    auto scene = [](const char* model) {
        return load_pov_text(std::string(R"({"format": "shadeval-scene/1", "name": "zero",
            "image": {"width": 64, "height": 48},
            "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0],
                       "fov_y": 35},
            "lights": [{"type": "directional", "direction": [1, -1, -1.2]}],
            "materials": {"m": {"color": [0.5, 0.5, 0.5], "kd": 0.3, "ks": 0.4,
                                "shininess": 0, "specular": ")") +
                             model + R"("}},
            "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1,
                         "material": "m"}]})");
    };
    const Compared blinn = compare_with_reference(scene("blinn"));
    EXPECT_LE(blinn.agreement.max_rel, 1e-4);
    const Compared phong = compare_with_reference(scene("phong"));
    EXPECT_TRUE(has_difference(phong.pov.differences, "shininess-zero"));
    EXPECT_GT(phong.agreement.max_rel, 0.1);
    std::printf("[ pov      ] shininess 0: blinn %.3g, phong %.3g (named)\n",
                blinn.agreement.max_rel, phong.agreement.max_rel);
}

// fresnel: POV-Ray's W = 1 makes highlights far brighter than the reference's maximum, so the
// first render clips and the runner must redo it with the analytic bound (values kept > 1).
TEST(PovRunner, ClippedRenderIsRedoneUnclipped) {
    const Scene s = load_suite("fresnel");
    const ExternalRender pov = render_external(RendererId::Povray, s, ExternalOptions{});
    ASSERT_EQ(pov.exit_code, kExitOk) << pov.error;
    const RenderResult ref = render(s);
    const float ref_max = *std::max_element(ref.rgb.begin(), ref.rgb.end());
    const float pov_max = *std::max_element(pov.image.rgb.begin(), pov.image.rgb.end());
    EXPECT_GT(pov_max, 1.25f * ref_max);
    // The Blinn peak with W = 1: ks I_L = 4 plus some diffuse, short of the analytic bound.
    EXPECT_GT(pov_max, 3.5f);
}

// A background 50 x brighter than the surfaces: at one scale the surfaces would get
// 1.25 * 50 * 7.6e-6 = 4.8e-4 of quantisation; the background's own pass keeps them exact.
TEST(PovRunner, BrightBackgroundKeepsSurfacePrecision) {
    Scene s = load_suite("phong-lobe");
    s.background = dvec3(50.0, 40.0, 30.0);
    const Compared c = compare_with_reference(s);
    std::printf("[ pov      ] background 50: max interior error %.3g\n", c.agreement.max_rel);
    EXPECT_LE(c.agreement.max_rel, 1e-4);
    // Background pixels: 50 at 1.25 * 50 / 65535 steps, relative 1e-5.
    EXPECT_NEAR(c.pov.image.rgb[0], 50.0f, 50.0f * 2e-5f);
}

TEST(PovDifferences, NamedWhereExpected) {
    EXPECT_TRUE(
        has_difference(pov::model_differences(load_suite("fresnel")), "fresnel-highlights"));
    EXPECT_TRUE(has_difference(pov::model_differences(load_suite("point-falloff")),
                               "inverse-square-falloff"));
    EXPECT_FALSE(has_difference(pov::model_differences(load_suite("smooth-mesh-obj")),
                                "mesh-normal-lengths"));
    EXPECT_FALSE(
        has_difference(pov::model_differences(load_suite("phong-lobe")), "contact-shadows"));
    EXPECT_TRUE(pov::model_differences(load_suite("blinn-lobe")).empty());
}

// contact-shadows names the first pairs in object order, whatever their places: 60 unit
// spheres on two lines (z = 0 and z = 50), listed in a shuffled order; neighbours on a line
// are 1 + gap apart, and touch (within POV-Ray's 1e-3) where the gap is 0 or 5e-4, not where
// it is 2e-3. The expected pairs come from the construction, not from the exporter's tests.
// Without the scene's shadows, nothing is named.
TEST(PovDifferences, ContactPairsInObjectOrder) {
    constexpr int kPerLine = 30;
    std::vector<int> place(2 * kPerLine);  // object i sits at slot place[i]
    for (int i = 0; i < 2 * kPerLine; ++i) place[size_t(i)] = i;
    std::mt19937 rng(1234);
    std::shuffle(place.begin(), place.end(), rng);
    const double gaps[] = {0.0, 5e-4, 2e-3};
    std::vector<double> x(2 * kPerLine);
    for (int line = 0; line < 2; ++line) {
        double at = 0.0;
        for (int k = 0; k < kPerLine; ++k) {
            x[size_t(line * kPerLine + k)] = at;
            at += 1.0 + gaps[k % 3];
        }
    }
    std::string objects;
    for (int i = 0; i < 2 * kPerLine; ++i) {
        const int slot = place[size_t(i)];
        objects += fmt::format(
            R"({}{{"type": "sphere", "center": [{}, 0, {}], "radius": 0.5, "material": "m"}})",
            i ? ", " : "", x[size_t(slot)], slot < kPerLine ? 0 : 50);
    }
    std::string expected;
    for (int i = 0; i < 2 * kPerLine && expected.size() < 200; ++i)
        for (int j = i + 1; j < 2 * kPerLine && expected.size() < 200; ++j) {
            const int a = std::min(place[size_t(i)], place[size_t(j)]);
            const int b = std::max(place[size_t(i)], place[size_t(j)]);
            if (b == a + 1 && a / kPerLine == b / kPerLine && gaps[a % kPerLine % 3] < 1e-3)
                expected += (expected.empty() ? "" : "; ") + fmt::format("objects {} and {}", i, j);
        }
    ASSERT_GE(expected.size(), 200u);  // the note is cut after the first few
    for (bool shadows : {true, false}) {
        const Scene s = load_pov_text(fmt::format(R"({{"format": "shadeval-scene/1", "name": "c",
          "image": {{"width": 8, "height": 8}},
          "camera": {{"type": "perspective", "position": [15, 20, 60], "look_at": [15, 0, 25], "fov_y": 60}},
          "lights": [{{"type": "directional", "direction": [0, -1, 0], "shadows": {}}}],
          "materials": {{"m": {{}}}}, "objects": [{}]}})",
                                                  shadows, objects));
        std::string got;
        for (const auto& d : pov::model_differences(s))
            if (d.id == "contact-shadows") got = d.detail.substr(d.detail.find("lost: ") + 6);
        EXPECT_EQ(got, shadows ? expected : "");
    }
}

// The same note on layouts that defeat a sweep along one axis or a cell grid: rows along each
// axis, piles of coincident spheres, nested spheres (bounds that overlap, surfaces that do
// not), boxes spanning many cells (a ground slab, a wall) and a plane, listed in a shuffled
// order. The expected pairs come from the shapes' own distances, tested for every pair here.
TEST(PovDifferences, ContactPairsOnRowsPilesAndLargeBoxes) {
    struct Ball {
        double x, y, z, r;
    };
    struct Slab {
        double lo[3], hi[3];
    };
    constexpr double kTol = 1e-3;
    for (uint32_t seed = 1; seed <= 24; ++seed) {
        std::mt19937 rng(seed);
        auto pick = [&](int n) { return int(rng() % uint32_t(n)); };
        std::vector<int> kind;  // 0 sphere, 1 box, 2 plane
        std::vector<Ball> balls;
        std::vector<Slab> slabs;
        auto sphere = [&](double x, double y, double z, double r) {
            kind.push_back(0);
            balls.push_back({x, y, z, r});
            slabs.push_back({});
        };
        auto box = [&](Slab b) {
            kind.push_back(1);
            balls.push_back({});
            slabs.push_back(b);
        };
        const double gaps[] = {0.0, 5e-4, 2e-3, 0.3};
        for (int k = 0; k < 60; ++k) {  // a row along a random axis, spheres on the ground
            const int axis = seed % 3 == 0 ? 1 : int(seed % 2) * 2;
            double at[3] = {0.0, 0.5, 0.0};
            at[axis] += k * (1.0 + gaps[pick(4)]);
            sphere(at[0], at[1] + (axis == 1 ? 0.0 : gaps[pick(4)]), at[2], 0.5);
        }
        for (int k = 0; k < 12; ++k) sphere(7.0, 3.0, 7.0, 0.25);  // a pile
        for (int k = 1; k <= 12; ++k)                              // nested, one grazing
            sphere(-9.0, 9.0, -9.0, k == 6 ? 5.0 + 0.5 * (k - 5) + 4e-4 : 0.5 * k);
        box({{-40.0, -1.0, -40.0}, {40.0, 0.0, 40.0}});               // the ground slab
        box({{-2.0, 0.0, -3.0}, {-1.0 - gaps[pick(4)], 4.0, 80.0}});  // a wall beside the rows
        for (int k = 0; k < 30; ++k) {                                // scattered small boxes
            const double x = pick(40) - 20.0, z = pick(40) - 20.0, y = gaps[pick(4)];
            box({{x, y, z}, {x + 0.4, y + 0.4, z + 0.4}});
        }
        kind.push_back(2);  // a plane high above everything but the nested spheres' tops
        balls.push_back({});
        slabs.push_back({});
        const size_t n = kind.size();
        std::vector<size_t> order(n);  // object i is shape order[i]
        for (size_t i = 0; i < n; ++i) order[i] = i;
        std::shuffle(order.begin(), order.end(), rng);
        auto dist_to = [](const Ball& b, const Slab& s) {
            double d2 = 0.0;
            const double c[3] = {b.x, b.y, b.z};
            for (int a = 0; a < 3; ++a) {
                const double e = std::max({s.lo[a] - c[a], c[a] - s.hi[a], 0.0});
                d2 += e * e;
            }
            return std::sqrt(d2);
        };
        auto near = [&](size_t a, size_t b) {
            if (kind[a] == 2 || kind[b] == 2) {
                const size_t o = kind[a] == 2 ? b : a;
                if (kind[o] == 0) return std::abs(balls[o].y - 14.0) <= balls[o].r + kTol;
                return slabs[o].hi[1] >= 14.0 - kTol;
            }
            if (kind[a] == 0 && kind[b] == 0) {
                const Ball &p = balls[a], &q = balls[b];
                const double d = std::hypot(p.x - q.x, p.y - q.y, p.z - q.z);
                return d <= p.r + q.r + kTol && d >= std::abs(p.r - q.r) - kTol;
            }
            if (kind[a] == 0 || kind[b] == 0)
                return kind[a] == 0 ? dist_to(balls[a], slabs[b]) <= balls[a].r + kTol
                                    : dist_to(balls[b], slabs[a]) <= balls[b].r + kTol;
            for (int ax = 0; ax < 3; ++ax)
                if (slabs[a].lo[ax] > slabs[b].hi[ax] + kTol ||
                    slabs[b].lo[ax] > slabs[a].hi[ax] + kTol)
                    return false;
            return true;
        };
        std::string objects, expected;
        for (size_t i = 0; i < n; ++i) {
            const size_t k = order[i];
            std::string o;
            if (kind[k] == 0)
                o = fmt::format(R"({{"type": "sphere", "center": [{}, {}, {}], "radius": {}, )",
                                balls[k].x, balls[k].y, balls[k].z, balls[k].r);
            else if (kind[k] == 1)
                o = fmt::format(R"({{"type": "box", "min": [{}, {}, {}], "max": [{}, {}, {}], )",
                                slabs[k].lo[0], slabs[k].lo[1], slabs[k].lo[2], slabs[k].hi[0],
                                slabs[k].hi[1], slabs[k].hi[2]);
            else
                o = R"({"type": "plane", "point": [0, 14, 0], "normal": [0, 1, 0], )";
            objects += (i ? ", " : "") + o + R"("material": "m"})";
        }
        for (size_t i = 0; i < n && expected.size() < 200; ++i)
            for (size_t j = i + 1; j < n && expected.size() < 200; ++j)
                if (near(order[i], order[j]))
                    expected +=
                        (expected.empty() ? "" : "; ") + fmt::format("objects {} and {}", i, j);
        const Scene s = load_pov_text(fmt::format(R"({{"format": "shadeval-scene/1", "name": "c",
          "image": {{"width": 8, "height": 8}},
          "camera": {{"type": "perspective", "position": [30, 30, 90], "look_at": [0, 0, 0], "fov_y": 60}},
          "lights": [{{"type": "directional", "direction": [0, -1, 0], "shadows": true}}],
          "materials": {{"m": {{}}}}, "objects": [{}]}})",
                                                  objects));
        std::string got;
        for (const auto& d : pov::model_differences(s))
            if (d.id == "contact-shadows") got = d.detail.substr(d.detail.find("lost: ") + 6);
        EXPECT_EQ(got, expected) << "seed " << seed;
    }
}

}  // namespace
}  // namespace shadeval
