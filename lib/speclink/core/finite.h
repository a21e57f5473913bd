// Finiteness of glm vectors (every component neither inf nor NaN): input checks at boundaries.
#pragma once

#include <cmath>

#include <glm/vec3.hpp>

namespace speclink {

inline bool finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

}  // namespace speclink
