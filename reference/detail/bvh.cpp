#include "reference/detail/bvh.h"

#include <algorithm>
#include <array>
#include <limits>
#include <optional>

#include "reference/detail/parallel.h"

namespace shadeval {

namespace {

struct Bounds {
    glm::dvec3 lo{std::numeric_limits<double>::infinity()};
    glm::dvec3 hi{-std::numeric_limits<double>::infinity()};
    SHADEVAL_INLINE void grow(const glm::dvec3& p) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    SHADEVAL_INLINE void grow(const Bounds& b) {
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
// Ranges of at least this many items build their two halves side by side (tbb): enough tasks
// for a few cores, few enough that splicing the second halves' nodes costs little.
constexpr uint32_t kParallelItems = 1u << 14;

// What the build reads of its items (the Items policy of Builder): each item's bounds and
// centroid, and the order that breaks ties between equal centroids in a median split.
// BvhBuildItem's are stored; a triangle's are computed from its vertices in T whenever they
// are needed, exactly as they would have been stored (the same expressions), so that the two
// builds give one tree for the same boxes, and a triangle costs its 20-byte record only.
struct StoredItems {
    using Item = BvhBuildItem;
    static void bounds(const Item& it, Bounds& b, glm::dvec3& centroid) {
        b.lo = it.lo;
        b.hi = it.hi;
        centroid = it.centroid;
    }
    static double centroid(const Item& it, int axis) { return it.centroid[axis]; }
    static bool before(const Item& a, const Item& b) { return a.source < b.source; }
};

}  // namespace

// A triangle while the tree is built: its vertex indices and its id (20 bytes).
template <typename T>
struct Bvh<T>::Record {
    std::array<uint32_t, 3> corners;
    TriangleId id;
};

namespace {

template <typename T, typename Record>
struct TriangleItems {
    using Item = Record;
    const std::vector<vec3t<T>>& vertices;
    SHADEVAL_INLINE void bounds(const Item& it, Bounds& b, glm::dvec3& centroid) const {
        const glm::dvec3 p0(vertices[it.corners[0]]), p1(vertices[it.corners[1]]),
            p2(vertices[it.corners[2]]);
        b.lo = glm::min(p0, glm::min(p1, p2));
        b.hi = glm::max(p0, glm::max(p1, p2));
        centroid = 0.5 * (b.lo + b.hi);
    }
    // bounds()' centroid on one axis: glm's vector min and max are its scalar ones per
    // component, so this is the same value.
    SHADEVAL_INLINE double centroid(const Item& it, int axis) const {
        const double p0 = double(vertices[it.corners[0]][axis]),
                     p1 = double(vertices[it.corners[1]][axis]),
                     p2 = double(vertices[it.corners[2]][axis]);
        return 0.5 * (glm::min(p0, glm::min(p1, p2)) + glm::max(p0, glm::max(p1, p2)));
    }
    static bool before(const Item& a, const Item& b) { return a.id < b.id; }
};

// The binned SAH over [begin, end) of the items, reordering them; each node's subtree is
// depth first after it (node 0 the root, a node's first child next to it).
template <typename T, typename Items>
struct Builder {
    using Item = typename Items::Item;
    std::vector<Item>& items;
    const Items& policy;

    // The node's bounds and its items' centroid bounds.
    void measure(uint32_t begin, uint32_t end, Bounds& bounds, Bounds& centroids) const {
        for (uint32_t i = begin; i < end; ++i) {
            Bounds b;
            glm::dvec3 c;
            policy.bounds(items[i], b, c);
            bounds.grow(b.lo);
            bounds.grow(b.hi);
            centroids.grow(c);
        }
    }

