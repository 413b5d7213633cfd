// `shadeval render --renderer povray` and `shadeval export --to povray`: export, run povray
// headless once per pass, read the 16-bit linear PNGs back, rescale, sum and box-average.
#include <algorithm>
#include <chrono>
#include <regex>
#include <sstream>

#include <fmt/format.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "core/exit_codes.h"
#include "core/image_io.h"
#include "core/input_file.h"
#include "core/process.h"
#include "exporters/common/external.h"
#include "exporters/common/job_dir.h"
#include "exporters/common/log_timing.h"
#include "exporters/common/readback.h"
#include "exporters/pov/pov_writer.h"

namespace shadeval {

namespace fs = std::filesystem;

namespace {

// Why `opt.povray` cannot run ("" when it can), naming the option and the path.
std::string povray_problem(const ExternalOptions& opt) {
    return executable_problem("--povray", opt.povray, "povray");
}

// The scale K a hand run of the .ini uses (Shadeval_Scale = 1/K): the analytic bound; with
// inverse_square lights (which it does not bound) at least 1.25 x the largest value the
// reference computes at the very sample positions POV-Ray traces (hint.sample_maximum),
// since POV-Ray's I / (d^2 + fd^2) is below the reference's I / d^2.
double hand_scale(const Scene& scene, int k, const PovScaleHint& hint) {
    const double scale = pov::analytic_bound(scene);
    if (!pov::needs_sample_maximum(scene)) return scale;
    return std::max(scale, 1.25 * hint.sample_maximum(k));
}

// The standalone files in `dir` at grid k: NAME.pov, and for a hand run NAME.ini (absolute
// paths, Shadeval_Scale = 1/K) and NAME.shadeval.json (K and the passes' images), all three
// committed together. The runner runs the .pov itself and writes the hand files only into a
// --keep folder, and not when the folder's path cannot go into an .ini; for the export
// command (Hand::Required) that is an error.
enum class Hand { Required, IfPossible, None };
std::string export_into(const Scene& scene, const fs::path& dir, int k, Hand hand,
                        const PovScaleHint& hint) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) return fmt::format("{}: cannot create the folder: {}", dir.string(), ec.message());
    const fs::path abs = fs::absolute(dir, ec).lexically_normal();
    if (ec) return fmt::format("{}: cannot make the path absolute: {}", dir.string(), ec.message());
    std::string ini_problem = hand == Hand::None ? "none" : pov::ini_path_problem(abs);
    if (!ini_problem.empty() && hand == Hand::Required) return ini_problem;
    Scene sized = scene;
    sized.image.k = k;
    const double scale = ini_problem.empty() ? hand_scale(sized, k, hint) : 0.0;
    std::ostringstream pov, ini;
    pov::write(scene, pov, scale);
    const std::string stem = pov::file_stem(scene);
    std::vector<std::pair<fs::path, std::string>> files = {{dir / (stem + ".pov"), pov.str()}};
    if (ini_problem.empty()) {
        // abs ends without a separator after lexically_normal unless it is "/": drop a
        // trailing empty element so that paths read DIR/NAME.
        fs::path folder = abs;
        if (folder.filename().empty() && folder.has_parent_path() && folder != folder.root_path())
            folder = folder.parent_path();
        pov::write_ini(sized, {folder, scale}, ini);
        files.emplace_back(dir / (stem + ".ini"), ini.str());
        files.emplace_back(dir / (stem + pov::kSidecarSuffix), pov::sidecar_json(sized, scale));
    }
    return write_texts_atomically(files);
}

// POV-Ray's "Trace Time: ... (0.123 seconds)" from a log, 0 when absent.
double trace_time(const fs::path& log) {
    static const std::regex line(R"(Trace Time:.*\(([0-9.]+) seconds\))");
    return seconds_from_log(log, line);
}

double margin(double max) {
    return std::max(1e-3, 1.25 * max);
}

// One povray run of pass `pass`: radiances scaled by 1/bound, the background by
// 1/background_bound (0: none); read back and rescaled. bound = 0 is the background's own pass
// (every other radiance 0). The image is k times the scene's size.
struct PassResult {
    std::string error;
    int exit_code = kExitRendererFailed;  // when error is set
    RgbImage image;
    double trace_seconds = 0.0;
    bool clipped = false;
};

