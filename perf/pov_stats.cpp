#include "perf/pov_stats.h"

#include <cstdlib>
#include <regex>
#include <sstream>

#include <fmt/format.h>

#include "core/process.h"

namespace shadeval::perf {

std::vector<std::string> pov_pass_argv(const std::string& povray, const std::string& stem,
                                       int width, int height, int threads, int pass,
                                       size_t passes) {
    std::vector<std::string> argv = {povray,
                                     "-D",
                                     "-V",
                                     "-A",
                                     "+FN16",
                                     "File_Gamma=1.0",
                                     fmt::format("+W{}", width),
                                     fmt::format("+H{}", height),
                                     fmt::format("+WT{}", threads),
                                     "+I" + stem + ".pov",
                                     fmt::format("+Opass{}.png", pass)};
    if (passes > 1) argv.push_back(fmt::format("Declare=Shadeval_Pass={}", pass));
    return argv;
}

PovStats read_pov_stats(const std::filesystem::path& log) {
    static const std::regex parse(R"(Parse Time:.*\(([0-9.]+) seconds\))");
    static const std::regex bounding(R"(Bounding Time:.*\(([0-9.]+) seconds\))");
    static const std::regex trace(R"(Trace Time:.*\(([0-9.]+) seconds\))");
    static const std::regex rays(R"(^Rays:\s+([0-9]+))");
    static const std::regex shadow(R"(Shadow Ray Tests:\s+([0-9]+))");
    static const std::regex peak(R"(Peak memory used:\s+([0-9]+) bytes)");
    PovStats s;
    // The statistics are the last few kilobytes; a scene's warnings come before them.
    std::istringstream in(log_end(log, 256 * 1024));
    std::string line;
    std::smatch m;
    auto take = [&](const std::regex& re, double& into) {
        if (std::regex_search(line, m, re)) into = std::strtod(m[1].str().c_str(), nullptr);
    };
    while (std::getline(in, line)) {
        take(parse, s.parse_seconds);
        take(bounding, s.bounding_seconds);
        take(trace, s.trace_seconds);
        take(rays, s.rays);
        take(shadow, s.shadow_ray_tests);
        take(peak, s.peak_memory_bytes);
    }
    return s;
}

}  // namespace shadeval::perf
