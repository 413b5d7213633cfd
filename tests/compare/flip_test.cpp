// FLIP against NVIDIA's own tool, and its invariants.
//
// The image pairs are generated here, deterministically, so the test needs no files. To
// reproduce the recorded numbers, write the pairs out and run NVIDIA's CPU tool (NVlabs/flip
// at 1eb247c, src/cpp/tool/FLIP-tool.cpp built with
// `g++ -O2 -std=c++17 -fopenmp -I src/cpp src/cpp/tool/FLIP-tool.cpp -o flip`):
//   SHADEVAL_FLIP_DUMP_DIR=/tmp/flipdata shadeval_compare_tests --gtest_filter=FlipTool.WriteInputs
//   flip -r /tmp/flipdata/NAME_ref.png -t /tmp/flipdata/NAME_test.png -v 2 -nerm   (LDR)
//   flip -r /tmp/flipdata/NAME_ref.exr -t /tmp/flipdata/NAME_test.exr -v 2 -nerm   (HDR)
// The tool reads the 8-bit PNGs as sRGB and decodes them to linear (code / 255, sRGB EOTF in
// float); decode_srgb below does the same, so flip_ldr sees the tool's input exactly. The EXRs
// are float32, so flip_hdr sees the tool's input exactly too.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "compare/flip.h"

#include "tests/test_util.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;

constexpr int kW = 320, kH = 240;

// ---------------------------------------------------------------------------------------------
// Test images.

struct Srgb8Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> code;  // interleaved RGB sRGB codes
};

// NVIDIA's tool on a PNG: code / 255, then the sRGB EOTF, in float.
RgbImage decode_srgb(const Srgb8Image& im) {
    RgbImage out{im.width, im.height, std::vector<float>(im.code.size())};
    for (std::size_t i = 0; i < im.code.size(); ++i) {
        const float s = static_cast<float>(im.code[i]) / 255.0f;
        out.rgb[i] = s <= 0.04045f ? s / 12.92f : std::pow((s + 0.055f) / 1.055f, 2.4f);
    }
    return out;
}

std::uint8_t encode_srgb(double linear) {
    const double v = std::clamp(linear, 0.0, 1.0);
    const double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
    return static_cast<std::uint8_t>(std::lround(s * 255.0));
}

std::uint32_t hash2(int x, int y) {
    std::uint32_t h =
        static_cast<std::uint32_t>(x) * 73856093u ^ static_cast<std::uint32_t>(y) * 19349663u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    return h ^ (h >> 15);
}

// LDR "gradients": colour ramps, a red disc and a 4-pixel checkerboard, all integer codes. The
// test copy moves the disc 2 px right, the checkerboard 1 px, and adds ±2 codes of noise to G.
Srgb8Image ldr_gradients(bool variant) {
    Srgb8Image im{kW, kH, std::vector<std::uint8_t>(std::size_t(kW) * kH * 3)};
    const int disc_x = variant ? 102 : 100, check_shift = variant ? 1 : 0;
    for (int y = 0; y < kH; ++y) {
        for (int x = 0; x < kW; ++x) {
            int r = x * 255 / (kW - 1), g = y * 255 / (kH - 1), b = (x + y) * 255 / (kW + kH - 2);
            if ((x - disc_x) * (x - disc_x) + (y - 150) * (y - 150) <= 40 * 40) {
                r = 230, g = 60, b = 40;
            }
            if (x >= 200 && x < 280 && y >= 40 && y < 120) {
                r = g = b = (((x + check_shift) / 4 + y / 4) % 2) ? 220 : 30;
            }
            if (variant) g = std::clamp(g + int(hash2(x, y) % 5) - 2, 0, 255);
            std::uint8_t* p = &im.code[3 * (std::size_t(y) * kW + x)];
            p[0] = std::uint8_t(r), p[1] = std::uint8_t(g), p[2] = std::uint8_t(b);
        }
    }
    return im;
}

