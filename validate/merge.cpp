#include "validate/merge.h"

#include <algorithm>
#include <ctime>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <unistd.h>

#include "core/image_io.h"
#include "core/renderer_id.h"
#include "validate/comparison_cache.h"
#include "validate/report.h"
#include "validate/report_data.h"
#include "validate/report_read.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

struct Part {
    fs::path dir;
    json report;
    json shard;
    int k = 0, n = 0;
};

MergeResult refused(std::string error) {
    MergeResult r;
    r.exit_code = kExitUsageOrInput;
    r.error = std::move(error);
    return r;
}

std::string read_part(const fs::path& dir, Part& part) {
    part.dir = dir;
    const fs::path file = dir / "report.json";
    std::ifstream in(file);
    if (!in) return fmt::format("{}: no report.json in the part folder", dir.string());
    part.report = json::parse(in, nullptr, false);
    if (!part.report.is_object()) return fmt::format("{}: does not parse as JSON", file.string());
    if (!part.report.contains("shard") || !part.report["shard"].is_object())
        return fmt::format(
            "{}: has no \"shard\" record: it is not the output of `shadeval validate --shard "
            "K/N`",
            file.string());
    part.shard = part.report["shard"];
    const json& s = part.shard;
    for (const char* key : {"k", "n", "plan", "jobs", "jobs_total", "inputs", "exit_code"})
        if (!s.contains(key)) return fmt::format("{}: shard.{} is missing", file.string(), key);
    if (!s["k"].is_number_integer() || !s["n"].is_number_integer() ||
        !s["exit_code"].is_number_integer() || !s["jobs"].is_array() || !s["inputs"].is_object() ||
        !s["inputs"].contains("scenes") || !s["inputs"]["scenes"].is_array() ||
        !part.report.contains("scenes") || !part.report["scenes"].is_array())
        return fmt::format("{}: the shard record is not as shadeval writes it", file.string());
    part.k = s["k"].get<int>();
    part.n = s["n"].get<int>();
    return {};
}

// What must be the same in every part of one run, with how to show it.
struct Sameness {
    const char* what;
    json (*get)(const json& shard);
};

std::string short_text(const json& j) {
    std::string t = j.is_string() ? j.get<std::string>() : j.dump();
    return t.size() > 80 ? t.substr(0, 77) + "..." : t;
}

std::string compare_parts(const Part& a, const Part& b) {
    static const Sameness checks[] = {
        {"scene set (scenes hash)",
         [](const json& s) { return s["inputs"].value("scenes_hash", json()); }},
        {"scene list", [](const json& s) { return s["inputs"]["scenes"]; }},
        {"shadeval version", [](const json& s) { return s["inputs"].value("shadeval", json()); }},
        {"shadeval executable (its hash)",
         [](const json& s) { return s["inputs"].value("executable", json()); }},
        {"renderers", [](const json& s) { return s["inputs"].value("renderers", json()); }},
        {"gates", [](const json& s) { return s["inputs"].value("gates", json()); }},
        {"shard count N", [](const json& s) { return s["n"]; }},
        {"shard plan (its hash)", [](const json& s) { return s["plan"]; }},
    };
    for (const auto& c : checks) {
        const json va = c.get(a.shard), vb = c.get(b.shard);
        if (va != vb)
            return fmt::format(
                "{} is not a part of the same run as {}: the {} differs ({} vs {}); merge only "
                "the shards of one `validate --shard K/N` run",
                b.dir.string(), a.dir.string(), c.what, short_text(vb), short_text(va));
    }
    return {};
}

std::string read_bytes(const fs::path& p, bool& ok) {
    std::ifstream in(p, std::ios::binary);
    ok = bool(in);
    std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) ok = false;
    return s;
}

}  // namespace

