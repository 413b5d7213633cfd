#include "reference/detail/bvh.h"

#include <algorithm>
#include <array>
#include <limits>
#include <optional>

namespace shadeval {

namespace {

struct Bounds {
    glm::dvec3 lo{std::numeric_limits<double>::infinity()};
    glm::dvec3 hi{-std::numeric_limits<double>::infinity()};
    void grow(const glm::dvec3& p) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    void grow(const Bounds& b) {
        lo = glm::min(lo, b.lo);
        hi = glm::max(hi, b.hi);
    }
    double area() const {
        if (lo.x > hi.x) return 0.0;
        const glm::dvec3 d = hi - lo;
        return 2.0 * (d.x * d.y + d.y * d.z + d.z * d.x);
    }
};

constexpr int kBins = 16;
constexpr uint32_t kMaxLeaf = 8;
// SAH costs relative to one triangle test.
constexpr double kTraversalCost = 1.0;
constexpr int kMaxSahDepth = 48;

template <typename T>
struct Builder {
    std::vector<BvhBuildItem>& items;
    std::vector<BvhNode<T>>& nodes;

    uint32_t build(uint32_t begin, uint32_t end, int depth) {
        const auto node_index = uint32_t(nodes.size());
        nodes.emplace_back();
        Bounds bounds, centroids;
        for (uint32_t i = begin; i < end; ++i) {
            bounds.grow(items[i].lo);
            bounds.grow(items[i].hi);
            centroids.grow(items[i].centroid);
        }
        auto make_leaf = [&] {
            auto& n = nodes[node_index];
            n.lo = vec3t<T>(bounds.lo);
            n.hi = vec3t<T>(bounds.hi);
            n.offset = begin;
            n.count = uint16_t(end - begin);
            n.axis = 0;
            return node_index;
        };
        const uint32_t count = end - begin;
        if (count <= 2) return make_leaf();

        // Binned SAH over the centroid bounds of the widest useful axes.
        double best_cost = std::numeric_limits<double>::infinity();
        int best_axis = -1, best_split = 0;
        // Past kMaxSahDepth, median splits bound the depth (and the traversal stack).
        for (int axis = 0; axis < 3 && depth < kMaxSahDepth; ++axis) {
            const double extent = centroids.hi[axis] - centroids.lo[axis];
            if (!(extent > 0.0)) continue;
            std::array<Bounds, kBins> bin_bounds;
            std::array<uint32_t, kBins> bin_count{};
            const double scale = kBins / extent;
            for (uint32_t i = begin; i < end; ++i) {
                int b = int((items[i].centroid[axis] - centroids.lo[axis]) * scale);
                b = std::clamp(b, 0, kBins - 1);
                bin_count[size_t(b)]++;
                bin_bounds[size_t(b)].grow(items[i].lo);
                bin_bounds[size_t(b)].grow(items[i].hi);
            }
            std::array<double, kBins> right_area{};
            std::array<uint32_t, kBins> right_count{};
            Bounds acc;
            uint32_t n = 0;
            for (int b = kBins - 1; b > 0; --b) {
                acc.grow(bin_bounds[size_t(b)]);
                n += bin_count[size_t(b)];
                right_area[size_t(b)] = acc.area();
                right_count[size_t(b)] = n;
            }
            acc = Bounds{};
            n = 0;
            for (int b = 0; b < kBins - 1; ++b) {
                acc.grow(bin_bounds[size_t(b)]);
                n += bin_count[size_t(b)];
                const uint32_t rn = right_count[size_t(b + 1)];
                if (n == 0 || rn == 0) continue;
                const double cost = acc.area() * n + right_area[size_t(b + 1)] * rn;
                if (cost < best_cost) {
                    best_cost = cost;
                    best_axis = axis;
                    best_split = b + 1;
                }
            }
        }
        const double parent_area = bounds.area();
        const double leaf_cost = double(count);
        const double split_cost =
            parent_area > 0.0 ? kTraversalCost + best_cost / parent_area : leaf_cost;
        if (best_axis < 0 || (split_cost >= leaf_cost && count <= kMaxLeaf)) {
            if (count <= kMaxLeaf) return make_leaf();
        }

        uint32_t mid;
        if (best_axis >= 0) {
            const double extent = centroids.hi[best_axis] - centroids.lo[best_axis];
            const double scale = kBins / extent;
            auto* first = items.data() + begin;
            auto* split = std::partition(first, items.data() + end, [&](const BvhBuildItem& it) {
                int b = int((it.centroid[best_axis] - centroids.lo[best_axis]) * scale);
                return std::clamp(b, 0, kBins - 1) < best_split;
            });
            mid = uint32_t(split - items.data());
        } else {
            // No SAH split (coincident centroids, or too deep): median on the widest axis.
            const glm::dvec3 ext = centroids.hi - centroids.lo;
            best_axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
            mid = begin + count / 2;
            std::nth_element(items.data() + begin, items.data() + mid, items.data() + end,
                             [&](const BvhBuildItem& a, const BvhBuildItem& b) {
                                 if (a.centroid[best_axis] != b.centroid[best_axis])
                                     return a.centroid[best_axis] < b.centroid[best_axis];
                                 return a.source < b.source;
                             });
        }
        if (mid == begin || mid == end) mid = begin + count / 2;

        build(begin, mid, depth + 1);
        const uint32_t second = build(mid, end, depth + 1);
        auto& n = nodes[node_index];
        n.lo = vec3t<T>(bounds.lo);
        n.hi = vec3t<T>(bounds.hi);
        n.offset = second;
        n.count = 0;
        n.axis = uint16_t(best_axis);
        return node_index;
    }
};

// Each lane's TriangleRay, set up when the lane first reaches a leaf (many never do).
template <typename T>
class LazyTriangleRays {
  public:
    explicit LazyTriangleRays(const RayLanes<T>& rays) : rays_(rays) {}
    const TriangleRay<T>& get(int l) {
        if (!ray_[l]) ray_[l].emplace(rays_.ray(l));
        return *ray_[l];
    }

