// The renderers shadeval knows, as one enum: every switch over them is checked by the
// compiler (-Wswitch is an error), so adding a renderer is a compile-guided edit. Their
// names are the command line's and report.json's.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace shadeval {

enum class RendererId { Reference, Povray, Blender, BlenderPhysical };

inline constexpr std::array<RendererId, 4> kAllRenderers = {
    RendererId::Reference, RendererId::Povray, RendererId::Blender, RendererId::BlenderPhysical};

constexpr std::string_view renderer_name(RendererId id) {
    switch (id) {
        case RendererId::Reference:
            return "reference";
        case RendererId::Povray:
            return "povray";
        case RendererId::Blender:
            return "blender";
        case RendererId::BlenderPhysical:
            return "blender-physical";
    }
    return "?";
}

constexpr std::optional<RendererId> parse_renderer(std::string_view name) {
    for (RendererId id : kAllRenderers)
        if (renderer_name(id) == name) return id;
    return std::nullopt;
}

// Everything but the reference runs an outside program.
constexpr bool is_external(RendererId id) {
    return id != RendererId::Reference;
}
// Both Blender modes run the same program (--blender).
constexpr bool runs_blender(RendererId id) {
    return id == RendererId::Blender || id == RendererId::BlenderPhysical;
}

// The names, in kAllRenderers order (for option checks and help text).
inline std::vector<std::string> renderer_names(bool external_only = false) {
    std::vector<std::string> out;
    for (RendererId id : kAllRenderers)
        if (!external_only || is_external(id)) out.emplace_back(renderer_name(id));
    return out;
}

}  // namespace shadeval
