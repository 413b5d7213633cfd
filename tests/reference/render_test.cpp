// Rendered pixels against the spec's formulas, computed by hand for simple set-ups, plus
// the renderer's guarantees: deterministic across threads, skips bit-identical, float
// close to double, no acne or leaks far from the origin.
#include <cmath>
#include <cstdlib>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "reference/detail/shading.h"
#include "reference/render.h"
#include "scene/loader.h"
#include "tests/seeded_uniform.h"

namespace shadeval {
namespace {

using dv = glm::dvec3;

Scene scene_from(const std::string& json) {
    LoadResult r = load_scene_text(json, "test.json");
    EXPECT_TRUE(r.scene.has_value()) << r.error;
    return r.scene ? *r.scene : Scene{};
}

dv pixel(const RenderResult& r, int i, int j) {
    const size_t p = (size_t(j) * size_t(r.width) + size_t(i)) * 3;
    return {r.rgb[p], r.rgb[p + 1], r.rgb[p + 2]};
}

void expect_rgb_near(const dv& got, const dv& want, double tol, const std::string& what) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], want[c], tol) << what << " channel " << c;
}

// An orthographic camera at z = 5 looking down -z over a plane z = 0 (N = V = +z), 16 x 16
// pixels spanning [-2, 2]^2: pixel (i, j) sees P = (-2 + (i + 0.5)/4, 2 - (j + 0.5)/4, 0).
std::string ortho_plane_scene(const std::string& material, const std::string& lights,
                              const std::string& extra_objects = "") {
    return fmt::format(R"({{
      "format": "shadeval-scene/1", "name": "t",
      "image": {{"width": 16, "height": 16}},
      "camera": {{"type": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0], "height": 4}},
      "ambient": [0.1, 0.2, 0.3],
      "lights": [{}],
      "materials": {{"m": {}}},
      "objects": [{{"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "m"}}{}]
    }})",
                       lights, material, extra_objects);
}

dv world_of_pixel(int i, int j) {
    return {-2 + (i + 0.5) / 4, 2 - (j + 0.5) / 4, 0};
}

const dv kC(0.8, 0.5, 0.2);
const dv kIa(0.1, 0.2, 0.3);
const dv kLightColour(1.0, 0.5, 0.25);
const char* kSlantedSun =
    R"({"type": "directional", "direction": [-1, 0, -1], "color": [1, 0.5, 0.25], "intensity": 2})";

// N = V = z, L = (1, 0, 1)/sqrt2: N.L = 1/sqrt2, R = (-1, 0, 1)/sqrt2 so R.V = 1/sqrt2, and
// H = normalize(L + V) makes 22.5 degrees with N.
TEST(RenderFormula, PhongPlane) {
    const Scene s = scene_from(ortho_plane_scene(
        R"({"color": [0.8, 0.5, 0.2], "ka": 0.3, "kd": 0.6, "ks": 0.7, "shininess": 10})",
        kSlantedSun));
    const RenderResult r = render(s);
    const double c = std::sqrt(0.5);
    const dv want =
        0.3 * kC * kIa + 2.0 * kLightColour * (0.6 * c * kC + dv(0.7 * std::pow(c, 10)));
    for (int j = 0; j < 16; j += 5)
        for (int i = 0; i < 16; i += 5) expect_rgb_near(pixel(r, i, j), want, 1e-6, "phong");
}

TEST(RenderFormula, BlinnPlaneWithSchlickAndExactFresnel) {
    const double c = std::sqrt(0.5);
    const double nh = std::cos(M_PI / 8);
    for (const char* model : {"none", "schlick", "exact"}) {
        const Scene s = scene_from(ortho_plane_scene(
            fmt::format(R"({{"color": [0.8, 0.5, 0.2], "ka": 0.3, "kd": 0.6, "ks": 0.7,
                          "shininess": 10, "specular": "blinn", "fresnel": "{}", "ior": 1.5}})",
                        model),
            kSlantedSun));
        const RenderResult r = render(s);
        // Fresnel by hand at c = N.L = 1/sqrt2, F0 = 0.04.
        double w = 1.0;
        if (std::string(model) == "schlick") w = 0.04 + 0.96 * std::pow(1.0 - c, 5);
        if (std::string(model) == "exact") {
            const double g = std::sqrt(1.5 * 1.5 - 1.0 + c * c);
            w = 0.5 * std::pow((g - c) / (g + c), 2) *
                (1.0 + std::pow((c * (g + c) - 1.0) / (c * (g - c) + 1.0), 2));
        }
        const dv want =
            0.3 * kC * kIa + 2.0 * kLightColour * (0.6 * c * kC + dv(0.7 * w * std::pow(nh, 10)));
        expect_rgb_near(pixel(r, 3, 7), want, 1e-6, model);
    }
}

TEST(RenderFormula, PointLightFalloff) {
    // Point light 2 above the origin: at P, d^2 = x^2 + y^2 + 4, N.L = 2/d.
    for (const char* falloff : {"none", "inverse_square"}) {
        const Scene s = scene_from(ortho_plane_scene(
            R"({"color": [0.8, 0.5, 0.2], "kd": 0.9})",
            fmt::format(R"({{"type": "point", "position": [0, 0, 2], "intensity": 3,
                            "falloff": "{}"}})",
                        falloff)));
        const RenderResult r = render(s);
        for (int j = 0; j < 16; j += 3)
            for (int i = 0; i < 16; i += 3) {
                const dv p = world_of_pixel(i, j);
                const double d = std::sqrt(p.x * p.x + p.y * p.y + 4.0);
                const double il = std::string(falloff) == "none" ? 3.0 : 3.0 / (d * d);
                expect_rgb_near(pixel(r, i, j), il * 0.9 * (2.0 / d) * kC, 1e-6, falloff);
            }
    }
}

TEST(RenderFormula, ShadowLeavesOnlyAmbient) {
    // A sphere at (0, 0, 1), r = 0.5, under the slanted sun: its shadow on z = 0 is the
    // ellipse around (-1, 0) with semi-axes 0.5 sqrt2 (x) and 0.5 (y).
    const Scene s = scene_from(ortho_plane_scene(
        R"({"color": [0.8, 0.5, 0.2], "ka": 0.3, "kd": 0.6})", kSlantedSun,
        R"(, {"type": "sphere", "center": [0, 0, 1], "radius": 0.5, "material": "m"})"));
    const RenderResult r = render(s);
    int shadowed = 0, lit = 0;
    for (int j = 0; j < 16; ++j)
        for (int i = 0; i < 16; ++i) {
            const dv p = world_of_pixel(i, j);
            if (p.x * p.x + p.y * p.y <= 0.36) continue;  // the sphere is seen there
            const double ex = (p.x + 1.0) / (0.5 * std::sqrt(2.0)), ey = p.y / 0.5;
            const double e = ex * ex + ey * ey;
            if (std::abs(e - 1.0) < 0.3) continue;  // near the boundary
            const size_t pix = size_t(j) * 16 + size_t(i);
            if (e < 1.0) {
                expect_rgb_near(pixel(r, i, j), 0.3 * kC * kIa, 1e-7, "in shadow");
                EXPECT_EQ(r.aux.shadow[pix] & 1u, 1u);
                ++shadowed;
            } else {
                expect_rgb_near(pixel(r, i, j),
                                0.3 * kC * kIa + 2.0 * kLightColour * (0.6 * std::sqrt(0.5) * kC),
                                1e-6, "lit");
                EXPECT_EQ(r.aux.shadow[pix] & 1u, 0u);
                ++lit;
            }
            EXPECT_EQ(r.aux.id[pix], 0u);
        }
    EXPECT_GT(shadowed, 3);
    EXPECT_GT(lit, 50);
}

