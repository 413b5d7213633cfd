// End-to-end tests of the shadeval binary: exit codes (core/exit_codes.h), what is
// written (and, on failure, that nothing is), and the files' channel layout.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>

#include "tests/test_util.h"

namespace {

namespace fs = std::filesystem;

constexpr uint32_t kNoObject = 0xFFFFFFFFu;

// A sphere in front of the camera, lit head-on, on a distinctive background.
const char* const kGoodScene = R"({
  "format": "shadeval-scene/1",
  "name": "cli-good",
  "image": {"width": 16, "height": 12, "samples_per_pixel": 1},
  "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0], "fov_y": 40},
  "background": [0.25, 0.5, 0.75],
  "lights": [{"type": "directional", "direction": [0, 0, -1]}],
  "materials": {"m": {}},
  "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}]
})";

fs::path MakeTempDir(const char* tag) {
    std::string tmpl =
        (fs::temp_directory_path() / (std::string("shadeval-cli-") + tag + "-XXXXXX")).string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    return tmpl;
}

namespace test = shadeval::test;
using Outcome = test::RunResult;

class Cli : public ::testing::Test {
  protected:
    fs::path work_;  // fresh folder the command runs in; only its own outputs land here

    void SetUp() override { work_ = MakeTempDir("work"); }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(work_, ec);
    }

    // Runs `shadeval ARGS` inside work_ (stdin from /dev/null).
    Outcome Shadeval(const std::vector<std::string>& args) const {
        return test::run_shadeval(args, {.cwd = work_});
    }

    void Write(const fs::path& rel, const std::string& text) const {
        const fs::path p = work_ / rel;
        fs::create_directories(p.parent_path());
        std::ofstream(p, std::ios::binary) << text;
    }

    // Every entry of work_, recursively, hidden files included.
    std::set<std::string> Files() const {
        std::set<std::string> names;
        for (const auto& e : fs::recursive_directory_iterator(work_))
            names.insert(fs::relative(e.path(), work_).generic_string());
        return names;
    }
};

std::string Describe(const Outcome& r) {
    return "exit " + std::to_string(r.exit_code) + "\nstdout: " + r.out + "\nstderr: " + r.err;
}

struct ImageInfo {
    bool ok = false;
    int width = 0, height = 0;
    std::vector<std::string> channels;
    OIIO::TypeDesc format;
    std::vector<OIIO::TypeDesc> channelformats;
};

ImageInfo Inspect(const fs::path& p) {
    ImageInfo info;
    auto in = OIIO::ImageInput::open(p.string());
    if (!in) return info;
    const OIIO::ImageSpec& spec = in->spec();
    info.ok = true;
    info.width = spec.width;
    info.height = spec.height;
    info.channels = spec.channelnames;
    info.format = spec.format;
    info.channelformats = spec.channelformats;
    return info;
}

template <typename T>
std::vector<T> ReadPixels(const fs::path& p, OIIO::TypeDesc type) {
    auto in = OIIO::ImageInput::open(p.string());
    if (!in) return {};
    const OIIO::ImageSpec& spec = in->spec();
    std::vector<T> data(size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels));
    if (!in->read_image(0, 0, 0, spec.nchannels, type, data.data())) return {};
    return data;
}

void ExpectRgbExr(const fs::path& p, int width, int height) {
    const ImageInfo info = Inspect(p);
    ASSERT_TRUE(info.ok) << p << ": " << OIIO::geterror();
    EXPECT_EQ(info.width, width);
    EXPECT_EQ(info.height, height);
    EXPECT_EQ(info.channels, (std::vector<std::string>{"R", "G", "B"}));
    EXPECT_EQ(info.format, OIIO::TypeDesc::FLOAT);
    for (const auto& f : info.channelformats) EXPECT_EQ(f, OIIO::TypeDesc::FLOAT);
}

