#include "validate/comparison_cache.h"

#include <fstream>
#include <iterator>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/hash.h"
#include "core/image_io.h"
#include "validate/cache.h"
#include "validate/cache_store.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// Bumped when what an entry holds changes, so that older entries miss instead of parsing
// into a different report.
constexpr const char* kFormat = "shadeval-comparison/2";

json pointwise_json(const PointwiseStats& s) {
    return {{"pixels", s.pixels},      {"mean_abs", s.mean_abs},
            {"rmse", s.rmse},          {"psnr", s.psnr ? json(*s.psnr) : json(nullptr)},
            {"max_abs", s.max_abs},    {"max_at", s.max_at},
            {"max_rel", s.max_rel},    {"fail_fraction", s.fail_fraction},
            {"nonfinite", s.nonfinite}};
}

PointwiseStats pointwise_from(const json& j) {
    PointwiseStats s;
    s.pixels = j.at("pixels").get<size_t>();
    s.mean_abs = j.at("mean_abs").get<double>();
    s.rmse = j.at("rmse").get<double>();
    if (!j.at("psnr").is_null()) s.psnr = j.at("psnr").get<double>();
    s.max_abs = j.at("max_abs").get<double>();
    s.max_at = j.at("max_at").get<std::array<int, 3>>();
    s.max_rel = j.at("max_rel").get<double>();
    s.fail_fraction = j.at("fail_fraction").get<double>();
    s.nonfinite = j.at("nonfinite").get<size_t>();
    return s;
}

json metric_set_json(const MetricSet& m) {
    return {{"pointwise", pointwise_json(m.pointwise)}, {"ssim", m.ssim}, {"flip", m.flip}};
}

MetricSet metric_set_from(const json& j) {
    MetricSet m;
    m.pointwise = pointwise_from(j.at("pointwise"));
    m.ssim = j.at("ssim").get<double>();
    m.flip = j.at("flip").get<double>();
    return m;
}

json difference_json(const NamedDifference& d) {
    return {{"id", d.id},
            {"detail", d.detail},
            {"scope", d.scope},
            {"pixels", d.pixels},
            {"explained", d.explained},
            {"max_error", d.max_error},
            {"mean_error", d.mean_error},
            {"predicted", d.predicted ? json(*d.predicted) : json(nullptr)}};
}

NamedDifference difference_from(const json& j) {
    NamedDifference d;
    d.id = j.at("id").get<std::string>();
    d.detail = j.at("detail").get<std::string>();
    d.scope = j.at("scope").get<std::string>();
    d.pixels = j.at("pixels").get<size_t>();
    d.explained = j.at("explained").get<size_t>();
    d.max_error = j.at("max_error").get<double>();
    d.mean_error = j.at("mean_error").get<double>();
    if (!j.at("predicted").is_null()) d.predicted = j.at("predicted").get<double>();
    return d;
}

// The row's pictures: the field's report path and the entry's file name for it.
std::vector<std::pair<std::string, std::string>> pictures(const RendererResult& r) {
    std::vector<std::pair<std::string, std::string>> out;
    auto add = [&](const std::string& path, const char* name) {
        if (!path.empty()) out.emplace_back(path, name + fs::path(path).extension().string());
    };
    add(r.image, "image");
    add(r.heatmap, "heatmap");
    add(r.regions, "regions");
    add(r.profile, "profile");
    return out;
}

bool read_bytes(const fs::path& path, std::string& bytes) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    return !in.bad();
}

}  // namespace

std::string comparison_cache_key(const ComparisonInputs& in) {
    if (in.scene_key.empty() || in.reference_hash.empty() || in.aux_hash.empty() ||
        in.render_hash.empty())
        return {};
    Hash k;
    k.add(kFormat);
    k.add(self_hash());
    k.add(in.scene_key);
    k.add(in.renderer);
    k.add(in.reference_hash);
    k.add(in.aux_hash);
    k.add(in.render_hash);
    // The gate's numbers in full (describe() rounds them for people).
    k.add(fmt::format("gate {:.17g} {} {:.17g}", in.gate.tolerance, in.gate.relative ? 1 : 0,
                      in.gate.fail_percent));
    for (const auto& d : in.named) {
        k.add(d.id);
        k.add(d.detail);
        k.add(d.global_bound ? fmt::format("{:.17g}", *d.global_bound) : "none");
    }
    return k.hex();
}

fs::path comparison_cache_dir(const fs::path& cache_root, const std::string& key) {
    return cache_root / ("compare-" + key);
}

std::string recorded_file_hash(const fs::path& dir, const std::string& name) {
    std::ifstream in(dir / "meta.json");
    const json meta = json::parse(in, nullptr, false);
    if (!meta.is_object() || !meta.contains("files") || !meta["files"].is_array()) return {};
    for (const auto& f : meta["files"])
        if (f.is_object() && f.value("name", "") == name && f.contains("hash") &&
            f["hash"].is_string())
            return f["hash"].get<std::string>();
    return {};
}

