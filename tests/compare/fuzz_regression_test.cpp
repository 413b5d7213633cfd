// Every input the fuzz targets (tests/fuzz/) found a problem with in shadeval's own code,
// replayed through the same API in the normal test run: each must give a clean error,
// not a crash and not a silent success. Inputs live in tests/fuzz/regressions/<target>/.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "compare/masks.h"
#include "core/image_io.h"
#include "scene/loader.h"
#include "scene/obj.h"

#include "tests/test_util.h"

namespace fs = std::filesystem;
using namespace shadeval;

namespace {

const fs::path kFuzzDir = fs::path(SHADEVAL_SOURCE_DIR) / "tests" / "fuzz";

std::vector<fs::path> Inputs(const std::string& target) {
    std::vector<fs::path> files;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(kFuzzDir / "regressions" / target, ec))
        if (e.is_regular_file()) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    return files;
}

}  // namespace

// fuzz_obj: tinyobj resolves a relative vn index that reaches before the first vn ("f 1//-5"
// with one vn) to a negative value other than -1; read_obj passed it on as if the corner
// had no normal. It must name the bad index instead. (The fuzzer's own input also has a
// byte that is not UTF-8 on line 5, which the text check now reports first.)
std::string ExpectedObjError(const fs::path& f) {
    return f.filename().string().starts_with("crash-") ? "line 5: byte 0x92 is not UTF-8"
                                                       : "normal index out of range";
}

TEST(FuzzRegressionObj, RelativeNormalIndexBeforeTheStartIsAnError) {
    const auto files = Inputs("obj");
    ASSERT_EQ(files.size(), 2u);
    for (const auto& f : files) {
        const ObjResult r = read_obj(f);
        EXPECT_FALSE(r.mesh.has_value()) << f;
        EXPECT_NE(r.error.find(ExpectedObjError(f)), std::string::npos) << f << ": " << r.error;
    }
}

// The same files through the scene loader: the error names the scene, the object and the OBJ.
TEST(FuzzRegressionObj, LoaderReportsTheObjError) {
    for (const auto& f : Inputs("obj")) {
        const std::string text = R"({"format": "shadeval-scene/1", "name": "r",
            "camera": {"type": "perspective", "position": [0, 0, 5], "look_at": [0, 0, 0],
                       "fov_y": 40},
            "objects": [{"type": "mesh", "file": ")" +
                                 f.filename().string() + R"(", "smooth": true}]})";
        const LoadResult r = load_scene_text(text, f.parent_path() / "scene.json");
        EXPECT_FALSE(r) << f;
        EXPECT_NE(r.error.find("objects[0].file"), std::string::npos) << r.error;
        EXPECT_NE(r.error.find(ExpectedObjError(f)), std::string::npos) << r.error;
    }
}

// fuzz_image: a few hundred bytes of PNG whose header declares 60000 x 60000 (or 20000 x 3)
// made read_rgb allocate the whole float image (43 GB) up front: std::bad_alloc, i.e. a
// crash of `shadeval compare`. Both readers now refuse sides over kMaxImageSide.
TEST(FuzzRegressionImage, OversizedHeadersAreRefusedBeforeAllocating) {
    std::vector<fs::path> files;
    for (const auto& f : Inputs("image"))
        if (f.filename().string().find("-header.") != std::string::npos) files.push_back(f);
    ASSERT_EQ(files.size(), 2u);
    for (const auto& f : files) {
        RgbImage img;
        const std::string err = read_rgb(f, img);
        EXPECT_NE(err.find(f.string()), std::string::npos) << err;
        EXPECT_NE(err.find("expected 1 to 16384 pixels a side"), std::string::npos) << err;
        EXPECT_TRUE(img.rgb.empty());
        EdgeMasks m;
        const std::string merr = read_edge_masks(f, m);
        EXPECT_NE(merr.find("expected 1 to 16384 pixels a side"), std::string::npos) << merr;
    }
}

// A 256-byte DDS volume texture (4 x 4 x 2, RGBA8; OpenImageIO tries its DDS reader on any
// name): read_rgb sized its buffer for one 4 x 4 slice and OpenImageIO's read_image wrote
// both, a heap overflow (under AddressSanitizer, fuzz_image died in the allocator). Found
// by reading the code, not by the fuzzer. Both readers now refuse depths other than 1.
TEST(FuzzRegressionImage, VolumeImagesAreRefused) {
    const fs::path f = kFuzzDir / "regressions" / "image" / "dds-4x4x2-volume.dds";
    ASSERT_TRUE(fs::is_regular_file(f));
    RgbImage img;
    const std::string err = read_rgb(f, img);
    EXPECT_EQ(err, f.string() + ": cannot read the pixels: expected a 2D image, got a depth of 2");
    EdgeMasks m;
    const std::string merr = read_edge_masks(f, m);
    EXPECT_EQ(merr, f.string() + ": cannot read the pixels: expected a 2D image, got a depth of 2");
    EXPECT_TRUE(m.interior.empty());
}

// The same through the CLI: an input error (exit 2), not an abort.
TEST(FuzzRegressionImage, CompareExitsWithAnInputError) {
    for (const auto& f : Inputs("image")) {
        const test::RunResult r = test::run_shadeval({"compare", f.string(), f.string()});
        ASSERT_EQ(r.signal, 0) << f << "\n" << r.err;
        EXPECT_EQ(r.exit_code, 2) << f << "\n" << r.err;
    }
}
