// `shadeval validate [SCENE|DIR...] --out DIR`: render each scene with each renderer (reusing
// unchanged renders), compare against the reference on the spec's interior pixels, and
// write DIR/report.json and DIR/index.html.
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "cli/cli.h"
#include "compare/flip.h"
#include "compare/masks.h"
#include "compare/metrics.h"
#include "core/cleanup.h"
#include "core/exit_codes.h"
#include "core/image_io.h"
#include "core/process.h"
#include "exporters/common/external.h"
#include "reference/render.h"
#include "scene/loader.h"
#include "validate/differences.h"
#include "validate/gate.h"
#include "validate/renderers.h"
#include "validate/report.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

struct ValidateArgs {
    std::vector<std::string> inputs;
    std::string out;
    std::string renderers = "reference,povray,blender,blender-physical";
    int jobs = 1;
    std::string baseline;
    bool update_baseline = false;
    std::string povray = "povray", blender = "blender";
    double timeout = 600.0;
    double baseline_tolerance = 1e-5;
    std::string bench;  // a `shadeval bench --out` folder to embed in index.html
};

// --- content hashes for the render cache -----------------------------------------------

struct Hash {
    uint64_t h = 1469598103934665603ull;  // FNV-1a 64
    void add(const void* data, size_t n) {
        const auto* p = static_cast<const unsigned char*>(data);
        for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
    }
    void add(const std::string& s) {
        add(s.data(), s.size());
        add("\0", 1);
    }
    bool add_file(const fs::path& path) {
        std::ifstream in(path, std::ios::binary);
        if (!in) return false;
        std::vector<char> buf(1 << 16);
        while (in) {
            in.read(buf.data(), std::streamsize(buf.size()));
            add(buf.data(), size_t(in.gcount()));
        }
        return true;
    }
    std::string hex() const { return fmt::format("{:016x}", h); }
};

// shadeval's own executable: a change to the renderer or the exporters invalidates renders.
const std::string& self_hash() {
    static const std::string h = [] {
        Hash x;
        x.add_file("/proc/self/exe");
        return x.hex();
    }();
    return h;
}

// The identity of an external renderer stands for its version and set-up without running
// it: the file PATH resolves it to (symlinks followed) and a hash of that file's content
// (computed once per path + size + mtime in nanoseconds within the process), plus the
// environment variables that change what it renders (POVINI, POVRAY_*, BLENDER_USER_*,
// BLENDER_SYSTEM_*, OCIO). What a wrapper script runs or reads is outside it.
std::string executable_identity(const std::string& program) {
    const fs::path p = find_executable(program);
    struct stat st {};
    if (p.empty() || ::stat(p.c_str(), &st) != 0) return program + ":missing";
    std::error_code ec;
    const fs::path real = fs::canonical(p, ec);
    if (ec) return program + ":missing";
    const std::string stamp = fmt::format("{}:{}:{}.{:09d}", real.string(), st.st_size,
                                          st.st_mtim.tv_sec, st.st_mtim.tv_nsec);
    static std::mutex mutex;
    static std::vector<std::pair<std::string, std::string>> known;  // stamp -> content hash
    std::string content;
    {
        std::lock_guard<std::mutex> lock(mutex);
        for (const auto& [k, v] : known)
            if (k == stamp) content = v;
    }
    if (content.empty()) {
        Hash h;
        if (!h.add_file(real)) return program + ":unreadable";
        content = h.hex();
        std::lock_guard<std::mutex> lock(mutex);
        known.emplace_back(stamp, content);
    }
    std::vector<std::string> vars;
    for (char** e = environ; *e != nullptr; ++e) {
        const std::string v = *e;
        const std::string name = v.substr(0, v.find('='));
        if (name == "POVINI" || name == "OCIO" || name.rfind("POVRAY_", 0) == 0 ||
            name.rfind("BLENDER_USER_", 0) == 0 || name.rfind("BLENDER_SYSTEM_", 0) == 0)
            vars.push_back(v);
    }
    std::sort(vars.begin(), vars.end());
    Hash env;
    for (const auto& v : vars) env.add(v);
    return fmt::format("{}:{}:{}:env {}", real.string(), st.st_size, content, env.hex());
}

// Scene text plus every OBJ file it names.
std::string scene_hash(const fs::path& file) {
    Hash x;
    x.add_file(file);
    std::ifstream in(file);
    try {
        const json j = json::parse(in);
        if (j.contains("objects") && j["objects"].is_array())
            for (const auto& o : j["objects"])
                if (o.is_object() && o.contains("file") && o["file"].is_string())
                    x.add_file(file.parent_path() / o["file"].get<std::string>());
    } catch (const json::exception&) {  // the loader reports it
    }
    return x.hex();
}

