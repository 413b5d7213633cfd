#include "core/image_io.h"

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <system_error>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <fmt/format.h>
#include <sys/stat.h>

#include "core/atomic_files.h"
#include "core/image_read.h"
#include "core/limits.h"

namespace shadeval {

namespace fs = std::filesystem;
using atomic_files::AtomicBatch;
using atomic_files::create_problem;
using atomic_files::system_reason;
using atomic_files::write_new_file;

fs::path aux_path_for(const fs::path& exr) {
    fs::path p = exr;
    p.replace_extension();
    p += ".aux.exr";
    return p;
}

namespace {

// Whether the file starts with the magic of a binary PNM or PFM raster (P5, P6, PF, Pf),
// whose size the header fixes.
bool binary_pnm_magic(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    char m[2] = {0, 0};
    in.read(m, 2);
    return in && m[0] == 'P' && (m[1] == '5' || m[1] == '6' || m[1] == 'F' || m[1] == 'f');
}

// A write failure's reason, never empty: the writer's own message, else OpenImageIO's global
// one, else the system's errno text, else a plain statement that none was given.
std::string write_reason(std::string writer_error, int saved_errno) {
    if (writer_error.empty()) writer_error = OIIO::geterror();
    if (writer_error.empty() && saved_errno != 0) writer_error = std::strerror(saved_errno);
    if (writer_error.empty()) writer_error = "the image library gave no reason";
    return writer_error;
}

// Writes to `tmp`; errors name `shown`, the file the caller asked for.
std::string write_pixels(const fs::path& tmp, const fs::path& shown, const OIIO::ImageSpec& spec,
                         const void* data) {
    if (auto e = create_problem(tmp, shown, "image"); !e.empty()) return e;
    auto out = OIIO::ImageOutput::create(tmp.string());
    if (!out)
        return fmt::format("{}: cannot create an image writer: {}", shown.string(),
                           OIIO::geterror());
    errno = 0;
    if (!out->open(tmp.string(), spec) || !out->write_image(spec.format, data) || !out->close()) {
        const int saved = errno;
        const std::string why = write_reason(out->geterror(), saved);
        const std::string sys = system_reason(saved);
        return fmt::format("{}: cannot write the image{}: {}", shown.string(),
                           why == std::strerror(saved) ? "" : sys, why);
    }
    return {};
}

// sRGB-encoded 8-bit preview of linear RGB (clipped to [0, 1] by the encoding).
std::string write_png(const fs::path& tmp, const fs::path& shown, int width, int height,
                      const float* rgb) {
    if (auto e = create_problem(tmp, shown, "preview"); !e.empty()) return e;
    OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::FLOAT);
    OIIO::ImageBuf linear(spec, const_cast<float*>(rgb));
    OIIO::ImageBuf srgb = OIIO::ImageBufAlgo::colorconvert(linear, "linear", "sRGB");
    if (srgb.has_error())
        return fmt::format("{}: sRGB conversion failed: {}", shown.string(), srgb.geterror());
    srgb.set_write_format(OIIO::TypeDesc::UINT8);
    // Encoded in memory, then written by write_new_file, which checks every write(): the PNG
    // writer does not see a failed fwrite, and a preview cut short by a full disk or a file
    // size limit was left truncated with no error at all.
    std::vector<unsigned char> bytes;
    OIIO::Filesystem::IOVecOutput memory(bytes);
    srgb.set_write_ioproxy(&memory);
    errno = 0;
    if (!srgb.write(tmp.string(), OIIO::TypeUnknown, "png")) {
        const int saved = errno;
        return fmt::format("{}: cannot write the preview: {}", shown.string(),
                           write_reason(srgb.geterror(), saved));
    }
    return write_new_file(tmp, shown,
                          std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace

std::string write_render(const RgbImage& img, const AuxImage& aux, const WriteRequest& req) {
    AtomicBatch batch;
    {
        OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::FLOAT);
        spec.channelnames = {"R", "G", "B"};
        spec.attribute("compression", "zip");
        if (auto e = write_pixels(batch.add(req.exr), req.exr, spec, img.rgb.data()); !e.empty())
            return e;
    }
    if (req.aux) {
        if (aux.width != img.width || aux.height != img.height)
            return fmt::format("{}: the aux image is {}x{}, the image {}x{}",
                               aux_path_for(req.exr).string(), aux.width, aux.height, img.width,
                               img.height);
        const int nc = aux.shadow_channels;
        const bool has_mixed = !aux.mixed.empty();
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
            d[0] = aux.id[p];
            d[1] = aux.face[p];
            for (int c = 0; c < nc; ++c) d[2 + c] = aux.shadow[p * size_t(nc) + size_t(c)];
            if (has_mixed) d[2 + nc] = aux.mixed[p];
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

std::string check_image_file(const fs::path& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0)
        return fmt::format("{}: cannot read the image: {}", path.string(), std::strerror(errno));
    if (S_ISREG(st.st_mode)) return {};
    const char* what = S_ISDIR(st.st_mode)    ? "a folder"
                       : S_ISFIFO(st.st_mode) ? "a FIFO"
                       : S_ISCHR(st.st_mode)  ? "a character device"
                       : S_ISBLK(st.st_mode)  ? "a block device"
                       : S_ISSOCK(st.st_mode) ? "a socket"
                                              : "not a regular file";
    return fmt::format("{}: cannot read the image: it is {}; expected a regular file",
                       path.string(), what);
}

std::string read_rgb(const fs::path& path, RgbImage& out) {
    if (auto e = check_image_file(path); !e.empty()) return e;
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
    if (int64_t(spec.width) * spec.height > kMaxPixels)
        return fmt::format(
            "{}: the image is {} x {} = {} pixels, over the limit of {} (e.g. 4096 "
            "x 4096)",
            path.string(), spec.width, spec.height, int64_t(spec.width) * spec.height, kMaxPixels);
    // The first three channels are compared as R, G, B: an image of other channels (X, Y, Z;
    // depth) or of several parts would compare something else, and pass.
    for (int c = 0; c < 3; ++c) {
        const std::string name = spec.channel_name(c);
        const size_t dot = name.rfind('.');
        const std::string last = dot == std::string::npos ? name : name.substr(dot + 1);
        if (last.size() != 1 || std::toupper(static_cast<unsigned char>(last[0])) != "RGB"[c])
            return fmt::format("{}: channel {} is '{}'; expected R, G and B as the first three",
                               path.string(), c + 1, name);
    }
    if (spec.deep) return fmt::format("{}: a deep image; expected flat R, G, B", path.string());
    if (in->seek_subimage(1, 0))
        return fmt::format("{}: holds more than one image (parts or subimages); expected one",
                           path.string());
    if (!in->seek_subimage(0, 0))
        return fmt::format("{}: cannot read the image: {}", path.string(), in->geterror());
    // OpenImageIO's PNM reader (PFM too) fills what a truncated binary file lacks instead of
    // failing: its raster must be all there (P5, P6, PF, Pf: width x height x channels
    // values of the header's type).
    if (std::string(in->format_name()) == "pnm" && binary_pnm_magic(path)) {
        std::error_code ec;
        const auto bytes = fs::file_size(path, ec);
        const uint64_t need = uint64_t(spec.width) * uint64_t(spec.height) *
                              uint64_t(spec.nchannels) * uint64_t(spec.format.size());
        if (ec || bytes < need)
            return fmt::format("{}: truncated: {} bytes, the header's {}x{}x{} floats need {}",
                               path.string(), ec ? 0 : uint64_t(bytes), spec.width, spec.height,
                               spec.nchannels, need);
    }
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
