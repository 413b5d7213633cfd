// POV-Ray 3.7 as the perf programs run it (trace_ratio, scale_sweep): the command line of one
// pass of the standalone export (what `shadeval export --to povray` writes), and the
// statistics POV-Ray prints at the end of its log.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace shadeval::perf {

// One pass, run in the export's folder: `povray -D -V -A +FN16 File_Gamma=1.0 +W<width>
// +H<height> +WT<threads> +I<stem>.pov +Opass<pass>.png`, plus Declare=Shadeval_Pass=<pass>
// when the scene has more than one pass (pov::passes). No anti-aliasing; the radiances keep
// the .pov's default scale (1), which changes no timing.
std::vector<std::string> pov_pass_argv(const std::string& povray, const std::string& stem,
                                       int width, int height, int threads, int pass, size_t passes);

// POV-Ray's own numbers from the end of a log; -1 where the log has none.
struct PovStats {
    double parse_seconds = -1.0;      // "Parse Time: ... (0.005 seconds)"
    double bounding_seconds = -1.0;   // "Bounding Time: ..."
    double trace_seconds = -1.0;      // "Trace Time: ..."
    double rays = -1.0;               // "Rays:" of the render statistics (camera rays and
                                      // any secondary rays)
    double shadow_ray_tests = -1.0;   // "Shadow Ray Tests:"
    double peak_memory_bytes = -1.0;  // "Peak memory used: N bytes", when the build prints it
};
PovStats read_pov_stats(const std::filesystem::path& log);

}  // namespace shadeval::perf