TEST(RenderFormula, LightWithoutShadowsIsNotOccluded) {
    const std::string light =
        R"({"type": "directional", "direction": [-1, 0, -1], "color": [1, 0.5, 0.25], "intensity": 2, "shadows": false})";
    const Scene s = scene_from(ortho_plane_scene(
        R"({"color": [0.8, 0.5, 0.2], "ka": 0.3, "kd": 0.6})", light,
        R"(, {"type": "sphere", "center": [0, 0, 1], "radius": 0.5, "material": "m"})"));
    const RenderResult r = render(s);
    // (-1.125, -0.125) is inside the shadow ellipse, but this light casts none.
    expect_rgb_near(pixel(r, 3, 8),
                    0.3 * kC * kIa + 2.0 * kLightColour * (0.6 * std::sqrt(0.5) * kC), 1e-6,
                    "shadowless");
}

TEST(RenderFormula, SmoothMeshInterpolatesNormals) {
    // A quad over [-2, 2]^2 at z = 0 with tilted inline normals; a pixel's normal is
    // normalize((1-u-v) n0 + u n1 + v n2) at its barycentrics.
    const std::string mesh = R"(, {"type": "mesh", "material": "m",
        "vertices": [[-2, -2, 0.5], [2, -2, 0.5], [2, 2, 0.5], [-2, 2, 0.5]],
        "triangles": [[0, 1, 2], [0, 2, 3]],
        "normals": [[0, 0, 1], [1, 0, 1], [0, 1, 2], [-1, 1, 1]]})";
    std::string text = ortho_plane_scene(
        R"({"kd": 1})", R"({"type": "directional", "direction": [0, 0, -1]})", mesh);
    const Scene s = scene_from(text);
    const RenderResult r = render(s);
    const dv n[4] = {glm::normalize(dv(0, 0, 1)), glm::normalize(dv(1, 0, 1)),
                     glm::normalize(dv(0, 1, 2)), glm::normalize(dv(-1, 1, 1))};
    for (int j = 0; j < 16; j += 3)
        for (int i = 0; i < 16; i += 3) {
            const dv p = world_of_pixel(i, j);
            // Barycentrics in triangle (0, 1, 2) when y < x (below the diagonal), else (0, 2, 3).
            const double x = (p.x + 2) / 4, y = (p.y + 2) / 4;
            dv ns;
            if (y < x) {  // p = v0 + u (v1 - v0) + v (v2 - v0): u = x - y, v = y
                ns = (1 - (x - y) - y) * n[0] + (x - y) * n[1] + y * n[2];
            } else {  // triangle (0, 2, 3): u = x, v = y - x
                ns = (1 - x - (y - x)) * n[0] + x * n[2] + (y - x) * n[3];
            }
            ns = glm::normalize(ns);
            expect_rgb_near(pixel(r, i, j), dv(ns.z), 1e-7, fmt::format("pixel {} {}", i, j));
            EXPECT_EQ(r.aux.id[size_t(j) * 16 + size_t(i)], 1u);
        }
}

TEST(RenderFormula, CameraInsideSphereSeesFarWallInItsShadow) {
    // Inside a sphere every lit inner point's shadow ray toward a sun crosses the far wall:
    // vis = 0 everywhere, so only ambient remains. A point light inside lights the wall.
    const std::string base = R"({
      "format": "shadeval-scene/1", "name": "inside",
      "image": {"width": 24, "height": 18},
      "camera": {"type": "perspective", "position": [0, 0, 0], "look_at": [0, 0, -1], "fov_y": 60},
      "ambient": [0.5, 0.5, 0.5],
      "lights": [%LIGHT%],
      "materials": {"m": {"color": [1, 1, 1], "ka": 0.2, "kd": 0.8}},
      "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 10, "material": "m"}]})";
    auto with_light = [&](const std::string& light) {
        std::string t = base;
        t.replace(t.find("%LIGHT%"), 7, light);
        return scene_from(t);
    };
    const RenderResult sun =
        render(with_light(R"({"type": "directional", "direction": [0, 0, -1]})"));
    for (size_t p = 0; p < sun.aux.id.size(); ++p) {
        EXPECT_EQ(sun.rgb[3 * p], 0.1f);  // ka * C * Ia = 0.2 * 0.5, only
        EXPECT_EQ(sun.aux.id[p], 0u);
    }
    // A point light at the centre: N.L = 1 on the wall and d = 10, nothing in between.
    const RenderResult point = render(with_light(R"({"type": "point", "position": [0, 0, 0]})"));
    for (size_t p = 0; p < point.aux.id.size(); ++p) EXPECT_NEAR(point.rgb[3 * p], 0.1 + 0.8, 1e-7);
}

TEST(RenderFormula, SampleGridIsTheBoxAverageOfTheFinerImage) {
    // The spec: a k x k grid equals one centre ray per pixel at k times the resolution,
    // box-averaged.
    auto text = [](int w, int h, int spp) {
        return fmt::format(R"({{"format": "shadeval-scene/1", "name": "grid",
          "image": {{"width": {}, "height": {}, "samples_per_pixel": {}}},
          "camera": {{"type": "perspective", "position": [0, 1, 4], "look_at": [0, 0, 0], "fov_y": 45}},
          "lights": [{{"type": "point", "position": [2, 3, 2]}}],
          "materials": {{"m": {{"kd": 0.7, "ks": 0.5, "shininess": 30}}}},
          "objects": [{{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}},
                      {{"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"}}]}})",
                           w, h, spp);
    };
    const RenderResult coarse = render(scene_from(text(20, 15, 9)));
    const RenderResult fine = render(scene_from(text(60, 45, 1)));
    int mixed = 0;
    for (int j = 0; j < 15; ++j)
        for (int i = 0; i < 20; ++i) {
            dv sum(0.0);
            for (int t = 0; t < 3; ++t)
                for (int s = 0; s < 3; ++s) sum += pixel(fine, 3 * i + s, 3 * j + t);
            expect_rgb_near(pixel(coarse, i, j), sum / 9.0, 1e-6, fmt::format("{} {}", i, j));
            mixed += int(coarse.aux.mixed[size_t(j) * 20 + size_t(i)]);
        }
    EXPECT_GT(mixed, 10);  // the silhouette and the shadow boundary mix samples
}

