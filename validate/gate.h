// The verdict on one external render: it passes the renderer's tolerance on the spec's
// interior pixels, or its gap is explained by scoped model differences (validate/
// differences.h), or it fails. A pixel over the tolerance is explained only by a difference
// whose region holds it, and only up to that difference's predicted size (unbounded
// differences excuse any amount inside their region); NaN or Inf anywhere always fails.
#pragma once

#include <string>
#include <vector>

#include "compare/metrics.h"
#include "core/image.h"
#include "core/renderer_id.h"
#include "scene/scene.h"
#include "validate/differences.h"

namespace shadeval {

struct Gate {
    double tolerance = 1e-4;    // per-value bound on interior pixels
    bool relative = false;      // relative to max(1, |ref|) (POV-Ray) or absolute (Blender)
    double fail_percent = 0.0;  // share of interior pixels allowed over it (unexplained)
};

// The renderer's default gate (POV-Ray: 1e-4 x max(1, |ref|) on every interior pixel;
// Blender: 1e-4 on all but 0.1 %), with the scene's `validation` overrides applied.
Gate default_gate(RendererId renderer);
Gate gate_for(const Scene& scene, RendererId renderer);

// What is wrong with the scene's `validation` object, as "FILE: validation.PATH: what was
// expected" ("" when nothing): validate checks it before judging (a typo such as "tolerence"
// must not leave the default gate in place silently); the loader and the renderers do not.
std::string validation_settings_error(const Scene& scene);
// "max |delta| <= 0.0001 x max(1, |ref|) on interior pixels, 0 % allowed over"
std::string describe(const Gate& gate);

struct Verdict {
    std::string status;      // pass | difference | fail
    std::string reason;      // one line
    size_t interior = 0;     // interior pixels
    size_t over = 0;         // interior pixels over the tolerance
    size_t unexplained = 0;  // ... that no scoped difference accounts for
    size_t nonfinite = 0;    // pixels (anywhere) with a NaN or Inf value in the render
};

// Fills each difference's statistics (pixels, explained, max/mean error inside it).
Verdict judge(const RgbImage& reference, const RgbImage& render, const Mask& interior,
              const Gate& gate, std::vector<ScopedDifference>& differences);

}  // namespace shadeval
