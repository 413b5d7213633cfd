// The BVH's triangles sorted into a grid of the directions rays travel in from one point or
// along one direction, so that a ray tests the few triangles of its cell instead of walking
// the BVH: a light buffer for shadow rays (Haines and Greenberg, "The Light Buffer", 1986),
// and the same grid seen from the eye for primary rays (POV-Ray 3.6's vista buffer).
//
// A directional light (or an orthographic camera) gets one grid across its direction d, the
// scene seen orthographically; a point light (or a perspective eye) six, one per face of a
// cube around it, seen in perspective. Every point of such a ray projects where its origin
// does, so a triangle can meet the ray only if its projection covers that point. Each cell
// keeps its triangles in order of depth: a shadow query stops at the first one that lies
// wholly behind its origin P (farther from the light than P), a closest-hit query at the
// first one that lies wholly beyond its best hit.
//
// Exactness: any() and closest() return Bvh::any's and Bvh::closest's answers, because they
// run the same triangle test (and tie rule) on a superset of the triangles that test can
// accept. Each triangle is widened, before it is sorted into cells, by far more than the
// rounding of the test: 256 units in the last place of T relative to the magnitudes involved
// (the triangle's, the light's, and those of origins up to query_limit(); beyond it, and for
// rays that do not start at the grid's point or run along its direction, the BVH answers).
// Rounding can therefore move a hit across a cell boundary or past the depth at which a
// query stops, but never out of the triangle's cells.
//
// The same grid is built over boxes for a light's spheres and boxes (directional_boxes,
// point_boxes: each primitive's hull is its bounds' 8 corners instead of 3 vertices), and
// shadow_cells (a batch's) and span_at hand a shadow ray's cell to the caller, which tests
// those objects itself (detail/lanes.h). A point grid's face keeps only what can
// meet its pyramid of directions, so that a row of objects across one of the light's axis
// planes is not tested by every ray through the faces beside it.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "reference/detail/bvh.h"
#include "reference/detail/geometry.h"
#include "reference/plan.h"