  private:
    const RayLanes<T>& rays_;
    std::optional<TriangleRay<T>> ray_[kRayLanes];
};

// The four queries of Bvh, as policies of Bvh::traverse (see there): closest hit and any hit,
// for one ray and for lanes of rays.

// Bvh::closest: boxes tested up to t_max (with slack, for the tie rule), the nearer child
// first, the best hit kept in the caller's variables.
template <typename T>
struct ClosestQuery {
    using Node = typename Bvh<T>::Node;
    const std::vector<BvhTriangle<T>>& triangles;
    const Ray<T>& ray;
    const vec3t<T> inv;
    const TriangleRay<T> tri_ray;
    T& t_max;
    uint32_t& index;
    T& b1;
    T& b2;
    bool found = false;

    SHADEVAL_INLINE bool enter(const Node& n) const {
        return hit_box(n.lo, n.hi, ray.origin, inv, t_max * kBoxSlack<T>);
    }
    SHADEVAL_INLINE bool second_first(const Node& n) const { return ray.dir[n.axis] < T(0); }
    SHADEVAL_INLINE bool leaf(uint32_t begin, uint32_t end) {
        for (uint32_t i = begin; i < end; ++i)
            closer_triangle(tri_ray, triangles, i, t_max * kBoxSlack<T>, found, t_max, index, b1,
                            b2);
        return false;
    }
};

// Bvh::any: boxes tested up to t_max, children in stored order, the walk ended by the first
// triangle met (other than `skip`).
template <typename T>
struct AnyQuery {
    using Node = typename Bvh<T>::Node;
    const std::vector<BvhTriangle<T>>& triangles;
    const Ray<T>& ray;
    const vec3t<T> inv;
    const TriangleRay<T> tri_ray;
    const T t_max;
    const uint32_t skip;

