// The outputs of `shadeval bench`, all from its bench.json: the log-log plot (bench.svg), the
// tables as an HTML fragment (bench-section.html, which `shadeval validate --bench DIR`
// embeds), the page (index.html) and the summary table the command prints.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "validate/plot.h"

namespace shadeval {

// One panel per scene, one series per setting family (bench_family), points in the order
// measured.
std::vector<PlotPanel> bench_panels(const nlohmann::json& bench);

// The plot and the tables, as an HTML fragment (index.html and validate's report).
std::string bench_section_html(const nlohmann::json& bench);

// The standalone page around the fragment.
std::string bench_index_html(const std::string& section);

// One line per point (scene, renderer, setting, time, RMSE, dominance), with a header line.
std::string bench_summary(const nlohmann::json& bench);

// bench.svg, bench-section.html and index.html in `out`, with bench.json when `with_json`,
// all committed together (bench.json and index.html as write_report_pair's pair); "" or the
// first error, and then no file of them replaced.
std::string write_bench_outputs(const nlohmann::json& bench, const std::filesystem::path& out,
                                bool with_json);

}  // namespace shadeval
