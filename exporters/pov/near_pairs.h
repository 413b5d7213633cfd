// The pairs of objects whose axis-aligned bounds come within a tolerance of each other, for a
// pass over a scene's objects in order that may stop early (pov_differences.cpp's
// contact-shadows note, which keeps the first few pairs).
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include <glm/common.hpp>

#include "scene/scene.h"

namespace shadeval::pov {

// An axis-aligned bound of a finite shape (planes have none).
struct Bounds {
    dvec3 lo{std::numeric_limits<double>::infinity()};
    dvec3 hi{-std::numeric_limits<double>::infinity()};
    void add(const dvec3& p) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
};

// Each object's partners j > i: every plane (bounded[j] false; a plane's partners are all
// later objects), and every object whose bounds come within `widened()` of its own on every
// axis (lo_i <= hi_j + w and lo_j <= hi_i + w), in increasing order. widened() is 2 tol plus
// 1e-9 times the largest coordinate, far more than the roundings of distances computed from
// the bounds, so that the partners hold every pair whose surfaces come within tol. Bounds
// that are not finite (an empty mesh's) meet only planes.
//
// Asked for in object order, so that a caller that stops early (a full note) pays only for
// the objects it asked about. The bounds, widened by w on their high sides, are sorted into a
// grid of cells about as large as most objects (the 90th percentile of their sizes); an
// object's partners come from its own cells, and an object that spans more than kMaxCells
// cells is tested against everything. So a crowd costs about its number of touching
// neighbours, and so do a row of objects (a sweep along x cost n^2 / 2 for a row along z:
// 12.6 s for 10^5 spheres) and a pile of coincident ones (the sweep stored all n^2 / 2 pairs:
// 2.4 GB for 20 000 spheres).
class NearPairs {
  public:
    NearPairs(const std::vector<Bounds>& bounds, const std::vector<bool>& bounded, double tol);

    // Object i's partners, into `out` (cleared first).
    void partners(uint32_t i, std::vector<uint32_t>& out);

    double widened() const { return tol_; }
    static constexpr uint64_t kMaxCells = 512;

  private:
    static constexpr uint64_t kAxisCells = uint64_t(1) << 21;  // the keys hold 3 cell numbers
    struct Entry {
        uint64_t key;
        uint32_t object;
        bool operator<(const Entry& o) const {
            return key < o.key || (key == o.key && object < o.object);
        }
    };
    struct Cells {
        uint64_t x, y, z;
    };
    struct Range {
        Cells lo, hi;
    };

    bool finite(uint32_t i) const;
    bool near(uint32_t i, uint32_t j) const;
    uint64_t cell(double v, int axis) const;
    Range cells_of(uint32_t i) const;
    static uint64_t key(uint64_t x, uint64_t y, uint64_t z) { return (x << 42) | (y << 21) | z; }

    const std::vector<Bounds>& bounds_;
    const std::vector<bool>& bounded_;
    double tol_ = 0.0, cell_ = 1.0;
    dvec3 origin_{0.0};
    std::vector<uint32_t> planes_, big_;  // increasing
    std::vector<Entry> entries_;          // (cell, object), sorted
    std::vector<uint32_t> seen_;          // the object whose partners last met this one
};

}  // namespace shadeval::pov
