#include "validate/report_read.h"

#include <fmt/format.h>

namespace shadeval {

using json = nlohmann::json;

namespace {

MetricSet metric_set_from(const json& j) {
    MetricSet m;
    PointwiseStats& s = m.pointwise;
    s.pixels = j.at("pixels").get<size_t>();
    s.max_abs = j.at("max_abs").get<double>();
    s.max_rel = j.at("max_rel").get<double>();
    s.max_at = j.at("max_at").get<std::array<int, 3>>();
    s.mean_abs = j.at("mean_abs").get<double>();
    s.rmse = j.at("rmse").get<double>();
    if (!j.at("psnr").is_null()) s.psnr = j.at("psnr").get<double>();
    s.fail_fraction = j.at("fail_fraction").get<double>();
    m.ssim = j.at("ssim").get<double>();
    m.flip = j.at("flip").get<double>();
    return m;
}

}  // namespace

std::string result_from_json(const json& j, const std::string& where, RendererResult& r) {
    try {
        r = RendererResult{};
        r.renderer = j.at("renderer").get<std::string>();
        r.status = j.at("status").get<std::string>();
        r.reason = j.at("reason").get<std::string>();
        r.time_s = j.at("time_s").get<double>();
        r.cached = j.at("cached").get<bool>();
        r.log = j.at("log").get<std::string>();
        r.image = j.at("image").get<std::string>();
        r.heatmap = j.at("heatmap").get<std::string>();
        r.exr = j.at("exr").get<std::string>();
        r.profile = j.at("profile").get<std::string>();
        r.regions = j.at("regions").get<std::string>();
        if (const json& m = j.at("metrics"); !m.is_null()) {
            RegionMetrics rm;
            rm.interior = metric_set_from(m);
            rm.edge = metric_set_from(m.at("edge"));
            rm.all = metric_set_from(m.at("all"));
            r.metrics = rm;
        }
        r.gate = j.at("gate");
        r.translation = j.at("translation");
        for (const json& d : j.at("differences")) {
            NamedDifference nd;
            nd.id = d.at("id").get<std::string>();
            nd.detail = d.at("detail").get<std::string>();
            nd.scope = d.at("scope").get<std::string>();
            if (nd.scope != "measurement") {
                nd.pixels = d.at("pixels").get<size_t>();
                nd.explained = d.at("explained").get<size_t>();
                nd.max_error = d.at("max_error").get<double>();
                nd.mean_error = d.at("mean_error").get<double>();
                if (d.at("predicted").is_number()) nd.predicted = d.at("predicted").get<double>();
            }
            r.differences.push_back(nd);
        }
    } catch (const json::exception& e) {
        return fmt::format("{}: not a report row as shadeval writes it ({})", where, e.what());
    }
    return {};
}

std::string scene_from_json(const json& j, const std::string& where, SceneReport& s) {
    try {
        s = SceneReport{};
        s.name = j.at("name").get<std::string>();
        s.file = j.at("file").get<std::string>();
        s.description = j.at("description").get<std::string>();
        s.reference_image = j.at("reference_image").get<std::string>();
        s.viewer_data = j.at("viewer_data").get<std::string>();
        s.width = j.at("width").get<int>();
        s.height = j.at("height").get<int>();
        const json& rows = j.at("results");
        for (size_t i = 0; i < rows.size(); ++i) {
            RendererResult r;
            if (auto e = result_from_json(rows[i], fmt::format("{}.results[{}]", where, i), r);
                !e.empty())
                return e;
            s.results.push_back(std::move(r));
        }
    } catch (const json::exception& e) {
        return fmt::format("{}: not a report scene as shadeval writes it ({})", where, e.what());
    }
    return {};
}

}  // namespace shadeval
