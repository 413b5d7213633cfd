// Writing an import's files (scene/import_assimp.h): staged in a temporary folder, loaded back
// with the scene loader, then moved into place together, the scene file last. Apart from
// the importer so that it builds without assimp too.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "core/cleanup.h"
#include "core/atomic_files.h"
#include "scene/import_assimp.h"
#include "scene/loader.h"

namespace shadeval {

namespace fs = std::filesystem;

std::string write_import(const ImportResult& result, const fs::path& scene_file) {
    if (!result || result.files.empty()) return "nothing to write";
    std::string err;
    const fs::path stage = cleanup::make_temp_dir("shadeval-import", err);
    if (stage.empty()) return err;
    struct RemoveStage {
        fs::path dir;
        ~RemoveStage() {
            std::error_code ec;
            fs::remove_all(dir, ec);
            cleanup::remove_temp(dir);
        }
    } remove_stage{stage};
    std::error_code ec;
    fs::create_directories(stage / "meshes", ec);
    if (ec)
        return fmt::format("{}: cannot create the folder: {}", (stage / "meshes").string(),
                           ec.message());
    std::vector<std::pair<fs::path, std::string>> staged;
    for (const auto& [rel, text] : result.files) staged.emplace_back(stage / rel, text);
    if (auto e = write_texts_atomically(staged); !e.empty()) return e;
    // The result must be a scene the loader accepts, before anything reaches the output.
    LoadResult check = load_scene_file(stage / result.files[0].first);
    if (!check) return "internal error: the imported scene does not load: " + check.error;

    const fs::path out_dir =
        scene_file.parent_path().empty() ? fs::path(".") : scene_file.parent_path();
    const bool had_dir = fs::exists(out_dir, ec);
    const bool had_meshes = fs::exists(out_dir / "meshes", ec);
    fs::create_directories(out_dir / "meshes", ec);
    if (ec)
        return fmt::format("{}: cannot create the folder: {}", (out_dir / "meshes").string(),
                           ec.message());
    std::vector<std::pair<fs::path, std::string>> final_files;
    final_files.emplace_back(scene_file, result.files[0].second);
    for (size_t i = 1; i < result.files.size(); ++i)
        final_files.emplace_back(out_dir / result.files[i].first, result.files[i].second);
    if (auto e = write_texts_atomically(final_files); !e.empty()) {
        // Leave no folder behind that only this import made.
        if (!had_meshes) fs::remove(out_dir / "meshes", ec);
        if (!had_dir) fs::remove(out_dir, ec);
        return e;
    }
    return {};
}

}  // namespace shadeval
