#include "validate/bench_report.h"

#include <map>
#include <optional>

#include <fmt/format.h>

#include "core/html.h"
#include "core/image_io.h"
#include "core/renderer_id.h"
#include "validate/bench_points.h"
#include "validate/printf_string.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

const char* colour_for(const std::string& family) {
    static const std::map<std::string, const char*> c = {
        {"reference double", "#1f5fbf"}, {"reference double adaptive", "#1f5fbf"},
        {"reference float", "#3aa7d9"},  {"reference float adaptive", "#3aa7d9"},
        {"povray -A", "#d9480f"},        {"povray adaptive (+AM2)", "#d9480f"},
        {"blender matched", "#2b8a3e"},  {"blender physical", "#9c36b5"}};
    const auto it = c.find(family);
    return it == c.end() ? "#444" : it->second;
}

std::string num(const json& v, const char* f = "{:.3g}") {
    return v.is_number() ? fmt::format(fmt::runtime(f), v.get<double>()) : "–";
}

}  // namespace

// One panel per scene, one series per setting family, points in the order measured.
std::vector<PlotPanel> bench_panels(const json& bench) {
    std::vector<PlotPanel> panels;
    for (const auto& s : bench["scenes"]) {
        if (!s.contains("scene")) continue;
        PlotPanel panel;
        panel.title = fmt::format("{} ({}x{}), {} threads", s["scene"].get<std::string>(),
                                  s["width"].get<int>(), s["height"].get<int>(),
                                  bench["machine"]["threads"].get<int>());
        std::map<std::string, size_t> series_of;
        for (const auto& r : bench["runs"]) {
            if (r["scene"] != s["scene"] || !r["time_s"].is_number()) continue;
            const std::string name = r["renderer"].get<std::string>();
            const std::optional<RendererId> id = parse_renderer(name);
            const std::string family =
                id ? bench_family(*id, r.value("params", json::object())) : name;
            if (!series_of.count(family)) {
                series_of[family] = panel.series.size();
                panel.series.push_back(
                    {family, colour_for(family), family.find("adaptive") != std::string::npos, {}});
            }
            const double t = r["time_s"], e = r["rmse"];
            panel.series[series_of[family]].points.push_back(
                {t, e,
                 fmt::format("{} {}: {:.3g} s, RMSE {:.3g}", r["renderer"].get<std::string>(),
                             r["setting"].get<std::string>(), t, e)});
        }
        panels.push_back(std::move(panel));
    }
    return panels;
}

// The plot and the tables, as an HTML fragment (used by index.html and validate's report).
std::string bench_section_html(const json& bench) {
    std::string h = "<h2 id=bench>Run time against error</h2>\n";
    const json& m = bench["machine"];
    h += fmt::format(
        "<p>Every point is one whole <code>shadeval render</code> process (median of {} runs; "
        "min–max in the table), {} threads, on {} (starting a process alone costs {:.2f} s "
        "here). Error: RMSE against a double-precision ground truth at {} spp over all pixels. "
        "Ringed points form the Pareto front.</p>\n<img src=bench.svg alt='time against "
        "error, log-log' style='max-width:100%'>\n",
        bench["runs_per_point"].get<int>(), m["threads"].get<int>(),
        html_escape(m.value("cpu", std::string("?"))), m["process_start_s"].get<double>(),
        bench["truth_spp"].get<int>());
    for (const auto& s : bench["scenes"]) {
        if (!s.contains("ground_truth")) continue;
        const json& g = s["ground_truth"];
        h += fmt::format(
            "<h3>{}</h3><p class=small>ground truth {} spp ({:.1f} s); against it, {} spp has "
            "RMSE {:.3g} (interior {:.3g}): the convergence bound.</p>\n",
            html_escape(s["scene"].get<std::string>()), g["spp"].get<int>(),
            g["seconds"].get<double>(), g["half_spp"].get<int>(),
            g["error_of_half"]["rmse"].get<double>(),
            g["error_of_half"]["rmse_interior"].get<double>());
        h += "<table class=m><tr><th>renderer</th><th>setting</th><th>time s (min–max)</th>"
             "<th>RMSE</th><th>RMSE interior</th><th>FLIP</th><th>FLIP interior</th>"
             "<th>dominated by the reference</th></tr>\n";
        for (const auto& r : bench["runs"]) {
            if (r["scene"] != s["scene"]) continue;
            std::string dom;
            if (r.contains("error"))
                dom = "error: " + html_escape(r["error"].get<std::string>());
            else if (r.contains("dominated"))
                dom = r["dominated"].get<bool>()
                          ? fmt::format("yes, by {} (time x{:.2f})",
                                        html_escape(r["dominated_by"].get<std::string>()),
                                        r["time_ratio"].get<double>())
                          : fmt::format("<b>no</b>: time ratio {}, RMSE ratio {}",
                                        num(r["time_ratio"]), num(r["rmse_ratio"]));
            h += fmt::format(
                "<tr><td>{}</td><td>{}</td><td>{} ({}–{})</td><td>{}</td><td>{}</td><td>{}</td>"
                "<td>{}</td><td>{}</td></tr>\n",
                html_escape(r["renderer"].get<std::string>()),
                html_escape(r["setting"].get<std::string>()), num(r["time_s"]),
                num(r["time_min_s"]), num(r["time_max_s"]), num(r["rmse"]), num(r["rmse_interior"]),
                num(r["flip"]), num(r["flip_interior"]), dom);
        }
        h += "</table>\n";
        if (s.contains("optimisations")) {
            h += "<table class=m><tr><th>optimisation</th><th>setting</th><th>without s</th>"
                 "<th>with s</th><th>speedup</th><th>check</th></tr>\n";
            for (const auto& o : s["optimisations"]) {
                std::string what = o["name"].get<std::string>();
                if (o.contains("skips"))
                    for (const auto& k : o["skips"])
                        what += "<br>" + html_escape(k.get<std::string>());
                h += fmt::format(
                    "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>x{:.2f}</td><td>{}</td>"
                    "</tr>\n",
                    what, html_escape(o["setting"].get<std::string>()), num(o["time_without_s"]),
                    num(o["time_with_s"]), o["speedup"].get<double>(),
                    o["bit_identical"].get<bool>()
                        ? std::string("bit-identical")
                        : fmt::format("max abs diff {} (RMSE vs truth {} → {})",
                                      num(o["max_abs_diff"]), num(o.value("rmse_without", json())),
                                      num(o.value("rmse_with", json()))));
            }
            h += "</table>\n";
        }
    }
    return h;
}

