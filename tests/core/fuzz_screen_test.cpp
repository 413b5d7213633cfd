// The fuzz_image screens (tests/fuzz/exr_screen.h, png_screen.h) skip the recorded
// third-party findings and nothing the target is meant to explore: every checked-in seed
// and regression input gets through.
#include <climits>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/fuzz/exr_screen.h"
#include "tests/fuzz/png_screen.h"
#include "tests/test_util.h"

namespace fs = std::filesystem;

namespace {

const fs::path kFuzzDir = fs::path(SHADEVAL_SOURCE_DIR) / "tests" / "fuzz";
constexpr int64_t kFuzzMaxPixels = 256 * 256;  // as in fuzz_image.cpp

bool screened(const fs::path& p) {
    const std::string s = shadeval::test::read_text(p);
    EXPECT_FALSE(s.empty()) << p;
    const auto* d = reinterpret_cast<const uint8_t*>(s.data());
    return shadeval::fuzz::exr_declares_oversized_attribute(d, s.size()) ||
           shadeval::fuzz::exr_declares_large_data_window(d, s.size(), kFuzzMaxPixels) ||
           shadeval::fuzz::png_declares_oversized_chunk(d, s.size());
}

TEST(FuzzScreen, SkipsTheRecordedThirdPartyAllocations) {
    for (const char* f : {"image-openexr-attribute-size.exr", "image-openexr-channel-list-walk.exr",
                          "image-openexr-data-window.exr", "image-libpng-chunk-size.png"})
        EXPECT_TRUE(screened(kFuzzDir / "findings" / f)) << f;
    // A truncated PNG is an ordinary input (the OpenImageIO leak finding): not skipped.
    EXPECT_FALSE(screened(kFuzzDir / "findings" / "image-oiio-geterror-leak.png"));
}

TEST(FuzzScreen, LetsEverySeedAndRegressionInputThrough) {
    int n = 0;
    for (const char* dir : {"corpus/image", "regressions/image"})
        for (const auto& e : fs::directory_iterator(kFuzzDir / dir)) {
            EXPECT_FALSE(screened(e.path())) << e.path();
            ++n;
        }
    EXPECT_EQ(n, 9);  // 6 seeds, 3 regression inputs
}

TEST(FuzzScreen, ExrDataWindowLimit) {
    // A minimal header: dataWindow box2i (xmin, ymin) - (xmax, ymax), then the header's end.
    auto exr = [](int32_t xmin, int32_t ymin, int32_t xmax, int32_t ymax) {
        std::vector<uint8_t> b = {0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0};
        const std::string head = std::string("dataWindow") + '\0' + "box2i" + '\0';
        b.insert(b.end(), head.begin(), head.end());
        for (uint32_t v : {16u, uint32_t(xmin), uint32_t(ymin), uint32_t(xmax), uint32_t(ymax)})
            for (int i = 0; i < 4; ++i) b.push_back(uint8_t(v >> (8 * i)));
        b.push_back(0);
        return b;
    };
    const auto ok = exr(0, 0, 65535, 0), large = exr(0, 0, 65536, 0);  // 65,536 / 65,537 px
    EXPECT_FALSE(shadeval::fuzz::exr_declares_large_data_window(ok.data(), ok.size(), 65536));
    EXPECT_TRUE(shadeval::fuzz::exr_declares_large_data_window(large.data(), large.size(), 65536));
    // The widest box2i, 2^32 x 2^32 pixels: w * h would overflow int64_t (the CI fuzz
    // run's UBSan finding); it must still count as large, not wrap to 0.
    constexpr int32_t lo = INT32_MIN, hi = INT32_MAX;
    const auto widest = exr(lo, lo, hi, hi), tall = exr(0, lo, 0, hi);
    EXPECT_TRUE(
        shadeval::fuzz::exr_declares_large_data_window(widest.data(), widest.size(), 65536));
    EXPECT_TRUE(shadeval::fuzz::exr_declares_large_data_window(tall.data(), tall.size(), 65536));
    const auto inverted = exr(hi, hi, lo, lo);  // an empty window is not large
    EXPECT_FALSE(
        shadeval::fuzz::exr_declares_large_data_window(inverted.data(), inverted.size(), 65536));
}

}  // namespace