// A Phong-shaded sphere (orthographic view along -z, one directional light) over a dim
// gradient background: linear RGB, values up to about `light` * (kd + ks).
RgbImage phong_sphere(double ks, double shininess, double light) {
    RgbImage im{kW, kH, std::vector<float>(std::size_t(kW) * kH * 3)};
    const double cx = 160.0, cy = 120.0, radius = 90.0, kd = 0.55;
    const double albedo[3] = {0.8, 0.45, 0.2};
    const double len = std::sqrt(0.4 * 0.4 + 0.5 * 0.5 + 0.77 * 0.77);
    const double l[3] = {-0.4 / len, 0.5 / len, 0.77 / len};
    for (int y = 0; y < kH; ++y) {
        for (int x = 0; x < kW; ++x) {
            float* p = &im.rgb[3 * (std::size_t(y) * kW + x)];
            const double u = (x + 0.5 - cx) / radius, v = -(y + 0.5 - cy) / radius;
            const double r2 = u * u + v * v;
            if (r2 >= 1.0) {
                const double t = double(y) / kH;
                p[0] = float(0.02 + 0.03 * t), p[1] = float(0.03 + 0.04 * t),
                p[2] = float(0.06 + 0.1 * t);
                continue;
            }
            const double n[3] = {u, v, std::sqrt(1.0 - r2)};
            const double n_dot_l = n[0] * l[0] + n[1] * l[1] + n[2] * l[2];
            // Mirror direction's z component is R . V for V = (0, 0, 1).
            const double r_dot_v = 2.0 * n_dot_l * n[2] - l[2];
            const double spec =
                n_dot_l > 0.0 && r_dot_v > 0.0 ? ks * std::pow(r_dot_v, shininess) : 0.0;
            for (int c = 0; c < 3; ++c) {
                p[c] = float(light * (kd * albedo[c] * std::max(0.0, n_dot_l) + spec) + 0.01);
            }
        }
    }
    return im;
}

Srgb8Image to_srgb8(const RgbImage& linear) {
    Srgb8Image im{linear.width, linear.height, std::vector<std::uint8_t>(linear.rgb.size())};
    for (std::size_t i = 0; i < linear.rgb.size(); ++i) im.code[i] = encode_srgb(linear.rgb[i]);
    return im;
}

// HDR "gradients": R ramps from 1/16 to 16 in exponent, G and B linear ramps, a bright disc
// (8) and a 4-pixel checkerboard (0.1 / 4). The test copy moves the disc 2 px, scales the
// checkerboard region by 1.1 and adds ±1 % noise.
RgbImage hdr_gradients(bool variant) {
    RgbImage im{kW, kH, std::vector<float>(std::size_t(kW) * kH * 3)};
    const int disc_x = variant ? 102 : 100;
    for (int y = 0; y < kH; ++y) {
        for (int x = 0; x < kW; ++x) {
            double c[3] = {std::exp2(8.0 * x / (kW - 1) - 4.0), 0.5 * y / (kH - 1),
                           0.05 + 0.3 * (x + y) / (kW + kH - 2)};
            if ((x - disc_x) * (x - disc_x) + (y - 150) * (y - 150) <= 40 * 40) {
                c[0] = 8.0, c[1] = 6.0, c[2] = 2.0;
            }
            if (x >= 200 && x < 280 && y >= 40 && y < 120) {
                c[0] = c[1] = c[2] = ((x / 4 + y / 4) % 2) ? 4.0 : 0.1;
                if (variant) c[0] *= 1.1, c[1] *= 1.1, c[2] *= 1.1;
            }
            const double noise =
                variant ? 1.0 + 0.01 * (double(hash2(x, y) % 201) - 100.0) / 100.0 : 1.0;
            float* p = &im.rgb[3 * (std::size_t(y) * kW + x)];
            for (int k = 0; k < 3; ++k) p[k] = float(c[k] * noise);
        }
    }
    return im;
}

RgbImage constant(int w, int h, float v) {
    return {w, h, std::vector<float>(std::size_t(w) * h * 3, v)};
}

