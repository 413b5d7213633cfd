// Which scene files a run covers: the files and folders it was given (scene_files,
// scene/loader.h), or the suite, and the refusal of two scenes that share a name.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace shadeval {

// The scene files of `inputs` (files, or folders whose *.json files are taken in name
// order). No inputs: ./scenes when it exists, else `suite_root`/scenes. Empty, with `error`
// set, when an input does not exist or nothing is found.
std::vector<std::filesystem::path> collect_scenes(const std::vector<std::string>& inputs,
                                                  const std::filesystem::path& suite_root,
                                                  std::string& error);

// Two scenes with one `name` would write each other's images and baselines: "" or the message
// naming both files. Files that do not parse are left to their rows (the loader reports them).
std::string duplicate_scene_names(const std::vector<std::filesystem::path>& files);

}  // namespace shadeval
