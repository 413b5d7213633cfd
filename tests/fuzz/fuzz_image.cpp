// libFuzzer target: the image inputs of `shadeval compare` on any bytes, once as an EXR and
// once as a PNG (OpenImageIO picks the reader from the extension, then checks the magic):
// read_rgb for the two images and read_edge_masks for --mask, as cli_compare.cpp calls them.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include <OpenImageIO/imageio.h>

#include "compare/masks.h"
#include "reference/image_io.h"
#include "tests/fuzz/exr_screen.h"
#include "tests/fuzz/fuzz_input_file.h"

namespace {

void check_image(const std::filesystem::path& path) {
    shadeval::RgbImage img;
    if (read_rgb(path, img).empty()) {
        if (img.width <= 0 || img.height <= 0 ||
            img.rgb.size() != size_t(img.width) * size_t(img.height) * 3)
            std::abort();
    }
    shadeval::EdgeMasks masks;
    if (read_edge_masks(path, masks).empty()) {
        const size_t npix = size_t(masks.width) * size_t(masks.height);
        if (masks.interior.size() != npix || masks.edge.size() != npix) std::abort();
    }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    // OpenImageIO's own worker threads only add nondeterminism to a single-image read.
    OIIO::attribute("threads", 1);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static shadeval::fuzz::InputFile exr(".exr");
    static shadeval::fuzz::InputFile png(".png");
    // OpenImageIO tries every reader when the named one fails, so this applies to both names.
    if (shadeval::fuzz::exr_declares_oversized_attribute(data, size)) return -1;
    check_image(exr.write(data, size));
    check_image(png.write(data, size));
    return 0;
}
