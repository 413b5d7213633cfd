// The verdict: scoped model differences (validate/differences.h) and the gate that uses them
// (validate/gate.h), called as a library. Each verdict (pass, difference, fail) is reached
// here by a render built to reach it, and each wrong render is seen to fail.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <regex>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "compare/masks.h"
#include "reference/render.h"
#include "scene/loader.h"
#include "scene/validation_settings.h"
#include "validate/differences.h"
#include "validate/gate.h"

namespace shadeval {
namespace {

RgbImage image_of(const RenderResult& r) {
    return {r.width, r.height, r.rgb};
}

Scene load(const std::string& text) {
    LoadResult r = load_scene_text(text, "gate-test.json");
    EXPECT_TRUE(r) << r.error;
    return *r.scene;
}

Scene load_file(const std::string& rel) {
    LoadResult r = load_scene_file(std::string(SHADEVAL_SOURCE_DIR) + "/" + rel);
    EXPECT_TRUE(r) << r.error;
    return *r.scene;
}

const ScopedDifference* find(const std::vector<ScopedDifference>& ds, const std::string& id) {
    for (const auto& d : ds)
        if (d.id == id) return &d;
    return nullptr;
}

// --- the gate on synthetic images -------------------------------------------------------

struct Synthetic {
    RgbImage ref{8, 8, std::vector<float>(8 * 8 * 3, 0.5f)};
    Mask interior = Mask(64, 1);
    // A region over the left half, bounded by 0.01.
    ScopedDifference left(float bound) const {
        ScopedDifference d;
        d.id = "left";
        d.region.assign(64, 0);
        d.bound.assign(64, 0.0f);
        for (int y = 0; y < 8; ++y)
            for (int x = 0; x < 4; ++x) {
                d.region[size_t(y * 8 + x)] = 1;
                d.bound[size_t(y * 8 + x)] = bound;
            }
        d.predicted = bound;
        return d;
    }
    RgbImage with(int x, int y, float delta) const {
        RgbImage img = ref;
        img.rgb[size_t(y * 8 + x) * 3 + 1] += delta;
        return img;
    }
};

const Gate kAbs{1e-4, false, 0.0};

TEST(Gate, ExactRenderPasses) {
    Synthetic s;
    std::vector<ScopedDifference> none;
    const Verdict v = judge(s.ref, s.ref, s.interior, kAbs, none);
    EXPECT_EQ(v.status, "pass");
    EXPECT_EQ(v.interior, 64u);
    EXPECT_EQ(v.over, 0u);
}

// A mask of edges only leaves nothing to judge: that is a failure, never a pass of anything
// (the render here is 50 % off, and all NaN).
TEST(Gate, NoInteriorPixelFails) {
    Synthetic s;
    const Mask edges(64, 0);
    std::vector<ScopedDifference> none;
    RgbImage off = s.ref;
    for (float& v : off.rgb) v *= 1.5f;
    Verdict v = judge(s.ref, off, edges, kAbs, none);
    EXPECT_EQ(v.status, "fail");
    EXPECT_EQ(v.interior, 0u);
    EXPECT_NE(v.reason.find("no interior pixel to judge"), std::string::npos) << v.reason;
    v = judge(s.ref, s.ref, edges, kAbs, none);
    EXPECT_EQ(v.status, "fail") << "even an exact copy cannot be judged on no pixel";
    RgbImage nan = s.ref;
    for (float& x : nan.rgb) x = std::numeric_limits<float>::quiet_NaN();
    v = judge(s.ref, nan, edges, kAbs, none);
    EXPECT_EQ(v.status, "fail");
    EXPECT_EQ(v.nonfinite, 64u);
}

TEST(Gate, InsideABoundedRegionWithinItsSizeIsADifference) {
    Synthetic s;
    std::vector<ScopedDifference> ds = {s.left(0.01f)};
    const Verdict v = judge(s.ref, s.with(1, 3, 0.009f), s.interior, kAbs, ds);
    EXPECT_EQ(v.status, "difference") << v.reason;
    EXPECT_EQ(ds[0].explained, 1u);
    EXPECT_EQ(ds[0].pixels, 32u);
    EXPECT_NEAR(ds[0].max_error, 0.009, 1e-6);
}

TEST(Gate, InsideABoundedRegionBeyondItsSizeFails) {
    Synthetic s;
    std::vector<ScopedDifference> ds = {s.left(0.01f)};
    // 0.0102 > 1e-4 + 0.01: the difference cannot account for it.
    const Verdict v = judge(s.ref, s.with(1, 3, 0.0102f), s.interior, kAbs, ds);
    EXPECT_EQ(v.status, "fail") << v.reason;
    EXPECT_EQ(v.unexplained, 1u);
}

TEST(Gate, OutsideEveryRegionFails) {
    Synthetic s;
    std::vector<ScopedDifference> ds = {s.left(kUnbounded)};
    // Column 4 is the first column outside the region.
    const Verdict v = judge(s.ref, s.with(4, 3, 0.001f), s.interior, kAbs, ds);
    EXPECT_EQ(v.status, "fail") << v.reason;
    // The same error one column to the left is excused by the unbounded difference.
    std::vector<ScopedDifference> ds2 = {s.left(kUnbounded)};
    EXPECT_EQ(judge(s.ref, s.with(3, 3, 0.5f), s.interior, kAbs, ds2).status, "difference");
}

TEST(Gate, OnePercentTooBrightFailsDespiteGlobalAndRegionDifferences) {
    Synthetic s;
    ScopedDifference global;
    global.id = "float32";
    global.kind = ScopedDifference::Kind::Global;
    global.bound.assign(64, 1e-5f);
    std::vector<ScopedDifference> ds = {s.left(0.001f), global};
    RgbImage bright = s.ref;
    for (float& v : bright.rgb) v *= 1.01f;
    const Verdict v = judge(s.ref, bright, s.interior, kAbs, ds);
    EXPECT_EQ(v.status, "fail") << v.reason;
    EXPECT_EQ(v.unexplained, 64u);  // 0.005 everywhere: beyond 1e-4 + 1e-3 + 1e-5 too
}

TEST(Gate, NanOrInfAnywhereFails) {
    Synthetic s;
    std::vector<ScopedDifference> ds = {s.left(kUnbounded)};
    const Verdict nan =
        judge(s.ref, s.with(1, 1, std::numeric_limits<float>::quiet_NaN()), s.interior, kAbs, ds);
    EXPECT_EQ(nan.status, "fail") << nan.reason;
    EXPECT_EQ(nan.nonfinite, 1u);
    // Even on an edge pixel (not interior) and within an unbounded region.
    Mask edge_at_1_1 = s.interior;
    edge_at_1_1[9] = 0;
    const Verdict inf =
        judge(s.ref, s.with(1, 1, std::numeric_limits<float>::infinity()), edge_at_1_1, kAbs, ds);
    EXPECT_EQ(inf.status, "fail");
    EXPECT_NE(inf.reason.find("NaN or Inf"), std::string::npos) << inf.reason;
}

TEST(Gate, RelativeToleranceScalesWithTheReference) {
    Synthetic s;
    for (float& v : s.ref.rgb) v = 10.0f;
    std::vector<ScopedDifference> none;
    const Gate rel{1e-4, true, 0.0};
    EXPECT_EQ(judge(s.ref, s.with(2, 2, 9e-4f), s.interior, rel, none).status, "pass");
    EXPECT_EQ(judge(s.ref, s.with(2, 2, 1.2e-3f), s.interior, rel, none).status, "fail");
}

TEST(Gate, FailPercentAllowsThatShareOnly) {
    Synthetic s;
    std::vector<ScopedDifference> none;
    const Gate g{1e-4, false, 2.0};  // 2 % of 64 pixels: 1.28
    EXPECT_EQ(judge(s.ref, s.with(2, 2, 0.1f), s.interior, g, none).status, "pass");
    RgbImage two = s.with(2, 2, 0.1f);
    two.rgb[(5 * 8 + 5) * 3] += 0.1f;
    EXPECT_EQ(judge(s.ref, two, s.interior, g, none).status, "fail");
}

// --- Fresnel: POV-Ray's model is W = 1; the region and the size come from it ------------

class FresnelScope : public ::testing::Test {
  protected:
    void SetUp() override {
        scene = load_file("scenes/fresnel.json");
        const RenderResult r = render(scene);
        ref = image_of(r);
        masks = edge_masks(r.aux);
        Scene off = scene;
        for (Material& m : off.materials) m.fresnel = FresnelModel::None;
        pov_model = image_of(render(off));
        ScopeInputs in{&scene, RendererId::Povray, &ref, 0};
        scoped = scope_differences(in, {{"fresnel-highlights", "no Fresnel in POV-Ray 3.7"}});
    }
    Scene scene;
    RgbImage ref, pov_model;
    EdgeMasks masks;
    std::vector<ScopedDifference> scoped;
    const Gate gate{1e-4, true, 0.0};
};

TEST_F(FresnelScope, TheRegionIsTheLitSpecularPartOfTheSpheres) {
    const ScopedDifference* d = find(scoped, "fresnel-highlights");
    ASSERT_NE(d, nullptr);
    ASSERT_EQ(d->kind, ScopedDifference::Kind::Region);
    size_t in = 0, background_in = 0;
    const RenderResult r = render(scene);
    for (size_t p = 0; p < d->region.size(); ++p) {
        in += d->region[p];
        background_in += d->region[p] && r.aux.id[p] == kNoObject;
    }
    EXPECT_GT(in, 1000u);
    EXPECT_EQ(background_in, 0u);
    EXPECT_LT(in, size_t(320 * 160) / 2);  // not the whole image
    EXPECT_GT(d->predicted, 1.0f);         // W = 1 instead of ~0.04..1 at ks = 1, I = 4
}

TEST_F(FresnelScope, TheRenderersOwnModelIsADifference) {
    const Verdict v = judge(ref, pov_model, masks.interior, gate, scoped);
    EXPECT_EQ(v.status, "difference") << v.reason;
    EXPECT_GT(v.over, 1000u);
    EXPECT_EQ(v.unexplained, 0u);
}

TEST_F(FresnelScope, PerturbedInsideTheRegionIsADifferenceJustOutsideItFails) {
    const ScopedDifference& d = *find(scoped, "fresnel-highlights");
    const int w = ref.width;
    // An interior pixel in the region with a sizeable predicted gap, and an interior pixel
    // right next to the region, outside it.
    size_t inside = SIZE_MAX, outside = SIZE_MAX;
    for (size_t p = size_t(w) + 1; p + size_t(w) + 1 < d.region.size(); ++p) {
        if (!masks.interior[p]) continue;
        if (inside == SIZE_MAX && d.region[p] && d.bound[p] > 0.01f) inside = p;
        if (outside == SIZE_MAX && !d.region[p] && (d.region[p - 1] || d.region[p + 1]))
            outside = p;
    }
    ASSERT_NE(inside, SIZE_MAX);
    ASSERT_NE(outside, SIZE_MAX);

    RgbImage in_region = ref;  // the reference, moved inside the region by half its size
    in_region.rgb[inside * 3 + 1] += 0.5f * d.bound[inside];
    std::vector<ScopedDifference> a = scoped;
    EXPECT_EQ(judge(ref, in_region, masks.interior, gate, a).status, "difference");

    RgbImage out_of_region = ref;  // the same kind of change just outside it
    out_of_region.rgb[outside * 3 + 1] += 0.005f;
    std::vector<ScopedDifference> b = scoped;
    const Verdict v = judge(ref, out_of_region, masks.interior, gate, b);
    EXPECT_EQ(v.status, "fail") << v.reason;
    EXPECT_EQ(v.unexplained, 1u);

    // And POV-Ray's model 1 % too bright is not explained by Fresnel either.
    RgbImage bright = pov_model;
    for (float& x : bright.rgb) x *= 1.01f;
    std::vector<ScopedDifference> c = scoped;
    EXPECT_EQ(judge(ref, bright, masks.interior, gate, c).status, "fail");
}

// --- differences found from geometry: the true and the false case ----------------------

std::string sphere_above_plane(double gap) {
    return R"({"format": "shadeval-scene/1", "name": "contact",
      "image": {"width": 64, "height": 48},
      "camera": {"type": "perspective", "position": [0, 1.5, 4], "look_at": [0, 0, 0], "fov_y": 40},
      "lights": [{"type": "directional", "direction": [-0.3, -1, -0.2]}],
      "materials": {"m": {"kd": 0.8}},
      "objects": [{"type": "sphere", "center": [0, )" +
           std::to_string(gap) + R"(, 0], "radius": 1, "material": "m"},
                  {"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"}]})";
}

// A box on the floor (bottom at y = min_y), seen closely at its front-bottom edge, lit from
// behind at a low angle: the floor in front of it is in its shadow, and there the shadow ray
// meets the box's front face at t ~ the floor point's distance to the face.
std::string box_on_floor(double min_y) {
    return R"({"format": "shadeval-scene/1", "name": "contact",
      "image": {"width": 160, "height": 120},
      "camera": {"type": "perspective", "position": [0, 0.5, 3], "look_at": [0, -1, 1], "fov_y": 2},
      "lights": [{"type": "directional", "direction": [0, -0.3, 1]}],
      "materials": {"m": {"kd": 0.8}},
      "objects": [{"type": "box", "min": [-1, )" +
           std::to_string(min_y) + R"(, -1], "max": [1, 0, 1], "material": "m"},
                  {"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"}]})";
}

