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

void check_rgb(const std::filesystem::path& path) {
    shadeval::RgbImage img;
    if (read_rgb(path, img).empty()) {
        if (img.width <= 0 || img.height <= 0 ||
            img.rgb.size() != size_t(img.width) * size_t(img.height) * 3)
            std::abort();
    }
}

void check_mask(const std::filesystem::path& path) {
    shadeval::EdgeMasks masks;
    if (read_edge_masks(path, masks).empty()) {
        const size_t npix = size_t(masks.width) * size_t(masks.height);
        if (masks.interior.size() != npix || masks.edge.size() != npix) std::abort();
    }
}

// libFuzzer counts any allocation over -rss_limit_mb, and any input slower than -timeout, as
// a finding; a 100-byte header may declare 16384 x 16384 (3 GiB as float RGB, which read_rgb
// rightly accepts: it is the largest render), and under AddressSanitizer a 5000 x 5000 PNG
// takes two minutes to decode. So the fuzzer explores small images only (OpenImageIO 2.4's
// "limits:imagesize_MB" is not checked by its PNG reader); the size limits themselves are
// covered by FuzzRegressionImage in the unit tests.
constexpr int64_t kFuzzMaxPixels = 256 * 256;

bool declares_large_image(const std::filesystem::path& path) {
    auto in = OIIO::ImageInput::open(path.string());
    return in && int64_t(in->spec().width) * in->spec().height * in->spec().depth > kFuzzMaxPixels;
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
    // The mask once, by its usual name: with any other name OpenImageIO ends up trying the
    // same readers (only in another order), and every read of a decodable image costs a
    // 64 MiB conversion buffer that AddressSanitizer poisons (see README.md, "Throughput").
    if (declares_large_image(exr.write(data, size))) return -1;
    check_rgb(exr.path());
    check_mask(exr.path());
    check_rgb(png.write(data, size));
    return 0;
}
