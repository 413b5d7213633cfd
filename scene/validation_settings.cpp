#include "scene/validation_settings.h"

#include <cmath>

#include <fmt/format.h>

#include "core/renderer_id.h"

namespace shadeval {

namespace {

bool is_external_name(const std::string& key) {
    const auto id = parse_renderer(key);
    return id && is_external(*id);
}

using json = nlohmann::json;

bool comment(const std::string& key) {
    return !key.empty() && key[0] == '_';
}

bool parse_number(const json& v, const std::string& path, double lo, double hi,
                  std::optional<double>& out, std::string& error) {
    if (!v.is_number()) {
        error = fmt::format("{}: expected a number, got {}", path, v.type_name());
        return false;
    }
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi) {
        error =
            hi == INFINITY
                ? fmt::format("{}: expected a finite number >= {}, got {}", path, lo, v.dump())
                : fmt::format("{}: expected a number in [{}, {}], got {}", path, lo, hi, v.dump());
        return false;
    }
    out = x;
    return true;
}

bool parse_gate(const json& v, const std::string& path, GateOverride& out, std::string& error,
                bool top) {
    if (!v.is_object()) {
        error = fmt::format("{}: expected an object, got {}", path, v.type_name());
        return false;
    }
    for (auto it = v.begin(); it != v.end(); ++it) {
        const std::string& key = it.key();
        const std::string at = path + "." + key;
        if (comment(key)) continue;
        if (key == "tolerance") {
            if (!parse_number(*it, at, 0.0, INFINITY, out.tolerance, error)) return false;
        } else if (key == "fail_percent") {
            if (!parse_number(*it, at, 0.0, 100.0, out.fail_percent, error)) return false;
        } else if (!top || !is_external_name(key)) {
            error = fmt::format("{}: unknown key (expected {})", at,
                                top ? "tolerance, fail_percent, povray, blender or blender-physical"
                                    : "tolerance or fail_percent");
            return false;
        }
    }
    return true;
}

}  // namespace

bool parse_validation_settings(const json& validation, ValidationSettings& out,
                               std::string& error) {
    out = {};
    if (validation.is_null()) return true;
    if (!parse_gate(validation, "validation", out.all, error, true)) return false;
    for (const std::string& r : renderer_names(/*external_only=*/true))
        if (validation.contains(r) &&
            !parse_gate(validation[r], "validation." + r, out.renderer[r], error, false))
            return false;
    return true;
}

}  // namespace shadeval
