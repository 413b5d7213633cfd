// Placeholder until the Blender exporter lands (issue: Blender exporter and runner).
#include "exporters/external.h"
#include "reference/exit_codes.h"

namespace shadeval {

ExternalRender render_blender(const Scene&, const ExternalOptions&, bool physical) {
    ExternalRender r;
    r.exit_code = kExitRendererFailed;
    r.error = std::string("the ") + (physical ? "blender-physical" : "blender") +
              " renderer is not available in this build yet";
    return r;
}

std::string export_blender(const Scene&, const std::filesystem::path&) {
    return "export to blender is not available in this build yet";
}

}  // namespace shadeval
