// The ray queries and the shading of tracer.h for kLanes rays at once (structure of arrays,
// branches turned into selects), so that the compiler runs several rays per SIMD instruction.
// Every lane computes exactly what the scalar function computes for its ray, the same
// operations in the same order (-ffp-contract=off), so the image is the scalar one bit for bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include <glm/geometric.hpp>

#include "reference/detail/geometry.h"
#include "reference/detail/hit.h"
#include "reference/detail/intersect.h"
#include "reference/detail/object_bvh.h"
#include "reference/detail/prepared.h"
#include "reference/detail/primary_cull.h"
#include "reference/detail/shading.h"
#include "reference/detail/tracer.h"
#include "reference/render.h"

namespace shadeval::detail {

// A batch's shadow rays use the light's object grid (Prepared::object_grids) when their
// origins lie on this many objects or more: 2, any batch not wholly on one object (measured
// on the scale sweep's crowds: 2, 3 and 5 gave 0.0132, 0.0133 and 0.0151 s at 10^4 objects).
inline constexpr int kGridMinObjects = 2;
// Batches on one object: see LaneTracer::walks_go_deep.
inline constexpr uint32_t kVisitsPerWalk = 1;
inline constexpr uint32_t kResampleWalks = 8;
inline constexpr uint32_t kWalkWindow = 64;

template <typename T>
class LaneTracer : public Tracer<T> {
  public:
    using V = vec3t<T>;
    using Tracer<T>::Tracer;

    // sample() for up to kLanes positions at once: the primary rays and their hits in lanes,
    // then the shading in lanes too where they all hit one object (shade_lanes), else one
    // lane at a time with the shadow rays in lanes (shade_mixed). Lane l's results are exactly
    // sample(x[l], y[l]): out[l], aux[l] and bits + l * shadow_channels.
    void sample_lanes(int n, const double* x, const double* y, const Candidates& cand,
                      SampleAux* aux, uint32_t* bits, Occluder* last, uint64_t& shadow_rays,
                      dvec3* out) const {
        double px[kLanes], py[kLanes];
        for (int l = 0; l < kLanes; ++l) {  // unused lanes repeat lane 0
            px[l] = x[l < n ? l : 0];
            py[l] = y[l < n ? l : 0];
        }
        CameraRays::Lanes w;
        camera_.eye_relative(px, py, w);
        RayLanes<T> rays;
        for (int l = 0; l < kLanes; ++l) {
            rays.ox[l] = T(w.ox[l]);
            rays.oy[l] = T(w.oy[l]);
            rays.oz[l] = T(w.oz[l]);
            rays.dx[l] = T(w.dx[l]);
            rays.dy[l] = T(w.dy[l]);
            rays.dz[l] = T(w.dz[l]);
        }
        HitLanes<T> hits;
        closest_lanes(n, rays, cand, hits);
        bool one_object = hits.object[0] != typename HitLanes<T>::I(kNoObject);
        for (int l = 1; l < n; ++l) one_object = one_object && hits.object[l] == hits.object[0];
        if (one_object) {  // the common case inside an object: shaded in lanes as well
            shade_lanes(n, rays, hits, aux, bits, last, shadow_rays, out);
            return;
        }
        // Across a silhouette: one lane at a time, but the shadow rays in lanes.
        shade_mixed(n, rays, hits, aux, bits, last, shadow_rays, out);
    }

  private:
    using Tracer<T>::scene_;
    using Tracer<T>::prep_;
    using Tracer<T>::camera_;
    using Tracer<T>::clear_bits;
    using Tracer<T>::shade;
    using Tracer<T>::hit_point;
    using Tracer<T>::surface_normal;
    using Tracer<T>::surface;
    using Tracer<T>::light_direction;
    using Tracer<T>::light_term;
    using Surface = typename Tracer<T>::Surface;

