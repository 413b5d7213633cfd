// `shadeval import MODEL -o SCENE.json`: a model file (OBJ + MTL, COLLADA, ...) as a scene
// with its meshes under meshes/ beside it (scene/import_assimp.h; docs/import.md).
#include <cstdio>
#include <memory>

#include "cli/cli.h"
#include "core/exit_codes.h"
#include "scene/import_assimp.h"

namespace shadeval {

namespace {

struct ImportArgs {
    std::string model, output, camera = "auto", lights = "default", size;
    int spp = 1;
};

int run_import(const ImportArgs& a) {
    ImportOptions opt;
    opt.camera = a.camera == "from-file" ? ImportCamera::FromFile : ImportCamera::Auto;
    opt.lights = a.lights == "from-file" ? ImportLights::FromFile
                 : a.lights == "none"    ? ImportLights::None
                                         : ImportLights::Default;
    if (!a.size.empty()) {
        int w = 0, h = 0;
        char tail = 0;
        if (std::sscanf(a.size.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w < 1 || h < 1 ||
            w > kMaxImageSide || h > kMaxImageSide || int64_t(w) * h > kMaxPixels) {
            std::fprintf(stderr,
                         "shadeval import: --size must be WxH with 1..%d pixels a side and at most "
                         "%lld pixels, got \"%s\"\n",
                         kMaxImageSide, static_cast<long long>(kMaxPixels), a.size.c_str());
            return kExitUsageOrInput;
        }
        opt.width = w;
        opt.height = h;
    }
    if (auto e = check_spp(a.spp, kMaxGridK); !e.empty()) {
        std::fprintf(stderr, "shadeval import: %s\n", e.c_str());
        return kExitUsageOrInput;
    }
    opt.samples_per_pixel = a.spp;

    const ImportResult r = import_model(a.model, a.output, opt);
    for (const auto& w : r.warnings)
        std::fprintf(stderr, "shadeval import: warning: %s: %lld: %s\n", w.id.c_str(),
                     static_cast<long long>(w.count), w.detail.c_str());
    if (!r) {
        std::fprintf(stderr, "shadeval import: %s\n", r.error.c_str());
        return kExitUsageOrInput;
    }
    if (auto e = write_import(r, a.output); !e.empty()) {
        std::fprintf(stderr, "shadeval import: %s\n", e.c_str());
        return kExitUsageOrInput;
    }
    std::fprintf(stdout,
                 "%s: wrote %s (%lld triangles in %d meshes, %d materials, %d lights, %zu named "
                 "import differences, %zu warnings)\n",
                 r.scene["name"].get<std::string>().c_str(), a.output.c_str(),
                 static_cast<long long>(r.triangles), r.objects, r.materials, r.lights,
                 r.differences.size(), r.warnings.size());
    for (const auto& d : r.differences) {
        std::string who;
        for (const auto& m : d.materials) who += (who.empty() ? "" : ", ") + ("material " + m);
        for (const auto& l : d.lights) who += (who.empty() ? "" : ", ") + ("light " + l);
        std::fprintf(stdout, "  difference %s%s%s: %s\n", d.id.c_str(), who.empty() ? "" : " ",
                     who.c_str(), d.detail.c_str());
    }
    return kExitOk;
}

}  // namespace

Command add_import_command(CLI::App& app) {
    auto args = std::make_shared<ImportArgs>();
    CLI::App* cmd = app.add_subcommand(
        "import",
        "Turn a model file (OBJ + MTL, COLLADA, or another format assimp reads) into a scene "
        "file with its meshes under meshes/ beside it (docs/import.md)");
    cmd->add_option("model", args->model, "Model file (.obj, .dae, ...)")->required();
    cmd->add_option("-o,--output", args->output, "Scene file to write (SCENE.json)")->required();
    cmd->add_option("--camera", args->camera,
                    "auto: frame the bounding sphere; from-file: the file's first camera")
        ->check(CLI::IsMember({"auto", "from-file"}))
        ->capture_default_str();
    cmd->add_option("--lights", args->lights,
                    "default: key + fill + ambient 0.1; from-file: the file's lights; none")
        ->check(CLI::IsMember({"default", "from-file", "none"}))
        ->capture_default_str();
    cmd->add_option("--size", args->size,
                    "Image size WxH (default 320x240, or the file camera's aspect ratio)");
    cmd->add_option("--spp", args->spp, "Samples per pixel, a square k*k (1, 4, 9, ...)")
        ->capture_default_str();
    return [args] { return run_import(*args); };
}

}  // namespace shadeval
