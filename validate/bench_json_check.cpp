#include "validate/bench_json_check.h"

#include <cmath>
#include <initializer_list>

#include <fmt/format.h>

namespace shadeval {

using json = nlohmann::json;

namespace {

// A short text of a value for the message (a huge array or string is cut).
std::string shown(const json& v) {
    std::string s =
        v.is_discarded() ? "nothing" : v.dump(-1, ' ', false, json::error_handler_t::replace);
    return s.size() > 60 ? s.substr(0, 57) + "..." : s;
}

struct Check {
    std::string error;

    bool fail(const std::string& path, const std::string& expected, const json* v) {
        if (error.empty())
            error = fmt::format("{}: expected {}, got {}", path, expected,
                                v ? shown(*v) : std::string("nothing (missing)"));
        return false;
    }
    const json* field(const json& o, const std::string& path, const char* key, bool required) {
        if (o.contains(key)) return &o[key];
        if (required) fail(path + "." + key, "a value", nullptr);
        return nullptr;
    }
    bool object(const json& o, const std::string& path, const char* key, bool required = true) {
        const json* v = field(o, path, key, required);
        return !v || v->is_object() || fail(path + "." + key, "an object", v);
    }
    bool array(const json& o, const std::string& path, const char* key, bool required = true) {
        const json* v = field(o, path, key, required);
        return !v || v->is_array() || fail(path + "." + key, "an array", v);
    }
    bool string(const json& o, const std::string& path, const char* key, bool required = true) {
        const json* v = field(o, path, key, required);
        return !v || v->is_string() || fail(path + "." + key, "a string", v);
    }
    bool boolean(const json& o, const std::string& path, const char* key, bool required = true) {
        const json* v = field(o, path, key, required);
        return !v || v->is_boolean() || fail(path + "." + key, "true or false", v);
    }
    bool integer(const json& o, const std::string& path, const char* key, long min,
                 bool required = true) {
        const json* v = field(o, path, key, required);
        if (!v) return true;
        if (v->is_number_integer() && v->get<long long>() >= min &&
            v->get<long long>() <= (1LL << 31) - 1)
            return true;
        return fail(path + "." + key, fmt::format("an integer >= {}", min), v);
    }
    // A finite number >= 0; null allowed where `nullable` (a point that failed).
    bool number(const json& o, const std::string& path, const char* key, bool required = true,
                bool nullable = false) {
        const json* v = field(o, path, key, required);
        if (!v || (nullable && v->is_null())) return true;
        if (v->is_number() && std::isfinite(v->get<double>()) && v->get<double>() >= 0.0)
            return true;
        return fail(path + "." + key,
                    nullable ? "a finite number >= 0 or null" : "a finite number >= 0", v);
    }
};

}  // namespace

std::string bench_json_error(const json& j) {
    Check c;
    if (!j.is_object()) {
        c.fail("(root)", "an object", &j);
        return c.error;
    }
    if (!c.string(j, "", "format")) return c.error.substr(1);
    if (j["format"] != "shadeval-bench/1") {
        c.fail(".format", "\"shadeval-bench/1\"", &j["format"]);
        return c.error.substr(1);
    }
    // Paths are built as ".a.b" and shown without the first dot.
    const bool top =
        c.object(j, "", "machine") && c.integer(j["machine"], ".machine", "threads", 1) &&
        c.number(j["machine"], ".machine", "process_start_s") &&
        c.string(j["machine"], ".machine", "cpu", false) && c.integer(j, "", "runs_per_point", 1) &&
        c.integer(j, "", "truth_spp", 1) && c.array(j, "", "scenes") && c.array(j, "", "runs");
    if (!top) return c.error.substr(1);
    for (size_t i = 0; i < j["scenes"].size(); ++i) {
        const json& s = j["scenes"][i];
        const std::string p = fmt::format(".scenes[{}]", i);
        if (!s.is_object()) {
            c.fail(p, "an object", &s);
            break;
        }
        if (!(c.string(s, p, "scene") && c.integer(s, p, "width", 1) &&
              c.integer(s, p, "height", 1) && c.object(s, p, "ground_truth", false) &&
              c.array(s, p, "optimisations", false)))
            break;
        if (s.contains("ground_truth")) {
            const json& g = s["ground_truth"];
            const std::string gp = p + ".ground_truth";
            if (!(c.integer(g, gp, "spp", 1) && c.number(g, gp, "seconds") &&
                  c.integer(g, gp, "half_spp", 1) && c.object(g, gp, "error_of_half") &&
                  c.number(g["error_of_half"], gp + ".error_of_half", "rmse") &&
                  c.number(g["error_of_half"], gp + ".error_of_half", "rmse_interior")))
                break;
        }
        if (s.contains("optimisations"))
            for (size_t k = 0; k < s["optimisations"].size() && c.error.empty(); ++k) {
                const json& o = s["optimisations"][k];
                const std::string op = fmt::format("{}.optimisations[{}]", p, k);
                if (!o.is_object()) {
                    c.fail(op, "an object", &o);
                    break;
                }
                if (c.string(o, op, "name") && c.string(o, op, "setting") &&
                    c.number(o, op, "time_without_s", true, true) &&
                    c.number(o, op, "time_with_s", true, true) && c.number(o, op, "speedup") &&
                    c.boolean(o, op, "bit_identical") &&
                    c.number(o, op, "max_abs_diff", false, true) &&
                    c.number(o, op, "rmse_without", false, true) &&
                    c.number(o, op, "rmse_with", false, true) && c.array(o, op, "skips", false) &&
                    o.contains("skips"))
                    for (size_t m = 0; m < o["skips"].size(); ++m)
                        if (!o["skips"][m].is_string()) {
                            c.fail(fmt::format("{}.skips[{}]", op, m), "a string", &o["skips"][m]);
                            break;
                        }
            }
        if (!c.error.empty()) break;
    }
    for (size_t i = 0; i < j["runs"].size() && c.error.empty(); ++i) {
        const json& r = j["runs"][i];
        const std::string p = fmt::format(".runs[{}]", i);
        if (!r.is_object()) {
            c.fail(p, "an object", &r);
            break;
        }
        if (!(c.string(r, p, "scene") && c.string(r, p, "renderer") && c.string(r, p, "setting") &&
              c.object(r, p, "params", false) && c.string(r, p, "error", false)))
            break;
        // A failed point has null times and errors; a measured one has them all.
        const bool failed = r.contains("error");
        for (const char* key : {"time_s", "rmse"})
            if (!c.number(r, p, key, !failed, failed)) break;
        for (const char* key :
             {"time_min_s", "time_max_s", "rmse_interior", "flip", "flip_interior"})
            if (!c.number(r, p, key, false, true)) break;
        if (!c.error.empty() || failed) continue;
        if (!c.boolean(r, p, "dominated", false) || !c.number(r, p, "time_ratio", false, true) ||
            !c.number(r, p, "rmse_ratio", false, true))
            break;
        if (r.contains("dominated") && r["dominated"].get<bool>() &&
            !(c.string(r, p, "dominated_by") && c.number(r, p, "time_ratio")))
            break;
    }
    return c.error.empty() ? "" : c.error.substr(1);
}

}  // namespace shadeval