    // closest() for kLanes rays at once. Every lane computes exactly what closest() computes
    // for its ray (the same operations in the same order; -ffp-contract=off), with the
    // branches turned into selects so that the loops over lanes vectorise. The order in which
    // the primitives are tried does not matter: the winner is the least (t, object) pair.
    // Lanes n and up repeat lane 0's ray (and get its hit).
    void closest_lanes(int n, const RayLanes<T>& rays, const Candidates& cand,
                       HitLanes<T>& out) const {
        using I = typename HitLanes<T>::I;
        constexpr T inf = std::numeric_limits<T>::infinity();
        for (int l = 0; l < kLanes; ++l) {
            out.t[l] = inf;
            out.object[l] = I(kNoObject);
            out.kind[l] = I(HitKind::None);
            out.prim[l] = out.axis[l] = 0;
        }
        // Nearest t > 0; on equal t the object listed first wins (better(), branch-free).
        auto better_lane = [&](T t, I object, int l) {
            return (t > T(0)) & (t < inf) &
                   ((t < out.t[l]) | ((t == out.t[l]) & (object < out.object[l])));
        };
        if (cand.bvh) {  // the lanes through the BVH together; unused lanes copy lane 0
            bool active[kLanes], found[kLanes];
            alignas(64) T t_max[kLanes], b1[kLanes], b2[kLanes];
            uint32_t index[kLanes];
            for (int l = 0; l < kLanes; ++l) {
                active[l] = l < n;
                t_max[l] = inf;
            }
            if (prep_.primary_grid.empty())
                prep_.bvh.closest_lanes(rays, active, t_max, index, b1, b2, found);
            else
                prep_.primary_grid.closest_lanes(prep_.bvh, rays, active, t_max, index, b1, b2,
                                                 found);
            for (int l = 0; l < kLanes; ++l) {
                const int from = l < n ? l : 0;
                if (!found[from]) continue;
                out.t[l] = t_max[from];
                out.object[l] = I(prep_.bvh.triangles().id(index[from]).object);
                out.kind[l] = I(HitKind::Triangle);
                out.prim[l] = I(index[from]);
                out.b1[l] = b1[from];
                out.b2[l] = b2[from];
            }
        }
        auto sphere = [&](uint32_t i, unsigned groups) {
            const auto& s = prep_.spheres[i];
            SphereSetupLanes<T> pre;
            const unsigned live = sphere_setup_lanes(rays, lane_form(s), pre, groups);
            if (live == 0) return;
            const I object = I(s.object);
            for_live_lanes<T>(live, [&](int l) {  // the crossings, then t0 > 0 ? t0 : t1
                T t0, t1;
                const bool roots =
                    sphere_finish_lane(pre.b[l], pre.c[l], pre.disc[l], t0, t1) & (pre.may[l] != 0);
                const T t = t0 > T(0) ? t0 : t1;
                const bool hit = roots & better_lane(t, object, l);
                out.t[l] = hit ? t : out.t[l];
                out.object[l] = hit ? object : out.object[l];
                out.kind[l] = hit ? I(HitKind::Sphere) : out.kind[l];
                out.prim[l] = hit ? I(i) : out.prim[l];
            });
        };
        InverseLanes<T> inverse;
        auto box = [&](uint32_t i, unsigned groups) {
            const auto& bx = prep_.boxes[i];
            alignas(64) I missed[kLanes];
            unsigned live = box_bound_live_groups(rays, bx, missed, groups);
            if (live == 0) return;
            live = box_slab_live_groups(rays, inverse.of(rays), bx, out.t, missed, live);
            if (live == 0) return;
            const I object = I(bx.object);
            for_live_lanes<T>(live, [&](int l) {  // the crossings, then entering ? near : far
                T tn, tf;
                I an, af;
                const bool span = intersect_lane(rays, l, bx, tn, tf, an, af);
                const bool entering = tn > T(0);
                const T t = entering ? tn : tf;
                const bool hit = (missed[l] == 0) & span & better_lane(t, object, l);
                out.t[l] = hit ? t : out.t[l];
                out.object[l] = hit ? object : out.object[l];
                out.kind[l] = hit ? I(HitKind::Box) : out.kind[l];
                out.prim[l] = hit ? I(i) : out.prim[l];
                out.axis[l] = hit ? (entering ? an : af) : out.axis[l];
            });
        };
        // Each candidate for the groups of lanes that may hit it (all when not recorded). A
        // block's lists (nearest first, with near depths) skip the groups whose lanes all hit
        // nearer than the entry can be hit, and end where every group does: a view low over a
        // crowd, or into a cube of spheres, then stops after the first few rows. (Testing the
        // planes first, for the lanes on the ground, measured no better.)
        constexpr unsigned kAll = kAllGroups<T>;
        const bool by_group = cand.sphere_groups.size() == cand.spheres.size() &&
                              cand.box_groups.size() == cand.boxes.size();
        // One list, each entry for its groups less those whose lanes all hit nearer than it.
        auto each = [&](const std::vector<uint32_t>& list, const std::vector<uint8_t>& groups,
                        const float* near, auto&& test) {
            for (size_t k = 0; k < list.size(); ++k) {
                unsigned skip = 0;
                for (int g = 0; near && g < kLaneGroups<T>; ++g) {
                    I all = 1;
                    for (int l = g * kLaneGroup<T>; l < (g + 1) * kLaneGroup<T>; ++l)
                        all &= I(T(near[list[k]]) > out.t[l]);
                    skip |= unsigned(all != 0) << g;
                }
                if (skip == kAll) break;
                const unsigned g = (by_group ? groups[k] : kAll) & ~skip;
                if (g) test(list[k], g);
            }
        };
        each(cand.spheres, cand.sphere_groups, cand.sphere_near, sphere);
        for (uint32_t i = 0; i < prep_.planes.size(); ++i) {
            const auto& p = prep_.planes[i];
            const PlaneLane<T> pl = lane_form(p);
            const I object = I(p.object);
            for (int l = 0; l < kLanes; ++l) {
                T t;
                const bool crosses = intersect_lane(rays, l, pl, t);
                const bool hit = crosses & better_lane(t, object, l);
                out.t[l] = hit ? t : out.t[l];
                out.object[l] = hit ? object : out.object[l];
                out.kind[l] = hit ? I(HitKind::Plane) : out.kind[l];
                out.prim[l] = hit ? I(i) : out.prim[l];
            }
        }
        each(cand.boxes, cand.box_groups, cand.box_near, box);
        if (cand.objects) {  // the spheres and boxes in their BVH, each lane up to its best t
            alignas(64) T limit[kLanes];
            alignas(64) I all[kLanes];
            for (int l = 0; l < kLanes; ++l) {
                limit[l] = out.t[l] * kBoxSlack<T>;
                all[l] = 1;  // lanes n and up repeat lane 0: the same walk
            }
            walk_lanes(prep_.objects, rays, limit, all, true,
                       [&](const typename ObjectBvh<T>::Item& it, unsigned) {
                           it.kind == HitKind::Sphere ? sphere(it.index, kAll)
                                                      : box(it.index, kAll);
                           for (int l = 0; l < kLanes; ++l) limit[l] = out.t[l] * kBoxSlack<T>;
                           return false;
                       });
        }
    }

