// Sub-commands of the shadeval binary. Each registers its options on the app and returns
// the function that runs it (after parsing), giving an exit code from exit_codes.h.
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

namespace shadeval {

using Command = std::function<int()>;

// A finite number in [lo, hi] ((lo, hi] when lo_open): CLI11's PositiveNumber and Range let
// nan through (every comparison with it is false), and inf past any bound.
inline CLI::Validator finite_number(double lo, double hi, bool lo_open = false) {
    const std::string range = fmt::format("{}{:g}, {:g}]", lo_open ? "(" : "[", lo, hi);
    return CLI::Validator(
        [lo, hi, lo_open, range](std::string& s) -> std::string {
            errno = 0;
            char* end = nullptr;
            const double v = std::strtod(s.c_str(), &end);
            const bool number = end != s.c_str() && *end == '\0' && errno != ERANGE;
            if (!number || !std::isfinite(v) || v > hi || (lo_open ? v <= lo : v < lo))
                return fmt::format("expected a finite number in {}, got {}", range, s);
            return {};
        },
        "NUMBER in " + range);
}

// --timeout: at most 10^6 s (11.6 days), so that the deadline cannot overflow the clock.
inline constexpr double kMaxTimeoutSeconds = 1e6;

// --povray, --blender and --timeout, the same on every command that runs an external renderer.
inline void add_external_renderer_options(CLI::App* cmd, std::string& povray, std::string& blender,
                                          double& timeout) {
    cmd->add_option("--povray", povray, "POV-Ray executable (name on PATH, or a path)")
        ->capture_default_str();
    cmd->add_option("--blender", blender, "Blender executable (name on PATH, or a path)")
        ->capture_default_str();
    cmd->add_option("--timeout", timeout, "Seconds before an external renderer is killed")
        ->check(finite_number(0.0, kMaxTimeoutSeconds, true))
        ->capture_default_str();
}

Command add_render_command(CLI::App& app);
Command add_export_command(CLI::App& app);
Command add_compare_command(CLI::App& app);
Command add_validate_command(CLI::App& app);
Command add_stress_command(CLI::App& app);
Command add_bench_command(CLI::App& app);

}  // namespace shadeval
