#include "reference/probe.h"

#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "reference/detail/bvh.h"
#include "reference/detail/geometry.h"
#include "reference/detail/intersect.h"
#include "reference/detail/object_bvh.h"
#include "reference/render.h"

namespace shadeval {

namespace {

using V = dvec3;

enum class Kind { None, Sphere, Plane, Box, Triangle };

struct Hit {
    Kind kind = Kind::None;
    uint32_t object = kNoObject;
    uint32_t prim = 0;  // sphere/plane/box slot, or the BVH triangle index
    double t = std::numeric_limits<double>::infinity();
    double b1 = 0.0, b2 = 0.0;
    int axis = 0;
};

class Tracer {
  public:
    explicit Tracer(const Scene& scene) : eye_(scene.camera.position) {
        std::vector<BvhMesh> bvh_meshes;
        meshes_.resize(scene.objects.size(), nullptr);
        for (uint32_t i = 0; i < scene.objects.size(); ++i) {
            const Shape& shape = scene.objects[i].shape;
            if (const auto* s = std::get_if<Sphere>(&shape)) {
                spheres_.push_back({s->center - eye_, s->radius, i});
            } else if (const auto* p = std::get_if<Plane>(&shape)) {
                planes_.push_back({p->point - eye_, p->normal, i});
            } else if (const auto* b = std::get_if<Box>(&shape)) {
                boxes_.push_back(detail::make_box(b->min - eye_, b->max - eye_, i));
            } else if (const auto* m = std::get_if<Mesh>(&shape)) {
                meshes_[i] = m;
                bvh_meshes.push_back({m->positions, m->triangles, i});  // zero-area: dropped
            }
        }
        bvh_ = Bvh<double>(bvh_meshes, eye_);
        objects_ = detail::ObjectBvh<double>(spheres_, boxes_);
    }

    V eye_relative(const V& world) const { return world - eye_; }

    // The nearest hit with t > 0; on equal t the object listed first.
    Hit closest(const Ray<double>& ray) const {
        Hit best;
        auto offer = [&](Kind kind, uint32_t object, uint32_t prim, double t, int axis) {
            if (!(t > 0.0)) return;
            if (t < best.t || (t == best.t && object < best.object))
                best = {kind, object, prim, t, 0.0, 0.0, axis};
        };
        for (uint32_t i = 0; i < planes_.size(); ++i) {
            double t;
            if (detail::intersect(ray, planes_[i], t))
                offer(Kind::Plane, planes_[i].object, i, t, 0);
        }
        // The spheres and boxes through their BVH, each up to the best t (with its slack).
        detail::walk_closest(
            objects_, ray, [&] { return best.t * kBoxSlack<double>; },
            [&](const detail::ObjectBvh<double>::Item& it) {
                const uint32_t i = it.index;
                if (it.kind == detail::HitKind::Sphere) {
                    double t0, t1;
                    if (detail::intersect(ray, spheres_[i], t0, t1))
                        offer(Kind::Sphere, spheres_[i].object, i, t0 > 0.0 ? t0 : t1, 0);
                    return;
                }
                double tn, tf;
                int an, af;
                if (box_span(ray, boxes_[i].lo, boxes_[i].hi, tn, tf, an, af))
                    tn > 0.0 ? offer(Kind::Box, boxes_[i].object, i, tn, an)
                             : offer(Kind::Box, boxes_[i].object, i, tf, af);
            });
        if (!bvh_.empty()) {
            double t_max = std::numeric_limits<double>::infinity(), b1 = 0.0, b2 = 0.0;
            uint32_t index = 0;
            if (bvh_.closest(ray, t_max, index, b1, b2)) {
                const uint32_t object = bvh_.triangles()[index].object;
                if (t_max < best.t || (t_max == best.t && object < best.object))
                    best = {Kind::Triangle, object, index, t_max, b1, b2, 0};
            }
        }
        return best;
    }

    // Whether the ray meets any surface at 0 < t < t_max, ignoring only the crossing at its
    // origin on `at` (none when at.kind is None): the spec's shadow-ray rule.
    bool any(const Ray<double>& ray, double t_max, const Hit& at) const {
        auto inside = [&](double t) { return t > 0.0 && t < t_max; };
        for (const auto& p : planes_) {
            if (at.kind == Kind::Plane && at.object == p.object) continue;
            double t;
            if (detail::intersect(ray, p, t) && inside(t)) return true;
        }
        auto blocks = [&](const detail::ObjectBvh<double>::Item& it) {
            if (it.kind == detail::HitKind::Sphere) {
                const auto& s = spheres_[it.index];
                double t0, t1;
                if (!detail::intersect(ray, s, t0, t1)) return false;
                if (at.kind == Kind::Sphere && at.object == s.object)
                    return inside(far_root_from_zero(t0, t1));
                return inside(t0) || inside(t1);
            }
            const auto& b = boxes_[it.index];
            double tn, tf;
            int an, af;
            if (!box_span(ray, b.lo, b.hi, tn, tf, an, af)) return false;
            if (at.kind == Kind::Box && at.object == b.object)
                return inside(far_root_from_zero(tn, tf));
            return inside(tn) || inside(tf);
        };
        if (detail::walk_any(objects_, ray, t_max, blocks)) return true;
        return !bvh_.empty() &&
               bvh_.any(ray, t_max, at.kind == Kind::Triangle ? at.prim : UINT32_MAX);
    }

