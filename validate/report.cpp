#include "validate/report.h"

#include <map>

#include <fmt/format.h>

#include "core/html.h"
#include "core/renderer_id.h"

namespace shadeval {

using json = nlohmann::json;

json metrics_json(const MetricSet& m) {
    const PointwiseStats& s = m.pointwise;
    return {{"pixels", s.pixels},
            {"max_abs", s.max_abs},
            {"max_rel", s.max_rel},
            {"max_at", s.max_at},
            {"mean_abs", s.mean_abs},
            {"rmse", s.rmse},
            {"psnr", s.psnr ? json(*s.psnr) : json(nullptr)},
            {"ssim", m.ssim},
            {"flip", m.flip},
            {"fail_fraction", s.fail_fraction}};
}

namespace {

json result_json(const RendererResult& r) {
    json j = {{"renderer", r.renderer}, {"status", r.status},   {"reason", r.reason},
              {"time_s", r.time_s},     {"cached", r.cached},   {"log", r.log},
              {"image", r.image},       {"heatmap", r.heatmap}, {"exr", r.exr},
              {"profile", r.profile},   {"regions", r.regions}};
    if (r.metrics) {
        json m = metrics_json(r.metrics->interior);  // the gate: interior pixels
        m["edge"] = metrics_json(r.metrics->edge);
        m["all"] = metrics_json(r.metrics->all);
        j["metrics"] = m;
    } else {
        j["metrics"] = nullptr;
    }
    j["differences"] = json::array();
    for (const auto& d : r.differences) {
        json jd = {{"id", d.id}, {"detail", d.detail}, {"scope", d.scope}};
        if (d.scope != "measurement") {
            jd["pixels"] = d.pixels;
            jd["explained"] = d.explained;
            jd["max_error"] = d.max_error;
            jd["mean_error"] = d.mean_error;
            jd["predicted"] = d.predicted ? json(*d.predicted) : json("unbounded");
        }
        j["differences"].push_back(jd);
    }
    return j;
}

int severity(const std::string& status) {
    return status == "fail"         ? 0
           : status == "error"      ? 1
           : status == "difference" ? 2
           : status == "new"        ? 3
           : status == "skipped"    ? 4
                                    : 5;
}

std::string fmt_num(double v) {
    return fmt::format("{:.3g}", v);
}

std::string metrics_cell(const RendererResult& r) {
    if (!r.metrics) return "";
    const auto& m = r.metrics->interior;
    const auto& s = m.pointwise;
    return fmt::format(
        "<table class=m><tr><th></th><th>interior</th><th>edge</th><th>all</th></tr>"
        "<tr><td>max abs</td><td>{}</td><td>{}</td><td>{}</td></tr>"
        "<tr><td>max rel</td><td>{}</td><td>{}</td><td>{}</td></tr>"
        "<tr><td>RMSE</td><td>{}</td><td>{}</td><td>{}</td></tr>"
        "<tr><td>SSIM</td><td>{}</td><td>{}</td><td>{}</td></tr>"
        "<tr><td>FLIP</td><td>{}</td><td>{}</td><td>{}</td></tr>"
        "<tr><td>pixels</td><td>{}</td><td>{}</td><td>{}</td></tr></table>"
        "<div class=small>max at ({}, {}, {})</div>",
        fmt_num(s.max_abs), fmt_num(r.metrics->edge.pointwise.max_abs),
        fmt_num(r.metrics->all.pointwise.max_abs), fmt_num(s.max_rel),
        fmt_num(r.metrics->edge.pointwise.max_rel), fmt_num(r.metrics->all.pointwise.max_rel),
        fmt_num(s.rmse), fmt_num(r.metrics->edge.pointwise.rmse),
        fmt_num(r.metrics->all.pointwise.rmse), fmt_num(m.ssim), fmt_num(r.metrics->edge.ssim),
        fmt_num(r.metrics->all.ssim), fmt_num(m.flip), fmt_num(r.metrics->edge.flip),
        fmt_num(r.metrics->all.flip), s.pixels, r.metrics->edge.pointwise.pixels,
        r.metrics->all.pointwise.pixels, s.max_at[0], s.max_at[1],
        s.max_at[2] >= 0 ? std::string(1, "RGB"[s.max_at[2]]) : std::string("-"));
}

// The differences that took part, with their sizes, for the summary's why column.
std::string why_differences(const RendererResult& r) {
    std::string out;
    for (const auto& d : r.differences) {
        if (d.scope == "measurement") continue;
        out += fmt::format("{}{}: region {} px, max {}, predicted {}", out.empty() ? "" : "; ",
                           d.id, d.pixels, fmt_num(d.max_error),
                           d.predicted ? "<= " + fmt_num(*d.predicted) : "unbounded");
    }
    return out.empty() ? "" : "<br><span class=small>" + html_escape(out) + "</span>";
}

std::string difference_text(const NamedDifference& d) {
    if (d.scope == "measurement") return d.detail;
    return fmt::format("{}; {} interior px{}, max |error| {} (mean {}) inside, predicted {}{}",
                       d.detail, d.pixels, d.scope == "global" ? " (every pixel)" : "",
                       fmt_num(d.max_error), fmt_num(d.mean_error),
                       d.predicted ? "<= " + fmt_num(*d.predicted) : std::string("unbounded"),
                       d.explained ? fmt::format(", explains {} px", d.explained) : "");
}

std::string provenance_html(const json& p) {
    if (!p.is_object()) return "";
    std::string h = "<details><summary>provenance</summary><table class=m>";
    for (const auto& [k, v] : p.items())
        h += "<tr><td>" + html_escape(k) + "</td><td>" +
             html_escape(v.is_string() ? v.get<std::string>() : v.dump()) + "</td></tr>";
    return h + "</table></details>";
}

}  // namespace

json report_json(const std::vector<SceneReport>& scenes, const json& provenance) {
    json out;
    out["format"] = "shadeval-report/1";
    if (!provenance.is_null()) out["provenance"] = provenance;
    out["scenes"] = json::array();
    std::map<std::string, std::map<std::string, int>> by_renderer;
    std::map<std::string, int> by_status;
    for (const auto& s : scenes) {
        json js = {{"name", s.name},
                   {"file", s.file},
                   {"description", s.description},
                   {"reference_image", s.reference_image}};
        js["results"] = json::array();
        for (const auto& r : s.results) {
            js["results"].push_back(result_json(r));
            by_renderer[r.renderer][r.status]++;
            by_status[r.status]++;
        }
        out["scenes"].push_back(js);
    }
    out["summary"] = {
        {"scenes", scenes.size()}, {"by_status", by_status}, {"by_renderer", by_renderer}};
    return out;
}

std::string report_html(const std::vector<SceneReport>& scenes, const json& summary,
                        const json& provenance) {
    std::string h;
    h += R"(<!doctype html><html lang=en><head><meta charset=utf-8><title>shadeval report</title>
<style>
body{font:14px/1.4 sans-serif;margin:1.5em;color:#222;background:#fafafa}
h1{font-size:1.6em}h2{font-size:1.2em;margin-top:2em;border-top:1px solid #ccc;padding-top:.8em}
table{border-collapse:collapse}td,th{padding:3px 8px;border:1px solid #ddd;text-align:left;vertical-align:top}
.pass{background:#d8f5d0}.fail{background:#f9c9c4}.error{background:#f7b267}.difference{background:#fbe9a8}.skipped{background:#e4e4e4}.new{background:#cfe3f7}
.small{font-size:12px;color:#555}table.m td,table.m th{font-size:12px;padding:1px 5px}
.renders{display:flex;flex-wrap:wrap;gap:14px}.card{background:#fff;border:1px solid #ddd;padding:8px}
.card img{image-rendering:pixelated;max-width:360px;display:block}
.swap{position:relative}.swap img.ref{position:absolute;top:0;left:0;opacity:0}.swap:hover img.ref{opacity:1}
</style></head><body>
<h1>shadeval validation report</h1>
<p>Every renderer is compared against the reference renderer (double precision, the spec's
formulas) on <b>interior</b> pixels, as the spec defines them; edge pixels are reported, never
gated. <b>difference</b> means the renderer cannot represent the scene exactly: every interior
pixel outside the named differences' regions passes, and inside them the gap stays within each
difference's predicted size (or the difference is unbounded); anything else is <b>fail</b>.
Hover over a render to see the reference in its place.</p>
)";
    if (provenance.is_object() && provenance.contains("generation"))
        h += "<meta name=shadeval-generation content=\"" +
             html_escape(provenance["generation"].get<std::string>()) + "\">";
    h += provenance_html(provenance);
    h += "<h2>Summary</h2><p>";
    if (summary.contains("by_renderer"))
        for (const auto& [renderer, counts] : summary["by_renderer"].items()) {
            h += "<b>" + html_escape(renderer) + "</b>: ";
            for (const auto& [status, n] : counts.items())
                h += fmt::format("<span class={}>{} {}</span> ", html_escape(status), n.get<int>(),
                                 html_escape(status));
            h += "&nbsp; ";
        }
    h += "</p>";
    // The summary table, failures first.
    struct Row {
        const SceneReport* scene;
        const RendererResult* result;
    };
    std::vector<Row> rows;
    for (const auto& s : scenes)
        for (const auto& r : s.results) rows.push_back({&s, &r});
    std::stable_sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) {
        return severity(a.result->status) < severity(b.result->status);
    });
    h += "<table><tr><th>scene</th><th>renderer</th><th>status</th><th>interior max abs</th>"
         "<th>interior max rel</th><th>FLIP</th><th>time (s)</th><th>why</th></tr>\n";
    for (const auto& row : rows) {
        const auto& r = *row.result;
        const std::string id = row.scene->name;
        h += fmt::format(
            "<tr class={}><td><a "
            "href=\"#{}\">{}</a></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
            "<td>{}</td><td>{:.2f}{}</td><td>{}</td></tr>\n",
            html_escape(r.status), html_escape(id), html_escape(id), html_escape(r.renderer),
            html_escape(r.status), r.metrics ? fmt_num(r.metrics->interior.pointwise.max_abs) : "",
            r.metrics ? fmt_num(r.metrics->interior.pointwise.max_rel) : "",
            r.metrics ? fmt_num(r.metrics->interior.flip) : "", r.time_s,
            r.cached ? " (cached)" : "", html_escape(r.reason) + why_differences(r));
    }
    h += "</table>\n";
    for (const auto& s : scenes) {
        h += fmt::format("<h2 id=\"{}\">{}</h2><p>{}</p><p class=small>{}</p><div class=renders>",
                         html_escape(s.name), html_escape(s.name), html_escape(s.description),
                         html_escape(s.file));
        if (!s.reference_image.empty())
            h += fmt::format(
                "<div class=card><b>reference</b><img src=\"{}\" alt=\"reference\"></div>",
                html_escape(s.reference_image));
        for (const auto& r : s.results) {
            if (parse_renderer(r.renderer) == RendererId::Reference) continue;
            h += fmt::format("<div class=\"card {}\"><b>{}</b>: {}<br>", html_escape(r.status),
                             html_escape(r.renderer), html_escape(r.status));
            if (!r.image.empty())
                h += fmt::format(
                    "<div class=swap><img src=\"{}\" alt=\"{}\"><img class=ref src=\"{}\" "
                    "alt=\"reference\"></div>",
                    html_escape(r.image), html_escape(r.renderer), html_escape(s.reference_image));
            if (!r.heatmap.empty())
                h += fmt::format(
                    "<div class=small>|difference|, log scale: black 1e-6, orange 1e-4, yellow "
                    "0.1</div><img src=\"{}\" "
                    "alt=\"heat map\">",
                    html_escape(r.heatmap));
            if (!r.regions.empty())
                h += fmt::format(
                    "<div class=small>regions of the named differences over the heat map: "
                    "cyan bounded, magenta unbounded</div><img src=\"{}\" alt=\"regions\">",
                    html_escape(r.regions));
            if (!r.profile.empty())
                h += fmt::format(
                    "<div class=small>intensity profile across the highlight</div>"
                    "<img src=\"{}\" alt=\"profile\">",
                    html_escape(r.profile));
            h += metrics_cell(r);
            h += "<div class=small>" + html_escape(r.reason) + "</div>";
            if (!r.differences.empty()) {
                h += "<ul class=small>";
                for (const auto& d : r.differences)
                    h += "<li><b>" + html_escape(d.id) +
                         "</b>: " + html_escape(difference_text(d)) + "</li>";
                h += "</ul>";
            }
            if (!r.log.empty()) h += "<pre class=small>" + html_escape(r.log) + "</pre>";
            h += "</div>";
        }
        h += "</div>\n";
    }
    h += "</body></html>\n";
    return h;
}

}  // namespace shadeval
