// Shadows through render() itself: acne on lone convex objects (sphere, box, flat convex
// mesh) and light leaking at contact (a sphere and a box resting on a plane), in float and
// double, 1..1e7 from the origin, with the eye either near the object (the scene is offset)
// or 1..1e7 away from it (the eye at the origin, a narrow field of view). Truth is computed
// in long double from the scene's double values; render() is only read through its aux
// channels (object id, flat-mesh face, per-light occlusion bits).
#include <cmath>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include "reference/render.h"
#include "reference/stress/stress_internal.h"

namespace shadeval::stress {
namespace {

constexpr double kLitThreshold = 1e-6;  // the N.L > 1e-6
// Float's stated range also needs N.L > 1e-5: its normal is off by ~1e-6 at a few radii
// from the eye, so a pixel lit at N.L = 2e-6 can come out attached-shadowed.
constexpr double kFloatLitThreshold = 1e-5;
// A flat mesh's pair whose shadow ray clears an edge of P's triangle by less than this many
// float units u R (u = 2^-24, R = the triangle's largest eye-relative vertex) is beyond what
// float resolves: the ray leaves P at height 0 and is t N.L above the plane after t, so at
// the edge it passes h = t_edge N.L above the neighbour's edge, while float's P is off its
// plane by up to ~5 u R (vertices rounded once, then a barycentric sum of three products),
// the shared edge by u R (its rounded vertices) and the neighbour's watertight test by ~3 u R
// (translating and shearing its vertices): ~9 u R in all, 16 with a margin. There the
// neighbour can be met at its edge whatever N.L is (stress seed 2^64 - 1: h = 0.19 u R at
// N.L = 9.7e-5, P 0.002 of the triangle from the edge). Such pairs count in the fractions
// but not in float's bound; their number is `edge_grazing`. Double's u is 2^-53: no strip.
constexpr long double kEdgeClearanceUnits = 16;
constexpr double kMargin = 0.01;  // of the occluder's size: leak/false-shadow certainty
constexpr int kRanges = 8;        // 1e0 .. 1e7
constexpr int kLights = 6;        // 4 directional + 2 point

enum class Shape3 { Sphere, Box, Mesh };
enum class Placement { Offset, EyeDistance };
const char* shape_name(Shape3 s) {
    return s == Shape3::Sphere ? "sphere" : s == Shape3::Box ? "box" : "flat_mesh";
}
const char* placement_name(Placement p) {
    return p == Placement::Offset ? "offset" : "eye_distance";
}

// Where the object's centre and the eye go for range 10^k.
struct Frame {
    dvec centre, eye;
    double fov;
};
Frame place(Placement p, double range, double view_radius, double eye_radius, const dvec& dir,
            const dvec& off) {
    Frame f;
    if (p == Placement::Offset) {
        f.centre = off * range;
        f.eye = f.centre + dir * eye_radius;
    } else {
        const double d = std::max(range, eye_radius);
        f.eye = dvec(0.0);
        f.centre = -dir * d;
    }
    const double d = glm::length(f.eye - f.centre);
    f.fov = 2.0 * std::atan(view_radius / d) * 180.0 / M_PI;
    return f;
}

Scene base(int side, const Frame& f, const dvec& look_at) {
    Scene s;
    s.name = "stress";
    s.image.width = s.image.height = side;
    s.camera.type = CameraType::Perspective;
    s.camera.position = f.eye;
    s.camera.look_at = look_at;
    const dvec fwd = glm::normalize(look_at - f.eye);
    s.camera.up = std::abs(fwd.y) < 0.9 ? dvec(0, 1, 0) : dvec(1, 0, 0);
    s.camera.fov_y = f.fov;
    Material m;
    m.name = "m";
    m.kd = 1;
    m.ks = 0.5;
    m.shininess = 40;
    s.materials.push_back(m);
    return s;
}

struct Truth {
    bool hit = false;
    lvec p, n;      // eye-relative hit point, outward normal
    lvec tri[3]{};  // flat mesh: the triangle met, eye-relative
};

// Exact first crossing of the ray t d (origin at the eye) with a sphere, eye-relative.
bool sphere_hit(const lvec& d, const lvec& c, ld r, ld& t) {
    const ld a = glm::dot(d, d), b = glm::dot(-c, d);
    const lvec f = -c - (b / a) * d;
    const ld h = glm::length(f);
    if (h >= r) return false;
    const ld sq = std::sqrt(a * (r - h) * (r + h));
    t = (-b - sq) / a;
    return t > 0;
}

struct Cell {  // one (precision, placement, range) of one test
    uint64_t eligible = 0, bad = 0, missed = 0, wrong_face = 0;
    uint64_t bad_above_float_threshold = 0;  // bad with true N.L > kFloatLitThreshold
    double max_n_dot_l_bad = 0;              // the most lit (truth) pair that was marked occluded
    uint64_t edge_grazing = 0;  // flat mesh, float: pairs within float's edge strip (not bound)
    void merge(const Cell& o) {
        eligible += o.eligible;
        bad += o.bad;
        missed += o.missed;
        wrong_face += o.wrong_face;
        bad_above_float_threshold += o.bad_above_float_threshold;
        edge_grazing += o.edge_grazing;
        max_n_dot_l_bad = std::max(max_n_dot_l_bad, o.max_n_dot_l_bad);
    }
};

struct Job {
    bool leak = false;
    Shape3 shape = Shape3::Sphere;
    Placement placement = Placement::Offset;
    int range = 0;
    Precision precision = Precision::Double;
};

struct JobResult {
    Cell acne;          // acne scenes: lit pairs of the object marked occluded
    Cell leak;          // leak scenes: plane pairs certainly in shadow but lit
    Cell false_shadow;  // leak scenes: plane pairs certainly lit but occluded
    Cell contact_acne;  // leak scenes: lit pairs of the occluder marked occluded
    uint64_t pixels = 0;
    FiniteCount finite;
};

void add_lights(Scene& s, std::mt19937_64& rng, const dvec& centre, bool above_only) {
    for (int i = 0; i < kLights; ++i) {
        Light l;
        if (i < 4) {
            l.type = LightType::Directional;
            dvec d = random_unit(rng);
            if (above_only) d.y = -std::abs(d.y) - 0.3;
            l.direction = glm::normalize(d);
        } else {
            l.type = LightType::Point;
            dvec o = random_unit(rng) * uniform(rng, 2.5, 10.0);
            if (above_only) o.y = std::abs(o.y) + 3.0;
            l.position = centre + o;
        }
        l.intensity = 0.3;
        s.lights.push_back(l);
    }
}

lvec light_dir(const Scene& s, int i, const lvec& p_rel) {
    const Light& l = s.lights[size_t(i)];
    if (l.type == LightType::Directional) return -glm::normalize(to_l(l.direction));
    const lvec to = to_l(l.position) - to_l(s.camera.position) - p_rel;
    return to / glm::length(to);
}
ld light_dist(const Scene& s, int i, const lvec& p_rel) {
    const Light& l = s.lights[size_t(i)];
    if (l.type == LightType::Directional) return std::numeric_limits<ld>::infinity();
    return glm::length(to_l(l.position) - to_l(s.camera.position) - p_rel);
}

// The exact hit of a pixel's centre ray with a sphere, box or (by the renderer's face) a
// flat mesh triangle; eye-relative, long double.
Truth truth_for(const Scene& s, const Object& obj, const lvec& d, uint32_t face) {
    Truth t;
    const lvec eye = to_l(s.camera.position);
    if (const auto* sp = std::get_if<Sphere>(&obj.shape)) {
        ld th;
        const lvec c = to_l(sp->center) - eye;
        if (!sphere_hit(d, c, ld(sp->radius), th)) return t;
        t.p = th * d;
        t.n = (t.p - c) / ld(sp->radius);
        t.hit = true;
    } else if (const auto* b = std::get_if<Box>(&obj.shape)) {
        ld tn, tf;
        int an, af;
        const Ray<ld> ray{lvec(0), d};
        if (!box_span(ray, to_l(b->min) - eye, to_l(b->max) - eye, tn, tf, an, af) || !(tn > 0))
            return t;
        // Within a hair of an edge the face is ambiguous: not a clean test pixel.
        t.p = tn * d;
        const lvec lo = to_l(b->min) - eye, hi = to_l(b->max) - eye;
        for (int a = 0; a < 3; ++a) {
            if (a == an) continue;
            const ld size = hi[a] - lo[a];
            if (t.p[a] - lo[a] < 1e-6L * size || hi[a] - t.p[a] < 1e-6L * size) return t;
        }
        t.n = lvec(0);
        t.n[an] = d[an] > 0 ? -1 : 1;
        t.hit = true;
    } else if (const auto* m = std::get_if<Mesh>(&obj.shape)) {
        if (face == kNoObject || face >= m->triangles.size()) return t;
        const auto& tri = m->triangles[face];
        const lvec p0 = to_l(m->positions[tri[0]]) - eye, p1 = to_l(m->positions[tri[1]]) - eye,
                   p2 = to_l(m->positions[tri[2]]) - eye;
        t.tri[0] = p0;
        t.tri[1] = p1;
        t.tri[2] = p2;
        t.n = glm::normalize(glm::cross(p1 - p0, p2 - p0));
        const ld denom = glm::dot(d, t.n);
        if (denom == 0) return t;
        t.p = (glm::dot(p0, t.n) / denom) * d;
        t.hit = true;  // n stays outward: a back face here means the ray slipped
    }
    return t;
}

// How far above its triangle's plane the ray from the hit point along l passes over the
// edge where it leaves the triangle (seen along n): t_exit N.L, t_exit the distance along l
// to the first edge line the in-plane part of l runs toward.
ld edge_clearance(const Truth& t, const lvec& l) {
    const ld ndl = glm::dot(t.n, l);
    const lvec along = l - ndl * t.n;
    ld t_exit = std::numeric_limits<ld>::infinity();
    for (int k = 0; k < 3; ++k) {
        const lvec& a = t.tri[k];
        const lvec& b = t.tri[(k + 1) % 3];
        const lvec inward = glm::normalize(glm::cross(t.n, b - a));  // counter-clockwise faces
        const ld rate = glm::dot(along, inward);
        if (rate < 0) t_exit = std::min(t_exit, std::max(ld(0), glm::dot(t.p - a, inward)) / -rate);
    }
    return t_exit * ndl;
}
ld largest_length(const lvec (&tri)[3]) {
    return std::max({glm::length(tri[0]), glm::length(tri[1]), glm::length(tri[2])});
}

// Certainly shadowed (+1), certainly lit (-1) or within the margin (0): the segment from P
// toward light i against the occluder.
int occluder_verdict(const Scene& s, const Object& occ, const lvec& p, const lvec& l, ld dist) {
    const lvec eye = to_l(s.camera.position);
    if (const auto* sp = std::get_if<Sphere>(&occ.shape)) {
        const lvec c = to_l(sp->center) - eye - p;  // centre relative to P
        const ld r = ld(sp->radius);
        const ld along = glm::dot(c, l);
        const ld h = glm::length(c - along * l);
        if (h > r * (1 + kMargin)) return -1;
        if (along + r < 0 || along - r > dist) return -1;
        if (h < r * (1 - kMargin) && along - r * kMargin > 0 && along + r * kMargin < dist)
            return 1;
        return 0;
    }
    const auto& b = std::get<Box>(occ.shape);
    const lvec lo = to_l(b.min) - eye - p, hi = to_l(b.max) - eye - p;
    const ld size = glm::length(hi - lo);
    const Ray<ld> ray{lvec(0), l};
    ld tn, tf;
    int an, af;
    const lvec grow(ld(kMargin) * size);
    if (!box_span(ray, lo - grow, hi + grow, tn, tf, an, af) || tf < 0 || tn > dist) return -1;
    if (box_span(ray, lo + grow, hi - grow, tn, tf, an, af) && tn > 0 && tf < dist) return 1;
    return 0;
}

JobResult run_job(const Job& job, uint64_t seed, uint64_t index, int side) {
    std::mt19937_64 rng(chunk_seed(seed, 50, index));
    const double range = std::pow(10.0, job.range);
    JobResult out;
    Scene s;
    if (!job.leak) {
        const dvec dir = random_unit(rng), off = random_unit(rng);
        const Frame f = place(job.placement, range, 1.3, 4.0, dir, off);
        s = base(side, f, f.centre);
        Object o;
        if (job.shape == Shape3::Sphere) {
            o.shape = Sphere{f.centre, 1.0};
        } else if (job.shape == Shape3::Box) {
            const dvec h(uniform(rng, 0.5, 1), uniform(rng, 0.5, 1), uniform(rng, 0.5, 1));
            o.shape = Box{f.centre - h, f.centre + h};
        } else {
            Mesh m;
            const glm::dmat3 rot = random_rotation(rng);
            for (const auto& v : unit_icosphere().v) m.positions.push_back(f.centre + rot * v);
            m.triangles = unit_icosphere().f;
            m.smooth = false;
            o.shape = m;
        }
        s.objects.push_back(o);
        add_lights(s, rng, f.centre, false);
    } else {
        const double az = uniform(rng, 0, 2 * M_PI), el = uniform(rng, 0.4, 0.9);
        const dvec dir(std::cos(el) * std::cos(az), std::sin(el), std::cos(el) * std::sin(az));
        const dvec off = random_unit(rng);
        const Frame f = place(job.placement, range, 2.5, 6.0, dir, off);
        const dvec look = f.centre + dvec(0, 0.5, 0);
        Frame g = f;
        g.eye = f.eye + (look - f.centre);  // keep the view direction
        s = base(side, g, look);
        Object occ;
        if (job.shape == Shape3::Sphere) {
            occ.shape = Sphere{f.centre + dvec(0, 1, 0), 1.0};
        } else {
            const double h = uniform(rng, 0.5, 1);
            occ.shape = Box{f.centre - dvec(h, 0, h), f.centre + dvec(h, 2 * h, h)};
        }
        s.objects.push_back(occ);
        Object plane;
        plane.shape = Plane{f.centre, dvec(0, 1, 0)};
        s.objects.push_back(plane);
        add_lights(s, rng, f.centre, true);
    }

    RenderOptions opt;
    opt.precision = job.precision;
    opt.threads = 1;
    opt.skips = false;  // a lone convex object's shadow rays are traced all the same
    const RenderResult r = render(s, opt);
    for (float x : r.rgb) out.finite.check(double(x));

    const CameraRays rays(s);
    const lvec eye = to_l(s.camera.position);
    for (int j = 0; j < side; ++j)
        for (int i = 0; i < side; ++i) {
            const size_t pix = size_t(j) * size_t(side) + size_t(i);
            ++out.pixels;
            const CameraRay cr = rays.eye_relative(i + 0.5, j + 0.5);
            const lvec d = to_l(cr.dir);
            const uint32_t id = r.aux.id[pix];
            const uint32_t bits = r.aux.shadow[pix * size_t(r.aux.shadow_channels)];
            // Which object does the exact ray meet first?
            Truth occ = truth_for(s, s.objects[0], d, r.aux.face[pix]);
            if (!job.leak) {
                if (!occ.hit) continue;
                if (id != 0) {
                    ++out.acne.missed;
                    continue;
                }
                if (glm::dot(occ.n, d) >= 0) {  // the renderer's face looks away: a slip
                    ++out.acne.wrong_face;
                    continue;
                }
                const ld float_units = std::ldexp(ld(1), -24) *
                                       (job.shape == Shape3::Mesh ? largest_length(occ.tri) : 0);
                for (int li = 0; li < kLights; ++li) {
                    const lvec l = light_dir(s, li, occ.p);
                    const ld ndl = glm::dot(occ.n, l);
                    if (!(ndl > kLitThreshold)) continue;
                    ++out.acne.eligible;
                    const bool in_edge_strip =
                        job.precision == Precision::Float && job.shape == Shape3::Mesh &&
                        edge_clearance(occ, l) < kEdgeClearanceUnits * float_units;
                    if (in_edge_strip) ++out.acne.edge_grazing;
                    if (bits & (1u << li)) {
                        ++out.acne.bad;
                        if (ndl > kFloatLitThreshold && !in_edge_strip)
                            ++out.acne.bad_above_float_threshold;
                        out.acne.max_n_dot_l_bad = std::max(out.acne.max_n_dot_l_bad, double(ndl));
                    }
                }
                continue;
            }
            // Leak scenes: the occluder (object 0) or the plane (object 1).
            const auto& pl = std::get<Plane>(s.objects[1].shape);
            const lvec pn = to_l(pl.normal);
            const ld denom = glm::dot(d, pn);
            const ld tp = denom != 0 ? glm::dot(to_l(pl.point) - eye, pn) / denom : -1;
            const bool plane_first = tp > 0 && (!occ.hit || tp < glm::length(occ.p));
            if (occ.hit && !plane_first) {
                if (id != 0) continue;  // a silhouette pixel
                for (int li = 0; li < kLights; ++li) {
                    const ld ndl = glm::dot(occ.n, light_dir(s, li, occ.p));
                    if (!(ndl > kLitThreshold)) continue;
                    ++out.contact_acne.eligible;
                    if (bits & (1u << li)) {
                        ++out.contact_acne.bad;
                        if (ndl > kFloatLitThreshold) ++out.contact_acne.bad_above_float_threshold;
                        out.contact_acne.max_n_dot_l_bad =
                            std::max(out.contact_acne.max_n_dot_l_bad, double(ndl));
                    }
                }
            } else if (plane_first) {
                if (id != 1) continue;
                const lvec p = tp * d;
                for (int li = 0; li < kLights; ++li) {
                    const lvec l = light_dir(s, li, p);
                    if (!(glm::dot(pn, l) > kLitThreshold)) continue;
                    const int v = occluder_verdict(s, s.objects[0], p, l, light_dist(s, li, p));
                    const bool shadowed = bits & (1u << li);
                    if (v > 0) {
                        ++out.leak.eligible;
                        if (!shadowed) ++out.leak.bad, ++out.leak.bad_above_float_threshold;
                    } else if (v < 0) {
                        ++out.false_shadow.eligible;
                        if (shadowed)
                            ++out.false_shadow.bad, ++out.false_shadow.bad_above_float_threshold;
                    }
                }
            }
        }
    return out;
}

nlohmann::json cell_json(const Cell& c) {
    return {{"eligible", c.eligible},
            {"bad", c.bad},
            {"fraction", c.eligible ? double(c.bad) / double(c.eligible) : 0.0},
            {"missed", c.missed},
            {"wrong_face", c.wrong_face},
            {"bad_with_n_dot_l_above_1e-5", c.bad_above_float_threshold},
            {"edge_grazing", c.edge_grazing},
            {"max_true_n_dot_l_of_bad", c.max_n_dot_l_bad}};
}

}  // namespace

// The float range without acne or leaks that docs/stress.md states (checked as a bound):
// every offset to 1e7 (the eye near the object), and eye distances up to this many object
// radii.
constexpr int kFloatEyeDistanceRangeMax = 1;  // 10^1

Part scenes_part(const StressOptions& o) {
    const int side = std::max(8, int(std::lround(96.0 * std::sqrt(std::min(1.0, o.scale)))));
    std::vector<Job> jobs;
    for (Precision pr : {Precision::Double, Precision::Float})
        for (Placement pl : {Placement::Offset, Placement::EyeDistance})
            for (int k = 0; k < kRanges; ++k) {
                for (Shape3 sh : {Shape3::Sphere, Shape3::Box, Shape3::Mesh})
                    jobs.push_back({false, sh, pl, k, pr});
                for (Shape3 sh : {Shape3::Sphere, Shape3::Box})
                    jobs.push_back({true, sh, pl, k, pr});
            }
    std::vector<JobResult> results(jobs.size());
    tbb::parallel_for(size_t(0), jobs.size(),
                      [&](size_t i) { results[i] = run_job(jobs[i], o.seed, i, side); });

    Part p;
    // Per precision x placement x range, plus totals.
    nlohmann::json detail;
    Cell acne_total[2], leak_total[2], false_total[2], contact_total[2];
    for (size_t i = 0; i < jobs.size(); ++i) {
        const Job& j = jobs[i];
        const JobResult& r = results[i];
        p.cases += r.pixels;
        p.finite.merge(r.finite);
        const int pi = j.precision == Precision::Float ? 1 : 0;
        const std::string prec = pi ? "float" : "double";
        const std::string key = fmt::format("1e{}", j.range);
        auto& slot = detail[prec][placement_name(j.placement)][key];
        if (!j.leak) {
            slot["acne"][shape_name(j.shape)] = cell_json(r.acne);
            acne_total[pi].merge(r.acne);
        } else {
            const std::string sh = shape_name(j.shape);
            slot["leak"][sh] = cell_json(r.leak);
            slot["false_shadow"][sh] = cell_json(r.false_shadow);
            slot["contact_acne"][sh] = cell_json(r.contact_acne);
            leak_total[pi].merge(r.leak);
            false_total[pi].merge(r.false_shadow);
            contact_total[pi].merge(r.contact_acne);
        }
    }
    // Float inside the stated range.
    Cell float_acne_in, float_leak_in;
    for (size_t i = 0; i < jobs.size(); ++i) {
        const Job& j = jobs[i];
        if (j.precision != Precision::Float) continue;
        if (!(j.placement == Placement::Offset || j.range <= kFloatEyeDistanceRangeMax)) continue;
        if (!j.leak) {
            float_acne_in.merge(results[i].acne);
        } else {
            float_leak_in.merge(results[i].leak);
            float_leak_in.merge(results[i].false_shadow);
            float_leak_in.merge(results[i].contact_acne);
        }
    }
    // The largest eye-distance range k with no acne, leak or false shadow at any k' <= k.
    int float_clean_upto = -1;
    for (int k = 0; k < kRanges; ++k) {
        uint64_t bad = 0;
        for (size_t i = 0; i < jobs.size(); ++i) {
            const Job& j = jobs[i];
            if (j.precision != Precision::Float || j.placement != Placement::EyeDistance ||
                j.range != k)
                continue;
            bad += results[i].acne.bad_above_float_threshold + results[i].leak.bad +
                   results[i].false_shadow.bad + results[i].contact_acne.bad_above_float_threshold;
        }
        if (bad) break;
        float_clean_upto = k;
    }
    auto frac = [](const Cell& c) { return c.eligible ? double(c.bad) / double(c.eligible) : 0.0; };
    Cell acne_all = acne_total[0];
    acne_all.merge(acne_total[1]);
    p.json = {
        {"acne_fraction",
         {{"overall", frac(acne_all)},
          {"double", frac(acne_total[0])},
          {"float", frac(acne_total[1])},
          {"float_within_stated_range", frac(float_acne_in)},
          {"float_within_stated_range_above_1e-5",
           float_acne_in.eligible
               ? double(float_acne_in.bad_above_float_threshold) / double(float_acne_in.eligible)
               : 0.0},
          {"pairs", acne_all.eligible},
          {"detail", detail}}},
        {"leaking",
         {{"double",
           {{"leaks", cell_json(leak_total[0])},
            {"false_shadows", cell_json(false_total[0])},
            {"contact_acne", cell_json(contact_total[0])}}},
          {"float",
           {{"leaks", cell_json(leak_total[1])},
            {"false_shadows", cell_json(false_total[1])},
            {"contact_acne", cell_json(contact_total[1])}}}}},
        {"float_stated_range",
         {{"offset_max", 1e7},
          {"eye_distance_max", std::pow(10.0, kFloatEyeDistanceRangeMax)},
          {"eye_distance_measured_clean_upto",
           float_clean_upto < 0 ? 0.0 : std::pow(10.0, float_clean_upto)},
          {"note",
           "float: no acne with true N.L > 1e-5 and no leaks for every offset of the scene to 1e7 "
           "(the eye near the objects: render() subtracts the eye in double) with the eye up to "
           "eye_distance_max object radii away; pairs lit at 1e-6 < N.L < 1e-5 can be attached-"
           "shadowed (float's normal is off by ~1e-6); farther eyes: hit points off by ~6e-8 x "
           "distance; flat-mesh pairs whose shadow ray clears an edge by < 16 x 2^-24 x the "
           "vertices' eye distance (edge_grazing) are beyond float's resolution, not bound"}}},
        {"image_side", side},
        {"renders", jobs.size()}};
    auto bound = [&](const std::string& name, double value, double limit, const std::string& what) {
        p.bounds.push_back({name, value, limit, value <= limit, what});
    };
    bound("acne_fraction.double", frac(acne_total[0]), 0, "double, every range 1e0..1e7");
    bound("acne_fraction.float.within_stated_range",
          float_acne_in.eligible
              ? double(float_acne_in.bad_above_float_threshold) / double(float_acne_in.eligible)
              : 0.0,
          0,
          "float, N.L > 1e-5 (flat mesh: outside the edge strip), offsets to 1e7, eye within "
          "10 radii");
    bound("leaking.double", double(leak_total[0].bad + false_total[0].bad + contact_total[0].bad),
          0, "double: contact shadows attached, no false shadows, every range");
    bound("leaking.float.within_stated_range", double(float_leak_in.bad_above_float_threshold), 0,
          "float, offsets to 1e7, eye within 10 radii (contact acne at N.L > 1e-5)");
    return p;
}

}  // namespace shadeval::stress
