// Writing what the renderer produced: OUT.exr (R, G, B float32, linear), OUT.aux.exr
// (id, face, shadow0..., mixed as UINT) and an optional sRGB PNG preview. Every file is
// written to a temporary name in the same folder and renamed, so an interrupted run never
// leaves a truncated file behind.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/atomic_files.h"  // the text writers, for the files beside images
#include "core/image.h"

namespace shadeval {

// "OUT.exr" -> "OUT.aux.exr".
std::filesystem::path aux_path_for(const std::filesystem::path& exr);

struct WriteRequest {
    std::filesystem::path exr;          // required
    bool aux = true;                    // OUT.aux.exr beside it
    std::filesystem::path png_preview;  // empty: none
};

// Returns an empty string on success, else a message naming the file. On failure nothing
// is left at any requested path.
std::string write_render(const RgbImage& image, const AuxImage& aux, const WriteRequest& request);

// Float RGB image I/O for tools and tests (first three channels; error message on failure).
// Image inputs must be regular files: "" or "PATH: cannot read the image: it is a FIFO;
// expected a regular file" (a FIFO, a device or a folder would block or hang the readers).
std::string check_image_file(const std::filesystem::path& path);
// Refuses, from the header and before allocating, images over kMaxPixels (width x height)
// and non-regular files (check_image_file).
std::string read_rgb(const std::filesystem::path& path, RgbImage& out);
std::string write_rgb_exr(const std::filesystem::path& path, const RgbImage& image);
std::string write_png_preview(const std::filesystem::path& path, const RgbImage& image);

}  // namespace shadeval