// The pairs, by name: LDR ones as sRGB codes, HDR ones as linear floats.
struct LdrPair {
    const char* name;
    Srgb8Image ref, test;
};
struct HdrPair {
    const char* name;
    RgbImage ref, test;
};
std::vector<LdrPair> ldr_pairs() {
    return {{"ldr_gradients", ldr_gradients(false), ldr_gradients(true)},
            {"ldr_phong_ks", to_srgb8(phong_sphere(0.40, 40.0, 1.0)),
             to_srgb8(phong_sphere(0.42, 40.0, 1.0))},
            {"ldr_phong_n", to_srgb8(phong_sphere(0.40, 40.0, 1.0)),
             to_srgb8(phong_sphere(0.40, 30.0, 1.0))}};
}
std::vector<HdrPair> hdr_pairs() {
    return {{"hdr_gradients", hdr_gradients(false), hdr_gradients(true)},
            {"hdr_phong_ks", phong_sphere(0.50, 40.0, 6.0), phong_sphere(0.52, 40.0, 6.0)},
            {"hdr_phong_n", phong_sphere(0.50, 40.0, 6.0), phong_sphere(0.50, 30.0, 6.0)}};
}

// Writes the pairs for NVIDIA's tool into SHADEVAL_FLIP_DUMP_DIR (see the top); without it,
// into a temporary folder that is removed again, so the writing itself stays tested.
TEST(FlipTool, WriteInputs) {
    const char* env = std::getenv("SHADEVAL_FLIP_DUMP_DIR");
    const fs::path dir = env ? fs::path(env) : fs::temp_directory_path() / "shadeval-flip-pairs";
    fs::create_directories(dir);
    auto write = [](const fs::path& path, int w, int h, OIIO::TypeDesc type, const void* data) {
        auto out = OIIO::ImageOutput::create(path.string());
        ASSERT_TRUE(out) << path;
        ASSERT_TRUE(out->open(path.string(), OIIO::ImageSpec(w, h, 3, type))) << path;
        ASSERT_TRUE(out->write_image(type, data)) << path;
        out->close();
    };
    for (const auto& p : ldr_pairs()) {
        write(fs::path(dir) / (std::string(p.name) + "_ref.png"), kW, kH, OIIO::TypeDesc::UINT8,
              p.ref.code.data());
        write(fs::path(dir) / (std::string(p.name) + "_test.png"), kW, kH, OIIO::TypeDesc::UINT8,
              p.test.code.data());
    }
    for (const auto& p : hdr_pairs()) {
        write(fs::path(dir) / (std::string(p.name) + "_ref.exr"), kW, kH, OIIO::TypeDesc::FLOAT,
              p.ref.rgb.data());
        write(fs::path(dir) / (std::string(p.name) + "_test.exr"), kW, kH, OIIO::TypeDesc::FLOAT,
              p.test.rgb.data());
    }
    EXPECT_TRUE(fs::exists(dir / "hdr_phong_n_test.exr"));
    if (!env) fs::remove_all(dir);
}

// Prints our numbers in the tool's format (for recording and comparison).
TEST(FlipTool, PrintOurs) {
    for (const auto& p : ldr_pairs()) {
        const FlipResult r = flip_ldr(decode_srgb(p.ref), decode_srgb(p.test));
        std::printf("%s: mean %.6f weighted median %.6f max %.6f median %.6f\n", p.name, r.mean,
                    r.weighted_median, r.max, r.median);
    }
    for (const auto& p : hdr_pairs()) {
        const FlipResult r = flip_hdr(p.ref, p.test);
        std::printf(
            "%s: mean %.6f weighted median %.6f max %.6f median %.6f start %.4f stop %.4f n %d\n",
            p.name, r.mean, r.weighted_median, r.max, r.median, r.start_exposure, r.stop_exposure,
            r.num_exposures);
    }
}

