#include "validate/run.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>

#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <sys/file.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include "compare/flip.h"
#include "compare/masks.h"
#include "compare/metrics.h"
#include "core/cleanup.h"
#include "core/hash.h"
#include "core/image_io.h"
#include "core/input_file.h"
#include "core/process.h"
#include "exporters/blender/blender_server.h"
#include "exporters/common/external.h"
#include "reference/render.h"
#include "scene/discovery.h"
#include "scene/loader.h"
#include "validate/baseline.h"
#include "validate/cache.h"
#include "validate/cache_store.h"
#include "validate/comparison_cache.h"
#include "validate/differences.h"
#include "validate/gate.h"
#include "validate/out_lock.h"
#include "validate/renderers.h"
#include "validate/report_data.h"
#include "validate/shard.h"
#include "validate/translation.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// --bench and --stress files embedded in the report (docs/limits.md).
constexpr int64_t kMaxEmbeddedFileBytes = int64_t(64) << 20;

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

RendererResult make_result(std::string renderer, std::string status, std::string reason) {
    RendererResult r;
    r.renderer = std::move(renderer);
    r.status = std::move(status);
    r.reason = std::move(reason);
    return r;
}

const std::string kReference(renderer_name(RendererId::Reference));

fs::path cache_root(const ValidateOptions& o) {
    return o.cache.empty() ? fs::path(o.out) / "cache" : fs::path(o.cache);
}

// --- one scene ---------------------------------------------------------------------------

class Validator {
  public:
    Validator(const ValidateOptions& options, const ProgressFn& progress, std::string generation)
        : options_(options),
          out_(options.out),
          cache_(cache_root(options)),
          progress_fn_(progress),
          generation_(std::move(generation)) {}

    // `only`: the rows this run owns (a shard); null: all of them.
    SceneReport run(const fs::path& file, int index, int total, int& exit_code,
                    const std::vector<std::string>* only = nullptr);

  private:
    const ValidateOptions& options_;
    fs::path out_;
    fs::path cache_;  // the cache folder (OUT/cache or --cache)
    const ProgressFn& progress_fn_;
    const std::string generation_;  // the run's, written into the viewer's data
    std::mutex log_mutex_;
    // One Blender process for every Blender render of the run (blender_server.h): started
    // with the first, ended with the run.
    std::unique_ptr<BlenderServer> blender_ = std::make_unique<BlenderServer>();

  public:
    void stop_blender() { blender_.reset(); }

  private:
    void progress(const std::string& line) {
        if (!progress_fn_) return;
        std::lock_guard<std::mutex> lock(log_mutex_);
        progress_fn_(line);
    }
    const std::string& program_of(RendererId id) const {
        return runs_blender(id) ? options_.blender : options_.povray;
    }
    // An image for the viewer's data, with its render cache entry (none: the baseline).
    struct ViewerFloats {
        std::string name;
        RgbImage image;  // empty: not decoded (read from `exr` if the viewer cache misses)
        fs::path cache;
        std::string key;  // the EXR's recorded content hash
        fs::path exr;
    };
    void write_viewer_data(SceneReport& rep, const Scene& scene, const EdgeMasks& masks,
                           const fs::path& ref_dir, const std::vector<ViewerFloats>& images,
                           int& exit_code);
    std::string judge_into(RendererResult& r, RendererId id, const Scene& scene,
                           const RgbImage& ref, const RgbImage& img, const Mask& interior,
                           const std::vector<ModelDifference>& named);
};

