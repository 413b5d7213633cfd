#include "scene/discovery.h"

#include <fstream>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "scene/loader.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::vector<fs::path> collect_scenes(const std::vector<std::string>& inputs,
                                     const fs::path& suite_root, std::string& error) {
    std::vector<std::string> roots = inputs;
    if (roots.empty())
        roots.push_back(fs::exists("scenes") ? std::string("scenes")
                                             : (suite_root / "scenes").string());
    return scene_files(roots, error);
}

std::string duplicate_scene_names(const std::vector<fs::path>& files) {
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

}  // namespace shadeval
