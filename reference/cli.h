// Sub-commands of the shadeval binary. Each registers its options on the app and returns
// the function that runs it (after parsing), giving an exit code from exit_codes.h.
#pragma once

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace shadeval {

using Command = std::function<int()>;

// --povray, --blender and --timeout, the same on every command that runs an external renderer.
inline void add_external_renderer_options(CLI::App* cmd, std::string& povray, std::string& blender,
                                          double& timeout) {
    cmd->add_option("--povray", povray, "POV-Ray executable (name on PATH, or a path)")
        ->capture_default_str();
    cmd->add_option("--blender", blender, "Blender executable (name on PATH, or a path)")
        ->capture_default_str();
    cmd->add_option("--timeout", timeout, "Seconds before an external renderer is killed")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
}

Command add_render_command(CLI::App& app);
Command add_export_command(CLI::App& app);
Command add_compare_command(CLI::App& app);
Command add_validate_command(CLI::App& app);
Command add_stress_command(CLI::App& app);
Command add_bench_command(CLI::App& app);

}  // namespace shadeval
