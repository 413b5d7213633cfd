// What POV-Ray 3.7 computes differently from the spec, found by looking at the scene (not at
// any image). Each id is documented in docs/povray.md; the facts are in the povray-3.7 notes.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include "exporters/pov/near_pairs.h"
#include "exporters/pov/pov_writer.h"

namespace shadeval::pov {

namespace {

// POV-Ray's ray tolerances (source/backend/configbackend.h, lighting/point.cpp).
constexpr double kShadowTolerance = 1e-3;  // shadow rays count hits at 1e-3 < t < dist - 1e-3
constexpr double kMinHit = 1e-4;           // other rays ignore hits nearer than this
constexpr double kMaxHit = 1e7;            // ... and beyond this

bool bounds_of(const Shape& shape, Bounds& b) {
    if (auto* s = std::get_if<Sphere>(&shape)) {
        b.add(s->center - dvec3(s->radius));
        b.add(s->center + dvec3(s->radius));
    } else if (auto* x = std::get_if<Box>(&shape)) {
        b.add(x->min);
        b.add(x->max);
    } else if (auto* m = std::get_if<Mesh>(&shape)) {
        for (const auto& p : m->positions) b.add(p);
    } else {
        return false;
    }
    return true;
}

// Signed distances of a bound's corners to a plane: [min, max].
std::pair<double, double> plane_range(const Plane& p, const Bounds& b) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int c = 0; c < 8; ++c) {
        const dvec3 q{c & 1 ? b.hi.x : b.lo.x, c & 2 ? b.hi.y : b.lo.y, c & 4 ? b.hi.z : b.lo.z};
        const double d = glm::dot(p.normal, q - p.point);
        lo = std::min(lo, d);
        hi = std::max(hi, d);
    }
    return {lo, hi};
}

double distance_to_bounds(const dvec3& p, const Bounds& b) {
    return glm::length(glm::max(glm::max(b.lo - p, p - b.hi), dvec3(0.0)));
}

// Whether the surfaces of two objects come within `tol` of each other (conservative: may say
// yes for bounds that touch while the surfaces do not; a sphere tested exactly). `ba` and `bb`:
// the shapes' bounds when the caller has them (a mesh's take a pass over its vertices).
bool surfaces_near(const Shape& a, const Shape& b, double tol, const Bounds* ba_given = nullptr,
                   const Bounds* bb_given = nullptr) {
    const auto* pa = std::get_if<Plane>(&a);
    const auto* pb = std::get_if<Plane>(&b);
    if (pa && pb) {
        const double c = std::abs(glm::dot(pa->normal, pb->normal));
        return c < 1.0 - 1e-15 || std::abs(glm::dot(pa->normal, pb->point - pa->point)) <= tol;
    }
    if (pa || pb) {
        const Plane& p = pa ? *pa : *pb;
        const Shape& other = pa ? b : a;
        if (auto* s = std::get_if<Sphere>(&other))
            return std::abs(glm::dot(p.normal, s->center - p.point)) <= s->radius + tol;
        Bounds bb;
        if (const Bounds* given = pa ? bb_given : ba_given)
            bb = *given;
        else
            bounds_of(other, bb);
        const auto [lo, hi] = plane_range(p, bb);
        return lo <= tol && hi >= -tol;
    }
    const auto* sa = std::get_if<Sphere>(&a);
    const auto* sb = std::get_if<Sphere>(&b);
    if (sa && sb) {
        const double d = glm::length(sa->center - sb->center);
        return d <= sa->radius + sb->radius + tol && d >= std::abs(sa->radius - sb->radius) - tol;
    }
    Bounds ba, bb;
    if (ba_given)
        ba = *ba_given;
    else
        bounds_of(a, ba);
    if (bb_given)
        bb = *bb_given;
    else
        bounds_of(b, bb);
    if (sa || sb) {
        const Sphere& s = sa ? *sa : *sb;
        return distance_to_bounds(s.center, sa ? bb : ba) <= s.radius + tol;
    }
    return glm::all(glm::lessThanEqual(ba.lo, bb.hi + tol)) &&
           glm::all(glm::lessThanEqual(bb.lo, ba.hi + tol));
}

