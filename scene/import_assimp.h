// `shadeval import`: a model file (OBJ + MTL, COLLADA, and whatever else assimp reads) ->
// a shadeval-scene/1 file plus its meshes (OBJ, world space) under meshes/ beside it.
// docs/import.md describes the mapping, the framing and every defined outcome for bad input.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "scene/import_mapping.h"

namespace shadeval {

enum class ImportCamera { Auto, FromFile };
enum class ImportLights { Default, FromFile, None };

struct ImportOptions {
    ImportCamera camera = ImportCamera::Auto;
    ImportLights lights = ImportLights::Default;
    std::optional<int> width, height;  // --size; none: 320 x 240 (or the file camera's aspect)
    int samples_per_pixel = 1;
};

// A repaired or skipped element, counted (e.g. "zero-normal", 1 corner).
struct ImportWarning {
    std::string id;
    int64_t count = 0;
    std::string detail;
};

struct ImportResult {
    std::string error;  // "MODEL: ..." naming the file and the element; empty on success
    // The files to write, relative to the scene file's folder; the scene file first.
    std::vector<std::pair<std::filesystem::path, std::string>> files;
    nlohmann::ordered_json scene;  // what files[0] holds
    std::vector<ImportDifference> differences;
    std::vector<ImportWarning> warnings;
    int64_t triangles = 0;
    int materials = 0, objects = 0, lights = 0;

    explicit operator bool() const { return error.empty(); }
};

// Reads `model` and builds the scene to be written as `scene_file` (its stem names the scene
// and the mesh files). Writes nothing.
ImportResult import_model(const std::filesystem::path& model,
                          const std::filesystem::path& scene_file, const ImportOptions& options);

// Writes the result: every file first into a temporary folder, where the scene is loaded back
// with the scene loader (so what is written is a scene every command accepts), then all into
// place together (core/image_io.h, write_texts_atomically; the scene file last). On any error
// nothing is left at the final paths. Returns "" or the message.
std::string write_import(const ImportResult& result, const std::filesystem::path& scene_file);

// "assimp 5.2.5" (the library actually linked).
std::string assimp_version();

}  // namespace shadeval