    SHADEVAL_INLINE bool enter(const Node& n) const {
        return hit_box(n.lo, n.hi, ray.origin, inv, t_max);
    }
    static constexpr bool second_first(const Node&) { return false; }
    SHADEVAL_INLINE bool leaf(uint32_t begin, uint32_t end) const {
        for (uint32_t i = begin; i < end; ++i)
            if (i != skip && meets_triangle(tri_ray, triangles[i], t_max)) return true;
        return false;
    }
};

// Bvh::closest_lanes: a node entered when any active lane's box test (up to its own best t,
// with slack) passes; children ordered by the first active lane's direction; a leaf's
// triangles tried by each lane that entered it.
template <typename T>
struct ClosestLanesQuery {
    using Node = typename Bvh<T>::Node;
    const std::vector<BvhTriangle<T>>& triangles;
    const RayLanes<T>& rays;
    const InverseDirs<T>& inv;
    const T* dir;  // the first active lane's, by axis
    T* t_max;
    uint32_t* index;
    T* b1;
    T* b2;
    bool* found;
    T* limit;                // t_max[l] * kBoxSlack
    const LaneInt<T>* mask;  // the active lanes
    LaneInt<T>* hit;         // the lanes that entered the current node
    LazyTriangleRays<T> lazy;

    SHADEVAL_INLINE bool enter(const Node& n) {
        return hit_box_lanes(n.lo, n.hi, rays.ox, rays.oy, rays.oz, inv.ix, inv.iy, inv.iz, limit,
                             mask, hit);
    }
    SHADEVAL_INLINE bool second_first(const Node& n) const { return dir[n.axis] < T(0); }
    SHADEVAL_INLINE bool leaf(uint32_t begin, uint32_t end) {
        for (int l = 0; l < kRayLanes; ++l) {
            if (!hit[l]) continue;
            const TriangleRay<T>& tri_ray = lazy.get(l);
            for (uint32_t i = begin; i < end; ++i)
                if (closer_triangle(tri_ray, triangles, i, limit[l], found[l], t_max[l], index[l],
                                    b1[l], b2[l]))
                    limit[l] = t_max[l] * kBoxSlack<T>;
        }
        return false;
    }
};

// Bvh::any_lanes: a node entered when any lane still unoccluded passes its box test; a lane
// leaves at its first triangle met; the walk ends when no lane is left.
template <typename T>
struct AnyLanesQuery {
    using Node = typename Bvh<T>::Node;
    const std::vector<BvhTriangle<T>>& triangles;
    const RayLanes<T>& rays;
    const InverseDirs<T>& inv;
    const T* t_max;
    const T* limit;  // t_max, copied beside the other lane arrays
    const uint32_t* skip;
    bool* occluded;
    LaneInt<T>* left;  // the lanes still unoccluded
    LaneInt<T>* hit;   // the lanes that entered the current node
    int& count;        // of left
    LazyTriangleRays<T> lazy;

