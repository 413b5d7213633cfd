// `shadeval bench [SCENE|DIR...] --out DIR`: run time against error for the reference,
// POV-Ray and Blender on each scene (validate/bench.h runs it; validate/bench_report.h writes
// DIR/bench.json, DIR/bench.svg, DIR/index.html and DIR/bench-section.html, which `shadeval
// validate --bench DIR` embeds). Here: the options, their checks, the summary, the exit code.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "cli/cli.h"
#include "core/exit_codes.h"
#include "core/renderer_id.h"
#include "scene/scene.h"
#include "validate/bench.h"
#include "validate/bench_report.h"

namespace shadeval {

namespace fs = std::filesystem;

namespace {

struct BenchArgs {
    std::vector<std::string> inputs;
    std::string out;
    std::string renderers = "reference,povray,blender,blender-physical";
    int runs = 3;
    int threads = 0;
    int truth_spp = 1024;
    std::string spp = "1,4,16,64,256";
    std::string precisions = "float,double";
    std::string pov_aa = "0.3:2,0.1:3,0.02:4";
    std::string samples = "16,64,256";
    bool optimisations = true;
    bool replot = false;
    std::string povray = "povray", blender = "blender";
    double timeout = 600.0;
    const CLI::App* cmd = nullptr;  // to ask which options were given
};

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, sep))
        if (!item.empty()) out.push_back(item);
    return out;
}

// More timed runs than this measure nothing new (the median settles in a few) and a typo of
// 10^9 would run for ever.
constexpr int kMaxBenchRuns = 1000;

// A comma-separated list has no empty item and no item twice ("1,,4" and "1,1" measured
// fewer points than asked, "" none at all).
bool list_is_well_formed(const std::string& text, const char* option) {
    const std::vector<std::string> items = split(text, ',');
    const bool empty_item = text.empty() || text.front() == ',' || text.back() == ',' ||
                            text.find(",,") != std::string::npos;
    const std::set<std::string> distinct(items.begin(), items.end());
    if (!empty_item && distinct.size() == items.size()) return true;
    std::fprintf(stderr, "shadeval bench: %s '%s': expected a comma-separated list of %s\n", option,
                 text.c_str(),
                 empty_item ? "values with none empty" : "different values (one appears twice)");
    return false;
}

// "1,4,16" -> {1, 4, 16}: positive integers (squares when `square`); false after printing
// the error.
bool parse_ints(const std::string& text, const char* option, bool square, std::vector<int>& out) {
    if (!list_is_well_formed(text, option)) return false;
    for (const auto& item : split(text, ',')) {
        char* end = nullptr;
        const long v = std::strtol(item.c_str(), &end, 10);
        const long k = std::lround(std::sqrt(double(v)));
        if (*end != '\0' || v < 1 || v > 1 << 20 || (square && (k * k != v || k > kMaxGridK))) {
            std::fprintf(stderr, "shadeval bench: %s: '%s' is not a positive integer%s\n", option,
                         item.c_str(), square ? " square k*k" : "");
            return false;
        }
        out.push_back(int(v));
    }
    return true;
}

// The library's outcome on the terminal: its error, or the summary table; the exit code.
int finish(const BenchResult& r) {
    if (!r.error.empty()) {
        std::fprintf(stderr, "shadeval bench: %s\n", r.error.c_str());
        return r.exit_code;
    }
    std::fputs(bench_summary(r.json).c_str(), stdout);
    return r.exit_code;
}

