// Which bounded primitives a rectangle of pixels' primary rays can hit, decided once per
// span of pixels from the camera alone (POV-Ray's vista buffer, made exact), so that the
// closest-hit queries (detail/tracer.h, detail/lanes.h) test only those.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <glm/geometric.hpp>

#include "reference/detail/prepared.h"
#include "scene/scene.h"

namespace shadeval::detail {

// The bounded primitives a group of primary rays can hit (indices into Prepared's arrays, in
// increasing order, so the hit and its tie rule are exactly those of testing everything; a
// lanes batch's block lists give them nearest the eye first, since the lanes' answer, the
// least (t, object) pair, does not depend on the order).
// With the object BVH (Prepared::objects) the lists come from a walk of its nodes' rectangles;
// with culling off they stay empty and `objects` says the rays walk the BVH themselves.
// A lanes batch's lists (PrimaryCull::narrow_lanes) also say, per entry, which groups of its
// lanes (kLaneGroup, detail/intersect.h) may hit it (bit g: group g); empty: every group.
// A block's lists also point to each primitive's near depth (PrimaryCull::near_depth: no
// primary ray can hit it at a smaller t), so that the lanes stop at the first entry that lies
// beyond every lane's best hit; null elsewhere.
struct Candidates {
    std::vector<uint32_t> spheres, boxes;
    std::vector<uint8_t> sphere_groups, box_groups;
    const float *sphere_near = nullptr, *box_near = nullptr;  // by sphere, by box
    bool bvh = true;
    bool objects = false;
};

// Which bounded primitives the primary rays of a rectangle of pixels can hit, decided from
// the camera alone: POV-Ray's "vista buffer" idea, made exact. Each primitive gets a
// conservative rectangle on the image plane (perspective: in tan coordinates x/z, y/z of the
// camera frame; orthographic: in lengths along right and up), widened by 1e-6 relative, far
// above any rounding of a primary ray (float or double) or of the intersection tests; a
// primitive whose rectangle misses the pixels' rectangle cannot be hit by their rays, so the
// image is bit-identical to testing every primitive.
//
// With the object BVH the lists come from walking its nodes, each with the rectangle of its
// box (widened ten times more than a primitive's): a node's box holds its primitives'
// widened bounds, so its rectangle holds theirs, and a walk that skips the nodes whose
// rectangles miss the pixels' lists exactly the primitives a test of every one would list.
//
// The lanes' batches (blocks of B x B pixels) need no walk: the constructor sorts every
// sphere and box into the blocks its rectangle can meet, once (a crowd of 10^5 objects about
// 1.5 pixels wide: 43 entries per walk of a 16 x 4 tile, 4 per block; the primary loop went
// 13.3 -> 8.4 ms), unless that would pass kBlockBudget references. A block that more than
// kListAtMost rectangles meet gets no list: its batches walk the object BVH front to back.
template <typename T>
class PrimaryCull {
  public:
    // enabled = false: every primitive is a candidate (Skips::primary_culling off). block > 0:
    // also sort the primitives into blocks of block x block pixels (has_blocks, block_lanes).
    PrimaryCull(const Scene& scene, const Prepared<T>& prep, bool enabled, int block = 0)
        : enabled_(enabled),
          objects_bvh_(prep.objects),
          perspective_(scene.camera.type == CameraType::Perspective),
          f_(scene.camera.forward()),
          r_(scene.camera.right()),
          u_(scene.camera.true_up()),
          width_(scene.image.width),
          height_(scene.image.height),
          scale_(perspective_ ? std::tan(scene.camera.fov_y * (3.14159265358979323846 / 360.0))
                              : scene.camera.height / 2.0),
          aspect_(scene.image.aspect()) {
        for (const auto& s : prep.spheres)
            spheres_.push_back(sphere_rect(dvec3(s.center), double(s.radius)));
        for (const auto& b : prep.boxes) boxes_.push_back(box_rect(dvec3(b.lo), dvec3(b.hi)));
        has_objects_ = !prep.objects.empty();
        for (const auto& n : prep.objects.nodes) {
            const dvec3 lo(n.lo), hi(n.hi);
            const Rect r = box_rect(lo, hi);
            nodes_.push_back(perspective_
                                 ? tan_widen(r, 1e-5)  // ten times a primitive's
                                 : widen(r, 1e-5 * (glm::length(lo) + glm::length(hi) + 1.0)));
        }
        has_bvh_ = !prep.bvh.empty();
        if (has_bvh_) bvh_ = box_rect(dvec3(prep.bvh.nodes()[0].lo), dvec3(prep.bvh.nodes()[0].hi));
        if (enabled_ && block > 0) {
            // Each block lists its spheres and its boxes nearest the eye first (by the nearest
            // point of their bounding spheres): a batch's nearer hits then rule the later ones
            // out, and end the list once they lie beyond every lane's best hit (detail/lanes.h).
            for (const auto& sp : prep.spheres)
                sphere_near_.push_back(near_depth(dvec3(sp.center), double(sp.radius)));
            for (const auto& b : prep.boxes)
                box_near_.push_back(near_depth(dvec3(b.centre), double(b.radius)));
            auto nearest_first = [](const std::vector<float>& near) {
                std::vector<uint32_t> order(near.size());
                for (uint32_t i = 0; i < order.size(); ++i) order[i] = i;
                std::sort(order.begin(), order.end(),
                          [&](uint32_t a, uint32_t b) { return near[a] < near[b]; });
                return order;
            };
            sphere_order_ = nearest_first(sphere_near_);
            box_order_ = nearest_first(box_near_);
            make_blocks(block);
        }
    }

