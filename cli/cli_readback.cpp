// `shadeval readback DIR -o OUT.exr`: the scene's image from a hand run of an export
// (`povray DIR/NAME.ini`). Reads DIR/NAME.shadeval.json (exporters/pov/pov_writer.h), every
// pass image it names (16-bit linear PNG, k times the scene's size), multiplies by the scale
// K, sums the passes in double, box-averages k x k blocks and writes float32 RGB OUT.exr.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <sys/stat.h>
#include <nlohmann/json.hpp>

#include "cli/cli.h"
#include "core/exit_codes.h"
#include "core/image_io.h"
#include "core/input_file.h"
#include "exporters/common/readback.h"
#include "exporters/pov/pov_writer.h"

namespace shadeval {

namespace {

namespace fs = std::filesystem;

// NAME.shadeval.json: a few hundred bytes as exported.
constexpr int64_t kMaxSidecarBytes = int64_t(1) << 20;

struct ReadbackArgs {
    std::string dir;
    std::string out;
};

struct Export {
    fs::path sidecar;
    int width = 0, height = 0, k = 1;
    double scale = 0.0;
    std::vector<std::string> images;
};

// The one NAME.shadeval.json in `dir`, parsed and checked; "" or the message.
std::string read_sidecar(const fs::path& dir, Export& e) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
        return fmt::format(
            "{}: not a folder; expected the folder of a `shadeval export --to "
            "povray`",
            dir.string());
    std::vector<fs::path> found;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        const std::string suffix = pov::kSidecarSuffix;
        if (name.size() > suffix.size() &&
            name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
            found.push_back(it->path());
    }
    if (ec) return fmt::format("{}: cannot list the folder: {}", dir.string(), ec.message());
    if (found.empty())
        return fmt::format(
            "{}: no *{} in the folder; expected the folder of a `shadeval export "
            "--to povray` (export again if it predates readback)",
            dir.string(), pov::kSidecarSuffix);
    if (found.size() > 1) {
        std::sort(found.begin(), found.end());
        std::string names;
        for (const auto& f : found) names += " " + f.filename().string();
        return fmt::format("{}: more than one export in the folder:{}; expected one", dir.string(),
                           names);
    }
    e.sidecar = found.front();
    std::string text;
    if (auto err = read_regular_file(e.sidecar, kMaxSidecarBytes, text); !err.empty()) return err;
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    auto bad = [&](const std::string& what) {
        return fmt::format("{}: {}; expected the file `shadeval export --to povray` writes",
                           e.sidecar.string(), what);
    };
    if (j.is_discarded() || !j.is_object()) return bad("not a JSON object");
    // Each field's type is checked before it is read: json's value() and get() throw on
    // another type (a "format": 5 was an internal error).
    if (!j.contains("format") || !j["format"].is_string() ||
        j["format"].get<std::string>() != pov::kSidecarFormat)
        return bad(fmt::format(
            "\"format\" is not \"{}\" (got {})", pov::kSidecarFormat,
            j.contains("format")
                ? j["format"].dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)
                : std::string("nothing")));
    for (const char* key : {"width", "height", "k"})
        if (!j.contains(key) || !j[key].is_number_integer() || j[key].get<long long>() < 1 ||
            j[key].get<long long>() > 1000000)
            return bad(fmt::format("\"{}\" is not an integer in 1..1000000", key));
    e.width = j["width"].get<int>();
    e.height = j["height"].get<int>();
    e.k = j["k"].get<int>();
    if (int64_t(e.width) * e.k * int64_t(e.height) * e.k > kMaxExternalPixels)
        return bad(fmt::format("{} x {} at k = {} is over the limit of {} pixels", e.width,
                               e.height, e.k, kMaxExternalPixels));
    if (!j.contains("scale") || !j["scale"].is_number() || !(j["scale"].get<double>() > 0.0) ||
        !std::isfinite(j["scale"].get<double>()))
        return bad("\"scale\" is not a finite number > 0");
    e.scale = j["scale"].get<double>();
    if (!j.contains("passes") || !j["passes"].is_array() || j["passes"].empty())
        return bad("\"passes\" is not a non-empty array");
    for (const auto& p : j["passes"]) {
        if (!p.is_object() || !p.contains("image") || !p["image"].is_string())
            return bad("a pass has no \"image\" string");
        const fs::path image(p["image"].get<std::string>());
        // A name inside the folder, never a path out of it.
        if (image.empty() || image.has_parent_path() || image.is_absolute() || image == "." ||
            image == "..")
            return bad(fmt::format("pass image \"{}\" is not a file name", image.string()));
        e.images.push_back(image.string());
    }
    return {};
}

