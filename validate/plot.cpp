#include "validate/plot.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include <fmt/format.h>

namespace shadeval {

std::vector<size_t> pareto_front(const std::vector<PlotPoint>& points) {
    std::vector<size_t> order;
    for (size_t i = 0; i < points.size(); ++i)
        if (std::isfinite(points[i].x) && std::isfinite(points[i].y)) order.push_back(i);
    // By x, then y: a sweep keeps each point whose y is below every y seen so far; a tie in
    // x is settled by the lower y coming first, so the later equal-x points are dominated.
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        return points[a].x != points[b].x ? points[a].x < points[b].x : points[a].y < points[b].y;
    });
    std::vector<size_t> front;
    double best_y = INFINITY;
    for (size_t i : order)
        if (points[i].y < best_y) {
            front.push_back(i);
            best_y = points[i].y;
        }
    return front;
}

namespace {

std::string xml_escape(const std::string& s) {
    std::string out;
    for (char c : s) {
        if (c == '&')
            out += "&amp;";
        else if (c == '<')
            out += "&lt;";
        else if (c == '>')
            out += "&gt;";
        else if (c == '"')
            out += "&quot;";
        else
            out += c;
    }
    return out;
}

bool drawable(const PlotPoint& p) {
    return std::isfinite(p.x) && std::isfinite(p.y) && p.x > 0.0 && p.y > 0.0;
}

// Whole decades that cover [lo, hi] (at least one decade).
struct Decades {
    int lo = 0, hi = 1;
};
Decades decades(double lo, double hi) {
    Decades d{int(std::floor(std::log10(lo))), int(std::ceil(std::log10(hi)))};
    if (d.hi <= d.lo) d.hi = d.lo + 1;
    return d;
}

std::string decade_label(int e) {
    return e >= -3 && e <= 4 ? fmt::format("{:g}", std::pow(10.0, e)) : fmt::format("1e{}", e);
}

constexpr double kPanelW = 470, kPanelH = 350;
constexpr double kLeft = 72, kRight = 16, kTop = 30, kBottom = 48;

std::string panel_svg(const PlotPanel& panel, const PlotAxes& axes, double ox, double oy) {
    double x_lo = INFINITY, x_hi = -INFINITY, y_lo = INFINITY, y_hi = -INFINITY;
    std::vector<PlotPoint> all;
    for (const auto& s : panel.series)
        for (const auto& p : s.points)
            if (drawable(p)) {
                x_lo = std::min(x_lo, p.x), x_hi = std::max(x_hi, p.x);
                y_lo = std::min(y_lo, p.y), y_hi = std::max(y_hi, p.y);
                all.push_back(p);
            }
    std::string out = fmt::format(R"~(<g transform="translate({},{})">)~", ox, oy);
    out += fmt::format(R"(<text x="{}" y="18" font-weight="bold">{}</text>)", kLeft,
                       xml_escape(panel.title));
    const double pw = kPanelW - kLeft - kRight, ph = kPanelH - kTop - kBottom;
    if (all.empty()) {
        out += fmt::format(R"(<text x="{}" y="{}">no measured points</text></g>)", kLeft,
                           kTop + ph / 2);
        return out;
    }
    const Decades dx = decades(x_lo, x_hi), dy = decades(y_lo, y_hi);
    auto sx = [&](double x) {
        return kLeft + pw * (std::log10(x) - dx.lo) / double(dx.hi - dx.lo);
    };
    auto sy = [&](double y) {
        return kTop + ph * (1.0 - (std::log10(y) - dy.lo) / double(dy.hi - dy.lo));
    };
    // Frame, decade grid lines with labels, unlabelled minor ticks at 2..9.
    out += fmt::format(R"(<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#444"/>)",
                       kLeft, kTop, pw, ph);
    for (int e = dx.lo; e <= dx.hi; ++e) {
        const double x = sx(std::pow(10.0, e));
        out += fmt::format(R"(<line x1="{0:.1f}" y1="{1}" x2="{0:.1f}" y2="{2}" stroke="#ddd"/>)"
                           R"(<text x="{0:.1f}" y="{3}" text-anchor="middle">{4}</text>)",
                           x, kTop, kTop + ph, kTop + ph + 15, decade_label(e));
        for (int m = 2; m <= 9 && e < dx.hi; ++m) {
            const double xm = sx(m * std::pow(10.0, e));
            out +=
                fmt::format(R"(<line x1="{0:.1f}" y1="{1}" x2="{0:.1f}" y2="{2}" stroke="#888"/>)",
                            xm, kTop + ph, kTop + ph - 4);
        }
    }
    for (int e = dy.lo; e <= dy.hi; ++e) {
        const double y = sy(std::pow(10.0, e));
        out += fmt::format(R"(<line x1="{0}" y1="{1:.1f}" x2="{2}" y2="{1:.1f}" stroke="#ddd"/>)"
                           R"(<text x="{3}" y="{4:.1f}" text-anchor="end">{5}</text>)",
                           kLeft, y, kLeft + pw, kLeft - 5, y + 4, decade_label(e));
        for (int m = 2; m <= 9 && e < dy.hi; ++m) {
            const double ym = sy(m * std::pow(10.0, e));
            out +=
                fmt::format(R"(<line x1="{0}" y1="{1:.1f}" x2="{2}" y2="{1:.1f}" stroke="#888"/>)",
                            kLeft, ym, kLeft + 4);
        }
    }
    out += fmt::format(R"(<text x="{}" y="{}" text-anchor="middle">{}</text>)", kLeft + pw / 2,
                       kPanelH - 10, xml_escape(axes.x_label));
    out += fmt::format(
        R"~(<text transform="translate(14,{}) rotate(-90)" text-anchor="middle">{}</text>)~",
        kTop + ph / 2, xml_escape(axes.y_label));

