// `shadeval validate [SCENE|DIR...] --out DIR`: render each scene with each renderer (reusing
// unchanged renders), compare against the reference on the spec's interior pixels, and
// write DIR/report.json and DIR/index.html.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <sys/stat.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "compare/flip.h"
#include "compare/masks.h"
#include "compare/metrics.h"
#include "compare/report.h"
#include "exporters/external.h"
#include "exporters/process.h"
#include "reference/cli.h"
#include "reference/exit_codes.h"
#include "reference/image_io.h"
#include "reference/loader.h"
#include "reference/render.h"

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

// --- gates -------------------------------------------------------------------------------

struct Gate {
    double tolerance;     // per-value bound on interior pixels
    bool relative;        // relative to max(1, |ref|) (POV-Ray) or absolute (Blender)
    double fail_percent;  // share of interior pixels allowed over it
};

// Defaults from the issue; a scene's "validation" may override: {"tolerance": t} for every
// renderer, or {"povray": {"tolerance": t, "fail_percent": p}} for one.
Gate gate_for(const Scene& scene, const std::string& renderer) {
    Gate g = renderer == "povray" ? Gate{1e-4, true, 0.0} : Gate{1e-4, false, 0.1};
    const json& v = scene.validation;
    if (v.is_object()) {
        if (v.contains("tolerance") && v["tolerance"].is_number()) g.tolerance = v["tolerance"];
        if (v.contains(renderer) && v[renderer].is_object()) {
            const json& r = v[renderer];
            if (r.contains("tolerance") && r["tolerance"].is_number()) g.tolerance = r["tolerance"];
            if (r.contains("fail_percent") && r["fail_percent"].is_number())
                g.fail_percent = r["fail_percent"];
        }
    }
    return g;
}

MetricSet measure(const RgbImage& ref, const RgbImage& img, const Mask* mask, double threshold,
                  const FlipResult& flip) {
    MetricSet m;
    m.pointwise = pointwise(ref, img, mask, threshold);
    m.ssim = ssim(ref, img, mask);
    m.flip = masked_mean(flip.error_map, mask);
    return m;
}

