#include "reference/render.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <type_traits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <glm/geometric.hpp>

#include "reference/detail/bvh.h"
#include "reference/detail/geometry.h"
#include "reference/detail/shading.h"
#include "reference/detail/triangle_grid.h"

namespace shadeval {

CameraRays::CameraRays(const Scene& scene)
    : eye_(scene.camera.position),
      f_(scene.camera.forward()),
      r_(scene.camera.right()),
      u_(scene.camera.true_up()),
      width_(scene.image.width),
      height_(scene.image.height),
      aspect_(scene.image.aspect()),
      tan_half_(std::tan(scene.camera.fov_y * (3.14159265358979323846 / 360.0))),
      half_height_(scene.camera.height / 2.0),
      perspective_(scene.camera.type == CameraType::Perspective) {}

CameraRay CameraRays::eye_relative(double x, double y) const {
    const double xs = (2.0 * x / width_ - 1.0) * aspect_;
    const double ys = 1.0 - 2.0 * y / height_;
    if (perspective_)
        return {dvec3(0.0), glm::normalize(xs * tan_half_ * r_ + ys * tan_half_ * u_ + f_)};
    return {half_height_ * (xs * r_ + ys * u_), f_};
}

// The same operations as eye_relative, in the same order (glm's normalize is v * (1 / sqrt(
// v.v)) with the dot product summed x, y, z), written per component so that they vectorise.
void CameraRays::eye_relative(const double* x, const double* y, Lanes& out) const {
    if (perspective_) {
        for (int l = 0; l < kMaxLanes; ++l) {
            const double a = (2.0 * x[l] / width_ - 1.0) * aspect_ * tan_half_;
            const double b = (1.0 - 2.0 * y[l] / height_) * tan_half_;
            const double vx = a * r_.x + b * u_.x + f_.x, vy = a * r_.y + b * u_.y + f_.y,
                         vz = a * r_.z + b * u_.z + f_.z;
            const double inv = 1.0 / std::sqrt(vx * vx + vy * vy + vz * vz);
            out.ox[l] = out.oy[l] = out.oz[l] = 0.0;
            out.dx[l] = vx * inv;
            out.dy[l] = vy * inv;
            out.dz[l] = vz * inv;
        }
        return;
    }
    for (int l = 0; l < kMaxLanes; ++l) {
        const double xs = (2.0 * x[l] / width_ - 1.0) * aspect_;
        const double ys = 1.0 - 2.0 * y[l] / height_;
        out.ox[l] = half_height_ * (xs * r_.x + ys * u_.x);
        out.oy[l] = half_height_ * (xs * r_.y + ys * u_.y);
        out.oz[l] = half_height_ * (xs * r_.z + ys * u_.z);
        out.dx[l] = f_.x;
        out.dy[l] = f_.y;
        out.dz[l] = f_.z;
    }
}

CameraRay CameraRays::world(double x, double y) const {
    CameraRay r = eye_relative(x, y);
    r.origin += eye_;
    return r;
}

dvec3 Camera::forward() const {
    return glm::normalize(look_at - position);
}
dvec3 Camera::right() const {
    return glm::normalize(glm::cross(forward(), up));
}
dvec3 Camera::true_up() const {
    return glm::cross(right(), forward());
}

namespace {

enum class HitKind : uint8_t { None, Sphere, Plane, Box, Triangle };

template <typename T>
struct Hit {
    T t = std::numeric_limits<T>::infinity();
    uint32_t object = kNoObject;
    HitKind kind = HitKind::None;
    uint32_t prim = 0;  // index into the per-kind array (BVH order for triangles)
    T b1 = 0, b2 = 0;   // triangle barycentrics
    int axis = 0;       // box face axis
};

// The last primitive that blocked a light, per thread (Prepared::occluded). Triangles are
// cached as a whole: the light's grid or the BVH is then queried first.
struct Occluder {
    HitKind kind = HitKind::None;
    uint32_t index = 0;
};

// The bounded primitives a group of primary rays can hit (indices into Prepared's arrays, in
// increasing order, so the hit and its tie rule are exactly those of testing everything).
struct Candidates {
    std::vector<uint32_t> spheres, boxes;
    bool bvh = true;
};

// Primary rays' nearest hits, kLanes at a time (RayLanes, geometry.h). Lane integers have
// T's width, which keeps the loops that mix them with T uniform in vector length.
constexpr int kLanes = kRayLanes;
static_assert(kLanes == CameraRays::kMaxLanes);

template <typename T>
struct HitLanes {
    using I = LaneInt<T>;
    alignas(64) T t[kLanes], b1[kLanes], b2[kLanes];
    alignas(64) I object[kLanes], kind[kLanes], prim[kLanes], axis[kLanes];
    Hit<T> hit(int l) const {
        Hit<T> h;
        h.t = t[l];
        h.object = uint32_t(object[l]);
        h.kind = HitKind(kind[l]);
        h.prim = uint32_t(prim[l]);
        if (h.kind == HitKind::Triangle) {  // written only by triangle hits
            h.b1 = b1[l];
            h.b2 = b2[l];
        }
        if (h.kind == HitKind::Box) h.axis = int(axis[l]);
        return h;
    }
};

// The scene, eye-relative, in precision T: built once, then read by every thread.
template <typename T>
struct Prepared {
    using V = vec3t<T>;
    struct SphereP {
        V center;
        T radius;
        uint32_t object;
    };
    struct PlaneP {
        V point, normal;
        uint32_t object;
    };
    struct BoxP {
        V lo, hi;
        uint32_t object;
        V centre;  // of a bounding sphere, generous by 1e-5 relative: a ray that misses
        T radius;  // it cannot meet the box, whatever the rounding (box_bound_missed)
    };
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
        ShadowBound triangles{};  // the BVH's root box (when there are triangles)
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
        std::vector<V> normals;
        const std::vector<std::array<uint32_t, 3>>* normal_indices = nullptr;
    };

    std::vector<SphereP> spheres;
    std::vector<PlaneP> planes;
    std::vector<BoxP> boxes;
    std::vector<LightP> lights;
    std::vector<LightCull> light_cull;  // by light
    // By light; empty where its shadow rays walk the BVH (kTriangleGridMinTriangles).
    std::vector<TriangleGrid<T>> light_grids;
    TriangleGrid<T> primary_grid;  // the camera's (empty: primary rays walk the BVH)
    size_t grid_budget = kTriangleGridMaxReferences;  // references left for more grids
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

        std::vector<BvhTriangle<double>> triangles;
        meshes.resize(scene.objects.size());
        for (uint32_t i = 0; i < scene.objects.size(); ++i) {
            const Object& o = scene.objects[i];
            object_material.push_back(o.material);
            if (const auto* s = std::get_if<Sphere>(&o.shape)) {
                spheres.push_back({rel(s->center), T(s->radius), i});
            } else if (const auto* p = std::get_if<Plane>(&o.shape)) {
                planes.push_back({rel(p->point), V(p->normal), i});
            } else if (const auto* b = std::get_if<Box>(&o.shape)) {
                const V lo = rel(b->min), hi = rel(b->max);
                const dvec3 centre = 0.5 * (dvec3(lo) + dvec3(hi));
                const double half = 0.5 * glm::length(dvec3(hi) - dvec3(lo));
                boxes.push_back(
                    {lo, hi, i, V(centre), T(half + 1e-5 * (half + glm::length(centre)))});
            } else if (const auto* m = std::get_if<Mesh>(&o.shape)) {
                for (uint32_t t = 0; t < m->triangles.size(); ++t) {
                    const auto& tri = m->triangles[t];
                    const dvec3 p0 = m->positions[tri[0]], p1 = m->positions[tri[1]],
                                p2 = m->positions[tri[2]];
                    // Zero-area triangles are never hit (spec, "Meshes").
                    if (glm::cross(p1 - p0, p2 - p0) == dvec3(0.0)) continue;
                    triangles.push_back({p0 - eye, p1 - eye, p2 - eye, i, t});
                }
                MeshP& mp = meshes[i];
                mp.smooth = m->smooth;
                if (m->smooth) {
                    for (const auto& n : m->normals) mp.normals.push_back(V(n));
                    mp.normal_indices = &m->normal_indices;
                }
            }
        }
        if (plan.build_bvh) bvh = Bvh<T>(triangles);
        // The camera's grid: around the eye (perspective; eye-relative, so at 0) or along
        // the view direction (orthographic: its rays carry f exactly).
        if (use_triangle_grids && bvh.triangles().size() >= kTriangleGridMinTriangles) {
            primary_grid = orthographic ? TriangleGrid<T>::directional(
                                              bvh, V(-scene.camera.forward()), grid_budget)
                                        : TriangleGrid<T>::point(bvh, V(0), grid_budget);
            grid_budget -= primary_grid.entries();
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
            light_grids.push_back(use_triangle_grids ? make_light_grid(lp) : TriangleGrid<T>{});
            grid_budget -= light_grids.back().entries();
        }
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