// ---------------------------------------------------------------------------------------------
// Against NVIDIA's tool (FLIP v1.6, NVlabs/flip 1eb247c, CPU build as at the top), values as it
// prints them (6 decimals; its "Weighted median"; exposures to 4 decimals), from
//   flip -r NAME_ref.png -t NAME_test.png -v 2 -nerm         for the LDR pairs,
//   flip -r NAME_ref.exr -t NAME_test.exr -v 2 -nerm -nexm   for the HDR pairs.
// Our error maps are bit-identical to FLIP.h's on these pairs (checked once with a harness that
// calls FLIP::evaluate on the same floats); the means differ by ~1e-6 relative only because
// the tool sums in float. The required agreement is the issue's: mean within 1 % (LDR) and
// 2 % (HDR); weighted median and max to the tool's printed precision.

struct ToolValues {
    const char* name;
    double mean, weighted_median, max;
    double start_exposure = 0.0, stop_exposure = 0.0;  // HDR only
    int num_exposures = 0;
};

constexpr ToolValues kToolLdr[] = {
    {"ldr_gradients", 0.045942, 0.256013, 0.873784},
    {"ldr_phong_ks", 0.000628, 0.046564, 0.078012},
    {"ldr_phong_n", 0.003101, 0.142256, 0.175686},
};
constexpr ToolValues kToolHdr[] = {
    {"hdr_gradients", 0.025575, 0.126994, 0.910707, -1.5341, 2.2042, 4},
    {"hdr_phong_ks", 0.000562, 0.032395, 0.039045, -1.1099, 5.1020, 7},
    {"hdr_phong_n", 0.004517, 0.179288, 0.224125, -1.1099, 5.1020, 7},
};

// Printed to 6 decimals: ±5e-7 of rounding, and a little for the tool's float sums.
constexpr double kPrinted = 2e-6;

void expect_matches_tool(const FlipResult& r, const ToolValues& tool, double mean_rel_tol) {
    SCOPED_TRACE(tool.name);
    EXPECT_NEAR(r.mean, tool.mean, mean_rel_tol * tool.mean);
    EXPECT_NEAR(r.mean, tool.mean, kPrinted);  // what we actually get
    EXPECT_NEAR(r.weighted_median, tool.weighted_median, kPrinted);
    EXPECT_NEAR(r.max, tool.max, kPrinted);
}

TEST(FlipTool, LdrMatchesNvidia) {
    const auto pairs = ldr_pairs();
    ASSERT_EQ(pairs.size(), std::size(kToolLdr));
    for (std::size_t i = 0; i < pairs.size(); ++i) {
        ASSERT_STREQ(pairs[i].name, kToolLdr[i].name);
        const FlipResult r = flip_ldr(decode_srgb(pairs[i].ref), decode_srgb(pairs[i].test));
        expect_matches_tool(r, kToolLdr[i], 0.01);
        EXPECT_EQ(r.num_exposures, 0);
    }
}

TEST(FlipTool, HdrMatchesNvidia) {
    const auto pairs = hdr_pairs();
    ASSERT_EQ(pairs.size(), std::size(kToolHdr));
    for (std::size_t i = 0; i < pairs.size(); ++i) {
        ASSERT_STREQ(pairs[i].name, kToolHdr[i].name);
        const FlipResult r = flip_hdr(pairs[i].ref, pairs[i].test);
        expect_matches_tool(r, kToolHdr[i], 0.02);
        EXPECT_NEAR(r.start_exposure, kToolHdr[i].start_exposure, 5e-5);
        EXPECT_NEAR(r.stop_exposure, kToolHdr[i].stop_exposure, 5e-5);
        EXPECT_EQ(r.num_exposures, kToolHdr[i].num_exposures);
    }
}

// `shadeval compare` on the same pairs as PNG files: its LDR-FLIP must be the tool's (the file's
// codes sRGB-decoded as the tool does), while its pointwise metrics stay on the file's values
// (code / 255, as idiff). Before the decode, compare fed code / 255 to flip_ldr as if linear.
struct CompareJson {
    int code = -1;
    nlohmann::json j;  // stdout
    std::string err;
};
CompareJson run_compare(const fs::path& a, const fs::path& b) {
    const test::RunResult run =
        test::run_shadeval({"compare", a.string(), b.string(), "--json", "--failpercent", "100"});
    return {run.exit_code, nlohmann::json::parse(run.out, nullptr, false), run.err};
}

