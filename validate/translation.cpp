#include "validate/translation.h"

#include "exporters/blender/blender_export.h"
#include "exporters/pov/pov_writer.h"

namespace shadeval {

nlohmann::json translation_record(RendererId renderer, const Scene& scene) {
    switch (renderer) {
        case RendererId::Povray:
            return pov::translation(scene);
        case RendererId::Blender:
            return blender::translation(scene, false);
        case RendererId::BlenderPhysical:
            return blender::translation(scene, true);
        case RendererId::Reference:
            return nullptr;
    }
    return nullptr;
}

}  // namespace shadeval