// --- guarantees ----------------------------------------------------------------------

// Scene templates place things relative to an offset: "@" is the offset, "@+4" or "@-1.5"
// the offset plus that number, printed round-trip exact.
std::string at_offset(const std::string& text, double offset) {
    std::string out;
    for (size_t i = 0; i < text.size(); ++i) {
        if (text[i] != '@') {
            out += text[i];
            continue;
        }
        double delta = 0.0;
        if (i + 1 < text.size() && (text[i + 1] == '+' || text[i + 1] == '-')) {
            char* end = nullptr;
            delta = std::strtod(text.c_str() + i + 1, &end);
            i = size_t(end - text.c_str()) - 1;
        }
        out += fmt::format("{:.17g}", offset + delta);
    }
    return out;
}

std::string mixed_scene(double offset, const std::string& camera_type = "perspective") {
    const std::string cam =
        camera_type == "perspective"
            ? R"("type": "perspective", "position": [@, @+1.5, @+6], "look_at": [@, @, @], "fov_y": 40)"
            : R"("type": "orthographic", "position": [@, @+1.5, @+6], "look_at": [@, @, @], "height": 5)";
    return at_offset(R"({"format": "shadeval-scene/1", "name": "mixed",
      "image": {"width": 64, "height": 48},
      "camera": {)" + cam +
                         R"(},
      "ambient": [0.1, 0.1, 0.1],
      "lights": [{"type": "directional", "direction": [-1, -1, -1], "color": [1, 0.9, 0.8]},
                 {"type": "point", "position": [@+4, @+6, @+5], "falloff": "inverse_square", "intensity": 60},
                 {"type": "point", "position": [@-4, @+3, @+2], "shadows": false, "intensity": 0.3}],
      "materials": {"a": {"color": [0.8, 0.2, 0.2], "ka": 0.1, "kd": 0.7, "ks": 0.5, "shininess": 40},
                    "b": {"color": [0.2, 0.3, 0.8], "ka": 0.1, "kd": 0.7, "ks": 1, "shininess": 120,
                          "specular": "blinn", "fresnel": "schlick"},
                    "c": {"color": [0.3, 0.8, 0.3], "ka": 0.2, "kd": 0.5, "fresnel": "exact", "ks": 0.6,
                          "shininess": 20, "specular": "blinn"}},
      "objects": [{"type": "sphere", "center": [@-1.5, @, @], "radius": 1, "material": "a"},
                  {"type": "plane", "point": [@, @-1, @], "normal": [0, 1, 0], "material": "c"},
                  {"type": "box", "min": [@+1, @-1, @-0.5], "max": [@+2, @, @+0.5], "material": "b"},
                  {"type": "mesh", "smooth": true, "material": "b",
                    "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
                    "triangles": [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
                    "transform": {"translate": [@-0.2, @-1, @+1.5], "rotate": [0, 30, 0]}}]})",
                     offset);
}

bool same_output(const RenderResult& a, const RenderResult& b) {
    return a.rgb == b.rgb && a.aux.id == b.aux.id && a.aux.face == b.aux.face &&
           a.aux.shadow == b.aux.shadow && a.aux.mixed == b.aux.mixed;
}

TEST(RenderGuarantees, BitIdenticalAcrossThreadCounts) {
    const Scene s = scene_from(mixed_scene(0.0));
    for (Precision p : {Precision::Double, Precision::Float}) {
        RenderOptions one, two, many;
        one.precision = two.precision = many.precision = p;
        one.threads = 1;
        two.threads = 2;
        many.threads = 7;
        const RenderResult a = render(s, one), b = render(s, two), c = render(s, many);
        EXPECT_TRUE(same_output(a, b));
        EXPECT_TRUE(same_output(a, c));
    }
}

// A bumpy sphere of 2 * 128 * 127 triangles: over 2^14, so that the BVH builds in halves
// side by side, with the camera's and the lights' grids built side by side too. On one
// thread all of that runs without oneTBB (detail/parallel.h): the same output.
std::string big_mesh_scene() {
    std::string vertices, triangles;
    constexpr int nu = 128, nv = 128;
    for (int j = 0; j <= nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const double th = 3.14159265358979 * j / nv, ph = 2 * 3.14159265358979 * i / nu;
            const double r = 1.0 + 0.05 * std::sin(7 * ph) * std::sin(5 * th);
            vertices += fmt::format("{}[{:.9g}, {:.9g}, {:.9g}]", vertices.empty() ? "" : ", ",
                                    r * std::sin(th) * std::cos(ph), r * std::cos(th),
                                    r * std::sin(th) * std::sin(ph) - 4.0);
        }
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const int a = j * nu + i, b = j * nu + (i + 1) % nu, c = a + nu, d = b + nu;
            if (j > 0)
                triangles += fmt::format("{}[{}, {}, {}]", triangles.empty() ? "" : ", ", a, b, c);
            if (j + 1 < nv)
                triangles += fmt::format("{}[{}, {}, {}]", triangles.empty() ? "" : ", ", b, d, c);
        }
    return fmt::format(R"({{"format": "shadeval-scene/1", "name": "big-mesh",
      "image": {{"width": 40, "height": 30, "samples_per_pixel": 1}},
      "camera": {{"type": "perspective", "position": [0.3, 0.4, 0], "look_at": [0, 0, -4],
                  "up": [0, 1, 0], "fov_y": 40}},
      "ambient": [0.1, 0.1, 0.1],
      "lights": [{{"type": "point", "position": [3, 4, 1], "color": [1, 1, 1]}},
                 {{"type": "directional", "direction": [-1, -1, -0.5], "color": [0.5, 0.5, 0.5]}}],
      "materials": {{"m": {{"color": [0.8, 0.5, 0.3], "ka": 0.2, "kd": 0.6, "ks": 0.4,
                           "shininess": 30, "specular": "phong"}}}},
      "objects": [{{"type": "mesh", "smooth": true, "material": "m", "vertices": [{}],
                   "triangles": [{}]}},
                  {{"type": "plane", "point": [0, -1.2, 0], "normal": [0, 1, 0], "material": "m"}}]}})",
                       vertices, triangles);
}

