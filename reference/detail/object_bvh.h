// The spheres and boxes of a scene in one BVH (the triangles have theirs, detail/bvh.h), so
// that a ray meets a crowd of them in O(log N) box tests instead of testing every one. Built
// in Prepared when a scene has kObjectBvhMinPrimitives or more of them (fewer are tested one
// by one: cheaper than any walk); walked by the closest-hit and shadow queries of
// detail/tracer.h and detail/lanes.h, which run each leaf's primitive through its one kernel
// (detail/intersect.h) and keep the same tie rule, so the image does not depend on it.
//
// Exactness: a primitive is never lost to its node's box. Each item's box is the primitive's
// bounds widened by 1e-6 relative (far above the rounding of its kernel or of a node's box
// conversion to float), and the walk's box test is conservative for its own rounding
// (hit_box: pbrt's widening of the far crossing), tested up to the best hit's t with slack
// (kBoxSlack), so a primitive at exactly that t can still win the tie.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/geometric.hpp>

#include "reference/detail/bvh.h"
#include "reference/detail/bvh_walk.h"
#include "reference/detail/hit.h"
#include "reference/detail/intersect.h"

namespace shadeval::detail {

template <typename T>
struct ObjectBvh {
    struct Item {
        HitKind kind;    // Sphere or Box
        uint32_t index;  // into Prepared's spheres or boxes
    };
    std::vector<BvhNode<T>> nodes;
    std::vector<Item> items;  // in leaf order

    bool empty() const { return nodes.empty(); }