MetricSet measure(const RgbImage& ref, const RgbImage& img, const Mask* mask, double threshold,
                  const FlipResult& flip) {
    MetricSet m;
    m.pointwise = pointwise(ref, img, mask, threshold);
    m.ssim = ssim(ref, img, mask);
    m.flip = masked_mean(flip.error_map, mask);
    return m;
}

// An SVG plot of luminance along the image row through the reference's brightest interior
// pixel (the highlight), reference against the renderer: where physical mode moves, widens
// or scales the highlight, it shows at a glance.
std::string write_profile_svg(const fs::path& path, const RgbImage& ref, const RgbImage& img,
                              const Mask& interior, const std::string& name) {
    auto lum = [](const RgbImage& im, size_t p) {
        return 0.2126 * im.rgb[p * 3] + 0.7152 * im.rgb[p * 3 + 1] + 0.0722 * im.rgb[p * 3 + 2];
    };
    size_t best = 0;
    double best_v = -1.0;
    for (size_t p = 0; p < interior.size(); ++p)
        if (interior[p] && lum(ref, p) > best_v) {
            best_v = lum(ref, p);
            best = p;
        }
    const int w = ref.width, row = int(best / size_t(std::max(1, w)));
    double top = 1e-6;
    for (int x = 0; x < w; ++x) {
        const size_t p = size_t(row) * size_t(w) + size_t(x);
        top = std::max({top, lum(ref, p), lum(img, p)});
    }
    const double W = 480, H = 200, m = 30;
    auto poly = [&](const RgbImage& im) {
        std::string pts;
        for (int x = 0; x < w; ++x) {
            const double v = lum(im, size_t(row) * size_t(w) + size_t(x));
            pts += fmt::format("{:.1f},{:.1f} ", m + (W - 2 * m) * x / std::max(1, w - 1),
                               H - m - (H - 2 * m) * v / top);
        }
        return pts;
    };
    const std::string svg = fmt::format(
        R"(<svg xmlns="http://www.w3.org/2000/svg" width="{0}" height="{1}" font-family="sans-serif" font-size="11">)"
        R"(<rect width="{0}" height="{1}" fill="white"/>)"
        R"(<line x1="{2}" y1="{3}" x2="{4}" y2="{3}" stroke="#999"/><line x1="{2}" y1="{2}" x2="{2}" y2="{3}" stroke="#999"/>)"
        R"(<text x="{2}" y="14">luminance along row {5} (max {6:.3g})</text>)"
        R"(<polyline fill="none" stroke="#222" stroke-width="1.5" points="{7}"/>)"
        R"(<polyline fill="none" stroke="#d9480f" stroke-width="1.5" points="{8}"/>)"
        R"(<text x="{4}" y="{9}" text-anchor="end">black: reference, orange: {10}</text></svg>)",
        W, H, m, H - m, W - m, row, top, poly(ref), poly(img), H - 8, name);
    return write_text_atomically(path, svg);
}

// --- one scene ---------------------------------------------------------------------------

RendererResult make_result(std::string renderer, std::string status, std::string reason) {
    RendererResult r;
    r.renderer = std::move(renderer);
    r.status = std::move(status);
    r.reason = std::move(reason);
    return r;
}

class Validator {
  public:
    Validator(const ValidateArgs& args, std::vector<std::string> renderers)
        : args_(args), renderers_(std::move(renderers)), out_(args.out) {}

    SceneReport run(const fs::path& file, int index, int total, int& exit_code);

  private:
    const ValidateArgs& args_;
    std::vector<std::string> renderers_;
    fs::path out_;
    std::mutex log_mutex_;

    void progress(const std::string& line) {
        std::lock_guard<std::mutex> lock(log_mutex_);
        std::fprintf(stderr, "%s\n", line.c_str());
    }
    fs::path cache_dir(const std::string& renderer, const std::string& key) const {
        return out_ / "cache" / (renderer + "-" + key);
    }
    std::string judge_into(RendererResult& r, const Scene& scene, const RgbImage& ref,
                           const RgbImage& img, const Mask& interior,
                           const std::vector<ModelDifference>& named);
};

