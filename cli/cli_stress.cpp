// `shadeval stress --out DIR`: the seeded stress run (reference/stress/stress.h), optionally over
// given scene files too, plus the adversarial subset rendered by POV-Ray and Blender.
// Writes DIR/stress.json and DIR/index.html; exit 0 when every stated bound holds, 1 when
// one fails (named on stderr), 3 when an external renderer is missing or failed, 2 on usage.
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "cli/cli.h"
#include "core/cleanup.h"
#include "core/exit_codes.h"
#include "core/image_io.h"
#include "exporters/common/external.h"
#include "reference/stress/stress.h"
#include "validate/out_lock.h"
#include "validate/stress_run.h"

namespace shadeval {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr double kMaxStressScale = 100.0;

struct StressArgs {
    std::string out;
    std::vector<std::string> scenes;
    std::string seed = std::to_string(kStressDefaultSeed);  // parsed strictly (parse_seed)
    double scale = 1.0;
    std::string renderers = "reference,povray,blender";
    std::string povray = "povray";
    std::string blender = "blender";
    double timeout = 600.0;
    int threads = 0;
    const CLI::App* cmd = nullptr;  // to ask which options were given
};

int run_stress_command(const StressArgs& a) {
    // Stress runs the matched Blender mode only: the physical mode is not exact by design.
    std::vector<RendererId> renderers;
    {
        std::stringstream ss(a.renderers);
        std::string r;
        while (std::getline(ss, r, ','))
            if (!r.empty()) {
                const auto id = parse_renderer(r);
                if (!id || *id == RendererId::BlenderPhysical) {
                    std::fprintf(stderr,
                                 "shadeval stress: unknown renderer '%s' (expected reference, "
                                 "povray, blender)\n",
                                 r.c_str());
                    return kExitUsageOrInput;
                }
                renderers.push_back(*id);
            }
    }
    {
        const auto has = [&](RendererId r) {
            return std::find(renderers.begin(), renderers.end(), r) != renderers.end();
        };
        std::string e = check_threads(a.threads);
        if (e.empty()) e = check_timeout(a.timeout);
        if (e.empty() && given(a.cmd, "--povray") && !has(RendererId::Povray))
            e = "--povray does not apply: povray is not in --renderers";
        if (e.empty() && given(a.cmd, "--blender") && !has(RendererId::Blender))
            e = "--blender does not apply: blender is not in --renderers";
        if (e.empty() && given(a.cmd, "--timeout") && !has(RendererId::Povray) &&
            !has(RendererId::Blender))
            e = "--timeout does not apply: no external renderer in --renderers";
        // The external renderers' job folders: a bad TMPDIR is found before any work.
        if (e.empty() && (has(RendererId::Povray) || has(RendererId::Blender)))
            cleanup::temp_root(e);
        if (!e.empty()) {
            std::fprintf(stderr, "shadeval stress: %s\n", e.c_str());
            return kExitUsageOrInput;
        }
    }
    // Case counts grow with --scale and so does memory: 100 x is about a hundred times the
    // full run, past which the counts are not worth their allocation.
    if (!(a.scale > 0) || !std::isfinite(a.scale) || a.scale > kMaxStressScale) {
        std::fprintf(stderr, "shadeval stress: --scale must be > 0 and <= %g, got %s\n",
                     kMaxStressScale, fmt::format("{}", a.scale).c_str());
        return kExitUsageOrInput;
    }
    uint64_t seed = 0;
    {
        // CLI11 would take "-1" as 2^64 - 1 and wrap a number past 2^64: only digits, in range.
        const std::string& t = a.seed;
        const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), seed);
        if (t.empty() || ec != std::errc() || end != t.data() + t.size()) {
            std::fprintf(stderr,
                         "shadeval stress: --seed must be a whole number from 0 to %llu, got "
                         "'%s'\n",
                         (unsigned long long)std::numeric_limits<uint64_t>::max(), t.c_str());
            return kExitUsageOrInput;
        }
    }
    std::error_code ec;
    fs::create_directories(a.out, ec);
    if (ec) {
        std::fprintf(stderr, "shadeval stress: %s: cannot create the folder: %s\n", a.out.c_str(),
                     ec.message().c_str());
        return kExitUsageOrInput;
    }
    // One writer per --out, as validate's (validate/out_lock.h).
    OutLock lock;
    if (auto e = lock.take(a.out, "stress"); !e.empty()) {
        std::fprintf(stderr, "shadeval stress: %s\n", e.c_str());
        return kExitUsageOrInput;
    }

    const auto start = std::chrono::steady_clock::now();
    StressOptions opt;
    opt.seed = seed;
    opt.scale = a.scale;
    opt.threads = a.threads;
    StressReport report = run_stress(opt);
    json& j = report.json;

    const StressWarn warn = [](const std::string& m) {
        std::fprintf(stderr, "shadeval stress: %s\n", m.c_str());
    };
    bool bad_input = false;
    uint64_t nonfinite = 0;
    if (!a.scenes.empty()) {
        json files = json::array();
        for (const auto& f : a.scenes)
            files.push_back(stress_scene_file(f, a.threads, warn, bad_input, nonfinite));
        j["scene_files"] = files;
        const bool ok = nonfinite == 0;
        report.bounds.push_back({"scene_files.nan_inf", double(nonfinite), 0, ok,
                                 "NaN/Inf in float or double renders of the given scenes"});
        j["bounds"].push_back({{"name", "scene_files.nan_inf"},
                               {"value", double(nonfinite)},
                               {"limit", 0},
                               {"pass", ok},
                               {"what", "NaN/Inf in float or double renders of the given scenes"}});
        j["pass"] = report.all_pass();
    }

    ExternalOptions ext;
    ext.povray = a.povray;
    ext.blender = a.blender;
    ext.timeout_seconds = a.timeout;
    ext.threads = a.threads;
    bool external_failed = false;
    for (RendererId r : renderers)
        if (is_external(r))
            j["external"][std::string(renderer_name(r))] =
                stress_external(r, ext, warn, external_failed);
    j["wall_seconds"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    const fs::path out(a.out);
    // The pair committed together (core/image_io.h, write_report_pair).
    if (auto e = write_report_pair(out / "stress.json", j.dump(2) + "\n", out / "index.html",
                                   stress_html(j));
        !e.empty()) {
        std::fprintf(stderr, "shadeval stress: %s\n", e.c_str());
        return kExitUsageOrInput;
    }

    int code = kExitOk;
    for (const auto& b : report.bounds)
        if (!b.pass) {
            std::fprintf(stderr, "shadeval stress: bound failed: %s = %g (limit %g): %s\n",
                         b.name.c_str(), b.value, b.limit, b.what.c_str());
            code = kExitComparisonFailed;
        }
    if (external_failed) code = worst_exit(code, kExitRendererFailed);
    if (bad_input) code = worst_exit(code, kExitUsageOrInput);
    std::printf("stress: %llu cases, nan %llu, inf %llu, acne fraction %g, %s -> %s\n",
                (unsigned long long)j["cases"].get<uint64_t>(),
                (unsigned long long)j["nan"].get<uint64_t>(),
                (unsigned long long)j["inf"].get<uint64_t>(), j["acne_fraction"].get<double>(),
                code == kExitOk ? "PASS" : "FAIL", (out / "index.html").string().c_str());
    return code;
}

}  // namespace

Command add_stress_command(CLI::App& app) {
    auto args = std::make_shared<StressArgs>();
    CLI::App* cmd = app.add_subcommand(
        "stress",
        "Seeded adversarial and random cases (shading, geometry, shadows, precision, the notes' "
        "claims); writes DIR/stress.json and DIR/index.html");
    cmd->add_option("scenes", args->scenes,
                    "Scene files also rendered in float and double (finite, float vs double)");
    cmd->add_option("--out", args->out, "Output folder")->required();
    cmd->add_option("--seed", args->seed, "Seed of every generator")->capture_default_str();
    cmd->add_option("--scale", args->scale, "Multiplies every case count (0.01 for tests)")
        ->capture_default_str();
    cmd->add_option("--renderers", args->renderers,
                    "Comma-separated: reference (always run), povray, blender")
        ->capture_default_str();
    add_external_renderer_options(cmd, args->povray, args->blender, args->timeout,
                                  /*readable_checks=*/true);
    cmd->add_option("--threads", args->threads, "Worker threads (0: all cores)")
        ->capture_default_str();
    args->cmd = cmd;
    return [args] { return run_stress_command(*args); };
}

}  // namespace shadeval
