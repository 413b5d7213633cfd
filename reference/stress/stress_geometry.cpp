// Intersections (geometry.h, bvh.h) in float and double: sphere roots for tiny and huge
// spheres at 1..1e7 from the eye and for tangent rays, watertightness at shared edges and
// vertices of closed meshes, fans and sliver quads, zero-area triangles, coincident
// box faces and planes.
#include <array>
#include <map>

#include "reference/detail/bvh.h"
#include "reference/stress/stress_internal.h"

namespace shadeval {

void WatertightResult::merge(const WatertightResult& o) {
    rays += o.rays;
    slipped += o.slipped;
    slipped_in_bvh += o.slipped_in_bvh;
    not_front += o.not_front;
    if (worst.empty()) worst = o.worst;
}

namespace stress {

// A closed icosphere (subdivided twice: 162 vertices, 320 triangles) of radius 1.
static Icosphere icosphere(int subdivisions) {
    const double p = (1 + std::sqrt(5.0)) / 2;
    Icosphere m;
    for (auto [a, b] : {std::pair{-1.0, p}, {1.0, p}, {-1.0, -p}, {1.0, -p}}) {
        m.v.push_back(glm::normalize(dvec(a, b, 0)));
        m.v.push_back(glm::normalize(dvec(0, a, b)));
        m.v.push_back(glm::normalize(dvec(b, 0, a)));
    }
    // Vertex order above: (x,y,0) at 0,3,6,9; (0,y,z) at 1,4,7,10; (z,0,x) at 2,5,8,11.
    // Faces: the 20 triangles of the icosahedron, found as all unit-edge triples.
    const double edge = glm::length(m.v[0] - m.v[3]);
    for (uint32_t i = 0; i < 12; ++i)
        for (uint32_t j = i + 1; j < 12; ++j)
            for (uint32_t k = j + 1; k < 12; ++k) {
                auto is_edge = [&](uint32_t a, uint32_t b) {
                    return std::abs(glm::length(m.v[a] - m.v[b]) - edge) < 1e-9;
                };
                if (!is_edge(i, j) || !is_edge(j, k) || !is_edge(i, k)) continue;
                const dvec nrm = glm::cross(m.v[j] - m.v[i], m.v[k] - m.v[i]);
                if (glm::dot(nrm, m.v[i]) > 0)
                    m.f.push_back({i, j, k});
                else
                    m.f.push_back({i, k, j});
            }
    for (int s = 0; s < subdivisions; ++s) {
        std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
        auto midpoint = [&](uint32_t a, uint32_t b) {
            const auto key = std::minmax(a, b);
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            m.v.push_back(glm::normalize(m.v[a] + m.v[b]));
            return mid[key] = uint32_t(m.v.size() - 1);
        };
        std::vector<std::array<uint32_t, 3>> next;
        for (const auto& t : m.f) {
            const uint32_t a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]),
                           c = midpoint(t[2], t[0]);
            next.push_back({t[0], a, c});
            next.push_back({t[1], b, a});
            next.push_back({t[2], c, b});
            next.push_back({a, b, c});
        }
        m.f = next;
    }
    return m;
}

const Icosphere& unit_icosphere() {
    static const Icosphere m = icosphere(2);
    return m;
}

// A random rotation (columns: an orthonormal right-handed frame).
glm::dmat3 random_rotation(std::mt19937_64& rng) {
    const dvec a = random_unit(rng), b = any_perpendicular(a, rng);
    return glm::dmat3(a, b, glm::cross(a, b));
}