    // Primary rays through pixel coordinates x in [x0, x1], y in [y0, y1].
    void candidates(double x0, double x1, double y0, double y1, Candidates& out) const {
        const Rect pixels{plane_x(x0), plane_x(x1), plane_y(y1), plane_y(y0)};
        out.spheres.clear();
        out.boxes.clear();
        out.sphere_groups.clear();
        out.box_groups.clear();
        out.bvh = has_bvh_ && (!enabled_ || bvh_.overlaps(pixels));
        out.objects = has_objects_ && !enabled_;  // the rays walk the object BVH
        if (has_objects_) {
            if (enabled_)
                walk_nodes(
                    objects_bvh_, [&](uint32_t node) { return nodes_[node].overlaps(pixels); },
                    [&](const typename ObjectBvh<T>::Item& it) {
                        const bool sphere = it.kind == HitKind::Sphere;
                        if ((sphere ? spheres_ : boxes_)[it.index].overlaps(pixels))
                            (sphere ? out.spheres : out.boxes).push_back(it.index);
                        return false;
                    });
            return;
        }
        for (uint32_t i = 0; i < spheres_.size(); ++i)
            if (!enabled_ || spheres_[i].overlaps(pixels)) out.spheres.push_back(i);
        for (uint32_t i = 0; i < boxes_.size(); ++i)
            if (!enabled_ || boxes_[i].overlaps(pixels)) out.boxes.push_back(i);
    }

    // The candidates of one lanes batch, the samples (x[l], y[l]) for lanes l < n (lanes n and
    // up repeat lane 0), from those of a rectangle of pixels that holds them all (`wide`): an
    // entry stays when its primitive's rectangle meets the rectangle of some group's samples,
    // and records which groups' it meets. The entries a walk of the BVH would list for those
    // samples, in the same order, at the cost of a few rectangle tests per entry: a row of
    // blocks walks the BVH once and narrows its list for each block.
    void narrow_lanes(const Candidates& wide, int n, const double* x, const double* y,
                      Candidates& out) const {
        narrow({wide.spheres.data(), wide.spheres.data() + wide.spheres.size()},
               {wide.boxes.data(), wide.boxes.data() + wide.boxes.size()}, wide.bvh, wide.objects,
               n, x, y, out);
    }

    // Whether the primitives were sorted into blocks (culling on, and within kBlockBudget).
    bool has_blocks() const { return !sphere_blocks_.start.empty(); }
    // A block whose rectangle meets more primitives' than this walks the object BVH instead
    // (front to back, each lane up to its best hit): a list that long is a view into the
    // depth of a crowd (a camera low over it, or inside it), where testing every entry cost
    // several times the walk (a crowd of 10^5 seen from inside: 60 ms against 14 ms) before
    // the lists were sorted nearest first and cut at the lanes' best hits. Since then 48 ->
    // 192 (render loop, min of 5, 2 rounds): crowd of 10^5 from (60, 4, 60) -14 %, the cube
    // of 10^5 spheres -25 %, from (60, 15, 60) -5 %; 384 and 1024 gained no more.
    static constexpr uint32_t kListAtMost = 192;
    // How many blocks walk the object BVH rather than a list (kListAtMost; for tests).
    size_t walked_blocks() const { return size_t(std::count(walk_.begin(), walk_.end(), 1)); }