namespace shadeval {

// Memory (the cost model). A grid costs 8 bytes per reference (a cell's entry: a triangle and
// its depth key) and 4 bytes per cell; a triangle is referenced by every cell that its widened
// projection's bounding rectangle overlaps, about (1 + w)(1 + h) cells for a footprint w x h
// cells wide (in large grids only those its projection can meet: kHullGridTriangles). Larger cells
// mean fewer references per triangle but more triangles per cell for a ray to test. A face starts
// at kGridCellsPerTriangle cells per triangle it holds and is made coarser (3/4 per axis at a time)
// until it holds at most kGridReferencesPerTriangle references per triangle (+ 4096; both doubled
// below kFineGridTriangles, triangle_grid_cost): a grid costs at most about 8 * 4 + 4 * 2 = 40
// bytes per triangle per face that sees it (a point grid's six faces share the triangles out; one
// across faces counts in each). Measured (1 thread, loop CPU time, min of 7, against the earlier
// 16-byte entries at up to 32 references per triangle): 1e5- and 1e6-triangle smooth spheres x1.16
// and x1.32 faster, smooth-mesh-obj x1.05 (fewer bytes per ray); at 2 references and 1 cell per
// triangle the 1e5 sphere is x0.69 (slower).
inline constexpr double kGridCellsPerTriangle = 2.0;
inline constexpr double kGridReferencesPerTriangle = 4.0;
// Below this many triangles a grid takes twice the cells and references per triangle: it is
// a few MB at most, far under the process's own floor, and the rays test fewer triangles.
// Measured (the scale sweep's meshes, render loop min of 6, one pinned CPU; 2/4 -> 4/8):
// 10^3 triangles 0.0320 -> 0.0296 s, 10^4 0.0447 -> 0.0363 s, set-up unchanged within
// noise; at 10^5 0.0521 -> 0.0433 s but +8 MB and +9 % set-up, at 10^6 -11 % but +77 MB,
// so large meshes keep 2/4. 8/16 gained 5-8 % more at 10^3-10^4 for 40 % more set-up.
inline constexpr size_t kFineGridTriangles = size_t(1) << 16;
// The same for the object grids' boxes (a light's spheres and boxes; reference/plan.h says
// when they are built). Measured on the scale sweep's crowds against 2 and 4 (render loop,
// min of 5): 10^4 objects 0.0134 s against 0.0147, 10^5 0.0245 against 0.0226. These grids
// are not counted in kTriangleGridMaxReferences: at most 8 references (64 bytes) per object
// and light, twice that below kFineGridBoxes objects (box_grid_cost).
inline constexpr double kGridCellsPerBox = 4.0;
inline constexpr double kGridReferencesPerBox = 8.0;
// Below this many objects a light's object grid takes twice the cells and references per
// object. A dense crowd (objects close beside each other, tall boxes) filled each cell with
// about 11 objects, nearly all tested by every shadow ray from the ground and none of them
// blocking it. Measured (render loop, min of 5, one pinned CPU): random crowds of 12 000
// and 36 000 spheres and boxes 0.0245 -> 0.0235 s and 0.0352 -> 0.0335 s, the sweep's
// crowd-10^4 0.0117 -> 0.0114 s, set-up and peak memory unchanged within 1 %; 16 and 32
// gained 1 % more; at 10^5 objects 8 and 16 were 2 % slower (crowd-10^5 0.0168 -> 0.0172 s).
inline constexpr size_t kFineGridBoxes = size_t(1) << 16;
// From this many triangles a face sorts each triangle into the cells its projection can meet,
// not every cell of its bounding rectangle (the separating axis test on its edges): fewer
// references, so finer cells within the budget. Measured at the whole budget (render loop, min
// of 5, one pinned CPU; a terrain of 10^5 triangles at a low angle, the scale sweep's meshes,
// 10^5 random flat triangles): terrain 0.0776 -> 0.0638 s, mesh-10^5 0.0541 -> 0.0462 s, mesh-10^6
// 0.0758 -> 0.0670 s, random 0.123 -> 0.097 s; the images bit-identical; set-up +10-40 %.
// Below it the set-up costs more than the loop gains: with hulls everywhere, mesh-10^3's loop
// went 0.0304 -> 0.0266 s but its grids' set-up 1.3 -> 2.4 ms (its whole set-up is 3.3 ms,
// POV-Ray's parse 4 ms), mesh-10^4's 0.0378 -> 0.0325 s and 12 -> 20 ms.
inline constexpr size_t kHullGridTriangles = size_t(1) << 16;
// Such a face keeps to this share of its references budget. Its count lands nearer the
// budget than the rectangles' (which coarsen by 3/4 per axis at a time), and at the whole
// budget mesh-10^5's peak memory rose 2 MB (one huge page) over the rectangles' grids; at
// 95 % it did not (40.0 MB both), for most of the gain (mesh-10^5 0.0583 -> 0.0516 s, the
// terrain 0.0805 -> 0.0688 s, mesh-10^6 0.0783 -> 0.0701 s).
inline constexpr double kHullBudget = 0.95;
struct GridCost {
    double cells, references;  // per primitive
};
// The cost model of a grid over `triangles` triangles, or over `boxes` objects' bounds.
inline GridCost triangle_grid_cost(size_t triangles) {
    const double f = triangles < kFineGridTriangles ? 2.0 : 1.0;
    return {f * kGridCellsPerTriangle, f * kGridReferencesPerTriangle};
}
inline GridCost box_grid_cost(size_t boxes) {
    const double f = boxes < kFineGridBoxes ? 2.0 : 1.0;
    return {f * kGridCellsPerBox, f * kGridReferencesPerBox};
}

// kTriangleGridMinTriangles: reference/plan.h (which meshes get grids is part of the plan).
// All the grids of one render together hold at most this many triangle references (8 bytes
// each: 512 MiB); a grid that would not fit is not built, and its rays walk the BVH.
inline constexpr size_t kTriangleGridMaxReferences = size_t(1) << 26;
// From this many references (4 MB of entries) a grid's batches prefetch (prefetches()).
inline constexpr size_t kPrefetchReferences = size_t(1) << 19;

// A sphere's or a box's bounds (eye-relative, in double), for the object grids. A sphere
// also gives its centre and radius (radius >= 0), from which its footprint on a face is the
// projection of the ball, not of its bounds' 8 corners: up to sqrt(3) times narrower along
// each of a directional light's axes.
struct GridBox {
    dvec3 lo, hi;
    dvec3 centre{0.0};
    double radius = -1.0;  // < 0: a box
};

template <typename T>
class TriangleGrid {
  public:
    // `key` orders a cell's triangles: a query stops at the first key above its own. It is a
    // lower bound of the triangle's depth (below), rounded down to float, which only makes a
    // query stop later: 8 bytes an entry.
    struct Entry {
        float key;
        uint32_t triangle;  // or, in a grid over boxes, the box
    };

