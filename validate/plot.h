// Time-against-error plots for `shadeval bench`: the Pareto front of a point set, and a
// log-log SVG with one panel per scene, one polyline per renderer setting family, and the
// front marked.
#pragma once

#include <string>
#include <vector>

namespace shadeval {

struct PlotPoint {
    double x = 0.0, y = 0.0;  // e.g. seconds, RMSE; both must be > 0 to be drawn
    std::string label;        // shown as the point's tooltip
};

// Indices of the points that no other point dominates (x' <= x and y' <= y, one of them
// strictly), sorted by increasing x. Points with a non-finite coordinate are ignored; of
// exact duplicates the first is kept.
std::vector<size_t> pareto_front(const std::vector<PlotPoint>& points);

struct PlotSeries {
    std::string name;    // legend entry, e.g. "reference double"
    std::string colour;  // any SVG colour
    bool dashed = false;
    std::vector<PlotPoint> points;  // joined in this order (e.g. increasing samples)
};

struct PlotPanel {
    std::string title;  // e.g. the scene name
    std::vector<PlotSeries> series;
};

struct PlotAxes {
    std::string x_label = "wall time of the whole job (s)";
    std::string y_label = "RMSE against the ground truth (all pixels)";
    // The Pareto front and its legend entry; off for plots where lower-left is not "better
    // on both counts" (e.g. time per ray against scene size).
    bool pareto_front = true;
};

// One self-contained SVG (no scripts, no external references): panels side by side (up to
// two a row), each with decade ticks on both axes, its own range, the Pareto front over all
// its series as a grey step line with ringed points (unless axes.pareto_front is false), and a
// shared legend.
std::string loglog_svg(const std::vector<PlotPanel>& panels, const PlotAxes& axes = {});

}  // namespace shadeval

namespace shadeval {

// Whether `p` is dominated by some point of `by` (x' <= x and y' <= y), and by how much:
// time_ratio = the smallest x'/x over points with y' <= y (none: no point is as accurate),
// error_ratio = the smallest y'/y over points with x' <= x (none: no point is as fast).
// Dominated exactly when time_ratio <= 1 (then error_ratio <= 1 too).
struct Dominance {
    bool dominated = false;
    double time_ratio = -1.0;   // -1: none
    double error_ratio = -1.0;  // -1: none
    size_t by = 0;              // index into `by` of the fastest point with y' <= y
};
Dominance dominance(const PlotPoint& p, const std::vector<PlotPoint>& by);

}  // namespace shadeval
