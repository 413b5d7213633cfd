// The report page's float data (docs/validation.md, "The report page"): per scene one script,
// img/SCENE-data.js, that hands the viewer the reference's and every render's float RGB and
// the interior/edge mask. A page opened from disk (file://) cannot fetch() files in Chromium,
// but it can load a <script src>, so the data is a script; inside it, each image is a PNG
// given as base64 (the browser decodes it with createImageBitmap, without colour
// conversion) that carries the float32 values' bytes:
//   float image W x H  ->  8-bit RGB PNG of W x 4H: rows [b*H, (b+1)*H) hold byte b
//   (little-endian, b = 0..3) of every pixel's R, G and B float32 in its R, G and B.
// Splitting the bytes into planes lets PNG's filters and deflate compress the smooth
// exponent and high-mantissa planes; the values come back bit for bit (NaN and Inf too).
//   mask W x H  ->  8-bit grey PNG: 1 interior, 2 edge.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "compare/masks.h"
#include "core/image.h"

namespace shadeval {

// The PNG files' bytes, or "" and `error` set.
std::string float_png(const RgbImage& image, std::string& error);
std::string mask_png(const EdgeMasks& masks, std::string& error);

struct ViewerImage {
    std::string name;  // "reference", or the renderer's name
    // The pixels, or null: then read from `exr`, and only when the cache misses.
    const RgbImage* image = nullptr;
    std::filesystem::path cache;  // its render cache entry, for the encoded text; or none
    std::string key;              // the content hash of `exr` ("": a hash of the values)
    std::filesystem::path exr;    // the image's file, for image == nullptr
};

// The interior/edge mask the same way: the masks when read, else the aux file, read only
// when the cache (the reference's entry, by the aux file's hash) misses.
struct ViewerMask {
    const EdgeMasks* masks = nullptr;
    std::filesystem::path cache;
    std::string key;
    std::filesystem::path aux;
};

// float_png in base64. With a `cache` folder (the image's render cache entry), looked up
// there first by a hash of the image's size and values (CACHE/viewer-<hash>.b64: a line
// with the hash of the text, then the text; a file that does not verify is encoded again),
// else encoded and stored: a warm validate run re-encodes nothing.
std::string float_png_base64(const RgbImage& image, const std::filesystem::path& cache,
                             std::string& error);

// The script's text: `shadevalViewerData({...})` with the run's generation (the page
// compares it with its own), the scene, the size, the mask and the images (base64 PNGs,
// each through its cache entry: keyed by its file's content hash when given, so that a warm
// run decodes no image). Returns "" and sets `error` when an image or the mask cannot be
// read or encoded, or a decoded image is not width x height.
std::string viewer_data_script(const std::string& generation, const std::string& scene, int width,
                               int height, const ViewerMask& mask,
                               const std::vector<ViewerImage>& images, std::string& error);
// The same with the masks in hand (their size is the scene's).
std::string viewer_data_script(const std::string& generation, const std::string& scene,
                               const EdgeMasks& masks, const std::vector<ViewerImage>& images,
                               std::string& error);

}  // namespace shadeval