// Scopes the named differences (their regions and sizes), judges the render by the gate and
// records, per difference, what it covered and explained; draws the regions over the heat map.
// Returns the error of writing the regions' picture ("" when none).
std::string Validator::judge_into(RendererResult& r, const Scene& scene, const RgbImage& ref,
                                  const RgbImage& img, const Mask& interior,
                                  const std::vector<ModelDifference>& named) {
    ScopeInputs in;
    in.scene = &scene;
    in.renderer = r.renderer;
    in.reference = &ref;
    std::vector<ScopedDifference> scoped = scope_differences(in, named);
    const Gate g = gate_for(scene, r.renderer);
    const Verdict v = judge(ref, img, interior, g, scoped);
    const auto& m = r.metrics->interior.pointwise;
    r.status = v.status;
    r.reason =
        v.reason + fmt::format("; max abs {:.3g} at ({}, {})", m.max_abs, m.max_at[0], m.max_at[1]);
    r.differences.clear();
    std::vector<RegionLayer> layers;
    for (const auto& d : scoped) {
        NamedDifference nd;
        nd.id = d.id;
        nd.detail = d.detail;
        nd.scope = d.kind == ScopedDifference::Kind::Region   ? "region"
                   : d.kind == ScopedDifference::Kind::Global ? "global"
                                                              : "measurement";
        nd.pixels = d.pixels;
        nd.explained = d.explained;
        nd.max_error = d.max_error;
        nd.mean_error = d.mean_error;
        if (d.bounded()) nd.predicted = double(d.predicted);
        r.differences.push_back(nd);
        if (d.kind == ScopedDifference::Kind::Region) layers.push_back({&d.region, d.bounded()});
    }
    if (!layers.empty()) {
        r.regions = fmt::format("img/{}-{}-regions.png", scene.name, r.renderer);
        RgbImage shown = img;
        zero_nonfinite(shown);
        return write_region_overlay(out_ / r.regions, heatmap_image(ref, shown), layers);
    }
    return {};
}

// A cached render is reused only when its recorded size and hash still match.
bool cache_valid(const fs::path& dir) {
    std::ifstream in(dir / "meta.json");
    if (!in) return false;
    try {
        const json meta = json::parse(in);
        for (const auto& f : meta.at("files")) {
            const fs::path p = dir / f.at("name").get<std::string>();
            std::error_code ec;
            if (fs::file_size(p, ec) != f.at("size").get<uintmax_t>() || ec) return false;
            Hash h;
            h.add_file(p);
            if (h.hex() != f.at("hash").get<std::string>()) return false;
        }
        return true;
    } catch (const json::exception&) {
        return false;
    }
}

// Written last, after the files it lists: an entry interrupted before it is never reused.
std::string write_cache_meta(const fs::path& dir, const std::vector<std::string>& names,
                             const json& extra) {
    json meta = extra;
    meta["files"] = json::array();
    for (const auto& n : names) {
        Hash h;
        std::error_code ec;
        const auto size = fs::file_size(dir / n, ec);
        if (ec || !h.add_file(dir / n))
            return fmt::format("{}: cannot read back the cached file", (dir / n).string());
        meta["files"].push_back({{"name", n}, {"size", size}, {"hash", h.hex()}});
    }
    return write_text_atomically(dir / "meta.json", meta.dump(2));
}

