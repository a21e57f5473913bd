// The pinhole camera of a scene (geometry/world.h's Camera) as the renderer uses it: primary
// rays through image positions, and back from a point of the scene to the pixel that sees it
// (light tracing splats there).
#pragma once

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
