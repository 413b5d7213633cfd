// Wall-clock helpers shared by the bench's timings (validate/bench*.cpp).
#pragma once

#include <algorithm>
#include <chrono>
#include <vector>

namespace shadeval {

// The median of `v` (0 when empty): the bench reports medians of repeated runs.
inline double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace shadeval
