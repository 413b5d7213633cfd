// report.json read back into the report's structs (the inverse of report.h's report_json for
// everything it writes), for `shadeval merge`: the parts' rows go through the same report
// writer as an unsharded run's, so the merged report.json and index.html are that writer's.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "validate/report.h"

namespace shadeval {

// One row ("results" entry) of report.json. "" or the error, naming the JSON path under
// `where` (e.g. "scenes[2].results[1].metrics: ...").
std::string result_from_json(const nlohmann::json& j, const std::string& where,
                             RendererResult& out);

// One "scenes" entry with its rows.
std::string scene_from_json(const nlohmann::json& j, const std::string& where, SceneReport& out);

}  // namespace shadeval