    // narrow_lanes for a batch whose samples all lie in block (bx, by) (pixel centres x in
    // [bx B, (bx + 1) B), y likewise), from the block's own lists instead of a walk of the
    // BVH: each list holds every primitive whose rectangle can meet the block's samples (and
    // a few more), in increasing order, so narrowing it gives exactly narrow_lanes' lists.
    void block_lanes(int bx, int by, int n, const double* x, const double* y,
                     Candidates& out) const {
        const size_t b = size_t(by) * size_t(blocks_x_) + size_t(bx);
        if (walk_[b])
            narrow({nullptr, nullptr}, {nullptr, nullptr}, has_bvh_, true, n, x, y, out);
        else {
            narrow(sphere_blocks_.of(b), box_blocks_.of(b), has_bvh_, false, n, x, y, out);
            out.sphere_near = sphere_near_.data();
            out.box_near = box_near_.data();
        }
    }

  private:
    struct Range {
        const uint32_t *begin, *end;
    };
    // Indices by block: block b's are items[start[b] .. start[b + 1]).
    struct BlockLists {
        std::vector<uint32_t> start, items;
        Range of(size_t b) const { return {items.data() + start[b], items.data() + start[b + 1]}; }
    };

    void narrow(Range spheres, Range boxes, bool bvh, bool objects, int n, const double* x,
                const double* y, Candidates& out) const {
        if (spheres.begin == spheres.end && boxes.begin == boxes.end) {
            // Nothing to narrow (a mesh's blocks, the ground's): only the BVH's flag, from the
            // samples' rectangle (plane_x rises and plane_y falls with x and y, rounding
            // included, so this is the groups' union below).
            out.spheres.clear();
            out.boxes.clear();
            out.sphere_groups.clear();
            out.box_groups.clear();
            out.objects = objects;
            double x0 = x[0], x1 = x[0], y0 = y[0], y1 = y[0];
            for (int l = 1; l < n; ++l) {
                x0 = std::min(x0, x[l]), x1 = std::max(x1, x[l]);
                y0 = std::min(y0, y[l]), y1 = std::max(y1, y[l]);
            }
            out.bvh = bvh && (!enabled_ ||
                              bvh_.overlaps({plane_x(x0), plane_x(x1), plane_y(y1), plane_y(y0)}));
            return;
        }
        constexpr int kGroups = kLaneGroups<T>, kGroup = kLaneGroup<T>;
        Rect group[kGroups], all = kNowhere;
        for (int g = 0; g < kGroups; ++g) {
            Rect r = kNowhere;
            for (int l = g * kGroup; l < (g + 1) * kGroup; ++l) {
                const int k = l < n ? l : 0;
                const double px = plane_x(x[k]), py = plane_y(y[k]);
                r = {std::min(r.x0, px), std::max(r.x1, px), std::min(r.y0, py),
                     std::max(r.y1, py)};
            }
            group[g] = r;
            all = {std::min(all.x0, r.x0), std::max(all.x1, r.x1), std::min(all.y0, r.y0),
                   std::max(all.y1, r.y1)};
        }
        out.spheres.clear();
        out.boxes.clear();
        out.sphere_groups.clear();
        out.box_groups.clear();
        out.sphere_near = out.box_near = nullptr;
        out.bvh = bvh && (!enabled_ || bvh_.overlaps(all));
        out.objects = objects;
        auto groups = [&](const Rect& r) {
            unsigned m = 0;
            for (int g = 0; g < kGroups; ++g) m |= unsigned(r.overlaps(group[g])) << g;
            return enabled_ ? m : (1u << kGroups) - 1u;
        };
        for (const uint32_t* i = spheres.begin; i < spheres.end; ++i)
            if (const unsigned m = groups(spheres_[*i])) {
                out.spheres.push_back(*i);
                out.sphere_groups.push_back(uint8_t(m));
            }
        for (const uint32_t* i = boxes.begin; i < boxes.end; ++i)
            if (const unsigned m = groups(boxes_[*i])) {
                out.boxes.push_back(*i);
                out.box_groups.push_back(uint8_t(m));
            }
    }