void write_png(const fs::path& path, int w, int h, OIIO::TypeDesc type, const void* data) {
    auto out = OIIO::ImageOutput::create(path.string());
    ASSERT_TRUE(out) << path;
    ASSERT_TRUE(out->open(path.string(), OIIO::ImageSpec(w, h, 3, type))) << path;
    ASSERT_TRUE(out->write_image(type, data)) << path;
    out->close();
}

TEST(FlipTool, CompareOnPngFilesMatchesNvidia) {
    const fs::path dir =
        fs::temp_directory_path() / ("shadeval-flip-compare-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const auto pairs = ldr_pairs();
    ASSERT_EQ(pairs.size(), std::size(kToolLdr));
    for (std::size_t i = 0; i < pairs.size(); ++i) {
        const LdrPair& p = pairs[i];
        SCOPED_TRACE(p.name);
        const fs::path ra = dir / (std::string(p.name) + "_ref.png");
        const fs::path tb = dir / (std::string(p.name) + "_test.png");
        write_png(ra, kW, kH, OIIO::TypeDesc::UINT8, p.ref.code.data());
        write_png(tb, kW, kH, OIIO::TypeDesc::UINT8, p.test.code.data());
        const CompareJson r = run_compare(ra, tb);
        ASSERT_EQ(r.code, 0) << r.err;
        ASSERT_TRUE(r.j.is_object());
        EXPECT_EQ(r.j["flip_mode"], "ldr");
        const double flip = r.j["flip"].get<double>();
        EXPECT_NEAR(flip, kToolLdr[i].mean, 0.01 * kToolLdr[i].mean);  // the 1 %
        EXPECT_NEAR(flip, kToolLdr[i].mean, kPrinted);                 // what we get
        // Without the decode (code / 255 taken as linear) the value is far off.
        RgbImage raw_a{kW, kH, {}}, raw_b{kW, kH, {}};
        double sum_abs = 0.0;
        for (std::size_t k = 0; k < p.ref.code.size(); ++k) {
            raw_a.rgb.push_back(float(p.ref.code[k]) / 255.0f);
            raw_b.rgb.push_back(float(p.test.code[k]) / 255.0f);
            sum_abs += std::abs(double(raw_a.rgb.back()) - double(raw_b.rgb.back()));
        }
        const double undecoded = flip_ldr(raw_a, raw_b).mean;
        std::printf("[ flip     ] %s: compare %.6f, NVIDIA %.6f, undecoded %.6f\n", p.name, flip,
                    kToolLdr[i].mean, undecoded);
        EXPECT_GT(std::abs(undecoded - flip), 0.05 * flip);
        // Pointwise metrics on the file's values.
        EXPECT_NEAR(r.j["mean_abs"].get<double>(), sum_abs / double(p.ref.code.size()), 1e-7);

        // The same codes as 16-bit PNGs (high byte the code, low bytes that the tool drops):
        // the tool keeps the high byte, so FLIP is unchanged; the pointwise metrics move.
        std::vector<std::uint16_t> a16(p.ref.code.size()), b16(p.test.code.size());
        for (std::size_t k = 0; k < a16.size(); ++k) {
            a16[k] = std::uint16_t(p.ref.code[k] * 256 + k % 256);
            b16[k] = std::uint16_t(p.test.code[k] * 257);
        }
        const fs::path ra16 = dir / (std::string(p.name) + "_ref16.png");
        const fs::path tb16 = dir / (std::string(p.name) + "_test16.png");
        write_png(ra16, kW, kH, OIIO::TypeDesc::UINT16, a16.data());
        write_png(tb16, kW, kH, OIIO::TypeDesc::UINT16, b16.data());
        const CompareJson r16 = run_compare(ra16, tb16);
        ASSERT_EQ(r16.code, 0) << r16.err;
        EXPECT_EQ(r16.j["flip_mode"], "ldr");
        EXPECT_NEAR(r16.j["flip"].get<double>(), flip, 1e-12);
        EXPECT_NE(r16.j["mean_abs"].get<double>(), r.j["mean_abs"].get<double>());
    }
    fs::remove_all(dir);
}

// `median` is the conventional median of the map (the tool prints only the weighted one).
TEST(FlipTool, MedianIsTheConventionalOne) {
    const auto pairs = ldr_pairs();
    const FlipResult r = flip_ldr(decode_srgb(pairs[0].ref), decode_srgb(pairs[0].test));
    std::vector<float> sorted = r.error_map;
    std::sort(sorted.begin(), sorted.end());
    const std::size_t n = sorted.size();  // 76800, even
    EXPECT_EQ(r.median, 0.5 * (double(sorted[n / 2 - 1]) + sorted[n / 2]));
    EXPECT_GT(r.median, 0.0);
    EXPECT_LT(r.median, r.weighted_median);
}

// ---------------------------------------------------------------------------------------------
// Invariants.

void expect_in_unit_range(const FlipResult& r, const std::string& what) {
    for (std::size_t i = 0; i < r.error_map.size(); ++i) {
        ASSERT_TRUE(r.error_map[i] >= 0.0f && r.error_map[i] <= 1.0f)
            << what << ": pixel " << i << " = " << r.error_map[i];
    }
    EXPECT_GE(r.mean, 0.0);
    EXPECT_LE(r.max, 1.0);
}

TEST(FlipInvariants, IdenticalImagesGiveZeroEverywhere) {
    const RgbImage ldr = decode_srgb(ldr_gradients(false));
    const RgbImage hdr = phong_sphere(0.5, 40.0, 6.0);
    for (const FlipResult& r : {flip_ldr(ldr, ldr), flip_hdr(hdr, hdr)}) {
        ASSERT_EQ(r.error_map.size(), std::size_t(kW) * kH);
        EXPECT_TRUE(
            std::all_of(r.error_map.begin(), r.error_map.end(), [](float v) { return v == 0.0f; }));
        EXPECT_EQ(r.mean, 0.0);
        EXPECT_EQ(r.median, 0.0);
        EXPECT_EQ(r.weighted_median, 0.0);
        EXPECT_EQ(r.max, 0.0);
    }
}

TEST(FlipInvariants, ErrorMapInUnitRangeOnRandomImages) {
    const std::uint32_t seed = std::random_device{}();
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> ldr(-0.2f, 1.2f), hdr(0.0f, 50.0f);
    RgbImage a = constant(64, 48, 0.0f), b = a, c = a, d = a;
    for (float& v : a.rgb) v = ldr(rng);
    for (float& v : b.rgb) v = ldr(rng);
    for (float& v : c.rgb) v = hdr(rng) * hdr(rng) / 50.0f;
    for (float& v : d.rgb) v = hdr(rng);
    expect_in_unit_range(flip_ldr(a, b), "ldr noise");
    expect_in_unit_range(flip_ldr(constant(64, 48, 0.0f), constant(64, 48, 1.0f)), "black/white");
    expect_in_unit_range(flip_hdr(c, d), "hdr noise");
    // Extremes: pure green against pure blue is the largest colour distance, c_max -> 1.
    RgbImage green = constant(8, 8, 0.0f), blue = green;
    for (std::size_t i = 0; i < green.rgb.size(); i += 3)
        green.rgb[i + 1] = 1.0f, blue.rgb[i + 2] = 1.0f;
    const FlipResult gb = flip_ldr(green, blue);
    expect_in_unit_range(gb, "green/blue");
    EXPECT_NEAR(gb.max, 1.0, 1e-5);
}

// The fused implementation (flip_ldr, flip_hdr) against the plain one it replaced, kept as
// flip_*_plain: the same maps to the bit, on sizes below the filter radius, around the
// vertical strip's width (256) and on the recorded pairs; and a changed pixel shows.
TEST(FlipFused, MapsEqualThePlainFormBitForBit) {
    const std::uint32_t seed = std::random_device{}();
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> ldr(-0.2f, 1.2f), hdr(0.0f, 40.0f);
    auto max_abs_diff = [](const FlipResult& x, const FlipResult& y) {
        EXPECT_EQ(x.error_map.size(), y.error_map.size());
        double m = 0.0;
        for (std::size_t i = 0; i < std::min(x.error_map.size(), y.error_map.size()); ++i)
            m = std::max(m, std::fabs(double(x.error_map[i]) - double(y.error_map[i])));
        return m;
    };
    for (const auto& [w, h] :
         {std::pair{5, 3}, std::pair{1, 17}, std::pair{257, 31}, std::pair{600, 20}}) {
        SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h));
        RgbImage a = constant(w, h, 0.0f), b = a, c = a, d = a;
        for (float& v : a.rgb) v = ldr(rng);
        for (float& v : b.rgb) v = ldr(rng);
        for (float& v : c.rgb) v = hdr(rng) * hdr(rng) / 40.0f;
        for (float& v : d.rgb) v = hdr(rng) * hdr(rng) / 40.0f;
        const FlipResult fl = flip_ldr(a, b), pl = flip_ldr_plain(a, b);
        EXPECT_EQ(max_abs_diff(fl, pl), 0.0);
        EXPECT_EQ(fl.error_map, pl.error_map);
        EXPECT_EQ(fl.mean, pl.mean);
        const FlipResult fh = flip_hdr(c, d), ph = flip_hdr_plain(c, d);
        EXPECT_EQ(max_abs_diff(fh, ph), 0.0);
        EXPECT_EQ(fh.error_map, ph.error_map);
        EXPECT_EQ(fh.mean, ph.mean);
        EXPECT_EQ(fh.num_exposures, ph.num_exposures);
        // The comparison can fail: one changed value moves the map.
        RgbImage d2 = d;
        d2.rgb[d2.rgb.size() / 2] += 5.0f;
        EXPECT_GT(max_abs_diff(flip_hdr(c, d2), ph), 0.0);
    }
    for (const auto& p : hdr_pairs()) {
        SCOPED_TRACE(p.name);
        const FlipResult f = flip_hdr(p.ref, p.test);
        EXPECT_EQ(f.error_map, flip_hdr_plain(p.ref, p.test).error_map);
        // The pooled statistics (a radix sort inside) against std::sort's order.
        std::vector<float> sorted = f.error_map;
        std::sort(sorted.begin(), sorted.end());
        const std::size_t n = sorted.size();
        EXPECT_EQ(f.median, n % 2 ? double(sorted[n / 2])
                                  : 0.5 * (double(sorted[n / 2 - 1]) + sorted[n / 2]));
        double total = 0.0, running = 0.0, weighted = 0.0;
        for (float v : f.error_map) total += v;
        for (float v : sorted)
            if ((running += v) > 0.5 * total) {
                weighted = v;
                break;
            }
        EXPECT_EQ(f.weighted_median, weighted);
        EXPECT_GT(f.weighted_median, 0.0);
    }
}

