#include "reference/image_io.h"

#include <atomic>
#include <cstdio>
#include <fstream>
#include <system_error>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <fmt/format.h>
#include <unistd.h>

#include "reference/image_read.h"

namespace shadeval {

namespace fs = std::filesystem;

fs::path aux_path_for(const fs::path& exr) {
    fs::path p = exr;
    p.replace_extension();
    p += ".aux.exr";
    return p;
}

namespace {

// A sibling temporary name with the same extension (OpenImageIO picks the format from it).
fs::path temp_name(const fs::path& target) {
    static std::atomic<unsigned> counter{0};
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    return dir / fmt::format(".{}.tmp{}-{}{}", target.stem().string(), ::getpid(), counter++,
                             target.extension().string());
}

// Writes to `tmp`; errors name `shown`, the file the caller asked for.
std::string write_pixels(const fs::path& tmp, const fs::path& shown, const OIIO::ImageSpec& spec,
                         const void* data) {
    auto out = OIIO::ImageOutput::create(tmp.string());
    if (!out)
        return fmt::format("{}: cannot create an image writer: {}", shown.string(),
                           OIIO::geterror());
    if (!out->open(tmp.string(), spec) || !out->write_image(spec.format, data) || !out->close()) {
        std::string e = out->geterror();
        return fmt::format("{}: cannot write the image: {}", shown.string(), e);
    }
    return {};
}

// Writes every (temp, final) pair, then renames them all; cleans up on any failure.
class AtomicBatch {
  public:
    ~AtomicBatch() {
        std::error_code ec;
        for (auto& [tmp, final] : files_) fs::remove(tmp, ec);
    }
    fs::path add(const fs::path& final) {
        files_.emplace_back(temp_name(final), final);
        return files_.back().first;
    }
    std::string commit() {
        for (auto& [tmp, final] : files_) {
            std::error_code ec;
            fs::rename(tmp, final, ec);
            if (ec)
                return fmt::format("{}: cannot move the finished file into place: {}",
                                   final.string(), ec.message());
        }
        files_.clear();
        return {};
    }

  private:
    std::vector<std::pair<fs::path, fs::path>> files_;
};

// sRGB-encoded 8-bit preview of linear RGB (clipped to [0, 1] by the encoding).
std::string write_png(const fs::path& tmp, const fs::path& shown, int width, int height,
                      const float* rgb) {
    OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::FLOAT);
    OIIO::ImageBuf linear(spec, const_cast<float*>(rgb));
    OIIO::ImageBuf srgb = OIIO::ImageBufAlgo::colorconvert(linear, "linear", "sRGB");
    if (srgb.has_error())
        return fmt::format("{}: sRGB conversion failed: {}", shown.string(), srgb.geterror());
    srgb.set_write_format(OIIO::TypeDesc::UINT8);
    if (!srgb.write(tmp.string()))
        return fmt::format("{}: cannot write the preview: {}", shown.string(), srgb.geterror());
    return {};
}

}  // namespace

std::string write_render(const RenderResult& img, const WriteRequest& req) {
    AtomicBatch batch;
    {
        OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::FLOAT);
        spec.channelnames = {"R", "G", "B"};
        spec.attribute("compression", "zip");
        if (auto e = write_pixels(batch.add(req.exr), req.exr, spec, img.rgb.data()); !e.empty())
            return e;
    }
    if (req.aux) {
        const int nc = img.shadow_channels;
        const bool has_mixed = !img.mixed.empty();
        const int channels = 2 + nc + (has_mixed ? 1 : 0);
        OIIO::ImageSpec spec(img.width, img.height, channels, OIIO::TypeDesc::UINT);
        spec.channelnames = {"id", "face"};
        for (int c = 0; c < nc; ++c) spec.channelnames.push_back(fmt::format("shadow{}", c));
        if (has_mixed) spec.channelnames.push_back("mixed");
        spec.attribute("compression", "zip");
        const size_t npix = size_t(img.width) * size_t(img.height);
        std::vector<uint32_t> data(npix * size_t(channels));
        for (size_t p = 0; p < npix; ++p) {
            uint32_t* d = &data[p * size_t(channels)];
            d[0] = img.id[p];
            d[1] = img.face[p];
            for (int c = 0; c < nc; ++c) d[2 + c] = img.shadow[p * size_t(nc) + size_t(c)];
            if (has_mixed) d[2 + nc] = img.mixed[p];
        }
        if (auto e = write_pixels(batch.add(aux_path_for(req.exr)), aux_path_for(req.exr), spec,
                                  data.data());
            !e.empty())
            return e;
    }
    if (!req.png_preview.empty())
        if (auto e = write_png(batch.add(req.png_preview), req.png_preview, img.width, img.height,
                               img.rgb.data());
            !e.empty())
            return e;
    return batch.commit();
}

std::string write_png_preview(const fs::path& path, const RgbImage& image) {
    AtomicBatch batch;
    if (auto e = write_png(batch.add(path), path, image.width, image.height, image.rgb.data());
        !e.empty())
        return e;
    return batch.commit();
}

std::string write_text_atomically(const fs::path& path, const std::string& text) {
    AtomicBatch batch;
    {
        std::ofstream out(batch.add(path), std::ios::binary);
        out << text;
        if (!out.flush()) return fmt::format("{}: cannot write the file", path.string());
    }
    return batch.commit();
}

std::string read_rgb(const fs::path& path, RgbImage& out) {
    auto in = OIIO::ImageInput::open(path.string());
    if (!in) return fmt::format("{}: cannot read the image: {}", path.string(), OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.nchannels < 3)
        return fmt::format("{}: expected at least 3 channels (R, G, B), got {}", path.string(),
                           spec.nchannels);
    // The header's size is allocated below: a few bytes must not ask for gigabytes.
    if (spec.width < 1 || spec.height < 1 || spec.width > kMaxImageSide ||
        spec.height > kMaxImageSide)
        return fmt::format("{}: the image is {}x{}; expected 1 to {} pixels a side", path.string(),
                           spec.width, spec.height, kMaxImageSide);
    out.width = spec.width;
    out.height = spec.height;
    out.rgb.assign(size_t(spec.width) * size_t(spec.height) * 3, 0.0f);
    if (auto e = read_pixels_as(*in, 3, OIIO::TypeDesc::FLOAT, out.rgb.data()); !e.empty())
        return fmt::format("{}: cannot read the pixels: {}", path.string(), e);
    return {};
}

std::string write_rgb_exr(const fs::path& path, const RgbImage& image) {
    AtomicBatch batch;
    OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::FLOAT);
    spec.channelnames = {"R", "G", "B"};
    spec.attribute("compression", "zip");
    if (auto e = write_pixels(batch.add(path), path, spec, image.rgb.data()); !e.empty()) return e;
    return batch.commit();
}

}  // namespace shadeval
