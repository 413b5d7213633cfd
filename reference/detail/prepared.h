// The scene as the renderer reads it: a copy relative to the eye in precision T (float or
// double), with what the queries need precomputed (materials' ambient terms, lights' Blinn
// half vectors, the BVH, the light and camera grids, the light-space bounds). Built once per
// render, before the pixel loops, then read by every thread; it holds data and set-up only,
// no queries (those are detail/tracer.h and detail/lanes.h).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <variant>
#include <vector>

#include <glm/geometric.hpp>

#include "reference/detail/bvh.h"
#include "reference/detail/geometry.h"
#include "reference/detail/intersect.h"
#include "reference/detail/object_bvh.h"
#include "reference/detail/parallel.h"
#include "reference/detail/shading.h"
#include "reference/detail/triangle_grid.h"
#include "reference/plan.h"
#include "scene/scene.h"

namespace shadeval::detail {

inline constexpr double kHuge = std::numeric_limits<double>::max();

// Where a directional light's shadow rays can meet each bounded primitive, in the
// light's frame (a, b across its direction d = L, in double): a rectangle in (a, b)
// and the primitive's far extent along d, widened by 1e-6 relative, far above the
// rounding of the shadow-ray tests (float or double). A span of shadow rays whose
// origins' rectangle misses the primitive's, or which all start beyond it along d,
// cannot meet it (the light-space counterpart of PrimaryCull; exact for the same reason).
struct ShadowBound {
    double a0, a1, b0, b1, far;
};
struct LightCull {
    bool enabled = false;
    dvec3 a, b, d;
    std::vector<ShadowBound> spheres, boxes;
    std::vector<ShadowBound> nodes;  // of the object BVH, by node (each holds its subtree's)
    ShadowBound triangles{};         // the BVH's root box (when there are triangles)
};

// The scene, eye-relative, in precision T: built once, then read by every thread.
template <typename T>
struct Prepared {
    using V = vec3t<T>;
    using SphereP = detail::SphereP<T>;
    using PlaneP = detail::PlaneP<T>;
    using BoxP = detail::BoxP<T>;
    struct LightP {
        bool directional;
        V to_light;  // directional: L = -direction
        V position;  // point
        V radiance;
        bool inverse_square;
        bool shadows;        // occlusion matters (for the image and the aux bits)
        bool trace;          // shadow rays are traced
        bool constant_half;  // Blinn H precomputed
        V half;
    };
    struct MaterialP {
        V color, ambient_term;  // C and ka * C * Ia
        T kd, ks, shininess, ior;
        int int_shininess;  // integer_exponent(shininess)
        SpecularModel specular;
        FresnelModel fresnel;
        bool do_specular, do_fresnel;
    };
    struct MeshP {
        bool smooth = false;
        // Smooth: the world corner normals in T: the scene's own (double), or rounded copies
        // (float, in `rounded`).
        const V* normals = nullptr;
        std::vector<V> rounded;
        const std::vector<std::array<uint32_t, 3>>* normal_indices = nullptr;
        MeshP() = default;
        MeshP(MeshP&&) = default;  // `normals` may point into `rounded`: moves keep it valid
        MeshP& operator=(MeshP&&) = default;
    };

    std::vector<SphereP> spheres;
    std::vector<PlaneP> planes;
    std::vector<BoxP> boxes;
    ObjectBvh<T> objects;  // the spheres and boxes, where the plan walks them in a BVH
    std::vector<LightP> lights;
    std::vector<LightCull> light_cull;  // by light
    // By light; empty where its shadow rays walk the BVH (kTriangleGridMinTriangles).
    std::vector<TriangleGrid<T>> light_grids;
    // Per light, its spheres and boxes in a grid of their bounds as seen from it (POV-Ray's
    // light buffer; entry k: spheres[k], then boxes[k - spheres.size()]), for the lanes'
    // shadow rays; empty: they walk the object BVH.
    std::vector<TriangleGrid<T>> object_grids;
    TriangleGrid<T> primary_grid;  // the camera's (empty: primary rays walk the BVH)
    std::vector<MaterialP> materials;
    std::vector<MeshP> meshes;  // by object index (empty for non-meshes)
    std::vector<int> object_material;
    Bvh<T> bvh;
    int shadow_channels = 1;
    bool orthographic = false;
    V view_dir;  // orthographic: V = -f