namespace {

template <typename T>
constexpr double eps_of() {
    return double(std::numeric_limits<T>::epsilon());
}

// Rays from the eye (the origin) at a closed icosphere of size s at distance D, aimed at
// front-facing vertices and points on front-facing edges, through the BVH.
template <typename T>
void bvh_chunk(std::mt19937_64& rng, uint64_t begin, uint64_t end, WatertightResult& w) {
    const Icosphere& ico = unit_icosphere();
    const double dist = log_uniform(rng, 0, 7);
    const double min_ratio = 4000 * eps_of<T>();
    const double s = dist * std::min(0.3, log_uniform(rng, std::log10(min_ratio), 0));
    const glm::dmat3 rot = random_rotation(rng);
    const dvec centre = random_unit(rng) * dist;
    std::vector<dvec> p;
    for (const auto& v : ico.v) p.push_back(centre + s * (rot * v));
    std::vector<BvhTriangle<double>> tris;
    for (uint32_t i = 0; i < ico.f.size(); ++i)
        tris.push_back({p[ico.f[i][0]], p[ico.f[i][1]], p[ico.f[i][2]], 0, i});
    const Bvh<T> bvh(tris);
    for (uint64_t i = begin; i < end; ++i) {
        const auto& face = ico.f[rng() % ico.f.size()];
        // Front-facing well inside the silhouette, so the first crossing is at the target and
        // the back wall is at least 0.6 s behind it.
        const dvec fn =
            glm::normalize(glm::cross(p[face[1]] - p[face[0]], p[face[2]] - p[face[0]]));
        const dvec target_dir = glm::normalize(p[face[0]]);
        if (glm::dot(fn, -target_dir) < 0.3) continue;
        const int e = int(rng() % 3);
        const double lambda = (i % 4 == 0) ? 0.0 : (i % 4 == 1) ? 0.5 : uniform(rng, 0.02, 0.98);
        // Every face touching the target (all faces of a vertex, both of an edge) must face
        // the eye: an edge-on neighbour folds the projected fan, a silhouette where a miss
        // is legitimate.
        {
            const uint32_t va = face[e], vb = face[(e + 1) % 3];
            bool front = true;
            for (const auto& f2 : ico.f) {
                const bool has_a = f2[0] == va || f2[1] == va || f2[2] == va;
                const bool has_b = f2[0] == vb || f2[1] == vb || f2[2] == vb;
                if (!(lambda == 0.0 ? has_a : has_a && has_b)) continue;
                const dvec n2 =
                    glm::normalize(glm::cross(p[f2[1]] - p[f2[0]], p[f2[2]] - p[f2[0]]));
                front = front && glm::dot(n2, -glm::normalize(p[f2[0]])) > 0.2;
            }
            if (!front) continue;
        }
        const dvec target = p[face[e]] + lambda * (p[face[(e + 1) % 3]] - p[face[e]]);
        const dvec dir = glm::normalize(target);
        const Ray<T> ray{vec3t<T>(T(0)), vec3t<T>(dir)};
        T t_max = std::numeric_limits<T>::infinity(), b1, b2;
        uint32_t index;
        ++w.rays;
        const bool hit = bvh.closest(ray, t_max, index, b1, b2);
        if (!hit || std::abs(double(t_max) - glm::length(target)) > 0.3 * s) {
            // Triangle by triangle, in T and exactly: which part let the ray through?
            T best = std::numeric_limits<T>::infinity();
            ld best_l = std::numeric_limits<ld>::infinity();
            const Ray<ld> ray_l{lvec(0), to_l(ray.dir)};
            for (const auto& tri : bvh.triangles()) {
                T th, u, v;
                if (intersect_triangle(ray, tri.p0, tri.p1, tri.p2, best, th, u, v)) best = th;
                ld tl, ul, vl;
                if (intersect_triangle(ray_l, to_l(tri.p0), to_l(tri.p1), to_l(tri.p2), best_l, tl,
                                       ul, vl))
                    best_l = tl;
            }
            if (std::abs(double(best_l) - glm::length(target)) > 0.3 * s) {
                ++w.not_front;  // the rounded ray misses the front in exact arithmetic too
                continue;
            }
            ++w.slipped;
            if (std::abs(double(best) - glm::length(target)) <= 0.3 * s) ++w.slipped_in_bvh;
            if (w.worst.empty())
                w.worst = {dir.x, dir.y, dir.z, dist, s, hit ? double(t_max) : -1.0};
        }
    }
}

// Triangle by triangle with `fn`: rays at the spokes and the hub of vertex fans (k = 4..11,
// a slightly non-planar ring) and at the long diagonal of sliver quads (width/length down
// to 1e-9). Each ray must hit one of the triangles sharing its target.
template <typename T>
void patch_chunk(std::mt19937_64& rng, uint64_t begin, uint64_t end, TriangleFn<T> fn,
                 WatertightResult& w) {
    using V = vec3t<T>;
    for (uint64_t i = begin; i < end; ++i) {
        const double dist = log_uniform(rng, 0, 7);
        const double min_ratio = 4000 * eps_of<T>();
        const double s = dist * std::min(0.3, log_uniform(rng, std::log10(min_ratio), 0));
        const dvec centre = random_unit(rng) * dist;
        // The patch faces the eye within 70 degrees.
        const dvec axis = glm::normalize(-glm::normalize(centre) + 0.6 * random_unit(rng));
        const dvec e1 = any_perpendicular(axis, rng), e2 = glm::cross(axis, e1);
        std::vector<std::array<dvec, 3>> tris;
        dvec target;
        double width = 0;
        if (i % 2 == 0) {  // fan around centre
            // k >= 4 and +-0.2 of jitter keep every angular gap below 0.7 pi, so the hub is
            // inside its ring and the fan does not fold over itself in the view (a folded
            // fan has a silhouette through the hub, where a miss is no slip).
            const int k = 4 + int(rng() % 8);
            std::vector<dvec> ring;
            const double a0 = uniform(rng, 0, 2 * M_PI);
            for (int j = 0; j < k; ++j) {
                const double a = a0 + 2 * M_PI * (j + uniform(rng, -0.2, 0.2)) / k;
                ring.push_back(centre + s * (std::cos(a) * e1 + std::sin(a) * e2 +
                                             uniform(rng, -0.05, 0.05) * axis));
            }
            for (int j = 0; j < k; ++j)
                tris.push_back({centre, ring[size_t(j)], ring[size_t((j + 1) % k)]});
            const int spoke = int(rng() % uint64_t(k));
            const double lambda = (i / 2) % 3 == 0 ? 0.0 : uniform(rng, 0.02, 0.9);
            target = centre + lambda * (ring[size_t(spoke)] - centre);
        } else {  // sliver quad A B C D split along its long diagonal A-C
            const double min_width = 1e3 * eps_of<T>() * dist;
            width = std::max(min_width, s * log_uniform(rng, -9, 0));
            const dvec a = centre - 0.5 * s * e1, c = centre + 0.5 * s * e1;
            const double tb = uniform(rng, 0.1, 0.9), td = uniform(rng, 0.1, 0.9);
            const dvec b = a + tb * (c - a) + width * e2, d = a + td * (c - a) - width * e2;
            tris.push_back({a, b, c});
            tris.push_back({a, c, d});
            target = a + uniform(rng, 0.02, 0.98) * (c - a);
        }
        const Ray<T> ray{V(T(0)), V(glm::normalize(target))};
        bool hit = false, exact_hit = false;
        // The same rounded ray and vertices in long double: a miss there (the ray passes
        // outside the patch after rounding) is not a slip.
        const Ray<ld> ray_l{lvec(0), to_l(ray.dir)};
        for (const auto& t : tris) {
            T th, u, v;
            if (fn(ray, V(t[0]), V(t[1]), V(t[2]), std::numeric_limits<T>::infinity(), th, u, v))
                hit = true;
            ld tl, ul, vl;
            if (intersect_triangle(ray_l, to_l(V(t[0])), to_l(V(t[1])), to_l(V(t[2])),
                                   std::numeric_limits<ld>::infinity(), tl, ul, vl))
                exact_hit = true;
        }
        if (!exact_hit) continue;
        ++w.rays;
        if (!hit) {
            ++w.slipped;
            if (w.worst.empty()) w.worst = {target.x, target.y, target.z, s, width};
        }
    }
}

}  // namespace
}  // namespace stress