SceneReport Validator::run(const fs::path& file, int index, int total, int& exit_code) {
    SceneReport rep;
    rep.file = file.string();
    rep.name = file.stem().string();
    // The cache key is the hash of the files as read before and after loading: a scene or
    // OBJ replaced in between is caught instead of stored under the wrong key.
    const std::string key = scene_hash(file);
    LoadResult loaded = load_scene_file(file);
    if (loaded && scene_hash(file) != key)
        loaded = {std::nullopt, file.string() +
                                    ": the scene or one of its OBJ files changed while it was "
                                    "read; run again"};
    if (!loaded) {
        RendererResult r = make_result("reference", "error", loaded.error);
        rep.results.push_back(r);
        exit_code = worst_exit(exit_code, kExitUsageOrInput);
        progress(fmt::format("[{}/{}] {}: input error: {}", index, total, rep.name, loaded.error));
        return rep;
    }
    const Scene& scene = *loaded.scene;
    rep.name = scene.name;
    rep.description = scene.description;
    const fs::path img_dir = out_ / "img";
    auto row_error = [&](std::string reason) {
        RendererResult r = make_result("reference", "error", std::move(reason));
        progress(fmt::format("[{}/{}] {}: error: {}", index, total, rep.name, r.reason));
        rep.results.push_back(r);
        exit_code = worst_exit(exit_code, kExitUsageOrInput);
        return rep;
    };
    std::error_code ec;
    fs::create_directories(img_dir, ec);
    if (ec) return row_error(fmt::format("cannot create {}: {}", img_dir.string(), ec.message()));

    // The reference: image + aux, cached by scene and executable.
    Hash rk;
    rk.add(key);
    rk.add(self_hash());
    rk.add("reference/double");
    const fs::path ref_dir = cache_dir("reference", rk.hex());
    const auto t0 = std::chrono::steady_clock::now();
    RendererResult ref_result =
        make_result("reference", "pass", "the accuracy reference (double precision)");
    RgbImage ref;
    EdgeMasks masks;
    auto read_reference = [&]() -> std::string {
        if (auto e = read_rgb(ref_dir / "image.exr", ref); !e.empty()) return e;
        return read_edge_masks(ref_dir / "image.aux.exr", masks);
    };
    ref_result.cached = cache_valid(ref_dir);
    if (ref_result.cached) {
        if (auto e = read_reference(); !e.empty()) {
            ref_result.cached = false;
            progress(
                fmt::format("[{}/{}] {}: the cached reference does not read back ({}); "
                            "rendering it again",
                            index, total, scene.name, e));
        }
    } else if (fs::exists(ref_dir / "meta.json", ec)) {
        progress(
            fmt::format("[{}/{}] {}: the cached reference {} failed verification; "
                        "rendering it again",
                        index, total, scene.name, ref_dir.string()));
    }
    if (!ref_result.cached) {
        fs::create_directories(ref_dir, ec);
        if (ec)
            return row_error(fmt::format("cannot create the cache folder {}: {}", ref_dir.string(),
                                         ec.message()));
        const RenderResult img = render(scene);
        if (auto err = write_render(img, img.aux, {ref_dir / "image.exr", true, {}}); !err.empty())
            return row_error(err);
        if (auto err =
                write_cache_meta(ref_dir, {"image.exr", "image.aux.exr"}, {{"scene", rep.file}});
            !err.empty())
            progress(fmt::format("[{}/{}] {}: not cached: {}", index, total, scene.name, err));
        if (auto e = read_reference(); !e.empty())
            return row_error("cannot read the reference render back: " + e);
    }
    ref_result.time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (const size_t bad = zero_nonfinite(ref); bad > 0) {
        // Radiance beyond float32 (the loader refuses what it can bound): nothing to compare.
        ref_result.status = "error";
        ref_result.reason = fmt::format(
            "the reference render has {} NaN/Inf values: the scene's radiance overflows "
            "float32 output",
            bad);
        rep.results.push_back(ref_result);
        exit_code = worst_exit(exit_code, kExitUsageOrInput);
        return rep;
    }
    rep.reference_image = fmt::format("img/{}-reference.png", scene.name);
    if (auto err = write_png_preview(out_ / rep.reference_image, ref); !err.empty())
        return row_error("cannot write the report's image: " + err);
    ref_result.image = rep.reference_image;
    ref_result.exr = fs::relative(ref_dir / "image.exr", out_).string();
    rep.results.push_back(ref_result);
    progress(fmt::format("[{}/{}] {} reference: {:.2f} s{}", index, total, scene.name,
                         ref_result.time_s, ref_result.cached ? " (cached)" : ""));

    // Metrics and the report's pictures; returns the first write error ("" when none).
    auto compare_into = [&](RendererResult& r, const RgbImage& img,
                            const std::string& name) -> std::string {
        const FlipResult flip = flip_hdr(ref, img);
        RegionMetrics m;
        m.interior = measure(ref, img, &masks.interior, 1e-4, flip);
        m.edge = measure(ref, img, &masks.edge, 1e-4, flip);
        m.all = measure(ref, img, nullptr, 1e-4, flip);
        r.metrics = m;
        r.image = fmt::format("img/{}-{}.png", scene.name, name);
        r.heatmap = fmt::format("img/{}-{}-diff.png", scene.name, name);
        std::string err = write_png_preview(out_ / r.image, img);
        if (err.empty()) err = write_heatmap(out_ / r.heatmap, ref, img);
        if (err.empty() && name == "blender-physical") {
            r.profile = fmt::format("img/{}-{}-profile.svg", scene.name, name);
            err = write_profile_svg(out_ / r.profile, ref, img, masks.interior, name);
        }
        return err;
    };
    // A picture the report could not write is an error of its row (the page would show a
    // stale or missing image), whatever the comparison said.
    auto picture_error = [&](RendererResult& r, const std::string& err) {
        if (err.empty()) return;
        r.status = "error";
        r.reason = "cannot write the report's images: " + err;
        exit_code = worst_exit(exit_code, kExitUsageOrInput);
    };

    if (!args_.baseline.empty()) {
        RendererResult r = make_result("baseline", "pass", "");
        const fs::path base = fs::path(args_.baseline) / (scene.name + ".exr");
        RgbImage b;
        if (args_.update_baseline) {
            fs::create_directories(args_.baseline);
            const std::string err = write_rgb_exr(base, ref);
            r.status = err.empty() ? "pass" : "error";
            r.reason = err.empty() ? "baseline updated: " + base.string() : err;
            if (!err.empty()) exit_code = worst_exit(exit_code, kExitUsageOrInput);
        } else if (!fs::exists(base)) {
            // A scene without a baseline yet is new, not broken: say how to add it.
            r.status = "new";
            r.reason = fmt::format(
                "no baseline {} yet; add it with: shadeval validate {} --renderers reference "
                "--baseline {} --update-baseline --out DIR",
                base.string(), rep.file, args_.baseline);
        } else if (auto err = read_rgb(base, b); !err.empty()) {
            r.status = "error";
            r.reason = "cannot read the baseline: " + err;
            exit_code = worst_exit(exit_code, kExitUsageOrInput);
        } else if (b.width != ref.width || b.height != ref.height) {
            r.status = "fail";
            r.reason = fmt::format("baseline is {}x{}, the render {}x{}", b.width, b.height,
                                   ref.width, ref.height);
            exit_code = worst_exit(exit_code, kExitComparisonFailed);
        } else {
            const size_t bad = zero_nonfinite(b);  // values; the gate below refuses any
            const std::string picture = compare_into(r, b, "baseline");
            const auto& all = r.metrics->all.pointwise;
            // Baselines gate every pixel: the same renderer must reproduce its own image, and
            // a NaN or Inf on either side is never a match.
            const bool ok = bad == 0 && all.max_abs <= args_.baseline_tolerance;
            r.status = ok ? "pass" : "fail";
            r.reason = fmt::format(
                "max abs {:.3g} over all pixels at ({}, {}) vs baseline "
                "tolerance {:.3g}; mean abs {:.3g}",
                all.max_abs, all.max_at[0], all.max_at[1], args_.baseline_tolerance, all.mean_abs);
            if (bad) r.reason = fmt::format("{} NaN/Inf values in the baseline; ", bad) + r.reason;
            if (!ok) exit_code = worst_exit(exit_code, kExitComparisonFailed);
            picture_error(r, picture);
        }
        progress(fmt::format("[{}/{}] {} baseline: {} {}", index, total, scene.name, r.status,
                             r.reason));
        rep.results.push_back(r);
    }

    for (const auto& name : renderers_) {
        if (name == "reference") continue;
        RendererResult r = make_result(name, "pass", "");
        ExternalOptions opt;
        opt.povray = args_.povray;
        opt.blender = args_.blender;
        opt.timeout_seconds = args_.timeout;
        Hash k;
        k.add(key);
        k.add(self_hash());
        k.add(name);
        k.add(executable_identity(name == "povray" ? args_.povray : args_.blender));
        const fs::path dir = cache_dir(name, k.hex());
        RgbImage img;
        std::vector<ModelDifference> named;  // as the exporter named them
        const auto start = std::chrono::steady_clock::now();
        // A cached render is reused only when it verifies and reads back; anything else is
        // said and rendered again, never blamed on the renderer.
        bool reuse = cache_valid(dir);
        if (reuse) {
            if (auto e = read_rgb(dir / "image.exr", img); !e.empty()) {
                reuse = false;
                progress(
                    fmt::format("[{}/{}] {} {}: the cached render does not read back ({}); "
                                "rendering it again",
                                index, total, scene.name, name, e));
            }
        } else if (std::error_code e2; fs::exists(dir / "meta.json", e2)) {
            progress(
                fmt::format("[{}/{}] {} {}: the cached render {} failed verification; "
                            "rendering it again",
                            index, total, scene.name, name, dir.string()));
        }
        if (reuse) {
            r.cached = true;
            std::ifstream in(dir / "meta.json");
            const json meta = json::parse(in, nullptr, false);
            if (meta.is_object() && meta.contains("differences"))
                for (const auto& d : meta["differences"]) {
                    ModelDifference md{d.value("id", ""), d.value("detail", ""), std::nullopt};
                    if (d.contains("global_bound") && d["global_bound"].is_number())
                        md.global_bound = d["global_bound"].get<double>();
                    named.push_back(md);
                }
        } else {
            const ExternalRender er = render_external(*parse_renderer(name), scene, opt);
            named = er.differences;
            if (er.exit_code != kExitOk) {
                for (const auto& d : er.differences) {
                    NamedDifference nd;
                    nd.id = d.id;
                    nd.detail = d.detail;
                    r.differences.push_back(nd);
                }
                r.status = "error";
                r.reason = er.error.substr(0, er.error.find('\n'));
                r.log = er.error;
                r.time_s =
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                exit_code = worst_exit(exit_code, er.exit_code);
                progress(fmt::format("[{}/{}] {} {}: error: {}", index, total, scene.name, name,
                                     r.reason));
                rep.results.push_back(r);
                continue;
            }
            img = er.image;
            fs::create_directories(dir, ec);
            json diffs = json::array();
            for (const auto& d : er.differences) {
                json jd = {{"id", d.id}, {"detail", d.detail}};
                if (d.global_bound) jd["global_bound"] = *d.global_bound;
                diffs.push_back(jd);
            }
            std::string err = write_rgb_exr(dir / "image.exr", img);
            if (err.empty())
                err = write_cache_meta(dir, {"image.exr"},
                                       {{"scene", rep.file}, {"differences", diffs}});
            if (!err.empty())
                progress(fmt::format("[{}/{}] {} {}: not cached: {}", index, total, scene.name,
                                     name, err));
        }
        r.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        r.exr = fs::relative(dir / "image.exr", out_).string();
        if (img.width != ref.width || img.height != ref.height) {
            r.status = "error";
            r.reason = fmt::format("{} returned a {}x{} image; expected {}x{}", name, img.width,
                                   img.height, ref.width, ref.height);
            exit_code = worst_exit(exit_code, kExitRendererFailed);
            rep.results.push_back(r);
            continue;
        }
        RgbImage shown = img;
        zero_nonfinite(shown);  // the gate counts them; metrics and pictures see 0
        std::string picture = compare_into(r, shown, name);
        if (auto e = judge_into(r, scene, ref, img, masks.interior, named); picture.empty())
            picture = e;
        if (r.status == "fail") exit_code = worst_exit(exit_code, kExitComparisonFailed);
        picture_error(r, picture);
        progress(fmt::format("[{}/{}] {} {}: {} ({:.2f} s{}) {}", index, total, scene.name, name,
                             r.status, r.time_s, r.cached ? ", cached" : "", r.reason));
        rep.results.push_back(r);
    }
    return rep;
}

