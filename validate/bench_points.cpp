#include "validate/bench_points.h"

#include <algorithm>
#include <chrono>

#include <fmt/format.h>

#include "core/process.h"

namespace shadeval {

namespace fs = std::filesystem;

std::string bench_family(RendererId renderer, const nlohmann::json& params) {
    switch (renderer) {
        case RendererId::Reference:
            return fmt::format("reference {}{}", params.value("precision", std::string("?")),
                               params.value("adaptive", false) ? " adaptive" : "");
        case RendererId::Povray:
            return params.value("antialias", std::string()) == "adaptive" ? "povray adaptive (+AM2)"
                                                                          : "povray -A";
        case RendererId::Blender:
            return "blender matched";
        case RendererId::BlenderPhysical:
            return "blender physical";
    }
    return std::string(renderer_name(renderer));
}

std::vector<BenchPoint> bench_points(const BenchSettings& s) {
    std::vector<BenchPoint> out;
    const auto wants = [&](RendererId r) {
        return std::find(s.renderers.begin(), s.renderers.end(), r) != s.renderers.end();
    };
    for (RendererId id : kAllRenderers) {
        if (!wants(id)) continue;
        switch (id) {
            case RendererId::Reference:
                for (const auto& prec : s.precisions)
                    for (int spp : s.spp)
                        for (bool adaptive : {false, true}) {
                            if (adaptive && spp <= 1) continue;
                            BenchPoint p;
                            p.renderer = id;
                            p.setting =
                                fmt::format("{} {} spp{}", prec, spp, adaptive ? " adaptive" : "");
                            p.render_args = {"--renderer", "reference", "--precision",
                                             prec,         "--spp",     std::to_string(spp)};
                            if (adaptive) p.render_args.push_back("--adaptive");
                            p.params = {{"precision", prec}, {"spp", spp}, {"adaptive", adaptive}};
                            out.push_back(p);
                        }
                break;
            case RendererId::Povray:
                for (int spp : s.spp) {
                    if (spp > 16) continue;
                    out.push_back({id,
                                   fmt::format("-A {} spp", spp),
                                   {"--renderer", "povray", "--spp", std::to_string(spp)},
                                   {{"spp", spp}, {"antialias", "none"}}});
                }
                for (const auto& [threshold, depth] : s.pov_aa)
                    out.push_back({id,
                                   fmt::format("+AM2 +A{:g} +R{}", threshold, depth),
                                   {"--renderer", "povray", "--spp", "1", "--pov-aa",
                                    fmt::format("{:.17g}:{}", threshold, depth)},
                                   {{"spp", 1},
                                    {"antialias", "adaptive"},
                                    {"threshold", threshold},
                                    {"depth", depth}}});
                break;
            case RendererId::Blender:
                for (int spp : s.spp) {
                    if (spp > 16) continue;
                    out.push_back({id,
                                   fmt::format("matched {} spp", spp),
                                   {"--renderer", "blender", "--spp", std::to_string(spp)},
                                   {{"spp", spp}}});
                }
                break;
            case RendererId::BlenderPhysical:
                for (int n : s.physical_samples)
                    out.push_back({id,
                                   fmt::format("physical {} samples", n),
                                   {"--renderer", "blender-physical", "--spp", "1", "--samples",
                                    std::to_string(n)},
                                   {{"spp", 1}, {"samples", n}}});
                break;
        }
    }
    return out;
}

TimedRun time_render_process(const fs::path& exe, const fs::path& scene, const fs::path& out_exr,
                             const std::vector<std::string>& args, double timeout_seconds) {
    std::vector<std::string> argv = {exe.string(), "render", scene.string(), "-o",
                                     out_exr.string()};
    argv.insert(argv.end(), args.begin(), args.end());
    const fs::path log = out_exr.string() + ".log";
    std::error_code ec;
    fs::remove(log, ec);
    const auto start = std::chrono::steady_clock::now();
    // The child's TMPDIR is the bench's own scratch folder: its renderer's job folder is then
    // inside what the bench removes, also when a signal stops the bench and kills the child
    // before it could remove its own.
    const ProcessResult p = run_process(argv, out_exr.parent_path(), log, timeout_seconds, 6,
                                        {"TMPDIR=" + out_exr.parent_path().string()});
    TimedRun r;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    r.exit_code = p.not_found || p.timed_out || p.signal != 0 ? -1 : p.exit_code;
    if (!p.ok()) r.error = p.describe("shadeval render");
    return r;
}

}  // namespace shadeval
