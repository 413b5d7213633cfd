// `shadeval import` end to end: imported assimp-testmodels scenes validate against POV-Ray
// and Blender (matched) where their features are representable, and a failed import leaves
// nothing behind. Skipped, with a message, only when assimp-testmodels is not installed.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "tests/test_util.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
const fs::path kModels = "/usr/share/assimp/models";

class ImportCli : public ::testing::Test {
  protected:
    void SetUp() override {
        // ./dev installs the package: in CI (CI set) a missing one is a failure, not a skip.
        if (!fs::exists(kModels / "OBJ" / "cube_usemtl.obj")) {
            if (std::getenv("CI") != nullptr)
                GTEST_FAIL() << "assimp-testmodels is not installed under CI (" << kModels.string()
                             << " is missing); ./dev install installs it";
            GTEST_SKIP() << "assimp-testmodels is not installed (" << kModels.string()
                         << " is missing): apt-get install assimp-testmodels";
        }
        char tmpl[] = "/tmp/shadeval-import-cli-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override {
        if (!dir_.empty()) fs::remove_all(dir_);
    }
    test::RunResult run(const std::vector<std::string>& args) {
        return test::run_shadeval(args, {.cwd = dir_});
    }
    fs::path dir_;
};

TEST_F(ImportCli, ImportedScenesValidateAgainstPovrayAndBlender) {
    // COLLADA <phong> (cube_triangulate.dae) and MTL with Ks/Ns (cube_usemtl.obj): everything
    // representable except MTL's illum-1 note, so both renderers must pass at the usual gates.
    auto a = run({"import", (kModels / "Collada/cube_triangulate.dae").string(), "-o",
                  "suite/cube-phong.json", "--size", "96x72"});
    ASSERT_EQ(a.exit_code, 0) << a.err;
    auto b = run({"import", (kModels / "OBJ/cube_usemtl.obj").string(), "-o",
                  "suite/cube-usemtl.json", "--size", "96x72"});
    ASSERT_EQ(b.exit_code, 0) << b.err;
    EXPECT_NE(b.out.find("difference mtl-illum-1 material mtl"), std::string::npos) << b.out;
    EXPECT_NE(b.err.find("warning: missing-material"), std::string::npos) << b.err;
    auto v = run({"validate", "suite", "--renderers", "reference,povray,blender", "--out", "rep"});
    EXPECT_EQ(v.exit_code, 0) << v.err;
    std::ifstream in(dir_ / "rep" / "report.json");
    const json r = json::parse(in);
    int passed = 0;
    for (const auto& s : r["scenes"])
        for (const auto& res : s["results"]) {
            EXPECT_EQ(res["status"], "pass") << s["name"] << " " << res["renderer"];
            passed += res["status"] == "pass" && res["renderer"] != "reference";
        }
    EXPECT_EQ(passed, 4);
}

TEST_F(ImportCli, FailedImportLeavesNothing) {
    auto r = run({"import", (kModels / "OBJ/testpoints.obj").string(), "-o", "out/s.json"});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("testpoints.obj: nothing to render: no triangles"), std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "out"));
    // An existing scene is not replaced by a failed import.
    fs::create_directories(dir_ / "keep");
    std::ofstream(dir_ / "keep" / "s.json") << "old";
    r = run({"import", (kModels / "invalid/empty.obj").string(), "-o", "keep/s.json"});
    EXPECT_EQ(r.exit_code, 2);
    std::ifstream in(dir_ / "keep" / "s.json");
    std::string text;
    in >> text;
    EXPECT_EQ(text, "old");
    EXPECT_FALSE(fs::exists(dir_ / "keep" / "meshes"));
}

TEST_F(ImportCli, BadOptionsExitTwo) {
    const std::string m = (kModels / "OBJ/box.obj").string();
    EXPECT_EQ(run({"import", m, "-o", "s.json", "--size", "0x10"}).exit_code, 2);
    EXPECT_EQ(run({"import", m, "-o", "s.json", "--spp", "3"}).exit_code, 2);
    EXPECT_EQ(run({"import", m, "-o", "s.json", "--camera", "front"}).exit_code, 2);
    EXPECT_EQ(run({"import", m, "-o", "s.json", "--lights", "from-file"}).exit_code, 2);
    EXPECT_FALSE(fs::exists(dir_ / "s.json"));
    EXPECT_EQ(run({"import", m, "-o", "s.json"}).exit_code, 0);
    EXPECT_TRUE(fs::exists(dir_ / "s.json"));
    EXPECT_TRUE(fs::exists(dir_ / "meshes" / "s-0.obj"));
    // What import wrote renders (the render of a scene with triangles shows them).
    EXPECT_EQ(run({"render", "s.json", "-o", "s.exr"}).exit_code, 0);
}

}  // namespace
}  // namespace shadeval
