// shadeval import's library: the mapping rules (pure, with numbers chosen here) and the
// importer on assimp-testmodels files, checked against values read from the MTL and DAE
// text (quoted beside each check). Files of assimp-testmodels are skipped, with a message,
// only when the package is not installed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <variant>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "scene/import_assimp.h"
#include "scene/import_mapping.h"
#include "scene/loader.h"
#include "tests/test_util.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;
const fs::path kModels = "/usr/share/assimp/models";

// ./dev installs the package: in CI (CI set) a missing one is a failure, not a skip.
#define REQUIRE_TESTMODELS()                                                                \
    if (!fs::exists(kModels / "OBJ" / "spider.obj") && std::getenv("CI") != nullptr)        \
        GTEST_FAIL() << "assimp-testmodels is not installed under CI (" << kModels.string() \
                     << " is missing); ./dev install installs it";                          \
    if (!fs::exists(kModels / "OBJ" / "spider.obj"))                                        \
    GTEST_SKIP() << "assimp-testmodels is not installed (" << kModels.string()              \
                 << " is missing): apt-get install assimp-testmodels"

bool has_difference(const std::vector<ImportDifference>& d, const std::string& id) {
    for (const auto& x : d)
        if (x.id == id) return true;
    return false;
}

// --- the rules -----------------------------------------------------------------------------

TEST(ImportMapping, DiffuseSplitsIntoColourAndKd) {
    SourceMaterial s;
    s.format = SourceFormat::Collada;
    s.shading_model = 3;
    s.diffuse = {0.4, 0.2, 0.1};
    const MappedMaterial m = map_material(s, dvec3(0.0));
    EXPECT_DOUBLE_EQ(m.material.kd, 0.4);
    EXPECT_DOUBLE_EQ(m.material.color.x, 1.0);
    EXPECT_DOUBLE_EQ(m.material.color.y, 0.5);
    EXPECT_DOUBLE_EQ(m.material.color.z, 0.25);
    EXPECT_TRUE(m.differences.empty());
}

TEST(ImportMapping, ColouredSpecularIsTheMeanAndNamed) {
    SourceMaterial s;
    s.format = SourceFormat::Collada;
    s.shading_model = 4;
    s.specular = {0.6, 0.3, 0.0};
    s.shininess = 50;
    const MappedMaterial m = map_material(s, dvec3(0.0));
    EXPECT_NEAR(m.material.ks, 0.3, 1e-15);
    EXPECT_EQ(m.material.specular, SpecularModel::Blinn);
    EXPECT_DOUBLE_EQ(m.material.shininess, 50.0);
    ASSERT_TRUE(has_difference(m.differences, "coloured-specular"));
    // Grey specular: exact, no difference.
    s.specular = dvec3(0.3);
    EXPECT_FALSE(has_difference(map_material(s, dvec3(0.0)).differences, "coloured-specular"));
}

TEST(ImportMapping, AmbientFitsKaAndNamesAColourNotProportional) {
    SourceMaterial s;
    s.format = SourceFormat::Mtl;
    s.illum = 2;
    s.diffuse = {0.8, 0.4, 0.2};
    s.ambient = {0.4, 0.2, 0.1};  // = 0.5 * diffuse: ka color = ambient with color (1, .5, .25)
    MappedMaterial m = map_material(s, dvec3(0.1));
    EXPECT_NEAR(m.material.ka, 0.4, 1e-12);
    EXPECT_FALSE(has_difference(m.differences, "ambient-colour"));
    s.ambient = dvec3(0.2);  // grey against a coloured diffuse
    m = map_material(s, dvec3(0.1));
    ASSERT_TRUE(has_difference(m.differences, "ambient-colour"));
    // Least squares of (1, .5, .25) k = (.2, .2, .2): k = .2 * 1.75 / 1.3125.
    EXPECT_NEAR(m.material.ka, 0.2 * 1.75 / 1.3125, 1e-12);
}