TEST(FlipInvariants, SizeMismatchAndMalformedInputThrow) {
    const RgbImage a = constant(16, 8, 0.5f), b = constant(8, 16, 0.5f);
    EXPECT_THROW(flip_ldr(a, b), std::invalid_argument);
    EXPECT_THROW(flip_hdr(a, b), std::invalid_argument);
    RgbImage short_rgb = a;
    short_rgb.rgb.pop_back();
    EXPECT_THROW(flip_ldr(a, short_rgb), std::invalid_argument);
    EXPECT_THROW(flip_ldr(RgbImage{}, RgbImage{}), std::invalid_argument);
    FlipParameters reversed;
    reversed.start_exposure = 2.0, reversed.stop_exposure = 1.0;
    EXPECT_THROW(flip_hdr(a, a, reversed), std::invalid_argument);
    FlipParameters zero;
    zero.num_exposures = 0;
    EXPECT_THROW(flip_hdr(a, a, zero), std::invalid_argument);
}

TEST(FlipInvariants, LdrClampsToUnitRange) {
    const RgbImage ref = decode_srgb(ldr_gradients(false));
    RgbImage test = decode_srgb(ldr_gradients(true)), test_over = test;
    for (std::size_t i = 0; i < test.rgb.size(); i += 7)
        test.rgb[i] = 1.0f, test_over.rgb[i] = 3.0f;
    for (std::size_t i = 3; i < test.rgb.size(); i += 11)
        test.rgb[i] = 0.0f, test_over.rgb[i] = -1.0f;
    EXPECT_EQ(flip_ldr(ref, test).error_map, flip_ldr(ref, test_over).error_map);
}