TEST(GeometricScope, ContactShadowsOnlyWhereAShadowRayPassesWithinTheBand) {
    // Resting on the floor: floor points within ~1e-3 of the front face.
    const Scene touching = load(box_on_floor(-1.0));
    const RenderResult rt = render(touching);
    const RgbImage ref_t = image_of(rt);
    ScopeInputs in{&touching, RendererId::Povray, &ref_t, 0};
    const auto ds = scope_differences(in, {});
    const ScopedDifference* c = find(ds, "contact-shadows");
    ASSERT_NE(c, nullptr);
    size_t n = 0, on_floor = 0;
    for (size_t p = 0; p < c->region.size(); ++p) {
        n += c->region[p];
        on_floor += c->region[p] && rt.aux.id[p] == 1;
    }
    EXPECT_GT(n, 0u);
    EXPECT_EQ(on_floor, n);  // all on the floor, in a strip along the edge
    EXPECT_LT(n, size_t(160 * 120) / 10);
    EXPECT_TRUE(c->bounded());
    EXPECT_LE(c->predicted, 0.8f + 1e-6f);  // at most the light's whole diffuse term

    // Lifted 0.5 off the floor: no shadow ray comes within 1e-3 of it, so no contact shadows,
    // even when the exporter guessed them.
    const Scene lifted = load(box_on_floor(-0.5));
    const RgbImage ref_l = image_of(render(lifted));
    ScopeInputs in2{&lifted, RendererId::Povray, &ref_l, 0};
    const auto ds2 = scope_differences(in2, {{"contact-shadows", "exporter guess"}});
    EXPECT_EQ(find(ds2, "contact-shadows"), nullptr);
}

