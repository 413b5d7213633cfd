// Reading an open image's pixels as one pixel type, for read_rgb and read_edge_masks.
//
// OpenImageIO 2.4 converts a scanline image through a scratch buffer of about 64 MiB
// whatever the image size (ImageInput::read_scanlines, "Split into reasonable chunks"); this
// reads the file's native pixels in chunks sized to the image and converts them with
// OpenImageIO's own convert_image, so the values are bit-identical to its read_image.
#pragma once

#include <string>

#include <OpenImageIO/imageio.h>

namespace shadeval {

// Channels [0, nchannels) of subimage 0, MIP level 0 of `in` (which must be positioned
// there, as after ImageInput::open), converted to `type` and stored interleaved without
// padding: width x height pixels of `nchannels` values of `type` at `dst`, the first row the
// top of the data window. Handles scanline and tiled files, and files with per-channel
// formats. The caller checks the header's size first and allocates `dst`; the extra memory
// used here is a few MiB at most. A volume (depth > 1) is refused. Requires
// 1 <= nchannels <= in.spec().nchannels. Returns "" or the reason (OpenImageIO's error).
std::string read_pixels_as(OIIO::ImageInput& in, int nchannels, OIIO::TypeDesc type, void* dst);

}  // namespace shadeval
