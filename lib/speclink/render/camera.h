// The pinhole camera of a scene (geometry/world.h's Camera) as the renderer uses it: primary
// rays through image positions, and back from a point of the scene to the pixel that sees it
// (light tracing splats there).
#pragma once

#include <algorithm>
#include <cstdint>
#include <optional>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "speclink/geometry/hit_record.h"
#include "speclink/geometry/world.h"

namespace speclink {

// The primary ray through image position (px, py) in pixels (0..width, 0..height, y down).
Ray camera_ray(const Camera& camera, double px, double py);

class CameraModel {
 public:
  explicit CameraModel(const Camera& camera);

  const Camera& camera() const { return camera_; }
  const glm::dvec3& eye() const { return camera_.eye; }
  // Where x appears in the image (pixels, as camera_ray's px, py), or nullopt if it lies behind
  // the camera or outside the image.
  std::optional<glm::dvec2> raster(const glm::dvec3& x) const;
  // The row-major index of the pixel at raster position px (as raster() gives it).
  std::uint32_t pixel_index(const glm::dvec2& px) const {
    const int ix = std::clamp(int(px.x), 0, camera_.width - 1);
    const int iy = std::clamp(int(px.y), 0, camera_.height - 1);
    return std::uint32_t(iy) * std::uint32_t(camera_.width) + std::uint32_t(ix);
  }
  double focal() const { return focal_; }  // the focal length in pixels
  // |du/dA|: image area (pixels^2) per unit area of a surface at x whose normal makes cosine
  // cos_x with the direction to the eye, f^2 cos_x / (d^2 cos^3 theta), theta the angle off the
  // view axis and f the focal length in pixels. A pixel's value is the integral of the radiance
  // over its area (one pixel^2), so light tracing weighs what reaches x by it.
  double pixel_density(const glm::dvec3& x, double cos_x) const;

 private:
  Camera camera_;
  glm::dvec3 forward_, right_, up_;
  double tan_half_, aspect_, focal_;
};

}  // namespace speclink