PassResult run_pass(const Scene& scene, const ExternalOptions& opt, const JobDir& job, int k,
                    int pass, double bound, double background_bound) {
    PassResult r;
    const fs::path& dir = job.path();
    const std::string tag = bound > 0 ? fmt::format("pass{}", pass) : "background";
    const fs::path log = dir / (tag + ".log");
    // Neither the log nor the image of an earlier attempt (the clipping retry reruns the
    // same pass) may be taken for this run's.
    if (auto e = job.remove_outputs({tag + ".log", tag + ".png"}); !e.empty()) {
        r.error = std::move(e);
        r.exit_code = kJobDirExit;
        return r;
    }
    std::vector<std::string> argv = {
        opt.povray,
        "-D",
        "-V",
        "+FN16",
        "File_Gamma=1.0",
        fmt::format("+W{}", scene.image.width * k),
        fmt::format("+H{}", scene.image.height * k),
        "+I" + pov::file_stem(scene) + ".pov",
        "+O" + tag + ".png",
        fmt::format("Declare=Shadeval_Scale={:.17g}", bound > 0 ? 1.0 / bound : 0.0),
        fmt::format("Declare=Shadeval_Pass={}", pass),
        fmt::format("Declare=Shadeval_Background_Scale={:.17g}",
                    background_bound > 0 ? 1.0 / background_bound : 0.0)};
    if (opt.pov_aa_depth > 0) {
        // Jitter off: the same image on every run, as with -A.
        argv.insert(argv.end(), {"+AM2", fmt::format("+A{:.17g}", opt.pov_aa_threshold),
                                 fmt::format("+R{}", opt.pov_aa_depth), "-J"});
    } else {
        argv.push_back("-A");
    }
    if (opt.threads > 0) argv.push_back(fmt::format("+WT{}", opt.threads));
    const ProcessResult p = run_process(argv, dir, log, opt.timeout_seconds, 15);
    if (p.not_found) {
        r.error = povray_problem(opt);
        if (r.error.empty()) r.error = "povray not found";
        return r;
    }
    if (!p.start_error.empty()) {
        r.error = fmt::format("--povray {}: {}", opt.povray, p.start_error);
        return r;
    }
    if (!p.ok()) {
        r.error = p.describe("povray");
        return r;
    }
    // Exit 0 proves nothing: the image must be there, whole, of the size asked for.
    if (auto e = read_render_back(dir / (tag + ".png"), scene.image.width * k,
                                  scene.image.height * k, r.image);
        !e.empty()) {
        r.error = "povray exited 0 but " + e;
        if (!p.log_tail.empty()) r.error += ":\n" + p.log_tail;
        return r;
    }
    r.trace_seconds = trace_time(log);
    for (float& v : r.image.rgb) {
        r.clipped |= v >= 1.0f;
        v = float(double(v) * (bound > 0 ? bound : background_bound));
    }
    return r;
}

// Adds one pass (k times the scene's size) into `sum` (the scene's size, in double), value by
// value in the same order as summing all passes at once; each pass is dropped right after,
// so memory holds one pass, not all of them.
void accumulate(const RgbImage& part, int width, int height, int k, std::vector<double>& sum) {
    const int big_w = width * k;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x)
            for (int c = 0; c < 3; ++c) {
                double& into = sum[(size_t(y) * size_t(width) + size_t(x)) * 3 + size_t(c)];
                for (int t = 0; t < k; ++t)
                    for (int s = 0; s < k; ++s)
                        into +=
                            part.rgb[(size_t(y * k + t) * size_t(big_w) + size_t(x * k + s)) * 3 +
                                     size_t(c)];
            }
}

// The box average over k x k blocks.
RgbImage box_average(const std::vector<double>& sum, int width, int height, int k) {
    RgbImage out;
    out.width = width;
    out.height = height;
    out.rgb.resize(sum.size());
    for (size_t i = 0; i < sum.size(); ++i) out.rgb[i] = float(sum[i] / double(k * k));
    return out;
}

}  // namespace

namespace {

// The pass images an earlier export of this scene into `dir` named in its NAME.shadeval.json
// (renders of that export: stale once it is replaced); none when there is no such file.
std::vector<std::string> earlier_pass_images(const Scene& scene, const fs::path& dir) {
    const fs::path sidecar = dir / (pov::file_stem(scene) + pov::kSidecarSuffix);
    std::string text;
    if (!fs::is_regular_file(sidecar) || !read_regular_file(sidecar, 1 << 20, text).empty())
        return {};
    const auto j = nlohmann::json::parse(text, nullptr, false);
    std::vector<std::string> out;
    if (j.is_discarded() || !j.is_object() || j.value("format", "") != pov::kSidecarFormat ||
        !j.contains("passes") || !j["passes"].is_array())
        return out;
    for (const auto& p : j["passes"])
        if (p.is_object() && p.contains("image") && p["image"].is_string())
            out.push_back(p["image"].get<std::string>());
    return out;
}

}  // namespace