    // The light's grid, where its shadow rays meet enough triangles to gain from one.
    TriangleGrid<T> make_light_grid(const LightP& lp) const {
        if (!lp.trace || bvh.triangles().size() < kTriangleGridMinTriangles) return {};
        return lp.directional ? TriangleGrid<T>::directional(bvh, lp.to_light, grid_budget)
                              : TriangleGrid<T>::point(bvh, lp.position, grid_budget);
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
    static constexpr double kHuge = std::numeric_limits<double>::max();

    // True when the ray (t > 0) surely misses box b: a dozen multiplications instead of the
    // slab test's six divisions, for the many rays that pass far from a box.
    static bool box_bound_missed(const Ray<T>& ray, const BoxP& b) {
        const V oc = ray.origin - b.centre;
        const T along = glm::dot(oc, ray.dir);
        const T r2 = b.radius * b.radius;
        if (along > T(0) && glm::dot(oc, oc) > r2) return true;  // wholly behind the origin
        const V f = oc - along * ray.dir;
        return glm::dot(f, f) > r2;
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
            if (primary_grid.empty() ? bvh.closest(ray, t_max, index, b1, b2)
                                     : primary_grid.closest(bvh, ray, t_max, index, b1, b2)) {
                h.t = t_max;
                h.object = bvh.triangles()[index].object;
                h.kind = HitKind::Triangle;
                h.prim = index;
                h.b1 = b1;
                h.b2 = b2;
            }
        }
        for (const uint32_t i : cand.spheres) {
            const auto& s = spheres[i];
            T t0, t1;
            if (!sphere_roots(ray, s.center, s.radius, t0, t1)) continue;
            const T t = t0 > T(0) ? t0 : t1;
            if (better(t, s.object, h)) h = {t, s.object, HitKind::Sphere, i, 0, 0, 0};
        }
        for (uint32_t i = 0; i < planes.size(); ++i) {
            const auto& p = planes[i];
            const T denom = glm::dot(ray.dir, p.normal);
            if (denom == T(0)) continue;
            const T t = glm::dot(p.point - ray.origin, p.normal) / denom;
            if (better(t, p.object, h)) h = {t, p.object, HitKind::Plane, i, 0, 0, 0};
        }
        for (const uint32_t i : cand.boxes) {
            const auto& b = boxes[i];
            T tn, tf;
            int an, af;
            if (box_bound_missed(ray, b) || !box_span(ray, b.lo, b.hi, tn, tf, an, af)) continue;
            const bool entering = tn > T(0);
            const T t = entering ? tn : tf;
            if (better(t, b.object, h))
                h = {t, b.object, HitKind::Box, i, 0, 0, entering ? an : af};
        }
        return h;
    }

    // closest() for kLanes rays at once. Every lane computes exactly what closest() computes
    // for its ray (the same operations in the same order; -ffp-contract=off), with the
    // branches turned into selects so that the loops over lanes vectorise. The order in which
    // the primitives are tried does not matter: the winner is the least (t, object) pair.
    // Lanes n and up repeat lane 0's ray (and get its hit).
    void closest_lanes(int n, const RayLanes<T>& rays, const Candidates& cand,
                       HitLanes<T>& out) const {
        using I = typename HitLanes<T>::I;
        constexpr T inf = std::numeric_limits<T>::infinity();
        for (int l = 0; l < kLanes; ++l) {
            out.t[l] = inf;
            out.object[l] = I(kNoObject);
            out.kind[l] = I(HitKind::None);
            out.prim[l] = out.axis[l] = 0;
        }
        // Nearest t > 0; on equal t the object listed first wins (better(), branch-free).
        auto better_lane = [&](T t, I object, int l) {
            return (t > T(0)) & (t < inf) &
                   ((t < out.t[l]) | ((t == out.t[l]) & (object < out.object[l])));
        };
        if (cand.bvh) {  // the lanes through the BVH together; unused lanes copy lane 0
            bool active[kLanes], found[kLanes];
            alignas(64) T t_max[kLanes], b1[kLanes], b2[kLanes];
            uint32_t index[kLanes];
            for (int l = 0; l < kLanes; ++l) {
                active[l] = l < n;
                t_max[l] = inf;
            }
            if (primary_grid.empty())
                bvh.closest_lanes(rays, active, t_max, index, b1, b2, found);
            else
                primary_grid.closest_lanes(bvh, rays, active, t_max, index, b1, b2, found);
            for (int l = 0; l < kLanes; ++l) {
                const int from = l < n ? l : 0;
                if (!found[from]) continue;
                out.t[l] = t_max[from];
                out.object[l] = I(bvh.triangles()[index[from]].object);
                out.kind[l] = I(HitKind::Triangle);
                out.prim[l] = I(index[from]);
                out.b1[l] = b1[from];
                out.b2[l] = b2[from];
            }
        }
        for (const uint32_t i : cand.spheres) {
            const auto& s = spheres[i];
            const T cx = s.center.x, cy = s.center.y, cz = s.center.z, r2 = s.radius * s.radius;
            const I object = I(s.object);
            for (int l = 0; l < kLanes; ++l) {  // sphere_roots, then t0 > 0 ? t0 : t1
                T t0, t1;
                const bool roots =
                    sphere_roots_lane(rays.ox[l], rays.oy[l], rays.oz[l], rays.dx[l], rays.dy[l],
                                      rays.dz[l], cx, cy, cz, r2, t0, t1);
                const T t = t0 > T(0) ? t0 : t1;
                const bool hit = roots & better_lane(t, object, l);
                out.t[l] = hit ? t : out.t[l];
                out.object[l] = hit ? object : out.object[l];
                out.kind[l] = hit ? I(HitKind::Sphere) : out.kind[l];
                out.prim[l] = hit ? I(i) : out.prim[l];
            }
        }
        for (uint32_t i = 0; i < planes.size(); ++i) {
            const auto& p = planes[i];
            const T nx = p.normal.x, ny = p.normal.y, nz = p.normal.z;
            const I object = I(p.object);
            for (int l = 0; l < kLanes; ++l) {
                const T denom = rays.dx[l] * nx + rays.dy[l] * ny + rays.dz[l] * nz;
                const T t = ((p.point.x - rays.ox[l]) * nx + (p.point.y - rays.oy[l]) * ny +
                             (p.point.z - rays.oz[l]) * nz) /
                            denom;
                const bool hit = (denom != T(0)) & better_lane(t, object, l);
                out.t[l] = hit ? t : out.t[l];
                out.object[l] = hit ? object : out.object[l];
                out.kind[l] = hit ? I(HitKind::Plane) : out.kind[l];
                out.prim[l] = hit ? I(i) : out.prim[l];
            }
        }
        for (const uint32_t i : cand.boxes) {
            const auto& bx = boxes[i];
            alignas(64) I missed[kLanes];
            if (!box_bound_missed_lanes(rays, bx, missed)) continue;
            const I object = I(bx.object);
            for (int l = 0; l < kLanes; ++l) {  // box_span, then entering ? near : far
                T tn, tf;
                I an, af;
                const bool span =
                    box_span_lane(rays.ox[l], rays.oy[l], rays.oz[l], rays.dx[l], rays.dy[l],
                                  rays.dz[l], bx.lo, bx.hi, tn, tf, an, af);
                const bool entering = tn > T(0);
                const T t = entering ? tn : tf;
                const bool hit = (missed[l] == 0) & span & better_lane(t, object, l);
                out.t[l] = hit ? t : out.t[l];
                out.object[l] = hit ? object : out.object[l];
                out.kind[l] = hit ? I(HitKind::Box) : out.kind[l];
                out.prim[l] = hit ? I(i) : out.prim[l];
                out.axis[l] = hit ? (entering ? an : af) : out.axis[l];
            }
        }
    }

