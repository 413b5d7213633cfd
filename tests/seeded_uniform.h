// Seeded uniform numbers for the tests' random scenes (a 64-bit LCG), so that every run draws
// the same ones.
#pragma once

#include <cstddef>
#include <cstdint>

namespace shadeval::test {

class SeededUniform {
  public:
    explicit SeededUniform(uint64_t seed) : state_(seed) {}
    // A number in [lo, hi).
    double operator()(double lo, double hi) {
        state_ = state_ * 6364136223846793005ULL + 1442695040888963407ULL;
        return lo + (hi - lo) * double(state_ >> 11) * 0x1.0p-53;
    }
    // An index in [0, n).
    int index(size_t n) { return int((*this)(0, double(n))) % int(n); }

  private:
    uint64_t state_;
};

}  // namespace shadeval::test