    // The shading normal at a hit (before facing it toward the viewer).
    V normal(const Hit& h, const V& p) const {
        switch (h.kind) {
            case Kind::Sphere:
                return glm::normalize(p - spheres_[h.prim].center);
            case Kind::Plane:
                return planes_[h.prim].normal;
            case Kind::Box: {
                V n(0.0);
                n[h.axis] = 1.0;
                return n;
            }
            case Kind::Triangle: {
                const auto& tri = bvh_.triangles()[h.prim];
                const V facet = glm::normalize(glm::cross(tri.p1 - tri.p0, tri.p2 - tri.p0));
                const Mesh& m = *meshes_[tri.object];
                if (!m.smooth) return facet;
                const auto& ni = m.normal_indices[tri.local];
                const V s = (1.0 - h.b1 - h.b2) * m.normals[ni[0]] + h.b1 * m.normals[ni[1]] +
                            h.b2 * m.normals[ni[2]];
                const double len = glm::length(s);
                return len > 0.0 ? s / len : facet;
            }
            case Kind::None:
                break;
        }
        return V(0.0);
    }

  private:
    // Spheres, planes and boxes as the renderer holds them, for its kernels
    // (detail/intersect.h; the boxes are tested by box_span alone), and
    // the spheres and boxes in the renderer's BVH of them: a crowd of 10^4 objects took 11 s of
    // a validation's 31 s when every sample tested every object.
    using S = detail::SphereP<double>;
    using P = detail::PlaneP<double>;
    using B = detail::BoxP<double>;
    V eye_;
    std::vector<S> spheres_;
    std::vector<P> planes_;
    std::vector<B> boxes_;
    detail::ObjectBvh<double> objects_;
    std::vector<const Mesh*> meshes_;
    Bvh<double> bvh_;
};

void probe_sample(const Scene& scene, const Tracer& tracer, const CameraRay& cam, double band,
                  SampleFacts& f) {
    const Ray<double> ray{cam.origin, cam.dir};
    const Hit hit = tracer.closest(ray);
    f.object = hit.object;
    f.lights.clear();
    if (hit.kind == Kind::None) return;
    f.t = hit.t;
    const V p = ray.origin + hit.t * ray.dir;
    V n = tracer.normal(hit, p);
    if (glm::dot(n, ray.dir) > 0.0) n = -n;
    const V v = -ray.dir;
    f.lights.resize(scene.lights.size());
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        const Light& light = scene.lights[i];
        LightFacts& lf = f.lights[i];
        V l;
        if (light.type == LightType::Directional) {
            l = -glm::normalize(light.direction);
        } else {
            const V to = tracer.eye_relative(light.position) - p;
            lf.distance = glm::length(to);
            l = lf.distance > 0.0 ? to / lf.distance : n;
        }
        lf.n_dot_l = glm::dot(n, l);
        lf.r_dot_v = phong_cosine(n, l, v, lf.n_dot_l);
        if (!light.shadows) continue;
        const double near_max = std::min(band, lf.distance);
        lf.near_occluder = tracer.any({p, l}, near_max, hit);
        if (light.type == LightType::Point && lf.distance > band) {
            const V q = p + (lf.distance - band) * l;
            lf.far_occluder = tracer.any({q, l}, band, Hit{});
        }
    }
}

}  // namespace

void probe_samples(const Scene& scene, const ProbeOptions& options,
                   const std::function<void(int x, int y, const SampleFacts&)>& visit) {
    const Tracer tracer(scene);
    const CameraRays rays(scene);
    const int k = std::max(1, options.grid_k.value_or(scene.image.k));
    const int w = scene.image.width, h = scene.image.height;
    auto rows = [&](const tbb::blocked_range<int>& r) {
        SampleFacts f;
        for (int y = r.begin(); y < r.end(); ++y)
            for (int x = 0; x < w; ++x)
                for (int t = 0; t < k; ++t)
                    for (int s = 0; s < k; ++s) {
                        const double xs = x + (s + 0.5) / k, ys = y + (t + 0.5) / k;
                        probe_sample(scene, tracer, rays.eye_relative(xs, ys), options.shadow_band,
                                     f);
                        visit(x, y, f);
                    }
    };
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    arena.execute([&] { tbb::parallel_for(tbb::blocked_range<int>(0, h), rows); });
}

}  // namespace shadeval
