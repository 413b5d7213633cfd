// The two images every stage passes around: RgbImage (what a renderer computed) and
// AuxImage (what the reference knows about each pixel, from which compare/ builds the
// spec's interior and edge masks).
#pragma once

#include <cstdint>
#include <vector>

namespace shadeval {

// Float RGB, linear, row 0 at the top: width * height * 3 values.
struct RgbImage {
    int width = 0, height = 0;
    std::vector<float> rgb;
};

inline constexpr uint32_t kNoObject = 0xFFFFFFFFu;

// Per pixel (of the centre sample s = t = floor(k/2)): the object hit or kNoObject, the
// triangle for flat meshes or kNoObject, and occlusion bits (light i -> bit i % 32 of word
// i / 32; 1 = occluded, including "attached" shadow where N.L <= 0); for k > 1, `mixed` is 1
// where the samples disagree in any aux value.
struct AuxImage {
    int width = 0, height = 0;
    std::vector<uint32_t> id, face;
    int shadow_channels = 0;
    std::vector<uint32_t> shadow;  // width * height * shadow_channels
    std::vector<uint32_t> mixed;   // k > 1 only
};

}  // namespace shadeval
