// The parts of `shadeval stress` beyond the seeded engine (reference/stress/): the
// adversarial subset rendered by POV-Ray or Blender and judged as validate judges, and the
// float-vs-double check of given scene files. Results are JSON objects of stress.json.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/renderer_id.h"
#include "exporters/common/external.h"

namespace shadeval {

// Messages for the user (the CLI prints them on stderr, prefixed).
using StressWarn = std::function<void(const std::string&)>;

// One external renderer over stress_external_scenes(): per scene the verdict, the scoped
// differences and the interior error against the reference; `failed` is set when the
// renderer is missing or fails (a missing program is reported once, not per scene).
nlohmann::json stress_external(RendererId id, const ExternalOptions& options,
                               const StressWarn& warn, bool& failed);

// A scene file rendered in float and double: both must be finite (NaN/Inf counted into
// `nonfinite`); float against double on interior pixels where both see the same object and
// shadows. A file that does not load sets `bad_input`.
nlohmann::json stress_scene_file(const std::filesystem::path& file, int threads,
                                 const StressWarn& warn, bool& bad_input, uint64_t& nonfinite);

}  // namespace shadeval