TEST(FlipInvariants, DeterministicAcrossRuns) {
    const auto pairs = hdr_pairs();
    const FlipResult a = flip_hdr(pairs[1].ref, pairs[1].test);
    const FlipResult b = flip_hdr(pairs[1].ref, pairs[1].test);
    EXPECT_EQ(a.error_map, b.error_map);
    EXPECT_EQ(a.mean, b.mean);
}

TEST(FlipHdr, ExplicitExposuresAreUsedAndRecorded) {
    const auto pairs = hdr_pairs();
    FlipParameters p;
    p.start_exposure = -1.0, p.stop_exposure = 1.0, p.num_exposures = 3;
    const FlipResult r = flip_hdr(pairs[1].ref, pairs[1].test, p);
    EXPECT_EQ(r.start_exposure, -1.0);
    EXPECT_EQ(r.stop_exposure, 1.0);
    EXPECT_EQ(r.num_exposures, 3);
    // One exposure at 0 equals LDR-FLIP of the ACES-tone-mapped, clamped images.
    p.start_exposure = p.stop_exposure = 0.0, p.num_exposures = 1;
    auto tone_map = [](RgbImage im) {
        for (float& c : im.rgb) {
            c = std::clamp((c * c * (0.6f * 0.6f * 2.51f) + c * (0.6f * 0.03f)) /
                               (c * c * (0.6f * 0.6f * 2.43f) + c * (0.6f * 0.59f) + 0.14f),
                           0.0f, 1.0f);
        }
        return im;
    };
    EXPECT_EQ(flip_hdr(pairs[1].ref, pairs[1].test, p).error_map,
              flip_ldr(tone_map(pairs[1].ref), tone_map(pairs[1].test)).error_map);
}

