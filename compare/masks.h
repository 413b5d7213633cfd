// Interior and edge pixels, exactly the spec's rule ("Interior and edge pixels"): a pixel
// is an edge pixel when it lies on the image border, when any pixel of its 3x3 neighbourhood
// differs from it in object, flat-mesh triangle or occlusion bits, or (k > 1) when its own
// samples disagree. Built from the reference's aux image (OUT.aux.exr or an AuxImage).
#pragma once

#include <filesystem>
#include <string>

#include "compare/metrics.h"
#include "core/image.h"

namespace shadeval {

struct EdgeMasks {
    int width = 0, height = 0;
    Mask interior, edge;  // complementary
};

EdgeMasks edge_masks(const AuxImage& reference);

// Reads OUT.aux.exr (channels looked up by name: id, face, shadow0..., mixed).
// Returns an error message, or "" and fills `out`.
std::string read_edge_masks(const std::filesystem::path& aux_exr, EdgeMasks& out);

}  // namespace shadeval
