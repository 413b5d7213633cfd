#include "validate/cache.h"

#include <algorithm>
#include <fstream>
#include <mutex>
#include <utility>

#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/hash.h"
#include "core/image_io.h"
#include "core/process.h"
#include "validate/renderer_config.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

const std::string& self_hash() {
    static const std::string h = [] {
        Hash x;
        x.add_file("/proc/self/exe");
        return x.hex();
    }();
    return h;
}

std::string executable_identity(const std::string& program, const fs::path& memo_dir) {
    const fs::path p = find_executable(program);
    struct stat st {};
    if (p.empty() || ::stat(p.c_str(), &st) != 0) return program + ":missing";
    std::error_code ec;
    const fs::path real = fs::canonical(p, ec);
    if (ec) return program + ":missing";
    // What changes whenever the content does: ctime and the inode too, since mtime can be set
    // back by hand (touch -m) but ctime cannot.
    const std::string stamp = fmt::format(
        "{}:{}:{}.{:09d}:{}.{:09d}:{}:{}", real.string(), st.st_size, st.st_mtim.tv_sec,
        st.st_mtim.tv_nsec, st.st_ctim.tv_sec, st.st_ctim.tv_nsec, st.st_ino, st.st_dev);
    static std::mutex mutex;
    static std::vector<std::pair<std::string, std::string>> known;  // stamp -> content hash
    std::string content;
    {
        std::lock_guard<std::mutex> lock(mutex);
        for (const auto& [k, v] : known)
            if (k == stamp) content = v;
    }
    const bool known_here = !content.empty();
    Hash stamp_key;
    stamp_key.add("identity/1");
    stamp_key.add(stamp);
    const fs::path memo =
        memo_dir.empty() ? fs::path() : memo_dir / ("identity-" + stamp_key.hex() + ".json");
    if (content.empty() && !memo.empty()) {  // hashed by an earlier run (Blender: 89 MB)
        std::ifstream in(memo);
        const json j = json::parse(in, nullptr, false);
        if (j.is_object() && j.value("stamp", "") == stamp && j.contains("content") &&
            j["content"].is_string())
            content = j["content"].get<std::string>();
    }
    if (content.empty()) {
        Hash h;
        if (!h.add_file(real)) return program + ":unreadable";
        content = h.hex();
        if (!memo.empty()) {
            fs::create_directories(memo_dir, ec);
            // Not kept is only slower next time.
            (void)write_text_atomically(memo, json{{"stamp", stamp}, {"content", content}}.dump(1));
        }
    }
    if (!known_here) {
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

std::string reference_cache_key(const std::string& scene_key) {
    Hash k;
    k.add(scene_key);
    k.add(self_hash());
    k.add("reference/double");
    return k.hex();
}

std::string external_cache_key(const std::string& scene_key, RendererId id,
                               const std::string& program) {
    Hash k;
    k.add(scene_key);
    k.add(self_hash());
    k.add(std::string(renderer_name(id)));
    k.add(executable_identity(program));
    // The INI and configuration files POV-Ray reads on its own (validate/renderer_config.h).
    if (id == RendererId::Povray) k.add(povray_config_identity());
    return k.hex();
}

fs::path cache_dir(const fs::path& cache_root, RendererId id, const std::string& key) {
    return cache_root / (std::string(renderer_name(id)) + "-" + key);
}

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

std::string cached_version(
    const fs::path& cache_root, const std::string& program, const std::string& word,
    const std::function<std::string(const std::string&, const std::string&)>& probe) {
    const std::string identity = executable_identity(program, cache_root);
    Hash k;
    k.add("version/1");
    k.add(identity);
    k.add(word);
    const fs::path file = cache_root / ("version-" + k.hex() + ".json");
    // The entry names what it was asked of, so a hash collision or an edited file is caught.
    {
        std::ifstream in(file);
        const json j = json::parse(in, nullptr, false);
        if (j.is_object() && j.value("identity", "") == identity && j.value("word", "") == word &&
            j.contains("version") && j["version"].is_string())
            return j["version"].get<std::string>();
    }
    const std::string version = probe(program, word);
    if (version.rfind("unknown", 0) != 0 && version.rfind("not found", 0) != 0 &&
        identity.find(":missing") == std::string::npos &&
        identity.find(":unreadable") == std::string::npos) {
        std::error_code ec;
        fs::create_directories(file.parent_path(), ec);
        // Not kept is only slower next time.
        (void)write_text_atomically(
            file, json{{"identity", identity}, {"word", word}, {"version", version}}.dump(1));
    }
    return version;
}

}  // namespace shadeval
