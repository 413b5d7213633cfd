// probe_samples (reference/probe.h) through the object BVH gives exactly the facts of testing
// every object: a crowd of touching and stacked spheres and boxes on a plane, with a point
// light and a directional one, each sample's hit, its t and each light's occluder flags
// against a test of every object with the same kernels and rules, written out here.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include "reference/detail/geometry.h"
#include "reference/detail/intersect.h"
#include "reference/probe.h"
#include "scene/loader.h"

namespace shadeval {
namespace {

Scene crowd_scene(uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    // The point light sits 5e-4 above the first box's roof: rays toward it that rise steeply
    // from below the roof cross it within the band before the light (far occluders).
    std::string objects =
        R"({"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "m"}, )"
        R"({"type": "box", "min": [2, 0, 2], "max": [3, 1.8, 3], "material": "m"})";
    for (int k = 0; k < 400; ++k) {
        const double x = std::floor(u(rng) * 20.0) - 10.0, z = std::floor(u(rng) * 20.0) - 10.0;
        if (k % 3 == 0) {  // boxes on the ground, some stacked on others' roofs
            const double y = k % 6 == 0 ? 1.0 : 0.0;
            objects += fmt::format(
                R"(, {{"type": "box", "min": [{}, {}, {}], "max": [{}, {}, {}], "material": "m"}})",
                x, y, z, x + 1.0, y + 1.0, z + 0.5 + 0.5 * u(rng));
        } else {  // spheres resting on the ground, or 5e-4 above it (within the band)
            const double r = 0.2 + 0.3 * u(rng);
            objects += fmt::format(
                R"(, {{"type": "sphere", "center": [{}, {}, {}], "radius": {}, "material": "m"}})",
                x + 0.5, r + (k % 4 == 1 ? 5e-4 : 0.0), z + 0.5, r);
        }
    }
    const LoadResult r = load_scene_text(fmt::format(R"({{"format": "shadeval-scene/1", "name": "p",
      "image": {{"width": 64, "height": 48}},
      "camera": {{"type": "perspective", "position": [14, 9, 16], "look_at": [0, 0, 0], "fov_y": 50}},
      "lights": [{{"type": "point", "position": [2.5, 1.8005, 2.5], "shadows": true}},
                 {{"type": "directional", "direction": [-0.5, -1, -0.3], "shadows": true}}],
      "materials": {{"m": {{}}}}, "objects": [{}]}})",
                                                     objects),
                                         "probe.json");
    EXPECT_TRUE(r.scene) << r.error;
    return *r.scene;
}

// The facts of one sample by testing every object (eye-relative, as the probe traces).
struct BruteForce {
    const Scene& s;
    dvec3 eye;
    struct Hit {
        uint32_t object = kNoObject;
        double t = std::numeric_limits<double>::infinity();
        int axis = 0;
    };
    Hit closest(const Ray<double>& ray) const {
        Hit best;
        for (uint32_t i = 0; i < s.objects.size(); ++i) {
            double t = -1.0;
            int axis = 0;
            const Shape& shape = s.objects[i].shape;
            if (const auto* sp = std::get_if<Sphere>(&shape)) {
                double t0, t1;
                if (sphere_roots(ray, sp->center - eye, sp->radius, t0, t1)) t = t0 > 0.0 ? t0 : t1;
            } else if (const auto* p = std::get_if<Plane>(&shape)) {
                detail::PlaneP<double> pl{p->point - eye, p->normal, i};
                if (!detail::intersect(ray, pl, t)) t = -1.0;
            } else if (const auto* b = std::get_if<Box>(&shape)) {
                double tn, tf;
                int an, af;
                if (box_span(ray, b->min - eye, b->max - eye, tn, tf, an, af)) {
                    t = tn > 0.0 ? tn : tf;
                    axis = tn > 0.0 ? an : af;
                }
            }
            if (t > 0.0 && (t < best.t || (t == best.t && i < best.object))) best = {i, t, axis};
        }
        return best;
    }
    bool any(const Ray<double>& ray, double t_max, uint32_t from) const {
        auto inside = [&](double t) { return t > 0.0 && t < t_max; };
        for (uint32_t i = 0; i < s.objects.size(); ++i) {
            const Shape& shape = s.objects[i].shape;
            if (const auto* sp = std::get_if<Sphere>(&shape)) {
                double t0, t1;
                if (!sphere_roots(ray, sp->center - eye, sp->radius, t0, t1)) continue;
                if (i == from ? inside(far_root_from_zero(t0, t1)) : inside(t0) || inside(t1))
                    return true;
            } else if (const auto* p = std::get_if<Plane>(&shape)) {
                detail::PlaneP<double> pl{p->point - eye, p->normal, i};
                double t;
                if (i != from && detail::intersect(ray, pl, t) && inside(t)) return true;
            } else if (const auto* b = std::get_if<Box>(&shape)) {
                double tn, tf;
                int an, af;
                if (!box_span(ray, b->min - eye, b->max - eye, tn, tf, an, af)) continue;
                if (i == from ? inside(far_root_from_zero(tn, tf)) : inside(tn) || inside(tf))
                    return true;
            }
        }
        return false;
    }
};

TEST(Probe, ObjectBvhGivesTheFactsOfTestingEveryObject) {
    for (uint32_t seed : {1u, 2u}) {
        const Scene s = crowd_scene(seed);
        const BruteForce brute{s, s.camera.position};
        const CameraRays rays(s);
        constexpr double kBand = 1e-3;
        ProbeOptions opt;
        opt.shadow_band = kBand;
        opt.threads = 1;
        int hits = 0, near = 0, far = 0, mismatches = 0;
        probe_samples(s, opt, [&](int x, int y, const SampleFacts& f) {
            const CameraRay cam = rays.eye_relative(x + 0.5, y + 0.5);
            const Ray<double> ray{cam.origin, cam.dir};
            const BruteForce::Hit h = brute.closest(ray);
            bool same = f.object == h.object;
            if (same && h.object != kNoObject) {
                ++hits;
                same = f.t == h.t && f.lights.size() == 2;
                const dvec3 p = ray.origin + h.t * ray.dir;
                for (size_t i = 0; same && i < 2; ++i) {
                    const LightFacts& lf = f.lights[i];
                    const dvec3 l =
                        i == 0 ? glm::normalize(s.lights[0].position - s.camera.position - p)
                               : -glm::normalize(s.lights[1].direction);
                    const double d = i == 0 ? lf.distance : std::numeric_limits<double>::infinity();
                    const bool n = brute.any({p, l}, std::min(kBand, d), h.object);
                    const bool fo = i == 0 && d > kBand &&
                                    brute.any({p + (d - kBand) * l, l}, kBand, kNoObject);
                    same = same && lf.near_occluder == n && lf.far_occluder == fo;
                    near += n;
                    far += fo;
                }
            }
            mismatches += !same;
            EXPECT_TRUE(same) << "seed " << seed << " pixel (" << x << ", " << y << ")";
        });
        EXPECT_EQ(mismatches, 0);
        // The crowd fills most of the image, and both bands find occluders (near ones only
        // where objects touch: a few pixels at this size).
        EXPECT_GT(hits, 2000) << "seed " << seed;
        EXPECT_GT(near, 0) << "seed " << seed;
        EXPECT_GT(far, 10) << "seed " << seed;
    }
}

}  // namespace
}  // namespace shadeval
