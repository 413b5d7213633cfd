// `shadeval import` in a build without assimp (CMake did not find the Debian package
// libassimp-dev): every import is an error that says so; everything else works.
#include <filesystem>
#include <string>

#include "scene/import_assimp.h"

namespace shadeval {

std::string assimp_version() {
    return "assimp: not built in";
}

ImportResult import_model(const std::filesystem::path& model, const std::filesystem::path&,
                          const ImportOptions&) {
    ImportResult res;
    res.error = model.string() +
                ": cannot import: this shadeval was built without assimp (install the Debian "
                "package libassimp-dev and build again)";
    return res;
}

}  // namespace shadeval