    SHADEVAL_INLINE bool enter(const Node& n) {
        return hit_box_lanes(n.lo, n.hi, rays.ox, rays.oy, rays.oz, inv.ix, inv.iy, inv.iz, limit,
                             left, hit);
    }
    static constexpr bool second_first(const Node&) { return false; }
    SHADEVAL_INLINE bool leaf(uint32_t begin, uint32_t end) {
        for (int l = 0; l < kRayLanes; ++l) {
            if (!hit[l]) continue;
            const TriangleRay<T>& tri_ray = lazy.get(l);
            for (uint32_t i = begin; i < end; ++i) {
                if (i == skip[l]) continue;
                if (meets_triangle(tri_ray, triangles[i], t_max[l])) {
                    occluded[l] = true;
                    left[l] = 0;
                    --count;
                    break;
                }
            }
        }
        return count == 0;
    }
};

}  // namespace

template <typename T>
std::vector<BvhNode<T>> build_bvh_nodes(std::vector<BvhBuildItem>& items) {
    std::vector<BvhNode<T>> nodes;
    if (items.empty()) return nodes;
    nodes.reserve(2 * items.size());
    Builder<T>{items, nodes}.build(0, uint32_t(items.size()), 0);
    return nodes;
}
template std::vector<BvhNode<float>> build_bvh_nodes<float>(std::vector<BvhBuildItem>&);
template std::vector<BvhNode<double>> build_bvh_nodes<double>(std::vector<BvhBuildItem>&);

template <typename T>
Bvh<T>::Bvh(const std::vector<BvhTriangle<double>>& source) {
    // Round vertices to T first, so the boxes bound exactly the triangles we intersect.
    std::vector<BvhTriangle<T>> converted;
    converted.reserve(source.size());
    for (const auto& s : source)
        converted.push_back({vec3t<T>(s.p0), vec3t<T>(s.p1), vec3t<T>(s.p2), s.object, s.local});
    if (converted.empty()) return;

    std::vector<BvhBuildItem> items;
    items.reserve(converted.size());
    for (uint32_t i = 0; i < converted.size(); ++i) {
        const glm::dvec3 a(converted[i].p0), b(converted[i].p1), c(converted[i].p2);
        const glm::dvec3 lo = glm::min(a, glm::min(b, c)), hi = glm::max(a, glm::max(b, c));
        items.push_back({lo, hi, 0.5 * (lo + hi), i});
    }
    nodes_ = build_bvh_nodes<T>(items);
    triangles_.reserve(items.size());
    for (const auto& it : items) triangles_.push_back(converted[it.source]);
}

template <typename T>
bool Bvh<T>::closest(const Ray<T>& ray, T& t_max, uint32_t& index, T& b1, T& b2) const {
    if (nodes_.empty()) return false;
    ClosestQuery<T> query{triangles_,
                          ray,
                          vec3t<T>(T(1) / ray.dir.x, T(1) / ray.dir.y, T(1) / ray.dir.z),
                          TriangleRay<T>(ray),
                          t_max,
                          index,
                          b1,
                          b2};
    bvh_traverse(nodes_, query);
    return query.found;
}

template <typename T>
bool Bvh<T>::any(const Ray<T>& ray, T t_max, uint32_t skip) const {
    if (nodes_.empty()) return false;
    AnyQuery<T> query{
        triangles_,          ray,   vec3t<T>(T(1) / ray.dir.x, T(1) / ray.dir.y, T(1) / ray.dir.z),
        TriangleRay<T>(ray), t_max, skip};
    return bvh_traverse(nodes_, query);
}

template <typename T>
void Bvh<T>::closest_lanes(const RayLanes<T>& rays, const bool* active, T* t_max, uint32_t* index,
                           T* b1, T* b2, bool* found) const {
    for (int l = 0; l < kRayLanes; ++l) found[l] = false;
    if (nodes_.empty()) return;
    const InverseDirs<T> inv(rays);
    alignas(64) T limit[kRayLanes];
    for (int l = 0; l < kRayLanes; ++l) limit[l] = t_max[l] * kBoxSlack<T>;
    int first = 0;  // the first active lane's direction orders the children
    while (first < kRayLanes && !active[first]) ++first;
    if (first == kRayLanes) return;
    const T dir[3] = {rays.dx[first], rays.dy[first], rays.dz[first]};
    alignas(64) LaneInt<T> mask[kRayLanes], hit[kRayLanes];
    for (int l = 0; l < kRayLanes; ++l) mask[l] = active[l] ? 1 : 0;
    ClosestLanesQuery<T> query{triangles_,
                               rays,
                               inv,
                               dir,
                               t_max,
                               index,
                               b1,
                               b2,
                               found,
                               limit,
                               mask,
                               hit,
                               LazyTriangleRays<T>(rays)};
    bvh_traverse(nodes_, query);
}

template <typename T>
void Bvh<T>::any_lanes(const RayLanes<T>& rays, const bool* pending, const T* t_max,
                       const uint32_t* skip, bool* occluded) const {
    if (nodes_.empty()) return;
    const InverseDirs<T> inv(rays);
    alignas(64) T limit[kRayLanes];
    alignas(64) LaneInt<T> left[kRayLanes], hit[kRayLanes];  // left: lanes still unoccluded
    int count = 0;
    for (int l = 0; l < kRayLanes; ++l) {
        limit[l] = t_max[l];
        left[l] = pending[l] ? 1 : 0;
        count += pending[l] ? 1 : 0;
    }
    AnyLanesQuery<T> query{triangles_,
                           rays,
                           inv,
                           t_max,
                           limit,
                           skip,
                           occluded,
                           left,
                           hit,
                           count,
                           LazyTriangleRays<T>(rays)};
    if (count > 0) bvh_traverse(nodes_, query);
    for (int l = 0; l < kRayLanes; ++l)
        if (pending[l] && left[l]) occluded[l] = false;
}

template class Bvh<float>;
template class Bvh<double>;

}  // namespace shadeval