std::vector<fs::path> collect_scenes(const std::vector<std::string>& inputs, std::string& error) {
    std::vector<std::string> roots = inputs;
    if (roots.empty())
        roots.push_back(fs::exists("scenes") ? "scenes" : SHADEVAL_SOURCE_DIR "/scenes");
    return scene_files(roots, error);
}

// The bench's plot and tables (DIR/bench-section.html, DIR/bench.svg) at the end of the
// report page; the SVG is copied beside index.html, which refers to it by name.
std::string embed_bench(const fs::path& dir, const fs::path& out, std::string& html) {
    std::ifstream in(dir / "bench-section.html");
    if (!in) return (dir / "bench-section.html").string() + ": cannot read (run shadeval bench)";
    std::stringstream section;
    section << in.rdbuf();
    std::ifstream svg_in(dir / "bench.svg");
    std::stringstream svg;
    svg << svg_in.rdbuf();
    if (!svg_in) return (dir / "bench.svg").string() + ": cannot read";
    if (auto e = write_text_atomically(out / "bench.svg", svg.str()); !e.empty()) return e;
    const size_t at = html.rfind("</body>");
    html.insert(at == std::string::npos ? html.size() : at, section.str());
    return {};
}

// Two scenes with one `name` would write each other's images and baselines: refuse the run
// before rendering, naming both files. Files that do not parse are reported by their rows.
std::string duplicate_names(const std::vector<fs::path>& files) {
    std::map<std::string, fs::path> seen;
    for (const auto& f : files) {
        std::ifstream in(f);
        const json j = json::parse(in, nullptr, false);
        if (!j.is_object() || !j.contains("name") || !j["name"].is_string()) continue;
        const std::string name = j["name"].get<std::string>();
        auto [it, fresh] = seen.emplace(name, f);
        if (!fresh)
            return fmt::format(
                "{} and {} both have the name '{}' (their images and baselines "
                "would overwrite each other): rename one",
                it->second.string(), f.string(), name);
    }
    return {};
}