    struct Rect {
        double x0, x1, y0, y1;
        bool overlaps(const Rect& o) const {  // branch-free: often hard to predict
            return (x0 <= o.x1) & (o.x0 <= x1) & (y0 <= o.y1) & (o.y0 <= y1);
        }
    };
    static constexpr double kInf = std::numeric_limits<double>::infinity();
    static constexpr Rect kEverywhere{-kInf, kInf, -kInf, kInf};
    static constexpr Rect kNowhere{kInf, -kInf, kInf, -kInf};

    // Image-plane coordinates of pixel coordinates (the spec's xs, ys times tan or h/2).
    double plane_x(double x) const { return (2.0 * x / width_ - 1.0) * aspect_ * scale_; }
    double plane_y(double y) const { return (1.0 - 2.0 * y / height_) * scale_; }

    // A lower bound of the t at which a primary ray can meet the ball (centre c, radius r,
    // eye-relative): its distance from the eye (perspective) or from the image plane
    // (orthographic), less 1e-6 of its size (far more than the rounding of a hit's t), rounded
    // down to float.
    float near_depth(const dvec3& c, double r) const {
        const double d = (perspective_ ? glm::length(c) : glm::dot(c, f_)) - r;
        const double margin = 1e-6 * (glm::length(c) + r);
        return std::nextafter(float(d - margin), -std::numeric_limits<float>::infinity());
    }

    dvec3 camera_frame(const dvec3& p) const {
        return {glm::dot(p, r_), glm::dot(p, u_), glm::dot(p, f_)};
    }

    static Rect widen(Rect r, double by) {
        r.x0 -= by;
        r.x1 += by;
        r.y0 -= by;
        r.y1 += by;
        return r;
    }

    // Perspective: where on the image plane the part in front of the eye (camera-frame z > 0)
    // of what lies in the camera-frame box [lo, hi] can project, for a box that reaches the
    // eye plane or behind it (lo.z near 0 or below), where tangent planes and corner
    // projections do not bound it. Near z = 0 a point's x / z runs off to minus infinity when
    // its x can be negative, to plus infinity when it can be positive; otherwise x / z is
    // bounded by the box: at least lo.x / hi.z when x > 0 throughout, at most hi.x / hi.z
    // when x < 0 throughout; y likewise. `margin` (camera-frame length) covers the corners'
    // rounding: a coordinate within it of 0 counts as either sign. So an object beside or
    // below the eye, straddling its plane, covers a quarter of the plane that often misses
    // the image (a camera inside a crowd made every 4 x 4 block's list long), where it used
    // to cover it all.
    static Rect reaching_eye_plane_rect(const dvec3& lo, const dvec3& hi, double margin) {
        if (!(hi.z > -margin)) return kNowhere;  // wholly behind the eye
        const double z = hi.z + margin;
        Rect r;
        r.x0 = lo.x < margin ? -kInf : (lo.x - margin) / z;
        r.x1 = hi.x > -margin ? kInf : (hi.x + margin) / z;
        r.y0 = lo.y < margin ? -kInf : (lo.y - margin) / z;
        r.y1 = hi.y > -margin ? kInf : (hi.y + margin) / z;
        return tan_widen(r);
    }

    Rect sphere_rect(const dvec3& center, double radius) const {
        const dvec3 c = camera_frame(center);
        if (!perspective_) {
            if (c.z + radius < 0.0) return kNowhere;  // wholly behind the image plane
            return widen({c.x - radius, c.x + radius, c.y - radius, c.y + radius},
                         1e-6 * (glm::length(c) + radius));
        }
        if (c.z + radius * (1.0 + 1e-6) < 0.0) return kNowhere;  // behind the eye
        const double denom = c.z * c.z - radius * radius;
        if (!(c.z > 0.0) || !(denom > 1e-6 * c.z * c.z)) {  // reaching the eye plane
            const double margin = 1e-6 * (glm::length(c) + radius);
            const dvec3 r(radius * (1.0 + 1e-6));
            return reaching_eye_plane_rect(c - r, c + r, margin);
        }
        // The planes through the eye tangent to the sphere, in x and in y.
        Rect r;
        tangent_slopes(c.x, c.z, radius, r.x0, r.x1);
        tangent_slopes(c.y, c.z, radius, r.y0, r.y1);
        return tan_widen(r);
    }

