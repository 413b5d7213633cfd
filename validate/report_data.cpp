#include "validate/report_data.h"

#include <cstring>
#include <fstream>
#include <optional>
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

namespace {

// CACHE/viewer-<key>.b64: a line with the hash of the text, then the text; nullopt when
// missing or it does not verify (then encoded again).
std::optional<std::string> cached_text(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::string check;
    if (!in || !std::getline(in, check)) return std::nullopt;
    std::stringstream rest;
    rest << in.rdbuf();
    std::string text = rest.str();
    Hash h;
    h.add(text);
    if (h.hex() != check || text.empty()) return std::nullopt;
    return text;
}

void store_text(const std::filesystem::path& path, const std::string& text) {
    Hash h;
    h.add(text);
    // Not cached is only slower next time; the data itself is good.
    (void)write_text_atomically(path, h.hex() + "\n" + text);
}

std::string values_key(const RgbImage& image) {
    Hash key;
    key.add(&image.width, sizeof image.width);
    key.add(&image.height, sizeof image.height);
    key.add(image.rgb.data(), image.rgb.size() * sizeof(float));
    return key.hex();
}

// One image's base64 float PNG, through its cache entry; reads `exr` only on a miss when the
// pixels were not given. Checks the size against the scene's when it has the pixels.
std::string image_base64(const ViewerImage& im, int width, int height, std::string& error) {
    RgbImage read;
    const RgbImage* image = im.image;
    auto pixels = [&]() -> const RgbImage* {
        if (image) return image;
        if (im.exr.empty()) {
            error = fmt::format("the viewer's {} image is missing", im.name);
            return nullptr;
        }
        if (auto e = read_rgb(im.exr, read); !e.empty()) {
            error = fmt::format("the viewer's {} image: {}", im.name, e);
            return nullptr;
        }
        return image = &read;
    };
    auto encode = [&]() -> std::string {
        const RgbImage* px = pixels();
        if (!px) return {};
        if (px->width != width || px->height != height) {
            error = fmt::format("the viewer's {} image is not {}x{}", im.name, width, height);
            return {};
        }
        const std::string png = float_png(*px, error);
        return png.empty() ? std::string() : OIIO::Strutil::base64_encode(png);
    };
    if (im.cache.empty()) return encode();
    // By the file's content hash when known (no decoding on a warm run), else by the values.
    std::string key;
    if (!im.key.empty()) {
        key = "file-" + im.key;
    } else {
        const RgbImage* px = pixels();
        if (!px) return {};
        key = values_key(*px);
    }
    const std::filesystem::path path = im.cache / ("viewer-" + key + ".b64");
    if (auto text = cached_text(path)) {
        if (!image || (image->width == width && image->height == height)) return *text;
    }
    std::string text = encode();
    if (!text.empty()) store_text(path, text);
    return text;
}

std::string mask_base64(const ViewerMask& m, std::string& error) {
    EdgeMasks read;
    auto encode = [&]() -> std::string {
        const EdgeMasks* masks = m.masks;
        if (!masks || masks->width == 0) {
            if (auto e = read_edge_masks(m.aux, read); !e.empty()) {
                error = "the viewer's mask: " + e;
                return {};
            }
            masks = &read;
        }
        const std::string png = mask_png(*masks, error);
        return png.empty() ? std::string() : OIIO::Strutil::base64_encode(png);
    };
    if (m.cache.empty() || m.key.empty()) return encode();
    const std::filesystem::path path = m.cache / ("viewer-mask-" + m.key + ".b64");
    if (auto text = cached_text(path)) return *text;
    std::string text = encode();
    if (!text.empty()) store_text(path, text);
    return text;
}

}  // namespace

std::string float_png_base64(const RgbImage& image, const std::filesystem::path& cache,
                             std::string& error) {
    return image_base64({"image", &image, cache, {}, {}}, image.width, image.height, error);
}

std::string viewer_data_script(const std::string& generation, const std::string& scene, int width,
                               int height, const ViewerMask& mask,
                               const std::vector<ViewerImage>& images, std::string& error) {
    nlohmann::json j = {{"generation", generation},
                        {"scene", scene},
                        {"width", width},
                        {"height", height},
                        {"encoding", "shadeval-float-png/1"}};
    std::string mask_text = mask_base64(mask, error);
    if (mask_text.empty()) return {};
    j["mask"] = std::move(mask_text);
    j["images"] = nlohmann::json::object();
    for (const auto& im : images) {
        std::string text = image_base64(im, width, height, error);
        if (text.empty()) return {};
        j["images"][im.name] = std::move(text);
    }
    // JSON is a JavaScript expression; the names are the loader's [a-z0-9-]+.
    return "shadevalViewerData(" + j.dump() + ");\n";
}

std::string viewer_data_script(const std::string& generation, const std::string& scene,
                               const EdgeMasks& masks, const std::vector<ViewerImage>& images,
                               std::string& error) {
    return viewer_data_script(generation, scene, masks.width, masks.height,
                              ViewerMask{&masks, {}, {}, {}}, images, error);
}

}  // namespace shadeval