template <typename T>
WatertightResult check_watertight(uint64_t seed, uint64_t rays, bool through_bvh,
                                  TriangleFn<T> fn) {
    const uint64_t stream = (through_bvh ? 30 : 31) + (sizeof(T) == sizeof(float) ? 0 : 10);
    if (through_bvh)
        return stress::run_chunks<WatertightResult>(
            seed, stream, rays, 512,
            [](std::mt19937_64& rng, uint64_t b, uint64_t e, WatertightResult& w) {
                stress::bvh_chunk<T>(rng, b, e, w);
            });
    return stress::run_chunks<WatertightResult>(
        seed, stream, rays, 1024,
        [fn](std::mt19937_64& rng, uint64_t b, uint64_t e, WatertightResult& w) {
            stress::patch_chunk<T>(rng, b, e, fn, w);
        });
}
template WatertightResult check_watertight<float>(uint64_t, uint64_t, bool, TriangleFn<float>);
template WatertightResult check_watertight<double>(uint64_t, uint64_t, bool, TriangleFn<double>);

namespace stress {
namespace {

// Sphere roots against an exact evaluation (long double, non-unit direction allowed) of the
// same rounded inputs.
struct SphereAcc {
    ErrorStat t_scale;  // |t - t_ref| in ulps of max(|oc|, r): the scene's own resolution
    ErrorStat t_scale_near_tangent;  // the same for impacts beyond 0.9 r (information)
    ErrorStat t_rel;                 // relative to t itself (information: large where D ~ r)
    uint64_t rays = 0, misclassified = 0, near_tangent = 0;
    uint64_t zero_area_hits = 0, zero_area_rays = 0;
    uint64_t coincident_rays = 0, coincident_mismatch = 0;
    FiniteCount finite;
    void merge(const SphereAcc& o) {
        t_scale.merge(o.t_scale);
        t_scale_near_tangent.merge(o.t_scale_near_tangent);
        t_rel.merge(o.t_rel);
        rays += o.rays;
        misclassified += o.misclassified;
        near_tangent += o.near_tangent;
        zero_area_hits += o.zero_area_hits;
        zero_area_rays += o.zero_area_rays;
        coincident_rays += o.coincident_rays;
        coincident_mismatch += o.coincident_mismatch;
        finite.merge(o.finite);
    }
};

template <typename T>
void sphere_chunk(std::mt19937_64& rng, uint64_t begin, uint64_t end, SphereAcc& a) {
    using V = vec3t<T>;
    const double eps = eps_of<T>();
    for (uint64_t i = begin; i < end; ++i) {
        const double dist = log_uniform(rng, 0, 7);
        const double r = log_uniform(rng, -6, 6);
        const dvec u = random_unit(rng);
        const dvec centre = u * dist;
        const dvec side = any_perpendicular(u, rng);
        double impact;
        switch (i % 3) {
            case 0:
                impact = r * std::sqrt(uniform(rng, 0, 0.81));
                break;
            case 1:
                impact = r * (1 + ((rng() & 1) ? 1 : -1) * log_uniform(rng, -15, -3));
                break;
            default:
                impact = r * uniform(rng, 0, 2);
                break;
        }
        const dvec dir = glm::normalize(centre + impact * side);
        const Ray<T> ray{V(T(0)), V(dir)};
        const V c_t(centre);
        const T r_t = T(r);
        T t0, t1;
        const bool hit = sphere_roots(ray, c_t, r_t, t0, t1);
        // Exact: |t d - c|^2 = r^2 with the rounded d, c, r.
        const lvec d = to_l(ray.dir), c = to_l(c_t);
        const ld rr = ld(r_t);
        const lvec oc = -c;
        const ld qa = glm::dot(d, d), qb = glm::dot(oc, d);
        const lvec f = oc - (qb / qa) * d;
        const ld h = glm::length(f);
        const ld disc = (rr - h) * (rr + h);
        const ld scale = std::max(glm::length(oc), rr);
        ++a.rays;
        const bool ref_hit = disc >= 0 && (glm::dot(oc, oc) <= rr * rr || qb < 0);
        const ld band = 16 * ld(eps) * scale;
        if (std::abs(h - rr) <= band) {
            ++a.near_tangent;
            continue;
        }
        if (hit != ref_hit) {
            ++a.misclassified;
            continue;
        }
        if (!hit) continue;
        a.finite.check(double(t0));
        a.finite.check(double(t1));
        const ld sq = std::sqrt(qa * disc);
        const ld r0 = (-qb - sq) / qa, r1 = (-qb + sq) / qa;
        const bool outside = glm::dot(oc, oc) > rr * rr;
        const ld ref = outside ? r0 : r1;
        const T got = outside ? t0 : t1;
        const std::vector<double> in = {dir.x, dir.y, dir.z, dist, r};
        // Near tangency t itself is ill-conditioned (dt ~ sqrt(eps r scale)): only rays
        // through the inner 90 % of the disc are held to the bound.
        ErrorStat& st = h <= ld(0.9) * rr ? a.t_scale : a.t_scale_near_tangent;
        if (st.add(ref, ld(got), scale, ulp_of<T>(scale))) st.worst = in;
        if (a.t_rel.add(ref, ld(got), 0, ulp_of<T>(ref))) a.t_rel.worst = in;
    }
}

// Zero-area triangles (a repeated vertex) are never hit; a box face and a coincident
// axis-aligned plane get exactly the same t (the tie rule depends on it).
template <typename T>
void degenerate_chunk(std::mt19937_64& rng, uint64_t begin, uint64_t end, SphereAcc& a) {
    using V = vec3t<T>;
    for (uint64_t i = begin; i < end; ++i) {
        const double dist = log_uniform(rng, 0, 7);
        const dvec c = random_unit(rng) * dist;
        const dvec p0 = c + random_unit(rng) * dist * 0.1, p1 = c + random_unit(rng) * dist * 0.1;
        const dvec target = (i % 2) ? p0 + uniform(rng, 0, 1) * (p1 - p0) : c;
        const Ray<T> ray{V(T(0)), V(glm::normalize(target))};
        T t, b1, b2;
        ++a.zero_area_rays;
        if (intersect_triangle(ray, V(p0), V(p1), V(p1), std::numeric_limits<T>::infinity(), t, b1,
                               b2))
            ++a.zero_area_hits;
        // Box [lo, lo + size] and the plane through lo with normal +-axis.
        const int axis = int(rng() % 3);
        const dvec lo = c - dvec(dist * 0.05), hi = c + dvec(dist * 0.05);
        const dvec aim = lo + dvec(uniform(rng, 0, 0.1 * dist), uniform(rng, 0, 0.1 * dist),
                                   uniform(rng, 0, 0.1 * dist));
        dvec on_face = aim;
        on_face[axis] = lo[axis];
        const Ray<T> r2{V(T(0)), V(glm::normalize(on_face))};
        T tn, tf;
        int an, af;
        // Entering through the lo face of `axis` (not its hi face, which is also `axis`).
        if (!box_span(r2, V(lo), V(hi), tn, tf, an, af) || an != axis || !(r2.dir[axis] > T(0)) ||
            !(tn > T(0)))
            continue;
        V normal(T(0));
        normal[axis] = T(1);
        const T denom = glm::dot(r2.dir, normal);
        const T tp = glm::dot(V(lo) - r2.origin, normal) / denom;
        ++a.coincident_rays;
        if (tp != tn) ++a.coincident_mismatch;
    }
}

nlohmann::json sphere_json(const SphereAcc& a) {
    return {{"rays", a.rays},
            {"t_error_scene_scale", to_json(a.t_scale)},
            {"t_error_scene_scale_near_tangent", to_json(a.t_scale_near_tangent)},
            {"t_error_relative", to_json(a.t_rel)},
            {"near_tangent_excluded", a.near_tangent},
            {"misclassified_outside_band", a.misclassified},
            {"zero_area_rays", a.zero_area_rays},
            {"zero_area_hits", a.zero_area_hits},
            {"coincident_face_plane_rays", a.coincident_rays},
            {"coincident_face_plane_t_mismatch", a.coincident_mismatch}};
}

template <typename T>
SphereAcc sphere_run(const StressOptions& o) {
    const uint64_t stream = sizeof(T) == sizeof(float) ? 40 : 41;
    SphereAcc a = run_chunks<SphereAcc>(o.seed, stream, scaled(o.scale, 200'000, 300), 2048,
                                        [](std::mt19937_64& rng, uint64_t b, uint64_t e,
                                           SphereAcc& s) { sphere_chunk<T>(rng, b, e, s); });
    a.merge(run_chunks<SphereAcc>(o.seed, stream + 2, scaled(o.scale, 50'000, 100), 2048,
                                  [](std::mt19937_64& rng, uint64_t b, uint64_t e, SphereAcc& s) {
                                      degenerate_chunk<T>(rng, b, e, s);
                                  }));
    return a;
}

}  // namespace

Part geometry_part(const StressOptions& o) {
    Part p;
    const SphereAcc sf = sphere_run<float>(o), sd = sphere_run<double>(o);
    const uint64_t bvh_rays = scaled(o.scale, 100'000, 1024),
                   patch_rays = scaled(o.scale, 100'000, 512);
    const WatertightResult wf_bvh = check_watertight<float>(o.seed, bvh_rays, true);
    const WatertightResult wd_bvh = check_watertight<double>(o.seed, bvh_rays, true);
    const WatertightResult wf = check_watertight<float>(o.seed, patch_rays, false);
    const WatertightResult wd = check_watertight<double>(o.seed, patch_rays, false);
    WatertightResult all;
    for (const auto* w : {&wf_bvh, &wd_bvh, &wf, &wd}) all.merge(*w);
    auto wjson = [](const WatertightResult& w) {
        return nlohmann::json{{"rays", w.rays},
                              {"slipped", w.slipped},
                              {"slipped_in_bvh_traversal", w.slipped_in_bvh},
                              {"excluded_exact_miss", w.not_front},
                              {"first_slipped", w.worst}};
    };
    p.json = {{"sphere", {{"float", sphere_json(sf)}, {"double", sphere_json(sd)}}},
              {"watertight",
               {{"rays", all.rays},
                {"slipped", all.slipped},
                {"closed_mesh_bvh", {{"float", wjson(wf_bvh)}, {"double", wjson(wd_bvh)}}},
                {"fans_and_sliver_quads", {{"float", wjson(wf)}, {"double", wjson(wd)}}}}}};
    p.cases = sf.rays + sd.rays + sf.zero_area_rays + sd.zero_area_rays + all.rays;
    p.finite.merge(sf.finite);
    p.finite.merge(sd.finite);
    auto bound = [&](const std::string& name, double value, double limit, const std::string& what) {
        p.bounds.push_back({name, value, limit, value <= limit, what});
    };
    bound("watertight.slipped", double(all.slipped), 0,
          "rays at shared edges/vertices that pass between triangles");
    for (const auto& [tag, s] :
         {std::pair<std::string, const SphereAcc*>{"float", &sf}, {"double", &sd}}) {
        bound("sphere.misclassified." + tag, double(s->misclassified), 0,
              "hit/miss differs from exact outside 16 eps max(D, r) of tangency");
        bound("max_ulps." + tag + ".sphere_t", s->t_scale.max_ulps, 16,
              "sphere t in ulps of max(|eye - centre|, r)");
        bound("zero_area_hits." + tag, double(s->zero_area_hits), 0, "zero-area triangles hit");
        bound("coincident_face_plane_t_mismatch." + tag, double(s->coincident_mismatch), 0,
              "box face vs coincident plane: t must be identical");
    }
    return p;
}

}  // namespace stress
}  // namespace shadeval