    // occluded() for the lanes with pending[l], lane l's shadow ray starting on the object
    // at.object[l] (whose crossing at P it ignores): each sphere, plane and box tested for all
    // lanes at once (branch-free, the same operations as occluded()), the shadow cache's
    // primitive first, until every lane is occluded; then the BVH once for the lanes left.
    // A directional light's rays test only what their origins' rectangle in its frame can
    // reach (LightCull: per primitive, and per node of the object BVH). out[l] is set for the
    // pending lanes.
    void occluded_lanes(size_t light, const RayLanes<T>& rays, const T* t_max,
                        const HitLanes<T>& at, const bool* pending, Occluder& last,
                        bool* out) const {
        using I = LaneInt<T>;
        // The pending origins in the light's frame (LightCull), widened for their rounding.
        const LightCull& cull = prep_.light_cull[light];
        ShadowBound from{kHuge, -kHuge, kHuge, -kHuge, kHuge};
        ShadowBound group_from[kLaneGroups<T>];
        // Each group's pending origins (kLaneGroup lanes), then their union, both widened by one
        // margin: a primitive is tested only for the groups whose origins it can shadow, a node
        // of the object BVH when the union's can. Only where a walk needs them: the shadow
        // cache's primitive and the object grid's lanes are tested without them (a filter that
        // changes no answer), and most of a crowd's batches need nothing else.
        bool bounds = false;
        auto bound_origins = [&] {
            if (bounds || !cull.enabled) return;
            bounds = true;
            double size = 0.0;
            for (int g = 0; g < kLaneGroups<T>; ++g) {
                ShadowBound& f = group_from[g];
                f = {kHuge, -kHuge, kHuge, -kHuge, kHuge};
                for (int l = g * kLaneGroup<T>; l < (g + 1) * kLaneGroup<T>; ++l) {
                    if (!pending[l]) continue;
                    const dvec3 o(rays.ox[l], rays.oy[l], rays.oz[l]);
                    const double pa = glm::dot(o, cull.a), pb = glm::dot(o, cull.b);
                    f.a0 = std::min(f.a0, pa);
                    f.a1 = std::max(f.a1, pa);
                    f.b0 = std::min(f.b0, pb);
                    f.b1 = std::max(f.b1, pb);
                    f.far = std::min(f.far, glm::dot(o, cull.d));  // the nearest start
                    size = std::max(size, std::abs(o.x) + std::abs(o.y) + std::abs(o.z));
                }
                from = {std::min(from.a0, f.a0), std::max(from.a1, f.a1), std::min(from.b0, f.b0),
                        std::max(from.b1, f.b1), std::min(from.far, f.far)};
            }
            const double m = 1e-6 * size;
            auto widen = [m](const ShadowBound& b) {
                return ShadowBound{b.a0 - m, b.a1 + m, b.b0 - m, b.b1 + m, b.far - m};
            };
            from = widen(from);
            for (ShadowBound& f : group_from) f = widen(f);
        };
        // False when no pending shadow ray can meet the primitive bounded by `b`.
        auto reachable = [&](const ShadowBound& b) {  // branch-free: hard to predict
            return (b.a0 <= from.a1) & (from.a0 <= b.a1) & (b.b0 <= from.b1) & (from.b0 <= b.b1) &
                   (from.far <= b.far);
        };
        // The groups of lanes whose pending origins it can shadow (0: none).
        auto reachable_groups = [&](const ShadowBound& b) {
            unsigned groups = 0;
            for (int g = 0; g < kLaneGroups<T>; ++g) {
                const ShadowBound& f = group_from[g];
                const bool meets = (b.a0 <= f.a1) & (f.a0 <= b.a1) & (b.b0 <= f.b1) &
                                   (f.b0 <= b.b1) & (f.far <= b.far);
                groups |= unsigned(meets) << g;
            }
            return groups;
        };
        alignas(64) I left[kLanes], occ[kLanes];
        int count = 0;
        for (int l = 0; l < kLanes; ++l) {
            left[l] = pending[l] ? 1 : 0;
            count += pending[l] ? 1 : 0;
            if (pending[l]) out[l] = false;
        }
        auto counts = [&](T t, int l) { return (t > T(0)) & (t < t_max[l]); };
        // The lanes newly occluded by `occ`; true when there were any.
        auto settle = [&]() {
            I any = 0;
            for (int l = 0; l < kLanes; ++l) any |= occ[l];
            if (any == 0) return false;
            for (int l = 0; l < kLanes; ++l)
                if (occ[l]) {
                    out[l] = true;
                    left[l] = 0;
                    --count;
                }
            return true;
        };
        // `groups`: the groups of lanes that may meet the primitive (a BVH leaf's).
        constexpr unsigned kAll = kAllGroups<T>;
        auto sphere = [&](uint32_t i, unsigned groups) {
            if (bounds) groups &= reachable_groups(cull.spheres[i]);
            if (groups == 0) return false;
            const auto& s = prep_.spheres[i];
            const I object = I(s.object);
            const SphereLane<T> sl = lane_form(s);
            // A lane leaving its own sphere is decided by the far crossing
            // (sphere_far_crossing_from), not by the roots (whose discriminant a grazing ray
            // can round below 0): its group stays live whatever the set-up says.
            alignas(64) I own_lane[kLanes];
            for (int l = 0; l < kLanes; ++l) own_lane[l] = at.object[l] == object ? 1 : 0;
            SphereSetupLanes<T> pre;
            const unsigned live =
                (sphere_setup_lanes(rays, sl, pre, groups) | live_groups<T>(own_lane)) & groups;
            if (live == 0) return false;
            for (int l = 0; l < kLanes; ++l) occ[l] = 0;
            for_live_lanes<T>(live, [&](int l) {
                const bool own = own_lane[l] != 0, other = !own;
                T t0, t1;
                const bool roots =
                    sphere_finish_lane(pre.b[l], pre.c[l], pre.disc[l], t0, t1) & (pre.may[l] != 0);
                // sphere_far_crossing_from, in the same operations as glm::dot.
                const T far =
                    T(-2) *
                    (((rays.ox[l] - sl.cx) * rays.dx[l] + (rays.oy[l] - sl.cy) * rays.dy[l]) +
                     (rays.oz[l] - sl.cz) * rays.dz[l]);
                const bool blocks =
                    (own & counts(far, l)) | (other & roots & (counts(t0, l) | counts(t1, l)));
                occ[l] = I(blocks) & left[l];
            });
            return settle();
        };
        auto plane = [&](uint32_t i) {
            const auto& p = prep_.planes[i];
            const I object = I(p.object);
            const PlaneLane<T> pl = lane_form(p);
            for (int l = 0; l < kLanes; ++l) {
                T t;
                const bool crosses = intersect_lane(rays, l, pl, t);
                const bool other = at.object[l] != object;  // a plane's only crossing is at P
                occ[l] = I(other & crosses & counts(t, l)) & left[l];
            }
            return settle();
        };
        auto box = [&](uint32_t i, unsigned groups) {
            if (bounds) groups &= reachable_groups(cull.boxes[i]);
            if (groups == 0) return false;
            const auto& b = prep_.boxes[i];
            alignas(64) I missed[kLanes];
            const unsigned live = box_left_behind_live_groups(
                rays, b, missed, box_bound_live_groups(rays, b, missed, groups));
            if (live == 0) return false;
            const I object = I(b.object);
            for (int l = 0; l < kLanes; ++l) occ[l] = 0;
            for_live_lanes<T>(live, [&](int l) {
                const bool own = at.object[l] == object, other = !own;
                T tn, tf;
                I an, af;
                const bool span = intersect_lane(rays, l, b, tn, tf, an, af);
                const bool blocks = (own & counts(far_root_from_zero(tn, tf), l)) |
                                    (other & (counts(tn, l) | counts(tf, l)));
                occ[l] = I((missed[l] == 0) & span & blocks) & left[l];
            });
            return settle();
        };
        auto test = [&](HitKind kind, uint32_t i, unsigned groups) {
            switch (kind) {
                case HitKind::Sphere:
                    return sphere(i, groups);
                case HitKind::Plane:
                    return plane(i);
                case HitKind::Box:
                    return box(i, groups);
                case HitKind::Triangle:
                case HitKind::None:
                    break;
            }
            return false;
        };
        const Occluder cached = last;
        bool coherent = false;  // a batch on one object, with the light's object grid
        if (count == 0) return;
        if (test(cached.kind, cached.index, kAll) && count == 0) return;
        auto each = [&](HitKind kind, size_t n) {
            for (uint32_t i = 0; i < n && count > 0; ++i)
                if (!(cached.kind == kind && cached.index == i) && test(kind, i, kAll))
                    last.cache(kind, i);
        };
        if (prep_.objects.empty()) {
            bound_origins();
            each(HitKind::Sphere, prep_.spheres.size());
            each(HitKind::Plane, prep_.planes.size());
            each(HitKind::Box, prep_.boxes.size());
        } else if (!prep_.object_grids[light].empty() &&
                   (incoherent(at, left) || ((coherent = true), walks_go_deep(last))) &&
                   grid_objects(prep_.object_grids[light], rays, t_max, at, left, count, cached,
                                last, out)) {
            each(HitKind::Plane, prep_.planes.size());
        } else {  // the spheres and boxes in their BVH, for the lanes still left
            bound_origins();
            uint32_t visits = 0;
            auto visit = [&](const auto& it, unsigned groups) {
                visits += uint32_t(coherent);
                if (!(cached.kind == it.kind && cached.index == it.index) &&
                    test(it.kind, it.index, groups))
                    last.cache(it.kind, it.index);
                return count == 0;
            };
            if (cull.enabled)  // a directional light: the nodes its rays can reach, in its frame
                walk_nodes(
                    prep_.objects, [&](uint32_t node) { return reachable(cull.nodes[node]); },
                    [&](const auto& it) { return visit(it, kAll); });
            else  // the groups with a lane that met the leaf's box
                walk_lanes(prep_.objects, rays, t_max, left, false, visit);
            if (coherent) record_walk(last, visits);
            each(HitKind::Plane, prep_.planes.size());
        }
        if (count == 0 || prep_.bvh.empty()) return;
        bound_origins();
        if (cull.enabled && !reachable(cull.triangles)) return;
        bool unoccluded[kLanes];
        uint32_t skip[kLanes];
        for (int l = 0; l < kLanes; ++l) {
            unoccluded[l] = left[l] != 0;
            skip[l] = HitKind(at.kind[l]) == HitKind::Triangle ? uint32_t(at.prim[l]) : UINT32_MAX;
        }
        const TriangleGrid<T>& grid = prep_.light_grids[light];
        if (grid.empty())
            prep_.bvh.any_lanes(rays, unoccluded, t_max, skip, out);
        else
            grid.any_lanes(prep_.bvh, rays, unoccluded, t_max, skip, out);
    }

