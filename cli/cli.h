// Sub-commands of the shadeval binary. Each registers its options on the app and returns
// the function that runs it (after parsing), giving an exit code from exit_codes.h.
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

namespace shadeval {

// The most worker threads (--threads) or scenes at once (--jobs) a command accepts: far
// above any machine here, and below what oneTBB and the per-job buffers survive (10^7
// threads crashed in TBB's arena, 65537 jobs in its task_arena).
inline constexpr int kMaxThreads = 1024;

using Command = std::function<int()>;

// This process's command line, space-separated, as a report's provenance records it.
inline std::string command_line() {
    std::ifstream in("/proc/self/cmdline", std::ios::binary);
    std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::string cmd;
    for (char c : all) cmd += c == '\0' ? ' ' : c;
    while (!cmd.empty() && cmd.back() == ' ') cmd.pop_back();
    return cmd;
}

// A finite number in [lo, hi] ((lo, hi] when lo_open): CLI11's PositiveNumber and Range let
// nan through (every comparison with it is false), and inf past any bound.
inline CLI::Validator finite_number(double lo, double hi, bool lo_open = false) {
    const std::string range = fmt::format("{}{:g}, {:g}]", lo_open ? "(" : "[", lo, hi);
    return CLI::Validator(
        [lo, hi, lo_open, range](std::string& s) -> std::string {
            errno = 0;
            char* end = nullptr;
            const double v = std::strtod(s.c_str(), &end);
            // ERANGE also flags an underflow (1e-320): a number, judged by the range below.
            const bool number = end != s.c_str() && *end == '\0';
            if (!number || !std::isfinite(v) || v > hi || (lo_open ? v <= lo : v < lo))
                return fmt::format("expected a finite number in {}, got {}", range, s);
            return {};
        },
        "NUMBER in " + range);
}

// --timeout: at most 10^6 s (11.6 days), so that the deadline cannot overflow the clock, and
// at least 1 ms (a denormal like 1e-320 s would kill every renderer at once).
inline constexpr double kMaxTimeoutSeconds = 1e6;
inline constexpr double kMinTimeoutSeconds = 1e-3;

// --povray, --blender and --timeout, the same on every command that runs an external renderer.
// --timeout is checked while parsing (finite_number echoes what was typed: "nan", "1e999");
// `readable_checks` is kept for the callers' own later checks of the other values.
inline void add_external_renderer_options(CLI::App* cmd, std::string& povray, std::string& blender,
                                          double& timeout, bool readable_checks = false) {
    cmd->add_option("--povray", povray, "POV-Ray executable (name on PATH, or a path)")
        ->capture_default_str();
    cmd->add_option("--blender", blender, "Blender executable (name on PATH, or a path)")
        ->capture_default_str();
    CLI::Option* t =
        cmd->add_option("--timeout", timeout, "Seconds before an external renderer is killed (> 0)")
            ->capture_default_str();
    t->check(finite_number(kMinTimeoutSeconds, kMaxTimeoutSeconds));
    (void)readable_checks;
}

// Whether the user gave option `name` (e.g. "--keep") on `cmd`'s command line.
inline bool given(const CLI::App* cmd, const std::string& name) {
    const CLI::Option* o = cmd->get_option_no_throw(name);
    return o != nullptr && o->count() > 0;
}

// Range checks with messages a person can read (CLI11's own print "Value 0 not in range
// 0.000000 to 17976931348623157..."). Each returns "" or "--name must be ..., got V".
inline std::string check_threads(int threads) {
    if (threads > kMaxThreads)
        return "--threads must be <= " + std::to_string(kMaxThreads) + ", got " +
               std::to_string(threads);
    return threads >= 0 ? std::string()
                        : "--threads must be >= 0 (0: all cores), got " + std::to_string(threads);
}
inline std::string check_timeout(double seconds) {
    // The value as given ("{}": the shortest text that reads back as it), not rounded.
    return seconds >= kMinTimeoutSeconds && seconds <= kMaxTimeoutSeconds
               ? std::string()
               : fmt::format("--timeout must be a number of seconds in [{:g}, {:g}], got {}",
                             kMinTimeoutSeconds, kMaxTimeoutSeconds, seconds);
}
// --spp as a render option: a square k*k with 1 <= k <= max_k.
inline std::string check_spp(int spp, int max_k) {
    int k = 1;
    while (k * k < spp && k <= max_k) ++k;
    if (spp >= 1 && k * k == spp && k <= max_k) return {};
    return fmt::format("--spp must be a square k*k >= 1, got {} (1, 4, 9, ..., {}: k <= {})", spp,
                       max_k * max_k, max_k);
}

// --pov-aa THRESHOLD:DEPTH (POV-Ray's +AM2 +A<threshold> +R<depth>): the one form shadeval
// takes, in render and (as a comma-separated list) in bench. Threshold 0..3, depth 1..9.
// Returns "" and sets threshold, depth; or the message. "0.3,2" gets a hint.
inline std::string parse_pov_aa(const std::string& s, double& threshold, int& depth) {
    const std::string expected =
        "--pov-aa takes THRESHOLD:DEPTH with a threshold in 0..3 and an integer depth in 1..9 "
        "(e.g. 0.3:2), got \"" +
        s + "\"";
    const auto colon = s.find(':');
    if (colon == std::string::npos)
        return s.find(',') != std::string::npos ? expected + " (write 0.3:2, not 0.3,2)" : expected;
    const std::string t = s.substr(0, colon), d = s.substr(colon + 1);
    char* end = nullptr;
    threshold = std::strtod(t.c_str(), &end);
    if (t.empty() || *end != '\0' || !(threshold >= 0.0 && threshold <= 3.0)) return expected;
    const long dl = std::strtol(d.c_str(), &end, 10);
    if (d.empty() || *end != '\0' || dl < 1 || dl > 9) return expected;
    depth = int(dl);
    return {};
}

Command add_render_command(CLI::App& app);
Command add_export_command(CLI::App& app);
Command add_readback_command(CLI::App& app);
Command add_compare_command(CLI::App& app);
Command add_validate_command(CLI::App& app);
Command add_merge_command(CLI::App& app);
Command add_stress_command(CLI::App& app);
Command add_bench_command(CLI::App& app);
Command add_import_command(CLI::App& app);

}  // namespace shadeval