    TriangleGrid() = default;
    // `to_light` is the shadow rays' direction, exactly as they carry it (unit, in T).
    // Empty (not built) when it would hold more than max_references triangle references.
    // A face of `hull_from` triangles or more sorts them by their hulls (kHullGridTriangles;
    // tests lower it, to check that path on small meshes).
    static TriangleGrid directional(const Bvh<T>& bvh, const vec3t<T>& to_light,
                                    size_t max_references = kTriangleGridMaxReferences,
                                    size_t hull_from = kHullGridTriangles);
    // `position` as the renderer holds it (eye-relative, in T).
    static TriangleGrid point(const Bvh<T>& bvh, const vec3t<T>& position,
                              size_t max_references = kTriangleGridMaxReferences,
                              size_t hull_from = kHullGridTriangles);

    // The same grids over boxes instead of triangles (the spheres' and boxes' bounds, POV-Ray's
    // light buffers), for the shadow rays toward spheres and boxes: entry k is boxes[k].
    static TriangleGrid directional_boxes(const std::vector<GridBox>& boxes,
                                          const vec3t<T>& to_light,
                                          size_t max_references = kTriangleGridMaxReferences);
    static TriangleGrid point_boxes(const std::vector<GridBox>& boxes, const vec3t<T>& position,
                                    size_t max_references = kTriangleGridMaxReferences);

    // What a shadow ray toward this grid's light can meet (ray as any() takes it): the cell
    // of its origin and the face's entries everywhere, each in order of `key`; an entry whose
    // key is above `key` lies wholly behind the origin, as do all after it.
    // (Span and Cell have no initializers: a batch's arrays of them are filled only for its
    // lanes left, and zeroing them cost 4 % of the object grids' lanes.)
    struct Span {
        const Entry *cell, *cell_end, *all, *all_end;
        double key;
    };
    // The span in two steps, so that a batch of rays can prefetch between them: where the
    // ray's cell keeps its offsets (shadow_cells, which reads nothing of the cell; false when
    // the grid cannot answer this ray, and then the BVH must), then the span (span_at). At
    // 10^5 objects a cell is finer than a pixel, and each lane's cell, its entries and its
    // objects are cache misses: one lane at a time, a lane there cost 240 cycles against 100
    // at 10^4 objects, for the same 1.6 objects tested.
    struct Cell {
        const uint32_t* start;  // the cell's [begin, end) in entries
        const Entry *entries, *all, *all_end;
        double key;
    };
    // For the lanes with left[l] != 0, each cell's offsets prefetched when prefetches(); false
    // as soon as one lane's is.
    bool shadow_cells(const RayLanes<T>& rays, const LaneInt<T>* left, Cell* out) const;
    // Whether batches should prefetch between those steps: for grids of kPrefetchReferences
    // references or more, whose cells and primitives no longer stay in cache (measured, the
    // scale sweep's scenes on one pinned CPU: a crowd of 10^5 objects' render loop 0.0222 ->
    // 0.0177 s, a mesh of 10^6 triangles' 0.094 -> 0.082 s; at 10^3 and 10^4 triangles the
    // prefetches cost about 1 %, so smaller grids go without).
    bool prefetches() const { return prefetch_; }
    static Span span_at(const Cell& c) {
        return {c.entries + c.start[0], c.entries + c.start[1], c.all, c.all_end, c.key};
    }

    bool empty() const { return faces_.empty(); }
    // bvh.any(ray, t_max, skip) for a shadow ray toward this grid's light: ray.origin = P,
    // ray.dir the unit direction to the light (directional: to_light itself, else the BVH
    // answers), t_max its distance (infinity: directional).
    bool any(const Bvh<T>& bvh, const Ray<T>& ray, T t_max, uint32_t skip) const;
    // any() for the lanes with pending[l] (Bvh::any_lanes' contract): occluded[l] is set to
    // its result; other lanes are left alone.
    void any_lanes(const Bvh<T>& bvh, const RayLanes<T>& rays, const bool* pending, const T* t_max,
                   const uint32_t* skip, bool* occluded) const;

    // Bvh::closest(ray, t_max, index, b1, b2) for a ray that leaves a point grid's point or
    // runs against a directional grid's direction (ray.dir == -to_light): a camera's primary
    // rays, perspective and orthographic. Each cell's triangles are tried nearest first,
    // until the rest lie wholly beyond the best hit; other rays are answered by the BVH.
    bool closest(const Bvh<T>& bvh, const Ray<T>& ray, T& t_max, uint32_t& index, T& b1,
                 T& b2) const;
    // closest() for the lanes with active[l] (Bvh::closest_lanes' contract).
    void closest_lanes(const Bvh<T>& bvh, const RayLanes<T>& rays, const bool* active, T* t_max,
                       uint32_t* index, T* b1, T* b2, bool* found) const;

