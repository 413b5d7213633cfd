#include "validate/report.h"

#include <algorithm>
#include <map>

#include <fmt/format.h>

#include "core/html.h"
#include "core/renderer_id.h"
#include "validate/report_page.h"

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
    j["gate"] = r.gate;
    j["translation"] = r.translation;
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

std::string provenance_html(const json& p) {
    if (!p.is_object()) return "";
    std::string h = "<table class=m>";
    for (const auto& [k, v] : p.items())
        h += "<tr><td>" + html_escape(k) + "</td><td>" +
             html_escape(v.is_string() ? v.get<std::string>() : v.dump()) + "</td></tr>";
    return h + "</table>";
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
                   {"reference_image", s.reference_image},
                   {"viewer_data", s.viewer_data},
                   {"width", s.width},
                   {"height", s.height}};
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

namespace {

// The columns: every renderer that has a result, in the order of kAllRenderers with the
// baseline after the reference.
std::vector<std::string> matrix_columns(const std::vector<SceneReport>& scenes) {
    std::vector<std::string> order = {std::string(renderer_name(RendererId::Reference)),
                                      "baseline"};
    for (const RendererId id : kAllRenderers)
        if (id != RendererId::Reference) order.emplace_back(renderer_name(id));
    std::vector<std::string> out;
    for (const auto& name : order)
        for (const auto& s : scenes)
            if (std::any_of(s.results.begin(), s.results.end(),
                            [&](const RendererResult& r) { return r.renderer == name; })) {
                out.push_back(name);
                break;
            }
    return out;
}

int worst_severity(const SceneReport& s) {
    int worst = 5;
    for (const auto& r : s.results) worst = std::min(worst, severity(r.status));
    return worst;
}

// The number the gate judged: the interior max |delta| (relative to max(1, |ref|) where the
// gate is relative), against the tolerance.
std::string gate_number(const RendererResult& r) {
    if (!r.metrics) return "";
    const auto& p = r.metrics->interior.pointwise;
    if (r.gate.is_object()) {
        const bool relative = r.gate.value("relative", false);
        return fmt::format("{} / {}", fmt_num(relative ? p.max_rel : p.max_abs),
                           fmt_num(r.gate.value("tolerance", 0.0)));
    }
    return "max " + fmt_num(p.max_abs);
}

std::string matrix_cell(const SceneReport& s, const RendererResult& r) {
    const std::string image = r.image.empty() && parse_renderer(r.renderer) == RendererId::Reference
                                  ? s.reference_image
                                  : r.image;
    std::string h = fmt::format(
        "<td class=\"cell {0}\" data-renderer=\"{1}\" data-status=\"{0}\" title=\"{2}\">"
        "<a href=\"#scene={3}&amp;renderer={1}\">",
        html_escape(r.status), html_escape(r.renderer), html_escape(r.reason), html_escape(s.name));
    if (!image.empty())
        h += fmt::format("<img class=thumb src=\"{}\" alt=\"{} {}\">", html_escape(image),
                         html_escape(s.name), html_escape(r.renderer));
    h += fmt::format("<span class=st>{}</span>", html_escape(r.status));
    const std::string number = gate_number(r);
    if (!number.empty()) h += "<span class=gate>" + html_escape(number) + "</span>";
    if (parse_renderer(r.renderer) == RendererId::Reference)
        h += fmt::format("<span class=gate>{:.2f} s{}</span>", r.time_s,
                         r.cached ? " (cached)" : "");
    return h + "</a></td>";
}

std::string summary_html(const json& summary) {
    std::string h = "<div id=summary>";
    if (summary.contains("by_status"))
        for (const auto& [status, n] : summary["by_status"].items())
            h += fmt::format("<span class=\"count {0}\" data-status=\"{0}\"><b>{1}</b> {0}</span>",
                             html_escape(status), n.get<int>());
    h += fmt::format("<span class=count><b>{}</b> scenes</span></div>", summary.value("scenes", 0));
    if (summary.contains("by_renderer")) {
        h += "<table class=m id=by-renderer>";
        for (const auto& [renderer, counts] : summary["by_renderer"].items()) {
            h += "<tr><th>" + html_escape(renderer) + "</th><td>";
            for (const auto& [status, n] : counts.items())
                h += fmt::format("<span class={}>{} {}</span> ", html_escape(status), n.get<int>(),
                                 html_escape(status));
            h += "</td></tr>";
        }
        h += "</table>";
    }
    return h;
}

// report.json as a JavaScript-inert text for a <script type=application/json>: '<' only
// occurs inside JSON strings, where \u003c means the same, so no "</script>" can close it.
std::string embedded_json(const json& j) {
    const std::string text = j.dump(-1, ' ', false, json::error_handler_t::replace);
    std::string out;
    out.reserve(text.size());
    for (char c : text) out += c == '<' ? std::string("\\u003c") : std::string(1, c);
    return out;
}

}  // namespace

