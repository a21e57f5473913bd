// An orthonormal frame around a unit vector, shared by the solver (direction frames, the local
// model's tangent charts) and the renderer (shading frames).
#pragma once

#include <cmath>

#include <glm/vec3.hpp>

namespace speclink {

// An orthonormal frame (w, b1, b2) around unit w (Duff et al. 2017, branchless).
inline void orthonormal_basis(const glm::dvec3& w, glm::dvec3& b1, glm::dvec3& b2) {
  const double sign = std::copysign(1.0, w.z);
  const double a = -1.0 / (sign + w.z);
  const double b = w.x * w.y * a;
  b1 = {1.0 + sign * w.x * w.x * a, sign * b, -sign * w.x};
  b2 = {b, sign + w.y * w.y * a, -w.y};
}

}  // namespace speclink