    Prepared(const Scene& scene, const RenderPlan& plan, bool use_triangle_grids) {
        const dvec3 eye = scene.camera.position;
        auto rel = [&](const dvec3& p) { return V(p - eye); };
        orthographic = scene.camera.type == CameraType::Orthographic;
        view_dir = V(-scene.camera.forward());
        shadow_channels = std::max<int>(1, int((scene.lights.size() + 31) / 32));

        std::vector<BvhMesh> bvh_meshes;
        meshes.resize(scene.objects.size());
        for (uint32_t i = 0; i < scene.objects.size(); ++i) {
            const Object& o = scene.objects[i];
            object_material.push_back(o.material);
            if (const auto* s = std::get_if<Sphere>(&o.shape)) {
                spheres.push_back({rel(s->center), T(s->radius), i});
            } else if (const auto* p = std::get_if<Plane>(&o.shape)) {
                planes.push_back({rel(p->point), V(p->normal), i});
            } else if (const auto* b = std::get_if<Box>(&o.shape)) {
                boxes.push_back(make_box(rel(b->min), rel(b->max), i));
            } else if (const auto* m = std::get_if<Mesh>(&o.shape)) {
                bvh_meshes.push_back({m->positions, m->triangles, i});
                meshes[i] = mesh_normals(*m);
            }
        }
        if (plan.build_bvh) bvh = Bvh<T>(bvh_meshes, eye);
        if (plan.object_bvh) {
            objects = ObjectBvh<T>(spheres, boxes);
            leaf_order();
        }

        for (size_t i = 0; i < scene.lights.size(); ++i) {
            const Light& l = scene.lights[i];
            LightP lp{};
            lp.directional = l.type == LightType::Directional;
            lp.to_light = V(-l.direction);
            lp.position = rel(l.position);
            lp.radiance = V(l.radiance());
            lp.inverse_square = l.type == LightType::Point && l.falloff == Falloff::InverseSquare;
            lp.shadows = l.shadows;
            lp.trace = plan.lights[i].trace_shadows;
            lp.constant_half = false;
            if (plan.lights[i].constant_half && lp.directional && orthographic) {
                const V s = lp.to_light + view_dir;
                const T len = glm::length(s);
                if (len > T(0)) {  // else H = N varies per hit: not constant
                    lp.half = s / len;
                    lp.constant_half = true;
                }
            }
            lights.push_back(lp);
            light_cull.push_back(lp.directional && lp.trace ? make_light_cull(dvec3(lp.to_light))
                                                            : LightCull{});
        }
        light_grids.resize(lights.size());
        if (use_triangle_grids) make_grids();
        object_grids.resize(lights.size());
        if (plan.object_grids) make_object_grids();
        for (size_t i = 0; i < scene.materials.size(); ++i) {
            const Material& m = scene.materials[i];
            MaterialP mp{};
            mp.color = V(m.color);
            mp.ambient_term = V(m.ka * m.color * scene.ambient);
            mp.kd = T(m.kd);
            mp.ks = T(m.ks);
            mp.shininess = T(m.shininess);
            mp.int_shininess = integer_exponent<T>(m.shininess);
            mp.ior = T(m.ior);
            mp.specular = m.specular;
            mp.fresnel = m.fresnel;
            mp.do_specular = plan.materials[i].specular;
            mp.do_fresnel = plan.materials[i].fresnel;
            materials.push_back(mp);
        }
    }

    // The spheres and boxes renumbered in the object BVH's leaf order, so that a walk reads
    // them (and the culls' per-primitive bounds, built after this) from memory in order; the
    // order of these arrays changes no hit (the tie rule compares object indices).
    void leaf_order() {
        std::vector<SphereP> s;
        std::vector<BoxP> b;
        s.reserve(spheres.size());
        b.reserve(boxes.size());
        for (auto& item : objects.items) {
            if (item.kind == HitKind::Sphere) {
                s.push_back(spheres[item.index]);
                item.index = uint32_t(s.size() - 1);
            } else {
                b.push_back(boxes[item.index]);
                item.index = uint32_t(b.size() - 1);
            }
        }
        spheres = std::move(s);
        boxes = std::move(b);
    }

    // A mesh's shading normals: in double the scene's own, in float rounded copies.
    static MeshP mesh_normals(const Mesh& m) {
        MeshP mp;
        mp.smooth = m.smooth;
        if (!m.smooth) return mp;
        if constexpr (std::is_same_v<V, dvec3>) {
            mp.normals = m.normals.data();
        } else {
            mp.rounded.reserve(m.normals.size());
            for (const auto& n : m.normals) mp.rounded.push_back(V(n));
            mp.normals = mp.rounded.data();
        }
        mp.normal_indices = &m.normal_indices;
        return mp;
    }