    // Whether a batch whose lanes start on one object takes the light's object grid rather than
    // a walk of the object BVH: while this thread's recent such walks for the light visited
    // more than kVisitsPerWalk spheres or boxes on average. A walk that stops near the root
    // (shadow rays from open ground) costs less than sixteen cells; one that goes down to the
    // leaves costs more. Every kResampleWalks-th such batch walks anyway, so that the average
    // follows the image.
    static bool walks_go_deep(Occluder& w) {
        if (!(w.visits > kVisitsPerWalk * w.walks)) return false;
        if (++w.since_walk < kResampleWalks) return true;
        w.since_walk = 0;
        return false;
    }
    static void record_walk(Occluder& w, uint32_t visits) {
        w.walks += 1;
        w.visits += visits;
        if (w.walks >= kWalkWindow) w.walks /= 2, w.visits /= 2;
    }

    // Whether the lanes left start on kGridMinObjects or more objects: then their walks share
    // few nodes, and one grid cell per lane costs less than the walk.
    static bool incoherent(const HitLanes<T>& at, const LaneInt<T>* left) {
        using I = LaneInt<T>;
        I seen[kLanes];
        int n = 0;
        for (int l = 0; l < kLanes; ++l) {
            if (!left[l]) continue;
            const I o = I(at.object[l]);
            bool known = false;
            for (int k = 0; k < n; ++k) known = known || seen[k] == o;
            if (!known && (seen[n++] = o, n >= kGridMinObjects)) return true;
        }
        return false;
    }