    // The cheapest binned split: its axis (-1 for none), bin and SAH cost. The items are
    // binned on every axis in one pass (each item's bounds computed once); bins and their
    // sweeps are per axis, as if binned one axis at a time.
    void best_split(uint32_t begin, uint32_t end, const Bounds& centroids, int depth, int& axis,
                    int& split, double& cost) const {
        axis = -1;
        split = 0;
        cost = std::numeric_limits<double>::infinity();
        bool use[3];
        double scale[3];
        for (int a = 0; a < 3; ++a) {
            const double extent = centroids.hi[a] - centroids.lo[a];
            // Past kMaxSahDepth, median splits bound the depth (and the traversal stack).
            use[a] = depth < kMaxSahDepth && extent > 0.0;
            scale[a] = use[a] ? kBins / extent : 0.0;
        }
        if (!use[0] && !use[1] && !use[2]) return;
        std::array<std::array<Bounds, kBins>, 3> bin_bounds;
        std::array<std::array<uint32_t, kBins>, 3> bin_count{};
        for (uint32_t i = begin; i < end; ++i) {
            Bounds b;
            glm::dvec3 c;
            policy.bounds(items[i], b, c);
            for (int a = 0; a < 3; ++a) {
                if (!use[a]) continue;
                const int k = std::clamp(int((c[a] - centroids.lo[a]) * scale[a]), 0, kBins - 1);
                bin_count[size_t(a)][size_t(k)]++;
                bin_bounds[size_t(a)][size_t(k)].grow(b.lo);
                bin_bounds[size_t(a)][size_t(k)].grow(b.hi);
            }
        }
        for (int a = 0; a < 3; ++a)
            if (use[a]) sweep(bin_bounds[size_t(a)], bin_count[size_t(a)], a, axis, split, cost);
    }

    // The SAH sweep over one axis' bins, keeping the cheapest split so far (ties: the first).
    static void sweep(const std::array<Bounds, kBins>& bin_bounds,
                      const std::array<uint32_t, kBins>& bin_count, int a, int& axis, int& split,
                      double& cost) {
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
            const double c = acc.area() * n + right_area[size_t(b + 1)] * rn;
            if (c < cost) {
                cost = c;
                axis = a;
                split = b + 1;
            }
        }
    }

    // Where [begin, end) splits: the binned split's side of each centroid (std::partition),
    // or, with no split (coincident centroids, or too deep), the median on the widest axis.
    uint32_t divide(uint32_t begin, uint32_t end, const Bounds& centroids, int& axis,
                    int split) const {
        Item* const first = items.data() + begin;
        Item* const last = items.data() + end;
        if (axis >= 0) {
            const double lo = centroids.lo[axis];
            const double scale = kBins / (centroids.hi[axis] - lo);
            const int a = axis;
            Item* mid = std::partition(first, last, [&](const Item& it) {
                return std::clamp(int((policy.centroid(it, a) - lo) * scale), 0, kBins - 1) < split;
            });
            return uint32_t(mid - items.data());
        }
        const glm::dvec3 ext = centroids.hi - centroids.lo;
        axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
        const uint32_t mid = begin + (end - begin) / 2;
        const int a = axis;
        std::nth_element(first, items.data() + mid, last, [&](const Item& x, const Item& y) {
            const double cx = policy.centroid(x, a), cy = policy.centroid(y, a);
            if (cx != cy) return cx < cy;
            return Items::before(x, y);
        });
        return mid;
    }

