// The scalar ray queries and the shading of one sample: the nearest hit of a primary ray
// (closest), the spec's shadow ray (occluded, with the per-thread shadow cache), the hit
// point and normal, and the radiance (shade). These define the image; the lane versions
// (detail/lanes.h) must give exactly their answers.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include <glm/geometric.hpp>

#include "reference/detail/geometry.h"
#include "reference/detail/hit.h"
#include "reference/detail/intersect.h"
#include "reference/detail/object_bvh.h"
#include "reference/detail/prepared.h"
#include "reference/detail/primary_cull.h"
#include "reference/detail/shading.h"
#include "reference/render.h"
#include "scene/scene.h"

namespace shadeval::detail {

// One sample: radiance plus what the edge mask needs.
struct SampleAux {
    uint32_t id = kNoObject, face = kNoObject;
};

template <typename T>
class Tracer {
  public:
    using V = vec3t<T>;
    Tracer(const Scene& scene, const Prepared<T>& prep)
        : scene_(scene), prep_(prep), camera_(scene) {}

    // Radiance of the sample at pixel coordinates (x, y). `bits` has shadow_channels words.
    // `cand`: what the primary ray may hit (PrimaryCull, for a rectangle containing (x, y)).
    // `last`: one Occluder per light, this thread's shadow cache.
    dvec3 sample(double x, double y, const Candidates& cand, SampleAux& aux, uint32_t* bits,
                 Occluder* last, uint64_t& shadow_rays) const {
        const CameraRay w = camera_.eye_relative(x, y);
        const Ray<T> ray{V(w.origin), V(w.dir)};
        return shade(ray, closest(ray, cand), aux, bits, last, shadow_rays);
    }

    static bool better(T t, uint32_t object, const Hit<T>& h) {
        // Nearest t > 0; on equal t the object listed first wins.
        return t > T(0) && t < std::numeric_limits<T>::infinity() &&
               (t < h.t || (t == h.t && object < h.object));
    }

    // The nearest hit among the candidates (all planes are always candidates).
    Hit<T> closest(const Ray<T>& ray, const Candidates& cand) const {
        Hit<T> h;
        if (cand.bvh) {
            T t_max = std::numeric_limits<T>::infinity(), b1, b2;
            uint32_t index;
            if (prep_.primary_grid.empty()
                    ? prep_.bvh.closest(ray, t_max, index, b1, b2)
                    : prep_.primary_grid.closest(prep_.bvh, ray, t_max, index, b1, b2)) {
                h.t = t_max;
                h.object = prep_.bvh.triangles().id(index).object;
                h.kind = HitKind::Triangle;
                h.prim = index;
                h.b1 = b1;
                h.b2 = b2;
            }
        }
        auto sphere = [&](uint32_t i) {
            const auto& s = prep_.spheres[i];
            T t0, t1;
            if (!intersect(ray, s, t0, t1)) return;
            const T t = t0 > T(0) ? t0 : t1;
            if (better(t, s.object, h)) h = {t, s.object, HitKind::Sphere, i, 0, 0, 0};
        };
        auto box = [&](uint32_t i) {
            const auto& b = prep_.boxes[i];
            T tn, tf;
            int an, af;
            if (!intersect(ray, b, tn, tf, an, af)) return;
            const bool entering = tn > T(0);
            const T t = entering ? tn : tf;
            if (better(t, b.object, h))
                h = {t, b.object, HitKind::Box, i, 0, 0, entering ? an : af};
        };
        for (const uint32_t i : cand.spheres) sphere(i);
        for (uint32_t i = 0; i < prep_.planes.size(); ++i) {
            const auto& p = prep_.planes[i];
            T t;
            if (!intersect(ray, p, t)) continue;
            if (better(t, p.object, h)) h = {t, p.object, HitKind::Plane, i, 0, 0, 0};
        }
        for (const uint32_t i : cand.boxes) box(i);
        if (cand.objects)  // the spheres and boxes in their BVH, up to the best t (with slack)
            walk_closest(
                prep_.objects, ray, [&] { return h.t * kBoxSlack<T>; },
                [&](const typename ObjectBvh<T>::Item& it) {
                    it.kind == HitKind::Sphere ? sphere(it.index) : box(it.index);
                });
        return h;
    }

    // Whether sphere i (box i) meets the shadow ray at 0 < t < t_max, from a point on object
    // `from` (whose own crossing at P it ignores): occluded()'s tests, one ray at a time.
    bool sphere_blocks(uint32_t i, const Ray<T>& ray, T t_max, uint32_t from) const {
        auto counts = [&](T t) { return t > T(0) && t < t_max; };
        const auto& s = prep_.spheres[i];
        if (s.object == from)
            return counts(sphere_far_crossing_from(ray.origin, ray.dir, s.center));
        T t0, t1;
        if (!intersect(ray, s, t0, t1)) return false;
        return counts(t0) || counts(t1);
    }
    bool box_blocks(uint32_t i, const Ray<T>& ray, T t_max, uint32_t from) const {
        auto counts = [&](T t) { return t > T(0) && t < t_max; };
        const auto& b = prep_.boxes[i];
        if (box_left_behind(ray, b)) return false;
        T tn, tf;
        int an, af;
        if (!intersect(ray, b, tn, tf, an, af)) return false;
        if (b.object == from) return counts(far_root_from_zero(tn, tf));
        return counts(tn) || counts(tf);
    }