std::string report_html(const std::vector<SceneReport>& scenes, const json& report) {
    const json provenance = report.value("provenance", json(nullptr));
    const json summary = report.value("summary", json::object());
    std::string h =
        "<!doctype html><html lang=en><head><meta charset=utf-8>"
        "<meta name=viewport content=\"width=device-width\">"
        "<title>shadeval report</title>\n";
    if (provenance.is_object() && provenance.contains("generation"))
        h += "<meta name=shadeval-generation content=\"" +
             html_escape(provenance["generation"].get<std::string>()) + "\">\n";
    h += "<style>\n" + std::string(kReportPageCss) + "</style></head><body>\n";
    h += R"(<header><h1>shadeval validation report</h1>
<nav><a href="#overview">overview</a> <a href="#bench" data-needs=bench>bench</a> <a href="#stress" data-needs=stress>stress</a> <a href="#provenance">provenance</a></nav>
</header>
<p class=intro>Every renderer is compared against the reference renderer (double precision, the
spec's formulas) on <b>interior</b> pixels, as the spec defines them; edge pixels are reported,
never gated. <b>difference</b> means the renderer cannot represent the scene exactly: every
interior pixel outside the named differences' regions passes, and inside them the gap stays
within each difference's predicted size (or the difference is unbounded); anything else is
<b>fail</b>. Each cell shows the gate's number: the interior max |&Delta;| (relative where the
gate is) against the tolerance. Click a cell for the scene's viewer.</p>
)";
    h += "<section id=overview><h2>Overview</h2>" + summary_html(summary);
    const std::vector<std::string> columns = matrix_columns(scenes);
    h += "<div id=filters><label>status <select id=filter-status><option value=\"\">all</option>"
         "<option value=fail>fail (and error)</option><option value=difference>difference"
         "</option><option value=pass>pass</option><option value=not-pass>not pass</option>"
         "</select></label> <label>renderer <select id=filter-renderer><option value=\"\">all"
         "</option>";
    for (const auto& c : columns)
        h += fmt::format("<option value=\"{0}\">{0}</option>", html_escape(c));
    h += "</select></label> <label>text <input id=filter-text type=search "
         "placeholder=\"scene, reason, difference\"></label> <span id=filter-count></span></div>";
    h += "<table id=matrix><thead><tr><th>scene</th>";
    for (const auto& c : columns)
        h += fmt::format("<th data-renderer=\"{0}\">{0}</th>", html_escape(c));
    h += "</tr></thead><tbody>\n";
    std::vector<const SceneReport*> rows;
    for (const auto& s : scenes) rows.push_back(&s);
    std::stable_sort(rows.begin(), rows.end(), [](const SceneReport* a, const SceneReport* b) {
        return worst_severity(*a) < worst_severity(*b);
    });
    for (const SceneReport* s : rows) {
        // The text filter searches the scene's name, description, reasons and differences.
        std::string text = s->name + " " + s->description;
        for (const auto& r : s->results) {
            text += " " + r.reason;
            for (const auto& d : r.differences) text += " " + d.id;
        }
        h += fmt::format(
            "<tr class=row data-scene=\"{0}\" data-text=\"{1}\"><th title=\"{2}\"><a "
            "href=\"#scene={0}\">{0}</a><div class=small>{2}</div></th>",
            html_escape(s->name), html_escape(text), html_escape(s->description));
        for (const auto& c : columns) {
            const auto it = std::find_if(s->results.begin(), s->results.end(),
                                         [&](const RendererResult& r) { return r.renderer == c; });
            h += it == s->results.end()
                     ? fmt::format("<td class=\"cell none\" data-renderer=\"{}\"></td>",
                                   html_escape(c))
                     : matrix_cell(*s, *it);
        }
        h += "</tr>\n";
    }
    h += "</tbody></table></section>\n";
    h += "<section id=scene-view hidden></section>\n";
    h +=
        "<section id=provenance><h2>Provenance</h2>" + provenance_html(provenance) + "</section>\n";
    h += "<script type=\"application/json\" id=shadeval-report>" + embedded_json(report) +
         "</script>\n<script>\n" + std::string(kReportPageJs) + "</script>\n";
    h += "</body></html>\n";
    return h;
}

std::string stress_section_html(const json& stress, const std::string& page) {
    auto text = [](const json& v) {
        return html_escape(v.is_string()         ? v.get<std::string>()
                           : v.is_number_float() ? fmt_num(v.get<double>())
                                                 : v.dump());
    };
    const bool pass = stress.value("pass", false);
    std::string h = fmt::format(
        "<section id=stress><h2>Stress summary</h2><p>seed {}, <b>{}</b> cases, NaN {}, Inf {}, "
        "acne fraction {}: <span class={}>{}</span> &mdash; <a href=\"{}\">the full stress "
        "page</a></p>",
        text(stress.value("seed", json())), text(stress.value("cases", json())),
        text(stress.value("nan", json())), text(stress.value("inf", json())),
        text(stress.value("acne_fraction", json())), pass ? "pass" : "fail",
        pass ? "every stated bound holds" : "a stated bound fails", html_escape(page));
    if (stress.contains("bounds") && stress["bounds"].is_array()) {
        h += "<table class=m><tr><th>bound</th><th>value</th><th>limit</th><th>result</th></tr>";
        for (const auto& b : stress["bounds"]) {
            const bool ok = b.value("pass", false);
            h += fmt::format("<tr class={}><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                             ok ? "pass" : "fail", text(b.value("name", json(""))),
                             text(b.value("value", json())), text(b.value("limit", json())),
                             ok ? "pass" : "fail");
        }
        h += "</table>";
    }
    if (stress.contains("external") && stress["external"].is_object())
        for (const auto& [renderer, r] : stress["external"].items()) {
            std::map<std::string, int> verdicts;
            if (r.contains("scenes"))
                for (const auto& s : r["scenes"])
                    verdicts[s.value("verdict", s.value("status", std::string("?")))]++;
            h += "<p><b>" + html_escape(renderer) + "</b> on the adversarial scenes: ";
            for (const auto& [v, n] : verdicts)
                h += fmt::format("<span class={0}>{1} {0}</span> ", html_escape(v), n);
            h += "</p>";
        }
    return h + "</section>\n";
}

}  // namespace shadeval
