#include "core/image_read.h"

#include <algorithm>
#include <cstddef>
#include <vector>

#include <fmt/format.h>

namespace shadeval {

namespace {

// Native pixels read at a time: small enough that the buffer costs nothing next to the
// image (and AddressSanitizer poisons only this much per chunk), large enough that a big
// render is read in a few hundred calls.
constexpr size_t kChunkBytes = size_t(4) << 20;

// Rows [y0, y1) of the data window (file coordinates), every channel, native layout.
// For tiles, y0 lies on a tile boundary and y1 on the next one or at the image's end,
// as ImageInput::read_tiles requires.
bool read_native_rows(OIIO::ImageInput& in, const OIIO::ImageSpec& spec, int y0, int y1,
                      void* dst) {
    if (spec.tile_width > 0)
        return in.read_tiles(0, 0, spec.x, spec.x + spec.width, y0, y1, spec.z, spec.z + 1, 0,
                             spec.nchannels, OIIO::TypeDesc::UNKNOWN, dst);
    return in.read_scanlines(0, 0, y0, y1, spec.z, 0, spec.nchannels, OIIO::TypeDesc::UNKNOWN, dst);
}

}  // namespace

std::string read_pixels_as(OIIO::ImageInput& in, int nchannels, OIIO::TypeDesc type, void* dst) {
    const OIIO::ImageSpec spec = in.spec();
    // A volume's slices would not fit the caller's width x height buffer.
    if (spec.depth != 1) return fmt::format("expected a 2D image, got a depth of {}", spec.depth);
    const int w = spec.width, h = spec.height;
    auto* out = static_cast<unsigned char*>(dst);
    const size_t out_pixel = type.size() * size_t(nchannels);
    const size_t out_row = out_pixel * size_t(w);

    // OpenImageIO's TIFF reader associates unassociated alpha after converting to the
    // requested type, and only when the requested channels include alpha (or the tile is
    // partial): no native read reproduces that, so such files keep OpenImageIO's own path
    // (and its scratch buffer).
    if (spec.alpha_channel >= 0 && spec.get_int_attribute("tiff:UnassociatedAlpha") != 0 &&
        spec.get_int_attribute("oiio:UnassociatedAlpha") == 0)
        return in.read_image(0, 0, 0, nchannels, type, dst) ? "" : in.geterror();

    // Asking OpenImageIO for the native layout with every channel is what lets it read
    // straight into the buffer (read_native_scanlines / read_native_tiles, no scratch).
    bool native_is_wanted = nchannels == spec.nchannels;
    for (int c = 0; c < spec.nchannels && native_is_wanted; ++c)
        native_is_wanted = spec.channelformat(c) == type;
    if (native_is_wanted)
        return read_native_rows(in, spec, spec.y, spec.y + h, out) ? "" : in.geterror();

    const size_t native_pixel = spec.pixel_bytes(true);
    const size_t native_row = native_pixel * size_t(w);
    int rows = int(std::max<size_t>(1, kChunkBytes / native_row));
    if (spec.tile_width > 0) {
        const int th = std::max(1, spec.tile_height);
        rows = (rows + th - 1) / th * th;
    }
    rows = std::min(rows, h);
    std::vector<unsigned char> chunk(size_t(rows) * native_row);
    for (int y = 0; y < h; y += rows) {
        const int n = std::min(rows, h - y);
        if (!read_native_rows(in, spec, spec.y + y, spec.y + y + n, chunk.data()))
            return in.geterror();
        // Channel runs of one format at a time, as ImageInput::read_scanlines converts files
        // with per-channel formats (a uniform file is one run).
        size_t native_offset = 0;
        for (int c = 0, run = 1; c < nchannels; c += run) {
            const OIIO::TypeDesc from = spec.channelformat(c);
            run = 1;
            while (c + run < nchannels && spec.channelformat(c + run) == from) ++run;
            if (!OIIO::convert_image(
                    run, w, n, 1, chunk.data() + native_offset, from, OIIO::stride_t(native_pixel),
                    OIIO::stride_t(native_row), OIIO::AutoStride,
                    out + size_t(y) * out_row + size_t(c) * type.size(), type,
                    OIIO::stride_t(out_pixel), OIIO::stride_t(out_row), OIIO::AutoStride))
                return fmt::format("cannot convert {} pixels to {}", from.c_str(), type.c_str());
            native_offset += size_t(run) * from.size();
        }
    }
    return {};
}

}  // namespace shadeval
