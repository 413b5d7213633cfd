// A scene's optional `validation` object: per-scene gates for `shadeval validate`, typed and
// checked like every other key (a typo such as "tolerence" is an error with its JSON path,
// never a silently ignored setting).
//
//   "validation": { "tolerance": T, "fail_percent": P,
//                   "povray" | "blender" | "blender-physical": { "tolerance": T, "fail_percent": P
//                   } }
//
// T is a finite number >= 0; P a number in [0, 100]; keys starting with `_` are comments.
#pragma once

#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace shadeval {

struct GateOverride {
    std::optional<double> tolerance, fail_percent;
};

struct ValidationSettings {
    GateOverride all;                              // applies to every renderer
    std::map<std::string, GateOverride> renderer;  // by renderer name, over `all`
};

// Parses `validation` (null or absent: no overrides). On error returns false and sets `error`
// to "validation.<path>: <what was expected>".
bool parse_validation_settings(const nlohmann::json& validation, ValidationSettings& out,
                               std::string& error);

}  // namespace shadeval