std::string bench_index_html(const std::string& section) {
    return "<!doctype html><html lang=en><head><meta charset=utf-8><title>shadeval bench</title>"
           "<style>body{font:14px/1.4 sans-serif;margin:1.5em;color:#222}table{border-collapse:"
           "collapse;margin:.5em 0}td,th{padding:2px 6px;border:1px solid #ddd;font-size:12px;"
           "text-align:left}.small{font-size:12px;color:#555}</style></head><body>\n" +
           section + "</body></html>\n";
}

std::string bench_summary(const json& bench) {
    std::string out;
    append_printf(out, "%-22s %-17s %-26s %9s %10s  %s\n", "scene", "renderer", "setting", "time_s",
                  "rmse", "dominated by the reference");
    for (const auto& r : bench["runs"]) {
        std::string dom = "";
        if (r.contains("error"))
            dom = "ERROR: " + r["error"].get<std::string>();
        else if (r.contains("dominated"))
            dom = r["dominated"].get<bool>()
                      ? fmt::format("yes (time ratio {:.2f}, by {})", r["time_ratio"].get<double>(),
                                    r["dominated_by"].get<std::string>())
                      : fmt::format("NO (time ratio {}, rmse ratio {})", num(r["time_ratio"]),
                                    num(r["rmse_ratio"]));
        append_printf(
            out, "%-22s %-17s %-26s %9s %10s  %s\n", r["scene"].get<std::string>().c_str(),
            r["renderer"].get<std::string>().c_str(), r["setting"].get<std::string>().c_str(),
            num(r["time_s"], "{:.3f}").c_str(), num(r["rmse"]).c_str(), dom.c_str());
    }
    return out;
}

std::string write_bench_outputs(const json& j, const fs::path& out, bool with_json) {
    const std::string section = bench_section_html(j);
    const std::vector<std::pair<fs::path, std::string>> shown = {
        {out / "bench.svg", loglog_svg(bench_panels(j))}, {out / "bench-section.html", section}};
    // bench.json and index.html committed as a pair (core/image_io.h, write_report_pair): a
    // failure or a kill part-way never leaves a new bench.json beside the old page, or the
    // reverse. --replot keeps bench.json: the page and what it shows go in one batch.
    if (with_json)
        return write_report_pair(out / "bench.json", j.dump(2) + "\n", out / "index.html",
                                 bench_index_html(section), shown);
    std::vector<std::pair<fs::path, std::string>> files = shown;
    files.push_back({out / "index.html", bench_index_html(section)});
    return write_texts_atomically(files);
}

}  // namespace shadeval