    // occluded_lanes' spheres and boxes through the light's object grid: each lane left tests
    // the objects of its origin's cell (and the face's everywhere list) that come nearer to
    // the light than it, one ray at a time with occluded()'s tests, until one blocks it. The
    // grid holds every object the ray can meet (triangle_grid.h), so this is the walk's
    // answer. False, with nothing changed, when the grid cannot answer some lane (an origin
    // beyond its query limit): then the BVH walk answers them all.
    bool grid_objects(const TriangleGrid<T>& grid, const RayLanes<T>& rays, const T* t_max,
                      const HitLanes<T>& at, LaneInt<T>* left, int& count, const Occluder& cached,
                      Occluder& last, bool* out) const {
        // In stages over the lanes, each prefetching what the next reads (for a large grid,
        // TriangleGrid::prefetches): the cells' offsets, their first entries, their objects;
        // then the scans.
        const bool prefetch = grid.prefetches();
        using Span = typename TriangleGrid<T>::Span;
        Span spans[kLanes];
        {
            typename TriangleGrid<T>::Cell cells[kLanes];
            if (!grid.shadow_cells(rays, left, cells)) return false;
            for (int l = 0; l < kLanes; ++l)
                if (left[l]) {
                    spans[l] = TriangleGrid<T>::span_at(cells[l]);
                    if (prefetch) __builtin_prefetch(spans[l].cell);
                }
        }
        const auto nspheres = uint32_t(prep_.spheres.size());
        for (int l = 0; l < kLanes; ++l) {
            if (!prefetch || !left[l] || spans[l].cell == spans[l].cell_end) continue;
            const uint32_t k = spans[l].cell->triangle;
            if (k < nspheres)
                __builtin_prefetch(&prep_.spheres[k]);
            else
                __builtin_prefetch(&prep_.boxes[k - nspheres]);
        }
        for (int l = 0; l < kLanes; ++l) {
            if (!left[l]) continue;
            const Ray<T> ray = rays.ray(l);
            const auto from = uint32_t(at.object[l]);
            auto blocks = [&](uint32_t k) {  // occluded()'s sphere and box tests
                return k < nspheres ? this->sphere_blocks(k, ray, t_max[l], from)
                                    : this->box_blocks(k - nspheres, ray, t_max[l], from);
            };
            auto is_cached = [&](uint32_t k) {
                return k < nspheres ? cached.kind == HitKind::Sphere && cached.index == k
                                    : cached.kind == HitKind::Box && cached.index == k - nspheres;
            };
            const Span& sp = spans[l];
            auto scan = [&](const auto* e, const auto* end) {
                for (; e != end && double(e->key) <= sp.key; ++e)
                    if (!is_cached(e->triangle) && blocks(e->triangle)) {
                        if (e->triangle < nspheres)
                            last.cache(HitKind::Sphere, e->triangle);
                        else
                            last.cache(HitKind::Box, e->triangle - nspheres);
                        return true;
                    }
                return false;
            };
            if (scan(sp.cell, sp.cell_end) || scan(sp.all, sp.all_end)) {
                out[l] = true;
                left[l] = 0;
                --count;
            }
        }
        return true;
    }