std::string box_room(double eye_z, double radius) {
    // A camera and a point light 0.4-0.5 from the walls of a closed box room, a sphere.
    return R"({"format": "shadeval-scene/1", "name": "room",
      "image": {"width": 40, "height": 30},
      "camera": {"type": "perspective", "position": [0, 0, )" +
           std::to_string(eye_z) + R"(], "look_at": [0, 0, 0], "fov_y": 60},
      "lights": [{"type": "point", "position": [0.5, 0.5, 1.5]}],
      "materials": {"m": {"kd": 0.7}},
      "objects": [
        {"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"},
        {"type": "plane", "point": [0, 1, 0], "normal": [0, -1, 0], "material": "m"},
        {"type": "plane", "point": [-1, 0, 0], "normal": [1, 0, 0], "material": "m"},
        {"type": "plane", "point": [1, 0, 0], "normal": [-1, 0, 0], "material": "m"},
        {"type": "plane", "point": [0, 0, -2], "normal": [0, 0, 1], "material": "m"},
        {"type": "plane", "point": [0, 0, 2], "normal": [0, 0, -1], "material": "m"},
        {"type": "sphere", "center": [0, 0, 0], "radius": )" +
           std::to_string(radius) + R"(, "material": "m"}]})";
}

TEST(GeometricScope, NearGeometryOnlyWhenACameraRayHitsWithinTheBand) {
    const Scene room = load(box_room(1.5, 0.3));
    const RgbImage ref = image_of(render(room));
    ScopeInputs in{&room, RendererId::Povray, &ref, 0};
    const auto ds = scope_differences(in, {{"near-geometry", "exporter guess"}});
    EXPECT_EQ(find(ds, "near-geometry"), nullptr);
    EXPECT_EQ(find(ds, "contact-shadows"), nullptr);

    // The eye 5e-5 in front of the sphere's surface: the middle rays hit it within 1e-4.
    const Scene close = load(box_room(0.30005, 0.3));
    const RgbImage ref_c = image_of(render(close));
    ScopeInputs in2{&close, RendererId::Povray, &ref_c, 0};
    const auto ds2 = scope_differences(in2, {});
    const ScopedDifference* near = find(ds2, "near-geometry");
    ASSERT_NE(near, nullptr);
    EXPECT_FALSE(near->bounded());
}

TEST(GeometricScope, QuantisationIsGlobalAndBounded) {
    const Scene floating = load(sphere_above_plane(0.5));
    const RgbImage ref = image_of(render(floating));
    ScopeInputs in{&floating, RendererId::Povray, &ref, 0};
    const auto ds = scope_differences(in, {{"png16-quantisation", "16-bit", 1.5e-5}});
    const ScopedDifference* q = find(ds, "png16-quantisation");
    ASSERT_NE(q, nullptr);
    EXPECT_EQ(q->kind, ScopedDifference::Kind::Global);
    // 1.5e-5 plus 4 float ulps of the brightest value (the reference's maximum here < 1).
    EXPECT_GE(q->predicted, 1.5e-5f);
    EXPECT_LE(q->predicted, 1.5e-5f + 5e-7f);
}

TEST(GeometricScope, UnknownIdsExcuseNothing) {
    const Scene floating = load(sphere_above_plane(0.5));
    const RgbImage ref = image_of(render(floating));
    ScopeInputs in{&floating, RendererId::Blender, &ref, 0};
    auto ds = scope_differences(in, {{"some-new-difference", "not scoped"}});
    ASSERT_EQ(ds.size(), 1u);
    EXPECT_EQ(ds[0].kind, ScopedDifference::Kind::Measurement);
    RgbImage bright = ref;
    for (float& v : bright.rgb) v *= 1.01f;
    const EdgeMasks m = edge_masks(render(floating).aux);
    EXPECT_EQ(judge(ref, bright, m.interior, Gate{1e-4, false, 0.1}, ds).status, "fail");
}

// --- the scene's validation object ------------------------------------------------------

TEST(ValidationSettings, TyposWrongTypesAndRangesAreErrorsWithTheirPath) {
    ValidationSettings v;
    std::string e;
    EXPECT_FALSE(parse_validation_settings(
        nlohmann::json::parse(R"({"povray": {"tolerence": 1e-3}})"), v, e));
    EXPECT_EQ(e.rfind("validation.povray.tolerence: unknown key", 0), 0u) << e;
    EXPECT_FALSE(parse_validation_settings(nlohmann::json::parse(R"({"tolerance": "big"})"), v, e));
    EXPECT_EQ(e.rfind("validation.tolerance: expected a number, got string", 0), 0u) << e;
    EXPECT_FALSE(parse_validation_settings(nlohmann::json::parse(R"({"blendr": {}})"), v, e));
    EXPECT_EQ(e.rfind("validation.blendr: unknown key", 0), 0u) << e;
    EXPECT_FALSE(parse_validation_settings(nlohmann::json::parse(R"({"tolerance": -1e-4})"), v, e));
    EXPECT_EQ(e.rfind("validation.tolerance: expected a finite number >= 0", 0), 0u) << e;
    EXPECT_FALSE(parse_validation_settings(
        nlohmann::json::parse(R"({"blender": {"fail_percent": 101}})"), v, e));
    EXPECT_EQ(e.rfind("validation.blender.fail_percent: expected a number in [0, 100]", 0), 0u)
        << e;

    ASSERT_TRUE(parse_validation_settings(
        nlohmann::json::parse(
            R"({"tolerance": 2e-4, "_why": "x", "povray": {"fail_percent": 0.5}})"),
        v, e))
        << e;
    EXPECT_DOUBLE_EQ(*v.all.tolerance, 2e-4);
    EXPECT_DOUBLE_EQ(*v.renderer["povray"].fail_percent, 0.5);
    EXPECT_FALSE(v.renderer["povray"].tolerance.has_value());
}

// The format: renderers ignore the validation object. The loader takes any object (render
// and export run), and validate names what is wrong in it.
TEST(ValidationSettings, TheLoaderLeavesTheValidationObjectToValidate) {
    const LoadResult r = load_scene_text(
        R"({"format": "shadeval-scene/1", "name": "v", "camera": {"type": "perspective",
            "position": [0, 0, 3], "look_at": [0, 0, 0], "fov_y": 40},
            "validation": {"povray": {"tolerence": 1e-3}}})",
        "v.json");
    ASSERT_TRUE(r) << r.error;
    EXPECT_EQ(validation_settings_error(*r.scene),
              "v.json: validation.povray.tolerence: unknown key (expected tolerance or "
              "fail_percent)");
    const LoadResult ok = load_scene_text(
        R"({"format": "shadeval-scene/1", "name": "v", "camera": {"type": "perspective",
            "position": [0, 0, 3], "look_at": [0, 0, 0], "fov_y": 40},
            "validation": {"povray": {"tolerance": 1e-3}}})",
        "v.json");
    ASSERT_TRUE(ok) << ok.error;
    EXPECT_EQ(validation_settings_error(*ok.scene), "");
}

}  // namespace
}  // namespace shadeval

namespace shadeval {
namespace {

// Every id an exporter can name is one the validation knows how to scope: a new difference
// must get a region and a size (validate/differences.cpp), or it would excuse nothing.
TEST(GeometricScope, EveryExporterDifferenceIdIsScoped) {
    namespace fs = std::filesystem;
    const std::regex named(R"re(push_back\(\s*\{\s*"([a-z0-9-]+)")re");
    std::set<std::string> ids;
    for (const auto& e :
         fs::recursive_directory_iterator(std::string(SHADEVAL_SOURCE_DIR) + "/exporters")) {
        if (e.path().extension() != ".cpp") continue;
        std::ifstream in(e.path());
        const std::string text((std::istreambuf_iterator<char>(in)),
                               std::istreambuf_iterator<char>());
        for (std::sregex_iterator it(text.begin(), text.end(), named), end; it != end; ++it)
            ids.insert((*it)[1]);
    }
    EXPECT_GE(ids.size(), 10u);  // the scan finds the exporters' ids at all
    const auto& known = scoped_difference_ids();
    for (const auto& id : ids)
        EXPECT_NE(std::find(known.begin(), known.end(), id), known.end())
            << id << " is named by an exporter but not scoped";
}

}  // namespace
}  // namespace shadeval