// OpenEXR keeps channels sorted by name, so the aux channels are compared as a set and
// read by name.
void ExpectAuxExr(const fs::path& p, int width, int height, bool mixed) {
    const ImageInfo info = Inspect(p);
    ASSERT_TRUE(info.ok) << p << ": " << OIIO::geterror();
    EXPECT_EQ(info.width, width);
    EXPECT_EQ(info.height, height);
    std::set<std::string> want = {"id", "face", "shadow0"};
    if (mixed) want.insert("mixed");
    EXPECT_EQ(std::set<std::string>(info.channels.begin(), info.channels.end()), want);
    EXPECT_EQ(info.channels.size(), want.size());
    EXPECT_EQ(info.format, OIIO::TypeDesc::UINT);
    for (const auto& f : info.channelformats) EXPECT_EQ(f, OIIO::TypeDesc::UINT);
}

// One aux channel, by name (empty when absent or unreadable).
std::vector<uint32_t> AuxChannel(const fs::path& p, const std::string& name) {
    const ImageInfo info = Inspect(p);
    const auto all = ReadPixels<uint32_t>(p, OIIO::TypeDesc::UINT);
    const size_t nc = info.channels.size();
    std::vector<uint32_t> out;
    for (size_t c = 0; c < nc; ++c)
        if (info.channels[c] == name)
            for (size_t i = c; i < all.size(); i += nc) out.push_back(all[i]);
    return out;
}

// --- help and usage -------------------------------------------------------------------

TEST_F(Cli, HelpExitsZero) {
    const Outcome r = Shadeval({"--help"});
    EXPECT_EQ(r.exit_code, 0) << Describe(r);
    EXPECT_NE(r.out.find("render"), std::string::npos) << Describe(r);
}

TEST_F(Cli, RenderHelpExitsZero) {
    const Outcome r = Shadeval({"render", "--help"});
    EXPECT_EQ(r.exit_code, 0) << Describe(r);
    EXPECT_NE(r.out.find("--spp"), std::string::npos) << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{});
}

TEST_F(Cli, VersionExitsZero) {
    const Outcome r = Shadeval({"--version"});
    EXPECT_EQ(r.exit_code, 0) << Describe(r);
    EXPECT_NE(r.out.find("shadeval"), std::string::npos) << Describe(r);
}

TEST_F(Cli, NoSubcommandExitsTwo) {
    const Outcome r = Shadeval({});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
}