    // shade() for lanes 0..n-1 that hit different objects (or nothing): each lane shaded by
    // shade()'s own steps (surface, light_direction, light_term, in its order), but the
    // shadow rays toward each light traced for all lanes at once (occluded_lanes, which
    // gives occluded()'s answers), as across a crowd's silhouettes most spans are.
    void shade_mixed(int n, const RayLanes<T>& rays, const HitLanes<T>& hits, SampleAux* aux,
                     uint32_t* bits, Occluder* last, uint64_t& shadow_rays, dvec3* out) const {
        using I = typename HitLanes<T>::I;
        const int nc = prep_.shadow_channels;
        Surface surf[kLanes];
        V color[kLanes];
        bool hit[kLanes];
        for (int l = 0; l < n; ++l) {
            clear_bits(bits + size_t(l) * size_t(nc));
            hit[l] = hits.object[l] != I(kNoObject);
            if (!hit[l]) {
                aux[l] = SampleAux{};
                continue;
            }
            surf[l] = surface(rays.ray(l), hits.hit(l), aux[l]);
            color[l] = surf[l].mat->ambient_term;
        }
        for (size_t i = 0; i < prep_.lights.size(); ++i) {
            const auto& light = prep_.lights[i];
            const uint32_t bit = 1u << (i % 32);
            RayLanes<T> shadow;
            alignas(64) T dist[kLanes];
            T ndl[kLanes];
            V to_light[kLanes];
            bool lit[kLanes], pending[kLanes], occluded[kLanes];
            for (int l = 0; l < kLanes; ++l) {
                lit[l] = pending[l] = false;
                V d(T(0));
                V p(T(0));
                dist[l] = T(0);
                if (l < n && hit[l] && light_direction(light, surf[l].p, d, dist[l])) {
                    p = surf[l].p;
                    ndl[l] = glm::dot(surf[l].n, d);
                    if (!(ndl[l] > T(0))) {  // no light reaches (or NaN N): as shade()
                        if (light.shadows) bits[size_t(l) * size_t(nc) + i / 32] |= bit;
                    } else {
                        lit[l] = true;
                        pending[l] = light.trace;
                        shadow_rays += light.trace ? 1 : 0;
                    }
                }
                to_light[l] = d;
                shadow.ox[l] = p.x, shadow.oy[l] = p.y, shadow.oz[l] = p.z;
                shadow.dx[l] = d.x, shadow.dy[l] = d.y, shadow.dz[l] = d.z;
            }
            if (light.trace) occluded_lanes(i, shadow, dist, hits, pending, last[i], occluded);
            for (int l = 0; l < n; ++l) {
                if (!lit[l]) continue;
                if (pending[l] && occluded[l]) {
                    bits[size_t(l) * size_t(nc) + i / 32] |= bit;
                    continue;
                }
                color[l] += light_term(surf[l], light, to_light[l], ndl[l], dist[l]);
            }
        }
        for (int l = 0; l < n; ++l) out[l] = hit[l] ? dvec3(color[l]) : scene_.background;
    }

