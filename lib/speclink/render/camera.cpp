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

CameraModel::CameraModel(const Camera& camera)
    : camera_(camera),
      forward_(glm::normalize(camera.look_at - camera.eye)),
      right_(glm::normalize(glm::cross(forward_, camera.up))),
      up_(glm::cross(right_, forward_)),
      tan_half_(std::tan(0.5 * camera.fov_deg * std::numbers::pi / 180.0)),
      aspect_(double(camera.width) / double(camera.height)),
      focal_(0.5 * camera.height / tan_half_) {}

std::optional<glm::dvec2> CameraModel::raster(const glm::dvec3& x) const {
  const glm::dvec3 v = x - camera_.eye;
  const double z = glm::dot(v, forward_);
  if (!(z > 0.0)) return std::nullopt;
  const double sx = glm::dot(v, right_) / z, sy = glm::dot(v, up_) / z;
  const double px = 0.5 * camera_.width * (sx / (tan_half_ * aspect_) + 1.0);
  const double py = 0.5 * camera_.height * (1.0 - sy / tan_half_);
  if (!(px >= 0.0 && px < camera_.width && py >= 0.0 && py < camera_.height)) return std::nullopt;
  return glm::dvec2(px, py);
}

double CameraModel::pixel_density(const glm::dvec3& x, double cos_x) const {
  const glm::dvec3 v = x - camera_.eye;
  const double d2 = glm::dot(v, v);
  const double cos_t = glm::dot(v, forward_) / std::sqrt(d2);
  return focal_ * focal_ * cos_x / (d2 * cos_t * cos_t * cos_t);
}

}  // namespace speclink