    // The Pareto front under everything else: a step line through the ringed points.
    const std::vector<size_t> front = axes.pareto_front ? pareto_front(all) : std::vector<size_t>{};
    std::string steps;
    for (size_t i = 0; i < front.size(); ++i) {
        const PlotPoint& p = all[front[i]];
        if (i > 0) steps += fmt::format("{:.1f},{:.1f} ", sx(p.x), sy(all[front[i - 1]].y));
        steps += fmt::format("{:.1f},{:.1f} ", sx(p.x), sy(p.y));
    }
    if (axes.pareto_front)
        out += fmt::format(
            R"(<polyline class="front" fill="none" stroke="#999" stroke-width="6" stroke-opacity="0.35" points="{}"/>)",
            steps);
    for (size_t i : front)
        out += fmt::format(
            R"(<circle cx="{:.1f}" cy="{:.1f}" r="6.5" fill="none" stroke="#555" stroke-width="1.2"/>)",
            sx(all[i].x), sy(all[i].y));

    for (const auto& s : panel.series) {
        std::vector<PlotPoint> pts;
        for (const auto& p : s.points)
            if (drawable(p)) pts.push_back(p);
        std::string line;
        for (const auto& p : pts) line += fmt::format("{:.1f},{:.1f} ", sx(p.x), sy(p.y));
        out += fmt::format(
            R"(<polyline class="series" data-series="{}" fill="none" stroke="{}" stroke-width="1.6"{} points="{}"/>)",
            xml_escape(s.name), s.colour, s.dashed ? R"( stroke-dasharray="5,3")" : "", line);
        for (const auto& p : pts)
            out += fmt::format(
                R"(<circle cx="{:.1f}" cy="{:.1f}" r="3" fill="{}"><title>{}</title></circle>)",
                sx(p.x), sy(p.y), s.colour, xml_escape(p.label));
    }
    return out + "</g>";
}

}  // namespace

std::string loglog_svg(const std::vector<PlotPanel>& panels, const PlotAxes& axes) {
    const size_t cols = std::min<size_t>(2, std::max<size_t>(1, panels.size()));
    const size_t rows = (std::max<size_t>(1, panels.size()) + cols - 1) / cols;
    // Legend entries in first-seen order, one per series name.
    std::vector<const PlotSeries*> legend;
    for (const auto& p : panels)
        for (const auto& s : p.series)
            if (std::none_of(legend.begin(), legend.end(),
                             [&](const PlotSeries* l) { return l->name == s.name; }))
                legend.push_back(&s);
    const size_t legend_cols = std::max<size_t>(1, size_t(kPanelW * double(cols) / 230.0));
    const double legend_rows =
        double((legend.size() + legend_cols - 1) / legend_cols) + (axes.pareto_front ? 1 : 0);
    const double width = kPanelW * double(cols),
                 height = kPanelH * double(rows) + 18 * legend_rows + 10;
    std::string out = fmt::format(
        R"(<svg xmlns="http://www.w3.org/2000/svg" width="{0}" height="{1}" viewBox="0 0 {0} {1}" font-family="sans-serif" font-size="11">)"
        R"(<rect width="{0}" height="{1}" fill="white"/>)",
        width, height);
    for (size_t i = 0; i < panels.size(); ++i)
        out += panel_svg(panels[i], axes, kPanelW * double(i % cols), kPanelH * double(i / cols));
    const double ly = kPanelH * double(rows) + 12;
    for (size_t i = 0; i < legend.size(); ++i) {
        const double x = 20 + 230.0 * double(i % legend_cols),
                     y = ly + 18.0 * double(i / legend_cols);
        out += fmt::format(
            R"(<line x1="{0}" y1="{1}" x2="{2}" y2="{1}" stroke="{3}" stroke-width="2"{4}/>)"
            R"(<circle cx="{5}" cy="{1}" r="3" fill="{3}"/><text x="{6}" y="{7}">{8}</text>)",
            x, y, x + 28, legend[i]->colour, legend[i]->dashed ? R"( stroke-dasharray="5,3")" : "",
            x + 14, x + 34, y + 4, xml_escape(legend[i]->name));
    }
    const double fy = ly + 18.0 * double((legend.size() + legend_cols - 1) / legend_cols);
    if (!axes.pareto_front) return out + "</svg>\n";
    out += fmt::format(
        R"(<line x1="20" y1="{0}" x2="48" y2="{0}" stroke="#999" stroke-width="6" stroke-opacity="0.35"/>)"
        R"(<circle cx="34" cy="{0}" r="6.5" fill="none" stroke="#555"/><text x="54" y="{1}">Pareto front (no other point is as fast and as accurate)</text>)",
        fy, fy + 4);
    return out + "</svg>\n";
}

}  // namespace shadeval

namespace shadeval {

Dominance dominance(const PlotPoint& p, const std::vector<PlotPoint>& by) {
    Dominance d;
    for (size_t i = 0; i < by.size(); ++i) {
        const PlotPoint& q = by[i];
        if (!std::isfinite(q.x) || !std::isfinite(q.y)) continue;
        if (q.y <= p.y && (d.time_ratio < 0 || q.x / p.x < d.time_ratio)) {
            d.time_ratio = q.x / p.x;
            d.by = i;
        }
        if (q.x <= p.x && (d.error_ratio < 0 || q.y / p.y < d.error_ratio))
            d.error_ratio = q.y / p.y;
    }
    d.dominated = d.time_ratio >= 0 && d.time_ratio <= 1.0;
    return d;
}

}  // namespace shadeval