    // shade() for lanes 0..n-1 that all hit one object (so one material): every lane computes
    // exactly what shade() computes, in the same order, with its branches turned into selects
    // where they vary by lane. Shadow rays go through occluded_lanes; pow() (fractional
    // exponents) and the triangles' P and N are computed one lane at a time.
    void shade_lanes(int n, const RayLanes<T>& rays, const HitLanes<T>& hits, SampleAux* aux,
                     uint32_t* bits, Occluder* last, uint64_t& shadow_rays, dvec3* out) const {
        constexpr T inf = std::numeric_limits<T>::infinity();
        const int nc = prep_.shadow_channels;
        std::fill(bits, bits + size_t(n) * size_t(nc), 0u);
        const uint32_t object = uint32_t(hits.object[0]);
        const HitKind kind = HitKind(hits.kind[0]);
        const bool flat = kind == HitKind::Triangle && !prep_.meshes[object].smooth;
        for (int l = 0; l < n; ++l) {
            aux[l].id = object;
            aux[l].face = flat ? prep_.bvh.triangles().id(uint32_t(hits.prim[l])).local : kNoObject;
        }

        // P and N (hit_point, surface_normal, then N turned toward the viewer).
        alignas(64) T px[kLanes], py[kLanes], pz[kLanes], nx[kLanes], ny[kLanes], nz[kLanes];
        if (kind == HitKind::Triangle) {  // gathers from the mesh: one lane at a time
            for (int l = 0; l < kLanes; ++l) {
                const Hit<T> h = hits.hit(l < n ? l : 0);
                const V p = hit_point(rays.ray(l), h), nrm = surface_normal(h, p);
                px[l] = p.x, py[l] = p.y, pz[l] = p.z;
                nx[l] = nrm.x, ny[l] = nrm.y, nz[l] = nrm.z;
            }
        } else {
            for (int l = 0; l < kLanes; ++l) {
                const T t = hits.t[l];
                px[l] = rays.ox[l] + t * rays.dx[l];
                py[l] = rays.oy[l] + t * rays.dy[l];
                pz[l] = rays.oz[l] + t * rays.dz[l];
            }
            const uint32_t prim = uint32_t(hits.prim[0]);
            if (kind == HitKind::Sphere) {
                const V c = prep_.spheres[prim].center;
                for (int l = 0; l < kLanes; ++l) {
                    const T sx = px[l] - c.x, sy = py[l] - c.y, sz = pz[l] - c.z;
                    const T inv = T(1) / std::sqrt(sx * sx + sy * sy + sz * sz);
                    nx[l] = sx * inv, ny[l] = sy * inv, nz[l] = sz * inv;
                }
            } else if (kind == HitKind::Plane) {
                const V pn = prep_.planes[prim].normal;
                for (int l = 0; l < kLanes; ++l) nx[l] = pn.x, ny[l] = pn.y, nz[l] = pn.z;
            } else {  // a box face: P snapped onto it, N its axis
                const auto& b = prep_.boxes[prim];
                T* pc[3] = {px, py, pz};
                T* nc3[3] = {nx, ny, nz};
                for (int a = 0; a < 3; ++a)
                    for (int l = 0; l < kLanes; ++l) {
                        const bool on = hits.axis[l] == a;
                        const T v = pc[a][l];
                        const T snapped =
                            std::abs(v - b.lo[a]) <= std::abs(v - b.hi[a]) ? b.lo[a] : b.hi[a];
                        pc[a][l] = on ? snapped : v;
                        nc3[a][l] = on ? T(1) : T(0);
                    }
            }
        }
        alignas(64) T vx[kLanes], vy[kLanes], vz[kLanes];
        for (int l = 0; l < kLanes; ++l) {
            const T dx = rays.dx[l], dy = rays.dy[l], dz = rays.dz[l];
            const bool away = nx[l] * dx + ny[l] * dy + nz[l] * dz > T(0);
            nx[l] = away ? -nx[l] : nx[l];
            ny[l] = away ? -ny[l] : ny[l];
            nz[l] = away ? -nz[l] : nz[l];
            vx[l] = prep_.orthographic ? prep_.view_dir.x : -dx;
            vy[l] = prep_.orthographic ? prep_.view_dir.y : -dy;
            vz[l] = prep_.orthographic ? prep_.view_dir.z : -dz;
        }

        const auto& mat = prep_.materials[size_t(prep_.object_material[object])];
        alignas(64) T cr[kLanes], cg[kLanes], cb[kLanes];
        for (int l = 0; l < kLanes; ++l)
            cr[l] = mat.ambient_term.x, cg[l] = mat.ambient_term.y, cb[l] = mat.ambient_term.z;
        for (size_t i = 0; i < prep_.lights.size(); ++i) {
            const auto& light = prep_.lights[i];
            alignas(64) T lx[kLanes], ly[kLanes], lz[kLanes], dist[kLanes], ndl[kLanes];
            alignas(64) LaneInt<T> valid[kLanes];
            if (light.directional) {
                for (int l = 0; l < kLanes; ++l) {
                    lx[l] = light.to_light.x, ly[l] = light.to_light.y, lz[l] = light.to_light.z;
                    dist[l] = inf;
                    valid[l] = 1;
                }
            } else {
                const V at = light.position;
                for (int l = 0; l < kLanes; ++l) {
                    const T tx = at.x - px[l], ty = at.y - py[l], tz = at.z - pz[l];
                    const T d = std::sqrt(tx * tx + ty * ty + tz * tz);
                    valid[l] = d > T(0) ? 1 : 0;  // else the light sits on the surface
                    lx[l] = tx / d, ly[l] = ty / d, lz[l] = tz / d;
                    dist[l] = d;
                }
            }
            bool lit[kLanes], attached[kLanes];
            for (int l = 0; l < kLanes; ++l) {
                ndl[l] = nx[l] * lx[l] + ny[l] * ly[l] + nz[l] * lz[l];
                attached[l] = valid[l] && !(ndl[l] > T(0));  // no light reaches (or NaN N)
                lit[l] = valid[l] && ndl[l] > T(0);
            }
            const uint32_t bit = 1u << (i % 32);
            if (light.shadows)
                for (int l = 0; l < n; ++l)
                    if (attached[l]) bits[size_t(l) * size_t(nc) + i / 32] |= bit;
            if (light.trace) {
                RayLanes<T> shadow;
                bool pending[kLanes], occluded[kLanes];
                for (int l = 0; l < kLanes; ++l) {
                    shadow.ox[l] = px[l], shadow.oy[l] = py[l], shadow.oz[l] = pz[l];
                    shadow.dx[l] = lx[l], shadow.dy[l] = ly[l], shadow.dz[l] = lz[l];
                    pending[l] = l < n && lit[l];
                    shadow_rays += pending[l] ? 1 : 0;
                }
                occluded_lanes(i, shadow, dist, hits, pending, last[i], occluded);
                for (int l = 0; l < n; ++l)
                    if (pending[l] && occluded[l]) {
                        bits[size_t(l) * size_t(nc) + i / 32] |= bit;
                        lit[l] = false;
                    }
            }
            // term = kd (N.L) C + ks W S, as shade() sums it. The branches that are the same
            // for every lane (model, material, light) stay outside the loops, so that the
            // loops vectorise.
            alignas(64) T spec[kLanes];
            if (mat.do_specular) {
                alignas(64) T cosine[kLanes];
                if (mat.specular == SpecularModel::Phong) {
                    for (int l = 0; l < kLanes; ++l)  // phong_cosine: R = 2 (N.L) N - L, R.V
                        cosine[l] = phong_cosine(V(nx[l], ny[l], nz[l]), V(lx[l], ly[l], lz[l]),
                                                 V(vx[l], vy[l], vz[l]), ndl[l]);
                } else if (light.constant_half) {
                    const V hv = light.half;
                    for (int l = 0; l < kLanes; ++l)
                        cosine[l] = nx[l] * hv.x + ny[l] * hv.y + nz[l] * hv.z;
                } else {
                    for (int l = 0; l < kLanes; ++l) {  // half_vector, then N.H
                        const T sx = lx[l] + vx[l], sy = ly[l] + vy[l], sz = lz[l] + vz[l];
                        const T len = std::sqrt(sx * sx + sy * sy + sz * sz);
                        const bool ok = len > T(0);
                        // Divided before the selects: a division in one arm only is not
                        // vectorised (it might trap).
                        const T qx = sx / len, qy = sy / len, qz = sz / len;
                        const T hx = ok ? qx : nx[l], hy = ok ? qy : ny[l], hz = ok ? qz : nz[l];
                        cosine[l] = nx[l] * hx + ny[l] * hy + nz[l] * hz;
                    }
                }
                if (mat.int_shininess >= 0) {  // integer_power, the same squarings per lane
                    alignas(64) T x[kLanes];
                    for (int l = 0; l < kLanes; ++l) {
                        x[l] = std::max(T(0), cosine[l]);
                        spec[l] = T(1);
                    }
                    for (unsigned e = unsigned(mat.int_shininess); e;) {
                        if (e & 1u)
                            for (int l = 0; l < kLanes; ++l) spec[l] *= x[l];
                        e >>= 1;
                        if (e)
                            for (int l = 0; l < kLanes; ++l) x[l] *= x[l];
                    }
                } else {
                    for (int l = 0; l < kLanes; ++l)
                        spec[l] = l < n ? specular_lobe(cosine[l], mat.shininess) : T(0);
                }
                const T ks = mat.ks, ior = mat.ior;
                if (!mat.do_fresnel)
                    for (int l = 0; l < kLanes; ++l) spec[l] = ks * T(1) * spec[l];
                else if (mat.fresnel == FresnelModel::Schlick)
                    for (int l = 0; l < kLanes; ++l)
                        spec[l] = ks * fresnel_schlick(ndl[l], ior) * spec[l];
                else if (mat.fresnel == FresnelModel::Exact)
                    for (int l = 0; l < kLanes; ++l)
                        spec[l] = ks * fresnel_exact(ndl[l], ior) * spec[l];
                else
                    for (int l = 0; l < kLanes; ++l) spec[l] = ks * T(1) * spec[l];
            }
            const V rad = light.radiance, c = mat.color;
            const T kd = mat.kd;
            const bool inverse_square = light.inverse_square, specular = mat.do_specular;
            for (int l = 0; l < kLanes; ++l) {
                const T d2 = dist[l] * dist[l];
                const T fr = rad.x / d2, fg = rad.y / d2, fb = rad.z / d2;  // (see half_vector)
                const T rr = inverse_square ? fr : rad.x, rg = inverse_square ? fg : rad.y,
                        rb = inverse_square ? fb : rad.z;
                const T diffuse = kd * ndl[l];
                T tr = diffuse * c.x, tg = diffuse * c.y, tb = diffuse * c.z;
                const T sp = specular ? spec[l] : T(0);
                tr = specular ? tr + sp : tr;
                tg = specular ? tg + sp : tg;
                tb = specular ? tb + sp : tb;
                cr[l] = lit[l] ? cr[l] + rr * tr : cr[l];
                cg[l] = lit[l] ? cg[l] + rg * tg : cg[l];
                cb[l] = lit[l] ? cb[l] + rb * tb : cb[l];
            }
        }
        for (int l = 0; l < n; ++l) out[l] = dvec3(V(cr[l], cg[l], cb[l]));
    }
};

}  // namespace shadeval::detail
