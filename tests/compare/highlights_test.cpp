// Highlight measurements (compare/highlights.h) on made-up images, where the answer is known.
#include <gtest/gtest.h>

#include <vector>

#include "compare/highlights.h"

namespace shadeval {
namespace {

// The measurement itself on made-up images: a 2 x 2 bump one pixel right of the reference's.
TEST(Highlights, StatsOfAKnownImage) {
    RgbImage diffuse;
    diffuse.width = 6;
    diffuse.height = 4;
    diffuse.rgb.assign(6 * 4 * 3, 0.25f);
    RgbImage ref = diffuse;
    RgbImage test{6, 4, diffuse.rgb};
    auto bump = [](std::vector<float>& rgb, int x0, float v) {
        for (int y = 1; y <= 2; ++y)
            for (int x = x0; x <= x0 + 1; ++x)
                for (int c = 0; c < 3; ++c) rgb[size_t(3 * (y * 6 + x) + c)] += v;
    };
    bump(ref.rgb, 1, 1.0f);
    bump(test.rgb, 2, 2.0f);
    const auto c = compare_highlights(test, ref, diffuse);
    ASSERT_TRUE(c.has_value());
    EXPECT_DOUBLE_EQ(c->shift_px, 1.0);  // first maxima: (2.5, 1.5) vs (1.5, 1.5)
    EXPECT_NEAR(c->peak_ratio, 2.0, 1e-6);
    EXPECT_NEAR(c->width_ratio, 1.0, 1e-12);
    EXPECT_NEAR(c->energy_ratio, 2.0, 1e-6);
}

}  // namespace
}  // namespace shadeval