// Takes the advisory lock of a report folder for the rest of the process; "" or why not.
std::string lock_report_folder(const fs::path& out) {
    const fs::path path = out / ".shadeval-lock";
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) return fmt::format("cannot open {}: {}", path.string(), std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        char pid[32] = {0};
        const ssize_t n = ::pread(fd, pid, sizeof pid - 1, 0);
        ::close(fd);
        return fmt::format(
            "another validate is writing {} (pid {}); wait for it or choose "
            "another --out",
            out.string(), n > 0 ? std::string(pid, size_t(n)) : "unknown");
    }
    const std::string me = std::to_string(::getpid());
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, me.data(), me.size(), 0) < 0) {
        // The lock holds without the pid; only the message of a second run loses it.
    }
    return {};  // fd stays open (and locked) until the process ends
}

// The first line of `program --version` that names it, or "unknown (...)". A short limit:
// a renderer that hangs on --version only costs the report its version line.
std::string renderer_version(const std::string& program, const std::string& word) {
    std::string error;
    const fs::path dir = cleanup::make_temp_dir("shadeval-version", error);
    if (dir.empty()) return "unknown (" + error + ")";
    const ProcessResult p = run_process({program, "--version"}, dir, dir / "log", 10.0, 40);
    std::string version = "unknown (" + p.describe(program) + ")";
    if (p.not_found) version = "not found";
    std::istringstream lines(p.log_tail);
    for (std::string line; std::getline(lines, line);)
        if (line.find(word) != std::string::npos) {
            version = line;
            break;
        }
    std::error_code ec;
    fs::remove_all(dir, ec);
    cleanup::remove_temp(dir);
    return version;
}