    // vis_i = 0: the spec's shadow ray from P, ignoring only the crossing at P (on its own
    // sphere the other crossing is sphere_far_crossing_from, not a root). `last` is
    // the occluder this thread found last for this light (POV-Ray's shadow cache): it is
    // tested first, since neighbouring shadow rays tend to meet the same occluder. Any
    // order gives the same answer.
    bool occluded(size_t light, const Ray<T>& ray, T t_max, const Hit<T>& at,
                  Occluder& last) const {
        auto counts = [&](T t) { return t > T(0) && t < t_max; };
        auto sphere = [&](uint32_t i) { return sphere_blocks(i, ray, t_max, at.object); };
        auto plane = [&](uint32_t i) {
            const auto& p = prep_.planes[i];
            if (p.object == at.object) return false;  // a plane's only crossing is at P
            T t;
            return intersect(ray, p, t) && counts(t);
        };
        auto box = [&](uint32_t i) { return box_blocks(i, ray, t_max, at.object); };
        auto triangles = [&] {
            const uint32_t skip = at.kind == HitKind::Triangle ? at.prim : UINT32_MAX;
            const TriangleGrid<T>& grid = prep_.light_grids[light];
            return grid.empty() ? prep_.bvh.any(ray, t_max, skip)
                                : grid.any(prep_.bvh, ray, t_max, skip);
        };
        auto test = [&](HitKind kind, uint32_t i) {
            switch (kind) {
                case HitKind::Sphere:
                    return sphere(i);
                case HitKind::Plane:
                    return plane(i);
                case HitKind::Box:
                    return box(i);
                case HitKind::Triangle:
                    return triangles();
                case HitKind::None:
                    break;
            }
            return false;
        };
        const Occluder cached = last;
        if (cached.kind != HitKind::None && test(cached.kind, cached.index)) return true;
        auto found = [&](HitKind kind, uint32_t i) {
            last.cache(kind, i);
            return true;
        };
        const bool walk = !prep_.objects.empty();  // spheres and boxes in their BVH
        if (walk && walk_any(prep_.objects, ray, t_max, [&](const auto& it) {
                return !(cached.kind == it.kind && cached.index == it.index) &&
                       test(it.kind, it.index) && found(it.kind, it.index);
            }))
            return true;
        for (uint32_t i = 0; !walk && i < prep_.spheres.size(); ++i)
            if (!(cached.kind == HitKind::Sphere && cached.index == i) && sphere(i))
                return found(HitKind::Sphere, i);
        for (uint32_t i = 0; i < prep_.planes.size(); ++i)
            if (!(cached.kind == HitKind::Plane && cached.index == i) && plane(i))
                return found(HitKind::Plane, i);
        for (uint32_t i = 0; !walk && i < prep_.boxes.size(); ++i)
            if (!(cached.kind == HitKind::Box && cached.index == i) && box(i))
                return found(HitKind::Box, i);
        if (cached.kind != HitKind::Triangle && triangles()) return found(HitKind::Triangle, 0);
        return false;
    }

    // P from the primitive rather than from o + t d where that is more accurate: on a
    // triangle its barycentric combination (error relative to the triangle, not to the
    // distance travelled), on a box face the face's own coordinate. A shadow ray from a
    // P that rounding left just behind the surface could otherwise meet a neighbour at a
    // tiny t (float acne on concave meshes).
    V hit_point(const Ray<T>& ray, const Hit<T>& h) const {
        if (h.kind == HitKind::Triangle) {
            const auto& tri = prep_.bvh.triangles();
            return (T(1) - h.b1 - h.b2) * tri.p0(h.prim) + h.b1 * tri.p1(h.prim) +
                   h.b2 * tri.p2(h.prim);
        }
        V p = ray.origin + h.t * ray.dir;
        if (h.kind == HitKind::Box) {
            const auto& b = prep_.boxes[h.prim];
            const T face_lo = b.lo[h.axis], face_hi = b.hi[h.axis];
            p[h.axis] =
                std::abs(p[h.axis] - face_lo) <= std::abs(p[h.axis] - face_hi) ? face_lo : face_hi;
        }
        return p;
    }

    V facet_normal(uint32_t prim) const {
        const auto& tri = prep_.bvh.triangles();
        return glm::normalize(glm::cross(tri.p1(prim) - tri.p0(prim), tri.p2(prim) - tri.p0(prim)));
    }

