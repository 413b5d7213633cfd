// A binned-SAH bounding volume hierarchy over the triangles of every mesh in a scene.
// Built once in double; stored and traversed in either precision.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "reference/detail/bvh_walk.h"
#include "reference/detail/geometry.h"

namespace shadeval {

// One triangle, by value: its vertices (eye-relative, in T), its object (index into
// Scene::objects) and its index within its mesh (`local`).
template <typename T>
struct BvhTriangle {
    vec3t<T> p0, p1, p2;
    uint32_t object;
    uint32_t local;
};

// A triangle's identity, ordered as the tie rule orders hits at equal t: the object listed
// first, then (within a mesh) the lower triangle index.
struct TriangleId {
    uint32_t object, local;
    friend bool operator<(const TriangleId& a, const TriangleId& b) {
        return a.object < b.object || (a.object == b.object && a.local < b.local);
    }
};

// A mesh to build a Bvh over: world positions, triangles as indices into them, its object.
struct BvhMesh {
    const std::vector<glm::dvec3>& positions;
    const std::vector<std::array<uint32_t, 3>>& triangles;
    uint32_t object;
};

template <typename T>
class Bvh;

// The BVH's triangles in BVH order, stored lean: the meshes' vertices once (eye-relative, in
// T), three vertex indices per triangle, and the triangles' ids apart, since only the tie
// rule and the shading read them: 12 bytes per triangle plus the vertices (a closed mesh has
// about half as many vertices as triangles), where three vertices and an id inline took 80
// bytes in double. The tests read p0 .. p2 straight from the shared vertices.
template <typename T>
class BvhTriangles {
  public:
    size_t size() const { return corners_.size(); }
    bool empty() const { return corners_.empty(); }
    SHADEVAL_INLINE const vec3t<T>& p0(uint32_t i) const { return vertices_[corners_[i][0]]; }
    SHADEVAL_INLINE const vec3t<T>& p1(uint32_t i) const { return vertices_[corners_[i][1]]; }
    SHADEVAL_INLINE const vec3t<T>& p2(uint32_t i) const { return vertices_[corners_[i][2]]; }
    SHADEVAL_INLINE TriangleId id(uint32_t i) const { return ids_[i]; }
    // Ask for triangle i's corner indices, then (once they are read) its vertices, ahead of
    // a test, so that a batch of rays waits for its cache misses together.
    void prefetch_corners(uint32_t i) const { __builtin_prefetch(&corners_[i]); }
    void prefetch_vertices(uint32_t i) const {
        for (const uint32_t v : corners_[i]) __builtin_prefetch(&vertices_[v]);
    }
    // Triangle i as a value (for code off the hot paths and for tests).
    BvhTriangle<T> operator[](size_t i) const {
        const auto k = uint32_t(i);
        return {p0(k), p1(k), p2(k), ids_[i].object, ids_[i].local};
    }
    class iterator {
      public:
        iterator(const BvhTriangles& t, size_t i) : t_(&t), i_(i) {}
        BvhTriangle<T> operator*() const { return (*t_)[i_]; }
        iterator& operator++() {
            ++i_;
            return *this;
        }
        bool operator!=(const iterator& o) const { return i_ != o.i_; }

      private:
        const BvhTriangles* t_;
        size_t i_;
    };
    iterator begin() const { return {*this, 0}; }
    iterator end() const { return {*this, size()}; }
    // Bytes held (for measurements).
    size_t bytes() const {
        return vertices_.capacity() * sizeof(vec3t<T>) + corners_.capacity() * 12 +
               ids_.capacity() * sizeof(TriangleId);
    }

  private:
    friend class Bvh<T>;
    std::vector<vec3t<T>> vertices_;
    std::vector<std::array<uint32_t, 3>> corners_;  // into vertices_, by triangle (BVH order)
    std::vector<TriangleId> ids_;                   // by triangle (BVH order)
};

// A triangle hit at t beats the best so far (t_max, triangle `index` if found): nearer, or
// at the same t a lower object, then (within a mesh) a lower triangle index. The winner is
// then the least (t, object, local) whatever the order the triangles are tried in.
template <typename T>
SHADEVAL_INLINE bool hit_wins(T t, uint32_t i, bool found, T t_max, uint32_t index,
                              const BvhTriangles<T>& triangles) {
    if (t < t_max || !found) return t < t_max;
    return t == t_max && triangles.id(i) < triangles.id(index);
}

// The closest-hit test of triangle i (BVH order) for every closest-hit walk (Bvh::closest,
// Bvh::closest_lanes, TriangleGrid::closest): the watertight test up to `limit` (t_max with
// slack, kBoxSlack), then the tie rule; a winner becomes the best hit. True when it did.
template <typename T>
SHADEVAL_INLINE bool closer_triangle(const TriangleRay<T>& ray, const BvhTriangles<T>& triangles,
                                     uint32_t i, T limit, bool& found, T& t_max, uint32_t& index,
                                     T& b1, T& b2) {
    T t, u, v;
    // Up to and including t_max, for the tie rule: on equal t the object listed first wins,
    // then (within a mesh) the lower triangle index.
    if (!(intersect_triangle(ray, triangles.p0(i), triangles.p1(i), triangles.p2(i), limit, t, u,
                             v) &&
          hit_wins(t, i, found, t_max, index, triangles)))
        return false;
    t_max = t;
    index = i;
    b1 = u;
    b2 = v;
    found = true;
    return true;
}

// The any-hit test of triangle i for every shadow walk (Bvh::any, Bvh::any_lanes,
// TriangleGrid::any): a crossing at 0 < t < t_max.
template <typename T>
SHADEVAL_INLINE bool meets_triangle(const TriangleRay<T>& ray, const BvhTriangles<T>& triangles,
                                    uint32_t i, T t_max) {
    T t, u, v;
    return intersect_triangle(ray, triangles.p0(i), triangles.p1(i), triangles.p2(i), t_max, t, u,
                              v);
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
    // The meshes' triangles of non-zero area (in world space), their vertices taken relative
    // to `origin` (the eye) in double and rounded to T; the build runs on those values, so
    // the boxes bound exactly the triangles we intersect.
    Bvh(const std::vector<BvhMesh>& meshes, const glm::dvec3& origin);
    // A triangle soup (eye-relative, in double), three vertices of its own per triangle.
    explicit Bvh(const std::vector<BvhTriangle<double>>& triangles);

    bool empty() const { return nodes_.empty(); }
    const BvhTriangles<T>& triangles() const { return triangles_; }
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
    // Builds the tree over triangles_.vertices_ and `records` (in id order).
    struct Record;
    void build(std::vector<Record> records);

    std::vector<Node> nodes_;
    BvhTriangles<T> triangles_;
};

extern template class Bvh<float>;
extern template class Bvh<double>;

}  // namespace shadeval
