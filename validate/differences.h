// Named model differences, scoped and sized: for each difference an external renderer's
// exporter names (exporters/common/external.h), the pixels it can act on (its region) and how far
// it can move each of them (its predicted size), computed from the scene and the reference
// renderer, never assumed from keywords. The gate (validate/gate.h) then excuses a pixel only
// by the differences whose region holds it, and only by as much as they predict.
//
// How each region and size is computed is listed per id in differences.cpp and in
// docs/validation.md.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "compare/metrics.h"
#include "core/image.h"
#include "core/renderer_id.h"
#include "exporters/common/external.h"
#include "scene/scene.h"

namespace shadeval {

inline constexpr float kUnbounded = std::numeric_limits<float>::infinity();

struct ScopedDifference {
    std::string id, detail;
    enum class Kind {
        Region,       // acts on `region` only, by at most `bound` there (kUnbounded: any amount)
        Global,       // acts on every pixel by at most `bound` (no region of its own)
        Measurement,  // a number about the render (e.g. the highlight's shift): excuses nothing
    } kind = Kind::Region;
    Mask region;               // Region: 1 where it can act (width * height)
    std::vector<float> bound;  // per pixel: the largest |delta| of a value it can cause

    // Filled in by the gate (judge()), over interior pixels:
    size_t pixels = 0;     // in its region (Global: every interior pixel)
    size_t explained = 0;  // over the tolerance and accounted for by this difference
    double max_error = 0.0, mean_error = 0.0;  // |render - reference| inside its region
    float predicted = 0.0f;                    // max of bound over its region (kUnbounded)

    bool bounded() const { return predicted != kUnbounded; }
};

struct ScopeInputs {
    const Scene* scene = nullptr;
    RendererId renderer = RendererId::Povray;  // an external renderer
    const RgbImage* reference = nullptr;       // the reference render of `scene` (double)
    int threads = 0;
};

// The differences the renderer's exporter named, each scoped; plus those found from
// geometry alone (POV-Ray's ray tolerances: contact shadows, near and far geometry, the light
// cut-off). A difference whose region holds no pixel is dropped: it does not apply here.
// Unknown ids become measurements (they excuse nothing).
std::vector<ScopedDifference> scope_differences(const ScopeInputs& in,
                                                const std::vector<ModelDifference>& named);

// The ids scope_differences knows how to scope (for a test that every exporter id is known).
const std::vector<std::string>& scoped_difference_ids();

}  // namespace shadeval
