#include "reference/detail/triangle_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include <glm/geometric.hpp>

#include "reference/detail/parallel.h"

namespace shadeval {

namespace {

// How far a triangle is widened, relative to the magnitudes involved: 256 units in the last
// place of T, some fifty times what the watertight test, the hit point and the direction to
// a point light round by together (each a few units).
template <typename T>
constexpr double kWiden = 256.0 * double(std::numeric_limits<T>::epsilon());

constexpr int kMaxCellsPerAxis = 1024;

double l1(const dvec3& p) {
    return std::abs(p.x) + std::abs(p.y) + std::abs(p.z);
}

// What a grid is built over: primitives given by the corners of a convex hull around each
// (a triangle's 3 vertices; the 8 corners of a sphere's or a box's bounds), in double.
template <typename T>
struct TrianglePoints {
    static constexpr int kCorners = 3;
    const Bvh<T>& bvh;
    GridCost cost() const { return triangle_grid_cost(size()); }
    size_t size() const { return bvh.triangles().size(); }
    void get(uint32_t i, dvec3* p) const {
        const auto& t = bvh.triangles();
        p[0] = dvec3(t.p0(i)), p[1] = dvec3(t.p1(i)), p[2] = dvec3(t.p2(i));
    }
    dvec3 centre() const {
        const auto& root = bvh.nodes()[0];
        return 0.5 * (dvec3(root.lo) + dvec3(root.hi));
    }
    bool ball(uint32_t, dvec3&, double&) const { return false; }
};
struct BoxPoints {
    static constexpr int kCorners = 8;
    const std::vector<GridBox>& boxes;
    GridCost cost() const { return box_grid_cost(size()); }
    size_t size() const { return boxes.size(); }
    void get(uint32_t i, dvec3* p) const {
        const GridBox& b = boxes[i];
        for (int c = 0; c < 8; ++c)
            p[c] = dvec3(c & 1 ? b.hi.x : b.lo.x, c & 2 ? b.hi.y : b.lo.y, c & 4 ? b.hi.z : b.lo.z);
    }
    dvec3 centre() const {
        dvec3 lo(std::numeric_limits<double>::max()), hi(std::numeric_limits<double>::lowest());
        for (const GridBox& b : boxes) lo = glm::min(lo, b.lo), hi = glm::max(hi, b.hi);
        return 0.5 * (lo + hi);
    }
    // Whether primitive i is a ball (a sphere): its centre and radius.
    bool ball(uint32_t i, dvec3& centre, double& radius) const {
        centre = boxes[i].centre;
        radius = boxes[i].radius;
        return radius >= 0.0;
    }
};

template <int N>
double magnitude(const dvec3 (&p)[N]) {
    double m = 0.0;
    for (const dvec3& v : p) m = std::max(m, l1(v));
    return m;
}

// Origins that query the grid (the rest ask the BVH): well beyond the primitives and the
// light, so that the widening, which covers them, stays small.
template <typename Points>
double origin_limit(const Points& points, double light) {
    double m = 0.0;
    dvec3 p[Points::kCorners];
    for (uint32_t i = 0; i < points.size(); ++i) {
        points.get(i, p);
        m = std::max(m, magnitude(p));
    }
    return 4.0 * (m + light);
}

int cell(double x, double x0, double scale, int n) {
    const double c = std::floor((x - x0) * scale);
    return !(c > 0.0) ? 0 : (c >= double(n - 1) ? n - 1 : int(c));  // NaN: cell 0
}

}  // namespace

// 24 bytes: a face holds one per triangle it sees while it is built.
template <typename T>
struct TriangleGrid<T>::Footprint {
    float u_lo, u_hi, v_lo, v_hi;  // the widened bounds, rounded outward
    Entry entry;
    // From the bounds in double (relative to the grid's reference point).
    SHADEVAL_INLINE Footprint(double ul, double uh, double vl, double vh, Entry e)
        : u_lo(float_below(ul)),
          u_hi(float_above(uh)),
          v_lo(float_below(vl)),
          v_hi(float_above(vh)),
          entry(e) {}
};

// A triangle's projection on a face: its corners' (u, v) and its widening m along both axes
// (its widened footprint lies within the triangle of these corners grown by m each way).
struct Hull {
    double u[3], v[3], m;
};

// Footprints without hulls (the objects' bounds, small meshes) keep their rectangles.
struct NoHull {
    bool operator()(uint32_t, Hull&) const { return false; }
};

// Which cells of a row a hull can meet: the separating axis test on its three edges'
// normals (the rectangle's own axes are the footprint's bounding rectangle, already
// applied). A cell whose projection on one of them lies beyond the hull's, grown by m, is
// clear of it; on a row of cells, those not clear form one run, found without visiting them.
// Everything is grown by far more than the rounding here (a few units in the last place):
// the hull's extents by a billionth of the magnitudes involved, each cell by a millionth of
// its size (floor((u - u0) su) rounds too), each run by a thousandth of a cell.
class HullRows {
  public:
    HullRows(const Hull& h, double u0, double su, double v0, double sv, double scale)
        : u0_(u0), su_(su), v0_(v0), sv_(sv) {
        for (int c = 0; c < 3; ++c) scale = std::max({scale, std::abs(h.u[c]), std::abs(h.v[c])});
        const double hu = (0.5 + 1e-6) / su, hv = (0.5 + 1e-6) / sv;  // a cell's half sizes
        for (int k = 0; k < 3; ++k) {
            const int a = k, b = (k + 1) % 3;
            nu_[k] = h.v[a] - h.v[b];
            nv_[k] = h.u[b] - h.u[a];
            double s_lo = std::numeric_limits<double>::max(), s_hi = -s_lo;
            for (int c = 0; c < 3; ++c) {
                const double s = nu_[k] * h.u[c] + nv_[k] * h.v[c];
                s_lo = std::min(s_lo, s), s_hi = std::max(s_hi, s);
            }
            const double n1 = std::abs(nu_[k]) + std::abs(nv_[k]);
            // The cell's reach along the normal from its centre, and the tolerance.
            const double r = std::abs(nu_[k]) * (hu + h.m) + std::abs(nv_[k]) * (hv + h.m);
            const double tol = 1e-9 * n1 * (scale + h.m + 1.0);
            lo_[k] = s_lo - r - tol, hi_[k] = s_hi + r + tol;
            inv_[k] = nu_[k] != 0.0 ? 1.0 / nu_[k] : 0.0;
        }
        slack_ = 1e-3 + 1e-9 * (scale + h.m + 1.0) * su;
    }
    // The run [i_lo, i_hi] of row j's cells (within [i0, i1]) that the hull can meet;
    // false when there is none.
    bool run(int j, int i0, int i1, int& i_lo, int& i_hi) const {
        const double cv = v0_ + (double(j) + 0.5) / sv_;
        // A cell of centre (cu, cv) can meet the hull when lo <= nu cu + nv cv <= hi on
        // every edge: an interval of cu.
        double a = -std::numeric_limits<double>::infinity(), b = -a;
        for (int k = 0; k < 3; ++k) {
            const double lo = lo_[k] - nv_[k] * cv, hi = hi_[k] - nv_[k] * cv;
            if (nu_[k] > 0.0) {
                a = std::max(a, lo * inv_[k]), b = std::min(b, hi * inv_[k]);
            } else if (nu_[k] < 0.0) {
                a = std::max(a, hi * inv_[k]), b = std::min(b, lo * inv_[k]);
            } else if (!(lo <= 0.0 && 0.0 <= hi)) {
                return false;
            }
        }
        if (!(a <= b)) return false;
        // Cells whose centre u0 + (i + 0.5) / su lies in [a, b].
        const double x = (a - u0_) * su_ - 0.5 - slack_, y = (b - u0_) * su_ - 0.5 + slack_;
        i_lo = x > double(i0) ? (x <= double(i1) ? int(std::ceil(x)) : i1 + 1) : i0;
        i_hi = y < double(i1) ? (y >= double(i0) ? int(std::floor(y)) : i0 - 1) : i1;
        return i_lo <= i_hi;
    }