// Scopes the named differences (their regions and sizes), judges the render by the gate and
// records, per difference, what it covered and explained; draws the regions over the heat map.
// Returns the error of writing the regions' picture ("" when none).
std::string Validator::judge_into(RendererResult& r, RendererId id, const Scene& scene,
                                  const RgbImage& ref, const RgbImage& img, const Mask& interior,
                                  const std::vector<ModelDifference>& named) {
    ScopeInputs in;
    in.scene = &scene;
    in.renderer = id;
    in.reference = &ref;
    std::vector<ScopedDifference> scoped = scope_differences(in, named);
    const Gate g = gate_for(scene, id);
    const Verdict v = judge(ref, img, interior, g, scoped);
    const auto& m = r.metrics->interior.pointwise;
    r.status = v.status;
    r.reason =
        v.reason + fmt::format("; max abs {:.3g} at ({}, {})", m.max_abs, m.max_at[0], m.max_at[1]);
    r.gate = {{"tolerance", g.tolerance},
              {"relative", g.relative},
              {"fail_percent", g.fail_percent},
              {"description", describe(g)}};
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

SceneReport Validator::run(const fs::path& file, int index, int total, int& exit_code,
                           const std::vector<std::string>* only) {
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
    if (loaded)
        if (auto e = validation_settings_error(*loaded.scene); !e.empty())
            loaded = {std::nullopt, e};
    if (!loaded) {
        RendererResult r = make_result(kReference, "error", loaded.error);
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
        RendererResult r = make_result(kReference, "error", std::move(reason));
        progress(fmt::format("[{}/{}] {}: error: {}", index, total, rep.name, r.reason));
        rep.results.push_back(r);
        exit_code = worst_exit(exit_code, kExitUsageOrInput);
        return rep;
    };
    std::error_code ec;
    fs::create_directories(img_dir, ec);
    if (ec) return row_error(fmt::format("cannot create {}: {}", img_dir.string(), ec.message()));

    // The reference: image + aux, cached by scene and executable.
    const fs::path ref_dir = cache_dir(cache_, RendererId::Reference, reference_cache_key(key));
    const auto t0 = std::chrono::steady_clock::now();
    RendererResult ref_result =
        make_result(kReference, "pass", "the accuracy reference (double precision)");
    RgbImage ref;
    EdgeMasks masks;
    auto read_reference = [&]() -> std::string {
        if (auto e = read_rgb(ref_dir / "image.exr", ref); !e.empty()) return e;
        return read_edge_masks(ref_dir / "image.aux.exr", masks);
    };
    // Whether an entry was there before it is verified: one that another process publishes
    // in between is then simply found, not reported as failing verification.
    const bool ref_listed = fs::exists(ref_dir / "meta.json", ec);
    ref_result.cached = cache_valid(ref_dir);
    // A verified reference whose preview an earlier run encoded (only ever after the NaN check
    // below) is decoded only when a comparison needs its pixels (ensure_reference).
    std::optional<std::string> known_preview;
    if (ref_result.cached && options_.baseline.empty())
        known_preview = cached_preview(cache_, recorded_file_hash(ref_dir, "image.exr"));
    bool ref_pending = known_preview.has_value();
    if (ref_result.cached && !ref_pending) {
        if (auto e = read_reference(); !e.empty()) {
            ref_result.cached = false;
            progress(
                fmt::format("[{}/{}] {}: the cached reference does not read back ({}); "
                            "rendering it again",
                            index, total, scene.name, e));
        }
    } else if (!ref_result.cached && ref_listed) {
        progress(
            fmt::format("[{}/{}] {}: the cached reference {} failed verification; "
                        "rendering it again",
                        index, total, scene.name, ref_dir.string()));
    }
    if (!ref_result.cached) {
        // Staged and moved into place whole (cache_store.h): another process may be writing
        // the same entry; whichever lands first stands, and it is the one read back.
        std::string err;
        const fs::path stage = begin_entry(ref_dir, err);
        if (stage.empty()) return row_error(err);
        const RenderResult img = render(scene);
        err = write_render(img, img.aux, {stage / "image.exr", true, {}});
        if (!err.empty()) {
            abandon_entry(stage);
            return row_error(err);
        }
        // As an external render's (docs/validation.md, "The caches"): without its record the
        // entry is put in place all the same (the rows read it), and does not verify later.
        if (auto e = write_cache_meta(stage, {"image.exr", "image.aux.exr"}, {{"scene", rep.file}});
            !e.empty())
            progress(fmt::format("[{}/{}] {}: not cached: {}", index, total, scene.name, e));
        if (auto e = publish_entry(stage, ref_dir); !e.empty())
            return row_error("cannot store the reference render: " + e);
        if (auto e = read_reference(); !e.empty())
            return row_error("cannot read the reference render back: " + e);
    }
    ref_result.time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (const size_t bad = ref_pending ? 0 : zero_nonfinite(ref); bad > 0) {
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
    if (auto err = known_preview
                       ? write_text_atomically(out_ / rep.reference_image, *known_preview)
                       : write_preview_cached(cache_, recorded_file_hash(ref_dir, "image.exr"),
                                              out_ / rep.reference_image, ref);
        !err.empty())
        return row_error("cannot write the report's image: " + err);
    ref_result.image = rep.reference_image;
    // The reference is the scene's size (also when it is not decoded: a warm run).
    rep.width = scene.image.width;
    rep.height = scene.image.height;
    // The viewer's float data: the images as read (NaN and Inf kept), written with the
    // scene's other pictures before the report's pair is committed.
    std::vector<ViewerFloats> viewer_images;
    viewer_images.push_back({kReference, ref, ref_dir, recorded_file_hash(ref_dir, "image.exr"),
                             ref_dir / "image.exr"});
    ref_result.exr = fs::relative(ref_dir / "image.exr", out_).string();
    rep.results.push_back(ref_result);
    progress(fmt::format("[{}/{}] {} reference: {:.2f} s{}", index, total, scene.name,
                         ref_result.time_s, ref_result.cached ? " (cached)" : ""));

    // The pending reference's pixels, for a comparison that is not cached: "" or why not.
    auto ensure_reference = [&]() -> std::string {
        if (!ref_pending) return {};
        ref_pending = false;
        if (auto e = read_reference(); !e.empty())
            return "the cached reference does not read back: " + e;
        zero_nonfinite(ref);  // none: its preview was made after the check above
        return {};
    };

    // Metrics and the report's pictures (named `name`; physical mode adds its highlight
    // profile); returns the first write error ("" when none).
    auto compare_into = [&](RendererResult& r, const RgbImage& img, const std::string& name,
                            bool profile) -> std::string {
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
        if (err.empty() && profile) {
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

    if (!options_.baseline.empty()) {
        BaselineCheck c = check_baseline(
            {options_.baseline, options_.update_baseline, options_.baseline_tolerance}, scene.name,
            rep.file, ref, [&](RendererResult& r, const RgbImage& b) {
                viewer_images.push_back({"baseline", b, {}, {}, {}});
                return compare_into(r, b, "baseline", false);
            });
        RendererResult& r = c.result;
        exit_code = worst_exit(exit_code, c.exit_code);
        picture_error(r, c.picture_error);
        progress(fmt::format("[{}/{}] {} baseline: {} {}", index, total, scene.name, r.status,
                             r.reason));
        rep.results.push_back(r);
    }

    for (const RendererId id : options_.renderers) {
        if (!is_external(id)) continue;
        const std::string name(renderer_name(id));
        if (only && std::find(only->begin(), only->end(), name) == only->end()) continue;
        RendererResult r = make_result(name, "pass", "");
        r.translation = translation_record(id, scene);
        ExternalOptions opt;
        opt.povray = options_.povray;
        opt.blender = options_.blender;
        opt.timeout_seconds = options_.timeout;
        opt.blender_server = blender_.get();
        const fs::path dir = cache_dir(cache_, id, external_cache_key(key, id, program_of(id)));
        RgbImage img;
        std::vector<ModelDifference> named;  // as the exporter named them
        const auto start = std::chrono::steady_clock::now();
        // A cached render is reused only when it verifies and reads back; anything else is
        // said and rendered again, never blamed on the renderer.
        // The comparison (verdict, metrics, pictures) is cached by the hashes of what it reads;
        // a cached render whose comparison is cached too is never decoded.
        ComparisonLookup look;
        std::string cmp_key;
        fs::path cmp_dir;
        auto find_comparison = [&] {
            cmp_key = comparison_cache_key({key, name, recorded_file_hash(ref_dir, "image.exr"),
                                            recorded_file_hash(ref_dir, "image.aux.exr"),
                                            recorded_file_hash(dir, "image.exr"),
                                            gate_for(scene, id), named});
            cmp_dir = comparison_cache_dir(cache_, cmp_key);
            look = cmp_key.empty() ? ComparisonLookup{} : load_comparison(cmp_dir, out_, r);
            if (!look.warning.empty())
                progress(fmt::format("[{}/{}] {} {}: {}; comparing again", index, total, scene.name,
                                     name, look.warning));
        };
        const bool listed = fs::exists(dir / "meta.json", ec);
        bool reuse = cache_valid(dir);
        if (reuse) {
            std::ifstream in(dir / "meta.json");
            const json meta = json::parse(in, nullptr, false);
            if (meta.is_object() && meta.contains("differences"))
                for (const auto& d : meta["differences"]) {
                    ModelDifference md{d.value("id", ""), d.value("detail", ""), std::nullopt};
                    if (d.contains("global_bound") && d["global_bound"].is_number())
                        md.global_bound = d["global_bound"].get<double>();
                    named.push_back(md);
                }
            find_comparison();
            if (auto e = look.hit ? std::string() : read_rgb(dir / "image.exr", img); !e.empty()) {
                reuse = false;
                named.clear();
                progress(
                    fmt::format("[{}/{}] {} {}: the cached render does not read back ({}); "
                                "rendering it again",
                                index, total, scene.name, name, e));
            }
        } else if (listed) {
            progress(
                fmt::format("[{}/{}] {} {}: the cached render {} failed verification; "
                            "rendering it again",
                            index, total, scene.name, name, dir.string()));
        }
        if (reuse) {
            r.cached = true;
        } else {
            const ExternalRender er = render_external(id, scene, opt);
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
            json diffs = json::array();
            for (const auto& d : er.differences) {
                json jd = {{"id", d.id}, {"detail", d.detail}};
                if (d.global_bound) jd["global_bound"] = *d.global_bound;
                diffs.push_back(jd);
            }
            // Staged and published whole; when another process's entry landed first, its
            // image is the one compared (the same inputs, so the same render), so that the
            // row and the cache agree. As the reference's (docs/validation.md, "The cache"):
            // the image is the file the report links and the viewer reads, so a failure to
            // write or publish it is the row's error; only its record (meta.json) failing is
            // a warning, and the entry is then not reused (it does not verify).
            std::string err;
            const fs::path stage = begin_entry(dir, err);
            if (err.empty()) err = write_rgb_exr(stage / "image.exr", img);
            std::string meta_err;
            if (err.empty())
                meta_err = write_cache_meta(stage, {"image.exr"},
                                            {{"scene", rep.file}, {"differences", diffs}});
            bool won = false;
            if (err.empty()) {
                err = publish_entry(stage, dir, &won);
            } else if (!stage.empty()) {
                abandon_entry(stage);
            }
            if (!err.empty()) {
                r.status = "error";
                r.reason = "cannot write the render: " + err;
                exit_code = worst_exit(exit_code, kExitUsageOrInput);
                progress(fmt::format("[{}/{}] {} {}: error: {}", index, total, scene.name, name,
                                     r.reason));
                rep.results.push_back(r);
                continue;
            }
            if (!won) {
                RgbImage theirs;
                if (read_rgb(dir / "image.exr", theirs).empty()) img = std::move(theirs);
            }
            err = won ? meta_err : "";
            if (!err.empty())
                progress(fmt::format("[{}/{}] {} {}: not cached: {}", index, total, scene.name,
                                     name, err));
        }
        r.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        r.exr = fs::relative(dir / "image.exr", out_).string();
        if (!reuse) find_comparison();  // a new render may still equal a compared one
        if (!look.hit) {
            if (auto e = ensure_reference(); !e.empty()) {
                r.status = "error";
                r.reason = e;
                exit_code = worst_exit(exit_code, kExitUsageOrInput);
                rep.results.push_back(r);
                continue;
            }
        }
        if (!look.hit && (img.width != ref.width || img.height != ref.height)) {
            r.status = "error";
            r.reason = fmt::format("{} returned a {}x{} image; expected {}x{}", name, img.width,
                                   img.height, ref.width, ref.height);
            exit_code = worst_exit(exit_code, kExitRendererFailed);
            rep.results.push_back(r);
            continue;
        }
        std::string picture;
        if (!look.hit) {
            RgbImage shown = img;
            zero_nonfinite(shown);  // the gate counts them; metrics and pictures see 0
            picture = compare_into(r, shown, name, id == RendererId::BlenderPhysical);
            if (auto e = judge_into(r, id, scene, ref, img, masks.interior, named); picture.empty())
                picture = e;
            if (picture.empty() && !cmp_key.empty())
                if (auto e = store_comparison(cmp_dir, out_, r); !e.empty())
                    progress(fmt::format("[{}/{}] {} {}: comparison not cached: {}", index, total,
                                         scene.name, name, e));
        }
        // The viewer's copy: the decoded pixels, or (comparison cached) the file by its hash.
        viewer_images.push_back({name, look.hit ? RgbImage{} : std::move(img), dir,
                                 recorded_file_hash(dir, "image.exr"), dir / "image.exr"});
        if (r.status == "fail") exit_code = worst_exit(exit_code, kExitComparisonFailed);
        picture_error(r, picture);
        progress(fmt::format("[{}/{}] {} {}: {} ({:.2f} s{}{}) {}", index, total, scene.name, name,
                             r.status, r.time_s, r.cached ? ", cached" : "",
                             look.hit ? ", comparison cached" : "", r.reason));
        rep.results.push_back(r);
    }
    write_viewer_data(rep, scene, masks, ref_dir, viewer_images, exit_code);
    return rep;
}

// img/SCENE-data.js (validate/report_data.h). A scene whose data cannot be written is an
// error of its reference row: the page's viewer would show another run's values.
void Validator::write_viewer_data(SceneReport& rep, const Scene& scene, const EdgeMasks& masks,
                                  const fs::path& ref_dir, const std::vector<ViewerFloats>& images,
                                  int& exit_code) {
    std::vector<ViewerImage> list;
    for (const auto& im : images)
        list.push_back(
            {im.name, im.image.width > 0 ? &im.image : nullptr, im.cache, im.key, im.exr});
    const ViewerMask mask{masks.width > 0 ? &masks : nullptr, ref_dir,
                          recorded_file_hash(ref_dir, "image.aux.exr"), ref_dir / "image.aux.exr"};
    const std::string path = fmt::format("img/{}-data.js", rep.name);
    std::string error;
    const std::string script = viewer_data_script(generation_, rep.name, scene.image.width,
                                                  scene.image.height, mask, list, error);
    if (error.empty()) error = write_text_atomically(out_ / path, script);
    if (error.empty()) {
        rep.viewer_data = path;
        return;
    }
    RendererResult& ref = rep.results.front();
    ref.status = "error";
    ref.reason = "cannot write the viewer's data: " + error;
    exit_code = worst_exit(exit_code, kExitUsageOrInput);
}

// --- the run -----------------------------------------------------------------------------

// The bench's plot and tables (DIR/bench-section.html, DIR/bench.svg) at the end of the
// report page; the SVG is copied beside index.html, which refers to it by name.
std::string embed_bench(const fs::path& dir, const fs::path& out, std::string& html) {
    std::string section, svg;
    if (auto e = read_regular_file(dir / "bench-section.html", kMaxEmbeddedFileBytes, section);
        !e.empty())
        return e + " (run shadeval bench)";
    if (auto e = read_regular_file(dir / "bench.svg", kMaxEmbeddedFileBytes, svg); !e.empty())
        return e;
    if (auto e = write_text_atomically(out / "bench.svg", svg); !e.empty()) return e;
    const size_t at = html.rfind("</body>");
    html.insert(at == std::string::npos ? html.size() : at, section);
    return {};
}

// The stress summary (DIR/stress.json) at the end of the report page, and DIR/index.html
// copied beside it as stress.html, which the summary links.
std::string embed_stress(const fs::path& dir, const fs::path& out, std::string& html) {
    std::string text, page;
    if (auto e = read_regular_file(dir / "stress.json", kMaxEmbeddedFileBytes, text); !e.empty())
        return e + " (run shadeval stress)";
    const json stress = json::parse(text, nullptr, false);
    if (!stress.is_object())
        return (dir / "stress.json").string() + ": cannot read it as JSON (run shadeval stress)";
    if (auto e = read_regular_file(dir / "index.html", kMaxEmbeddedFileBytes, page); !e.empty())
        return e;
    if (auto e = write_text_atomically(out / "stress.html", page); !e.empty()) return e;
    const size_t at = html.rfind("</body>");
    html.insert(at == std::string::npos ? html.size() : at,
                stress_section_html(stress, "stress.html"));
    return {};
}

// The first line of `program --version` that names it, or "unknown (...)". The limit is
// --timeout, at most kVersionProbeMaxSeconds: a renderer that hangs on --version only costs
// the report its version line, and a slow one started under a long --timeout still gets one.
constexpr double kVersionProbeMaxSeconds = 60.0;
std::string renderer_version(const std::string& program, const std::string& word, double timeout) {
    std::string error;
    const fs::path dir = cleanup::make_temp_dir("shadeval-version", error);
    if (dir.empty()) return "unknown (" + error + ")";
    // TMPDIR inside the probe's folder: what the renderer leaves there goes with it.
    const ProcessResult p =
        run_process({program, "--version"}, dir, dir / "log",
                    std::min(timeout, kVersionProbeMaxSeconds), 40, {"TMPDIR=" + dir.string()});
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
json provenance(const ValidateOptions& o) {
    json p;
    p["shadeval"] = o.version;
    p["commit"] = o.commit;
    p["command"] = o.command;
    const std::time_t now = std::time(nullptr);
    char date[64];
    std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    p["date"] = date;
    p["generation"] = fmt::format("{}-{}", now, ::getpid());
    auto uses = [&](RendererId id) {
        return std::find(o.renderers.begin(), o.renderers.end(), id) != o.renderers.end();
    };
    const auto probe = [&](const std::string& program, const std::string& word) {
        return renderer_version(program, word, o.timeout);
    };
    if (uses(RendererId::Povray))
        p["povray"] = cached_version(cache_root(o), o.povray, "POV-Ray", probe);
    if (uses(RendererId::Blender) || uses(RendererId::BlenderPhysical))
        p["blender"] = cached_version(cache_root(o), o.blender, "Blender", probe);
    json gates;
    for (const RendererId id : kAllRenderers)
        if (is_external(id)) gates[std::string(renderer_name(id))] = describe(default_gate(id));
    gates["scoping"] =
        "pixels over the gate pass only inside a named difference's region, by at "
        "most its predicted size (unbounded: any amount)";
    gates["baseline"] = fmt::format("max |delta| <= {:.3g} on every pixel", o.baseline_tolerance);
    gates["overrides"] = "a scene's validation object, per scene";
    p["gates"] = gates;
    return p;
}

// What `shadeval merge` checks and joins (docs/distributed.md): this part's place in the
// plan, its jobs, and the inputs every part of one run shares.
json shard_record(const ValidateOptions& o, const std::vector<fs::path>& files,
                  const ShardPlan& plan, const json& prov, int exit_code) {
    json inputs;
    json scene_list = json::array();
    Hash scenes;
    scenes.add("shadeval-scene-set/1");
    for (const auto& f : files) {
        scene_list.push_back(f.string());
        scenes.add(f.string());
        scenes.add(scene_hash(f));
    }
    inputs["scenes"] = scene_list;
    inputs["scenes_hash"] = scenes.hex();
    inputs["renderers"] = json::array();
    for (const RendererId id : o.renderers) inputs["renderers"].push_back(renderer_name(id));
    inputs["shadeval"] = o.version;
    inputs["executable"] = self_hash();
    inputs["gates"] = prov.value("gates", json());
    json jobs = json::array();
    for (const ShardJob& j : plan.jobs)
        if (j.shard == o.shard_k)
            jobs.push_back({{"scene", files[j.scene].string()},
                            {"renderer", renderer_name(j.renderer)},
                            {"predicted_s", j.cost}});
    return {{"k", o.shard_k},
            {"n", o.shard_n},
            {"plan", plan.hash},
            {"jobs", jobs},
            {"jobs_total", plan.jobs.size()},
            {"predicted_load_s", plan.load},
            {"inputs", inputs},
            {"exit_code", exit_code}};
}

ValidateResult stopped(std::string error) {
    ValidateResult r;
    r.exit_code = kExitUsageOrInput;
    r.error = std::move(error);
    return r;
}

// "" or why `path` cannot be embedded: not a regular file, over the cap, unreadable.
std::string embedded_file_error(const fs::path& path) {
    if (auto e = regular_file_error(path); !e.empty()) return e;
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec) return fmt::format("{}: cannot read: {}", path.string(), ec.message());
    if (size > uint64_t(kMaxEmbeddedFileBytes))
        return fmt::format("{}: the file is {} bytes, over the limit of {}", path.string(), size,
                           kMaxEmbeddedFileBytes);
    if (::access(path.c_str(), R_OK) != 0)
        return fmt::format("{}: cannot read: {}", path.string(), std::strerror(errno));
    return {};
}

}  // namespace

std::string validate_options_error(const ValidateOptions& o) {
    if (o.update_baseline && o.baseline.empty())
        return "--update-baseline needs --baseline DIR (the folder of the baselines to write)";
    if (!o.baseline.empty()) {
        // A folder of baselines. A missing one is an error unless it is to be written: a
        // mistyped name would make every scene "new" and the regression gate pass unchecked.
        // (A scene missing from an existing folder is "new", with the command that adds it.)
        const std::string kind = file_kind_problem(o.baseline);
        if (kind.rfind("missing: ", 0) == 0 && !o.update_baseline)
            return fmt::format(
                "--baseline {}: no such folder (write the baselines first with "
                "--update-baseline, or check the name)",
                o.baseline);
        if (kind.rfind("missing: ", 0) != 0 && kind != "a folder")
            return fmt::format("--baseline {}: {}; expected a folder of baselines", o.baseline,
                               kind.empty()               ? "is a regular file"
                               : kind.rfind("a ", 0) == 0 ? "is " + kind
                                                          : "cannot read: " + kind);
    }
    if (!std::isfinite(o.baseline_tolerance) || o.baseline_tolerance < 0.0)
        return fmt::format("--baseline-tolerance must be a finite number >= 0, got {}",
                           o.baseline_tolerance);
    // Before any render: each file must be a regular one (a FIFO would block the run at its
    // end, /dev/zero exhaust memory) of at most kMaxEmbeddedFileBytes.
    if (!o.bench.empty())
        for (const char* f : {"bench-section.html", "bench.svg"})
            if (auto e = embedded_file_error(fs::path(o.bench) / f); !e.empty())
                return fmt::format("--bench {}: {} (run shadeval bench --out {} first)", o.bench, e,
                                   o.bench);
    if (!o.stress.empty())
        for (const char* f : {"stress.json", "index.html"})
            if (auto e = embedded_file_error(fs::path(o.stress) / f); !e.empty())
                return fmt::format("--stress {}: {} (run shadeval stress --out {} first)", o.stress,
                                   e, o.stress);
    if (o.shard_n > 0) {
        if (o.shard_k < 0 || o.shard_k >= o.shard_n)
            return fmt::format("--shard must be K/N with 0 <= K < N, got {}/{}", o.shard_k,
                               o.shard_n);
        // The baseline row's viewer image is not recorded in the part, so merge could not
        // rebuild the page's data for it.
        if (!o.baseline.empty())
            return "--shard cannot be combined with --baseline (run the baseline check "
                   "unsharded: it renders only the reference)";
    }
    return {};
}

std::string parse_renderer_list(const std::string& list, std::vector<RendererId>& out) {
    out.clear();
    std::stringstream ss(list);
    std::string r;
    while (std::getline(ss, r, ','))
        if (!r.empty()) {
            const std::optional<RendererId> id = parse_renderer(r);
            if (!id)
                return fmt::format("unknown renderer '{}' (expected {})", r,
                                   fmt::join(renderer_names(), ", "));
            out.push_back(*id);
        }
    if (out.empty())
        return fmt::format("--renderers is empty; expected a comma-separated list of {}",
                           fmt::join(renderer_names(), ", "));
    return {};
}

ValidateResult run_validation(const ValidateOptions& options, const ProgressFn& progress) {
    if (auto e = validate_options_error(options); !e.empty()) return stopped(e);
    std::string error;
    const std::vector<fs::path> files = collect_scenes(options.inputs, options.suite_root, error);
    if (!error.empty()) return stopped(error);
    if (auto e = duplicate_scene_names(files); !e.empty()) return stopped(e);
    if (std::error_code ec; fs::create_directories(options.out, ec), ec)
        return stopped(
            fmt::format("--out {}: cannot create the folder: {}", options.out, ec.message()));
    // One writer per report folder: a second run into it would mix its verdicts with this
    // run's images. The lock (flock) is held until the report is written, and goes with the
    // process however it ends.
    OutLock lock;
    if (auto e = lock.take(options.out, "validate"); !e.empty()) return stopped(e);
    // Folder-level problems before the first render: TMPDIR (the renderers' job folders).
    if (std::string e; cleanup::temp_root(e).empty()) return stopped(e);
    const json prov = provenance(options);

    // Temporary files and staging folders of writers that were killed (cache_store.h).
    if (const size_t swept = sweep_dead_writers(cache_root(options)); swept > 0 && progress)
        progress(fmt::format("removed {} leftover temporary file(s) of ended runs from {}", swept,
                             cache_root(options).string()));

    // A shard runs the rows the plan gives it; scenes with none are not touched.
    std::vector<std::vector<std::string>> owned(files.size());
    std::optional<ShardPlan> plan;
    if (options.shard_n > 0) {
        std::vector<std::optional<Scene>> loaded(files.size());
        std::vector<const Scene*> scenes(files.size(), nullptr);
        for (size_t i = 0; i < files.size(); ++i) {
            LoadResult l = load_scene_file(files[i]);
            if (l) {
                loaded[i] = std::move(*l.scene);
                scenes[i] = &*loaded[i];
            }
        }
        plan = plan_shards(files, scenes, options.renderers, options.shard_n);
        for (const ShardJob& j : plan->jobs)
            if (j.shard == options.shard_k) owned[j.scene].emplace_back(renderer_name(j.renderer));
    }

    Validator v(options, progress, prov.value("generation", ""));
    ValidateResult result;
    std::vector<SceneReport> reports(files.size());
    std::vector<int> codes(files.size(), kExitOk);
    tbb::task_arena arena(std::max(1, options.jobs));
    arena.execute([&] {
        tbb::parallel_for(size_t(0), files.size(), [&](size_t i) {
            if (plan && owned[i].empty()) return;
            // Isolated: a worker waiting inside the renderer's own parallel loops must not
            // start another scene meanwhile, or more than --jobs scenes (and their images)
            // would be in memory at once.
            tbb::this_task_arena::isolate([&] {
                reports[i] = v.run(files[i], int(i) + 1, int(files.size()), codes[i],
                                   plan ? &owned[i] : nullptr);
            });
            if (plan && std::find(owned[i].begin(), owned[i].end(), kReference) == owned[i].end())
                std::erase_if(reports[i].results,
                              [](const RendererResult& r) { return r.renderer == kReference; });
        });
    });
    v.stop_blender();
    for (int c : codes) result.exit_code = worst_exit(result.exit_code, c);
    for (size_t i = 0; i < files.size(); ++i)
        if (!plan || !owned[i].empty()) result.scenes.push_back(std::move(reports[i]));

    result.report = report_json(result.scenes, prov);
    if (plan) result.report["shard"] = shard_record(options, files, *plan, prov, result.exit_code);
    const fs::path out(options.out);
    std::string html = report_html(result.scenes, result.report);
    if (!options.bench.empty()) {
        if (auto e = embed_bench(options.bench, out, html); !e.empty()) {
            result.exit_code = kExitUsageOrInput;
            result.error = "--bench: " + e;
            return result;
        }
    }
    if (!options.stress.empty()) {
        if (auto e = embed_stress(options.stress, out, html); !e.empty()) {
            result.exit_code = kExitUsageOrInput;
            result.error = "--stress: " + e;
            return result;
        }
    }
    // The pair is committed together (core/image_io.h, write_report_pair): an interrupted
    // commit leaves a placeholder page that shows no data, never a page beside the JSON of
    // another run. Both carry the run's generation (provenance.generation, and a meta tag in
    // the page), so a reader can tell a page and a JSON of different runs apart.
    if (auto e = write_report_pair(out / "report.json", result.report.dump(2) + "\n",
                                   out / "index.html", html);
        !e.empty()) {
        result.exit_code = kExitUsageOrInput;
        result.error = e;
        return result;
    }
    result.index_html = out / "index.html";
    return result;
}

}  // namespace shadeval