int bench_command(const BenchArgs& a) {
    for (const std::string& e :
         {check_threads(a.threads), check_timeout(a.timeout),
          a.runs >= 1 && a.runs <= kMaxBenchRuns
              ? std::string()
              : fmt::format("--runs must be in 1..{}, got {}", kMaxBenchRuns, a.runs),
          a.truth_spp >= 1
              ? std::string()
              : fmt::format("--truth-spp must be a square k*k >= 1, got {}", a.truth_spp)})
        if (!e.empty()) {
            std::fprintf(stderr, "shadeval bench: %s\n", e.c_str());
            return kExitUsageOrInput;
        }
    if (a.replot) return finish(replot_bench(a.out));
    BenchSettings s;
    for (const auto& r : split(a.renderers, ',')) {
        const std::optional<RendererId> id = parse_renderer(r);
        if (!id) {
            std::fprintf(stderr, "shadeval bench: unknown renderer '%s' (expected %s)\n", r.c_str(),
                         fmt::format("{}", fmt::join(renderer_names(), ", ")).c_str());
            return kExitUsageOrInput;
        }
        s.renderers.push_back(*id);
    }
    {
        const auto has = [&](RendererId r) {
            return std::find(s.renderers.begin(), s.renderers.end(), r) != s.renderers.end();
        };
        const bool blender = has(RendererId::Blender) || has(RendererId::BlenderPhysical);
        std::string e;
        if (given(a.cmd, "--povray") && !has(RendererId::Povray))
            e = "--povray does not apply: povray is not in --renderers";
        else if (given(a.cmd, "--pov-aa") && !has(RendererId::Povray))
            e = "--pov-aa does not apply: povray is not in --renderers";
        else if (given(a.cmd, "--blender") && !blender)
            e = "--blender does not apply: neither blender nor blender-physical is in --renderers";
        else if (given(a.cmd, "--samples") && !has(RendererId::BlenderPhysical))
            e = "--samples does not apply: blender-physical is not in --renderers";
        else if (given(a.cmd, "--timeout") && !has(RendererId::Povray) && !blender)
            e = "--timeout does not apply: no external renderer in --renderers";
        else if (given(a.cmd, "--precisions") && !has(RendererId::Reference))
            e = "--precisions does not apply: reference is not in --renderers";
        if (!e.empty()) {
            std::fprintf(stderr, "shadeval bench: %s\n", e.c_str());
            return kExitUsageOrInput;
        }
    }
    if (!list_is_well_formed(a.precisions, "--precisions")) return kExitUsageOrInput;
    s.precisions = split(a.precisions, ',');
    for (const auto& p : s.precisions)
        if (p != "float" && p != "double") {
            std::fprintf(stderr, "shadeval bench: --precisions: '%s' is not float or double\n",
                         p.c_str());
            return kExitUsageOrInput;
        }
    if (!parse_ints(a.spp, "--spp", true, s.spp) ||
        !parse_ints(a.samples, "--samples", false, s.physical_samples))
        return kExitUsageOrInput;
    {
        const int k = int(std::lround(std::sqrt(double(a.truth_spp))));
        if (k * k != a.truth_spp || k > kMaxGridK) {
            std::fprintf(stderr, "shadeval bench: --truth-spp must be a square k*k, k <= %d\n",
                         kMaxGridK);
            return kExitUsageOrInput;
        }
    }
    // A point at the truth's own grid would measure zero error: it is left out.
    const auto at_truth =
        std::remove_if(s.spp.begin(), s.spp.end(), [&](int spp) { return spp >= a.truth_spp; });
    if (at_truth != s.spp.end())
        std::fprintf(stderr, "shadeval bench: --spp values >= --truth-spp %d left out\n",
                     a.truth_spp);
    s.spp.erase(at_truth, s.spp.end());
    for (const auto& pa : split(a.pov_aa, ',')) {
        double t = 0.0;
        int d = 0;
        if (auto e = parse_pov_aa(pa, t, d); !e.empty()) {
            std::fprintf(stderr, "shadeval bench: %s (a comma-separated list of them)\n",
                         e.c_str());
            return kExitUsageOrInput;
        }
        s.pov_aa.emplace_back(t, d);
    }
    BenchOptions o;
    o.scenes.assign(a.inputs.begin(), a.inputs.end());
    o.out = a.out;
    o.settings = std::move(s);
    o.runs = a.runs;
    o.threads = a.threads;
    o.truth_spp = a.truth_spp;
    o.optimisations = a.optimisations;
    o.povray = a.povray;
    o.blender = a.blender;
    o.timeout = a.timeout;
    o.shadeval = fs::read_symlink("/proc/self/exe");
    const BenchResult r =
        run_bench(o, [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); });
    const int code = finish(r);
    if (r.error.empty())
        std::printf("bench: %s, %s\n", (fs::absolute(a.out) / "bench.json").string().c_str(),
                    (fs::absolute(a.out) / "index.html").string().c_str());
    return code;
}

}  // namespace

Command add_bench_command(CLI::App& app) {
    auto args = std::make_shared<BenchArgs>();
    CLI::App* cmd = app.add_subcommand(
        "bench",
        "Time each renderer at several settings (each a whole process) against its error "
        "from a high-sample ground truth; write DIR/bench.json, DIR/bench.svg, DIR/index.html");
    cmd->add_option("scenes", args->inputs, "Scene files or folders");
    cmd->add_flag("--replot", args->replot,
                  "Only redraw DIR/bench.svg and the pages from an existing DIR/bench.json");
    cmd->add_option("--out", args->out, "Output folder")->required();
    cmd->add_option("--renderers", args->renderers, "Comma-separated renderers")
        ->capture_default_str();
    cmd->add_option("--runs", args->runs, "Timed runs per point (median, min, max)")
        ->capture_default_str();
    cmd->add_option("--threads", args->threads, "Threads for every renderer (0: all cores)")
        ->capture_default_str();
    cmd->add_option("--truth-spp", args->truth_spp,
                    "Samples per pixel of the double-precision ground truth (a square)")
        ->capture_default_str();
    cmd->add_option("--spp", args->spp,
                    "Samples per pixel of the reference points (POV-Ray -A and Blender matched: "
                    "those <= 16)")
        ->capture_default_str();
    cmd->add_option("--precisions", args->precisions, "Reference precisions")
        ->capture_default_str();
    cmd->add_option("--pov-aa", args->pov_aa,
                    "POV-Ray adaptive anti-aliasing points, THRESHOLD:DEPTH, comma-separated")
        ->capture_default_str();
    cmd->add_option("--samples", args->samples, "Blender physical points: Cycles samples per pixel")
        ->capture_default_str();
    cmd->add_flag("!--no-optimisations", args->optimisations,
                  "Skip timing the plan skips and adaptive AA against their absence");
    add_external_renderer_options(cmd, args->povray, args->blender, args->timeout,
                                  /*readable_checks=*/true);
    args->cmd = cmd;
    return [args] { return bench_command(*args); };
}

}  // namespace shadeval