// Where POV-Ray's shadow tolerance can light what the spec shadows: two surfaces within 1e-3
// of each other (contact, intersection, a mesh's own concave creases) or a point light within
// 1e-3 of a surface, in a scene where some light casts shadows. The first few, in object order.
std::string contact_shadows(const Scene& s) {
    if (std::none_of(s.lights.begin(), s.lights.end(), [](const Light& l) { return l.shadows; }))
        return {};
    std::string where;
    auto full = [&] { return where.size() >= 200; };
    auto note = [&](std::string what) {
        if (!full()) where += (where.empty() ? "" : "; ") + what;
    };
    const size_t n = s.objects.size();
    std::vector<Bounds> bounds(n);
    std::vector<bool> bounded(n);
    for (size_t i = 0; i < n; ++i) bounded[i] = bounds_of(s.objects[i].shape, bounds[i]);
    NearPairs pairs(bounds, bounded, kShadowTolerance);
    std::vector<uint32_t> partners;
    for (uint32_t i = 0; i < n && !full(); ++i) {
        if (std::holds_alternative<Mesh>(s.objects[i].shape) &&
            std::get<Mesh>(s.objects[i].shape).triangles.size() > 1)
            note(fmt::format("mesh object {} (its own edges)", i));
        pairs.partners(i, partners);
        for (size_t k = 0; k < partners.size() && !full(); ++k) {
            const uint32_t j = partners[k];
            if (surfaces_near(s.objects[i].shape, s.objects[j].shape, kShadowTolerance, &bounds[i],
                              &bounds[j]))
                note(fmt::format("objects {} and {}", i, j));
        }
    }
    for (size_t li = 0; li < s.lights.size() && !full(); ++li) {
        const Light& l = s.lights[li];
        if (!l.shadows || l.type != LightType::Point) continue;
        for (size_t i = 0; i < n && !full(); ++i) {
            Sphere dot{l.position, kShadowTolerance};
            if (surfaces_near(dot, s.objects[i].shape, 0.0))
                note(fmt::format("light {} and object {}", li, i));
        }
    }
    return where;
}

// Hits beyond 1e7 from the eye are ignored by POV-Ray: finite geometry that far, or a plane
// whose horizon band of such hits is wider than a tenth of a pixel.
std::string far_geometry(const Scene& s) {
    const Camera& c = s.camera;
    const dvec3 eye = c.position;
    const double pixel_angle =
        c.type == CameraType::Perspective
            ? 2.0 * std::tan(c.fov_y * (3.14159265358979323846 / 360.0)) / double(s.image.height)
            : 0.0;
    for (size_t i = 0; i < s.objects.size(); ++i) {
        const Shape& shape = s.objects[i].shape;
        if (const auto* p = std::get_if<Plane>(&shape)) {
            const double h = std::abs(glm::dot(p->normal, eye - p->point));
            if (h > kMaxHit) return fmt::format("object {} (a plane {} from the eye)", i, h);
            // Orthographic rays all have direction f: t = h / |N.f| everywhere.
            if (c.type == CameraType::Orthographic) {
                const double nf = std::abs(glm::dot(p->normal, c.forward()));
                if (nf * kMaxHit < h + c.height * s.image.aspect())
                    return fmt::format("object {} (a plane seen edge-on)", i);
            } else if (h / kMaxHit > 0.1 * pixel_angle) {
                return fmt::format("object {} (a plane's horizon)", i);
            }
            continue;
        }
        Bounds b;
        bounds_of(shape, b);
        for (int k = 0; k < 8; ++k) {
            const dvec3 q{k & 1 ? b.hi.x : b.lo.x, k & 2 ? b.hi.y : b.lo.y,
                          k & 4 ? b.hi.z : b.lo.z};
            if (glm::length(q - eye) > kMaxHit) return fmt::format("object {}", i);
        }
    }
    return {};
}