TEST(RenderGuarantees, OneThreadSetUpWithoutTbbIsBitIdentical) {
    const Scene s = scene_from(big_mesh_scene());
    for (Precision p : {Precision::Double, Precision::Float}) {
        RenderOptions one, two;
        one.precision = two.precision = p;
        one.threads = 1;
        two.threads = 2;
        const RenderResult a = render(s, one), b = render(s, two);
        EXPECT_TRUE(same_output(a, b));
        EXPECT_GT(a.stats.shadow_rays, 0u);
        size_t lit = 0;  // the mesh covers the image's centre: not a blank render
        for (const uint32_t id : a.aux.id) lit += id == 0 ? 1 : 0;
        EXPECT_GT(lit, a.aux.id.size() / 4);
    }
}

// Each skip of the plan must leave the output bit-identical.
void expect_skips_bit_identical(const Scene& s, const std::string& what) {
    for (Precision p : {Precision::Double, Precision::Float}) {
        RenderOptions with, without;
        with.precision = without.precision = p;
        without.skips = false;
        const RenderResult a = render(s, with), b = render(s, without);
        EXPECT_TRUE(same_output(a, b)) << what << (p == Precision::Float ? " float" : " double");
        EXPECT_LE(a.stats.shadow_rays, b.stats.shadow_rays);
    }
}

TEST(RenderPlanSkips, LoneObjectsNeedNoShadowRays) {
    for (double offset : {0.0, 1e5, 1e7}) {
        for (
            const char* object :
            {R"({"type": "sphere", "center": [%, %, %], "radius": 1, "material": "m"})",
             R"({"type": "box", "min": [%, %, %], "max": [%, %, %], "material": "m"})",
             R"({"type": "plane", "point": [%, %, %], "normal": [0.2, 1, 0.1], "material": "m"})"}) {
            std::string obj = object;
            int n = 0;
            for (size_t at; (at = obj.find('%')) != std::string::npos; ++n)
                obj.replace(at, 1, fmt::format("{}", offset + (n < 3 ? -0.5 : 0.7)));
            const Scene s = scene_from(at_offset(R"({"format": "shadeval-scene/1", "name": "lone",
              "image": {"width": 48, "height": 36},
              "camera": {"type": "perspective", "position": [@, @+2, @+5], "look_at": [@, @, @], "fov_y": 50},
              "lights": [{"type": "directional", "direction": [-1, -2, -0.5]},
                         {"type": "point", "position": [@+3, @+2, @]}],
              "materials": {"m": {"kd": 0.6, "ks": 0.4, "shininess": 25, "specular": "blinn"}},
              "objects": [)" + obj + "]}",
                                                 offset));
            const RenderPlan plan = make_plan(s);
            EXPECT_FALSE(plan.lights[0].trace_shadows) << obj;
            expect_skips_bit_identical(s, fmt::format("{} at {}", obj, offset));
        }
    }
}

// Each skip on its own (the others kept), as shadeval bench times them: bit-identical.
TEST(RenderPlanSkips, EachSkipAloneIsBitIdentical) {
    const Scene lone = scene_from(R"({"format": "shadeval-scene/1", "name": "lone",
      "image": {"width": 40, "height": 30, "samples_per_pixel": 4},
      "camera": {"type": "orthographic", "position": [0, 1, 5], "look_at": [0, 0, 0], "height": 3},
      "lights": [{"type": "directional", "direction": [-1, -2, -0.5]}],
      "materials": {"m": {"kd": 0.6, "ks": 0.4, "shininess": 25, "specular": "blinn"}},
      "objects": [{"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"}]})");
    const RenderPlan on = make_plan(lone);
    ASSERT_FALSE(on.lights[0].trace_shadows);  // the lone plane: this scene has every skip
    ASSERT_TRUE(on.lights[0].constant_half);
    ASSERT_FALSE(on.build_bvh);
    for (const Scene& s :
         {lone, scene_from(mixed_scene(0.0)), scene_from(mixed_scene(1e5, "orthographic"))})
        for (bool Skips::*member :
             {&Skips::shadow_rays, &Skips::constant_half, &Skips::material_terms, &Skips::bvh,
              &Skips::primary_culling, &Skips::ray_batches, &Skips::triangle_grids,
              &Skips::object_bvh})
            for (Precision p : {Precision::Double, Precision::Float}) {
                RenderOptions all, one;
                all.precision = one.precision = p;
                one.skip.*member = false;
                EXPECT_TRUE(same_output(render(s, all), render(s, one))) << s.name;
            }
    Skips no_shadow_skip;
    no_shadow_skip.shadow_rays = false;
    EXPECT_TRUE(make_plan(lone, no_shadow_skip).lights[0].trace_shadows);
    Skips no_half;
    no_half.constant_half = false;
    EXPECT_FALSE(make_plan(lone, no_half).lights[0].constant_half);
}

TEST(RenderPlanSkips, ConstantHalfVectorSpecularAndFresnelSkips) {
    for (double offset : {0.0, 1e5}) {
        const Scene ortho = scene_from(mixed_scene(offset, "orthographic"));
        EXPECT_TRUE(make_plan(ortho).lights[0].constant_half);
        expect_skips_bit_identical(ortho, "orthographic");
        expect_skips_bit_identical(scene_from(mixed_scene(offset)), "perspective");
    }
    // ks = 0 and fresnel none.
    const Scene s =
        scene_from(ortho_plane_scene(R"({"kd": 0.5, "ks": 0, "fresnel": "exact"})", kSlantedSun));
    EXPECT_FALSE(make_plan(s).materials[0].specular);
    expect_skips_bit_identical(s, "ks = 0");
}

using Uniform = test::SeededUniform;  // random scenes, the same each run

// ", {sphere}" and ", {box}" of material m for an objects list, at '@' offsets (at_offset).
std::string offset_sphere(double x, double y, double z, double r) {
    return fmt::format(
        R"(, {{"type": "sphere", "center": [@{:+}, @{:+}, @{:+}], "radius": {}, "material": "m"}})",
        x, y, z, r);
}
std::string offset_box(double x0, double y0, double z0, double x1, double y1, double z1) {
    return fmt::format(
        R"(, {{"type": "box", "min": [@{:+}, @{:+}, @{:+}], "max": [@{:+}, @{:+}, @{:+}], "material": "m"}})",
        x0, y0, z0, x1, y1, z1);
}

