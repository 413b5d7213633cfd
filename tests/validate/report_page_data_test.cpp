// The report page's data (validate/report_data.h) and HTML (validate/report.h): float32 values
// come back from the viewer's PNG bit for bit, the mask classes, the script the page loads,
// and the page's matrix (failures first, data attributes the filters read, report.json
// embedded so that no text of a scene can close its script element).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "core/hash.h"
#include "core/image_io.h"
#include "core/image_io.h"
#include "exporters/blender/blender_export.h"
#include "validate/report.h"
#include "validate/report_data.h"

namespace shadeval {
namespace {

namespace fs = std::filesystem;

// Reads PNG bytes back with OpenImageIO (as the browser would: 8-bit values, no conversion).
std::vector<unsigned char> decode_png(const std::string& bytes, int& w, int& h, int& channels) {
    char tmpl[] = "/tmp/shadeval-report-data-XXXXXX.png";
    const int fd = ::mkstemps(tmpl, 4);
    EXPECT_GE(fd, 0);
    EXPECT_EQ(::write(fd, bytes.data(), bytes.size()), ssize_t(bytes.size()));
    ::close(fd);
    auto in = OIIO::ImageInput::open(tmpl);
    EXPECT_TRUE(in) << OIIO::geterror();
    std::vector<unsigned char> px;
    if (in) {
        const OIIO::ImageSpec& spec = in->spec();
        w = spec.width;
        h = spec.height;
        channels = spec.nchannels;
        px.resize(size_t(w) * size_t(h) * size_t(channels));
        EXPECT_TRUE(in->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, px.data()));
    }
    fs::remove(tmpl);
    return px;
}

uint32_t bits(float f) {
    uint32_t b;
    std::memcpy(&b, &f, 4);
    return b;
}

RgbImage awkward_image() {
    RgbImage im;
    im.width = 5;
    im.height = 3;
    const float inf = std::numeric_limits<float>::infinity();
    const std::vector<float> special = {
        0.0f,    -0.0f, 1.0f, 0.5f,          1e-30f,       1e-40f /* denormal */,
        3.4e38f, inf,   -inf, std::nanf(""), 0.123456789f, -2.5f};
    for (int i = 0; i < im.width * im.height * 3; ++i)
        im.rgb.push_back(i < int(special.size()) ? special[size_t(i)] : 0.01f * float(i) + 1e-7f);
    return im;
}

TEST(ReportData, FloatPngHoldsEveryBitOfEveryValue) {
    const RgbImage im = awkward_image();
    std::string error;
    const std::string png = float_png(im, error);
    ASSERT_TRUE(error.empty()) << error;
    int w = 0, h = 0, c = 0;
    const std::vector<unsigned char> px = decode_png(png, w, h, c);
    ASSERT_EQ(w, im.width);
    ASSERT_EQ(h, 4 * im.height);  // four byte planes
    ASSERT_EQ(c, 3);
    const size_t n = size_t(im.width) * size_t(im.height) * 3;
    for (size_t i = 0; i < n; ++i) {
        uint32_t b = 0;
        for (size_t plane = 0; plane < 4; ++plane) b |= uint32_t(px[plane * n + i]) << (8 * plane);
        EXPECT_EQ(b, bits(im.rgb[i])) << "value " << i << " = " << im.rgb[i];
    }
}

TEST(ReportData, MaskClassesAreInteriorOneEdgeTwo) {
    EdgeMasks m;
    m.width = 3;
    m.height = 2;
    m.interior = {1, 0, 1, 0, 0, 1};
    m.edge = {0, 1, 0, 1, 1, 0};
    std::string error;
    int w = 0, h = 0, c = 0;
    const std::vector<unsigned char> px = decode_png(mask_png(m, error), w, h, c);
    ASSERT_TRUE(error.empty()) << error;
    ASSERT_EQ(c, 1);
    EXPECT_EQ(px, (std::vector<unsigned char>{1, 2, 1, 2, 2, 1}));
}

TEST(ReportData, ScriptCarriesGenerationMaskAndImages) {
    const RgbImage a = awkward_image();
    RgbImage b = a;
    b.rgb[0] = 7.0f;
    EdgeMasks m;
    m.width = a.width;
    m.height = a.height;
    m.interior.assign(size_t(a.width * a.height), 1);
    m.edge.assign(size_t(a.width * a.height), 0);
    std::string error;
    const std::string js = viewer_data_script(
        "123-45", "ball", m, {{"reference", &a, {}, {}, {}}, {"povray", &b, {}, {}, {}}}, error);
    ASSERT_TRUE(error.empty()) << error;
    const std::string head = "shadevalViewerData(", tail = ");\n";
    ASSERT_EQ(js.compare(0, head.size(), head), 0);
    ASSERT_EQ(js.compare(js.size() - tail.size(), tail.size(), tail), 0);
    const auto j =
        nlohmann::json::parse(js.substr(head.size(), js.size() - head.size() - tail.size()));
    EXPECT_EQ(j["generation"], "123-45");
    EXPECT_EQ(j["scene"], "ball");
    EXPECT_EQ(j["width"], 5);
    EXPECT_EQ(j["height"], 3);
    std::string e2;
    EXPECT_EQ(blender::base64_decode(j["images"]["povray"].get<std::string>()), float_png(b, e2));
    EXPECT_NE(j["images"]["povray"], j["images"]["reference"]);
    // An image of another size is refused, naming it.
    RgbImage small;
    small.width = 2;
    small.height = 2;
    small.rgb.assign(12, 0.0f);
    EXPECT_TRUE(
        viewer_data_script("g", "ball", m, {{"blender", &small, {}, {}, {}}}, error).empty());
    EXPECT_NE(error.find("blender"), std::string::npos) << error;
}

TEST(ReportData, EncodedImagesAreCachedAndATamperedEntryIsEncodedAgain) {
    char tmpl[] = "/tmp/shadeval-viewer-cache-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const fs::path dir = tmpl;
    const RgbImage im = awkward_image();
    std::string error;
    const std::string fresh = float_png_base64(im, {}, error);
    ASSERT_FALSE(fresh.empty()) << error;
    EXPECT_EQ(float_png_base64(im, dir, error), fresh);  // encoded and stored
    std::vector<fs::path> entries;
    for (const auto& e : fs::directory_iterator(dir)) entries.push_back(e.path());
    ASSERT_EQ(entries.size(), 1u);
    EXPECT_EQ(entries[0].filename().string().rfind("viewer-", 0), 0u);
    // A stored entry is what the next call returns: replace its text (and its check line) by
    // a marker to see that it is read...
    std::string marker = "QUFB";
    {
        Hash h;
        h.add(marker);
        std::ofstream(entries[0], std::ios::trunc) << h.hex() << "\n" << marker;
    }
    EXPECT_EQ(float_png_base64(im, dir, error), marker);
    // ... and a text that does not match its check line is not: encoded again.
    std::ofstream(entries[0], std::ios::trunc) << "0000000000000000\n" << marker;
    EXPECT_EQ(float_png_base64(im, dir, error), fresh);
    // Another image has another entry.
    RgbImage other = im;
    other.rgb[3] = 42.0f;
    EXPECT_NE(float_png_base64(other, dir, error), fresh);
    fs::remove_all(dir);
}

// A warm run decodes no image: an image given by its file's content hash (pixels not given)
// is read from the file on a cache miss only; on a hit the file is not needed at all. The
// mask likewise, from the aux file by its hash.
TEST(ReportData, ImagesKeyedByFileHashAreReadOnlyOnAMiss) {
    char tmpl[] = "/tmp/shadeval-viewer-file-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const fs::path dir = tmpl;
    const RgbImage im = awkward_image();
    ASSERT_EQ(write_rgb_exr(dir / "image.exr", im), "");
    EdgeMasks m;
    m.width = im.width;
    m.height = im.height;
    m.interior.assign(size_t(im.width * im.height), 1);
    m.edge.assign(size_t(im.width * im.height), 0);
    std::string error;
    const std::string direct =
        viewer_data_script("g", "ball", m, {{"povray", &im, {}, {}, {}}}, error);
    ASSERT_FALSE(direct.empty()) << error;
    const ViewerMask mask{&m, dir, "aux-hash-1", dir / "missing.aux.exr"};
    const std::vector<ViewerImage> by_file = {
        {"povray", nullptr, dir, "exr-hash-1", dir / "image.exr"}};
    const std::string cold =
        viewer_data_script("g", "ball", im.width, im.height, mask, by_file, error);
    EXPECT_EQ(cold, direct) << error;  // read from the file, encoded, stored
    fs::remove(dir / "image.exr");
    const ViewerMask no_masks{nullptr, dir, "aux-hash-1", dir / "missing.aux.exr"};
    EXPECT_EQ(viewer_data_script("g", "ball", im.width, im.height, no_masks, by_file, error),
              direct)
        << error;  // both from the cache: neither file exists now
    // Another file hash misses, and the file is gone: an error naming the image.
    const std::vector<ViewerImage> other = {
        {"povray", nullptr, dir, "exr-hash-2", dir / "image.exr"}};
    EXPECT_EQ(viewer_data_script("g", "ball", im.width, im.height, no_masks, other, error), "");
    EXPECT_NE(error.find("povray"), std::string::npos) << error;
    fs::remove_all(dir);
}

RendererResult result(const std::string& renderer, const std::string& status) {
    RendererResult r;
    r.renderer = renderer;
    r.status = status;
    r.reason = status + " reason";
    r.image = "img/x-" + renderer + ".png";
    return r;
}

TEST(ReportPage, MatrixPutsFailuresFirstAndEmbedsTheReportSafely) {
    SceneReport passing, failing;
    passing.name = "aaa-passing";
    passing.description = "all fine";
    passing.results = {result("reference", "pass"), result("povray", "pass")};
    failing.name = "zzz-failing";
    failing.description = "closes </script><script>window.pwned=1</script> nothing";
    failing.results = {result("reference", "pass"), result("povray", "fail")};
    failing.results[1].gate = {{"tolerance", 1e-4}, {"relative", true}, {"description", "d"}};
    failing.results[1].translation = {{"renderer", "povray"},
                                      {"materials", nlohmann::json::array()}};
    const std::vector<SceneReport> scenes = {passing, failing};
    const nlohmann::json report = report_json(scenes, {{"generation", "g-1"}});
    EXPECT_EQ(report["scenes"][1]["results"][1]["gate"]["tolerance"], 1e-4);
    EXPECT_EQ(report["scenes"][1]["results"][1]["translation"]["renderer"], "povray");
    const std::string html = report_html(scenes, report);
    const size_t fail_row = html.find("<tr class=row data-scene=\"zzz-failing\"");
    const size_t pass_row = html.find("<tr class=row data-scene=\"aaa-passing\"");
    ASSERT_NE(fail_row, std::string::npos);
    ASSERT_NE(pass_row, std::string::npos);
    EXPECT_LT(fail_row, pass_row);  // failures first, whatever the input order
    EXPECT_NE(html.find("data-renderer=\"povray\" data-status=\"fail\""), std::string::npos);
    EXPECT_NE(html.find("<meta name=shadeval-generation content=\"g-1\">"), std::string::npos);
    // The description reaches the page escaped in HTML and as \u003c inside the JSON.
    EXPECT_EQ(html.find("<script>window.pwned"), std::string::npos);
    const size_t json_at = html.find("<script type=\"application/json\" id=shadeval-report>");
    ASSERT_NE(json_at, std::string::npos);
    const size_t json_end = html.find("</script>", json_at);
    const std::string embedded = html.substr(json_at + 51, json_end - (json_at + 51));
    EXPECT_EQ(nlohmann::json::parse(embedded), report);
}

TEST(ReportPage, StressSummaryNamesAFailingBoundAndLinksThePage) {
    const nlohmann::json stress = {
        {"seed", 3},
        {"cases", 99},
        {"nan", 0},
        {"inf", 1},
        {"acne_fraction", 0.5},
        {"pass", false},
        {"bounds", {{{"name", "inf<b>"}, {"value", 1}, {"limit", 0}, {"pass", false}}}},
        {"external", {{"povray", {{"scenes", {{{"verdict", "fail"}}, {{"verdict", "fail"}}}}}}}}};
    const std::string h = stress_section_html(stress, "stress.html");
    EXPECT_NE(h.find("<section id=stress>"), std::string::npos);
    EXPECT_NE(h.find("a stated bound fails"), std::string::npos);
    EXPECT_NE(h.find("<tr class=fail><td>inf&lt;b&gt;</td>"), std::string::npos) << h;
    EXPECT_NE(h.find("2 fail"), std::string::npos) << h;
    EXPECT_NE(h.find("href=\"stress.html\""), std::string::npos);
}

}  // namespace
}  // namespace shadeval