std::string export_povray(const Scene& scene, const fs::path& dir, const PovScaleHint& hint) {
    // Renders of an earlier export here go first: their scale and passes may not be this
    // export's, and a readback of the folder must not take them for its renders.
    if (auto e = remove_earlier_export_files(dir, earlier_pass_images(scene, dir)); !e.empty())
        return e;
    return export_into(scene, dir, scene.image.k, Hand::Required, hint);
}

ExternalRender render_povray(const Scene& scene, const ExternalOptions& options,
                             const PovScaleHint& hint) {
    const auto start = std::chrono::steady_clock::now();
    ExternalRender r;
    r.differences = pov::model_differences(scene);
    auto fail = [&](int code, std::string msg) {
        r.exit_code = code;
        r.error = std::move(msg);
        r.wall_seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        return r;
    };
    const int k = options.grid_k.value_or(scene.image.k);
    if (auto e = check_external_size(scene, k, "povray"); !e.empty())
        return fail(kExitUsageOrInput, e);
    if (auto e = povray_problem(options); !e.empty()) return fail(kExitRendererFailed, e);

    JobDir dir;
    if (auto e = dir.open(options.keep_dir, "povray"); !e.empty()) return fail(kJobDirExit, e);
    if (auto e =
            export_into(scene, dir.path(), k, dir.kept() ? Hand::IfPossible : Hand::None, hint);
        !e.empty())
        return fail(kJobDirExit, e);

    const std::vector<pov::Pass> ps = pov::passes(scene);
    // Quantisation is absolute (about 7.6e-6 of the bound), but exact at 0: a background much
    // brighter than every surface gets a pass of its own (surfaces 0 there), so it does not
    // cost the surfaces precision.
    // The maxima are the reference image's (float, one sample per pixel); a render that
    // still clips is redone with the bound that cannot clip (analytic_bound).
    const ImageMaxima maxima = hint.image_maxima();
    const bool separate = maxima.background > 2.0 * maxima.surfaces;
    double bound =
        margin(separate ? maxima.surfaces : std::max(maxima.surfaces, maxima.background));
    double background_bound = separate ? margin(maxima.background) : bound;
    for (int attempt = 0;; ++attempt) {
        std::vector<double> sum(size_t(scene.image.width) * size_t(scene.image.height) * 3, 0.0);
        bool clipped = false;
        r.trace_seconds = 0.0;
        for (size_t p = 0; p < ps.size(); ++p) {
            PassResult pr =
                run_pass(scene, options, dir, k, int(p) + 1, bound, separate ? 0.0 : bound);
            if (!pr.error.empty()) return fail(pr.exit_code, pr.error);
            r.trace_seconds += pr.trace_seconds;
            clipped |= pr.clipped;
            accumulate(pr.image, scene.image.width, scene.image.height, k, sum);
        }
        if (separate) {
            PassResult pr = run_pass(scene, options, dir, k, 1, 0.0, background_bound);
            if (!pr.error.empty()) return fail(pr.exit_code, pr.error);
            r.trace_seconds += pr.trace_seconds;
            clipped |= pr.clipped;
            accumulate(pr.image, scene.image.width, scene.image.height, k, sum);
        }
        // Clipping: the reference's maximum missed a peak (or the model differs); retry with
        // the analytic bound, then keep doubling (inverse_square lights have no bound).
        if (clipped && attempt < 6) {
            bound = attempt == 0 ? std::max(2.0 * bound, pov::analytic_bound(scene)) : 2.0 * bound;
            background_bound = separate ? 2.0 * background_bound : bound;
            continue;
        }
        r.image = box_average(sum, scene.image.width, scene.image.height, k);
        // Each pass rounds every value to 1/65535 of its scale; the rounding errors add up
        // over the passes at most (the box average does not grow them).
        const double q =
            0.5 / 65535.0 * (double(ps.size()) * bound + (separate ? background_bound : 0.0));
        r.differences.push_back(
            {"png16-quantisation",
             fmt::format("POV-Ray's linear 16-bit PNG rounds each value to 1/65535 of the "
                         "render's scale ({:.4g}, {} pass{}): |error| <= {:.3g}",
                         bound, ps.size() + (separate ? 1 : 0),
                         ps.size() + (separate ? 1 : 0) == 1 ? "" : "es", q),
             q});
        break;
    }
    r.wall_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
}

}  // namespace shadeval