    V surface_normal(const Hit<T>& h, const V& p) const {
        switch (h.kind) {
            case HitKind::Sphere:
                return glm::normalize(p - prep_.spheres[h.prim].center);
            case HitKind::Plane:
                return prep_.planes[h.prim].normal;
            case HitKind::Box: {
                V n(T(0));
                n[h.axis] = T(1);
                return n;  // flipped toward the viewer by the caller, giving the face's normal
            }
            case HitKind::Triangle: {
                const TriangleId tri = prep_.bvh.triangles().id(h.prim);
                const auto& m = prep_.meshes[tri.object];
                if (!m.smooth) return facet_normal(h.prim);
                const auto& ni = (*m.normal_indices)[tri.local];
                const V s = (T(1) - h.b1 - h.b2) * m.normals[ni[0]] + h.b1 * m.normals[ni[1]] +
                            h.b2 * m.normals[ni[2]];
                const T len = glm::length(s);
                return len > T(0) ? s / len : facet_normal(h.prim);
            }
            case HitKind::None:
                break;
        }
        return V(T(0));
    }

    // Where a primary ray met its object, as the shading needs it: P, N turned toward the
    // viewer, V, and the object's material. Sets aux (the edge mask's id and face).
    struct Surface {
        V p, n, v;
        const typename Prepared<T>::MaterialP* mat;
    };
    Surface surface(const Ray<T>& ray, const Hit<T>& hit, SampleAux& aux) const {
        aux.id = hit.object;
        aux.face = kNoObject;
        if (hit.kind == HitKind::Triangle && !prep_.meshes[hit.object].smooth)
            aux.face = prep_.bvh.triangles().id(hit.prim).local;
        Surface s;
        s.p = hit_point(ray, hit);
        s.n = surface_normal(hit, s.p);
        if (glm::dot(s.n, ray.dir) > T(0)) s.n = -s.n;
        s.v = prep_.orthographic ? prep_.view_dir : -ray.dir;
        s.mat = &prep_.materials[size_t(prep_.object_material[hit.object])];
        return s;
    }

    // L and the distance to light i from P; false when the light sits on the surface (no
    // direction: the light adds nothing there).
    bool light_direction(const typename Prepared<T>::LightP& light, const V& p, V& l,
                         T& dist) const {
        dist = std::numeric_limits<T>::infinity();
        if (light.directional) {
            l = light.to_light;
            return true;
        }
        const V to = light.position - p;
        dist = glm::length(to);
        if (!(dist > T(0))) return false;
        l = to / dist;
        return true;
    }

    // What an unshadowed light adds at a surface point with N.L > 0: I (kd (N.L) C + ks W S).
    V light_term(const Surface& s, const typename Prepared<T>::LightP& light, const V& l, T n_dot_l,
                 T dist) const {
        const auto& mat = *s.mat;
        V radiance = light.radiance;
        if (light.inverse_square) radiance = radiance / (dist * dist);
        V term = (mat.kd * n_dot_l) * mat.color;
        if (mat.do_specular) {
            T cosine;
            if (mat.specular == SpecularModel::Phong) {
                cosine = phong_cosine(s.n, l, s.v, n_dot_l);
            } else {
                const V h = light.constant_half ? light.half : half_vector(s.n, l, s.v);
                cosine = glm::dot(s.n, h);
            }
            const T sp = mat.int_shininess >= 0
                             ? integer_power(std::max(T(0), cosine), unsigned(mat.int_shininess))
                             : specular_lobe(cosine, mat.shininess);
            const T weight = mat.do_fresnel ? fresnel(mat.fresnel, n_dot_l, mat.ior) : T(1);
            term += V(mat.ks * weight * sp);
        }
        return radiance * term;
    }

    // The radiance along a primary ray that met `hit` (or nothing).
    dvec3 shade(const Ray<T>& ray, const Hit<T>& hit, SampleAux& aux, uint32_t* bits,
                Occluder* last, uint64_t& shadow_rays) const {
        clear_bits(bits);
        if (hit.kind == HitKind::None) {
            aux = SampleAux{};
            return scene_.background;
        }
        const Surface s = surface(ray, hit, aux);
        V color = s.mat->ambient_term;
        for (size_t i = 0; i < prep_.lights.size(); ++i) {
            const auto& light = prep_.lights[i];
            V l;
            T dist;
            if (!light_direction(light, s.p, l, dist)) continue;
            const T n_dot_l = glm::dot(s.n, l);
            const uint32_t bit = 1u << (i % 32);
            // No light reaches: attached shadow. Also where N.L is NaN: a sphere whose P rounds
            // onto its centre (radius under T's spacing at that distance) has no normal;
            // before, its own-sphere shadow test happened to hide the NaN.
            if (!(n_dot_l > T(0))) {
                if (light.shadows) bits[i / 32] |= bit;
                continue;
            }
            if (light.trace) {
                ++shadow_rays;
                if (occluded(i, Ray<T>{s.p, l}, dist, hit, last[i])) {
                    bits[i / 32] |= bit;
                    continue;
                }
            }
            color += light_term(s, light, l, n_dot_l, dist);
        }
        return dvec3(color);
    }

  protected:
    // One sample's shadow words to 0.
    void clear_bits(uint32_t* bits) const {
        if (prep_.shadow_channels == 1)  // the common case, without a call to memset
            bits[0] = 0;
        else
            std::fill(bits, bits + prep_.shadow_channels, 0u);
    }

    const Scene& scene_;
    const Prepared<T>& prep_;
    CameraRays camera_;
};

}  // namespace shadeval::detail
