// `shadeval validate [SCENE|DIR...] --out DIR`: the options, then validate/run.h's
// run_validation (render, compare, judge, write DIR/report.json and DIR/index.html), its
// progress on stderr and the report's path on stdout.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli/cli.h"
#include "core/exit_codes.h"
#include "validate/run.h"
#include "validate/shard.h"

namespace shadeval {

namespace {

struct ValidateArgs {
    ValidateOptions options;
    std::string renderers = "reference,povray,blender,blender-physical";
    std::string shard;  // "K/N" or ""
};

int fail(const std::string& message) {
    std::fprintf(stderr, "shadeval validate: %s\n", message.c_str());
    return kExitUsageOrInput;
}

int run_validate(ValidateArgs& args) {
    ValidateOptions& o = args.options;
    if (auto e = validate_options_error(o); !e.empty()) return fail(e);
    if (auto e = parse_renderer_list(args.renderers, o.renderers); !e.empty()) return fail(e);
    o.version = SHADEVAL_VERSION;
    o.commit = SHADEVAL_GIT_COMMIT;
    o.command = command_line();
    o.suite_root = SHADEVAL_SOURCE_DIR;
    const ValidateResult r = run_validation(
        o, [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); });
    if (!r.error.empty()) return fail(r.error);
    std::printf("report: %s (%s)\n", r.index_html.string().c_str(),
                r.report["summary"]["by_status"].dump().c_str());
    return r.exit_code;
}

}  // namespace

Command add_validate_command(CLI::App& app) {
    auto args = std::make_shared<ValidateArgs>();
    CLI::App* cmd =
        app.add_subcommand("validate",
                           "Render scenes with every renderer, compare against the reference on "
                           "interior pixels, write DIR/report.json and DIR/index.html");
    cmd->add_option("scenes", args->options.inputs,
                    "Scene files or folders (default: the scenes/ suite)");
    cmd->add_option("--out", args->options.out, "Report folder")->required();
    cmd->add_option("--renderers", args->renderers, "Comma-separated renderers")
        ->capture_default_str();
    cmd->add_option("--jobs", args->options.jobs, "Scenes validated at once (>= 1)")
        ->capture_default_str();
    cmd->add_option("--baseline", args->options.baseline,
                    "Also compare the reference renders with DIR/<scene>.exr (regression gate)");
    cmd->add_flag("--update-baseline", args->options.update_baseline,
                  "Write the baselines instead");
    cmd->add_option("--baseline-tolerance", args->options.baseline_tolerance,
                    "Max abs difference allowed against a baseline, on every pixel")
        ->capture_default_str();
    add_external_renderer_options(cmd, args->options.povray, args->options.blender,
                                  args->options.timeout, true);
    cmd->add_option("--bench", args->options.bench,
                    "Embed the plot and tables of a `shadeval bench --out DIR` in index.html");
    cmd->add_option("--cache", args->options.cache,
                    "Cache folder (default OUT/cache); runs with other --out folders, also on "
                    "other machines over a shared file system, may use it at once");
    cmd->add_option("--shard", args->shard,
                    "Run only part K of N (0 <= K < N) of the (scene x renderer) jobs, balanced "
                    "by predicted cost; join the parts with `shadeval merge`");
    cmd->add_option("--stress", args->options.stress,
                    "Embed the summary of a `shadeval stress --out DIR` in index.html (its page "
                    "copied as stress.html)");
    return [args, cmd]() -> int {
        const int jobs = args->options.jobs;
        std::string bad = jobs < 1 ? fmt::format("--jobs must be >= 1, got {}", jobs)
                          : jobs > kMaxThreads
                              ? fmt::format("--jobs must be <= {}, got {}", kMaxThreads, jobs)
                              : check_timeout(args->options.timeout);
        const std::string& r = args->renderers;
        const bool pov = r.find("povray") != std::string::npos;
        const bool blender = r.find("blender") != std::string::npos;
        if (bad.empty() && given(cmd, "--povray") && !pov)
            bad = "--povray applies only when --renderers includes povray";
        if (bad.empty() && given(cmd, "--blender") && !blender)
            bad = "--blender applies only when --renderers includes blender or blender-physical";
        if (bad.empty() && given(cmd, "--timeout") && !pov && !blender)
            bad = "--timeout applies only to the external renderers (povray, blender)";
        if (bad.empty() && given(cmd, "--shard"))
            bad = parse_shard(args->shard, args->options.shard_k, args->options.shard_n);
        if (!bad.empty()) {
            std::fprintf(stderr, "shadeval validate: %s\n", bad.c_str());
            return kExitUsageOrInput;
        }
        return run_validate(*args);
    };
}

}  // namespace shadeval