  private:
    double u0_, su_, v0_, sv_, slack_;
    double nu_[3], nv_[3], lo_[3], hi_[3], inv_[3];
};

// The cells of a face's footprints at one resolution, a run of a row at a time: counting (how
// many references) and filling both walk the same cells. A footprint whose rectangle spans
// two or more cells each way skips those its hull (if it has one) cannot meet; a rectangle
// one cell wide or high is met in every cell, the hull being connected.
template <typename Footprint, typename HullOf, typename Visit>
void for_each_run(const std::vector<Footprint>& footprints, size_t stride, const HullOf& hull_of,
                  double u0, double su, int nu, double v0, double sv, int nv, double scale,
                  Visit&& visit) {
    Hull h;
    for (size_t k = 0; k < footprints.size(); k += stride) {
        const Footprint& p = footprints[k];
        const int i0 = cell(p.u_lo, u0, su, nu), i1 = cell(p.u_hi, u0, su, nu);
        const int j0 = cell(p.v_lo, v0, sv, nv), j1 = cell(p.v_hi, v0, sv, nv);
        if (!std::is_same_v<HullOf, NoHull> && i1 > i0 && j1 > j0 && su > 0.0 && sv > 0.0 &&
            hull_of(p.entry.triangle, h)) {
            const HullRows rows(h, u0, su, v0, sv, scale);
            int i_lo, i_hi;
            for (int j = j0; j <= j1; ++j)
                if (rows.run(j, i0, i1, i_lo, i_hi))
                    visit(size_t(j) * size_t(nu) + size_t(i_lo), i_hi - i_lo + 1, p.entry);
            continue;
        }
        for (int j = j0; j <= j1; ++j)
            visit(size_t(j) * size_t(nu) + size_t(i0), i1 - i0 + 1, p.entry);
    }
}

template <typename T>
SHADEVAL_INLINE const typename TriangleGrid<T>::Face* TriangleGrid<T>::cube_face(const dvec3& q,
                                                                                 double& u,
                                                                                 double& v,
                                                                                 double& z) const {
    const dvec3 aq(std::abs(q.x), std::abs(q.y), std::abs(q.z));
    const int axis = aq.x >= aq.y ? (aq.x >= aq.z ? 0 : 2) : (aq.y >= aq.z ? 1 : 2);
    z = aq[axis];
    if (!(z > 0.0)) return nullptr;
    u = q[(axis + 1) % 3] / z;
    v = q[(axis + 2) % 3] / z;
    return &faces_[size_t(2 * axis + (q[axis] < 0.0 ? 1 : 0))];
}

template <typename T>
TriangleGrid<T> TriangleGrid<T>::directional(const Bvh<T>& bvh, const vec3t<T>& to_light,
                                             size_t max_references, size_t hull_from) {
    return directional_of(TrianglePoints<T>{bvh}, to_light, max_references, hull_from);
}

template <typename T>
TriangleGrid<T> TriangleGrid<T>::directional_boxes(const std::vector<GridBox>& boxes,
                                                   const vec3t<T>& to_light,
                                                   size_t max_references) {
    return directional_of(BoxPoints{boxes}, to_light, max_references, SIZE_MAX);
}

template <typename T>
template <typename Points>
TriangleGrid<T> TriangleGrid<T>::directional_of(const Points& points, const vec3t<T>& to_light,
                                                size_t max_references, size_t hull_from) {
    if (points.size() == 0) return {};  // nothing to hold (and no centre to take)
    TriangleGrid g;
    g.directional_ = true;
    g.to_light_ = to_light;
    g.d_ = glm::normalize(dvec3(to_light));
    // Any unit vector across d, then the third: a right-handed frame (a, b, d).
    const dvec3 helper = std::abs(g.d_.x) < 0.6 ? dvec3(1, 0, 0) : dvec3(0, 1, 0);
    g.a_ = glm::normalize(glm::cross(helper, g.d_));
    g.b_ = glm::cross(g.d_, g.a_);
    g.query_limit_ = origin_limit(points, 0.0);
    const dvec3 centre = points.centre();
    g.ru_ = glm::dot(centre, g.a_);
    g.rv_ = glm::dot(centre, g.b_);

    // A primitive's widening and a corner's (u, v) on the face, for the footprints and the
    // hulls alike (a hull must lie where its footprint does).
    auto widening = [&](const dvec3(&c)[Points::kCorners]) {
        return kWiden<T> * (magnitude(c) + g.query_limit_);
    };
    auto on_face = [&](const dvec3& v, double& u, double& w) {
        u = glm::dot(v, g.a_) - g.ru_;
        w = glm::dot(v, g.b_) - g.rv_;
    };
    std::vector<Footprint> footprints;
    footprints.reserve(points.size());
    dvec3 p[Points::kCorners];
    for (uint32_t i = 0; i < points.size(); ++i) {
        points.get(i, p);
        const double widen = widening(p);
        double u_lo = std::numeric_limits<double>::max(), u_hi = -u_lo, v_lo = u_lo, v_hi = -u_lo;
        double far = std::numeric_limits<double>::lowest();
        dvec3 c;
        double r;
        if (points.ball(i, c, r)) {  // within r of its centre's projection and depth
            double uc, wc;
            on_face(c, uc, wc);
            u_lo = uc - r, u_hi = uc + r, v_lo = wc - r, v_hi = wc + r;
            far = glm::dot(c, g.d_) + r;
        } else {
            for (const dvec3& v : p) {
                double u, w;
                on_face(v, u, w);
                u_lo = std::min(u_lo, u), u_hi = std::max(u_hi, u);
                v_lo = std::min(v_lo, w), v_hi = std::max(v_hi, w);
                far = std::max(far, glm::dot(v, g.d_));
            }
        }
        // The ray runs from P toward +d: the primitive must reach beyond P's depth.
        footprints.emplace_back(u_lo - widen, u_hi + widen, v_lo - widen, v_hi + widen,
                                Entry{float_below(-(far + widen)), i});
    }
    std::vector<Face> faces;
    if constexpr (Points::kCorners == 3) {
        if (footprints.size() >= hull_from) {
            auto hull = [&](uint32_t i, Hull& h) {
                points.get(i, p);
                h.m = widening(p);
                for (int c = 0; c < 3; ++c) on_face(p[c], h.u[c], h.v[c]);
                return true;
            };
            faces.push_back(make_face(std::move(footprints), {}, points.cost(), hull));
        }
    }
    if (faces.empty())
        faces.push_back(make_face(std::move(footprints), {}, points.cost(), NoHull{}));
    if (!g.keep_faces(std::move(faces), max_references)) return {};
    return g;
}

template <typename T>
TriangleGrid<T> TriangleGrid<T>::point(const Bvh<T>& bvh, const vec3t<T>& position,
                                       size_t max_references, size_t hull_from) {
    return point_of(TrianglePoints<T>{bvh}, position, max_references, hull_from);
}

template <typename T>
TriangleGrid<T> TriangleGrid<T>::point_boxes(const std::vector<GridBox>& boxes,
                                             const vec3t<T>& position, size_t max_references) {
    return point_of(BoxPoints{boxes}, position, max_references, SIZE_MAX);
}

template <typename T>
template <typename Points>
TriangleGrid<T> TriangleGrid<T>::point_of(const Points& points, const vec3t<T>& position,
                                          size_t max_references, size_t hull_from) {
    if (points.size() == 0) return {};
    TriangleGrid g;
    g.directional_ = false;
    g.light_ = dvec3(position);
    const double light = l1(g.light_);
    g.query_limit_ = origin_limit(points, light);
    // The six faces are independent: built side by side (face 2 * axis + (sign < 0)).
    std::vector<Face> faces(6);
    detail::parallel_for_each_index(0, 6, [&](int f) {
        faces[size_t(f)] = g.point_face(points, f / 2, f % 2 ? -1.0 : 1.0, light, hull_from);
    });
    if (!g.keep_faces(std::move(faces), max_references)) return {};
    return g;
}

namespace {

// The corners q (relative to a point light, all at depths sign * q[axis] >= z_lo > 2 widen)
// projected on the face of `axis`, `sign`: u and v, and how far the primitive widened by
// `widen` reaches beyond them in u and v. Both the footprint's rectangle and its hull.
template <int N>
double project(const dvec3 (&q)[N], int axis, double sign, double widen, double z_lo, double* u,
               double* v) {
    const int ia = (axis + 1) % 3, ib = (axis + 2) % 3;
    double extent = 0.0;
    for (int c = 0; c < N; ++c) {
        const double z = sign * q[c][axis];
        u[c] = q[c][ia] / z, v[c] = q[c][ib] / z;
        extent = std::max({extent, std::abs(u[c]), std::abs(v[c])});
    }
    // A point at depth z >= z_lo moved by up to `widen` in each coordinate moves by at
    // most widen (1 + |u|) / (z - widen) in u (and likewise in v); the projection is
    // convex, so |u| <= extent over the primitive's hull. The last term covers this
    // computation's own rounding.
    return widen * (1.0 + extent) / (z_lo - widen) * (1.0 + 1e-6) + 1e-12 * (1.0 + extent);
}

// A ball's projection from the light on the face of `axis`, `sign` (centre q relative to the
// light, in front of the face's plane): the planes through the light tangent to it
// (tangent_slopes, at depth z = sign q[axis]), in u and in v. It narrows
// [u_lo, u_hi] x [v_lo, v_hi] (its bounds' corners' projection, which holds it) where the
// ball subtends well under a right angle (z^2 - r^2 > z^2 / 4, so that no cancellation
// amplifies the roundings), each side moved out by 1e-12 (1 + |t|), far above them; the
// widening (project()'s m) is added after, as for the corners.
void ball_rect(const dvec3& q, double r, int axis, double sign, double& u_lo, double& u_hi,
               double& v_lo, double& v_hi) {
    const double z = sign * q[axis], denom = z * z - r * r;
    if (!(z > 0.0) || !(denom > 0.25 * z * z)) return;
    auto span = [&](double a, double& lo, double& hi) {
        double t0, t1;
        tangent_slopes(a, z, r, t0, t1);
        lo = std::max(lo, t0 - 1e-12 * (1.0 + std::abs(t0)));
        hi = std::min(hi, t1 + 1e-12 * (1.0 + std::abs(t1)));
    };
    span(q[(axis + 1) % 3], u_lo, u_hi);
    span(q[(axis + 2) % 3], v_lo, v_hi);
}

}  // namespace

template <typename T>
template <typename Points>
typename TriangleGrid<T>::Face TriangleGrid<T>::point_face(const Points& points, int axis,
                                                           double sign, double light,
                                                           size_t hull_from) const {
    const int ia = (axis + 1) % 3, ib = (axis + 2) % 3;
    // Room for every primitive at once: a vector grown by doubling would hold the old and
    // the new array together at each step (the peak memory of a big mesh's set-up); the
    // pages a face does not fill are never touched, so they cost no memory.
    std::vector<Footprint> footprints;
    footprints.reserve(points.size());
    std::vector<Entry> everywhere;
    // Primitive i's corners relative to the light, its widening and its depths along the
    // face's axis, for the footprints and the hulls alike.
    dvec3 q[Points::kCorners];
    struct Depths {
        double widen, z_lo, z_hi;
    };
    auto corners = [&](uint32_t i) {
        points.get(i, q);
        Depths d{kWiden<T> * (magnitude(q) + query_limit_ + light),
                 std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest()};
        for (dvec3& v : q) v -= light_;
        for (const dvec3& v : q) {
            d.z_lo = std::min(d.z_lo, sign * v[axis]);
            d.z_hi = std::max(d.z_hi, sign * v[axis]);
        }
        return d;
    };
    for (uint32_t i = 0; i < points.size(); ++i) {
        const auto [widen, z_lo, z_hi] = corners(i);
        if (z_hi <= -widen) continue;  // wholly behind the face's plane
        // Wholly outside the face's pyramid (the directions with |u|, |v| <= 1, where z >=
        // |q[ia]| and z >= |q[ib]|) by more than the widening, beyond one of its four sides:
        // no ray through this face meets it, however near the face's plane it comes (else a
        // row of objects across a light's side planes would be tested by every ray there).
        bool outside = false;
        for (const double s : {1.0, -1.0}) {
            bool beyond_a = true, beyond_b = true;
            for (const dvec3& v : q) {
                const double z = sign * v[axis];
                beyond_a = beyond_a && z - s * v[ia] < -4.0 * widen;
                beyond_b = beyond_b && z - s * v[ib] < -4.0 * widen;
            }
            outside = outside || beyond_a || beyond_b;
        }
        if (outside) continue;
        // The ray runs from P toward the light: the primitive must come nearer to the light
        // than P does.
        const Entry entry{float_below(z_lo - widen), i};
        if (z_lo <= 2.0 * widen) {  // reaches the plane: its projection is unbounded
            everywhere.push_back(entry);
            continue;
        }
        double u[Points::kCorners], w[Points::kCorners];
        const double m = project(q, axis, sign, widen, z_lo, u, w);
        double u_lo = std::numeric_limits<double>::max(), u_hi = -u_lo, v_lo = u_lo, v_hi = -u_lo;
        for (int c = 0; c < Points::kCorners; ++c) {
            u_lo = std::min(u_lo, u[c]), u_hi = std::max(u_hi, u[c]);
            v_lo = std::min(v_lo, w[c]), v_hi = std::max(v_hi, w[c]);
        }
        dvec3 c;
        double r;
        if (points.ball(i, c, r)) ball_rect(c - light_, r, axis, sign, u_lo, u_hi, v_lo, v_hi);
        u_lo -= m, u_hi += m, v_lo -= m, v_hi += m;
        // The face sees only directions with |u|, |v| <= 1 (a query's u, v are the ratio of
        // smaller to larger components, so within [-1, 1] exactly).
        if (u_hi < -1.0 || u_lo > 1.0 || v_hi < -1.0 || v_lo > 1.0) continue;
        footprints.emplace_back(std::max(u_lo, -1.0), std::min(u_hi, 1.0), std::max(v_lo, -1.0),
                                std::min(v_hi, 1.0), entry);
    }
    if constexpr (Points::kCorners == 3) {
        if (footprints.size() >= hull_from) {
            auto hull = [&](uint32_t i, Hull& h) {
                const Depths d = corners(i);
                h.m = project(q, axis, sign, d.widen, d.z_lo, h.u, h.v);
                return true;
            };
            return make_face(std::move(footprints), std::move(everywhere), points.cost(), hull);
        }
    }
    return make_face(std::move(footprints), std::move(everywhere), points.cost(), NoHull{});
}

template <typename T>
template <typename HullOf>
typename TriangleGrid<T>::Face TriangleGrid<T>::make_face(std::vector<Footprint> footprints,
                                                          std::vector<Entry> everywhere,
                                                          const GridCost& cost,
                                                          const HullOf& hull) {
    auto by_key = [](const Entry& x, const Entry& y) {
        return x.key < y.key || (x.key == y.key && x.triangle < y.triangle);
    };
    Face f;
    std::sort(everywhere.begin(), everywhere.end(), by_key);
    f.everywhere = std::move(everywhere);
    if (footprints.empty()) return f;
    f.u0 = f.v0 = std::numeric_limits<double>::max();
    f.u1 = f.v1 = std::numeric_limits<double>::lowest();
    for (const auto& p : footprints) {
        f.u0 = std::min(f.u0, double(p.u_lo));
        f.u1 = std::max(f.u1, double(p.u_hi));
        f.v0 = std::min(f.v0, double(p.v_lo));
        f.v1 = std::max(f.v1, double(p.v_hi));
    }
    // The finest cells (cost.cells per primitive, the face's aspect) whose references keep
    // to cost.references per primitive (the cost model, in the header), or one cell.
    const double wu = f.u1 - f.u0, wv = f.v1 - f.v0, n = double(footprints.size());
    const double aspect = wu > 0.0 && wv > 0.0 ? wu / wv : 1.0;
    auto axis_cells = [](double c) {
        return int(std::clamp(std::ceil(c), 1.0, double(kMaxCellsPerAxis)));
    };
    const double scale = std::max({std::abs(f.u0), std::abs(f.u1), std::abs(f.v0), std::abs(f.v1)});
    f.nu = axis_cells(std::sqrt(cost.cells * n * aspect));
    f.nv = axis_cells(std::sqrt(cost.cells * n / aspect));
    // With hulls (faces of kHullGridTriangles triangles or more), a resolution whose rectangles
    // exceed the budget may fit. Counting with hulls costs a hull per footprint, so it is done
    // only when an estimate from every 16th footprint says that it may fit; a count that fits
    // is kept (f.start).
    constexpr bool hulls = !std::is_same_v<HullOf, NoHull>;
    const double budget = cost.references * n * (hulls ? kHullBudget : 1.0) + 4096.0;
    auto runs = [&](size_t stride, auto&& visit) {
        for_each_run(footprints, stride, hull, f.u0, f.su, f.nu, f.v0, f.sv, f.nv, scale, visit);
    };
    auto rectangles = [&](size_t stride) {
        size_t total = 0;
        for (size_t k = 0; k < footprints.size(); k += stride) {
            const Footprint& p = footprints[k];
            total += size_t(cell(p.u_hi, f.u0, f.su, f.nu) - cell(p.u_lo, f.u0, f.su, f.nu) + 1) *
                     size_t(cell(p.v_hi, f.v0, f.sv, f.nv) - cell(p.v_lo, f.v0, f.sv, f.nv) + 1);
        }
        return total;
    };
    // start[c + 1] = how many entries cell c holds; the total.
    auto count = [&] {
        f.start.assign(size_t(f.nu) * size_t(f.nv) + 1, 0u);
        size_t total = 0;
        runs(1, [&](size_t c, int k, const Entry&) {
            for (uint32_t* s = f.start.data() + c + 1; s < f.start.data() + c + 1 + k; ++s) ++*s;
            total += size_t(k);
        });
        return total;
    };
    bool counted = false;
    for (;;) {
        f.su = wu > 0.0 ? double(f.nu) / wu : 0.0;
        f.sv = wv > 0.0 ? double(f.nv) / wv : 0.0;
        const size_t total = rectangles(1);
        if (double(total) <= budget || (f.nu == 1 && f.nv == 1)) break;
        if constexpr (hulls) {
            size_t sampled = 0;
            runs(16, [&](size_t, int k, const Entry&) { sampled += size_t(k); });
            const double estimate = double(total) * double(sampled) / double(rectangles(16));
            if (estimate <= 1.05 * budget && double(count()) <= budget) {
                counted = true;
                break;
            }
        }
        f.nu = std::max(1, f.nu * 3 / 4);
        f.nv = std::max(1, f.nv * 3 / 4);
    }
    // Count, then fill cell by cell (start[c] is where cell c's entries begin), in key order.
    // Without hulls the footprints are sorted once, so that every cell's entries come out
    // sorted; with them each cell is sorted after, so that the hulls are read in the order
    // of their primitives, not in random order (mesh-10^6's set-up 1.96 -> 1.82 s; for the
    // small grids of 10^3 triangles, sorting each cell cost 25 % more).
    if (!counted) count();
    for (size_t c = 1; c < f.start.size(); ++c) f.start[c] += f.start[c - 1];
    if constexpr (!hulls)
        std::sort(footprints.begin(), footprints.end(),
                  [&](const Footprint& x, const Footprint& y) { return by_key(x.entry, y.entry); });
    f.entries.resize(f.start.back());
    std::vector<uint32_t> fill(f.start.begin(), f.start.end() - 1);
    runs(1, [&](size_t c, int k, const Entry& e) {
        for (size_t i = c; i < c + size_t(k); ++i) f.entries[fill[i]++] = e;
    });
    if constexpr (hulls)
        for (size_t c = 0; c + 1 < f.start.size(); ++c)
            std::sort(f.entries.begin() + f.start[c], f.entries.begin() + f.start[c + 1], by_key);
    return f;
}

template <typename T>
bool TriangleGrid<T>::keep_faces(std::vector<Face> faces, size_t budget) {
    size_t total = 0;
    for (const Face& f : faces) total += f.references();
    if (total > budget) return false;
    faces_ = std::move(faces);
    prefetch_ = total >= kPrefetchReferences;
    return true;
}

template <typename T>
bool TriangleGrid<T>::test(const Bvh<T>& bvh, const Entry* begin, const Entry* end, double key,
                           const TriangleRay<T>& tri_ray, T t_max, uint32_t skip) const {
    const auto& triangles = bvh.triangles();
    for (const Entry* e = begin; e < end; ++e) {
        if (e->key > key) break;  // this triangle and the rest lie wholly behind P
        if (e->triangle == skip) continue;
        if (meets_triangle(tri_ray, triangles, e->triangle, t_max)) return true;
    }
    return false;
}

template <typename T>
SHADEVAL_INLINE const uint32_t* TriangleGrid<T>::cell_start(const Face& f, double u,
                                                            double v) const {
    static constexpr uint32_t kNone[2] = {0u, 0u};
    if (!(f.nu > 0 && u >= f.u0 && u <= f.u1 && v >= f.v0 && v <= f.v1)) return kNone;
    const size_t c =
        size_t(cell(v, f.v0, f.sv, f.nv)) * size_t(f.nu) + size_t(cell(u, f.u0, f.su, f.nu));
    return f.start.data() + c;
}

template <typename T>
SHADEVAL_INLINE bool TriangleGrid<T>::cell_of(const Ray<T>& ray, Cell& out) const {
    const dvec3 p(ray.origin);
    if (faces_.empty() || !(l1(p) <= query_limit_) || (directional_ && ray.dir != to_light_))
        return false;
    const Face* f;
    double u, v;
    if (directional_) {
        f = &faces_[0];
        u = glm::dot(p, a_) - ru_;
        v = glm::dot(p, b_) - rv_;
        out.key = -glm::dot(p, d_);
    } else {
        f = cube_face(p - light_, u, v, out.key);  // key: P's depth toward the light
        if (f == nullptr) return false;            // P at the light
    }
    out.start = cell_start(*f, u, v);
    out.entries = f->entries.data();
    out.all = f->everywhere.data();
    out.all_end = out.all + f->everywhere.size();
    return true;
}

template <typename T>
SHADEVAL_INLINE bool TriangleGrid<T>::span_of(const Ray<T>& ray, Span& out) const {
    Cell c;
    if (!cell_of(ray, c)) return false;
    out = span_at(c);
    return true;
}

template <typename T>
bool TriangleGrid<T>::shadow_cells(const RayLanes<T>& rays, const LaneInt<T>* left,
                                   Cell* out) const {
    for (int l = 0; l < kRayLanes; ++l) {
        if (!left[l]) continue;
        if (!cell_of(rays.ray(l), out[l])) return false;
        if (prefetch_) __builtin_prefetch(out[l].start);
    }
    return true;
}

template <typename T>
SHADEVAL_INLINE bool TriangleGrid<T>::any_in(const Bvh<T>& bvh, const Span& span, const Ray<T>& ray,
                                             T t_max, uint32_t skip) const {
    const bool in_cell = span.cell != span.cell_end && span.cell->key <= span.key;
    const bool in_everywhere = span.all != span.all_end && span.all->key <= span.key;
    if (!in_cell && !in_everywhere) return false;  // most lit origins: no triangle to test
    const TriangleRay<T> tri_ray(ray);
    return (in_cell && test(bvh, span.cell, span.cell_end, span.key, tri_ray, t_max, skip)) ||
           (in_everywhere && test(bvh, span.all, span.all_end, span.key, tri_ray, t_max, skip));
}

template <typename T>
bool TriangleGrid<T>::any(const Bvh<T>& bvh, const Ray<T>& ray, T t_max, uint32_t skip) const {
    Span span;
    if (!span_of(ray, span)) return bvh.any(ray, t_max, skip);
    return any_in(bvh, span, ray, t_max, skip);
}

template <typename T>
void TriangleGrid<T>::any_lanes(const Bvh<T>& bvh, const RayLanes<T>& rays, const bool* pending,
                                const T* t_max, const uint32_t* skip, bool* occluded) const {
    // In stages over the lanes, each prefetching what the next reads (prefetches(); as the
    // object grids' lanes do, detail/lanes.h): the cells' offsets, their first entries,
    // those triangles' corners and vertices; then each lane's test.
    Cell cells[kRayLanes];
    bool gridded[kRayLanes];
    for (int l = 0; l < kRayLanes; ++l) {
        gridded[l] = pending[l] && cell_of(rays.ray(l), cells[l]);
        if (gridded[l] && prefetch_) __builtin_prefetch(cells[l].start);
    }
    Span spans[kRayLanes];
    for (int l = 0; l < kRayLanes; ++l)
        if (gridded[l]) {
            spans[l] = span_at(cells[l]);
            if (prefetch_) __builtin_prefetch(spans[l].cell);
        }
    const BvhTriangles<T>& triangles = bvh.triangles();
    uint32_t first[kRayLanes];
    for (int l = 0; l < kRayLanes; ++l) {
        first[l] = UINT32_MAX;
        const Span& sp = spans[l];
        if (prefetch_ && gridded[l] && sp.cell != sp.cell_end && sp.cell->key <= sp.key) {
            first[l] = sp.cell->triangle;
            triangles.prefetch_corners(first[l]);
        }
    }
    for (int l = 0; l < kRayLanes; ++l)
        if (first[l] != UINT32_MAX) triangles.prefetch_vertices(first[l]);
    for (int l = 0; l < kRayLanes; ++l)
        if (pending[l])
            occluded[l] = gridded[l] ? any_in(bvh, spans[l], rays.ray(l), t_max[l], skip[l])
                                     : bvh.any(rays.ray(l), t_max[l], skip[l]);
}

template <typename T>
SHADEVAL_INLINE bool TriangleGrid<T>::aim(const Ray<T>& ray, Aim& out) const {
    const dvec3 o(ray.origin);
    if (faces_.empty() || !(l1(o) <= query_limit_) ||
        (directional_ ? ray.dir != -to_light_ : o != light_))
        return false;
    // The ray's point o + t dir lies at depth base + t scale along the face's axis (a
    // triangle's key is its least depth there, less its widening).
    double u, v;
    if (directional_) {
        out.face = &faces_[0];
        u = glm::dot(o, a_) - ru_;
        v = glm::dot(o, b_) - rv_;
        out.base = -glm::dot(o, d_);
        out.scale = 1.0;
    } else {
        out.face = cube_face(dvec3(ray.dir), u, v, out.scale);
        if (out.face == nullptr) return false;
        out.base = 0.0;
    }
    out.start = cell_start(*out.face, u, v);
    return true;
}

template <typename T>
SHADEVAL_INLINE bool TriangleGrid<T>::closest_from(const Aim& aim, const Bvh<T>& bvh,
                                                   const Ray<T>& ray, T& t_max, uint32_t& index,
                                                   T& b1, T& b2) const {
    // Keys above this cannot give a hit at t <= t_max: their triangles (widened) lie wholly
    // deeper, by more than the rounding of the test's t.
    auto limit_for = [&](T t) {
        const double z = aim.base + double(t * kBoxSlack<T>) * aim.scale;
        return z + kWiden<T> * (std::abs(z) + query_limit_);
    };
    double limit = limit_for(t_max);
    bool found = false;
    const TriangleRay<T> tri_ray(ray);
    const auto& triangles = bvh.triangles();
    auto scan = [&](const std::vector<Entry>& list, uint32_t begin, uint32_t end) {
        for (uint32_t k = begin; k < end; ++k) {
            const Entry& e = list[k];
            if (e.key > limit) break;
            if (closer_triangle(tri_ray, triangles, e.triangle, t_max * kBoxSlack<T>, found, t_max,
                                index, b1, b2))
                limit = limit_for(t_max);
        }
    };
    const Face& f = *aim.face;
    scan(f.entries, aim.start[0], aim.start[1]);
    scan(f.everywhere, 0, uint32_t(f.everywhere.size()));
    return found;
}

template <typename T>
bool TriangleGrid<T>::closest(const Bvh<T>& bvh, const Ray<T>& ray, T& t_max, uint32_t& index,
                              T& b1, T& b2) const {
    Aim a;
    if (!aim(ray, a)) return bvh.closest(ray, t_max, index, b1, b2);
    return closest_from(a, bvh, ray, t_max, index, b1, b2);
}

template <typename T>
void TriangleGrid<T>::closest_lanes(const Bvh<T>& bvh, const RayLanes<T>& rays, const bool* active,
                                    T* t_max, uint32_t* index, T* b1, T* b2, bool* found) const {
    // In stages over the lanes for a large grid, as any_lanes: each lane's cell offsets,
    // then its first entry, that triangle's corners and vertices; then the scans.
    Aim aims[kRayLanes];
    bool gridded[kRayLanes];
    for (int l = 0; l < kRayLanes; ++l) {
        gridded[l] = active[l] && aim(rays.ray(l), aims[l]);
        if (gridded[l] && prefetch_) __builtin_prefetch(aims[l].start);
    }
    if (prefetch_) {
        const Entry* first[kRayLanes];
        for (int l = 0; l < kRayLanes; ++l) {
            first[l] = nullptr;
            if (gridded[l] && aims[l].start[0] != aims[l].start[1]) {
                first[l] = aims[l].face->entries.data() + aims[l].start[0];
                __builtin_prefetch(first[l]);
            }
        }
        const BvhTriangles<T>& triangles = bvh.triangles();
        for (int l = 0; l < kRayLanes; ++l)
            if (first[l] != nullptr) triangles.prefetch_corners(first[l]->triangle);
        for (int l = 0; l < kRayLanes; ++l)
            if (first[l] != nullptr) triangles.prefetch_vertices(first[l]->triangle);
    }
    for (int l = 0; l < kRayLanes; ++l)
        found[l] =
            active[l] &&
            (gridded[l] ? closest_from(aims[l], bvh, rays.ray(l), t_max[l], index[l], b1[l], b2[l])
                        : bvh.closest(rays.ray(l), t_max[l], index[l], b1[l], b2[l]));
}

template <typename T>
size_t TriangleGrid<T>::entries() const {
    size_t n = 0;
    for (const auto& f : faces_) n += f.references();
    return n;
}

template <typename T>
size_t TriangleGrid<T>::cells() const {
    size_t n = 0;
    for (const auto& f : faces_) n += size_t(f.nu) * size_t(f.nv);
    return n;
}

template <typename T>
size_t TriangleGrid<T>::bytes() const {
    size_t n = faces_.capacity() * sizeof(Face);
    for (const auto& f : faces_)
        n += f.start.capacity() * sizeof(uint32_t) +
             (f.entries.capacity() + f.everywhere.capacity()) * sizeof(Entry);
    return n;
}

template class TriangleGrid<float>;
template class TriangleGrid<double>;

}  // namespace shadeval
