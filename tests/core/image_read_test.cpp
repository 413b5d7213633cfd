// read_pixels_as (and read_rgb and read_edge_masks through it) must give exactly what
// OpenImageIO's own ImageInput::read_image conversion gives, which is what they called
// before: each case writes an image with OpenImageIO, then compares the two reads bit for
// bit. The cases cover the native types of the files shadeval reads (float, half, uint8,
// uint16, and the aux image's uint32), more channels than asked for, per-channel formats,
// tiles with partial edge tiles, a data window off the origin, and images of several chunks.
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include "compare/masks.h"
#include "core/image_io.h"
#include "core/image_read.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;
using OIIO::TypeDesc;

struct Case {
    std::string name;  // file name, extension included (picks the writer)
    int width, height;
    std::vector<TypeDesc> formats;  // one per channel
    int tile = 0;                   // square tiles of this side; 0: scanlines
    int x = 0, y = 0;               // data window origin
    bool unassociated_alpha = false;
};

class TempDir {
  public:
    TempDir() {
        char tmpl[] = "/tmp/shadeval-imgread-XXXXXX";
        if (::mkdtemp(tmpl)) path_ = tmpl;
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path_, ec);
    }
    const fs::path& path() const { return path_; }

  private:
    fs::path path_;
};

// Random native values over each type's whole range (finite for half and float, denormals
// included), so every conversion step is exercised, not just 0 and 1.
void fill_native(unsigned char* p, TypeDesc t, std::mt19937& rng) {
    std::uniform_int_distribution<uint32_t> bits;
    if (t == TypeDesc::UINT8) {
        *p = uint8_t(bits(rng));
    } else if (t == TypeDesc::UINT16) {
        const uint16_t v = uint16_t(bits(rng));
        std::memcpy(p, &v, 2);
    } else if (t == TypeDesc::UINT) {
        const uint32_t v = bits(rng);
        std::memcpy(p, &v, 4);
    } else if (t == TypeDesc::HALF) {
        uint16_t v = uint16_t(bits(rng));
        if ((v & 0x7c00) == 0x7c00) v = uint16_t(v & ~0x4000);  // no Inf or NaN
        std::memcpy(p, &v, 2);
    } else {
        ASSERT_EQ(t, TypeDesc::FLOAT);
        uint32_t v = bits(rng);
        if ((v & 0x7f800000u) == 0x7f800000u) v &= ~0x40000000u;
        std::memcpy(p, &v, 4);
    }
}

OIIO::ImageSpec spec_of(const Case& c) {
    OIIO::ImageSpec spec(c.width, c.height, int(c.formats.size()), c.formats[0]);
    bool mixed = false;
    for (TypeDesc f : c.formats) mixed = mixed || f != c.formats[0];
    if (mixed) spec.channelformats = c.formats;
    spec.x = spec.full_x = c.x;
    spec.y = spec.full_y = c.y;
    if (c.tile) spec.tile_width = spec.tile_height = c.tile;
    if (c.unassociated_alpha) spec.attribute("oiio:UnassociatedAlpha", 1);
    return spec;
}

// Writes the case's image; returns its path ("" and a test failure when it cannot).
fs::path write_case(const fs::path& dir, const Case& c, unsigned seed) {
    const OIIO::ImageSpec spec = spec_of(c);
    std::vector<unsigned char> data(spec.image_bytes(true));
    std::mt19937 rng(seed);
    for (size_t p = 0; p < spec.image_pixels(); ++p) {
        unsigned char* px = data.data() + p * spec.pixel_bytes(true);
        for (int ch = 0; ch < spec.nchannels; ++ch) {
            fill_native(px, spec.channelformat(ch), rng);
            px += spec.channelformat(ch).size();
        }
    }
    const fs::path path = dir / c.name;
    auto out = OIIO::ImageOutput::create(path.string());
    EXPECT_TRUE(out) << OIIO::geterror();
    if (!out) return {};
    const bool ok = out->open(path.string(), spec) &&
                    out->write_image(TypeDesc::UNKNOWN, data.data()) && out->close();
    EXPECT_TRUE(ok) << path << ": " << out->geterror();
    return ok ? path : fs::path();
}

enum class Reader { Oiio, Ours };

// The first nchannels of `path` as `type`: through OpenImageIO's own conversion (as
// read_rgb and read_edge_masks did it), or through read_pixels_as.
std::vector<unsigned char> read_as(Reader reader, const fs::path& path, int nchannels,
                                   TypeDesc type) {
    auto in = OIIO::ImageInput::open(path.string());
    EXPECT_TRUE(in) << OIIO::geterror();
    if (!in) return {};
    const OIIO::ImageSpec& spec = in->spec();
    std::vector<unsigned char> v(size_t(spec.width) * size_t(spec.height) * size_t(nchannels) *
                                 type.size());
    if (reader == Reader::Oiio)
        EXPECT_TRUE(in->read_image(0, 0, 0, nchannels, type, v.data())) << in->geterror();
    else
        EXPECT_EQ(read_pixels_as(*in, nchannels, type, v.data()), "");
    return v;
}

// The index of the first differing byte, or -1.
long first_difference(const std::vector<unsigned char>& a, const std::vector<unsigned char>& b) {
    if (a.size() != b.size()) return 0;
    for (size_t i = 0; i < a.size(); ++i)
        if (a[i] != b[i]) return long(i);
    return -1;
}

