#include "exporters/pov/near_pairs.h"

#include <algorithm>
#include <cmath>

#include <glm/vector_relational.hpp>

namespace shadeval::pov {

NearPairs::NearPairs(const std::vector<Bounds>& bounds, const std::vector<bool>& bounded,
                     double tol)
    : bounds_(bounds), bounded_(bounded), seen_(bounds.size(), UINT32_MAX) {
    const auto n = uint32_t(bounds.size());
    double size = 1.0;
    std::vector<double> sizes;
    dvec3 lo(std::numeric_limits<double>::infinity());
    for (uint32_t i = 0; i < n; ++i) {
        if (!bounded[i]) {
            planes_.push_back(i);
            continue;
        }
        if (!finite(i)) continue;
        for (int a = 0; a < 3; ++a)
            size = std::max({size, std::abs(bounds[i].lo[a]), std::abs(bounds[i].hi[a])});
        const dvec3 extent = bounds[i].hi - bounds[i].lo;
        sizes.push_back(std::max({extent.x, extent.y, extent.z}));
        lo = glm::min(lo, bounds[i].lo);
    }
    tol_ = 2.0 * tol + 1e-9 * size;
    if (sizes.empty()) return;
    const size_t q = sizes.size() * 9 / 10;
    std::nth_element(sizes.begin(), sizes.begin() + std::ptrdiff_t(q), sizes.end());
    // The coordinates span at most 2 size: at most kAxisCells / 2 cells along an axis.
    cell_ = std::max({sizes[q] + tol_, 4.0 * size / double(kAxisCells), 1e-300});
    origin_ = lo;
    for (uint32_t i = 0; i < n; ++i) {
        if (!bounded[i] || !finite(i)) continue;
        const Range r = cells_of(i);
        const uint64_t count =
            (r.hi.x - r.lo.x + 1) * (r.hi.y - r.lo.y + 1) * (r.hi.z - r.lo.z + 1);
        if (count > kMaxCells) {
            big_.push_back(i);
            continue;
        }
        for (uint64_t x = r.lo.x; x <= r.hi.x; ++x)
            for (uint64_t y = r.lo.y; y <= r.hi.y; ++y)
                for (uint64_t z = r.lo.z; z <= r.hi.z; ++z) entries_.push_back({key(x, y, z), i});
    }
    std::sort(entries_.begin(), entries_.end());
}

void NearPairs::partners(uint32_t i, std::vector<uint32_t>& out) {
    out.clear();
    const auto n = uint32_t(bounds_.size());
    if (!bounded_[i]) {  // a plane: every later object
        for (uint32_t j = i + 1; j < n; ++j) out.push_back(j);
        return;
    }
    for (auto p = std::upper_bound(planes_.begin(), planes_.end(), i); p != planes_.end(); ++p)
        out.push_back(*p);
    if (!finite(i)) return;
    auto consider = [&](uint32_t j) {
        if (seen_[j] == i) return;
        seen_[j] = i;
        if (near(i, j)) out.push_back(j);
    };
    if (std::binary_search(big_.begin(), big_.end(), i)) {
        for (uint32_t j = i + 1; j < n; ++j)
            if (bounded_[j] && finite(j)) consider(j);
    } else {
        const Range r = cells_of(i);
        for (uint64_t x = r.lo.x; x <= r.hi.x; ++x)
            for (uint64_t y = r.lo.y; y <= r.hi.y; ++y)
                for (uint64_t z = r.lo.z; z <= r.hi.z; ++z) {
                    const uint64_t k = key(x, y, z);
                    // The cell's entries after i's own (a cell's are sorted by object).
                    auto e = std::upper_bound(entries_.begin(), entries_.end(), Entry{k, i});
                    for (; e != entries_.end() && e->key == k; ++e) consider(e->object);
                }
        for (auto b = std::upper_bound(big_.begin(), big_.end(), i); b != big_.end(); ++b)
            consider(*b);
    }
    std::sort(out.begin(), out.end());
}

bool NearPairs::finite(uint32_t i) const {
    const Bounds& b = bounds_[i];
    return std::isfinite(b.lo.x) && std::isfinite(b.lo.y) && std::isfinite(b.lo.z) &&
           std::isfinite(b.hi.x) && std::isfinite(b.hi.y) && std::isfinite(b.hi.z);
}

bool NearPairs::near(uint32_t i, uint32_t j) const {
    const Bounds &a = bounds_[i], &b = bounds_[j];
    return glm::all(glm::lessThanEqual(a.lo, b.hi + tol_)) &&
           glm::all(glm::lessThanEqual(b.lo, a.hi + tol_));
}

// Intervals [lo, hi + w] per axis that overlap (bounds within w of each other) share a cell,
// since the cell number never falls as the coordinate grows (rounding and clamping included).
uint64_t NearPairs::cell(double v, int axis) const {
    const double c = std::floor((v - origin_[axis]) / cell_);
    return c > 0.0 ? std::min(uint64_t(c), kAxisCells - 1) : 0;
}

NearPairs::Range NearPairs::cells_of(uint32_t i) const {
    const Bounds& b = bounds_[i];
    return {{cell(b.lo.x, 0), cell(b.lo.y, 1), cell(b.lo.z, 2)},
            {cell(b.hi.x + tol_, 0), cell(b.hi.y + tol_, 1), cell(b.hi.z + tol_, 2)}};
}

}  // namespace shadeval::pov
