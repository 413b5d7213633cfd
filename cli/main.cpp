// shadeval: one binary, one sub-command per job. Results go to stdout, diagnostics to
// stderr; exit codes are documented in core/exit_codes.h and the README.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli/cli.h"
#include "core/cleanup.h"
#include "core/exit_codes.h"
#include "core/fresh_memory.h"

int main(int argc, char** argv) {
    // Before any thread starts: signals, SIGXFSZ and the subreaper (core/cleanup.h), and the
    // heap in huge pages (core/fresh_memory.h; a render's set-up is mostly small blocks).
    shadeval::cleanup::install();
    shadeval::use_huge_pages_for_the_heap();
    CLI::App app{
        "shadeval: cross-validation of Phong/Blinn local illumination between a reference "
        "renderer, POV-Ray and Blender.\nExit codes: 0 ok, 1 comparison failed, 2 usage or "
        "input error, 3 external renderer missing or failed."};
    app.require_subcommand(1);
    app.set_version_flag("--version", "shadeval 0.1.0");

    // One table: each sub-command registers itself and hands back its runner.
    std::vector<std::pair<CLI::App*, shadeval::Command>> commands;
    for (auto add :
         {shadeval::add_render_command, shadeval::add_export_command,
          shadeval::add_readback_command, shadeval::add_compare_command,
          shadeval::add_validate_command, shadeval::add_merge_command, shadeval::add_bench_command,
          shadeval::add_stress_command, shadeval::add_import_command}) {
        shadeval::Command run = add(app);
        commands.emplace_back(app.get_subcommands({}).back(), run);
    }

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);  // prints help (rc 0) or the error (rc != 0)
        return rc == 0 ? shadeval::kExitOk : shadeval::kExitUsageOrInput;
    }
    try {
        for (auto& [sub, run] : commands)
            if (sub->parsed()) return run();
    } catch (const std::filesystem::filesystem_error& e) {
        // Names the operation, the reason and the path(s): an input or environment problem.
        std::fprintf(stderr, "shadeval: %s\n", e.what());
        return shadeval::kExitUsageOrInput;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "shadeval: internal error: %s\n", e.what());
        return shadeval::kExitUsageOrInput;
    }
    return shadeval::kExitUsageOrInput;
}
