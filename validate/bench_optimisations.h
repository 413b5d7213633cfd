// `shadeval bench`'s in-process part: each plan skip (reference/plan.h) and adaptive AA
// timed against its absence with render() itself, and whether the images stay bit-identical.
#pragma once

#include <nlohmann/json.hpp>

#include "compare/masks.h"
#include "core/image.h"
#include "scene/scene.h"

namespace shadeval {

// One entry per skip that applies to `scene` (on its own, then all of them together as
// "plan skips"), and adaptive AA at 16 and 64 spp against the full grid: the times with and
// without (median of `runs`, set-up included), the speedup, and the differences.
nlohmann::json bench_optimisations_json(const Scene& scene, const RgbImage& truth,
                                        const EdgeMasks& masks, int threads, int runs);

}  // namespace shadeval