int run_readback(const ReadbackArgs& a) {
    const fs::path dir(a.dir);
    Export e;
    if (auto err = read_sidecar(dir, e); !err.empty()) {
        std::fprintf(stderr, "shadeval readback: %s\n", err.c_str());
        return kExitUsageOrInput;
    }
    const int big_w = e.width * e.k, big_h = e.height * e.k;
    const std::string ini = e.sidecar.filename().string().substr(
        0, e.sidecar.filename().string().size() - std::string(pov::kSidecarSuffix).size());
    // Every pass checked before any is summed, so that one run names every missing or
    // wrong-sized image.
    std::vector<std::string> problems;
    for (const auto& name : e.images) {
        std::error_code ec;
        const fs::path p = dir / name;
        if (!fs::exists(p, ec)) {
            problems.push_back(fmt::format("{}: missing (render it with povray {}.ini)", p.string(),
                                           (dir / ini).string()));
            continue;
        }
        // A pass image older than the export is an earlier export's render: a re-export into
        // the folder must not be summed with the old images (render it again).
        struct stat image_st {
        }, sidecar_st{};
        if (::stat(p.c_str(), &image_st) == 0 && ::stat(e.sidecar.c_str(), &sidecar_st) == 0 &&
            (image_st.st_mtim.tv_sec < sidecar_st.st_mtim.tv_sec ||
             (image_st.st_mtim.tv_sec == sidecar_st.st_mtim.tv_sec &&
              image_st.st_mtim.tv_nsec < sidecar_st.st_mtim.tv_nsec))) {
            problems.push_back(fmt::format(
                "{}: older than the export {} (an earlier export's render); render it again "
                "with povray {}.ini",
                p.string(), e.sidecar.filename().string(), (dir / ini).string()));
            continue;
        }
        RgbImage probe;
        if (auto err = read_render_back(p, big_w, big_h, probe); !err.empty())
            problems.push_back(err);
    }
    if (!problems.empty()) {
        std::fprintf(stderr, "shadeval readback: %zu of %zu pass image%s unusable:\n",
                     problems.size(), e.images.size(), e.images.size() == 1 ? "" : "s");
        for (const auto& p : problems) std::fprintf(stderr, "  %s\n", p.c_str());
        return kExitUsageOrInput;
    }

    std::vector<double> sum(size_t(e.width) * size_t(e.height) * 3, 0.0);
    size_t at_max = 0;
    for (const auto& name : e.images) {
        RgbImage img;
        if (auto err = read_render_back(dir / name, big_w, big_h, img); !err.empty()) {
            std::fprintf(stderr, "shadeval readback: %s\n", err.c_str());
            return kExitUsageOrInput;
        }
        for (int y = 0; y < big_h; ++y)
            for (int x = 0; x < big_w; ++x)
                for (int c = 0; c < 3; ++c) {
                    const float v =
                        img.rgb[(size_t(y) * size_t(big_w) + size_t(x)) * 3 + size_t(c)];
                    at_max += v >= 1.0f;
                    sum[(size_t(y / e.k) * size_t(e.width) + size_t(x / e.k)) * 3 + size_t(c)] +=
                        double(v) * e.scale;
                }
    }
    RgbImage out;
    out.width = e.width;
    out.height = e.height;
    out.rgb.resize(sum.size());
    // No Inf or NaN in an output: a scale that takes a value past float32's range (a
    // hand-edited "scale": 1e308) is an input error, not an image of Inf.
    size_t overflow = 0;
    for (size_t i = 0; i < sum.size(); ++i) {
        const double v = sum[i] / double(e.k * e.k);
        overflow += !(std::abs(v) <= double(std::numeric_limits<float>::max()));
        out.rgb[i] = float(v);
    }
    if (overflow > 0) {
        std::fprintf(stderr,
                     "shadeval readback: %s: \"scale\" %g takes %zu values past float32's range "
                     "(%g); expected the scale the export wrote\n",
                     e.sidecar.string().c_str(), e.scale, overflow,
                     double(std::numeric_limits<float>::max()));
        return kExitUsageOrInput;
    }
    if (auto err = write_rgb_exr(a.out, out); !err.empty()) {
        std::fprintf(stderr, "shadeval readback: %s\n", err.c_str());
        return kExitUsageOrInput;
    }
    if (at_max > 0)
        std::fprintf(stderr,
                     "shadeval readback: warning: %zu values are at the PNG's maximum and may "
                     "have clipped (was the scale changed?)\n",
                     at_max);
    const double q = 0.5 / 65535.0 * e.scale * double(e.images.size());
    std::fprintf(stdout,
                 "%s: %zu pass%s x %.6g, %d x %d box-averaged from %d x %d: %d x %d float32 RGB "
                 "(16-bit quantisation |error| <= %.3g)\n",
                 a.out.c_str(), e.images.size(), e.images.size() == 1 ? "" : "es", e.scale, e.k,
                 e.k, big_w, big_h, e.width, e.height, q);
    return kExitOk;
}

}  // namespace

Command add_readback_command(CLI::App& app) {
    auto args = std::make_shared<ReadbackArgs>();
    CLI::App* cmd = app.add_subcommand(
        "readback",
        "Assemble a hand run of a POV-Ray export (povray DIR/NAME.ini) into the scene's image: "
        "sum the passes, undo the scale, box-average k x k blocks, write float32 RGB OUT.exr. "
        "Exit 2 names every missing or wrong-sized pass image");
    cmd->add_option("dir", args->dir,
                    "The export folder (shadeval export SCENE --to povray -o DIR)")
        ->required();
    cmd->add_option("-o,--output", args->out, "Output EXR path")
        ->required()
        ->check([](const std::string& s) {
            return s.size() > 4 && s.substr(s.size() - 4) == ".exr" ? std::string()
                                                                    : "must end in .exr";
        });
    return [args] { return run_readback(*args); };
}

}  // namespace shadeval
