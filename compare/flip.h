// NVIDIA FLIP (Andersson et al. 2020, "FLIP: A Difference Evaluator for Alternating Images";
// HDR-FLIP: Andersson et al. 2021). Placeholder header: the implementation lands in flip.cpp.
#pragma once

#include <limits>
#include <vector>

#include "reference/image_io.h"

namespace shadeval {

struct FlipParameters {
    double ppd = 67.0206;  // pixels per degree: 0.7 m from a 0.7 m wide 3840-pixel screen
    // HDR only; NaN = automatic from the reference's luminance (as NVIDIA's tool does).
    double start_exposure = std::numeric_limits<double>::quiet_NaN();
    double stop_exposure = std::numeric_limits<double>::quiet_NaN();
    int num_exposures = -1;  // -1: automatic
};

struct FlipResult {
    double mean = 0.0, median = 0.0, max = 0.0;
    std::vector<float> error_map;  // width * height, in [0, 1]
    // The exposures actually used (HDR), recorded in reports.
    double start_exposure = 0.0, stop_exposure = 0.0;
    int num_exposures = 0;
};

// LDR-FLIP on linear RGB clamped to [0, 1].
FlipResult flip_ldr(const RgbImage& reference, const RgbImage& test, const FlipParameters& p = {});
// HDR-FLIP on linear RGB: the per-pixel maximum of LDR-FLIP over a range of exposures,
// each tone mapped with ACES.
FlipResult flip_hdr(const RgbImage& reference, const RgbImage& test, const FlipParameters& p = {});

}  // namespace shadeval