// Primary-ray culling (part of the plan's skips) may drop a primitive only where no ray of
// the span can hit it: random crowds of small spheres and boxes (many near span and
// silhouette boundaries), both cameras, near and far from the origin, must render
// bit-identically with and without it.
TEST(RenderPlanSkips, PrimaryCullingIsExactOnRandomScenes) {
    Uniform uniform(20261214);
    for (int trial = 0; trial < 12; ++trial) {
        const double offset = trial % 3 == 0 ? 0.0 : (trial % 3 == 1 ? 1e4 : 1e6);
        const char* type = trial % 2 ? "orthographic" : "perspective";
        const std::string lens = trial % 2 ? fmt::format(R"("height": {})", 3 + trial)
                                           : fmt::format(R"("fov_y": {})", 30 + 10 * trial);
        std::string objects =
            R"({"type": "plane", "point": [@, @-2, @], "normal": [0, 1, 0], "material": "m"})";
        for (int i = 0; i < 25; ++i) {
            const double x = uniform(-3, 3), y = uniform(-1.5, 1.5), z = uniform(-3, 1);
            const double r = uniform(0.01, 0.4);
            objects +=
                i % 2 ? offset_sphere(x, y, z, r) : offset_box(x, y, z, x + r, y + 2 * r, z + r);
        }
        objects +=
            R"(, {"type": "mesh", "material": "m", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                          "triangles": [[0, 1, 2]], "transform": {"translate": [@+1.2, @+0.3, @-0.5]}})";
        const Scene s =
            scene_from(at_offset(fmt::format(R"({{"format": "shadeval-scene/1", "name": "crowd",
          "image": {{"width": 67, "height": 45, "samples_per_pixel": 4}},
          "camera": {{"type": "{}", "position": [@+0.3, @+0.5, @+6], "look_at": [@, @, @], {}}},
          "lights": [{{"type": "directional", "direction": [-1, -2, -0.5]}}],
          "materials": {{"m": {{"kd": 0.6, "ks": 0.4, "shininess": 25}}}},
          "objects": [{}]}})",
                                             type, lens, objects),
                                 offset));
        expect_skips_bit_identical(s, fmt::format("trial {} ({}, offset {})", trial, type, offset));
    }
}

// A camera inside a crowd: spheres and boxes all around the eye, a third of them across the
// plane through the eye facing the view (whose image-plane rectangles are quarter planes,
// PrimaryCull::reaching_eye_plane_rect), a few around the eye itself; 1 spp (the 4 x 4
// blocks' lists) and 4 spp (the rows' walks), near and far from the origin: bit-identical
// to the render that skips nothing.
TEST(RenderPlanSkips, PrimaryCullingIsExactAroundTheEye) {
    Uniform uniform(20261225);
    for (int trial = 0; trial < 6; ++trial) {
        const double offset = trial % 3 == 0 ? 0.0 : (trial % 3 == 1 ? 1e4 : 1e6);
        std::string objects =
            R"({"type": "plane", "point": [@, @-2, @], "normal": [0, 1, 0], "material": "m"})";
        for (int i = 0; i < 240; ++i) {
            const double x = uniform(-3, 3), y = uniform(-2, 2);
            const double z = i % 3 == 0 ? uniform(-0.4, 0.4) : uniform(-3, 3);  // the eye plane
            const double r = i % 40 == 0 ? uniform(0.6, 1.2) : uniform(0.05, 0.5);
            objects += i % 2 ? offset_sphere(x, y, z, r)
                             : offset_box(x - r, y - r, z - r, x + r, y + r, z + r);
        }
        const Scene s =
            scene_from(at_offset(fmt::format(R"({{"format": "shadeval-scene/1", "name": "inside",
          "image": {{"width": 61, "height": 47, "samples_per_pixel": {}}},
          "camera": {{"type": "perspective", "position": [@, @, @], "look_at": [@+0.3, @-0.2, @-2], "fov_y": 70}},
          "lights": [{{"type": "point", "position": [@+1, @+2.5, @+1]}}],
          "materials": {{"m": {{"kd": 0.6, "ks": 0.4, "shininess": 25}}}},
          "objects": [{}]}})",
                                             trial < 3 ? 1 : 4, objects),
                                 offset));
        expect_skips_bit_identical(s, fmt::format("trial {} (offset {})", trial, offset));
    }
}

// The spheres and boxes' BVH (detail/object_bvh.h) must give exactly what testing them one
// by one gives: dense random crowds (hundreds of small spheres and boxes, many touching, some
// listed twice so that equal t must go to the object listed first, boxes sharing faces),
// both cameras, point and directional shadowed lights, near and far from the origin, rays one
// at a time and in lanes, both precisions. Trials 6 and up render the crowd at 17 x 13, so
// that most objects are smaller than a pixel: a batch's lanes then meet different objects
// and most of a primitive's lanes miss it (the lanes' per-group skipping, detail/intersect.h).
// Every render must equal the scalar one that tests each primitive.
TEST(RenderObjectBvh, BitIdenticalToTestingEachPrimitive) {
    Uniform uniform(20261217);
    for (int trial = 0; trial < 9; ++trial) {
        const double offset = trial % 3 == 0 ? 0.0 : (trial % 3 == 1 ? 1e4 : 1e6);
        const char* type = trial % 2 ? "orthographic" : "perspective";
        const std::string lens = trial % 2 ? R"("height": 7)" : R"("fov_y": 55)";
        std::string objects =
            R"({"type": "plane", "point": [@, @-1, @], "normal": [0, 1, 0], "material": "m0"})";
        for (int i = 0; i < 240; ++i) {
            const double x = uniform(-3, 3), z = uniform(-3, 3), r = uniform(0.05, 0.35);
            const double y = -1 + (i % 5 == 0 ? 0.0 : uniform(0, 0.5));
            std::string o;
            if (i % 3)
                o = fmt::format(
                    R"({{"type": "sphere", "center": [@{:+}, @{:+}, @{:+}], "radius": {}, "material": "m{}"}})",
                    x, y + r, z, r, i % 2);
            else  // boxes on a lattice of 0.25: many share faces or edges
                o = fmt::format(
                    R"({{"type": "box", "min": [@{:+}, @{:+}, @{:+}], "max": [@{:+}, @{:+}, @{:+}], "material": "m{}"}})",
                    0.25 * std::floor(4 * x), -1.0, 0.25 * std::floor(4 * z),
                    0.25 * std::floor(4 * x) + 0.25, -1.0 + 0.25 * (1 + i % 3),
                    0.25 * std::floor(4 * z) + 0.25, i % 2);
            objects += ", " + o;
            if (i % 17 == 0) objects += ", " + o;  // listed twice: equal t everywhere
        }
        const Scene s =
            scene_from(at_offset(fmt::format(R"({{"format": "shadeval-scene/1", "name": "crowd",
          "image": {{"width": {}, "height": {}, "samples_per_pixel": {}}},
          "camera": {{"type": "{}", "position": [@+0.5, @+4, @+6], "look_at": [@, @-1, @], {}}},
          "lights": [{{"type": "directional", "direction": [-1, -2, -0.5]}},
                     {{"type": "point", "position": [@+2, @+3, @+1]}}],
          "materials": {{"m0": {{"kd": 0.6, "ks": 0.4, "shininess": 25}},
                        "m1": {{"color": [0.9, 0.3, 0.2], "kd": 0.7, "ks": 0.3, "shininess": 40, "specular": "blinn"}}}},
          "objects": [{}]}})",
                                             trial < 6 ? 61 : 17, trial < 6 ? 43 : 13,
                                             trial % 3 == 2 ? 4 : 1, type, lens, objects),
                                 offset));
        ASSERT_TRUE(make_plan(s).object_bvh);
        ASSERT_TRUE(make_plan(s).object_grids);  // the lanes' shadow rays use the light grids
        for (Precision p : {Precision::Double, Precision::Float}) {
            RenderOptions scalar;  // one ray at a time, every primitive tested
            scalar.precision = p;
            scalar.skip.ray_batches = false;
            scalar.skip.object_bvh = false;
            EXPECT_FALSE(make_plan(s, scalar.skip).object_bvh);
            const RenderResult b = render(s, scalar);
            for (bool lanes : {true, false})
                for (bool bvh : {true, false}) {
                    if (!lanes && !bvh) continue;  // that is b
                    RenderOptions o = scalar;
                    o.skip.ray_batches = lanes;
                    o.skip.object_bvh = bvh;
                    const RenderResult a = render(s, o);
                    EXPECT_TRUE(same_output(a, b))
                        << "trial " << trial << " " << type << " offset " << offset
                        << (p == Precision::Float ? " float" : " double") << (lanes ? " lanes" : "")
                        << (bvh ? " bvh" : "");
                    EXPECT_EQ(a.stats.shadow_rays, b.stats.shadow_rays);
                }
        }
    }
}

