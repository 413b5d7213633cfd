// Sub-commands of the shadeval binary. Each registers its options on the app and returns
// the function that runs it (after parsing), giving an exit code from exit_codes.h.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace shadeval {

using Command = std::function<int()>;

Command add_render_command(CLI::App& app);
Command add_export_command(CLI::App& app);
Command add_compare_command(CLI::App& app);
Command add_validate_command(CLI::App& app);
Command add_stress_command(CLI::App& app);
Command add_bench_command(CLI::App& app);

}  // namespace shadeval
