// DIR/index.html of `shadeval stress`: the bounds with pass/fail first, then the tables a
// reader needs to see where precision runs out (errors per formula, acne and leaks per
// precision x placement x range, the claims, watertightness, external renderers).
#include <fmt/format.h>

#include "core/html.h"
#include "reference/stress/stress.h"

namespace shadeval {
namespace {

using json = nlohmann::json;

std::string num(const json& v) {
    if (v.is_number_integer() || v.is_number_unsigned()) return fmt::format("{}", v.get<int64_t>());
    if (v.is_number()) return fmt::format("{:.3g}", v.get<double>());
    if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
    if (v.is_string()) return html_escape(v.get<std::string>());
    return html_escape(v.dump());
}

const char* kStyle = R"(<style>
body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px}
table{border-collapse:collapse;margin:0.5em 0 1.5em}
td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}
th{background:#f4f4f4} td.l,th.l{text-align:left}
.pass{color:#070} .fail{color:#b00;font-weight:bold} .warn{color:#a60}
</style>)";

}  // namespace

std::string stress_html(const json& r) {
    std::string h =
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>shadeval stress</title>";
    h += kStyle;
    h += "</head><body><h1>shadeval stress</h1>";
    const bool pass = r.value("pass", false);
    h += fmt::format(
        "<p>seed {}, scale {}, <b>{}</b> cases, NaN {}, Inf {}, acne fraction (all pairs) {}. "
        "Verdict: <span class=\"{}\">{}</span></p>",
        num(r["seed"]), num(r["scale"]), num(r["cases"]), num(r["nan"]), num(r["inf"]),
        num(r["acne_fraction"]), pass ? "pass" : "fail", pass ? "PASS" : "FAIL");

    h += "<h2>Stated bounds</h2><table><tr><th class=l>bound</th><th>value</th><th>limit</th>"
         "<th>result</th><th class=l>what</th></tr>";
    for (const auto& b : r["bounds"])
        h += fmt::format(
            "<tr><td class=l>{}</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td><td "
            "class=l>{}</td></tr>",
            html_escape(b["name"].get<std::string>()), num(b["value"]), num(b["limit"]),
            b["pass"].get<bool>() ? "pass" : "fail", b["pass"].get<bool>() ? "pass" : "FAIL",
            html_escape(b["what"].get<std::string>()));
    h += "</table>";

    h += "<h2>Errors per formula (against long double on the same rounded inputs)</h2>"
         "<table><tr><th class=l>formula</th><th>float max rel</th><th>float max ulps</th>"
         "<th>double max rel</th><th>double max ulps</th><th>cases</th></tr>";
    if (r.contains("errors") && r["errors"].contains("double"))
        for (const auto& [name, d] : r["errors"]["double"].items()) {
            const json& f = r["errors"]["float"][name];
            h += fmt::format(
                "<tr><td "
                "class=l>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                html_escape(name), num(f["max_rel"]), num(f["max_ulps"]), num(d["max_rel"]),
                num(d["max_ulps"]), num(d["cases"]));
        }
    h += "</table>";

    h += "<h2>Acne (lone convex objects; pairs of pixel and light with true N&middot;L &gt; "
         "1e-6 marked occluded)</h2><table><tr><th class=l>precision</th><th "
         "class=l>placement</th><th>range</th><th class=l>shape</th><th>pairs</th><th>acne</th>"
         "<th>max true N&middot;L of acne</th><th>missed</th></tr>";
    auto cells = [&](const char* kind, const char* title) {
        std::string t = fmt::format(
            "<h2>{}</h2><table><tr><th class=l>precision</th><th class=l>"
            "placement</th><th>range</th><th class=l>occluder</th>"
            "<th>pairs</th><th>bad</th></tr>",
            title);
        for (const auto& [prec, pl] : r["acne"]["detail"].items())
            for (const auto& [place, ranges] : pl.items())
                for (const auto& [range, v] : ranges.items()) {
                    if (!v.contains(kind)) continue;
                    for (const auto& [shape, c] : v[kind].items())
                        t += fmt::format(
                            "<tr><td class=l>{}</td><td class=l>{}</td><td>{}</td><td "
                            "class=l>{}</td><td>{}</td><td class=\"{}\">{}</td></tr>",
                            prec, place, range, shape, num(c["eligible"]),
                            c["bad"].get<uint64_t>() ? "fail" : "pass", num(c["bad"]));
                }
        return t + "</table>";
    };
    for (const auto& [prec, pl] : r["acne"]["detail"].items())
        for (const auto& [place, ranges] : pl.items())
            for (const auto& [range, v] : ranges.items()) {
                if (!v.contains("acne")) continue;
                for (const auto& [shape, c] : v["acne"].items())
                    h += fmt::format(
                        "<tr><td class=l>{}</td><td class=l>{}</td><td>{}</td><td "
                        "class=l>{}</td><td>{}</td><td "
                        "class=\"{}\">{}</td><td>{}</td><td>{}</td></tr>",
                        prec, place, range, shape, num(c["eligible"]),
                        c["bad"].get<uint64_t>() ? "fail" : "pass", num(c["bad"]),
                        num(c["max_true_n_dot_l_of_bad"]), num(c["missed"]));
            }
    h += "</table>";
    h += fmt::format("<p>Float's stated range: {}</p>",
                     html_escape(r["float_stated_range"].value("note", std::string())));
    h += cells("leak", "Light leaking (plane pairs certainly in the occluder's shadow, lit)");
    h += cells("false_shadow", "False shadows (plane pairs certainly lit, marked occluded)");
    h += cells("contact_acne", "Acne on the resting occluder");

    const json& c = r["claims"];
    h += "<h2>The notes' claims</h2><table>";
    for (const char* k : {"coplanar_half_angle_max_dev", "noncoplanar_violations", "coplanar_cases",
                          "noncoplanar_cases", "noncoplanar_min_margin_rad"})
        h += fmt::format("<tr><td class=l>{}</td><td>{}</td></tr>", k, num(c[k]));
    h += "</table><h3>Blinn(4n) vs Phong(n), coplanar (&alpha; = &phi;/2)</h3><table><tr><th>n</th>"
         "<th>max |difference|</th><th>at &phi; (rad)</th><th>n &times; max</th></tr>";
    for (const auto& row : c["blinn_phong4n"]["coplanar"])
        h += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>", num(row["n"]),
                         num(row["max_abs_diff"]), num(row["at_phi_rad"]),
                         num(row["n_times_max_diff"]));
    h += "</table><table><tr><th>n (random, off the plane)</th><th>max |difference|</th></tr>";
    for (const auto& row : c["blinn_phong4n"]["noncoplanar_random"])
        h +=
            fmt::format("<tr><td>{}</td><td>{}</td></tr>", num(row["n"]), num(row["max_abs_diff"]));
    h += "</table>";

    const json& w = r["watertight"];
    h += fmt::format(
        "<h2>Watertightness</h2><p>{} rays at shared edges and vertices, <span "
        "class=\"{}\">{} slipped</span>.</p>",
        num(w["rays"]), w["slipped"].get<uint64_t>() ? "fail" : "pass", num(w["slipped"]));

    h += "<h2>External renderers</h2>";
    if (!r.contains("external") || r["external"].empty()) {
        h += "<p>Not run (--renderers reference).</p>";
    } else {
        h += "<table><tr><th class=l>renderer</th><th class=l>scene</th><th class=l>status</th>"
             "<th>max interior error</th><th>fraction &gt; 1e-4</th><th class=l>named model "
             "differences / error</th></tr>";
        for (const auto& [name, e] : r["external"].items()) {
            if (e.contains("error")) {
                h += fmt::format(
                    "<tr><td class=l>{}</td><td class=l>-</td><td class=fail>{}</td>"
                    "<td></td><td></td><td class=l>{}</td></tr>",
                    html_escape(name), "error", html_escape(e["error"].get<std::string>()));
                continue;
            }
            for (const auto& s : e["scenes"]) {
                const bool ok = s.value("status", "") == "agrees";
                std::string diffs;
                if (s.contains("error")) diffs = html_escape(s["error"].get<std::string>());
                for (const auto& d : s.value("differences", json::array()))
                    diffs += html_escape(d.get<std::string>()) + " ";
                h += fmt::format(
                    "<tr><td class=l>{}</td><td class=l>{}</td><td class=\"{}\">{}</td><td>{}</td>"
                    "<td>{}</td><td class=l>{}</td></tr>",
                    html_escape(name), html_escape(s["scene"].get<std::string>()),
                    ok ? "pass" : "warn", html_escape(s.value("status", "")),
                    num(s.value("max_interior_error", json())),
                    num(s.value("fail_fraction", json())), diffs);
            }
        }
        h += "</table>";
    }
    if (r.contains("scene_files")) {
        h += "<h2>Scene files (float and double renders)</h2><table><tr><th class=l>file</th>"
             "<th>NaN</th><th>Inf</th><th>interior pixels</th><th>float vs double max</th>"
             "<th>flipped</th></tr>";
        for (const auto& f : r["scene_files"]) {
            if (f.contains("error")) {
                h += fmt::format("<tr><td class=l>{}</td><td class=fail colspan=5>{}</td></tr>",
                                 html_escape(f["file"].get<std::string>()),
                                 html_escape(f["error"].get<std::string>()));
                continue;
            }
            const bool bad = f["nan"].get<uint64_t>() + f["inf"].get<uint64_t>() > 0;
            h += fmt::format(
                "<tr><td class=l>{}</td><td class=\"{}\">{}</td><td>{}</td><td>{}</td>"
                "<td>{}</td><td>{}</td></tr>",
                html_escape(f["file"].get<std::string>()), bad ? "fail" : "pass", num(f["nan"]),
                num(f["inf"]), num(f["interior_pixels"]),
                num(f["float_vs_double_max_interior_error"]), num(f["interior_pixels_flipped"]));
        }
        h += "</table>";
    }
    h += "<p>Everything here is in <code>stress.json</code>; how cases are made and why each bound "
         "is what it is: <code>docs/stress.md</code>.</p></body></html>\n";
    return h;
}

}  // namespace shadeval
