#include "reference/detail/bvh.h"

#include <algorithm>
#include <array>
#include <limits>
#include <optional>

namespace shadeval {

namespace {

struct Item {
    glm::dvec3 lo, hi, centroid;
    uint32_t source;
};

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
    std::vector<Item>& items;
    std::vector<typename Bvh<T>::Node>& nodes;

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
            auto* split = std::partition(first, items.data() + end, [&](const Item& it) {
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
                             [&](const Item& a, const Item& b) {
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

// Slab test against a node, conservative for rounding (pbrt's 1 + 2*gamma(3) on t_far),
// so that a triangle is never lost to its box. NaNs (0 * inf) are ignored by the compares.
template <typename T>
SHADEVAL_INLINE bool hit_box(const vec3t<T>& lo, const vec3t<T>& hi, const vec3t<T>& origin,
                             const vec3t<T>& inv_dir, T t_max) {
    constexpr T eps = std::numeric_limits<T>::epsilon() * T(0.5);
    constexpr T widen = T(1) + T(2) * (T(3) * eps / (T(1) - T(3) * eps));
    T t0 = T(0), t1 = t_max;
    for (int a = 0; a < 3; ++a) {
        T near = (lo[a] - origin[a]) * inv_dir[a];
        T far = (hi[a] - origin[a]) * inv_dir[a];
        if (near > far) std::swap(near, far);
        far *= widen;
        t0 = near > t0 ? near : t0;
        t1 = far < t1 ? far : t1;
        if (t0 > t1) return false;
    }
    return true;
}

}  // namespace

template <typename T>
Bvh<T>::Bvh(const std::vector<BvhTriangle<double>>& source) {
    // Round vertices to T first, so the boxes bound exactly the triangles we intersect.
    std::vector<BvhTriangle<T>> converted;
    converted.reserve(source.size());
    for (const auto& s : source)
        converted.push_back({vec3t<T>(s.p0), vec3t<T>(s.p1), vec3t<T>(s.p2), s.object, s.local});
    if (converted.empty()) return;

    std::vector<Item> items;
    items.reserve(converted.size());
    for (uint32_t i = 0; i < converted.size(); ++i) {
        const glm::dvec3 a(converted[i].p0), b(converted[i].p1), c(converted[i].p2);
        const glm::dvec3 lo = glm::min(a, glm::min(b, c)), hi = glm::max(a, glm::max(b, c));
        items.push_back({lo, hi, 0.5 * (lo + hi), i});
    }
    nodes_.reserve(2 * items.size());
    Builder<T>{items, nodes_}.build(0, uint32_t(items.size()), 0);
    triangles_.reserve(items.size());
    for (const auto& it : items) triangles_.push_back(converted[it.source]);
}

template <typename T>
bool Bvh<T>::closest(const Ray<T>& ray, T& t_max, uint32_t& index, T& b1, T& b2) const {
    if (nodes_.empty()) return false;
    const vec3t<T> inv(T(1) / ray.dir.x, T(1) / ray.dir.y, T(1) / ray.dir.z);
    const TriangleRay<T> tri_ray(ray);
    uint32_t stack[128];
    int top = 0;
    uint32_t current = 0;
    bool found = false;
    constexpr T box_slack = kBoxSlack<T>;
    for (;;) {
        const Node& n = nodes_[current];
        if (hit_box(n.lo, n.hi, ray.origin, inv, t_max * box_slack)) {
            if (n.count > 0) {
                for (uint32_t i = n.offset; i < n.offset + n.count; ++i) {
                    const auto& tri = triangles_[i];
                    T t, u, v;
                    // Up to and including t_max, for the tie rule: on equal t the object
                    // listed first wins, then (within a mesh) the lower triangle index.
                    if (intersect_triangle(tri_ray, tri.p0, tri.p1, tri.p2, t_max * box_slack, t, u,
                                           v) &&
                        hit_wins(t, tri, found, t_max, index, triangles_)) {
                        t_max = t;
                        index = i;
                        b1 = u;
                        b2 = v;
                        found = true;
                    }
                }
                if (top == 0) break;
                current = stack[--top];
            } else if (ray.dir[n.axis] < T(0)) {  // visit the nearer child first
                stack[top++] = current + 1;
                current = n.offset;
            } else {
                stack[top++] = n.offset;
                current = current + 1;
            }
        } else {
            if (top == 0) break;
            current = stack[--top];
        }
    }
    return found;
}

template <typename T>
bool Bvh<T>::any(const Ray<T>& ray, T t_max, uint32_t skip) const {
    if (nodes_.empty()) return false;
    const vec3t<T> inv(T(1) / ray.dir.x, T(1) / ray.dir.y, T(1) / ray.dir.z);
    const TriangleRay<T> tri_ray(ray);
    uint32_t stack[128];
    int top = 0;
    uint32_t current = 0;
    for (;;) {
        const Node& n = nodes_[current];
        if (hit_box(n.lo, n.hi, ray.origin, inv, t_max)) {
            if (n.count > 0) {
                for (uint32_t i = n.offset; i < n.offset + n.count; ++i) {
                    if (i == skip) continue;
                    const auto& tri = triangles_[i];
                    T t, u, v;
                    if (intersect_triangle(tri_ray, tri.p0, tri.p1, tri.p2, t_max, t, u, v))
                        return true;
                }
                if (top == 0) break;
                current = stack[--top];
            } else {
                stack[top++] = n.offset;
                current = current + 1;
            }
        } else {
            if (top == 0) break;
            current = stack[--top];
        }
    }
    return false;
}

// One slab of hit_box: the same operations.
template <typename T>
SHADEVAL_INLINE void slab(T lo, T hi, T o, T inv, T widen, T& t0, T& t1) {
    const T n0 = (lo - o) * inv, f0 = (hi - o) * inv;
    const T near = n0 > f0 ? f0 : n0;
    const T far = (n0 > f0 ? n0 : f0) * widen;
    t0 = near > t0 ? near : t0;
    t1 = far < t1 ? far : t1;
}

// hit_box for every lane at once, with masks as integers of T's width so that the loop
// vectorises: the same operations, so the same answer per lane (t0 only grows and t1 only
// shrinks, so testing t0 > t1 once at the end is the early return's answer). `limit[l]`:
// the lane's t_max; lanes with active[l] = 0 miss. True when any lane hits.
template <typename T>
SHADEVAL_INLINE bool hit_box_lanes(const vec3t<T>& lo, const vec3t<T>& hi, const T* ox, const T* oy,
                                   const T* oz, const T* ix, const T* iy, const T* iz,
                                   const T* limit, const LaneInt<T>* active, LaneInt<T>* hit) {
    constexpr T eps = std::numeric_limits<T>::epsilon() * T(0.5);
    constexpr T widen = T(1) + T(2) * (T(3) * eps / (T(1) - T(3) * eps));
    const T lx = lo.x, ly = lo.y, lz = lo.z, hx = hi.x, hy = hi.y, hz = hi.z;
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

template <typename T>
void Bvh<T>::closest_lanes(const RayLanes<T>& rays, const bool* active, T* t_max, uint32_t* index,
                           T* b1, T* b2, bool* found) const {
    for (int l = 0; l < kRayLanes; ++l) found[l] = false;
    if (nodes_.empty()) return;
    alignas(64) T ix[kRayLanes], iy[kRayLanes], iz[kRayLanes], limit[kRayLanes];
    for (int l = 0; l < kRayLanes; ++l) {
        ix[l] = T(1) / rays.dx[l];
        iy[l] = T(1) / rays.dy[l];
        iz[l] = T(1) / rays.dz[l];
        limit[l] = t_max[l] * kBoxSlack<T>;
    }
    int first = 0;  // the first active lane's direction orders the children
    while (first < kRayLanes && !active[first]) ++first;
    if (first == kRayLanes) return;
    const T dir[3] = {rays.dx[first], rays.dy[first], rays.dz[first]};
    alignas(64) LaneInt<T> mask[kRayLanes], hit[kRayLanes];
    for (int l = 0; l < kRayLanes; ++l) mask[l] = active[l] ? 1 : 0;
    LazyTriangleRays<T> lazy(rays);
    uint32_t stack[128];
    int top = 0;
    uint32_t current = 0;
    for (;;) {
        const Node& n = nodes_[current];
        if (hit_box_lanes(n.lo, n.hi, rays.ox, rays.oy, rays.oz, ix, iy, iz, limit, mask, hit)) {
            if (n.count > 0) {
                for (int l = 0; l < kRayLanes; ++l) {
                    if (!hit[l]) continue;
                    const TriangleRay<T>& tri_ray = lazy.get(l);
                    for (uint32_t i = n.offset; i < n.offset + n.count; ++i) {
                        const auto& tri = triangles_[i];
                        T t, u, v;
                        if (intersect_triangle(tri_ray, tri.p0, tri.p1, tri.p2, limit[l], t, u,
                                               v) &&
                            hit_wins(t, tri, found[l], t_max[l], index[l], triangles_)) {
                            t_max[l] = t;
                            limit[l] = t * kBoxSlack<T>;
                            index[l] = i;
                            b1[l] = u;
                            b2[l] = v;
                            found[l] = true;
                        }
                    }
                }
                if (top == 0) break;
                current = stack[--top];
            } else if (dir[n.axis] < T(0)) {
                stack[top++] = current + 1;
                current = n.offset;
            } else {
                stack[top++] = n.offset;
                current = current + 1;
            }
        } else {
            if (top == 0) break;
            current = stack[--top];
        }
    }
}

template <typename T>
void Bvh<T>::any_lanes(const RayLanes<T>& rays, const bool* pending, const T* t_max,
                       const uint32_t* skip, bool* occluded) const {
    if (nodes_.empty()) return;
    alignas(64) T ix[kRayLanes], iy[kRayLanes], iz[kRayLanes], limit[kRayLanes];
    alignas(64) LaneInt<T> left[kRayLanes], hit[kRayLanes];  // left: lanes still unoccluded
    LazyTriangleRays<T> lazy(rays);
    int count = 0;
    for (int l = 0; l < kRayLanes; ++l) {
        ix[l] = T(1) / rays.dx[l];
        iy[l] = T(1) / rays.dy[l];
        iz[l] = T(1) / rays.dz[l];
        limit[l] = t_max[l];
        left[l] = pending[l] ? 1 : 0;
        count += pending[l] ? 1 : 0;
    }
    uint32_t stack[128];
    int top = 0;
    uint32_t current = 0;
    while (count > 0) {
        const Node& n = nodes_[current];
        if (hit_box_lanes(n.lo, n.hi, rays.ox, rays.oy, rays.oz, ix, iy, iz, limit, left, hit)) {
            if (n.count > 0) {
                for (int l = 0; l < kRayLanes; ++l) {
                    if (!hit[l]) continue;
                    const TriangleRay<T>& tri_ray = lazy.get(l);
                    for (uint32_t i = n.offset; i < n.offset + n.count; ++i) {
                        if (i == skip[l]) continue;
                        const auto& tri = triangles_[i];
                        T t, u, v;
                        if (intersect_triangle(tri_ray, tri.p0, tri.p1, tri.p2, t_max[l], t, u,
                                               v)) {
                            occluded[l] = true;
                            left[l] = 0;
                            --count;
                            break;
                        }
                    }
                }
                if (top == 0) break;
                current = stack[--top];
            } else {
                stack[top++] = n.offset;
                current = current + 1;
            }
        } else {
            if (top == 0) break;
            current = stack[--top];
        }
    }
    for (int l = 0; l < kRayLanes; ++l)
        if (pending[l] && left[l]) occluded[l] = false;
}

template class Bvh<float>;
template class Bvh<double>;

}  // namespace shadeval
