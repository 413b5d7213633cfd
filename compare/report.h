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

struct NamedDifference {
    std::string id, detail;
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
    std::string exr;             // relative path of the render
};

struct SceneReport {
    std::string name, file, description;
    std::string reference_image;  // relative path (PNG)
    std::vector<RendererResult> results;
};

nlohmann::json metrics_json(const MetricSet& m);
nlohmann::json report_json(const std::vector<SceneReport>& scenes);

// index.html: a summary table (failures first), then per scene the reference, each renderer,
// its heat map and metrics; hover a renderer's image to see the reference in its place.
std::string report_html(const std::vector<SceneReport>& scenes, const nlohmann::json& summary);

}  // namespace shadeval