    // Origins with |x| + |y| + |z| above this are answered by the BVH.
    double query_limit() const { return query_limit_; }
    size_t entries() const;  // triangle references over all cells (for tests and tuning)
    size_t bytes() const;    // memory held (for measurements)
    size_t cells() const;    // cells over all faces (for tests and tuning)

  private:
    // (u, v) on a face are taken relative to the grid's reference point (ru_, rv_).
    struct Face {
        double u0 = 0, v0 = 0, su = 0, sv = 0;  // cell (floor((u - u0) su), floor((v - v0) sv))
        double u1 = 0, v1 = 0;                  // the stored triangles' extent
        int nu = 0, nv = 0;
        std::vector<uint32_t> start;  // nu * nv + 1 offsets into entries, cell by cell
        std::vector<Entry> entries;
        std::vector<Entry> everywhere;  // point lights: triangles reaching the face's plane
        size_t references() const { return entries.size() + everywhere.size(); }
    };
    struct Footprint;  // one triangle's widened projection, while building

    // The face of these footprints (the finest cells within the cost model) and triangles
    // reaching its plane everywhere.
    // `hull(i, h)` gives primitive i's projected corners (false: use its rectangle).
    template <typename HullOf>
    static Face make_face(std::vector<Footprint> footprints, std::vector<Entry> everywhere,
                          const GridCost& cost, const HullOf& hull);
    // The grids over triangles or boxes (Points: triangle_grid.cpp).
    template <typename Points>
    static TriangleGrid directional_of(const Points& points, const vec3t<T>& to_light,
                                       size_t max_references, size_t hull_from);
    template <typename Points>
    static TriangleGrid point_of(const Points& points, const vec3t<T>& position,
                                 size_t max_references, size_t hull_from);
    // The face for direction axis `axis`, sign `sign` (+1 or -1) of a point grid.
    template <typename Points>
    Face point_face(const Points& points, int axis, double sign, double light,
                    size_t hull_from) const;
    // False, with nothing kept, when the faces hold more than `budget` references.
    bool keep_faces(std::vector<Face> faces, size_t budget);
    bool test(const Bvh<T>& bvh, const Entry* begin, const Entry* end, double key,
              const TriangleRay<T>& tri_ray, T t_max, uint32_t skip) const;
    // Where closest() starts for a ray the grid answers (aim false: the BVH answers): the
    // face, the cell's offsets, and the depth of o + t dir along the face's axis, base + t
    // scale. closest_from is the rest of closest().
    struct Aim {
        const Face* face = nullptr;
        const uint32_t* start = nullptr;
        double base = 0.0, scale = 1.0;
    };
    SHADEVAL_INLINE bool aim(const Ray<T>& ray, Aim& out) const;
    SHADEVAL_INLINE bool closest_from(const Aim& aim, const Bvh<T>& bvh, const Ray<T>& ray,
                                      T& t_max, uint32_t& index, T& b1, T& b2) const;
    // any() for a ray the grid answers, from its span.
    SHADEVAL_INLINE bool any_in(const Bvh<T>& bvh, const Span& span, const Ray<T>& ray, T t_max,
                                uint32_t skip) const;

    // A point grid's face for the direction q from its point, with q's coordinates (u, v) on
    // it and its depth z along the face's axis; null for q = 0.
    SHADEVAL_INLINE const Face* cube_face(const dvec3& q, double& u, double& v, double& z) const;
    SHADEVAL_INLINE bool cell_of(const Ray<T>& ray, Cell& out) const;  // one lane of shadow_cells
    SHADEVAL_INLINE bool span_of(const Ray<T>& ray, Span& out) const;  // both steps
    // The offsets of the cell of (u, v) in face f: [begin, end) of f.entries at [0], [1]
    // (an empty range outside the grid).
    SHADEVAL_INLINE const uint32_t* cell_start(const Face& f, double u, double v) const;

    bool directional_ = true;
    dvec3 a_{}, b_{}, d_{};   // directional: the frame across d (the direction to the light)
    vec3t<T> to_light_{};     // directional: d as given
    double ru_ = 0, rv_ = 0;  // directional: the triangles' centre in (a, b), so that the
                              // footprints' floats keep their precision; point: 0
    dvec3 light_{};           // point: the position
    double query_limit_ = 0;
    bool prefetch_ = false;
    std::vector<Face> faces_;  // directional: 1; point: 6, indexed 2 * axis + (q[axis] < 0)
};

extern template class TriangleGrid<float>;
extern template class TriangleGrid<double>;

}  // namespace shadeval
