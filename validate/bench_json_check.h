// `shadeval bench --replot` reads a bench.json back: a file that may have been edited or
// forged. Every field the plot, the pages and the summary use is checked first, so that a
// bad one is an input error naming its JSON path and what was expected ("runs[2].rmse:
// expected a finite number >= 0, got -1"), never a raw library exception or a NaN in the
// plot.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace shadeval {

// "" or "PATH: expected ..., got ...".
std::string bench_json_error(const nlohmann::json& bench);

}  // namespace shadeval
