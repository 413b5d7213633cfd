// The scene model's computed members: the camera's basis, which the renderer, the exporters
// and the checks on a scene all take from here.
#include "scene/scene.h"

#include <glm/geometric.hpp>

namespace shadeval {

dvec3 Camera::forward() const {
    return glm::normalize(look_at - position);
}
dvec3 Camera::right() const {
    return glm::normalize(glm::cross(forward(), up));
}
dvec3 Camera::true_up() const {
    return glm::cross(right(), forward());
}

}  // namespace shadeval