// The object light grids are planned from kObjectGridMinPrimitives spheres and boxes and
// kObjectGridMinPerPixel of them per pixel, only with their BVH, and --explain says so.
TEST(RenderPlan, ObjectGridsFromEnoughObjectsPerPixel) {
    auto crowd = [](int n, int width, int height) {
        std::string objects;
        for (int i = 0; i < n; ++i)
            objects += fmt::format(
                R"({{"type": "sphere", "center": [{}, 0, -5], "radius": 0.1, "material": "m"}}, )",
                0.3 * i);
        objects +=
            R"({"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"})";
        return scene_from(fmt::format(R"({{"format": "shadeval-scene/1", "name": "c",
          "image": {{"width": {}, "height": {}}},
          "camera": {{"type": "perspective", "position": [0, 0, 0], "look_at": [0, 0, -1], "fov_y": 50}},
          "lights": [{{"type": "point", "position": [0, 5, 0]}}], "materials": {{"m": {{}}}},
          "objects": [{}]}})",
                                      width, height, objects));
    };
    // 64 objects: planned at 40 x 80 (3200 pixels: 0.02 per pixel), not at 41 x 80.
    EXPECT_TRUE(make_plan(crowd(64, 40, 80)).object_grids);
    EXPECT_FALSE(make_plan(crowd(64, 41, 80)).object_grids);
    EXPECT_FALSE(make_plan(crowd(63, 10, 10)).object_grids);  // too few, however small
    Skips no_bvh;
    no_bvh.object_bvh = false;
    EXPECT_FALSE(make_plan(crowd(64, 10, 10), no_bvh).object_grids);
    const Scene s = crowd(64, 10, 10);
    EXPECT_NE(make_plan(s).explain(s).find("through each light's grid"), std::string::npos);
    EXPECT_EQ(make_plan(crowd(8, 10, 10)).explain(s).find("through each light's grid"),
              std::string::npos);
}

// Rays in lanes (16 at a time, shaded in lanes where they all hit one object) must give
// exactly what one ray at a time gives, on every path: each shape (with meshes flat and
// smooth, lanes inside one mesh and across shapes), both cameras, directional and point
// lights (inverse-square, without shadows, a light on the surface), Phong and Blinn, integer
// and fractional exponents (pow), both Fresnel models, ks = 0, more than 32 lights (two
// shadow words), image widths that are not multiples of 16, 1 spp, grids and adaptive.
TEST(RenderLanes, BitIdenticalToOneRayAtATime) {
    Uniform uniform(977);
    for (int trial = 0; trial < 10; ++trial) {
        const double offset = trial % 3 == 0 ? 0.0 : (trial % 3 == 1 ? 1e3 : 1e5);
        const bool ortho = trial % 2 == 1;
        const int spp = trial % 4 == 0 ? 1 : (trial % 4 == 1 ? 4 : (trial % 4 == 2 ? 9 : 16));
        std::string objects =
            R"({"type": "plane", "point": [@, @-1.5, @], "normal": [0.05, 1, 0.02], "material": "m0"},
               {"type": "sphere", "center": [@-1.2, @, @-0.5], "radius": 1.1, "material": "m1"},
               {"type": "box", "min": [@+0.4, @-1.5, @-1], "max": [@+1.9, @+0.2, @+0.4], "material": "m2"},
               {"type": "mesh", "smooth": true, "material": "m3",
                "vertices": [[0, 0, 0], [1.2, 0, 0], [0, 1.2, 0], [0, 0, 1.2]],
                "triangles": [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
                "transform": {"translate": [@-0.3, @-1.4, @+1.2], "rotate": [0, 35, 0]}},
               {"type": "mesh", "material": "m4",
                "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
                "triangles": [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
                "transform": {"translate": [@+1.6, @+0.4, @+0.8], "rotate": [20, 10, 0]}})";
        for (int i = 0; i < 6; ++i)
            objects += fmt::format(
                R"(, {{"type": "sphere", "center": [@{:+}, @{:+}, @{:+}], "radius": {}, "material": "m{}"}})",
                uniform(-2.5, 2.5), uniform(-1, 1.5), uniform(-2, 1), uniform(0.05, 0.3), i % 5);
        std::string materials;
        const char* models[] = {"phong", "blinn"};
        const char* fresnels[] = {"none", "schlick", "exact"};
        for (int m = 0; m < 5; ++m) {
            const double shininess = m == 2 ? 37.5 : (m == 3 ? 0.0 : double(1 + 30 * m));
            materials += fmt::format(
                R"({}"m{}": {{"color": [{}, {}, {}], "ka": 0.2, "kd": 0.6, "ks": {}, "shininess": {},
                     "specular": "{}", "fresnel": "{}", "ior": 1.6}})",
                m ? ", " : "", m, uniform(0, 1), uniform(0, 1), uniform(0, 1), m == 4 ? 0.0 : 0.7,
                shininess, models[(m + trial) % 2], fresnels[(m + trial) % 3]);
        }
        std::string lights =
            R"({"type": "directional", "direction": [-1, -2, -0.7], "color": [1, 0.9, 0.8]},
               {"type": "point", "position": [@+3, @+4, @+3], "falloff": "inverse_square", "intensity": 30},
               {"type": "point", "position": [@-3, @+2, @+2], "shadows": false, "intensity": 0.4},
               {"type": "point", "position": [@-1.2, @+1.1, @-0.5], "intensity": 0.2})";  // on the
                                                                                          // sphere
        const int extra = trial == 4 ? 33 : 0;  // 37 lights: a second shadow word
        for (int i = 0; i < extra; ++i)
            lights += fmt::format(
                R"(, {{"type": "point", "position": [@{:+}, @{:+}, @{:+}], "intensity": 0.02}})",
                uniform(-4, 4), uniform(1, 5), uniform(-2, 4));
        const std::string camera =
            ortho
                ? R"("type": "orthographic", "position": [@+0.4, @+1.8, @+7], "look_at": [@, @, @], "height": 6)"
                : R"("type": "perspective", "position": [@+0.4, @+1.8, @+7], "look_at": [@, @, @], "fov_y": 50)";
        const Scene s = scene_from(
            at_offset(fmt::format(R"({{"format": "shadeval-scene/1", "name": "lanes",
              "image": {{"width": {}, "height": 29, "samples_per_pixel": {}}},
              "camera": {{{}}}, "ambient": [0.1, 0.1, 0.1],
              "lights": [{}], "materials": {{{}}}, "objects": [{}]}})",
                                  37 + 5 * trial, spp, camera, lights, materials, objects),
                      offset));
        for (Precision p : {Precision::Double, Precision::Float})
            for (bool adaptive : {false, true}) {
                RenderOptions lanes, one;
                lanes.precision = one.precision = p;
                lanes.adaptive = one.adaptive = adaptive;
                one.skip.ray_batches = false;
                const RenderResult a = render(s, lanes), b = render(s, one);
                EXPECT_TRUE(same_output(a, b))
                    << "trial " << trial << (p == Precision::Float ? " float" : " double")
                    << (adaptive ? " adaptive" : "");
                EXPECT_EQ(a.stats.shadow_rays, b.stats.shadow_rays) << "trial " << trial;
                EXPECT_EQ(a.stats.primary_rays, b.stats.primary_rays) << "trial " << trial;
            }
    }
}