    Rect box_rect(const dvec3& lo, const dvec3& hi) const {
        Rect r = kNowhere;
        bool behind = true, reaches_eye_plane = false;
        dvec3 frame_lo(kInf), frame_hi(-kInf);  // the corners' camera-frame bounds
        double size = 0.0;
        for (int i = 0; i < 8; ++i) {
            const dvec3 corner(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z);
            const dvec3 c = camera_frame(corner);
            behind = behind && c.z < 0.0;
            const double length = glm::length(c);
            frame_lo = glm::min(frame_lo, c);
            frame_hi = glm::max(frame_hi, c);
            size = std::max(size, length);
            double x = c.x, y = c.y;
            if (perspective_) {
                // A corner near or behind the eye plane: corner projections do not bound it.
                if (!(c.z > 1e-6 * length)) {
                    reaches_eye_plane = true;
                    continue;
                }
                x /= c.z;
                y /= c.z;
            }
            r.x0 = std::min(r.x0, x);
            r.x1 = std::max(r.x1, x);
            r.y0 = std::min(r.y0, y);
            r.y1 = std::max(r.y1, y);
        }
        if (behind) return kNowhere;  // every corner behind: the whole (convex) box is
        if (!perspective_) return widen(r, 1e-6 * (glm::length(lo) + glm::length(hi) + 1.0));
        // The box lies within its corners' camera-frame bounds (it is their convex hull).
        if (reaches_eye_plane) return reaching_eye_plane_rect(frame_lo, frame_hi, 1e-6 * size);
        return tan_widen(r);
    }

    // Each side moved out by `rad` radians at its own tan value v (d(angle) = d(tan) /
    // (1 + v^2)); an infinite side stays. A rectangle inside another stays inside it when
    // both are widened so (v - rad (1 + v^2) rises with v up to v = 1 / (2 rad)), so a node's
    // rectangle still holds its primitives'.
    static Rect tan_widen(const Rect& r, double rad = 1e-6) {
        auto by = [&](double v) { return std::isfinite(v) ? rad * (1.0 + v * v) : 0.0; };
        return {r.x0 - by(r.x0), r.x1 + by(r.x1), r.y0 - by(r.y0), r.y1 + by(r.y1)};
    }

    // The block lists' references stay within this many (else the walk of the BVH serves):
    // about 4 MB, enough for a crowd of a million small objects.
    static constexpr size_t kBlockBudget = size_t(1) << 20;

    // The blocks whose sample rectangles rectangle r can meet: those within 1e-3 pixel of it
    // by the inverses of plane_x and plane_y, whose rounding is some 1e-12 pixel. False when
    // there are none.
    bool block_span(const Rect& r, int block, int& bx0, int& bx1, int& by0, int& by1) const {
        if (!(r.x0 <= r.x1 && r.y0 <= r.y1)) return false;  // nowhere (or NaN: never overlaps)
        constexpr double kMargin = 1e-3;
        auto pixel_x = [&](double px) { return (px / (aspect_ * scale_) + 1.0) * width_ / 2.0; };
        auto pixel_y = [&](double py) { return (1.0 - py / scale_) * height_ / 2.0; };
        auto first = [&](double p, int count) {  // the first block whose last centre is >= p
            const double b = std::ceil((p - kMargin - block + 0.5) / block);
            return b >= double(count) ? count : b > 0.0 ? int(b) : 0;  // NaN: 0
        };
        auto last = [&](double p, int count) {  // the last block whose first centre is <= p
            const double b = std::floor((p + kMargin - 0.5) / block);
            return b < 0.0 ? -1 : b < double(count - 1) ? int(b) : count - 1;  // NaN: count - 1
        };
        bx0 = first(pixel_x(r.x0), blocks_x_);
        bx1 = last(pixel_x(r.x1), blocks_x_);
        by0 = first(pixel_y(r.y1), blocks_y_);  // plane y falls as pixel y grows
        by1 = last(pixel_y(r.y0), blocks_y_);
        return bx0 <= bx1 && by0 <= by1;
    }

