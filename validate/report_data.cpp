#include "validate/report_data.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <OpenImageIO/strutil.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/hash.h"
#include "core/image_io.h"

namespace shadeval {

namespace {

// An 8-bit PNG of `channels` channels, written to memory.
std::string encode_png(int width, int height, int channels, const std::vector<unsigned char>& px,
                       std::string& error) {
    std::vector<unsigned char> bytes;
    OIIO::Filesystem::IOVecOutput proxy(bytes);
    auto out = OIIO::ImageOutput::create("viewer.png");
    if (!out) {
        error = "cannot create a PNG writer: " + OIIO::geterror();
        return {};
    }
    OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
    // The byte planes are smooth along a row: PNG's Sub filter alone with zlib level 3 gave
    // the smallest files of the filter x level choices on the suite's 56 images (11.6 MB,
    // against 12.0 MB for the adaptive filters at level 9) in an eighth of the time.
    spec.attribute("png:filter", 16);  // PNG_FILTER_SUB
    spec.attribute("png:compressionLevel", 3);
    if (!out->set_ioproxy(&proxy) || !out->open("viewer.png", spec) ||
        !out->write_image(OIIO::TypeDesc::UINT8, px.data()) || !out->close()) {
        error = "cannot encode the viewer's PNG: " + out->geterror();
        return {};
    }
    return std::string(bytes.begin(), bytes.end());
}

}  // namespace

std::string float_png(const RgbImage& image, std::string& error) {
    const size_t w = size_t(image.width), h = size_t(image.height), n = w * h * 3;
    if (image.rgb.size() != n) {
        error = "float_png: the image holds the wrong number of values";
        return {};
    }
    std::vector<unsigned char> px(n * 4);
    for (size_t i = 0; i < n; ++i) {
        uint32_t bits;
        std::memcpy(&bits, &image.rgb[i], 4);
        for (size_t b = 0; b < 4; ++b) px[b * n + i] = (unsigned char)((bits >> (8 * b)) & 0xFFu);
    }
    return encode_png(image.width, image.height * 4, 3, px, error);
}

std::string mask_png(const EdgeMasks& masks, std::string& error) {
    const size_t n = size_t(masks.width) * size_t(masks.height);
    std::vector<unsigned char> px(n, 0);
    for (size_t p = 0; p < n; ++p)
        px[p] = p < masks.interior.size() && masks.interior[p] ? 1
                : p < masks.edge.size() && masks.edge[p]       ? 2
                                                               : 0;
    return encode_png(masks.width, masks.height, 1, px, error);
}

std::string float_png_base64(const RgbImage& image, const std::filesystem::path& cache,
                             std::string& error) {
    if (cache.empty()) {
        const std::string png = float_png(image, error);
        return png.empty() ? std::string() : OIIO::Strutil::base64_encode(png);
    }
    Hash key;
    key.add(&image.width, sizeof image.width);
    key.add(&image.height, sizeof image.height);
    key.add(image.rgb.data(), image.rgb.size() * sizeof(float));
    const std::filesystem::path path = cache / ("viewer-" + key.hex() + ".b64");
    {
        std::ifstream in(path, std::ios::binary);
        std::string check, text;
        if (in && std::getline(in, check)) {
            std::stringstream rest;
            rest << in.rdbuf();
            text = rest.str();
            Hash h;
            h.add(text);
            if (h.hex() == check && !text.empty()) return text;  // else: encoded again
        }
    }
    const std::string png = float_png(image, error);
    if (png.empty()) return {};
    std::string text = OIIO::Strutil::base64_encode(png);
    Hash h;
    h.add(text);
    // Not cached is only slower next time; the data itself is good.
    (void)write_text_atomically(path, h.hex() + "\n" + text);
    return text;
}

std::string viewer_data_script(const std::string& generation, const std::string& scene,
                               const EdgeMasks& masks, const std::vector<ViewerImage>& images,
                               std::string& error) {
    nlohmann::json j = {{"generation", generation},
                        {"scene", scene},
                        {"width", masks.width},
                        {"height", masks.height},
                        {"encoding", "shadeval-float-png/1"}};
    const std::string mask = mask_png(masks, error);
    if (mask.empty()) return {};
    j["mask"] = OIIO::Strutil::base64_encode(mask);
    j["images"] = nlohmann::json::object();
    for (const auto& im : images) {
        if (!im.image || im.image->width != masks.width || im.image->height != masks.height) {
            error = fmt::format("the viewer's {} image is not {}x{}", im.name, masks.width,
                                masks.height);
            return {};
        }
        std::string text = float_png_base64(*im.image, im.cache, error);
        if (text.empty()) return {};
        j["images"][im.name] = std::move(text);
    }
    // JSON is a JavaScript expression; the names are the loader's [a-z0-9-]+.
    return "shadevalViewerData(" + j.dump() + ");\n";
}

}  // namespace shadeval