TEST(ImportMapping, MtlIllumChoosesTheHighlight) {
    SourceMaterial s;
    s.format = SourceFormat::Mtl;
    s.specular = dvec3(0.5);
    s.shininess = 20;
    s.illum = 2;
    MappedMaterial m = map_material(s, dvec3(0.1));
    EXPECT_EQ(m.material.specular, SpecularModel::Blinn);
    EXPECT_DOUBLE_EQ(m.material.ks, 0.5);
    EXPECT_TRUE(m.differences.empty());
    s.illum = 1;
    EXPECT_TRUE(has_difference(map_material(s, dvec3(0.1)).differences, "mtl-illum-1"));
    s.illum = 3;
    EXPECT_TRUE(has_difference(map_material(s, dvec3(0.1)).differences, "mtl-illum"));
    // illum 0: the constant colour Kd through ka * color * Ia, exact for a grey ambient.
    s.illum = 0;
    s.diffuse = {0.5, 0.25, 0.0};
    m = map_material(s, dvec3(0.1));
    EXPECT_DOUBLE_EQ(m.material.kd, 0.0);
    EXPECT_DOUBLE_EQ(m.material.ks, 0.0);
    EXPECT_NEAR(m.material.ka * m.material.color.x * 0.1, 0.5, 1e-12);
    EXPECT_NEAR(m.material.ka * m.material.color.y * 0.1, 0.25, 1e-12);
    EXPECT_FALSE(has_difference(m.differences, "unlit"));
    EXPECT_TRUE(has_difference(map_material(s, dvec3(0.0)).differences, "unlit"));
}

TEST(ImportMapping, LambertHasNoHighlightAndOpacityIsNamed) {
    SourceMaterial s;
    s.format = SourceFormat::Collada;
    s.shading_model = 2;
    s.specular = dvec3(0.5);
    s.opacity = 0.25;
    const MappedMaterial m = map_material(s, dvec3(0.0));
    EXPECT_DOUBLE_EQ(m.material.ks, 0.0);
    EXPECT_TRUE(has_difference(m.differences, "transparency"));
}

TEST(ImportMapping, LightAttenuation) {
    SourceLight l;
    l.type = SourceLightType::Point;
    l.colour = {2.0, 1.0, 0.0};
    MappedLight m = map_light(l, 10.0);  // constant 1: falloff none, exact
    ASSERT_TRUE(m.light);
    EXPECT_EQ(m.light->falloff, Falloff::None);
    EXPECT_DOUBLE_EQ(m.light->intensity, 2.0);
    EXPECT_DOUBLE_EQ(m.light->color.y, 0.5);
    EXPECT_TRUE(m.differences.empty());
    l.att_constant = 0.0;
    l.att_quadratic = 0.5;  // pure inverse square
    m = map_light(l, 10.0);
    EXPECT_EQ(m.light->falloff, Falloff::InverseSquare);
    EXPECT_DOUBLE_EQ(m.light->intensity, 4.0);
    EXPECT_TRUE(m.differences.empty());
    l.att_constant = 1.0;
    l.att_quadratic = 0.01;  // 1 / (1 + 0.01 d^2): matched at d = 20 -> 1/5, inverse square
    m = map_light(l, 20.0);
    EXPECT_EQ(m.light->falloff, Falloff::InverseSquare);
    EXPECT_NEAR(m.light->intensity / 400.0, 2.0 / 5.0, 1e-12);
    EXPECT_TRUE(has_difference(m.differences, "light-attenuation"));
    l.type = SourceLightType::Spot;
    EXPECT_TRUE(has_difference(map_light(l, 20.0).differences, "spot-light"));
    l.type = SourceLightType::Ambient;
    m = map_light(l, 20.0);
    EXPECT_FALSE(m.light);
    EXPECT_DOUBLE_EQ(m.ambient.x, 2.0);
}

