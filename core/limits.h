// Image limits that keep a hostile or mistaken file from exhausting memory (docs/limits.md
// says what each costs); the scene's own limits are in scene/scene.h.
#pragma once

#include <cstdint>

namespace shadeval {

inline constexpr int kMaxImageSide = 16384;              // the spec: width, height in 1..16384
inline constexpr int64_t kMaxPixels = int64_t(1) << 24;  // width * height (4096 x 4096)

}  // namespace shadeval