const TypeDesc F = TypeDesc::FLOAT, H = TypeDesc::HALF, U8 = TypeDesc::UINT8,
               U16 = TypeDesc::UINT16, U32 = TypeDesc::UINT;

// Sides of 37 x 23 leave a SIMD tail in every row and partial 16 x 16 tiles.
const std::vector<Case> kCases = {
    {"float-rgb.exr", 37, 23, {F, F, F}},
    {"float-rgba.exr", 37, 23, {F, F, F, F}},
    {"half-rgb.exr", 37, 23, {H, H, H}},
    {"half-rgba-tiled.exr", 37, 23, {H, H, H, H}, 16, 5, -3},
    {"half-rgb-uint-id.exr", 37, 23, {H, H, H, U32}},
    {"mixed-tiled.exr", 37, 23, {F, H, F, U32, H}, 16},
    {"uint-aux.exr", 37, 23, {U32, U32, U32, U32}},
    {"rgb8.png", 37, 23, {U8, U8, U8}},
    {"rgba8.png", 37, 23, {U8, U8, U8, U8}},
    {"rgb16.png", 37, 23, {U16, U16, U16}},
    {"rgba16.png", 37, 23, {U16, U16, U16, U16}},
    {"rgba8-tiled.tif", 37, 23, {U8, U8, U8, U8}, 16},
    {"rgb16.tif", 37, 23, {U16, U16, U16}},
    {"float-rgba.tif", 37, 23, {F, F, F, F}},
    // OpenImageIO's TIFF reader associates such alpha after converting (see read_pixels_as).
    {"rgba8-unassociated.tif", 37, 23, {U8, U8, U8, U8}, 0, 0, 0, true},
    {"rgba16-unassociated-tiled.tif", 37, 23, {U16, U16, U16, U16}, 16, 0, 0, true},
    // Over read_pixels_as's 4 MiB chunk: two chunks, the second partial.
    {"big-half-rgba-tiled.exr", 1000, 700, {H, H, H, H}, 64},
    {"big-rgba16.png", 700, 1000, {U16, U16, U16, U16}},
};

TEST(ImageRead, BitIdenticalToOpenImageIOsConversion) {
    TempDir dir;
    ASSERT_FALSE(dir.path().empty());
    const unsigned seed = 20261214;
    for (const Case& c : kCases) {
        SCOPED_TRACE(c.name + ", seed " + std::to_string(seed));
        const fs::path path = write_case(dir.path(), c, seed);
        ASSERT_FALSE(path.empty());
        const int n = int(c.formats.size());
        // read_rgb's request, read_edge_masks's, and every channel as float.
        for (auto [nch, type] : {std::pair{3, F}, std::pair{n, U32}, std::pair{n, F}}) {
            SCOPED_TRACE(std::to_string(nch) + " channels as " + type.c_str());
            const auto expected = read_as(Reader::Oiio, path, nch, type);
            const auto got = read_as(Reader::Ours, path, nch, type);
            ASSERT_EQ(got.size(), size_t(c.width) * size_t(c.height) * size_t(nch) * type.size());
            EXPECT_EQ(first_difference(expected, got), -1);
            // Not all zeros: the comparison saw real pixels.
            EXPECT_NE(std::count(got.begin(), got.end(), 0), long(got.size()));
        }
        RgbImage rgb;
        ASSERT_EQ(read_rgb(path, rgb), "");
        const auto expected = read_as(Reader::Oiio, path, 3, F);
        ASSERT_EQ(rgb.rgb.size() * sizeof(float), expected.size());
        EXPECT_EQ(std::memcmp(rgb.rgb.data(), expected.data(), expected.size()), 0);
    }
}

TEST(ImageRead, AuxImageMasksMatchTheRenderedOnes) {
    // An aux image as write_render makes it (uint32 id, face, shadow0, mixed) through
    // read_edge_masks: the native-type shortcut (no conversion at all).
    RgbImage r;
    AuxImage a;
    r.width = a.width = 9;
    r.height = a.height = 7;
    a.shadow_channels = 1;
    const size_t npix = size_t(r.width * r.height);
    r.rgb.assign(npix * 3, 0.5f);
    a.id.assign(npix, 1);
    a.face.assign(npix, 0);
    a.shadow.assign(npix, 0);
    a.mixed.assign(npix, 0);
    for (size_t p = 0; p < npix; ++p) a.id[p] = p % size_t(r.width) < 4 ? 1 : 2;
    a.mixed[size_t(3 * r.width + 6)] = 1;
    TempDir dir;
    const fs::path exr = dir.path() / "a.exr";
    ASSERT_EQ(write_render(r, a, {exr, true, {}}), "");
    EdgeMasks m;
    ASSERT_EQ(read_edge_masks(aux_path_for(exr), m), "");
    const EdgeMasks expected = edge_masks(a);
    EXPECT_EQ(m.interior, expected.interior);
    EXPECT_EQ(m.edge, expected.edge);
    // Columns 3 and 4 touch the id boundary; (6, 3) is mixed; so on row 3 only x = 1, 2, 5, 7
    // are interior.
    std::vector<unsigned char> row3(m.interior.begin() + 3 * r.width,
                                    m.interior.begin() + 4 * r.width);
    EXPECT_EQ(row3, (std::vector<unsigned char>{0, 1, 1, 0, 0, 1, 0, 1, 0}));
}

}  // namespace
}  // namespace shadeval