// What produced the report: enough to reproduce it or to tell two reports apart.
json provenance(const ValidateArgs& args, const std::vector<std::string>& renderers) {
    json p;
    p["shadeval"] = SHADEVAL_VERSION;
    p["commit"] = SHADEVAL_GIT_COMMIT;
    {
        std::ifstream in("/proc/self/cmdline", std::ios::binary);
        std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        std::string cmd;
        for (char c : all) cmd += c == '\0' ? ' ' : c;
        while (!cmd.empty() && cmd.back() == ' ') cmd.pop_back();
        p["command"] = cmd;
    }
    const std::time_t now = std::time(nullptr);
    char date[64];
    std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    p["date"] = date;
    p["generation"] = fmt::format("{}-{}", now, ::getpid());
    auto uses = [&](const std::string& r) {
        return std::find(renderers.begin(), renderers.end(), r) != renderers.end();
    };
    if (uses("povray")) p["povray"] = renderer_version(args.povray, "POV-Ray");
    if (uses("blender") || uses("blender-physical"))
        p["blender"] = renderer_version(args.blender, "Blender");
    p["gates"] = {
        {"povray", describe(default_gate("povray"))},
        {"blender", describe(default_gate("blender"))},
        {"blender-physical", describe(default_gate("blender-physical"))},
        {"scoping",
         "pixels over the gate pass only inside a named difference's region, by at "
         "most its predicted size (unbounded: any amount)"},
        {"baseline", fmt::format("max |delta| <= {:.3g} on every pixel", args.baseline_tolerance)},
        {"overrides", "a scene's validation object, per scene"}};
    return p;
}