    ObjectBvh() = default;
    ObjectBvh(const std::vector<SphereP<T>>& spheres, const std::vector<BoxP<T>>& boxes) {
        std::vector<BvhBuildItem> build;
        std::vector<Item> source;
        build.reserve(spheres.size() + boxes.size());
        auto add = [&](HitKind kind, uint32_t index, const glm::dvec3& lo, const glm::dvec3& hi,
                       double widen) {
            const glm::dvec3 l = lo - widen, h = hi + widen;
            build.push_back({l, h, 0.5 * (l + h), uint32_t(source.size())});
            source.push_back({kind, index});
        };
        for (uint32_t i = 0; i < spheres.size(); ++i) {
            const glm::dvec3 c(spheres[i].center);
            const double r = double(spheres[i].radius);
            add(HitKind::Sphere, i, c - r, c + r, 1e-6 * (glm::length(c) + r));
        }
        for (uint32_t i = 0; i < boxes.size(); ++i) {
            const glm::dvec3 lo(boxes[i].lo), hi(boxes[i].hi);
            add(HitKind::Box, i, lo, hi, 1e-6 * (glm::length(lo) + glm::length(hi)));
        }
        nodes = build_bvh_nodes<T>(build);
        items.reserve(build.size());
        for (const auto& b : build) items.push_back(source[b.source]);
    }
};

// The walks, as policies of bvh_traverse. `visit(item)` tests one primitive; the closest-hit
// walks read the best t so far through `limit` (updated by the caller's visit), the any-hit
// walks stop when visit says so.

// Closest hit, one ray: nearer child first; a node entered when the ray meets its box up to
// limit() (the best t with slack).
template <typename T, typename Limit, typename Visit>
SHADEVAL_INLINE void walk_closest(const ObjectBvh<T>& bvh, const Ray<T>& ray, Limit&& limit,
                                  Visit&& visit) {
    struct Query {
        const ObjectBvh<T>& bvh;
        const Ray<T>& ray;
        const vec3t<T> inv;
        Limit& limit;
        Visit& visit;
        SHADEVAL_INLINE bool enter(const BvhNode<T>& n) const {
            return hit_box(n.lo, n.hi, ray.origin, inv, limit());
        }
        SHADEVAL_INLINE bool second_first(const BvhNode<T>& n) const {
            return ray.dir[n.axis] < T(0);
        }
        SHADEVAL_INLINE bool leaf(uint32_t begin, uint32_t end) {
            for (uint32_t i = begin; i < end; ++i) visit(bvh.items[i]);
            return false;
        }
    } query{bvh, ray, vec3t<T>(T(1) / ray.dir.x, T(1) / ray.dir.y, T(1) / ray.dir.z), limit, visit};
    if (!bvh.empty()) bvh_traverse(bvh.nodes, query);
}

// Any hit, one ray: children in stored order, up to t_max; ends when visit(item) is true.
template <typename T, typename Visit>
SHADEVAL_INLINE bool walk_any(const ObjectBvh<T>& bvh, const Ray<T>& ray, T t_max, Visit&& visit) {
    struct Query {
        const ObjectBvh<T>& bvh;
        const Ray<T>& ray;
        const vec3t<T> inv;
        const T t_max;
        Visit& visit;
        SHADEVAL_INLINE bool enter(const BvhNode<T>& n) const {
            return hit_box(n.lo, n.hi, ray.origin, inv, t_max);
        }
        static constexpr bool second_first(const BvhNode<T>&) { return false; }
        SHADEVAL_INLINE bool leaf(uint32_t begin, uint32_t end) {
            for (uint32_t i = begin; i < end; ++i)
                if (visit(bvh.items[i])) return true;
            return false;
        }
    } query{bvh, ray, vec3t<T>(T(1) / ray.dir.x, T(1) / ray.dir.y, T(1) / ray.dir.z), t_max, visit};
    return !bvh.empty() && bvh_traverse(bvh.nodes, query);
}

// Lanes of rays together: a node entered when any lane in `mask` meets its box up to its own
// limit[l] (which visit may lower); children ordered by lane 0's direction (any order gives
// the same answer); a leaf's items go to visit(item, groups), which tests them for the lanes
// of `groups` (live_groups of the lanes that met the leaf's box: no other lane can meet its
// items before its limit) and returns true to end the walk (every lane settled).
template <typename T, typename Visit>
SHADEVAL_INLINE void walk_lanes(const ObjectBvh<T>& bvh, const RayLanes<T>& rays, const T* limit,
                                const LaneInt<T>* mask, bool front_to_back, Visit&& visit) {
    struct Query {
        const ObjectBvh<T>& bvh;
        const RayLanes<T>& rays;
        const InverseDirs<T> inv;
        const T* limit;
        const LaneInt<T>* mask;
        bool front_to_back;
        Visit& visit;
        alignas(64) LaneInt<T> hit[kRayLanes];
        SHADEVAL_INLINE bool enter(const BvhNode<T>& n) {
            return hit_box_lanes(n.lo, n.hi, rays.ox, rays.oy, rays.oz, inv.ix, inv.iy, inv.iz,
                                 limit, mask, hit);
        }
        SHADEVAL_INLINE bool second_first(const BvhNode<T>& n) const {
            const T d = n.axis == 0 ? rays.dx[0] : (n.axis == 1 ? rays.dy[0] : rays.dz[0]);
            return front_to_back && d < T(0);
        }
        SHADEVAL_INLINE bool leaf(uint32_t begin, uint32_t end) {
            const unsigned groups = live_groups<T>(hit);  // the lanes that met the leaf's box
            for (uint32_t i = begin; i < end; ++i)
                if (visit(bvh.items[i], groups)) return true;
            return false;
        }
    } query{bvh, rays, InverseDirs<T>(rays), limit, mask, front_to_back, visit, {}};
    if (!bvh.empty()) bvh_traverse(bvh.nodes, query);
}

// The nodes for which enter(node index) holds, depth first (children in stored order); a
// leaf's items go to visit(item), which returns true to end the walk. For culling by
// precomputed per-node bounds (PrimaryCull's image-plane rectangles, LightCull's light-space
// ones), where a node's bound holds those of everything below it.
template <typename T, typename Enter, typename Visit>
SHADEVAL_INLINE void walk_nodes(const ObjectBvh<T>& bvh, Enter&& enter, Visit&& visit) {
    struct Query {
        const ObjectBvh<T>& bvh;
        Enter& enter_node;
        Visit& visit;
        SHADEVAL_INLINE bool enter(const BvhNode<T>& n) const {
            return enter_node(uint32_t(&n - bvh.nodes.data()));
        }
        static constexpr bool second_first(const BvhNode<T>&) { return false; }
        SHADEVAL_INLINE bool leaf(uint32_t begin, uint32_t end) {
            for (uint32_t i = begin; i < end; ++i)
                if (visit(bvh.items[i])) return true;
            return false;
        }
    } query{bvh, enter, visit};
    if (!bvh.empty()) bvh_traverse(bvh.nodes, query);
}

}  // namespace shadeval::detail
