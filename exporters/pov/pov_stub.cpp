// Placeholder until the POV-Ray exporter lands (issue: POV-Ray exporter and runner).
#include "exporters/external.h"
#include "reference/exit_codes.h"

namespace shadeval {

ExternalRender render_povray(const Scene&, const ExternalOptions&) {
    ExternalRender r;
    r.exit_code = kExitRendererFailed;
    r.error = "the povray renderer is not available in this build yet";
    return r;
}

std::string export_povray(const Scene&, const std::filesystem::path&) {
    return "export to povray is not available in this build yet";
}

}  // namespace shadeval