TEST(ImportMapping, DocsNameEveryRuleAndDifference) {
    std::ifstream in(fs::path(SHADEVAL_SOURCE_DIR) / "docs" / "import.md");
    const std::string doc{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    ASSERT_FALSE(doc.empty());
    for (const auto& r : import_mapping_table())
        EXPECT_NE(doc.find("`" + r.id + "`"), std::string::npos) << r.id;
    for (const auto& id : import_difference_ids())
        EXPECT_NE(doc.find("`" + id + "`"), std::string::npos) << id;
}

// --- assimp-testmodels -----------------------------------------------------------------

class ImportFiles : public ::testing::Test {
  protected:
    void SetUp() override {
        char tmpl[] = "/tmp/shadeval-import-test-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override { fs::remove_all(dir_); }
    // Imports, writes and loads back; the scene must load.
    ImportResult import(const std::string& rel, ImportOptions opt = {}) {
        const fs::path out = dir_ / (fs::path(rel).stem().string() + ".json");
        ImportResult r = import_model(kModels / rel, out, opt);
        if (!r) return r;
        const std::string e = write_import(r, out);
        EXPECT_EQ(e, "");
        LoadResult l = load_scene_file(out);
        EXPECT_TRUE(l) << l.error;
        if (l) loaded_ = *l.scene;
        return r;
    }
    const nlohmann::ordered_json& material(const ImportResult& r, const std::string& name) {
        return r.scene["materials"][name];
    }
    fs::path dir_;
    Scene loaded_;
};

TEST_F(ImportFiles, CubeUsemtlMapsTheMtlValues) {
    REQUIRE_TESTMODELS();
    const ImportResult r = import("OBJ/cube_usemtl.obj");
    ASSERT_TRUE(r) << r.error;
    EXPECT_EQ(r.triangles, 12);
    // cube_usemtl.mtl: newmtl mtl / Ka 1 1 1 / Kd 1 1 1 / Ns 200 / Ks 0.05 0.05 0.05
    const auto& m = material(r, "mtl");
    EXPECT_DOUBLE_EQ(m["kd"].get<double>(), 1.0);
    EXPECT_DOUBLE_EQ(m["ka"].get<double>(), 1.0);
    EXPECT_NEAR(m["ks"].get<double>(), 0.05, 1e-7);
    EXPECT_DOUBLE_EQ(m["shininess"].get<double>(), 200.0);
    EXPECT_EQ(m["specular"], "blinn");
    // newmtl mtl2 / Ns 16.000 / Ks 0.375 0.375 0.375
    EXPECT_DOUBLE_EQ(material(r, "mtl2")["ks"].get<double>(), 0.375);
    EXPECT_DOUBLE_EQ(material(r, "mtl2")["shininess"].get<double>(), 16.0);
    // `usemtl mtl3` names no material of the MTL: assimp's default, with a warning.
    bool warned = false;
    for (const auto& w : r.warnings) warned |= w.id == "missing-material";
    EXPECT_TRUE(warned);
    EXPECT_EQ(loaded_.objects.size(), 4u);
}

TEST_F(ImportFiles, SpiderZeroNormalIsRepairedAndCounted) {
    REQUIRE_TESTMODELS();
    // spider.obj line 1560 (vn #488) is "vn 0.000000 0.000000 0.000000", used at 108 corners;
    // the scene loader rejects a zero given normal, so the importer must repair it.
    const ImportResult r = import("OBJ/spider.obj");
    ASSERT_TRUE(r) << r.error;
    bool found = false;
    for (const auto& w : r.warnings)
        if (w.id == "zero-normal") {
            found = true;
            EXPECT_EQ(w.count, 108);
        }
    EXPECT_TRUE(found);
    // spider.mtl: newmtl Skin / Kd 0.827451 0.792157 0.772549 / map_Kd .\wal67ar_small.jpg
    EXPECT_TRUE(has_difference(r.differences, "texture"));
    EXPECT_EQ(r.materials, 4);
}

TEST_F(ImportFiles, DuckCameraAndBlinnFromTheDae) {
    REQUIRE_TESTMODELS();
    ImportOptions opt;
    opt.camera = ImportCamera::FromFile;
    opt.lights = ImportLights::FromFile;
    const ImportResult r = import("Collada/duck.dae", opt);
    ASSERT_TRUE(r) << r.error;
    EXPECT_EQ(r.triangles, 4212);
    // <blinn> ... <specular><color>0 0 0 1 ... <shininess><float>0.3
    const auto& m = material(r, "blinn3");
    EXPECT_EQ(m["specular"], "blinn");
    EXPECT_NEAR(m["shininess"].get<double>(), 0.3, 1e-7);
    EXPECT_DOUBLE_EQ(m["ks"].get<double>(), 0.0);
    EXPECT_TRUE(has_difference(r.differences, "texture"));  // <texture texture="file2-sampler"
    // <yfov>37.8492</yfov> <aspect_ratio>1.5</aspect_ratio>: 320 x 213, fov_y 37.8492
    EXPECT_NEAR(r.scene["camera"]["fov_y"].get<double>(), 37.8492, 1e-4);
    EXPECT_EQ(r.scene["image"]["width"], 320);
    EXPECT_EQ(r.scene["image"]["height"], 213);
    // <directional><color>1 1 1</color>
    ASSERT_EQ(r.scene["lights"].size(), 1u);
    EXPECT_EQ(r.scene["lights"][0]["type"], "directional");
    EXPECT_DOUBLE_EQ(r.scene["lights"][0]["intensity"].get<double>(), 1.0);
}

TEST_F(ImportFiles, CubePhongFromTheDae) {
    REQUIRE_TESTMODELS();
    const ImportResult r = import("Collada/cube_triangulate.dae");
    ASSERT_TRUE(r) << r.error;
    // <phong> <diffuse><color>0.137255 0.403922 0.870588 1 <specular>0.5 0.5 0.5 <shininess>16
    ASSERT_EQ(r.scene["materials"].size(), 1u);
    const auto& m = r.scene["materials"].begin().value();
    EXPECT_EQ(m["specular"], "phong");
    EXPECT_NEAR(m["kd"].get<double>(), 0.870588, 1e-6);
    EXPECT_NEAR(m["color"][0].get<double>() * m["kd"].get<double>(), 0.137255, 1e-6);
    EXPECT_NEAR(m["color"][1].get<double>() * m["kd"].get<double>(), 0.403922, 1e-6);
    EXPECT_DOUBLE_EQ(m["ks"].get<double>(), 0.5);
    EXPECT_DOUBLE_EQ(m["shininess"].get<double>(), 16.0);
    EXPECT_TRUE(r.differences.empty());
}

TEST_F(ImportFiles, LightsDaePointSunSpot) {
    REQUIRE_TESTMODELS();
    ImportOptions opt;
    opt.lights = ImportLights::FromFile;
    const ImportResult r = import("Collada/lights.dae", opt);
    ASSERT_TRUE(r) << r.error;
    // Lamp (point, quadratic 0.00111109), Sun (directional), Spot, Hemi (black), Area.
    ASSERT_EQ(r.scene["lights"].size(), 4u);
    EXPECT_TRUE(has_difference(r.differences, "light-attenuation"));
    EXPECT_TRUE(has_difference(r.differences, "spot-light"));
    EXPECT_EQ(r.scene["lights"][1]["type"], "directional");
}

TEST_F(ImportFiles, FilesWithoutTrianglesAreClearErrors) {
    REQUIRE_TESTMODELS();
    for (const char* rel : {"OBJ/testpoints.obj", "OBJ/testline.obj", "invalid/empty.obj",
                            "OBJ/number_formats.obj", "Collada/library_animation_clips.dae"}) {
        const ImportResult r = import(rel);
        EXPECT_FALSE(r) << rel;
        EXPECT_NE(r.error.find(rel), std::string::npos) << r.error;
        EXPECT_TRUE(r.files.empty());
    }
    EXPECT_NE(import("OBJ/testpoints.obj").error.find("no triangles"), std::string::npos);
    EXPECT_FALSE(import("OBJ/no-such-file.obj"));
    ImportOptions opt;
    opt.camera = ImportCamera::FromFile;
    EXPECT_NE(import("OBJ/box.obj", opt).error.find("no camera"), std::string::npos);
}

TEST_F(ImportFiles, Utf16AndByteOrderMarksAreConverted) {
    REQUIRE_TESTMODELS();
    // box_UTF16BE.obj starts FE FF; cube_UTF16LE.dae FF FE; cube_UTF8BOM.dae EF BB BF.
    for (const char* rel :
         {"OBJ/box_UTF16BE.obj", "Collada/cube_UTF16LE.dae", "Collada/cube_UTF8BOM.dae"}) {
        const ImportResult r = import(rel);
        ASSERT_TRUE(r) << r.error;
        EXPECT_EQ(r.triangles, 12) << rel;
        int64_t encoding = 0;
        for (const auto& w : r.warnings)
            if (w.id == "encoding") encoding += w.count;
        EXPECT_EQ(encoding, 1) << rel;
    }
}

TEST_F(ImportFiles, PointsAndLinesAreSkippedWithWarnings) {
    REQUIRE_TESTMODELS();
    const ImportResult r = import("OBJ/testmixed.obj");
    ASSERT_TRUE(r) << r.error;
    int64_t points = 0, lines = 0;
    for (const auto& w : r.warnings) {
        if (w.id == "points") points = w.count;
        if (w.id == "lines") lines = w.count;
    }
    EXPECT_GT(points, 0);
    EXPECT_GT(lines, 0);
    EXPECT_EQ(r.triangles, 12);
}

// Files written here, for the outcomes docs/import.md defines (no assimp-testmodels needed).
class ImportCrafted : public ImportFiles {
  protected:
    fs::path write(const std::string& name, const std::string& text) {
        std::ofstream(dir_ / name, std::ios::binary) << text;
        return dir_ / name;
    }
    ImportResult import_here(const fs::path& model, ImportOptions opt = {}) {
        const fs::path out = dir_ / "out" / (model.stem().string() + ".json");
        ImportResult r = import_model(model, out, opt);
        if (!r) return r;
        EXPECT_EQ(write_import(r, out), "");
        LoadResult l = load_scene_file(out);
        EXPECT_TRUE(l) << l.error;
        if (l) loaded_ = *l.scene;
        return r;
    }
};

TEST_F(ImportCrafted, PolygonOf300CornersIsTriangulated) {
    std::string obj;
    for (int i = 0; i < 300; ++i)
        obj +=
            fmt::format("v {} {} 0\n", std::cos(i * 2 * M_PI / 300), std::sin(i * 2 * M_PI / 300));
    obj += "f";
    for (int i = 1; i <= 300; ++i) obj += fmt::format(" {}", i);
    obj += "\n";
    const ImportResult r = import_here(write("disc.obj", obj));
    ASSERT_TRUE(r) << r.error;
    EXPECT_EQ(r.triangles, 298);
    // No normals in the file: flat.
    EXPECT_FALSE(r.scene["objects"][0]["smooth"].get<bool>());
}

TEST_F(ImportCrafted, AllZeroNormalsAreRepaired) {
    const ImportResult r =
        import_here(write("z.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nf 1//1 2//1 3//1\n"));
    ASSERT_TRUE(r) << r.error;
    ASSERT_EQ(r.warnings.size(), 1u);
    EXPECT_EQ(r.warnings[0].id, "zero-normal");
    EXPECT_EQ(r.warnings[0].count, 3);
    ASSERT_EQ(loaded_.objects.size(), 1u);
    const Mesh& m = std::get<Mesh>(loaded_.objects[0].shape);
    ASSERT_FALSE(m.normals.empty());
    EXPECT_DOUBLE_EQ(std::abs(m.normals[0].z), 1.0);  // the facet normal (0, 0, 1)
}

TEST_F(ImportCrafted, MissingMtlIsAWarningAndTheDefaultMaterial) {
    const ImportResult r = import_here(
        write("m.obj", "mtllib nowhere.mtl\nusemtl red\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
    ASSERT_TRUE(r) << r.error;
    bool warned = false;
    for (const auto& w : r.warnings) warned |= w.id == "missing-material";
    EXPECT_TRUE(warned);
    // assimp's default material: diffuse 0.6 grey.
    EXPECT_NEAR(r.scene["materials"].begin().value()["kd"].get<double>(), 0.6, 1e-7);
}

// assimp reads these as NaN and infinity; import used to zero them without a word.
TEST_F(ImportCrafted, NonFiniteMtlValuesAreInputErrorsNamingFileAndLine) {
    const std::string obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n";
    const fs::path model = write("m.obj", obj);
    struct Case {
        std::string mtl, where, why;
    };
    for (const Case& c :
         {Case{"newmtl red\nKd nan 0 0\n", "m.mtl:2: 'Kd nan 0 0'", "nan is not finite"},
          Case{"newmtl red\nKd 1 0 0\n  Ns 1e309 # shiny\n", "m.mtl:3: 'Ns 1e309'",
               "1e309 is too large for a double"},
          Case{"newmtl red\nKs 0.5 inf 0\n", "m.mtl:2: 'Ks 0.5 inf 0'", "inf is not finite"},
          Case{"newmtl red\nd -halo NaN\n", "m.mtl:2: 'd -halo NaN'", "NaN is not finite"}}) {
        write("m.mtl", c.mtl);
        const ImportResult r = import_model(model, dir_ / "out" / "m.json", {});
        ASSERT_FALSE(r) << c.mtl;
        EXPECT_NE(r.error.find((dir_ / c.where).string()), std::string::npos) << r.error;
        EXPECT_NE(r.error.find(c.why), std::string::npos) << r.error;
        EXPECT_NE(r.error.find("a material file of " + model.string()), std::string::npos)
            << r.error;
        const auto cli = test::run_shadeval(
            {"import", model.string(), "-o", (dir_ / "cli" / "m.json").string()});
        EXPECT_EQ(cli.exit_code, 2) << cli.err;
        EXPECT_NE(cli.err.find(c.why), std::string::npos) << cli.err;
        EXPECT_FALSE(fs::exists(dir_ / "cli" / "m.json"));
    }
    // Finite values still import (assimp itself rejects -halo and spectral).
    write("m.mtl", "newmtl red\nKd 1 0 0\nNs 20\nd 0.5\nKs 0.2 0.2 0.2 # grey\n");
    const ImportResult ok = import_here(model);
    EXPECT_TRUE(ok) << ok.error;
}

TEST_F(ImportCrafted, AllNonFiniteVerticesSayWhyNotEmpty) {
    const fs::path model = write("nf.obj", "v nan 0 0\nv 0 inf 0\nv 0 0 1e999\nf 1 2 3\n");
    const ImportResult r = import_model(model, dir_ / "out" / "nf.json", {});
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error.find("empty"), std::string::npos) << r.error;
    EXPECT_NE(r.error.find("non-finite coordinates"), std::string::npos) << r.error;
    EXPECT_NE(r.error.find(model.string() + ":1: nan is not finite"), std::string::npos) << r.error;
    EXPECT_NE(r.error.find("3 vertex statements"), std::string::npos) << r.error;
    // One bad vertex among good ones: its triangle is skipped, the warning says where.
    const ImportResult some =
        import_here(write("some.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 nan\nf 1 2 3\nf 1 2 4\n"));
    ASSERT_TRUE(some) << some.error;
    ASSERT_EQ(some.warnings.size(), 1u);
    EXPECT_EQ(some.warnings[0].id, "non-finite");
    EXPECT_NE(some.warnings[0].detail.find("some.obj:4: nan is not finite"), std::string::npos)
        << some.warnings[0].detail;
}

TEST_F(ImportCrafted, Utf8ByteOrderMarkIsDropped) {
    // assimp alone reads the first statement as "<BOM>v" and fails: "vertex index out of range".
    const ImportResult r =
        import_here(write("bom.obj", "\xEF\xBB\xBFv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
    ASSERT_TRUE(r) << r.error;
    EXPECT_EQ(r.triangles, 1);
}

TEST_F(ImportCrafted, OrthographicColladaCameraIsAnError) {
    REQUIRE_TESTMODELS();
    // cameras.dae with its first camera made orthographic (xmag 3.5 in place of xfov 49.13434).
    std::ifstream in(kModels / "Collada" / "cameras.dae");
    std::string dae{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    const auto p = dae.find("<perspective>");
    const auto x = dae.find("<xfov sid=\"xfov\">49.13434</xfov>");
    const auto e = dae.find("</perspective>");
    ASSERT_TRUE(p != std::string::npos && x != std::string::npos && e != std::string::npos);
    dae.replace(e, 14, "</orthographic>");
    dae.replace(x, 32, "<xmag sid=\"xmag\">3.5</xmag>");
    dae.replace(p, 13, "<orthographic>");
    const fs::path f = write("ortho.dae", dae);
    ImportOptions opt;
    opt.camera = ImportCamera::FromFile;
    const ImportResult r = import_here(f, opt);
    EXPECT_FALSE(r);
    EXPECT_NE(r.error.find("orthographic"), std::string::npos) << r.error;
    EXPECT_TRUE(import_here(f));  // --camera auto
}

TEST_F(ImportCrafted, GarbageNeverCrashes) {
    // Binary garbage, a face index out of range, an empty or broken COLLADA file:
    // each a scene that loads or an error naming the file.
    const std::vector<std::pair<std::string, std::string>> files = {
        {"garbage.obj", std::string("\x00\x01\xff\xfe v f 9 9 9\n", 14)},
        {"range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n"},
        {"empty.dae", ""},
        {"bad.dae", "<?xml version=\"1.0\"?><COLLADA><library_geometries>"},
    };
    for (const auto& [name, text] : files) {
        const ImportResult r = import_here(write(name, text));
        if (!r) {
            EXPECT_NE(r.error.find(name), std::string::npos) << r.error;
        }
    }
}

}  // namespace
}  // namespace shadeval