int run_validate(const ValidateArgs& args) {
    if (args.update_baseline && args.baseline.empty()) {
        std::fprintf(stderr,
                     "shadeval validate: --update-baseline needs --baseline DIR (the folder "
                     "of the baselines to write)\n");
        return kExitUsageOrInput;
    }
    if (!std::isfinite(args.baseline_tolerance) || args.baseline_tolerance < 0.0) {
        std::fprintf(stderr,
                     "shadeval validate: --baseline-tolerance must be a finite number >= 0, "
                     "got %g\n",
                     args.baseline_tolerance);
        return kExitUsageOrInput;
    }
    if (!args.bench.empty())
        for (const char* f : {"bench-section.html", "bench.svg"})
            if (std::ifstream probe(fs::path(args.bench) / f); !probe) {
                std::fprintf(stderr,
                             "shadeval validate: --bench %s: cannot read %s (run shadeval "
                             "bench --out %s first)\n",
                             args.bench.c_str(), (fs::path(args.bench) / f).c_str(),
                             args.bench.c_str());
                return kExitUsageOrInput;
            }
    std::vector<std::string> renderers;
    {
        std::stringstream ss(args.renderers);
        std::string r;
        const std::set<std::string> known = {"reference", "povray", "blender", "blender-physical"};
        while (std::getline(ss, r, ','))
            if (!r.empty()) {
                if (!known.count(r)) {
                    std::fprintf(stderr,
                                 "shadeval validate: unknown renderer '%s' (expected "
                                 "reference, povray, blender, blender-physical)\n",
                                 r.c_str());
                    return kExitUsageOrInput;
                }
                renderers.push_back(r);
            }
    }
    std::string error;
    const std::vector<fs::path> files = collect_scenes(args.inputs, error);
    if (!error.empty()) {
        std::fprintf(stderr, "shadeval validate: %s\n", error.c_str());
        return kExitUsageOrInput;
    }
    if (auto e = duplicate_names(files); !e.empty()) {
        std::fprintf(stderr, "shadeval validate: %s\n", e.c_str());
        return kExitUsageOrInput;
    }
    if (std::error_code ec; fs::create_directories(args.out, ec), ec) {
        std::fprintf(stderr, "shadeval validate: --out %s: cannot create the folder: %s\n",
                     args.out.c_str(), ec.message().c_str());
        return kExitUsageOrInput;
    }
    // One writer per report folder: a second run into it would mix its verdicts with this
    // run's images. The lock (flock) goes with the process, however it ends.
    if (auto e = lock_report_folder(args.out); !e.empty()) {
        std::fprintf(stderr, "shadeval validate: %s\n", e.c_str());
        return kExitUsageOrInput;
    }
    const json prov = provenance(args, renderers);

    Validator v(args, renderers);
    std::vector<SceneReport> reports(files.size());
    std::vector<int> codes(files.size(), kExitOk);
    tbb::task_arena arena(std::max(1, args.jobs));
    arena.execute([&] {
        tbb::parallel_for(size_t(0), files.size(), [&](size_t i) {
            // Isolated: a worker waiting inside the renderer's own parallel loops must not
            // start another scene meanwhile, or more than --jobs scenes (and their images)
            // would be in memory at once.
            tbb::this_task_arena::isolate(
                [&] { reports[i] = v.run(files[i], int(i) + 1, int(files.size()), codes[i]); });
        });
    });
    int exit_code = kExitOk;
    for (int c : codes) exit_code = worst_exit(exit_code, c);

    const json report = report_json(reports, prov);
    const fs::path out(args.out);
    std::string html = report_html(reports, report["summary"], prov);
    if (!args.bench.empty()) {
        if (auto e = embed_bench(args.bench, out, html); !e.empty()) {
            std::fprintf(stderr, "shadeval validate: --bench: %s\n", e.c_str());
            return kExitUsageOrInput;
        }
    }
    // The pair is committed together, report.json moved last; both carry the run's
    // generation (provenance.generation, and a meta tag in the page), so a reader can tell
    // a page and a JSON of different runs apart.
    if (auto e = write_texts_atomically(
            {{out / "report.json", report.dump(2) + "\n"}, {out / "index.html", html}});
        !e.empty()) {
        std::fprintf(stderr, "shadeval validate: %s\n", e.c_str());
        return kExitUsageOrInput;
    }
    std::printf("report: %s (%s)\n", (out / "index.html").string().c_str(),
                report["summary"]["by_status"].dump().c_str());
    return exit_code;
}

}  // namespace

Command add_validate_command(CLI::App& app) {
    auto args = std::make_shared<ValidateArgs>();
    CLI::App* cmd =
        app.add_subcommand("validate",
                           "Render scenes with every renderer, compare against the reference on "
                           "interior pixels, write DIR/report.json and DIR/index.html");
    cmd->add_option("scenes", args->inputs, "Scene files or folders (default: the scenes/ suite)");
    cmd->add_option("--out", args->out, "Report folder")->required();
    cmd->add_option("--renderers", args->renderers, "Comma-separated renderers")
        ->capture_default_str();
    cmd->add_option("--jobs", args->jobs, "Scenes validated at once (>= 1)")->capture_default_str();
    cmd->add_option("--baseline", args->baseline,
                    "Also compare the reference renders with DIR/<scene>.exr (regression gate)");
    cmd->add_flag("--update-baseline", args->update_baseline, "Write the baselines instead");
    cmd->add_option("--baseline-tolerance", args->baseline_tolerance,
                    "Max abs difference allowed against a baseline, on every pixel")
        ->capture_default_str();
    add_external_renderer_options(cmd, args->povray, args->blender, args->timeout, true);
    cmd->add_option("--bench", args->bench,
                    "Embed the plot and tables of a `shadeval bench --out DIR` in index.html");
    return [args, cmd]() -> int {
        std::string bad = args->jobs >= 1 ? check_timeout(args->timeout)
                                          : fmt::format("--jobs must be >= 1, got {}", args->jobs);
        const std::string& r = args->renderers;
        const bool pov = r.find("povray") != std::string::npos;
        const bool blender = r.find("blender") != std::string::npos;
        if (bad.empty() && given(cmd, "--povray") && !pov)
            bad = "--povray applies only when --renderers includes povray";
        if (bad.empty() && given(cmd, "--blender") && !blender)
            bad = "--blender applies only when --renderers includes blender or blender-physical";
        if (bad.empty() && given(cmd, "--timeout") && !pov && !blender)
            bad = "--timeout applies only to the external renderers (povray, blender)";
        if (!bad.empty()) {
            std::fprintf(stderr, "shadeval validate: %s\n", bad.c_str());
            return kExitUsageOrInput;
        }
        return run_validate(*args);
    };
}

}  // namespace shadeval