    // box_bound_missed for each lane (missed[l] = 1 where it is true); false when every
    // lane misses, so that the box costs its slab test's divisions only when needed.
    static bool box_bound_missed_lanes(const RayLanes<T>& rays, const BoxP& b, LaneInt<T>* missed) {
        const T r2 = b.radius * b.radius;
        LaneInt<T> all = 1;
        for (int l = 0; l < kLanes; ++l) {
            const T ox = rays.ox[l] - b.centre.x, oy = rays.oy[l] - b.centre.y,
                    oz = rays.oz[l] - b.centre.z;
            const T dx = rays.dx[l], dy = rays.dy[l], dz = rays.dz[l];
            const T along = ox * dx + oy * dy + oz * dz;
            const T fx = ox - along * dx, fy = oy - along * dy, fz = oz - along * dz;
            const bool behind = (along > T(0)) & ((ox * ox + oy * oy + oz * oz) > r2);
            const bool wide = (fx * fx + fy * fy + fz * fz) > r2;
            missed[l] = (behind | wide) ? 1 : 0;
            all &= missed[l];
        }
        return all == 0;
    }

    // vis_i = 0: the spec's shadow ray from P, ignoring only the crossing at P. `last` is
    // the occluder this thread found last for this light (POV-Ray's shadow cache): it is
    // tested first, since neighbouring shadow rays tend to meet the same occluder. Any
    // order gives the same answer.
    bool occluded(size_t light, const Ray<T>& ray, T t_max, const Hit<T>& at,
                  Occluder& last) const {
        auto counts = [&](T t) { return t > T(0) && t < t_max; };
        auto sphere = [&](uint32_t i) {
            const auto& s = spheres[i];
            T t0, t1;
            if (!sphere_roots(ray, s.center, s.radius, t0, t1)) return false;
            if (s.object == at.object) return counts(far_root_from_zero(t0, t1));
            return counts(t0) || counts(t1);
        };
        auto plane = [&](uint32_t i) {
            const auto& p = planes[i];
            if (p.object == at.object) return false;  // a plane's only crossing is at P
            const T denom = glm::dot(ray.dir, p.normal);
            if (denom == T(0)) return false;
            return counts(glm::dot(p.point - ray.origin, p.normal) / denom);
        };
        auto box = [&](uint32_t i) {
            const auto& b = boxes[i];
            T tn, tf;
            int an, af;
            if (box_bound_missed(ray, b) || !box_span(ray, b.lo, b.hi, tn, tf, an, af))
                return false;
            if (b.object == at.object) return counts(far_root_from_zero(tn, tf));
            return counts(tn) || counts(tf);
        };
        auto triangles = [&] {
            const uint32_t skip = at.kind == HitKind::Triangle ? at.prim : UINT32_MAX;
            const TriangleGrid<T>& grid = light_grids[light];
            return grid.empty() ? bvh.any(ray, t_max, skip) : grid.any(bvh, ray, t_max, skip);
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
            last = {kind, i};
            return true;
        };
        for (uint32_t i = 0; i < spheres.size(); ++i)
            if (!(cached.kind == HitKind::Sphere && cached.index == i) && sphere(i))
                return found(HitKind::Sphere, i);
        for (uint32_t i = 0; i < planes.size(); ++i)
            if (!(cached.kind == HitKind::Plane && cached.index == i) && plane(i))
                return found(HitKind::Plane, i);
        for (uint32_t i = 0; i < boxes.size(); ++i)
            if (!(cached.kind == HitKind::Box && cached.index == i) && box(i))
                return found(HitKind::Box, i);
        if (cached.kind != HitKind::Triangle && triangles()) return found(HitKind::Triangle, 0);
        return false;
    }

    // occluded() for the lanes with pending[l], whose shadow rays all start on one object
    // (shade_lanes): each sphere, plane and box tested for all lanes at once (branch-free,
    // the same operations as occluded()), the shadow cache's primitive first, until every
    // lane is occluded; then the BVH once for the lanes left. out[l] is set for the
    // pending lanes.
    void occluded_lanes(size_t light, const RayLanes<T>& rays, const T* t_max,
                        const HitLanes<T>& at, const bool* pending, Occluder& last,
                        bool* out) const {
        using I = LaneInt<T>;
        const uint32_t self = uint32_t(at.object[0]);
        // The pending origins in the light's frame (LightCull), widened for their rounding.
        const LightCull& cull = light_cull[light];
        ShadowBound from{kHuge, -kHuge, kHuge, -kHuge, kHuge};
        if (cull.enabled) {
            double size = 0.0;
            for (int l = 0; l < kLanes; ++l) {
                if (!pending[l]) continue;
                const dvec3 o(rays.ox[l], rays.oy[l], rays.oz[l]);
                const double pa = glm::dot(o, cull.a), pb = glm::dot(o, cull.b);
                from.a0 = std::min(from.a0, pa);
                from.a1 = std::max(from.a1, pa);
                from.b0 = std::min(from.b0, pb);
                from.b1 = std::max(from.b1, pb);
                from.far = std::min(from.far, glm::dot(o, cull.d));  // the nearest start
                size = std::max(size, std::abs(o.x) + std::abs(o.y) + std::abs(o.z));
            }
            const double m = 1e-6 * size;
            from = {from.a0 - m, from.a1 + m, from.b0 - m, from.b1 + m, from.far - m};
        }
        // False when no pending shadow ray can meet the primitive bounded by `b`.
        auto reachable = [&](const ShadowBound& b) {
            return b.a0 <= from.a1 && from.a0 <= b.a1 && b.b0 <= from.b1 && from.b0 <= b.b1 &&
                   from.far <= b.far;
        };
        alignas(64) I left[kLanes], occ[kLanes];
        int count = 0;
        for (int l = 0; l < kLanes; ++l) {
            left[l] = pending[l] ? 1 : 0;
            count += pending[l] ? 1 : 0;
            if (pending[l]) out[l] = false;
        }
        auto counts = [&](T t, int l) { return (t > T(0)) & (t < t_max[l]); };
        // The lanes newly occluded by `occ`; true when there were any.
        auto settle = [&]() {
            I any = 0;
            for (int l = 0; l < kLanes; ++l) any |= occ[l];
            if (any == 0) return false;
            for (int l = 0; l < kLanes; ++l)
                if (occ[l]) {
                    out[l] = true;
                    left[l] = 0;
                    --count;
                }
            return true;
        };
        auto sphere = [&](uint32_t i) {
            if (cull.enabled && !reachable(cull.spheres[i])) return false;
            const auto& s = spheres[i];
            const bool own = s.object == self, other = !own;
            const T cx = s.center.x, cy = s.center.y, cz = s.center.z, r2 = s.radius * s.radius;
            for (int l = 0; l < kLanes; ++l) {
                T t0, t1;
                const bool roots =
                    sphere_roots_lane(rays.ox[l], rays.oy[l], rays.oz[l], rays.dx[l], rays.dy[l],
                                      rays.dz[l], cx, cy, cz, r2, t0, t1);
                const bool blocks = (own & counts(far_root_from_zero(t0, t1), l)) |
                                    (other & (counts(t0, l) | counts(t1, l)));
                occ[l] = I(roots & blocks) & left[l];
            }
            return settle();
        };
        auto plane = [&](uint32_t i) {
            const auto& p = planes[i];
            if (p.object == self) return false;  // a plane's only crossing is at P
            const T nx = p.normal.x, ny = p.normal.y, nz = p.normal.z;
            for (int l = 0; l < kLanes; ++l) {
                const T denom = rays.dx[l] * nx + rays.dy[l] * ny + rays.dz[l] * nz;
                const T t = ((p.point.x - rays.ox[l]) * nx + (p.point.y - rays.oy[l]) * ny +
                             (p.point.z - rays.oz[l]) * nz) /
                            denom;
                occ[l] = I((denom != T(0)) & counts(t, l)) & left[l];
            }
            return settle();
        };
        auto box = [&](uint32_t i) {
            if (cull.enabled && !reachable(cull.boxes[i])) return false;
            const auto& b = boxes[i];
            alignas(64) I missed[kLanes];
            if (!box_bound_missed_lanes(rays, b, missed)) return false;
            const bool own = b.object == self, other = !own;
            for (int l = 0; l < kLanes; ++l) {
                T tn, tf;
                I an, af;
                const bool span = box_span_lane(rays.ox[l], rays.oy[l], rays.oz[l], rays.dx[l],
                                                rays.dy[l], rays.dz[l], b.lo, b.hi, tn, tf, an, af);
                const bool blocks = (own & counts(far_root_from_zero(tn, tf), l)) |
                                    (other & (counts(tn, l) | counts(tf, l)));
                occ[l] = I((missed[l] == 0) & span & blocks) & left[l];
            }
            return settle();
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
                case HitKind::None:
                    break;
            }
            return false;
        };
        const Occluder cached = last;
        if (count == 0) return;
        if (test(cached.kind, cached.index) && count == 0) return;
        auto each = [&](HitKind kind, size_t n) {
            for (uint32_t i = 0; i < n && count > 0; ++i)
                if (!(cached.kind == kind && cached.index == i) && test(kind, i)) last = {kind, i};
        };
        each(HitKind::Sphere, spheres.size());
        each(HitKind::Plane, planes.size());
        each(HitKind::Box, boxes.size());
        if (count == 0 || bvh.empty() || (cull.enabled && !reachable(cull.triangles))) return;
        bool unoccluded[kLanes];
        uint32_t skip[kLanes];
        for (int l = 0; l < kLanes; ++l) {
            unoccluded[l] = left[l] != 0;
            skip[l] = HitKind(at.kind[l]) == HitKind::Triangle ? uint32_t(at.prim[l]) : UINT32_MAX;
        }
        const TriangleGrid<T>& grid = light_grids[light];
        if (grid.empty())
            bvh.any_lanes(rays, unoccluded, t_max, skip, out);
        else
            grid.any_lanes(bvh, rays, unoccluded, t_max, skip, out);
    }

