// libFuzzer target: the image inputs of `shadeval compare` on any bytes, once as an EXR and
// once as a PNG (OpenImageIO picks the reader from the extension): read_rgb for the two
// images and read_edge_masks for --mask, as cli_compare.cpp calls them.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include <OpenImageIO/imageio.h>

#include "compare/masks.h"
#include "core/image_io.h"
#include "tests/fuzz/exr_screen.h"
#include "tests/fuzz/fuzz_input_file.h"
#include "tests/fuzz/png_screen.h"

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
// covered by FuzzRegressionImage (tests/compare/fuzz_regression_test.cpp).
constexpr int64_t kFuzzMaxPixels = 256 * 256;

bool declares_large_image(const std::filesystem::path& path) {
    auto in = OIIO::ImageInput::open(path.string());
    return in && int64_t(in->spec().width) * in->spec().height * in->spec().depth > kFuzzMaxPixels;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    // OpenImageIO's own worker threads only add nondeterminism to a single-image read.
    OIIO::attribute("threads", 1);
    // Bytes go to the EXR and the PNG reader only. When the reader the name picks fails,
    // OpenImageIO would otherwise try every reader it has (LibRaw, DCMTK, libheif, ...):
    // under AddressSanitizer 41 ms per unreadable input, 97% of the run, and formats
    // shadeval does not use (README.md, "Throughput").
    OIIO::attribute("try_all_readers", 0);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static shadeval::fuzz::InputFile exr(".exr");
    static shadeval::fuzz::InputFile png(".png");
    // Third-party allocations at a header's word (exr_screen.h, png_screen.h).
    if (shadeval::fuzz::exr_declares_oversized_attribute(data, size) ||
        shadeval::fuzz::exr_declares_large_data_window(data, size, kFuzzMaxPixels) ||
        shadeval::fuzz::png_declares_oversized_chunk(data, size))
        return -1;
    // Each name reaches one reader (try_all_readers is off): the EXR reader, then the PNG
    // reader, each for an image and for the --mask.
    const auto& as_exr = exr.write(data, size);
    const auto& as_png = png.write(data, size);
    if (declares_large_image(as_exr) || declares_large_image(as_png)) return -1;
    check_rgb(as_exr);
    check_mask(as_exr);
    check_rgb(as_png);
    check_mask(as_png);
    return 0;
}
