#include "speclink/render/camera.h"

#include <cmath>
#include <limits>
#include <numbers>

#include <glm/geometric.hpp>

namespace speclink {

Ray camera_ray(const Camera& camera, double px, double py) {
  const glm::dvec3 f = glm::normalize(camera.look_at - camera.eye);
  const glm::dvec3 r = glm::normalize(glm::cross(f, camera.up));
  const glm::dvec3 u = glm::cross(r, f);
  const double tan_half = std::tan(0.5 * camera.fov_deg * std::numbers::pi / 180.0);
  const double aspect = double(camera.width) / double(camera.height);
  const double sx = (2.0 * px / camera.width - 1.0) * tan_half * aspect;
  const double sy = (1.0 - 2.0 * py / camera.height) * tan_half;
  return Ray{camera.eye, glm::normalize(f + sx * r + sy * u), 0.0,
             std::numeric_limits<double>::infinity()};
}

}  // namespace speclink