    // Builds the subtree of [begin, end) at the end of `nodes`; returns its root's index
    // there. Interior nodes' offsets index `nodes`, leaves' offsets `items`.
    uint32_t build(uint32_t begin, uint32_t end, int depth, std::vector<BvhNode<T>>& nodes) {
        const auto node_index = uint32_t(nodes.size());
        nodes.emplace_back();
        Bounds bounds, centroids;
        measure(begin, end, bounds, centroids);
        auto finish = [&](uint32_t offset, uint32_t count, int axis) {
            auto& n = nodes[node_index];
            n.lo = vec3t<float>(float_below(bounds.lo.x), float_below(bounds.lo.y),
                                float_below(bounds.lo.z));
            n.hi = vec3t<float>(float_above(bounds.hi.x), float_above(bounds.hi.y),
                                float_above(bounds.hi.z));
            n.offset = offset;
            n.count = uint16_t(count);
            n.axis = uint16_t(axis);
            return node_index;
        };
        const uint32_t count = end - begin;
        if (count <= 2) return finish(begin, count, 0);

        int axis, split;
        double best_cost;
        best_split(begin, end, centroids, depth, axis, split, best_cost);
        const double parent_area = bounds.area();
        const double leaf_cost = double(count);
        const double split_cost =
            parent_area > 0.0 ? kTraversalCost + best_cost / parent_area : leaf_cost;
        if ((axis < 0 || split_cost >= leaf_cost) && count <= kMaxLeaf)
            return finish(begin, count, 0);

        uint32_t mid = divide(begin, end, centroids, axis, split);
        if (mid == begin || mid == end) mid = begin + count / 2;
        uint32_t second;
        if (count >= kParallelItems) {
            // The second half into nodes of its own, then after the first half's: the same
            // tree, node for node, as built one after the other.
            std::vector<BvhNode<T>> second_nodes;
            detail::parallel_pair([&] { build(begin, mid, depth + 1, nodes); },
                                  [&] {
                                      second_nodes.reserve(2 * size_t(end - mid));
                                      build(mid, end, depth + 1, second_nodes);
                                  });
            second = uint32_t(nodes.size());
            for (BvhNode<T> n : second_nodes) {
                if (n.count == 0) n.offset += second;
                nodes.push_back(n);
            }
        } else {
            build(begin, mid, depth + 1, nodes);
            second = build(mid, end, depth + 1, nodes);
        }
        return finish(second, 0, axis);
    }
};

template <typename T, typename Items>
std::vector<BvhNode<T>> build_nodes(std::vector<typename Items::Item>& items, const Items& policy) {
    std::vector<BvhNode<T>> nodes;
    if (items.empty()) return nodes;
    nodes.reserve(2 * items.size());
    Builder<T, Items>{items, policy}.build(0, uint32_t(items.size()), 0, nodes);
    return nodes;
}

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
    const BvhTriangles<T>& triangles;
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
    const BvhTriangles<T>& triangles;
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
            if (i != skip && meets_triangle(tri_ray, triangles, i, t_max)) return true;
        return false;
    }
};

// Bvh::closest_lanes: a node entered when any active lane's box test (up to its own best t,
// with slack) passes; children ordered by the first active lane's direction; a leaf's
// triangles tried by each lane that entered it.
template <typename T>
struct ClosestLanesQuery {
    using Node = typename Bvh<T>::Node;
    const BvhTriangles<T>& triangles;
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
    const BvhTriangles<T>& triangles;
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
                if (meets_triangle(tri_ray, triangles, i, t_max[l])) {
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
    return build_nodes<T>(items, StoredItems{});
}
template std::vector<BvhNode<float>> build_bvh_nodes<float>(std::vector<BvhBuildItem>&);
template std::vector<BvhNode<double>> build_bvh_nodes<double>(std::vector<BvhBuildItem>&);

template <typename T>
Bvh<T>::Bvh(const std::vector<BvhMesh>& meshes, const glm::dvec3& origin) {
    size_t vertices = 0, triangles = 0;
    for (const BvhMesh& m : meshes) {
        vertices += m.positions.size();
        triangles += m.triangles.size();
    }
    auto& v = triangles_.vertices_;
    v.reserve(vertices);
    std::vector<Record> records;
    records.reserve(triangles);
    for (const BvhMesh& m : meshes) {
        const auto base = uint32_t(v.size());
        for (const glm::dvec3& p : m.positions) v.push_back(vec3t<T>(p - origin));
        for (uint32_t t = 0; t < m.triangles.size(); ++t) {
            const auto& tri = m.triangles[t];
            const glm::dvec3 p0 = m.positions[tri[0]], p1 = m.positions[tri[1]],
                             p2 = m.positions[tri[2]];
            // Zero-area triangles are never hit (spec, "Meshes").
            if (glm::cross(p1 - p0, p2 - p0) == glm::dvec3(0.0)) continue;
            records.push_back({{base + tri[0], base + tri[1], base + tri[2]}, {m.object, t}});
        }
    }
    build(std::move(records));
}

template <typename T>
Bvh<T>::Bvh(const std::vector<BvhTriangle<double>>& source) {
    auto& v = triangles_.vertices_;
    v.reserve(3 * source.size());
    std::vector<Record> records;
    records.reserve(source.size());
    for (const auto& s : source) {
        const auto base = uint32_t(v.size());
        v.insert(v.end(), {vec3t<T>(s.p0), vec3t<T>(s.p1), vec3t<T>(s.p2)});
        records.push_back({{base, base + 1, base + 2}, {s.object, s.local}});
    }
    build(std::move(records));
}

template <typename T>
void Bvh<T>::build(std::vector<Record> records) {
    if (records.empty()) {
        triangles_ = {};
        return;
    }
    nodes_ = build_nodes<T>(records, TriangleItems<T, Record>{triangles_.vertices_});
    // The records in BVH order, split: the corners the tests read, the ids apart.
    triangles_.corners_.reserve(records.size());
    triangles_.ids_.reserve(records.size());
    for (const Record& r : records) {
        triangles_.corners_.push_back(r.corners);
        triangles_.ids_.push_back(r.id);
    }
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