// Relative gate: count interior values over tolerance * max(1, |ref|).
double relative_fail_fraction(const RgbImage& ref, const RgbImage& img, const Mask& mask,
                              double tol) {
    size_t over = 0, n = 0;
    for (size_t p = 0; p < mask.size(); ++p) {
        if (!mask[p]) continue;
        ++n;
        bool fail = false;
        for (size_t c = 0; c < 3; ++c) {
            const double a = ref.rgb[p * 3 + c], b = img.rgb[p * 3 + c];
            fail = fail || std::abs(a - b) > tol * std::max(1.0, std::abs(a));
        }
        over += fail;
    }
    return n ? double(over) / double(n) : 0.0;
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
};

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
    LoadResult loaded = load_scene_file(file);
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
    const std::string key = scene_hash(file);
    const fs::path img_dir = out_ / "img";
    fs::create_directories(img_dir);

    // The reference: image + aux, cached by scene and executable.
    Hash rk;
    rk.add(key);
    rk.add(self_hash());
    rk.add("reference/double");
    const fs::path ref_dir = cache_dir("reference", rk.hex());
    const auto t0 = std::chrono::steady_clock::now();
    RendererResult ref_result =
        make_result("reference", "pass", "the accuracy reference (double precision)");
    ref_result.cached = cache_valid(ref_dir);
    if (!ref_result.cached) {
        fs::create_directories(ref_dir);
        const RenderResult img = render(scene);
        if (auto err = write_render(img, {ref_dir / "image.exr", true, {}}); !err.empty()) {
            ref_result.status = "error";
            ref_result.reason = err;
            rep.results.push_back(ref_result);
            exit_code = worst_exit(exit_code, kExitUsageOrInput);
            return rep;
        }
        if (auto err =
                write_cache_meta(ref_dir, {"image.exr", "image.aux.exr"}, {{"scene", rep.file}});
            !err.empty())
            progress(fmt::format("[{}/{}] {}: not cached: {}", index, total, scene.name, err));
    }
    ref_result.time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    RgbImage ref;
    EdgeMasks masks;
    read_rgb(ref_dir / "image.exr", ref);
    read_edge_masks(ref_dir / "image.aux.exr", masks);
    rep.reference_image = fmt::format("img/{}-reference.png", scene.name);
    write_png_preview(out_ / rep.reference_image, ref);
    ref_result.image = rep.reference_image;
    ref_result.exr = fs::relative(ref_dir / "image.exr", out_).string();
    rep.results.push_back(ref_result);
    progress(fmt::format("[{}/{}] {} reference: {:.2f} s{}", index, total, scene.name,
                         ref_result.time_s, ref_result.cached ? " (cached)" : ""));

    auto compare_into = [&](RendererResult& r, const RgbImage& img, const std::string& name) {
        const FlipResult flip = flip_hdr(ref, img);
        RegionMetrics m;
        m.interior = measure(ref, img, &masks.interior, 1e-4, flip);
        m.edge = measure(ref, img, &masks.edge, 1e-4, flip);
        m.all = measure(ref, img, nullptr, 1e-4, flip);
        r.metrics = m;
        r.image = fmt::format("img/{}-{}.png", scene.name, name);
        r.heatmap = fmt::format("img/{}-{}-diff.png", scene.name, name);
        write_png_preview(out_ / r.image, img);
        write_heatmap(out_ / r.heatmap, ref, img);
        if (name == "blender-physical") {
            r.profile = fmt::format("img/{}-{}-profile.svg", scene.name, name);
            write_profile_svg(out_ / r.profile, ref, img, masks.interior, name);
        }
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
        } else if (auto err = read_rgb(base, b); !err.empty()) {
            r.status = "error";
            r.reason = "no baseline: " + err + " (run with --update-baseline)";
            exit_code = worst_exit(exit_code, kExitUsageOrInput);
        } else if (b.width != ref.width || b.height != ref.height) {
            r.status = "fail";
            r.reason = fmt::format("baseline is {}x{}, the render {}x{}", b.width, b.height,
                                   ref.width, ref.height);
            exit_code = worst_exit(exit_code, kExitComparisonFailed);
        } else {
            compare_into(r, b, "baseline");
            const auto& all = r.metrics->all.pointwise;
            // Baselines gate every pixel: the same renderer must reproduce its own image.
            const bool ok = all.max_abs <= args_.baseline_tolerance;
            r.status = ok ? "pass" : "fail";
            r.reason = fmt::format(
                "max abs {:.3g} over all pixels at ({}, {}) vs baseline "
                "tolerance {:.3g}; mean abs {:.3g}",
                all.max_abs, all.max_at[0], all.max_at[1], args_.baseline_tolerance, all.mean_abs);
            if (!ok) exit_code = worst_exit(exit_code, kExitComparisonFailed);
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
        const auto start = std::chrono::steady_clock::now();
        if (cache_valid(dir)) {
            r.cached = true;
            read_rgb(dir / "image.exr", img);
            std::ifstream in(dir / "meta.json");
            const json meta = json::parse(in, nullptr, false);
            if (meta.is_object() && meta.contains("differences"))
                for (const auto& d : meta["differences"])
                    r.differences.push_back({d.value("id", ""), d.value("detail", "")});
        } else {
            const ExternalRender er = name == "povray"
                                          ? render_povray(scene, opt)
                                          : render_blender(scene, opt, name == "blender-physical");
            for (const auto& d : er.differences) r.differences.push_back({d.id, d.detail});
            if (er.exit_code != kExitOk) {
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
            std::error_code ec;
            fs::create_directories(dir, ec);
            json diffs = json::array();
            for (const auto& d : er.differences)
                diffs.push_back({{"id", d.id}, {"detail", d.detail}});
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
        compare_into(r, img, name);
        const Gate g = gate_for(scene, name);
        const double over =
            g.relative
                ? relative_fail_fraction(ref, img, masks.interior, g.tolerance)
                : measure(ref, img, &masks.interior, g.tolerance, {}).pointwise.fail_fraction;
        const bool ok = over * 100.0 <= g.fail_percent;
        const auto& in = r.metrics->interior.pointwise;
        r.reason = fmt::format(
            "{:.4g} % of interior pixels over {:.3g}{} (allowed {:.3g} %); max "
            "abs {:.3g} at ({}, {})",
            over * 100.0, g.tolerance, g.relative ? " x max(1, |ref|)" : "", g.fail_percent,
            in.max_abs, in.max_at[0], in.max_at[1]);
        if (ok) {
            r.status = "pass";
        } else if (!r.differences.empty()) {
            r.status = "difference";
            r.reason += "; explained by the named model differences";
        } else {
            r.status = "fail";
            exit_code = worst_exit(exit_code, kExitComparisonFailed);
        }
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

int run_validate(const ValidateArgs& args) {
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
    fs::create_directories(args.out);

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

    const json report = report_json(reports);
    const fs::path out(args.out);
    if (auto e = write_text_atomically(out / "report.json", report.dump(2) + "\n"); !e.empty()) {
        std::fprintf(stderr, "shadeval validate: %s\n", e.c_str());
        return kExitUsageOrInput;
    }
    std::string html = report_html(reports, report["summary"]);
    if (!args.bench.empty()) {
        if (auto e = embed_bench(args.bench, out, html); !e.empty()) {
            std::fprintf(stderr, "shadeval validate: --bench: %s\n", e.c_str());
            return kExitUsageOrInput;
        }
    }
    if (auto e = write_text_atomically(out / "index.html", html); !e.empty()) {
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
    cmd->add_option("--jobs", args->jobs, "Scenes validated at once")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    cmd->add_option("--baseline", args->baseline,
                    "Also compare the reference renders with DIR/<scene>.exr (regression gate)");
    cmd->add_flag("--update-baseline", args->update_baseline, "Write the baselines instead");
    cmd->add_option("--baseline-tolerance", args->baseline_tolerance,
                    "Max abs difference allowed against a baseline, on every pixel")
        ->capture_default_str();
    add_external_renderer_options(cmd, args->povray, args->blender, args->timeout);
    cmd->add_option("--bench", args->bench,
                    "Embed the plot and tables of a `shadeval bench --out DIR` in index.html");
    return [args] { return run_validate(*args); };
}

}  // namespace shadeval
