// Pointwise metrics and SSIM against hand-computed values and against OpenImageIO's idiff;
// the spec's edge masks.
#include <cmath>
#include <filesystem>
#include <random>
#include <regex>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "compare/masks.h"
#include "compare/metrics.h"
#include "core/image_io.h"
#include "reference/render.h"
#include "scene/loader.h"

#include "tests/test_util.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;

RgbImage constant_image(int w, int h, float v) {
    return {w, h, std::vector<float>(size_t(w * h * 3), v)};
}

TEST(Pointwise, HandComputedOffsets) {
    // 2 x 1 pixels; B differs by 0.1 in one channel of pixel 1 and 0.3 in one of pixel 0.
    RgbImage a = constant_image(2, 1, 0.5f), b = a;
    b.rgb[1] += 0.3f;  // pixel 0, G
    b.rgb[5] -= 0.1f;  // pixel 1, B
    const PointwiseStats s = pointwise(a, b, nullptr, 0.2);
    const double d0 = double(b.rgb[1]) - 0.5, d1 = 0.5 - double(b.rgb[5]);
    EXPECT_NEAR(s.mean_abs, (d0 + d1) / 6.0, 1e-12);
    EXPECT_NEAR(s.rmse, std::sqrt((d0 * d0 + d1 * d1) / 6.0), 1e-12);
    // maxval = max(1, largest |value|) = 1.
    EXPECT_NEAR(*s.psnr, 20.0 * std::log10(1.0 / s.rmse), 1e-9);
    EXPECT_NEAR(s.max_abs, d0, 1e-12);
    EXPECT_EQ(s.max_at, (std::array<int, 3>{0, 0, 1}));
    EXPECT_DOUBLE_EQ(s.fail_fraction, 0.5);  // only pixel 0 exceeds 0.2
    EXPECT_EQ(s.pixels, 2u);
}

TEST(Pointwise, IdenticalImagesAndExactPsnrForAKnownOffset) {
    const RgbImage a = constant_image(8, 8, 0.25f);
    const PointwiseStats same = pointwise(a, a);
    EXPECT_EQ(same.max_abs, 0.0);
    EXPECT_EQ(same.rmse, 0.0);
    EXPECT_FALSE(same.psnr.has_value());  // PSNR is null when rmse = 0
    EXPECT_EQ(same.fail_fraction, 0.0);
    EXPECT_DOUBLE_EQ(ssim(a, a), 1.0);
    // An offset of 2^-4 everywhere: rmse = 2^-4, PSNR = 20 log10(1 / 2^-4) = 24.08 dB.
    const RgbImage b = constant_image(8, 8, 0.25f + 0.0625f);
    EXPECT_NEAR(*pointwise(a, b).psnr, 20.0 * std::log10(16.0), 1e-12);
    // With values above 1, maxval is the largest |value|.
    const RgbImage c = constant_image(8, 8, 4.0f), d = constant_image(8, 8, 4.0625f);
    EXPECT_NEAR(*pointwise(c, d).psnr, 20.0 * std::log10(4.0625 / 0.0625), 1e-12);
}

TEST(Pointwise, MaskSelectsPixels) {
    RgbImage a = constant_image(4, 1, 0.0f), b = a;
    b.rgb[0] = 1.0f;  // pixel 0 differs
    Mask m = {0, 1, 1, 1};
    EXPECT_EQ(pointwise(a, b, &m).max_abs, 0.0);
    m[0] = 1;
    EXPECT_EQ(pointwise(a, b, &m).max_abs, 1.0);
    EXPECT_THROW(pointwise(a, constant_image(3, 1, 0.0f)), std::invalid_argument);
}

TEST(Ssim, RangeAndOrdering) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    RgbImage a = constant_image(32, 24, 0.0f);
    for (auto& v : a.rgb) v = u(rng);
    RgbImage small = a, large = a;
    for (size_t i = 0; i < a.rgb.size(); ++i) {
        small.rgb[i] = std::clamp(a.rgb[i] + 0.02f * (u(rng) - 0.5f), 0.0f, 1.0f);
        large.rgb[i] = std::clamp(a.rgb[i] + 0.5f * (u(rng) - 0.5f), 0.0f, 1.0f);
    }
    const double s1 = ssim(a, small), s2 = ssim(a, large);
    EXPECT_LT(s1, 1.0);
    EXPECT_GT(s1, s2);
    EXPECT_GT(s2, -1.0);
    // A constant image against itself plus a constant offset: the structure term is 1 and
    // SSIM = (2 mu_x mu_y + C1) / (mu_x^2 + mu_y^2 + C1).
    const RgbImage c = constant_image(16, 16, 0.4f), d = constant_image(16, 16, 0.5f);
    const double c1 = 0.0001, mx = double(0.4f), my = double(0.5f);
    EXPECT_NEAR(ssim(c, d), (2 * mx * my + c1) / (mx * mx + my * my + c1), 1e-9);
}