    // P from the primitive rather than from o + t d where that is more accurate: on a
    // triangle its barycentric combination (error relative to the triangle, not to the
    // distance travelled), on a box face the face's own coordinate. A shadow ray from a
    // P that rounding left just behind the surface could otherwise meet a neighbour at a
    // tiny t (float acne on concave meshes).
    V hit_point(const Ray<T>& ray, const Hit<T>& h) const {
        if (h.kind == HitKind::Triangle) {
            const auto& tri = bvh.triangles()[h.prim];
            return (T(1) - h.b1 - h.b2) * tri.p0 + h.b1 * tri.p1 + h.b2 * tri.p2;
        }
        V p = ray.origin + h.t * ray.dir;
        if (h.kind == HitKind::Box) {
            const auto& b = boxes[h.prim];
            const T face_lo = b.lo[h.axis], face_hi = b.hi[h.axis];
            p[h.axis] =
                std::abs(p[h.axis] - face_lo) <= std::abs(p[h.axis] - face_hi) ? face_lo : face_hi;
        }
        return p;
    }

    V facet_normal(uint32_t prim) const {
        const auto& tri = bvh.triangles()[prim];
        return glm::normalize(glm::cross(tri.p1 - tri.p0, tri.p2 - tri.p0));
    }

    V surface_normal(const Hit<T>& h, const V& p) const {
        switch (h.kind) {
            case HitKind::Sphere:
                return glm::normalize(p - spheres[h.prim].center);
            case HitKind::Plane:
                return planes[h.prim].normal;
            case HitKind::Box: {
                V n(T(0));
                n[h.axis] = T(1);
                return n;  // flipped toward the viewer by the caller, giving the face's normal
            }
            case HitKind::Triangle: {
                const auto& tri = bvh.triangles()[h.prim];
                const MeshP& m = meshes[tri.object];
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
};

// Which bounded primitives the primary rays of a rectangle of pixels can hit, decided from
// the camera alone: POV-Ray's "vista buffer" idea, made exact. Each primitive gets a
// conservative rectangle on the image plane (perspective: in tan coordinates x/z, y/z of the
// camera frame; orthographic: in lengths along right and up), widened by 1e-6 relative, far
// above any rounding of a primary ray (float or double) or of the intersection tests; a
// primitive whose rectangle misses the pixels' rectangle cannot be hit by their rays, so the
// image is bit-identical to testing every primitive.
class PrimaryCull {
  public:
    // enabled = false: every primitive is a candidate (Skips::primary_culling off).
    template <typename T>
    PrimaryCull(const Scene& scene, const Prepared<T>& prep, bool enabled)
        : enabled_(enabled),
          perspective_(scene.camera.type == CameraType::Perspective),
          f_(scene.camera.forward()),
          r_(scene.camera.right()),
          u_(scene.camera.true_up()),
          width_(scene.image.width),
          height_(scene.image.height),
          scale_(perspective_ ? std::tan(scene.camera.fov_y * (3.14159265358979323846 / 360.0))
                              : scene.camera.height / 2.0),
          aspect_(scene.image.aspect()) {
        for (const auto& s : prep.spheres)
            spheres_.push_back(sphere_rect(dvec3(s.center), double(s.radius)));
        for (const auto& b : prep.boxes) boxes_.push_back(box_rect(dvec3(b.lo), dvec3(b.hi)));
        has_bvh_ = !prep.bvh.empty();
        if (has_bvh_) bvh_ = box_rect(dvec3(prep.bvh.nodes()[0].lo), dvec3(prep.bvh.nodes()[0].hi));
    }

    // Primary rays through pixel coordinates x in [x0, x1], y in [y0, y1].
    void candidates(double x0, double x1, double y0, double y1, Candidates& out) const {
        const Rect pixels{plane_x(x0), plane_x(x1), plane_y(y1), plane_y(y0)};
        out.spheres.clear();
        out.boxes.clear();
        for (uint32_t i = 0; i < spheres_.size(); ++i)
            if (!enabled_ || spheres_[i].overlaps(pixels)) out.spheres.push_back(i);
        for (uint32_t i = 0; i < boxes_.size(); ++i)
            if (!enabled_ || boxes_[i].overlaps(pixels)) out.boxes.push_back(i);
        out.bvh = has_bvh_ && (!enabled_ || bvh_.overlaps(pixels));
    }

  private:
    struct Rect {
        double x0, x1, y0, y1;
        bool overlaps(const Rect& o) const {
            return x0 <= o.x1 && o.x0 <= x1 && y0 <= o.y1 && o.y0 <= y1;
        }
    };
    static constexpr double kInf = std::numeric_limits<double>::infinity();
    static constexpr Rect kEverywhere{-kInf, kInf, -kInf, kInf};
    static constexpr Rect kNowhere{kInf, -kInf, kInf, -kInf};

    // Image-plane coordinates of pixel coordinates (the spec's xs, ys times tan or h/2).
    double plane_x(double x) const { return (2.0 * x / width_ - 1.0) * aspect_ * scale_; }
    double plane_y(double y) const { return (1.0 - 2.0 * y / height_) * scale_; }

    dvec3 camera_frame(const dvec3& p) const {
        return {glm::dot(p, r_), glm::dot(p, u_), glm::dot(p, f_)};
    }

    static Rect widen(Rect r, double by) {
        r.x0 -= by;
        r.x1 += by;
        r.y0 -= by;
        r.y1 += by;
        return r;
    }

    Rect sphere_rect(const dvec3& center, double radius) const {
        const dvec3 c = camera_frame(center);
        if (!perspective_) {
            if (c.z + radius < 0.0) return kNowhere;  // wholly behind the image plane
            return widen({c.x - radius, c.x + radius, c.y - radius, c.y + radius},
                         1e-6 * (glm::length(c) + radius));
        }
        if (c.z + radius * (1.0 + 1e-6) < 0.0) return kNowhere;  // behind the eye
        const double denom = c.z * c.z - radius * radius;
        if (!(c.z > 0.0) || !(denom > 1e-6 * c.z * c.z)) return kEverywhere;  // around the eye
        // The planes through the eye tangent to the sphere: x = t z with
        // (c.x - t c.z)^2 = r^2 (1 + t^2), and likewise for y.
        auto span = [&](double a, double& lo, double& hi) {
            const double root = radius * std::sqrt(std::max(0.0, a * a + denom));
            lo = (a * c.z - root) / denom;
            hi = (a * c.z + root) / denom;
        };
        Rect r;
        span(c.x, r.x0, r.x1);
        span(c.y, r.y0, r.y1);
        return tan_widen(r);
    }

    Rect box_rect(const dvec3& lo, const dvec3& hi) const {
        Rect r = kNowhere;
        bool behind = true;
        for (int i = 0; i < 8; ++i) {
            const dvec3 corner(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z);
            const dvec3 c = camera_frame(corner);
            behind = behind && c.z < 0.0;
            double x = c.x, y = c.y;
            if (perspective_) {
                // A corner near or behind the eye plane: the projection is unbounded.
                if (!(c.z > 1e-6 * glm::length(c))) {
                    r = kEverywhere;
                    continue;
                }
                x /= c.z;
                y /= c.z;
            }
            r.x0 = std::min(r.x0, x);
            r.x1 = std::max(r.x1, x);
            r.y0 = std::min(r.y0, y);
            r.y1 = std::max(r.y1, y);
        }
        if (behind) return kNowhere;  // every corner behind: the whole (convex) box is
        if (!perspective_) return widen(r, 1e-6 * (glm::length(lo) + glm::length(hi) + 1.0));
        if (r.x0 == -kInf) return kEverywhere;
        return tan_widen(r);
    }

    // 1e-6 rad or more at every tan value (d(angle) = d(tan) / (1 + tan^2)).
    static Rect tan_widen(const Rect& r) {
        const double m = std::max({std::abs(r.x0), std::abs(r.x1), std::abs(r.y0), std::abs(r.y1)});
        return widen(r, 1e-6 * (1.0 + m * m));
    }

    bool enabled_;
    bool perspective_;
    dvec3 f_, r_, u_;
    double width_, height_, scale_, aspect_;
    std::vector<Rect> spheres_, boxes_;
    Rect bvh_ = kNowhere;
    bool has_bvh_ = false;
};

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
        return shade(ray, prep_.closest(ray, cand), aux, bits, last, shadow_rays);
    }

    // sample() for up to kLanes positions at once: the primary rays and their hits in lanes,
    // then the shading in lanes too where they all hit one object (shade_lanes), else one
    // lane at a time. Lane l's results are exactly sample(x[l], y[l]): out[l], aux[l] and
    // bits + l * shadow_channels.
    void sample_lanes(int n, const double* x, const double* y, const Candidates& cand,
                      SampleAux* aux, uint32_t* bits, Occluder* last, uint64_t& shadow_rays,
                      dvec3* out) const {
        double px[kLanes], py[kLanes];
        for (int l = 0; l < kLanes; ++l) {  // unused lanes repeat lane 0
            px[l] = x[l < n ? l : 0];
            py[l] = y[l < n ? l : 0];
        }
        CameraRays::Lanes w;
        camera_.eye_relative(px, py, w);
        RayLanes<T> rays;
        for (int l = 0; l < kLanes; ++l) {
            rays.ox[l] = T(w.ox[l]);
            rays.oy[l] = T(w.oy[l]);
            rays.oz[l] = T(w.oz[l]);
            rays.dx[l] = T(w.dx[l]);
            rays.dy[l] = T(w.dy[l]);
            rays.dz[l] = T(w.dz[l]);
        }
        HitLanes<T> hits;
        prep_.closest_lanes(n, rays, cand, hits);
        const int nc = prep_.shadow_channels;
        bool one_object = hits.object[0] != typename HitLanes<T>::I(kNoObject);
        for (int l = 1; l < n; ++l) one_object = one_object && hits.object[l] == hits.object[0];
        if (one_object) {  // the common case inside an object: shaded in lanes as well
            shade_lanes(n, rays, hits, aux, bits, last, shadow_rays, out);
            return;
        }
        const dvec3 background = scene_.background;
        // Across a silhouette: misses directly (what shade() gives them, without the call:
        // most of an empty span's time), hits one at a time.
        for (int l = 0; l < n; ++l) {
            uint32_t* b = bits + size_t(l) * size_t(nc);
            if (hits.object[l] == typename HitLanes<T>::I(kNoObject)) {
                clear_bits(b);
                aux[l] = SampleAux{};
                out[l] = background;
            } else {
                out[l] = shade(rays.ray(l), hits.hit(l), aux[l], b, last, shadow_rays);
            }
        }
    }

  private:
    // One sample's shadow words to 0.
    void clear_bits(uint32_t* bits) const {
        if (prep_.shadow_channels == 1)  // the common case, without a call to memset
            bits[0] = 0;
        else
            std::fill(bits, bits + prep_.shadow_channels, 0u);
    }

    // shade() for lanes 0..n-1 that all hit one object (so one material): every lane computes
    // exactly what shade() computes, in the same order, with its branches turned into selects
    // where they vary by lane. Shadow rays go through occluded_lanes; pow() (fractional
    // exponents) and the triangles' P and N are computed one lane at a time.
    void shade_lanes(int n, const RayLanes<T>& rays, const HitLanes<T>& hits, SampleAux* aux,
                     uint32_t* bits, Occluder* last, uint64_t& shadow_rays, dvec3* out) const {
        constexpr T inf = std::numeric_limits<T>::infinity();
        const int nc = prep_.shadow_channels;
        std::fill(bits, bits + size_t(n) * size_t(nc), 0u);
        const uint32_t object = uint32_t(hits.object[0]);
        const HitKind kind = HitKind(hits.kind[0]);
        const bool flat = kind == HitKind::Triangle && !prep_.meshes[object].smooth;
        for (int l = 0; l < n; ++l) {
            aux[l].id = object;
            aux[l].face = flat ? prep_.bvh.triangles()[uint32_t(hits.prim[l])].local : kNoObject;
        }

        // P and N (hit_point, surface_normal, then N turned toward the viewer).
        alignas(64) T px[kLanes], py[kLanes], pz[kLanes], nx[kLanes], ny[kLanes], nz[kLanes];
        if (kind == HitKind::Triangle) {  // gathers from the mesh: one lane at a time
            for (int l = 0; l < kLanes; ++l) {
                const Hit<T> h = hits.hit(l < n ? l : 0);
                const V p = prep_.hit_point(rays.ray(l), h), nrm = prep_.surface_normal(h, p);
                px[l] = p.x, py[l] = p.y, pz[l] = p.z;
                nx[l] = nrm.x, ny[l] = nrm.y, nz[l] = nrm.z;
            }
        } else {
            for (int l = 0; l < kLanes; ++l) {
                const T t = hits.t[l];
                px[l] = rays.ox[l] + t * rays.dx[l];
                py[l] = rays.oy[l] + t * rays.dy[l];
                pz[l] = rays.oz[l] + t * rays.dz[l];
            }
            const uint32_t prim = uint32_t(hits.prim[0]);
            if (kind == HitKind::Sphere) {
                const V c = prep_.spheres[prim].center;
                for (int l = 0; l < kLanes; ++l) {
                    const T sx = px[l] - c.x, sy = py[l] - c.y, sz = pz[l] - c.z;
                    const T inv = T(1) / std::sqrt(sx * sx + sy * sy + sz * sz);
                    nx[l] = sx * inv, ny[l] = sy * inv, nz[l] = sz * inv;
                }
            } else if (kind == HitKind::Plane) {
                const V pn = prep_.planes[prim].normal;
                for (int l = 0; l < kLanes; ++l) nx[l] = pn.x, ny[l] = pn.y, nz[l] = pn.z;
            } else {  // a box face: P snapped onto it, N its axis
                const auto& b = prep_.boxes[prim];
                T* pc[3] = {px, py, pz};
                T* nc3[3] = {nx, ny, nz};
                for (int a = 0; a < 3; ++a)
                    for (int l = 0; l < kLanes; ++l) {
                        const bool on = hits.axis[l] == a;
                        const T v = pc[a][l];
                        const T snapped =
                            std::abs(v - b.lo[a]) <= std::abs(v - b.hi[a]) ? b.lo[a] : b.hi[a];
                        pc[a][l] = on ? snapped : v;
                        nc3[a][l] = on ? T(1) : T(0);
                    }
            }
        }
        alignas(64) T vx[kLanes], vy[kLanes], vz[kLanes];
        for (int l = 0; l < kLanes; ++l) {
            const T dx = rays.dx[l], dy = rays.dy[l], dz = rays.dz[l];
            const bool away = nx[l] * dx + ny[l] * dy + nz[l] * dz > T(0);
            nx[l] = away ? -nx[l] : nx[l];
            ny[l] = away ? -ny[l] : ny[l];
            nz[l] = away ? -nz[l] : nz[l];
            vx[l] = prep_.orthographic ? prep_.view_dir.x : -dx;
            vy[l] = prep_.orthographic ? prep_.view_dir.y : -dy;
            vz[l] = prep_.orthographic ? prep_.view_dir.z : -dz;
        }

        const auto& mat = prep_.materials[size_t(prep_.object_material[object])];
        alignas(64) T cr[kLanes], cg[kLanes], cb[kLanes];
        for (int l = 0; l < kLanes; ++l)
            cr[l] = mat.ambient_term.x, cg[l] = mat.ambient_term.y, cb[l] = mat.ambient_term.z;
        for (size_t i = 0; i < prep_.lights.size(); ++i) {
            const auto& light = prep_.lights[i];
            alignas(64) T lx[kLanes], ly[kLanes], lz[kLanes], dist[kLanes], ndl[kLanes];
            alignas(64) LaneInt<T> valid[kLanes];
            if (light.directional) {
                for (int l = 0; l < kLanes; ++l) {
                    lx[l] = light.to_light.x, ly[l] = light.to_light.y, lz[l] = light.to_light.z;
                    dist[l] = inf;
                    valid[l] = 1;
                }
            } else {
                const V at = light.position;
                for (int l = 0; l < kLanes; ++l) {
                    const T tx = at.x - px[l], ty = at.y - py[l], tz = at.z - pz[l];
                    const T d = std::sqrt(tx * tx + ty * ty + tz * tz);
                    valid[l] = d > T(0) ? 1 : 0;  // else the light sits on the surface
                    lx[l] = tx / d, ly[l] = ty / d, lz[l] = tz / d;
                    dist[l] = d;
                }
            }
            bool lit[kLanes], attached[kLanes];
            for (int l = 0; l < kLanes; ++l) {
                ndl[l] = nx[l] * lx[l] + ny[l] * ly[l] + nz[l] * lz[l];
                attached[l] = valid[l] && ndl[l] <= T(0);  // no light reaches
                lit[l] = valid[l] && !(ndl[l] <= T(0));
            }
            const uint32_t bit = 1u << (i % 32);
            if (light.shadows)
                for (int l = 0; l < n; ++l)
                    if (attached[l]) bits[size_t(l) * size_t(nc) + i / 32] |= bit;
            if (light.trace) {
                RayLanes<T> shadow;
                bool pending[kLanes], occluded[kLanes];
                for (int l = 0; l < kLanes; ++l) {
                    shadow.ox[l] = px[l], shadow.oy[l] = py[l], shadow.oz[l] = pz[l];
                    shadow.dx[l] = lx[l], shadow.dy[l] = ly[l], shadow.dz[l] = lz[l];
                    pending[l] = l < n && lit[l];
                    shadow_rays += pending[l] ? 1 : 0;
                }
                prep_.occluded_lanes(i, shadow, dist, hits, pending, last[i], occluded);
                for (int l = 0; l < n; ++l)
                    if (pending[l] && occluded[l]) {
                        bits[size_t(l) * size_t(nc) + i / 32] |= bit;
                        lit[l] = false;
                    }
            }
            // term = kd (N.L) C + ks W S, as shade() sums it. The branches that are the same
            // for every lane (model, material, light) stay outside the loops, so that the
            // loops vectorise.
            alignas(64) T spec[kLanes];
            if (mat.do_specular) {
                alignas(64) T cosine[kLanes];
                if (mat.specular == SpecularModel::Phong) {
                    for (int l = 0; l < kLanes; ++l)  // phong_cosine: R = 2 (N.L) N - L, R.V
                        cosine[l] = phong_cosine(V(nx[l], ny[l], nz[l]), V(lx[l], ly[l], lz[l]),
                                                 V(vx[l], vy[l], vz[l]), ndl[l]);
                } else if (light.constant_half) {
                    const V hv = light.half;
                    for (int l = 0; l < kLanes; ++l)
                        cosine[l] = nx[l] * hv.x + ny[l] * hv.y + nz[l] * hv.z;
                } else {
                    for (int l = 0; l < kLanes; ++l) {  // half_vector, then N.H
                        const T sx = lx[l] + vx[l], sy = ly[l] + vy[l], sz = lz[l] + vz[l];
                        const T len = std::sqrt(sx * sx + sy * sy + sz * sz);
                        const bool ok = len > T(0);
                        // Divided before the selects: a division in one arm only is not
                        // vectorised (it might trap).
                        const T qx = sx / len, qy = sy / len, qz = sz / len;
                        const T hx = ok ? qx : nx[l], hy = ok ? qy : ny[l], hz = ok ? qz : nz[l];
                        cosine[l] = nx[l] * hx + ny[l] * hy + nz[l] * hz;
                    }
                }
                if (mat.int_shininess >= 0) {  // integer_power, the same squarings per lane
                    alignas(64) T x[kLanes];
                    for (int l = 0; l < kLanes; ++l) {
                        x[l] = std::max(T(0), cosine[l]);
                        spec[l] = T(1);
                    }
                    for (unsigned e = unsigned(mat.int_shininess); e;) {
                        if (e & 1u)
                            for (int l = 0; l < kLanes; ++l) spec[l] *= x[l];
                        e >>= 1;
                        if (e)
                            for (int l = 0; l < kLanes; ++l) x[l] *= x[l];
                    }
                } else {
                    for (int l = 0; l < kLanes; ++l)
                        spec[l] = l < n ? specular_lobe(cosine[l], mat.shininess) : T(0);
                }
                const T ks = mat.ks, ior = mat.ior;
                if (!mat.do_fresnel)
                    for (int l = 0; l < kLanes; ++l) spec[l] = ks * T(1) * spec[l];
                else if (mat.fresnel == FresnelModel::Schlick)
                    for (int l = 0; l < kLanes; ++l)
                        spec[l] = ks * fresnel_schlick(ndl[l], ior) * spec[l];
                else if (mat.fresnel == FresnelModel::Exact)
                    for (int l = 0; l < kLanes; ++l)
                        spec[l] = ks * fresnel_exact(ndl[l], ior) * spec[l];
                else
                    for (int l = 0; l < kLanes; ++l) spec[l] = ks * T(1) * spec[l];
            }
            const V rad = light.radiance, c = mat.color;
            const T kd = mat.kd;
            const bool inverse_square = light.inverse_square, specular = mat.do_specular;
            for (int l = 0; l < kLanes; ++l) {
                const T d2 = dist[l] * dist[l];
                const T fr = rad.x / d2, fg = rad.y / d2, fb = rad.z / d2;  // (see half_vector)
                const T rr = inverse_square ? fr : rad.x, rg = inverse_square ? fg : rad.y,
                        rb = inverse_square ? fb : rad.z;
                const T diffuse = kd * ndl[l];
                T tr = diffuse * c.x, tg = diffuse * c.y, tb = diffuse * c.z;
                const T sp = specular ? spec[l] : T(0);
                tr = specular ? tr + sp : tr;
                tg = specular ? tg + sp : tg;
                tb = specular ? tb + sp : tb;
                cr[l] = lit[l] ? cr[l] + rr * tr : cr[l];
                cg[l] = lit[l] ? cg[l] + rg * tg : cg[l];
                cb[l] = lit[l] ? cb[l] + rb * tb : cb[l];
            }
        }
        for (int l = 0; l < n; ++l) out[l] = dvec3(V(cr[l], cg[l], cb[l]));
    }

    // The radiance along a primary ray that met `hit` (or nothing).
    dvec3 shade(const Ray<T>& ray, const Hit<T>& hit, SampleAux& aux, uint32_t* bits,
                Occluder* last, uint64_t& shadow_rays) const {
        clear_bits(bits);
        aux.id = hit.object;
        aux.face = kNoObject;
        if (hit.kind == HitKind::None) return scene_.background;
        if (hit.kind == HitKind::Triangle && !prep_.meshes[hit.object].smooth)
            aux.face = prep_.bvh.triangles()[hit.prim].local;

        const V p = prep_.hit_point(ray, hit);
        V n = prep_.surface_normal(hit, p);
        if (glm::dot(n, ray.dir) > T(0)) n = -n;
        const V v = prep_.orthographic ? prep_.view_dir : -ray.dir;
        const auto& mat = prep_.materials[size_t(prep_.object_material[hit.object])];

        V color = mat.ambient_term;
        for (size_t i = 0; i < prep_.lights.size(); ++i) {
            const auto& light = prep_.lights[i];
            V l;
            T dist = std::numeric_limits<T>::infinity();
            if (light.directional) {
                l = light.to_light;
            } else {
                const V to = light.position - p;
                dist = glm::length(to);
                if (!(dist > T(0))) continue;  // the light sits on the surface: no direction
                l = to / dist;
            }
            const T n_dot_l = glm::dot(n, l);
            const uint32_t bit = 1u << (i % 32);
            if (n_dot_l <= T(0)) {  // no light reaches: attached shadow
                if (light.shadows) bits[i / 32] |= bit;
                continue;
            }
            if (light.trace) {
                ++shadow_rays;
                if (prep_.occluded(i, Ray<T>{p, l}, dist, hit, last[i])) {
                    bits[i / 32] |= bit;
                    continue;
                }
            }
            V radiance = light.radiance;
            if (light.inverse_square) radiance = radiance / (dist * dist);
            V term = (mat.kd * n_dot_l) * mat.color;
            if (mat.do_specular) {
                T cosine;
                if (mat.specular == SpecularModel::Phong) {
                    cosine = phong_cosine(n, l, v, n_dot_l);
                } else {
                    const V h = light.constant_half ? light.half : half_vector(n, l, v);
                    cosine = glm::dot(n, h);
                }
                const T s = mat.int_shininess >= 0
                                ? integer_power(std::max(T(0), cosine), unsigned(mat.int_shininess))
                                : specular_lobe(cosine, mat.shininess);
                const T weight = mat.do_fresnel ? fresnel(mat.fresnel, n_dot_l, mat.ior) : T(1);
                term += V(mat.ks * weight * s);
            }
            color += radiance * term;
        }
        return dvec3(color);
    }

    const Scene& scene_;
    const Prepared<T>& prep_;
    CameraRays camera_;
};

template <typename T>
RenderResult render_with(const Scene& scene, const RenderOptions& opt) {
    const Skips skips = opt.skips ? opt.skip : Skips::none();
    const RenderPlan plan = make_plan(scene, skips);
    const Prepared<T> prep(scene, plan, skips.triangle_grids);
    const Tracer<T> tracer(scene, prep);

    const int w = scene.image.width, h = scene.image.height;
    const int k = opt.grid_k.value_or(scene.image.k);
    const int nc = prep.shadow_channels;
    const size_t npix = size_t(w) * size_t(h);
    RenderResult out;
    out.width = w;
    out.height = h;
    out.aux.width = w;
    out.aux.height = h;
    out.aux.shadow_channels = nc;
    out.rgb.assign(npix * 3, 0.0f);
    out.aux.id.assign(npix, kNoObject);
    out.aux.face.assign(npix, kNoObject);
    out.aux.shadow.assign(npix * size_t(nc), 0u);
    if (k > 1) out.aux.mixed.assign(npix, 0u);
    std::vector<uint8_t> refine;  // adaptive: pixels that get the full grid

    std::atomic<uint64_t> primary{0}, shadow{0}, refined{0};
    std::atomic<int> rows_done{0};
    const int centre = k / 2;
    const bool adaptive = opt.adaptive && k > 1;
    const int passes = adaptive ? 2 : 1;
    const int total_rows = h * passes;

    // Through raw pointers (the arrays keep their size from here on), so that the stores of
    // one pixel do not make the compiler reload the others' addresses.
    float* const rgb_out = out.rgb.data();
    uint32_t* const id_out = out.aux.id.data();
    uint32_t* const face_out = out.aux.face.data();
    uint32_t* const shadow_out = out.aux.shadow.data();
    auto store = [rgb_out](size_t pix, const dvec3& c) {
        for (int ch = 0; ch < 3; ++ch) rgb_out[pix * 3 + size_t(ch)] = float(c[ch]);
    };

    // What one worker keeps between pixels: shadow-bit scratch, the current span's
    // candidate list, its shadow cache (one Occluder per light) and the lanes of a batch.
    constexpr int kSpan = kLanes;  // pixels of a row that share one candidate list
    const PrimaryCull cull(scene, prep, skips.primary_culling);
    const bool lanes = skips.ray_batches;
    struct Worker {
        std::vector<uint32_t> bits, centre_bits;
        std::vector<Occluder> last;
        Candidates cand;
        int span = -1;
        uint64_t shadow_rays = 0, primary_rays = 0, refined = 0;
        std::vector<double> sx, sy;       // sample positions of one pixel's grid, centre first
        std::vector<uint32_t> lane_bits;  // kLanes * shadow_channels
        SampleAux lane_aux[kLanes];
        dvec3 lane_rgb[kLanes];
    };
    auto candidates = [&](Worker& wk, int i, int j) -> const Candidates& {
        if (i / kSpan != wk.span) {
            wk.span = i / kSpan;
            cull.candidates(wk.span * kSpan, std::min(w, (wk.span + 1) * kSpan), j, j + 1, wk.cand);
        }
        return wk.cand;
    };
    auto write_aux = [&](size_t pix, const SampleAux& aux, const uint32_t* b) {
        id_out[pix] = aux.id;
        face_out[pix] = aux.face;
        if (nc == 1)  // the common case, without a call to memmove
            shadow_out[pix] = b[0];
        else
            std::copy(b, b + nc, shadow_out + pix * size_t(nc));
    };

    // The centre samples of row j (k = 1, or adaptive pass 1), a span at a time.
    auto centre_row = [&](Worker& wk, int j) {
        for (int i0 = 0; i0 < w; i0 += kSpan) {
            const int n = std::min(kSpan, w - i0);
            const Candidates& cand = candidates(wk, i0, j);
            const size_t row = size_t(j) * size_t(w);
            if (!lanes) {
                for (int i = i0; i < i0 + n; ++i) {
                    SampleAux aux;
                    store(row + size_t(i),
                          tracer.sample(i + 0.5, j + 0.5, cand, aux, wk.centre_bits.data(),
                                        wk.last.data(), wk.shadow_rays));
                    write_aux(row + size_t(i), aux, wk.centre_bits.data());
                }
            } else {
                double x[kLanes], y[kLanes];
                for (int l = 0; l < n; ++l) {
                    x[l] = (i0 + l) + 0.5;
                    y[l] = j + 0.5;
                }
                tracer.sample_lanes(n, x, y, cand, wk.lane_aux, wk.lane_bits.data(), wk.last.data(),
                                    wk.shadow_rays, wk.lane_rgb);
                for (int l = 0; l < n; ++l) {
                    store(row + size_t(i0 + l), wk.lane_rgb[l]);
                    write_aux(row + size_t(i0 + l), wk.lane_aux[l],
                              wk.lane_bits.data() + size_t(l) * size_t(nc));
                }
            }
            wk.primary_rays += uint64_t(n);
        }
    };

    // The k x k grid of one pixel: mean radiance, centre-sample aux, mixed flag. The centre
    // sample first, so every other sample compares against it; the sum in that order.
    auto grid = [&](Worker& wk, int i, int j) {
        const Candidates& cand = candidates(wk, i, j);
        dvec3 acc(0.0);
        SampleAux centre_aux;
        bool mixed = false;
        auto add = [&](const dvec3& c, const SampleAux& aux, const uint32_t* b) {
            acc += c;
            mixed = mixed || aux.id != centre_aux.id || aux.face != centre_aux.face ||
                    !std::equal(b, b + nc, wk.centre_bits.begin());
        };
        if (!lanes) {
            SampleAux aux;
            acc += tracer.sample(i + (centre + 0.5) / k, j + (centre + 0.5) / k, cand, centre_aux,
                                 wk.centre_bits.data(), wk.last.data(), wk.shadow_rays);
            for (int t = 0; t < k; ++t)
                for (int s = 0; s < k; ++s) {
                    if (s == centre && t == centre) continue;
                    add(tracer.sample(i + (s + 0.5) / k, j + (t + 0.5) / k, cand, aux,
                                      wk.bits.data(), wk.last.data(), wk.shadow_rays),
                        aux, wk.bits.data());
                }
        } else {
            int m = 0;
            wk.sx[m] = i + (centre + 0.5) / k;
            wk.sy[m++] = j + (centre + 0.5) / k;
            for (int t = 0; t < k; ++t)
                for (int s = 0; s < k; ++s) {
                    if (s == centre && t == centre) continue;
                    wk.sx[m] = i + (s + 0.5) / k;
                    wk.sy[m++] = j + (t + 0.5) / k;
                }
            for (int c0 = 0; c0 < m; c0 += kLanes) {
                const int n = std::min(kLanes, m - c0);
                tracer.sample_lanes(n, &wk.sx[size_t(c0)], &wk.sy[size_t(c0)], cand, wk.lane_aux,
                                    wk.lane_bits.data(), wk.last.data(), wk.shadow_rays,
                                    wk.lane_rgb);
                for (int l = 0; l < n; ++l) {
                    const uint32_t* b = wk.lane_bits.data() + size_t(l) * size_t(nc);
                    if (c0 + l == 0) {
                        acc += wk.lane_rgb[0];
                        centre_aux = wk.lane_aux[0];
                        std::copy(b, b + nc, wk.centre_bits.begin());
                    } else {
                        add(wk.lane_rgb[l], wk.lane_aux[l], b);
                    }
                }
            }
        }
        return std::make_tuple(acc / double(k * k), centre_aux, mixed);
    };

    // Rows run in parallel, each chunk of rows with its own Worker.
    auto run_rows = [&](auto&& body) {
        tbb::parallel_for(tbb::blocked_range<int>(0, h, 1), [&](const tbb::blocked_range<int>& r) {
            Worker wk;
            wk.bits.resize(size_t(nc));
            wk.centre_bits.resize(size_t(nc));
            wk.last.resize(prep.lights.size());
            wk.sx.resize(size_t(k) * size_t(k));
            wk.sy.resize(size_t(k) * size_t(k));
            wk.lane_bits.resize(size_t(kLanes) * size_t(nc));
            for (int j = r.begin(); j < r.end(); ++j) {
                wk.span = -1;
                body(wk, j);
                const int done = ++rows_done;
                if (opt.progress) opt.progress(done, total_rows);
            }
            shadow += wk.shadow_rays;
            primary += wk.primary_rays;
            refined += wk.refined;
        });
    };

    tbb::task_arena arena(opt.threads > 0 ? opt.threads : tbb::task_arena::automatic);
    const auto loop_start = std::chrono::steady_clock::now();
    arena.execute([&] {
        if (!adaptive) {
            if (k == 1) {
                run_rows(centre_row);
                return;
            }
            run_rows([&](Worker& wk, int j) {
                for (int i = 0; i < w; ++i) {
                    const size_t pix = size_t(j) * size_t(w) + size_t(i);
                    auto [c, aux, mixed] = grid(wk, i, j);
                    store(pix, c);
                    write_aux(pix, aux, wk.centre_bits.data());
                    out.aux.mixed[pix] = mixed ? 1u : 0u;
                    wk.primary_rays += uint64_t(k) * uint64_t(k);
                }
            });
            return;
        }
        // Adaptive, pass 1: the pixel centre only.
        run_rows(centre_row);
        // Which pixels need the grid: any aux difference or a value spread in the 3x3.
        refine.assign(npix, 0);
        const std::vector<float> centre_rgb = out.rgb;
        tbb::parallel_for(0, h, [&](int j) {
            for (int i = 0; i < w; ++i) {
                const size_t p = size_t(j) * size_t(w) + size_t(i);
                bool need = false;
                for (int dj = -1; dj <= 1 && !need; ++dj)
                    for (int di = -1; di <= 1 && !need; ++di) {
                        const int x = i + di, y = j + dj;
                        if (x < 0 || y < 0 || x >= w || y >= h) continue;
                        const size_t q = size_t(y) * size_t(w) + size_t(x);
                        need = out.aux.id[q] != out.aux.id[p] ||
                               out.aux.face[q] != out.aux.face[p] ||
                               !std::equal(
                                   out.aux.shadow.begin() + std::ptrdiff_t(q * size_t(nc)),
                                   out.aux.shadow.begin() + std::ptrdiff_t((q + 1) * size_t(nc)),
                                   out.aux.shadow.begin() + std::ptrdiff_t(p * size_t(nc)));
                        for (int ch = 0; ch < 3 && !need; ++ch)
                            need =
                                std::abs(centre_rgb[q * 3 + size_t(ch)] -
                                         centre_rgb[p * 3 + size_t(ch)]) > opt.adaptive_threshold;
                    }
                refine[p] = need ? 1 : 0;
            }
        });
        // Pass 2: the full grid where needed (aux from pass 1 stays: the centre sample).
        run_rows([&](Worker& wk, int j) {
            for (int i = 0; i < w; ++i) {
                const size_t pix = size_t(j) * size_t(w) + size_t(i);
                if (!refine[pix]) continue;
                auto [c, aux, mixed] = grid(wk, i, j);
                store(pix, c);
                write_aux(pix, aux, wk.centre_bits.data());
                out.aux.mixed[pix] = mixed ? 1u : 0u;
                wk.primary_rays += uint64_t(k) * uint64_t(k);
                ++wk.refined;
            }
        });
    });
    out.stats.loop_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - loop_start).count();
    out.stats.primary_rays = primary;
    out.stats.shadow_rays = shadow;
    out.stats.supersampled_pixels = refined;
    return out;
}

}  // namespace

RenderResult render(const Scene& scene, const RenderOptions& options) {
    return options.precision == Precision::Float ? render_with<float>(scene, options)
                                                 : render_with<double>(scene, options);
}

}  // namespace shadeval
