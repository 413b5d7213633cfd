// What every BVH of the renderer shares (the triangles' Bvh, detail/bvh.h; the spheres' and
// boxes' ObjectBvh, detail/object_bvh.h): the node, the binned-SAH build over boxes, the one
// depth-first walk that every query runs as a policy, and the ray-box tests the policies use.
#pragma once

#include <cstdint>
#include <vector>

#include "reference/detail/geometry.h"

namespace shadeval {

// 32 bytes in both precisions: the bounds are floats rounded outward (float_below and
// float_above), so a node's box holds its items' boxes exactly as the double ones did, a
// little larger (a node is entered a little more often; no answer changes, since the box
// only decides what is tested). In double that halves the nodes' memory (56 bytes before:
// 64 of a 10^6-triangle mesh's ~270 MB of set-up) at the cost of two conversions a test.
template <typename T>
struct BvhNode {
    vec3t<float> lo, hi;
    uint32_t offset;  // leaf: first item; interior: index of the second child
    uint16_t count;   // leaf: item count (> 0); interior: 0
    uint16_t axis;    // interior: split axis, for front-to-back traversal
};
static_assert(sizeof(BvhNode<double>) == 32);

// One item to build over: its bounds (in double) and what it stands for.
struct BvhBuildItem {
    glm::dvec3 lo, hi, centroid;
    uint32_t source;
};

// The nodes of a binned-SAH BVH over `items` (empty for none), whose leaves refer to
// [offset, offset + count) of `items` as reordered by the build. Node 0 is the root; a node's
// first child follows it. Depth is bounded (SAH to depth 48, then median splits).
template <typename T>
std::vector<BvhNode<T>> build_bvh_nodes(std::vector<BvhBuildItem>& items);
extern template std::vector<BvhNode<float>> build_bvh_nodes<float>(std::vector<BvhBuildItem>&);
extern template std::vector<BvhNode<double>> build_bvh_nodes<double>(std::vector<BvhBuildItem>&);

inline constexpr int kBvhStackSize = 128;

// One slab of the box test below: the ray's span [t0, t1] narrowed to the slab [lo, hi] on
// one axis (inv = 1 / the direction's component; the far crossing widened for rounding).
template <typename T>
SHADEVAL_INLINE void slab(T lo, T hi, T o, T inv, T widen, T& t0, T& t1) {
    const T n0 = (lo - o) * inv, f0 = (hi - o) * inv;
    const T near = n0 > f0 ? f0 : n0;
    const T far = (n0 > f0 ? n0 : f0) * widen;
    t0 = near > t0 ? near : t0;
    t1 = far < t1 ? far : t1;
}

// pbrt's 1 + 2*gamma(3), the widening of a slab's far crossing.
template <typename T>
constexpr T kSlabWiden = [] {
    constexpr T eps = std::numeric_limits<T>::epsilon() * T(0.5);
    return T(1) + T(2) * (T(3) * eps / (T(1) - T(3) * eps));
}();

// Slab test against a node, conservative for rounding (pbrt's 1 + 2*gamma(3) on t_far),
// so that a triangle is never lost to its box. NaNs (0 * inf) are ignored by the compares.
// The box's bounds are a node's floats (exact in T).
template <typename T>
SHADEVAL_INLINE bool hit_box(const vec3t<float>& lo, const vec3t<float>& hi, const vec3t<T>& origin,
                             const vec3t<T>& inv_dir, T t_max) {
    T t0 = T(0), t1 = t_max;
    for (int a = 0; a < 3; ++a) {
        slab(T(lo[a]), T(hi[a]), origin[a], inv_dir[a], kSlabWiden<T>, t0, t1);
        if (t0 > t1) return false;
    }
    return true;
}

// hit_box for every lane at once, with masks as integers of T's width so that the loop
// vectorises: the same slabs, so the same answer per lane (t0 only grows and t1 only
// shrinks, so testing t0 > t1 once at the end is the early return's answer). `limit[l]`:
// the lane's t_max; lanes with active[l] = 0 miss. True when any lane hits.
template <typename T>
SHADEVAL_INLINE bool hit_box_lanes(const vec3t<float>& lo, const vec3t<float>& hi, const T* ox,
                                   const T* oy, const T* oz, const T* ix, const T* iy, const T* iz,
                                   const T* limit, const LaneInt<T>* active, LaneInt<T>* hit) {
    constexpr T widen = kSlabWiden<T>;
    const T lx = T(lo.x), ly = T(lo.y), lz = T(lo.z), hx = T(hi.x), hy = T(hi.y), hz = T(hi.z);
    LaneInt<T> any = 0;
    for (int l = 0; l < kRayLanes; ++l) {
        T t0 = T(0), t1 = limit[l];
        slab(lx, hx, ox[l], ix[l], widen, t0, t1);
        slab(ly, hy, oy[l], iy[l], widen, t0, t1);
        slab(lz, hz, oz[l], iz[l], widen, t0, t1);
        hit[l] = t0 > t1 ? LaneInt<T>(0) : active[l];
        any |= hit[l];
    }
    return any != 0;
}

// The per-lane inverse directions, for hit_box_lanes.
template <typename T>
struct InverseDirs {
    alignas(64) T ix[kRayLanes], iy[kRayLanes], iz[kRayLanes];
    explicit InverseDirs(const RayLanes<T>& rays) {
        for (int l = 0; l < kRayLanes; ++l) {
            ix[l] = T(1) / rays.dx[l];
            iy[l] = T(1) / rays.dy[l];
            iz[l] = T(1) / rays.dz[l];
        }
    }
};

// The one walk of the tree, for every query (pbrt's BVH traversal, Mitsuba's kd-tree walker):
// depth first, with a stack of the nodes still to visit. A node is entered when
// query.enter(node) says its box may hold a hit; a leaf's items [begin, end) go to
// query.leaf(begin, end), which returns true to end the walk (an any-hit query that found
// one, or whose lanes are all settled); at an interior node query.second_first(node) says
// whether to visit its second child first (a closest-hit query: the nearer one). Returns
// whether query.leaf ended the walk. The depth is bounded (kMaxSahDepth, then median
// splits), so the stack cannot overflow.
template <typename T, typename Query>
SHADEVAL_INLINE bool bvh_traverse(const std::vector<BvhNode<T>>& nodes, Query& query) {
    uint32_t stack[kBvhStackSize];
    int top = 0;
    uint32_t current = 0;
    for (;;) {
        const BvhNode<T>& n = nodes[current];
        if (query.enter(n)) {
            if (n.count == 0) {
                if (query.second_first(n)) {
                    stack[top++] = current + 1;
                    current = n.offset;
                } else {
                    stack[top++] = n.offset;
                    current = current + 1;
                }
                continue;
            }
            if (query.leaf(n.offset, n.offset + n.count)) return true;
        }
        if (top == 0) return false;
        current = stack[--top];
    }
}

}  // namespace shadeval