ComparisonLookup load_comparison(const fs::path& dir, const fs::path& out, RendererResult& r) {
    ComparisonLookup look;
    std::error_code ec;
    if (!fs::exists(dir / "meta.json", ec)) return look;  // never stored: a plain miss
    if (!cache_valid(dir)) {
        look.warning = fmt::format("the cached comparison {} failed verification", dir.string());
        return look;
    }
    RendererResult got = r;
    std::vector<std::pair<fs::path, std::string>> copies;
    try {
        std::ifstream in(dir / "result.json");
        const json j = json::parse(in);
        if (j.at("format").get<std::string>() != kFormat) {
            look.warning = fmt::format("the cached comparison {} is of another format ({})",
                                       dir.string(), j.at("format").dump());
            return look;
        }
        got.status = j.at("status").get<std::string>();
        got.reason = j.at("reason").get<std::string>();
        RegionMetrics m;
        m.interior = metric_set_from(j.at("metrics").at("interior"));
        m.edge = metric_set_from(j.at("metrics").at("edge"));
        m.all = metric_set_from(j.at("metrics").at("all"));
        got.metrics = m;
        got.differences.clear();
        for (const auto& d : j.at("differences")) got.differences.push_back(difference_from(d));
        got.image = j.at("image").get<std::string>();
        got.heatmap = j.at("heatmap").get<std::string>();
        got.regions = j.at("regions").get<std::string>();
        got.profile = j.at("profile").get<std::string>();
        got.gate = j.at("gate");
    } catch (const json::exception& e) {
        look.warning =
            fmt::format("the cached comparison {} does not parse ({})", dir.string(), e.what());
        return look;
    }
    for (const auto& [path, name] : pictures(got)) {
        std::string bytes;
        if (!read_bytes(dir / name, bytes)) {
            look.warning = fmt::format("the cached comparison {} lost {}", dir.string(), name);
            return look;
        }
        copies.emplace_back(out / path, std::move(bytes));
    }
    if (auto e = write_texts_atomically(copies); !e.empty()) {
        look.warning = "cannot copy the cached comparison's pictures: " + e;
        return look;
    }
    r = std::move(got);
    look.hit = true;
    return look;
}

std::string store_comparison(const fs::path& dir, const fs::path& out, const RendererResult& r) {
    if (!r.metrics) return "the row has no metrics";
    std::string error;
    const fs::path stage = begin_entry(dir, error);
    if (stage.empty()) return error;
    json j = {{"format", kFormat},
              {"status", r.status},
              {"reason", r.reason},
              {"metrics",
               {{"interior", metric_set_json(r.metrics->interior)},
                {"edge", metric_set_json(r.metrics->edge)},
                {"all", metric_set_json(r.metrics->all)}}},
              {"differences", json::array()},
              {"image", r.image},
              {"heatmap", r.heatmap},
              {"regions", r.regions},
              {"profile", r.profile},
              {"gate", r.gate}};
    for (const auto& d : r.differences) j["differences"].push_back(difference_json(d));
    std::vector<std::pair<fs::path, std::string>> files = {{stage / "result.json", j.dump(1)}};
    std::vector<std::string> names = {"result.json"};
    for (const auto& [path, name] : pictures(r)) {
        std::string bytes;
        if (!read_bytes(out / path, bytes)) {
            abandon_entry(stage);
            return fmt::format("cannot read {}", (out / path).string());
        }
        files.emplace_back(stage / name, std::move(bytes));
        names.push_back(name);
    }
    std::string e = write_texts_atomically(files);
    if (e.empty()) e = write_cache_meta(stage, names, {{"renderer", r.renderer}});
    if (!e.empty()) {
        abandon_entry(stage);
        return e;
    }
    return publish_entry(stage, dir);
}

namespace {
fs::path preview_dir(const fs::path& cache_root, const std::string& image_hash) {
    Hash k;
    k.add("shadeval-preview/1");
    k.add(self_hash());
    k.add(image_hash);
    return cache_root / ("preview-" + k.hex());
}
}  // namespace

std::optional<std::string> cached_preview(const fs::path& cache_root,
                                          const std::string& image_hash) {
    if (image_hash.empty()) return std::nullopt;
    const fs::path dir = preview_dir(cache_root, image_hash);
    std::string bytes;
    if (cache_valid(dir) && read_bytes(dir / "preview.png", bytes)) return bytes;
    return std::nullopt;
}

std::string write_preview_cached(const fs::path& cache_root, const std::string& image_hash,
                                 const fs::path& png, const RgbImage& image) {
    if (image_hash.empty()) return write_png_preview(png, image);
    if (auto bytes = cached_preview(cache_root, image_hash))
        return write_text_atomically(png, *bytes);
    const fs::path dir = preview_dir(cache_root, image_hash);
    std::string bytes;
    if (auto e = write_png_preview(png, image); !e.empty()) return e;
    // Stored for the next run; failing to is only slower then.
    std::string error;
    const fs::path stage = begin_entry(dir, error);
    if (stage.empty()) return {};
    if (read_bytes(png, bytes) && write_text_atomically(stage / "preview.png", bytes).empty() &&
        write_cache_meta(stage, {"preview.png"}, json::object()).empty())
        (void)publish_entry(stage, dir);
    else
        abandon_entry(stage);
    return {};
}

}  // namespace shadeval