    // Sorts the spheres and boxes into the blocks their rectangles meet, except the blocks
    // that meet more than kListAtMost (walked), unless the lists would take more than
    // kBlockBudget references. Each block's count comes from a difference array (four
    // updates per rectangle, whatever its size), and the fill steps over walked blocks, so
    // that objects wider than the image cost no more than their rows.
    void make_blocks(int block) {
        blocks_x_ = (int(width_) + block - 1) / block;
        blocks_y_ = (int(height_) + block - 1) / block;
        const size_t bx_n = size_t(blocks_x_), blocks = bx_n * size_t(blocks_y_);
        const size_t stride = bx_n + 1;  // the difference arrays' rows: one past the last block
        auto counts = [&](const std::vector<Rect>& rects) {
            std::vector<uint32_t> c(stride * (size_t(blocks_y_) + 1), 0);  // modular sums
            for (const Rect& r : rects) {
                int bx0, bx1, by0, by1;
                if (!block_span(r, block, bx0, bx1, by0, by1)) continue;
                c[size_t(by0) * stride + size_t(bx0)] += 1;
                c[size_t(by0) * stride + size_t(bx1) + 1] -= 1;
                c[size_t(by1 + 1) * stride + size_t(bx0)] -= 1;
                c[size_t(by1 + 1) * stride + size_t(bx1) + 1] += 1;
            }
            for (size_t y = 0; y < size_t(blocks_y_); ++y)
                for (size_t x = 0; x < bx_n; ++x) {
                    uint32_t& v = c[y * stride + x];
                    if (x > 0) v += c[y * stride + x - 1];
                    if (y > 0) v += c[(y - 1) * stride + x];
                    if (x > 0 && y > 0) v -= c[(y - 1) * stride + x - 1];
                }
            return c;
        };
        const std::vector<uint32_t> sphere_count = counts(spheres_), box_count = counts(boxes_);
        walk_.assign(blocks, 0);
        // Per row, the first listed block at or after each one (bx_n: none), for the fill.
        std::vector<uint32_t> next_listed(stride * size_t(blocks_y_));
        size_t total = 0;
        for (size_t y = 0; y < size_t(blocks_y_); ++y) {
            next_listed[y * stride + bx_n] = uint32_t(bx_n);
            for (size_t x = bx_n; x-- > 0;) {
                const size_t at = y * stride + x;
                const uint64_t n = uint64_t(sphere_count[at]) + box_count[at];
                walk_[y * bx_n + x] = has_objects_ && n > kListAtMost;
                if (!walk_[y * bx_n + x]) total += n;
                next_listed[at] = walk_[y * bx_n + x] ? next_listed[at + 1] : uint32_t(x);
            }
        }
        if (total > kBlockBudget) {
            walk_.clear();
            return;
        }
        auto fill = [&](const std::vector<Rect>& rects, const std::vector<uint32_t>& count,
                        const std::vector<uint32_t>* order, BlockLists& lists) {
            lists.start.assign(blocks + 1, 0);
            for (size_t b = 0; b < blocks; ++b) {
                const size_t at = (b / bx_n) * stride + b % bx_n;
                lists.start[b + 1] = lists.start[b] + (walk_[b] ? 0 : count[at]);
            }
            lists.items.resize(lists.start.back());
            std::vector<uint32_t> cursor(lists.start.begin(), lists.start.end() - 1);
            for (uint32_t k = 0; k < rects.size(); ++k) {
                const uint32_t i = order ? (*order)[k] : k;
                int bx0, bx1, by0, by1;
                if (!block_span(rects[i], block, bx0, bx1, by0, by1)) continue;
                for (int by = by0; by <= by1; ++by) {
                    const uint32_t* row = next_listed.data() + size_t(by) * stride;
                    for (uint32_t bx = row[bx0]; bx <= uint32_t(bx1); bx = row[bx + 1])
                        lists.items[cursor[size_t(by) * bx_n + bx]++] = i;
                }
            }
        };
        fill(spheres_, sphere_count, &sphere_order_, sphere_blocks_);
        fill(boxes_, box_count, &box_order_, box_blocks_);
    }

    bool enabled_;
    const ObjectBvh<T>& objects_bvh_;
    bool perspective_;
    dvec3 f_, r_, u_;
    double width_, height_, scale_, aspect_;
    std::vector<Rect> spheres_, boxes_;
    std::vector<float> sphere_near_, box_near_;       // near_depth, by sphere and by box
    std::vector<uint32_t> sphere_order_, box_order_;  // nearest the eye first (make_blocks)
    std::vector<Rect> nodes_;                         // the object BVH's, by node
    Rect bvh_ = kNowhere;
    bool has_bvh_ = false, has_objects_ = false;
    int blocks_x_ = 0, blocks_y_ = 0;
    BlockLists sphere_blocks_, box_blocks_;  // empty: no blocks
    std::vector<uint8_t> walk_;              // by block: walks the object BVH (kListAtMost)
};

}  // namespace shadeval::detail