// Primary rays ignore hits nearer than 1e-4: geometry that close to a perspective eye (or to
// an orthographic camera's origin plane) may vanish.
std::string near_geometry(const Scene& s) {
    const Camera& c = s.camera;
    for (size_t i = 0; i < s.objects.size(); ++i) {
        const Shape& shape = s.objects[i].shape;
        if (c.type == CameraType::Perspective) {
            Sphere eye{c.position, kMinHit};
            if (surfaces_near(eye, shape, 0.0)) return fmt::format("object {}", i);
            continue;
        }
        // The slab 0 <= depth <= 1e-4 in front of the orthographic image rectangle.
        const dvec3 f = c.forward(), r = c.right(), u = c.true_up();
        const double hw = 0.5 * c.height * s.image.aspect(), hh = 0.5 * c.height;
        Bounds slab;
        for (int k = 0; k < 8; ++k)
            slab.add(c.position + (k & 1 ? hw : -hw) * r + (k & 2 ? hh : -hh) * u +
                     (k & 4 ? kMinHit : 0.0) * f);
        if (const auto* p = std::get_if<Plane>(&shape)) {
            const auto [lo, hi] = plane_range(*p, slab);
            if (lo <= 0.0 && hi >= 0.0) return fmt::format("object {}", i);
            continue;
        }
        Bounds b;
        bounds_of(shape, b);
        Box box{b.lo, b.hi};
        Box slab_box{slab.lo, slab.hi};
        if (surfaces_near(box, slab_box, 0.0)) return fmt::format("object {}", i);
    }
    return {};
}

}  // namespace

std::vector<ModelDifference> model_differences(const Scene& s) {
    std::vector<ModelDifference> out;
    std::vector<bool> used(s.materials.size(), false);
    for (const auto& o : s.objects) used[size_t(o.material)] = true;
    const bool lit = !s.lights.empty();
    bool fresnel = false, phong_zero = false, blinn_zero = false;
    for (size_t i = 0; i < s.materials.size(); ++i) {
        const Material& m = s.materials[i];
        if (!used[i] || !lit || m.ks == 0.0) continue;
        fresnel |= m.fresnel != FresnelModel::None;
        phong_zero |= m.shininess == 0.0 && m.specular == SpecularModel::Phong;
        blinn_zero |= m.shininess == 0.0 && m.specular == SpecularModel::Blinn;
    }
    if (fresnel)
        out.push_back({"fresnel-highlights",
                       "POV-Ray 3.7 has no Fresnel weight on phong/specular highlights; exported "
                       "with W = 1 (ks as given)"});
    for (size_t i = 0; i < s.lights.size(); ++i)
        if (s.lights[i].type == LightType::Point && s.lights[i].falloff == Falloff::InverseSquare) {
            out.push_back({"inverse-square-falloff",
                           fmt::format("POV-Ray has no exact 1/d^2; light {} uses fade_power 2 "
                                       "with fade_distance {} and a compensated colour, "
                                       "I / (d^2 + {}), relative error fd^2/d^2",
                                       i, kInverseSquareFadeDistance,
                                       kInverseSquareFadeDistance * kInverseSquareFadeDistance)});
            break;
        }
    if (phong_zero)
        out.push_back({"shininess-zero",
                       "Phong with shininess 0: POV-Ray gives no highlight where R.V <= 0 (the "
                       "spec gives S = 1 wherever N.L > 0)"});
    if (phong_zero || blinn_zero)
        out.push_back({"light-cutoff",
                       "POV-Ray drops a light where N.L < 1e-10 (the spec where N.L <= 0); with "
                       "shininess 0 the lost highlight there is ks * I_L"});
    if (auto w = contact_shadows(s); !w.empty())
        out.push_back({"contact-shadows",
                       "POV-Ray's shadow rays ignore hits within 1e-3 of either end, so shadows "
                       "closer than that to the occluder are lost: " +
                           w});
    if (auto w = far_geometry(s); !w.empty())
        out.push_back({"far-geometry", "POV-Ray ignores hits beyond 1e7 units: " + w});
    if (auto w = near_geometry(s); !w.empty())
        out.push_back(
            {"near-geometry", "POV-Ray's camera rays ignore hits nearer than 1e-4: " + w});
    return out;
}

}  // namespace shadeval::pov
