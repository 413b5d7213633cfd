// `shadeval merge PART_DIR... --out DIR`: the parts of a `validate --shard K/N` run joined
// into one report (validate/merge.h); exit code the worst of the parts', 2 when refused.
#include <cstdio>
#include <memory>
#include <string>

#include "cli/cli.h"
#include "core/exit_codes.h"
#include "validate/merge.h"

namespace shadeval {

Command add_merge_command(CLI::App& app) {
    auto options = std::make_shared<MergeOptions>();
    CLI::App* cmd = app.add_subcommand(
        "merge",
        "Join the parts of a `validate --shard K/N` run (their --out folders) into one "
        "DIR/report.json and DIR/index.html");
    cmd->add_option("parts", options->parts, "The shards' --out folders")->required();
    cmd->add_option("--out", options->out, "Report folder")->required();
    return [options]() -> int {
        options->version = SHADEVAL_VERSION;
        options->commit = SHADEVAL_GIT_COMMIT;
        options->command = command_line();
        const MergeResult r = merge_parts(
            *options, [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); });
        if (!r.error.empty()) {
            std::fprintf(stderr, "shadeval merge: %s\n", r.error.c_str());
            return kExitUsageOrInput;
        }
        std::printf("report: %s (%s)\n", r.index_html.string().c_str(),
                    r.report["summary"]["by_status"].dump().c_str());
        return r.exit_code;
    };
}

}  // namespace shadeval
