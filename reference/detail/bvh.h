// A binned-SAH bounding volume hierarchy over the triangles of every mesh in a scene.
// Built once in double; stored and traversed in either precision.
#pragma once

#include <cstdint>
#include <vector>

#include "reference/detail/bvh_walk.h"
#include "reference/detail/geometry.h"

namespace shadeval {

template <typename T>
struct BvhTriangle {
    vec3t<T> p0, p1, p2;
    uint32_t object;  // index into Scene::objects
    uint32_t local;   // triangle index within its mesh
};

// A triangle hit at t beats the best so far (t_max, triangle `index` if found): nearer, or
// at the same t a lower object, then (within a mesh) a lower triangle index. The winner is
// then the least (t, object, local) whatever the order the triangles are tried in.
template <typename T>
SHADEVAL_INLINE bool hit_wins(T t, const BvhTriangle<T>& tri, bool found, T t_max, uint32_t index,
                              const std::vector<BvhTriangle<T>>& triangles) {
    if (t < t_max || !found) return t < t_max;
    const auto& best = triangles[index];
    return t == t_max &&
           (tri.object < best.object || (tri.object == best.object && tri.local < best.local));
}

// The closest-hit test of triangle i (BVH order) for every closest-hit walk (Bvh::closest,
// Bvh::closest_lanes, TriangleGrid::closest): the watertight test up to `limit` (t_max with
// slack, kBoxSlack), then the tie rule; a winner becomes the best hit. True when it did.
template <typename T>
SHADEVAL_INLINE bool closer_triangle(const TriangleRay<T>& ray,
                                     const std::vector<BvhTriangle<T>>& triangles, uint32_t i,
                                     T limit, bool& found, T& t_max, uint32_t& index, T& b1,
                                     T& b2) {
    const auto& tri = triangles[i];
    T t, u, v;
    // Up to and including t_max, for the tie rule: on equal t the object listed first wins,
    // then (within a mesh) the lower triangle index.
    if (!(intersect_triangle(ray, tri.p0, tri.p1, tri.p2, limit, t, u, v) &&
          hit_wins(t, tri, found, t_max, index, triangles)))
        return false;
    t_max = t;
    index = i;
    b1 = u;
    b2 = v;
    found = true;
    return true;
}

// The any-hit test of one triangle for every shadow walk (Bvh::any, Bvh::any_lanes,
// TriangleGrid::any): a crossing at 0 < t < t_max.
template <typename T>
SHADEVAL_INLINE bool meets_triangle(const TriangleRay<T>& ray, const BvhTriangle<T>& tri, T t_max) {
    T t, u, v;
    return intersect_triangle(ray, tri.p0, tri.p1, tri.p2, t_max, t, u, v);
}

// Boxes and triangles are tested a little beyond t_max: their own rounding (of a box's
// slab, of a triangle's scaled t) may put a triangle at exactly t_max just past it, and
// that triangle can still win the tie. The exact comparison (hit_wins) decides.
template <typename T>
constexpr T kBoxSlack = T(1) + T(8) * std::numeric_limits<T>::epsilon();

struct TriangleHit {
    uint32_t index = UINT32_MAX;  // into Bvh::triangles (BVH order)
    double t = 0.0, b1 = 0.0, b2 = 0.0;
};

template <typename T>
class Bvh {
  public:
    using Node = BvhNode<T>;

    Bvh() = default;
    // Triangles in double precision (eye-relative); converted to T after the build.
    explicit Bvh(const std::vector<BvhTriangle<double>>& triangles);

    bool empty() const { return nodes_.empty(); }
    const std::vector<BvhTriangle<T>>& triangles() const { return triangles_; }
    const std::vector<Node>& nodes() const { return nodes_; }

    // Nearest hit with 0 < t < t_max; updates t_max.
    bool closest(const Ray<T>& ray, T& t_max, uint32_t& index, T& b1, T& b2) const;
    // Any hit with 0 < t < t_max other than triangle `skip` (BVH order index).
    bool any(const Ray<T>& ray, T t_max, uint32_t skip) const;

    // closest() for the lanes with active[l], traversing the tree once for all of them (a
    // node is entered when any lane's ray meets its box): lane l ends with exactly what
    // closest(ray(l), t_max[l], index[l], b1[l], b2[l]) gives, found[l] its result.
    void closest_lanes(const RayLanes<T>& rays, const bool* active, T* t_max, uint32_t* index,
                       T* b1, T* b2, bool* found) const;
    // any() for the lanes with pending[l]: occluded[l] is set to its result (other lanes are
    // left alone).
    void any_lanes(const RayLanes<T>& rays, const bool* pending, const T* t_max,
                   const uint32_t* skip, bool* occluded) const;

  private:
    std::vector<Node> nodes_;
    std::vector<BvhTriangle<T>> triangles_;
};

extern template class Bvh<float>;
extern template class Bvh<double>;

}  // namespace shadeval