TEST(FlipHdr, BlackBackgroundFallsBackToPositiveMedian) {
    // Over half the reference is black, so NVIDIA's log2(x_max / Y_median) is infinite; we use
    // the median of the positive luminances (flip.h).
    RgbImage ref = constant(64, 64, 0.0f), test = ref;
    for (int y = 0; y < 24; ++y) {
        for (int x = 0; x < 64; ++x) {
            const std::size_t i = 3 * (std::size_t(y) * 64 + x);
            ref.rgb[i] = ref.rgb[i + 1] = ref.rgb[i + 2] = 0.25f * float(1 + x % 4);  // 0.25 .. 1
            test.rgb[i] = test.rgb[i + 1] = test.rgb[i + 2] = ref.rgb[i] * 1.2f;
        }
    }
    const FlipResult r = flip_hdr(ref, test);
    // Positive luminances 0.25, 0.5, 0.75, 1 equally often: the upper median is 0.75.
    const double x_max = std::exp2(r.start_exposure) * 1.0;  // start = log2(x_max / Y_max)
    EXPECT_NEAR(r.stop_exposure, std::log2(x_max / 0.75), 1e-5);
    EXPECT_EQ(r.num_exposures, 2);
    EXPECT_GT(r.mean, 0.0);
    // All black: exposure 0 only (start = stop = 0).
    const FlipResult black = flip_hdr(constant(8, 8, 0.0f), constant(8, 8, 0.5f));
    EXPECT_EQ(black.start_exposure, 0.0);
    EXPECT_EQ(black.stop_exposure, 0.0);
    EXPECT_GT(black.mean, 0.0);
}

}  // namespace
}  // namespace shadeval