    // The camera's grid and each light's, where their rays meet enough triangles to gain from
    // one, built side by side (tbb). Then kept in that order while they fit in
    // kTriangleGridMaxReferences together (a grid past it is dropped, its rays walk the BVH):
    // the grids one at a time, each within what the ones before it left, would be the same.
    void make_grids() {
        if (bvh.triangles().size() < kTriangleGridMinTriangles) return;
        parallel_for_each_index(size_t(0), lights.size() + 1, [&](size_t i) {
            if (i == 0)
                primary_grid = camera_grid();
            else
                light_grids[i - 1] = light_grid(lights[i - 1]);
        });
        size_t budget = kTriangleGridMaxReferences;
        auto keep = [&](TriangleGrid<T>& g) {
            if (g.entries() > budget)
                g = {};
            else
                budget -= g.entries();
        };
        keep(primary_grid);
        for (auto& g : light_grids) keep(g);
    }
    // Each shadowed light's grid of the spheres' and boxes' bounds (in T's values, exactly).
    void make_object_grids() {
        std::vector<GridBox> bounds;
        bounds.reserve(spheres.size() + boxes.size());
        for (const auto& sp : spheres) {
            const dvec3 c(sp.center), r(double(sp.radius));
            bounds.push_back({c - r, c + r, c, double(sp.radius)});
        }
        for (const auto& bx : boxes) bounds.push_back({dvec3(bx.lo), dvec3(bx.hi)});
        parallel_for_each_index(size_t(0), lights.size(), [&](size_t i) {
            const LightP& lp = lights[i];
            if (!lp.trace) return;
            object_grids[i] = lp.directional
                                  ? TriangleGrid<T>::directional_boxes(bounds, lp.to_light)
                                  : TriangleGrid<T>::point_boxes(bounds, lp.position);
        });
    }
    // Around the eye (perspective; eye-relative, so at 0) or along the view direction
    // (orthographic: its rays carry f exactly).
    TriangleGrid<T> camera_grid() const {
        return orthographic ? TriangleGrid<T>::directional(bvh, view_dir)
                            : TriangleGrid<T>::point(bvh, V(0));
    }
    TriangleGrid<T> light_grid(const LightP& lp) const {
        if (!lp.trace) return {};
        return lp.directional ? TriangleGrid<T>::directional(bvh, lp.to_light)
                              : TriangleGrid<T>::point(bvh, lp.position);
    }

    LightCull make_light_cull(const dvec3& to_light) const {
        LightCull c;
        c.enabled = true;
        c.d = glm::normalize(to_light);
        // Any unit vector across d, then the third: a right-handed frame (a, b, d).
        const dvec3 helper = std::abs(c.d.x) < 0.6 ? dvec3(1, 0, 0) : dvec3(0, 1, 0);
        c.a = glm::normalize(glm::cross(helper, c.d));
        c.b = glm::cross(c.d, c.a);
        for (const auto& sp : spheres) {
            const dvec3 centre(sp.center);
            const double r = double(sp.radius);
            const double ca = glm::dot(centre, c.a), cb = glm::dot(centre, c.b);
            const double m = r + 1e-6 * (glm::length(centre) + r);
            c.spheres.push_back({ca - m, ca + m, cb - m, cb + m, glm::dot(centre, c.d) + m});
        }
        for (const auto& bx : boxes)
            c.boxes.push_back(box_shadow_bound(c, dvec3(bx.lo), dvec3(bx.hi)));
        // A node's box holds its primitives' widened bounds (ObjectBvh), so its light-space
        // bound holds theirs; widened ten times more, for the rounding of the projections.
        for (const auto& n : objects.nodes) {
            const dvec3 lo(n.lo), hi(n.hi);
            const ShadowBound b = box_shadow_bound(c, lo, hi);
            const double m = 1e-5 * (glm::length(lo) + glm::length(hi) + 1.0);
            c.nodes.push_back({b.a0 - m, b.a1 + m, b.b0 - m, b.b1 + m, b.far + m});
        }
        if (!bvh.empty())
            c.triangles = box_shadow_bound(c, dvec3(bvh.nodes()[0].lo), dvec3(bvh.nodes()[0].hi));
        return c;
    }
    static ShadowBound box_shadow_bound(const LightCull& c, const dvec3& lo, const dvec3& hi) {
        ShadowBound sb{kHuge, -kHuge, kHuge, -kHuge, -kHuge};
        for (int i = 0; i < 8; ++i) {
            const dvec3 p(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z);
            const double pa = glm::dot(p, c.a), pb = glm::dot(p, c.b);
            sb.a0 = std::min(sb.a0, pa);
            sb.a1 = std::max(sb.a1, pa);
            sb.b0 = std::min(sb.b0, pb);
            sb.b1 = std::max(sb.b1, pb);
            sb.far = std::max(sb.far, glm::dot(p, c.d));
        }
        const double m = 1e-6 * (glm::length(lo) + glm::length(hi) + 1.0);
        return {sb.a0 - m, sb.a1 + m, sb.b0 - m, sb.b1 + m, sb.far + m};
    }
};

}  // namespace shadeval::detail
