// A binned-SAH bounding volume hierarchy over the triangles of every mesh in a scene.
// Built once in double; stored and traversed in either precision.
#pragma once

#include <cstdint>
#include <vector>

#include "reference/geometry.h"

namespace shadeval {

template <typename T>
struct BvhTriangle {
    vec3t<T> p0, p1, p2;
    uint32_t object;  // index into Scene::objects
    uint32_t local;   // triangle index within its mesh
};

struct TriangleHit {
    uint32_t index = UINT32_MAX;  // into Bvh::triangles (BVH order)
    double t = 0.0, b1 = 0.0, b2 = 0.0;
};

template <typename T>
class Bvh {
  public:
    struct Node {
        vec3t<T> lo, hi;
        uint32_t offset;  // leaf: first triangle; interior: index of the second child
        uint16_t count;   // leaf: triangle count (> 0); interior: 0
        uint16_t axis;    // interior: split axis, for front-to-back traversal
    };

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
