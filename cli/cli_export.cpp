// `shadeval export SCENE --to povray|blender -o DIR`: standalone files for the other renderer.
#include <cstdio>
#include <memory>

#include "cli/cli.h"
#include "core/exit_codes.h"
#include "core/renderer_id.h"
#include "scene/loader.h"
#include "validate/renderers.h"

namespace shadeval {

namespace {

struct ExportArgs {
    std::string scene;
    std::string to;
    std::string dir;
};

int run_export(const ExportArgs& a) {
    // An empty -o would reach the file system as "" ("cannot create the folder: Invalid
    // argument"): it is a usage error, said as one.
    if (a.dir.empty()) {
        std::fprintf(stderr,
                     "shadeval export: -o: the output folder is an empty path; expected a "
                     "folder (e.g. -o .)\n");
        return kExitUsageOrInput;
    }
    LoadResult loaded = load_scene_file(a.scene);
    if (!loaded) {
        std::fprintf(stderr, "%s\n", loaded.error.c_str());
        return kExitUsageOrInput;
    }
    const std::string err = export_scene(*parse_renderer(a.to), *loaded.scene, a.dir);
    if (!err.empty()) {
        std::fprintf(stderr, "shadeval export: %s\n", err.c_str());
        return kExitUsageOrInput;
    }
    std::fprintf(stdout, "%s: exported for %s into %s\n", loaded.scene->name.c_str(), a.to.c_str(),
                 a.dir.c_str());
    return kExitOk;
}

}  // namespace

Command add_export_command(CLI::App& app) {
    auto args = std::make_shared<ExportArgs>();
    CLI::App* cmd = app.add_subcommand(
        "export", "Write a scene as a standalone POV-Ray (.pov + .ini) or Blender (.py) file");
    cmd->add_option("scene", args->scene, "Scene file (shadeval-scene/1 JSON)")->required();
    cmd->add_option("--to", args->to, "Target renderer")
        ->required()
        ->check(CLI::IsMember({"povray", "blender"}));
    cmd->add_option("-o,--output", args->dir, "Output folder (created if missing)")->required();
    return [args] { return run_export(*args); };
}

}  // namespace shadeval