// idiff prints "Mean error = ...", "RMS error = ...", "Peak SNR = ...", "Max error  = ...".
double idiff_value(const std::string& out, const std::string& label) {
    const std::regex re(label + R"(\s*=\s*([-+0-9.eE]+))");
    std::smatch m;
    if (!std::regex_search(out, m, re)) return NAN;
    return std::stod(m[1]);
}

TEST(Pointwise, AgreesWithIdiff) {
    char tmpl[] = "/tmp/shadeval-idiff-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const fs::path dir(tmpl);
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(0.0f, 2.0f), n(-0.01f, 0.01f);
    RgbImage a = constant_image(40, 30, 0.0f), b;
    for (auto& v : a.rgb) v = u(rng);
    b = a;
    for (auto& v : b.rgb) v += n(rng);
    ASSERT_EQ(write_rgb_exr(dir / "a.exr", a), "");
    ASSERT_EQ(write_rgb_exr(dir / "b.exr", b), "");
    std::string out;  // stdout and stderr
    ASSERT_NE(test::run_shell("idiff -v -fail 1 -warn 1 " + (dir / "a.exr").string() + " " +
                                  (dir / "b.exr").string(),
                              out),
              -1)
        << out;
    const PointwiseStats s = pointwise(a, b);
    EXPECT_NEAR(s.mean_abs, idiff_value(out, "Mean error"), 1e-3 * s.mean_abs) << out;
    EXPECT_NEAR(s.rmse, idiff_value(out, "RMS error"), 1e-3 * s.rmse) << out;
    EXPECT_NEAR(*s.psnr, idiff_value(out, "Peak SNR"), 1e-3 * *s.psnr) << out;
    EXPECT_NEAR(s.max_abs, idiff_value(out, "Max error"), 1e-3 * s.max_abs) << out;
    fs::remove_all(dir);
}

TEST(EdgeMasks, SpecRuleOnARenderedScene) {
    // A sphere on a plane under one light: borders, the silhouette and the shadow boundary
    // are edges; the middle of the sphere and of the lit plane are interior.
    const LoadResult r = load_scene_text(R"({"format": "shadeval-scene/1", "name": "m",
      "image": {"width": 40, "height": 30},
      "camera": {"type": "perspective", "position": [0, 1, 5], "look_at": [0, 0, 0], "fov_y": 40},
      "lights": [{"type": "directional", "direction": [-1, -1, 0]}],
      "materials": {"m": {"kd": 0.8}},
      "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"},
                  {"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"}]})",
                                         "m.json");
    ASSERT_TRUE(r) << r.error;
    const RenderResult img = render(*r.scene);
    const EdgeMasks m = edge_masks(img.aux);
    const int w = img.width, h = img.height;
    for (int x = 0; x < w; ++x) EXPECT_TRUE(m.edge[size_t(x)] && m.edge[size_t((h - 1) * w + x)]);
    size_t interior = 0;
    for (int y = 1; y + 1 < h; ++y)
        for (int x = 1; x + 1 < w; ++x) {
            const size_t p = size_t(y * w + x);
            EXPECT_NE(m.edge[p], m.interior[p]);
            bool uniform = true;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const size_t q = size_t((y + dy) * w + x + dx);
                    uniform = uniform && img.aux.id[q] == img.aux.id[p] &&
                              img.aux.shadow[q] == img.aux.shadow[p];
                }
            EXPECT_EQ(bool(m.interior[p]), uniform) << x << " " << y;
            interior += m.interior[p];
        }
    EXPECT_GT(interior, size_t(w * h / 2));
    // The same masks from the aux file.
    char tmpl[] = "/tmp/shadeval-mask-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const fs::path exr = fs::path(tmpl) / "m.exr";
    ASSERT_EQ(write_render(img, img.aux, {exr, true, {}}), "");
    EdgeMasks from_file;
    ASSERT_EQ(read_edge_masks(aux_path_for(exr), from_file), "");
    EXPECT_EQ(from_file.interior, m.interior);
    fs::remove_all(tmpl);
}

}  // namespace
}  // namespace shadeval