MergeResult merge_parts(const MergeOptions& o, const ProgressFn& progress) {
    if (o.parts.empty()) return refused("give the part folders (the shards' --out) to merge");
    std::vector<Part> parts(o.parts.size());
    for (size_t i = 0; i < o.parts.size(); ++i)
        if (auto e = read_part(o.parts[i], parts[i]); !e.empty()) return refused(e);
    for (size_t i = 1; i < parts.size(); ++i)
        if (auto e = compare_parts(parts[0], parts[i]); !e.empty()) return refused(e);
    const int n = parts[0].n;
    std::map<int, const Part*> by_k;
    for (const Part& p : parts) {
        if (p.k < 0 || p.k >= n)
            return refused(fmt::format("{}: shard {}/{} is out of range", p.dir.string(), p.k, n));
        if (auto [it, fresh] = by_k.emplace(p.k, &p); !fresh)
            return refused(fmt::format("{} and {} are both shard {}/{}", it->second->dir.string(),
                                       p.dir.string(), p.k, n));
    }
    std::vector<std::string> missing, have;
    for (int k = 0; k < n; ++k)
        if (!by_k.count(k)) missing.push_back(fmt::format("{}/{}", k, n));
    for (const auto& [k, p] : by_k)
        have.push_back(fmt::format("{}/{} ({})", k, n, p->dir.string()));
    // Which (scene, renderer) jobs each part ran; the missing ones are named.
    std::map<std::pair<std::string, std::string>, const Part*> owner;
    for (const Part& p : parts)
        for (const json& j : p.shard["jobs"])
            owner[{j.value("scene", ""), j.value("renderer", "")}] = &p;
    const size_t total = parts[0].shard.value("jobs_total", size_t(0));
    if (!missing.empty())
        return refused(fmt::format(
            "missing shard{} {} of {}: {} of the run's {} (scene x renderer) jobs are in no part "
            "(given: {})",
            missing.size() > 1 ? "s" : "", fmt::join(missing, ", "), n, total - owner.size(), total,
            fmt::join(have, ", ")));
    if (owner.size() != total)
        return refused(fmt::format("the parts hold {} jobs, the plan {}: a part was edited",
                                   owner.size(), total));

    std::error_code ec;
    fs::create_directories(fs::path(o.out) / "img", ec);
    if (ec)
        return refused(fmt::format("--out {}: cannot create the folder: {}", o.out, ec.message()));
    const fs::path out = fs::absolute(o.out).lexically_normal();

    // Row order as an unsharded run writes it: the reference, the baseline, then the renderers.
    std::vector<std::string> order = {"reference", "baseline"};
    for (const json& r : parts[0].shard["inputs"].value("renderers", json::array()))
        if (r.is_string() && r.get<std::string>() != "reference")
            order.push_back(r.get<std::string>());
    auto rank = [&](const std::string& renderer) {
        return size_t(std::find(order.begin(), order.end(), renderer) - order.begin());
    };

    const std::time_t now = std::time(nullptr);
    const std::string generation = fmt::format("{}-{}", now, ::getpid());
    std::vector<SceneReport> scenes;
    int exit_code = kExitOk;
    for (const Part& p : parts) exit_code = worst_exit(exit_code, p.shard["exit_code"].get<int>());

    for (const json& file_j : parts[0].shard["inputs"]["scenes"]) {
        const std::string file = file_j.get<std::string>();
        const auto ref_owner = owner.find({file, "reference"});
        std::optional<SceneReport> merged;
        struct Row {
            RendererResult r;
            const Part* part;
        };
        std::vector<Row> rows;
        for (const Part& p : parts) {
            const json& list = p.report["scenes"];
            for (size_t i = 0; i < list.size(); ++i) {
                if (!list[i].is_object() || list[i].value("file", "") != file) continue;
                SceneReport s;
                if (auto e = scene_from_json(
                        list[i], fmt::format("{}/report.json: scenes[{}]", p.dir.string(), i), s);
                    !e.empty())
                    return refused(e);
                for (auto& r : s.results) rows.push_back({std::move(r), &p});
                s.results.clear();
                if (!merged || (ref_owner != owner.end() && ref_owner->second == &p))
                    merged = std::move(s);
            }
        }
        if (!merged) continue;  // no part ran a row of it (cannot be: every job has an owner)
        std::stable_sort(rows.begin(), rows.end(), [&](const Row& a, const Row& b) {
            return rank(a.r.renderer) < rank(b.r.renderer);
        });
        // The pictures, copied from the part that drew them; the renders' paths made relative
        // to the merged folder (they stay in the cache the part used).
        std::vector<std::pair<fs::path, std::string>> copies;
        std::string copy_error;
        auto copy = [&](const Part& p, const std::string& rel) {
            if (rel.empty()) return;
            bool ok = false;
            std::string bytes = read_bytes(p.dir / rel, ok);
            if (!ok && copy_error.empty())
                copy_error = fmt::format("{}: cannot read {}", p.dir.string(), rel);
            copies.emplace_back(out / rel, std::move(bytes));
        };
        if (ref_owner != owner.end()) copy(*ref_owner->second, merged->reference_image);
        std::vector<ViewerImage> viewer;
        fs::path ref_entry;
        for (Row& row : rows) {
            RendererResult& r = row.r;
            for (const std::string* rel : {&r.image, &r.heatmap, &r.profile, &r.regions})
                if (!(r.renderer == "reference" && *rel == merged->reference_image))
                    copy(*row.part, *rel);
            if (!r.exr.empty()) {
                const fs::path exr = fs::absolute(row.part->dir / r.exr).lexically_normal();
                r.exr = exr.lexically_relative(out).string();
                if (r.renderer == "reference") ref_entry = exr.parent_path();
                if (r.renderer == "reference" || r.metrics)
                    viewer.push_back({r.renderer, nullptr, exr.parent_path(),
                                      recorded_file_hash(exr.parent_path(), "image.exr"), exr});
            }
            merged->results.push_back(std::move(r));
        }
        if (!copy_error.empty()) return refused(copy_error);
        if (!merged->viewer_data.empty() && !ref_entry.empty()) {
            const ViewerMask mask{nullptr, ref_entry,
                                  recorded_file_hash(ref_entry, "image.aux.exr"),
                                  ref_entry / "image.aux.exr"};
            std::string error;
            const std::string script = viewer_data_script(generation, merged->name, merged->width,
                                                          merged->height, mask, viewer, error);
            if (!error.empty())
                return refused(fmt::format(
                    "scene {}: cannot rebuild the viewer's data from the parts' cache entries "
                    "({}); the cache the shards used must be readable here",
                    merged->name, error));
            copies.emplace_back(out / merged->viewer_data, script);
        }
        if (auto e = write_texts_atomically(copies); !e.empty()) return refused(e);
        if (progress) progress(fmt::format("{}: {} row(s)", merged->name, merged->results.size()));
        scenes.push_back(std::move(*merged));
    }

    json prov = parts[0].report.value("provenance", json::object());
    json from = json::array();
    for (const auto& [k, p] : by_k)
        from.push_back({{"part", p->dir.string()},
                        {"shard", fmt::format("{}/{}", k, n)},
                        {"command", p->report["provenance"].value("command", "")},
                        {"date", p->report["provenance"].value("date", "")}});
    char date[64];
    std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    prov["shadeval"] = o.version;
    prov["commit"] = o.commit;
    prov["command"] = o.command;
    prov["date"] = date;
    prov["generation"] = generation;
    prov["merged_from"] = from;

    MergeResult result;
    result.exit_code = exit_code;
    result.report = report_json(scenes, prov);
    const std::string html = report_html(scenes, result.report);
    if (auto e = write_texts_atomically(
            {{out / "report.json", result.report.dump(2) + "\n"}, {out / "index.html", html}});
        !e.empty())
        return refused(e);
    result.index_html = fs::path(o.out) / "index.html";
    return result;
}

}  // namespace shadeval
