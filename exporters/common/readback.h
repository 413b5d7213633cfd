// Reading back what an external renderer wrote, trusting nothing about it: the file may be
// missing, truncated, of another size than asked for, or hold NaN/Inf. Any of these is the
// renderer's failure (exit 3), never an image that could pass a comparison.
#pragma once

#include <filesystem>
#include <string>

#include "core/image_io.h"
#include "scene/scene.h"

namespace shadeval {

// Reads the first three channels of `path` into `out` after checking, from the header and
// before allocating, that it is `width` x `height`; then checks that every value is finite.
// Returns "" or a message naming the file and what was expected.
std::string read_render_back(const std::filesystem::path& path, int width, int height,
                             RgbImage& out);

// The renderer is asked for a (width k) x (height k) image; "" when that is within
// kMaxExternalPixels, else the input error to report (before anything is exported or run).
std::string check_external_size(const Scene& scene, int k, const std::string& renderer);

}  // namespace shadeval