// Primary and shadow rays answered by the camera's and the lights' grids (triangle_grid.h)
// instead of the BVH: the same image, aux and ray counts, with closed meshes shadowing
// themselves (smooth and flat), a point light inside a torus' hole and one level with a
// mesh's vertices (triangles across its cube's faces), a directional light, other shapes in
// between, near and far from the origin, both cameras, both precisions, one sample and a
// 3 x 3 grid.
TEST(RenderTriangleGrids, BitIdenticalToTheBvh) {
    // A torus of 2 * 24 * 10 triangles around the y axis, as inline JSON.
    std::string vertices, triangles;
    const int nu = 24, nv = 10;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const double a = 2 * M_PI * i / nu, b = 2 * M_PI * j / nv;
            vertices += fmt::format("{}[{}, {}, {}]", vertices.empty() ? "" : ", ",
                                    (1 + 0.4 * std::cos(b)) * std::cos(a), 0.4 * std::sin(b),
                                    (1 + 0.4 * std::cos(b)) * std::sin(a));
            const int p00 = i * nv + j, p10 = ((i + 1) % nu) * nv + j, p01 = i * nv + (j + 1) % nv,
                      p11 = ((i + 1) % nu) * nv + (j + 1) % nv;
            triangles += fmt::format("{}[{}, {}, {}], [{}, {}, {}]", triangles.empty() ? "" : ", ",
                                     p00, p01, p11, p00, p11, p10);
        }
    for (int trial = 0; trial < 4; ++trial) {
        const double offset = trial == 0 ? 0.0 : (trial == 1 ? 1e3 : (trial == 2 ? 1e5 : 0.0));
        const int spp = trial == 3 ? 9 : 1;
        const std::string mesh = fmt::format(
            R"({{"type": "mesh", "smooth": {}, "material": "m", "vertices": [{}], "triangles": [{}],
                 "transform": {{"rotate": [{}, 20, 0], "translate": [@{:+}, @+0.2, @]}}}})",
            trial % 2 ? "false" : "true", vertices, triangles, 25 + 10 * trial, -0.3 * trial);
        const Scene s =
            scene_from(at_offset(fmt::format(R"({{"format": "shadeval-scene/1", "name": "grids",
              "image": {{"width": 61, "height": 45, "samples_per_pixel": {}}},
              "camera": {{"type": {}, "position": [@+0.5, @+2.5, @+4.5], "look_at": [@, @, @]}},
              "ambient": [0.1, 0.1, 0.1],
              "lights": [{{"type": "directional", "direction": [-0.6, -1, -0.5]}},
                         {{"type": "point", "position": [@, @+0.2, @], "intensity": 0.5}},
                         {{"type": "point", "position": [@-3, @+0.2, @+3], "falloff": "inverse_square", "intensity": 9}}],
              "materials": {{"m": {{"color": [0.8, 0.6, 0.3], "kd": 0.7, "ks": 0.5, "shininess": 40}}}},
              "objects": [{},
                {{"type": "plane", "point": [@, @-0.9, @], "normal": [0, 1, 0], "material": "m"}},
                {{"type": "sphere", "center": [@+1.4, @+0.9, @+0.3], "radius": 0.3, "material": "m"}}]}})",
                                             spp,
                                             trial == 3 ? R"("orthographic", "height": 4)"
                                                        : R"("perspective", "fov_y": 45)",
                                             mesh),
                                 offset));
        for (Precision p : {Precision::Double, Precision::Float}) {
            RenderOptions grids, bvh;
            grids.precision = bvh.precision = p;
            bvh.skip.triangle_grids = false;
            const RenderResult a = render(s, grids), b = render(s, bvh);
            const std::string what =
                fmt::format("trial {} {}", trial, p == Precision::Float ? "float" : "double");
            EXPECT_TRUE(same_output(a, b)) << what;
            EXPECT_EQ(a.stats.shadow_rays, b.stats.shadow_rays) << what;
            // Shadows of every kind are present: the torus on the floor and on itself.
            size_t shadowed = 0;
            for (uint32_t bits : a.aux.shadow) shadowed += bits != 0 ? 1 : 0;
            EXPECT_GT(shadowed, a.aux.shadow.size() / 10) << what;
        }
    }
}

