// The validation report: what `shadeval validate` found, per scene and renderer, written
// as report.json and as one self-contained HTML page (images as files beside it).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "compare/metrics.h"

namespace shadeval {

struct MetricSet {
    PointwiseStats pointwise;
    double ssim = 1.0;
    double flip = 0.0;
};

// Metrics over the spec's interior pixels (the gate), edge pixels and all pixels.
struct RegionMetrics {
    MetricSet interior, edge, all;
};

// A model difference as the gate used it (validate/differences.h): where it acts and by how
// much, and what it explained in this render.
struct NamedDifference {
    std::string id, detail;
    std::string scope = "region";              // region | global (every pixel) | measurement
    size_t pixels = 0;                         // interior pixels in its region
    size_t explained = 0;                      // ... over the tolerance that it accounts for
    double max_error = 0.0, mean_error = 0.0;  // |render - reference| inside its region
    std::optional<double> predicted;           // its predicted size; none: unbounded
};

struct RendererResult {
    std::string renderer;  // reference | povray | blender | blender-physical | baseline
    std::string status;    // pass | fail | difference | error | skipped
    std::string reason;    // one line: why this status
    std::optional<RegionMetrics> metrics;
    std::vector<NamedDifference> differences;
    double time_s = 0.0;
    bool cached = false;
    std::string log;             // an excerpt of the renderer's log (errors)
    std::string image, heatmap;  // relative paths to PNG previews
    std::string profile;         // physical mode: an SVG intensity profile across the highlight
    std::string regions;         // the differences' regions drawn over the heat map (PNG)
    std::string exr;             // relative path of the render
    // The gate it was judged by ({"tolerance", "relative", "fail_percent", "description"});
    // null when none applied (the reference, errors).
    nlohmann::json gate;
    // How the exporter mapped the scene (validate/translation.h); null for the reference.
    nlohmann::json translation;
};

struct SceneReport {
    std::string name, file, description;
    std::string reference_image;  // relative path (PNG)
    // The viewer's float data (validate/report_data.h), relative; "" when the scene has none.
    std::string viewer_data;
    int width = 0, height = 0;
    std::vector<RendererResult> results;
};

nlohmann::json metrics_json(const MetricSet& m);
// `provenance`: what produced the report (version, commit, renderer versions, command line,
// date, gates); stored as given.
nlohmann::json report_json(const std::vector<SceneReport>& scenes,
                           const nlohmann::json& provenance = nullptr);

// index.html, one self-contained page (docs/validation.md, "The report page"): the summary
// counts and the overview matrix (scenes as rows, failures first; renderers as columns) in
// HTML, report.json's content embedded for the page's script (validate/report_page.js,
// embedded at build time with its CSS), which filters the matrix and shows a scene's panel:
// the images side by side, the A/B viewer (flicker, wipe, EV, gamma, zoom, pixel inspector,
// region statistic) on the float data of `viewer_data`, metrics, differences and the
// translation record.
std::string report_html(const std::vector<SceneReport>& scenes, const nlohmann::json& report);

// The stress summary for the report page (<section id=stress>): the verdict, the case
// counts, the stated bounds and the external renderers' verdicts of a `shadeval stress`
// stress.json, with a link to its full page (`page`, relative to index.html).
std::string stress_section_html(const nlohmann::json& stress, const std::string& page);

}  // namespace shadeval