TEST_F(Cli, UnknownSubcommandExitsTwo) {
    const Outcome r = Shadeval({"frobnicate", "scene.json"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
}

TEST_F(Cli, UnknownOptionExitsTwo) {
    Write("scene.json", kGoodScene);
    const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr", "--bogus"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

TEST_F(Cli, MissingSceneArgumentExitsTwo) {
    const Outcome r = Shadeval({"render", "-o", "OUT.exr"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{});
}

TEST_F(Cli, MissingOutputExitsTwo) {
    Write("scene.json", kGoodScene);
    const Outcome r = Shadeval({"render", "scene.json"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

TEST_F(Cli, OutputWithoutExrExtensionExitsTwo) {
    Write("scene.json", kGoodScene);
    for (const char* out : {"OUT.png", "OUT", "OUT.exr.tmp"}) {
        const Outcome r = Shadeval({"render", "scene.json", "-o", out});
        EXPECT_EQ(r.exit_code, 2) << out << "\n" << Describe(r);
    }
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

TEST_F(Cli, NonSquareSppExitsTwo) {
    Write("scene.json", kGoodScene);
    for (const char* spp : {"3", "2", "0", "-4"}) {
        const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr", "--spp", spp});
        EXPECT_EQ(r.exit_code, 2) << "--spp " << spp << "\n" << Describe(r);
    }
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

TEST_F(Cli, UnknownRendererExitsTwo) {
    Write("scene.json", kGoodScene);
    const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr", "--renderer", "mitsuba"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

// External renderers through the CLI: POV-Ray renders into OUT.exr (three float channels,
// the scene's size); a missing executable is exit 3 naming the given path, and leaves
// nothing behind.
TEST_F(Cli, PovrayRendererWritesRgbOrReportsItsAbsence) {
    Write("scene.json", kGoodScene);
    const Outcome ok = Shadeval({"render", "scene.json", "-o", "OUT.exr", "--renderer", "povray"});
    EXPECT_EQ(ok.exit_code, 0) << Describe(ok);
    EXPECT_EQ(Files(), (std::set<std::string>{"OUT.exr", "scene.json"}));
    fs::remove(work_ / "OUT.exr");
    const Outcome missing = Shadeval({"render", "scene.json", "-o", "OUT.exr", "--renderer",
                                      "povray", "--povray", "/nonexistent/povray"});
    EXPECT_EQ(missing.exit_code, 3) << Describe(missing);
    EXPECT_NE(
        missing.err.find("--povray /nonexistent/povray: not found (No such file or directory)"),
        std::string::npos)
        << Describe(missing);
    EXPECT_EQ(missing.err.find("Debian package"), std::string::npos) << Describe(missing);
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

// --- bad input ------------------------------------------------------------------------

TEST_F(Cli, MissingSceneFileExitsTwo) {
    const Outcome r = Shadeval({"render", "absent.json", "-o", "OUT.exr"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_NE(r.err.find("absent.json"), std::string::npos) << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{});
}

TEST_F(Cli, BadSceneExitsTwoWithThePathAndWritesNothing) {
    std::string scene = kGoodScene;
    scene.replace(scene.find("\"radius\": 1"), 11, "\"radius\": -1");
    Write("scene.json", scene);
    const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr", "--png", "OUT.png"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_NE(r.err.find("scene.json"), std::string::npos) << Describe(r);
    EXPECT_NE(r.err.find("objects[0].radius"), std::string::npos) << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});  // no OUT*, no temp files
}

TEST_F(Cli, MalformedSceneExitsTwoWithLineAndColumn) {
    Write("scene.json", "{\n  \"format\": \"shadeval-scene/1\",\n  \"name\": @\n}\n");
    const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_NE(r.err.find("scene.json:3:11:"), std::string::npos) << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

TEST_F(Cli, InfiniteNumberExitsTwoWithThePath) {
    std::string scene = kGoodScene;
    scene.replace(scene.find("\"radius\": 1"), 11, "\"radius\": 1e999");
    Write("scene.json", scene);
    const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_NE(r.err.find("scene.json"), std::string::npos) << Describe(r);
    EXPECT_NE(r.err.find("objects[0].radius"), std::string::npos) << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

// Missing OBJ, an absolute path and a path that leaves the folder are all load errors.
TEST_F(Cli, BadObjPathsExitTwo) {
    Write("sub/tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    Write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const std::string absolute = (work_ / "tri.obj").string();
    for (const std::string& file :
         {std::string("absent.obj"), absolute, std::string("../tri.obj")}) {
        std::string scene = kGoodScene;
        scene.replace(scene.find("{\"type\": \"sphere\""), std::string::npos,
                      "{\"type\": \"mesh\", \"file\": \"" + file + "\", \"material\": \"m\"}]}");
        Write("sub/scene.json", scene);
        const Outcome r = Shadeval({"render", "sub/scene.json", "-o", "sub/OUT.exr"});
        EXPECT_EQ(r.exit_code, 2) << file << "\n" << Describe(r);
        EXPECT_NE(r.err.find("objects[0].file"), std::string::npos) << file << "\n" << Describe(r);
        EXPECT_EQ(Files(),
                  (std::set<std::string>{"sub", "sub/scene.json", "sub/tri.obj", "tri.obj"}))
            << file;
    }
}

// A mesh file that is a folder: the JSON path and "is a folder" (it was already so; kept).
TEST_F(Cli, MeshFileThatIsAFolderSaysSo) {
    fs::create_directories(work_ / "sub" / "dir.obj");
    for (const std::string& file : {std::string("."), std::string("dir.obj")}) {
        std::string scene = kGoodScene;
        scene.replace(scene.find("{\"type\": \"sphere\""), std::string::npos,
                      "{\"type\": \"mesh\", \"file\": \"" + file + "\", \"material\": \"m\"}]}");
        Write("sub/scene.json", scene);
        const Outcome r = Shadeval({"render", "sub/scene.json", "-o", "sub/OUT.exr"});
        EXPECT_EQ(r.exit_code, 2) << file << "\n" << Describe(r);
        EXPECT_NE(r.err.find("objects[0].file: cannot load OBJ file"), std::string::npos)
            << Describe(r);
        EXPECT_NE(r.err.find("is a folder; expected a regular file"), std::string::npos)
            << Describe(r);
        EXPECT_FALSE(fs::exists(work_ / "sub" / "OUT.exr"));
    }
}

// `export -o ''`: a usage error that says the path is empty (before: "cannot create the
// folder: Invalid argument", with an empty name).
TEST_F(Cli, ExportToAnEmptyPathIsAUsageError) {
    Write("scene.json", kGoodScene);
    for (const char* to : {"povray", "blender"}) {
        const Outcome r = Shadeval({"export", "scene.json", "--to", to, "-o", ""});
        EXPECT_EQ(r.exit_code, 2) << Describe(r);
        EXPECT_NE(r.err.find("-o: the output folder is an empty path"), std::string::npos)
            << Describe(r);
        EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
    }
}

// The same file twice: a pass with every difference 0, SSIM 1, and PSNR said as infinite
// (null in JSON, which has no infinity) rather than a bare "inf".
TEST_F(Cli, CompareAFileWithItselfIsAnExactPass) {
    Write("scene.json", kGoodScene);
    ASSERT_EQ(Shadeval({"render", "scene.json", "-o", "a.exr"}).exit_code, 0);
    const Outcome text = Shadeval({"compare", "a.exr", "a.exr"});
    EXPECT_EQ(text.exit_code, 0) << Describe(text);
    EXPECT_NE(text.out.find("PSNR          inf (RMSE 0: identical images; null in --json)"),
              std::string::npos)
        << text.out;
    EXPECT_NE(text.out.find("PASS"), std::string::npos) << text.out;
    const Outcome js = Shadeval({"compare", "a.exr", "./a.exr", "--json"});
    ASSERT_EQ(js.exit_code, 0) << Describe(js);
    const nlohmann::json j = nlohmann::json::parse(js.out);
    EXPECT_EQ(j["rmse"].get<double>(), 0.0);
    EXPECT_EQ(j["max_abs"].get<double>(), 0.0);
    EXPECT_TRUE(j["psnr"].is_null());
    EXPECT_EQ(j["ssim"].get<double>(), 1.0);
    EXPECT_EQ(j["flip"].get<double>(), 0.0);
    EXPECT_TRUE(j["pass"].get<bool>());
    EXPECT_GT(j["pixels"].get<uint64_t>(), 0u);
}

TEST_F(Cli, UnwritableOutputFolderExitsTwo) {
    Write("scene.json", kGoodScene);
    const Outcome r = Shadeval({"render", "scene.json", "-o", "nodir/OUT.exr"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

// Issue 14: an output that cannot be written names the path, the operation and why (not
// "internal error: filesystem error" or OpenImageIO's bare "Could not open").
TEST_F(Cli, UnwritableOutputsNameThePathAndWhy) {
    Write("scene.json", kGoodScene);
    Outcome r = Shadeval({"render", "scene.json", "-o", "/proc/v/x.exr"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_NE(r.err.find("/proc/v/x.exr: cannot write the image: the folder /proc/v does not "
                         "exist"),
              std::string::npos)
        << r.err;
    r = Shadeval({"validate", "scene.json", "--renderers", "reference", "--out", "/proc/v"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_NE(r.err.find("--out /proc/v: cannot create the folder: "), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
    ASSERT_EQ(Shadeval({"render", "scene.json", "-o", "a.exr"}).exit_code, 0);
    r = Shadeval({"compare", "a.exr", "a.exr", "--heatmap", "/proc/h.png"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_NE(r.err.find("/proc/h.png: cannot write the preview: cannot create a file in the "
                         "folder /proc: "),
              std::string::npos)
        << r.err;
}

// --- good renders ---------------------------------------------------------------------

TEST_F(Cli, GoodSceneWritesRgbAndAux) {
    Write("scene.json", kGoodScene);
    const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr"});
    ASSERT_EQ(r.exit_code, 0) << Describe(r);
    EXPECT_EQ(Files(), (std::set<std::string>{"OUT.aux.exr", "OUT.exr", "scene.json"}));
    ExpectRgbExr(work_ / "OUT.exr", 16, 12);
    ExpectAuxExr(work_ / "OUT.aux.exr", 16, 12, false);

    const auto rgb = ReadPixels<float>(work_ / "OUT.exr", OIIO::TypeDesc::FLOAT);
    ASSERT_EQ(rgb.size(), 16u * 12u * 3u);
    // Corner: background, exactly.
    EXPECT_EQ(rgb[0], 0.25f);
    EXPECT_EQ(rgb[1], 0.5f);
    EXPECT_EQ(rgb[2], 0.75f);
    // Near the centre: the sphere, lit head-on (kd = 1, C = 1, N.L close to 1).
    const size_t centre = (6u * 16u + 8u) * 3u;
    for (size_t c = 0; c < 3; ++c) {
        EXPECT_GT(rgb[centre + c], 0.95f);
        EXPECT_LE(rgb[centre + c], 1.0f);
    }

    const fs::path aux = work_ / "OUT.aux.exr";
    const auto id = AuxChannel(aux, "id"), face = AuxChannel(aux, "face"),
               shadow = AuxChannel(aux, "shadow0");
    ASSERT_EQ(id.size(), 16u * 12u);
    ASSERT_EQ(face.size(), 16u * 12u);
    ASSERT_EQ(shadow.size(), 16u * 12u);
    EXPECT_EQ(id[0], kNoObject);  // the corner sees nothing
    const size_t pc = 6u * 16u + 8u;
    EXPECT_EQ(id[pc], 0u);           // objects[0]
    EXPECT_EQ(face[pc], kNoObject);  // not a flat mesh
    EXPECT_EQ(shadow[pc], 0u);       // lit
}

TEST_F(Cli, SupersampledSceneAddsMixedChannel) {
    std::string scene = kGoodScene;
    scene.replace(scene.find("\"samples_per_pixel\": 1"), 22, "\"samples_per_pixel\": 4");
    Write("scene.json", scene);
    const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr"});
    ASSERT_EQ(r.exit_code, 0) << Describe(r);
    ExpectRgbExr(work_ / "OUT.exr", 16, 12);
    ExpectAuxExr(work_ / "OUT.aux.exr", 16, 12, true);
    // The sphere's silhouette has pixels whose samples disagree; the corner has none.
    const auto mixed = AuxChannel(work_ / "OUT.aux.exr", "mixed");
    ASSERT_EQ(mixed.size(), 16u * 12u);
    EXPECT_EQ(mixed[0], 0u);
    EXPECT_EQ(mixed[6u * 16u + 8u], 0u);
    EXPECT_NE(std::count(mixed.begin(), mixed.end(), 1u), 0);
}

TEST_F(Cli, SppOptionOverridesTheScene) {
    Write("scene.json", kGoodScene);
    const Outcome r =
        Shadeval({"render", "scene.json", "-o", "OUT.exr", "--spp", "9", "--precision", "float"});
    ASSERT_EQ(r.exit_code, 0) << Describe(r);
    ExpectRgbExr(work_ / "OUT.exr", 16, 12);
    ExpectAuxExr(work_ / "OUT.aux.exr", 16, 12, true);
    EXPECT_EQ(Files(), (std::set<std::string>{"OUT.aux.exr", "OUT.exr", "scene.json"}));
}

TEST_F(Cli, PngPreviewWhenAsked) {
    Write("scene.json", kGoodScene);
    const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr", "--png", "preview.png"});
    ASSERT_EQ(r.exit_code, 0) << Describe(r);
    EXPECT_EQ(Files(),
              (std::set<std::string>{"OUT.aux.exr", "OUT.exr", "preview.png", "scene.json"}));
    const ImageInfo png = Inspect(work_ / "preview.png");
    ASSERT_TRUE(png.ok) << OIIO::geterror();
    EXPECT_EQ(png.width, 16);
    EXPECT_EQ(png.height, 12);
    EXPECT_EQ(png.format, OIIO::TypeDesc::UINT8);
    EXPECT_GE(png.channels.size(), 3u);
}

TEST_F(Cli, OutputInASubfolder) {
    Write("scene.json", kGoodScene);
    fs::create_directories(work_ / "out");
    const Outcome r = Shadeval({"render", "scene.json", "-o", "out/OUT.exr"});
    ASSERT_EQ(r.exit_code, 0) << Describe(r);
    EXPECT_EQ(Files(),
              (std::set<std::string>{"out", "out/OUT.aux.exr", "out/OUT.exr", "scene.json"}));
}

TEST_F(Cli, ExplainPrintsThePlanAndWritesNothing) {
    Write("scene.json", kGoodScene);
    const Outcome r = Shadeval({"render", "scene.json", "--explain"});
    EXPECT_EQ(r.exit_code, 0) << Describe(r);
    EXPECT_NE(r.out.find("shadow rays"), std::string::npos) << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

TEST_F(Cli, ExplainWithOutputAlsoRenders) {
    Write("scene.json", kGoodScene);
    const Outcome r = Shadeval({"render", "scene.json", "--explain", "-o", "OUT.exr"});
    EXPECT_EQ(r.exit_code, 0) << Describe(r);
    EXPECT_NE(r.out.find("shadow rays"), std::string::npos) << Describe(r);
    EXPECT_EQ(Files(), (std::set<std::string>{"OUT.aux.exr", "OUT.exr", "scene.json"}));
}

// --- strict inputs ----------------------------------------------------------------------

// 10^5 nested arrays used to overflow the stack while the error message quoted the value.
TEST_F(Cli, DeeplyNestedJsonExitsTwoNamingThePath) {
    std::string scene = kGoodScene;
    scene.replace(scene.find("\"cli-good\""), 10,
                  std::string(100000, '[') + "1" + std::string(100000, ']'));
    Write("scene.json", scene);
    const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_NE(r.err.find("scene.json: name[0][0][0]...: arrays and objects nested more than 256"),
              std::string::npos)
        << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

TEST_F(Cli, RadianceOverflowingFloatExitsTwoNamingTheLightAndObject) {
    std::string scene = kGoodScene;
    scene.replace(scene.find("\"direction\": [0, 0, -1]"), 23,
                  "\"direction\": [0, 0, -1], \"intensity\": 1e308");
    Write("scene.json", scene);
    const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr", "--png", "OUT.png"});
    EXPECT_EQ(r.exit_code, 2) << Describe(r);
    EXPECT_NE(r.err.find("scene.json: lights[0]: on objects[0] (material \"m\")"),
              std::string::npos)
        << Describe(r);
    EXPECT_EQ(Files(), std::set<std::string>{"scene.json"});
}

TEST_F(Cli, EmptyAndBrokenObjFilesExitTwoNamingTheLine) {
    std::string scene = kGoodScene;
    const std::string sphere =
        R"({"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"})";
    scene.replace(scene.find(sphere), sphere.size(),
                  R"({"type": "mesh", "file": "m.obj", "material": "m"})");
    Write("scene.json", scene);
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"", "no faces"},
        {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "line 4: a face with 2 corners"},
        {"v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n", "line 3: nan is not finite"},
        {"v 0 0 0\nv 1e999 0 0\nv 0 1 0\nf 1 2 3\n", "line 2: 1e999 is too large"},
        {std::string("\xFF\xFEv\0 \0"
                     "0\0\n\0",
                     10),
         "UTF-16"},
    };
    for (const auto& [obj, word] : cases) {
        Write("m.obj", obj);
        const Outcome r = Shadeval({"render", "scene.json", "-o", "OUT.exr"});
        EXPECT_EQ(r.exit_code, 2) << Describe(r);
        EXPECT_NE(r.err.find("scene.json: objects[0].file: cannot load OBJ file"),
                  std::string::npos)
            << Describe(r);
        EXPECT_NE(r.err.find(word), std::string::npos) << Describe(r);
        EXPECT_EQ(Files(), (std::set<std::string>{"scene.json", "m.obj"}));
    }
}

// --- options that do not apply, and readable ranges ---------------------------------------

struct UsageCase {
    std::vector<std::string> args;
    std::string message;
};

// Each is exit 2 with the message, before anything is rendered or written.
TEST_F(Cli, OptionsThatDoNotApplyAreUsageErrors) {
    Write("scene.json", kGoodScene);
    const std::vector<UsageCase> cases = {
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "povray", "--adaptive"},
         "--adaptive applies to the reference renderer only"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "blender", "--adaptive"},
         "--adaptive applies to the reference renderer only"},
        {{"render", "scene.json", "-o", "OUT.exr", "--keep", "kept"},
         "--keep does not apply to the reference"},
        {{"render", "scene.json", "-o", "OUT.exr", "--povray", "povray"},
         "--povray does not apply to the reference"},
        {{"render", "scene.json", "-o", "OUT.exr", "--timeout", "5"},
         "--timeout does not apply to the reference"},
        {{"render", "scene.json", "-o", "OUT.exr", "--samples", "16"},
         "--samples does not apply to the reference"},
        {{"render", "scene.json", "-o", "OUT.exr", "--pov-aa", "0.3:2"},
         "--pov-aa does not apply to the reference"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "povray", "--precision", "float"},
         "--precision applies to the reference renderer only"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "blender", "--precision", "float"},
         "--precision applies to the reference renderer only"},
        {{"render", "scene.json", "-o", "OUT.exr", "--adaptive-threshold", "0.01"},
         "--adaptive-threshold applies only with --adaptive"},
        {{"render", "scene.json", "--explain", "--png", "OUT.png"}, "--png needs -o OUT.exr"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "povray", "--pov-aa", "0.3:0"},
         "--pov-aa takes THRESHOLD:DEPTH"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "povray", "--pov-aa", "0.3:2.5"},
         "--pov-aa takes THRESHOLD:DEPTH"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "povray", "--pov-aa", "0.3,2"},
         "(write 0.3:2, not 0.3,2)"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "povray", "--pov-aa", "5:2"},
         "--pov-aa takes THRESHOLD:DEPTH"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "blender", "--pov-aa", "0.3:2"},
         "--pov-aa applies to --renderer povray only"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "blender", "--samples", "16"},
         "--samples applies to --renderer blender-physical only"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "povray", "--blender", "blender"},
         "--blender does not apply to --renderer povray"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "povray", "--explain"},
         "--explain prints the reference renderer's plan"},
        {{"render", "scene.json", "-o", "OUT.exr", "--spp", "0"},
         "--spp must be a square k*k >= 1, got 0"},
        {{"render", "scene.json", "-o", "OUT.exr", "--spp", "8"},
         "--spp must be a square k*k >= 1, got 8"},
        {{"render", "scene.json", "-o", "OUT.exr", "--threads", "-1"},
         "--threads must be >= 0 (0: all cores), got -1"},
        {{"render", "scene.json", "-o", "OUT.exr", "--renderer", "povray", "--timeout", "0"},
         "expected a finite number in [0.001, 1e+06], got 0"},
        {{"compare", "a.exr", "b.exr", "--fail", "-1"},
         "--fail must be a finite number >= 0, got -1"},
        {{"compare", "a.exr", "b.exr", "--failpercent", "101"},
         "--failpercent must be a finite percentage in 0..100, got 101"},
        {{"bench", "scene.json", "--out", "out", "--threads", "-1"}, "--threads must be >= 0"},
        {{"bench", "scene.json", "--out", "out", "--timeout", "0"},
         "expected a finite number in [0.001, 1e+06]"},
        {{"bench", "scene.json", "--out", "out", "--runs", "0"},
         "--runs must be in 1..1000, got 0"},
        {{"bench", "scene.json", "--out", "out", "--renderers", "reference", "--povray", "povray"},
         "--povray does not apply: povray is not in --renderers"},
        {{"bench", "scene.json", "--out", "out", "--renderers", "reference", "--pov-aa", "0.3:2"},
         "--pov-aa does not apply"},
        {{"bench", "scene.json", "--out", "out", "--renderers", "reference,povray", "--samples",
          "16"},
         "--samples does not apply"},
        {{"bench", "scene.json", "--out", "out", "--renderers", "povray", "--pov-aa", "0.3,2"},
         "--pov-aa takes THRESHOLD:DEPTH"},
        {{"stress", "--out", "out", "--renderers", "reference", "--povray", "povray"},
         "--povray does not apply: povray is not in --renderers"},
        {{"stress", "--out", "out", "--renderers", "reference", "--timeout", "5"},
         "--timeout does not apply"},
        {{"stress", "--out", "out", "--threads", "-2"},
         "--threads must be >= 0 (0: all cores), got -2"},
    };
    for (const auto& c : cases) {
        const std::string args = test::join_args(c.args);
        const Outcome r = Shadeval(c.args);
        EXPECT_EQ(r.exit_code, 2) << args << "\n" << Describe(r);
        EXPECT_NE(r.err.find(c.message), std::string::npos) << args << "\n" << Describe(r);
        EXPECT_EQ(r.err.find("not in range"), std::string::npos) << Describe(r);
        EXPECT_EQ(Files(), std::set<std::string>{"scene.json"}) << args;
    }
}

// The forms that do apply still work: --pov-aa T:D with POV-Ray, --adaptive-threshold with
// --adaptive, --explain with -o and --png.
TEST_F(Cli, OptionsThatApplyAreAccepted) {
    Write("scene.json", kGoodScene);
    Outcome r = Shadeval(
        {"render", "scene.json", "-o", "A.exr", "--adaptive", "--adaptive-threshold", "0.01"});
    EXPECT_EQ(r.exit_code, 0) << Describe(r);
    r = Shadeval({"render", "scene.json", "-o", "B.exr", "--explain", "--png", "B.png"});
    EXPECT_EQ(r.exit_code, 0) << Describe(r);
    r = Shadeval({"render", "scene.json", "-o", "C.exr", "--renderer", "povray", "--pov-aa",
                  "0.3:2", "--timeout", "60"});
    EXPECT_EQ(r.exit_code, 0) << Describe(r);
    EXPECT_EQ(Files(), (std::set<std::string>{"scene.json", "A.exr", "A.aux.exr", "B.exr",
                                              "B.aux.exr", "B.png", "C.exr"}));
}

}  // namespace