TEST(RenderGuarantees, FloatAgreesWithDouble) {
    for (double offset : {0.0, 1e5}) {
        const Scene s = scene_from(mixed_scene(offset));
        RenderOptions f;
        f.precision = Precision::Float;
        const RenderResult a = render(s), b = render(s, f);
        // Compare where the float render sees the same object and shadows (else the pixel
        // legitimately flips) and away from edges (any 3x3 neighbour differing).
        double max_err = 0.0;
        int compared = 0, flipped = 0;
        for (int j = 1; j + 1 < a.height; ++j)
            for (int i = 1; i + 1 < a.width; ++i) {
                bool interior = true;
                const size_t p = size_t(j) * size_t(a.width) + size_t(i);
                for (int dj = -1; dj <= 1; ++dj)
                    for (int di = -1; di <= 1; ++di) {
                        const size_t q = size_t(j + dj) * size_t(a.width) + size_t(i + di);
                        interior = interior && a.aux.id[q] == a.aux.id[p] &&
                                   a.aux.shadow[q] == a.aux.shadow[p];
                    }
                if (!interior) continue;
                if (a.aux.id[p] != b.aux.id[p] || a.aux.shadow[p] != b.aux.shadow[p]) {
                    ++flipped;
                    continue;
                }
                for (int c = 0; c < 3; ++c)
                    max_err = std::max(max_err, double(std::abs(a.rgb[3 * p + size_t(c)] -
                                                                b.rgb[3 * p + size_t(c)])));
                ++compared;
            }
        EXPECT_GT(compared, 1000);
        EXPECT_EQ(flipped, 0) << "offset " << offset;
        // Float shading of values around 1: a few ulps of float, times the highlight slope.
        EXPECT_LT(max_err, 2e-4) << "offset " << offset;
        std::fprintf(stderr, "offset %g: float vs double max interior error %.3g over %d pixels\n",
                     offset, max_err, compared);
    }
}

TEST(RenderGuarantees, NoNaNOrInfAndContactShadowsStayAttached) {
    // A unit sphere resting on the plane y = -1 under a sun from straight above: every
    // plane point within the sphere's footprint is shadowed, right up to the contact point.
    for (Precision p : {Precision::Double, Precision::Float}) {
        for (double offset : {0.0, 1e5}) {
            const Scene s =
                scene_from(at_offset(R"({"format": "shadeval-scene/1", "name": "contact",
              "image": {"width": 64, "height": 64},
              "camera": {"type": "perspective", "position": [@, @-0.9, @+3], "look_at": [@, @-1, @], "fov_y": 50},
              "lights": [{"type": "directional", "direction": [0, -1, 0]}],
              "materials": {"m": {"kd": 1}},
              "objects": [{"type": "sphere", "center": [@, @, @], "radius": 1, "material": "m"},
                          {"type": "plane", "point": [@, @-1, @], "normal": [0, 1, 0], "material": "m"}]})",
                                     offset));
            RenderOptions o;
            o.precision = p;
            const RenderResult r = render(s, o);
            const CameraRays rays(s);
            int under = 0;
            for (int j = 0; j < r.height; ++j)
                for (int i = 0; i < r.width; ++i) {
                    const size_t pix = size_t(j) * size_t(r.width) + size_t(i);
                    for (int c = 0; c < 3; ++c)
                        ASSERT_TRUE(std::isfinite(r.rgb[3 * pix + size_t(c)]));
                    if (r.aux.id[pix] != 1u) continue;
                    const CameraRay ray = rays.world(i + 0.5, j + 0.5);
                    const double t = (offset - 1 - ray.origin.y) / ray.dir.y;
                    const dv hit = ray.origin + t * ray.dir;
                    const double rho = std::hypot(hit.x - offset, hit.z - offset);
                    if (rho < 0.98) {
                        EXPECT_EQ(r.aux.shadow[pix] & 1u, 1u) << "leak at rho " << rho;
                        EXPECT_EQ(r.rgb[3 * pix], 0.0f);
                        ++under;
                    } else if (rho > 1.02) {
                        EXPECT_EQ(r.aux.shadow[pix] & 1u, 0u) << "acne at rho " << rho;
                    }
                }
            EXPECT_GT(under, 20);
        }
    }
}

}  // namespace
}  // namespace shadeval

namespace shadeval {
namespace {

TEST(RenderAdaptive, RefinesOnlyWhereNeededWithinItsStatedError) {
    // Adaptive k = 4: the full grid at silhouettes, shadow edges and steep highlights; the
    // centre sample elsewhere. Against the full 4 x 4 render, refined pixels are exact and
    // the others differ by the within-pixel variation of smooth shading.
    Scene s = scene_from(mixed_scene(0.0));
    s.image.width = 256;  // large enough that edges are a minority of pixels
    s.image.height = 192;
    RenderOptions full, adaptive;
    full.grid_k = adaptive.grid_k = 4;
    adaptive.adaptive = true;
    const RenderResult a = render(s, full), b = render(s, adaptive);
    const size_t npix = size_t(a.width) * size_t(a.height);
    EXPECT_GT(b.stats.supersampled_pixels, 0u);
    EXPECT_LT(b.stats.supersampled_pixels, npix / 2);
    EXPECT_LT(b.stats.primary_rays, a.stats.primary_rays / 2);
    double max_err = 0.0;
    for (size_t p = 0; p < npix * 3; ++p)
        max_err = std::max(max_err, double(std::abs(a.rgb[p] - b.rgb[p])));
    // The criterion bounds the spread of centre values in each unrefined 3x3 neighbourhood
    // by the threshold (1/256); smooth shading varies less than that across one pixel.
    EXPECT_LT(max_err, 1.0 / 256.0);
    std::fprintf(stderr, "adaptive: %llu of %zu pixels refined, max error %.3g\n",
                 (unsigned long long)b.stats.supersampled_pixels, npix, max_err);
}

}  // namespace
}  // namespace shadeval

namespace shadeval {
namespace {

TEST(RenderFormula, EqualTBetweenMeshesGoesToTheObjectListedFirst) {
    // Two identical grids of triangles: every hit is a tie, and object 0 must win it.
    std::string verts, tris;
    const int n = 12;
    for (int y = 0; y <= n; ++y)
        for (int x = 0; x <= n; ++x)
            verts += fmt::format("{}[{}, {}, 0]", verts.empty() ? "" : ", ", x * 4.0 / n - 2,
                                 y * 4.0 / n - 2);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            const int a = y * (n + 1) + x, b = a + 1, c = a + n + 1, d = c + 1;
            tris += fmt::format("{}[{}, {}, {}], [{}, {}, {}]", tris.empty() ? "" : ", ", a, b, d,
                                a, d, c);
        }
    const std::string mesh = fmt::format(
        R"({{"type": "mesh", "smooth": false, "material": "m", "vertices": [{}], "triangles": [{}]}})",
        verts, tris);
    const Scene s = scene_from(fmt::format(R"({{"format": "shadeval-scene/1", "name": "tie",
      "image": {{"width": 40, "height": 30}},
      "camera": {{"type": "perspective", "position": [0.3, 0.2, 3], "look_at": [0, 0, 0], "fov_y": 60}},
      "materials": {{"m": {{}}}},
      "objects": [{0}, {0}]}})",
                                           mesh));
    for (Precision p : {Precision::Double, Precision::Float}) {
        RenderOptions o;
        o.precision = p;
        const RenderResult r = render(s, o);
        size_t hits = 0;
        for (uint32_t id : r.aux.id) {
            EXPECT_NE(id, 1u);
            hits += id == 0u;
        }
        EXPECT_GT(hits, r.aux.id.size() / 2);
    }
}

}  // namespace
}  // namespace shadeval
