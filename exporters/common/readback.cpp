#include "exporters/common/readback.h"

#include <cmath>
#include <memory>

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

namespace shadeval {

std::string read_render_back(const std::filesystem::path& path, int width, int height,
                             RgbImage& out) {
    out = {};
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
        return fmt::format("{}: no image was written", path.string());
    auto in = OIIO::ImageInput::open(path.string());
    if (!in) return fmt::format("{}: not a readable image: {}", path.string(), OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width != width || spec.height != height || spec.depth != 1)
        return fmt::format("{}: the image is {}x{}, expected {}x{}", path.string(), spec.width,
                           spec.height, width, height);
    if (spec.nchannels < 3)
        return fmt::format("{}: expected at least 3 channels (R, G, B), got {}", path.string(),
                           spec.nchannels);
    RgbImage img;
    img.width = width;
    img.height = height;
    img.rgb.assign(size_t(width) * size_t(height) * 3, 0.0f);
    if (!in->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, img.rgb.data()))
        return fmt::format("{}: the image is truncated or corrupt: {}", path.string(),
                           in->geterror());
    for (size_t i = 0; i < img.rgb.size(); ++i)
        if (!std::isfinite(img.rgb[i])) {
            const size_t p = i / 3;
            return fmt::format("{}: pixel ({}, {}) holds {}; expected finite values", path.string(),
                               p % size_t(width), p / size_t(width), img.rgb[i]);
        }
    out = std::move(img);
    return {};
}

std::string check_external_size(const Scene& scene, int k, const std::string& renderer) {
    const int64_t w = int64_t(scene.image.width) * k, h = int64_t(scene.image.height) * k;
    if (w * h <= kMaxExternalPixels) return {};
    return fmt::format(
        "{}: image: {} x {} pixels at {} x {} samples per pixel is a {} x {} render for {}, "
        "over the limit of {} pixels; expected fewer samples_per_pixel (or --spp)",
        scene.file.empty() ? std::string("<scene>") : scene.file.string(), scene.image.width,
        scene.image.height, k, k, w, h, renderer, kMaxExternalPixels);
}

}  // namespace shadeval
