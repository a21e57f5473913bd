#include "speclink/render/sampling.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>

#include "speclink/core/frame.h"

namespace speclink {
namespace {
constexpr double kPi = std::numbers::pi;
}  // namespace

glm::dvec2 uniform2(Rng& rng) {
  const double u1 = rng.uniform();
  return {u1, rng.uniform()};
}

glm::dvec3 cosine_direction(const glm::dvec3& n, const glm::dvec2& u) {
  const double a = 2.0 * u.x - 1.0, b = 2.0 * u.y - 1.0;
  double r = 0.0, phi = 0.0;
  if (a * a > b * b) {
    r = a;
    phi = 0.25 * kPi * (b / a);
  } else if (b != 0.0) {
    r = b;
    phi = 0.5 * kPi - 0.25 * kPi * (a / b);
  }
  glm::dvec3 b1, b2;
  orthonormal_basis(n, b1, b2);
  return glm::normalize(r * std::cos(phi) * b1 + r * std::sin(phi) * b2 +
                        std::sqrt(std::max(0.0, 1.0 - r * r)) * n);
}

glm::dvec3 cosine_direction(const glm::dvec3& n, Rng& rng) {
  return cosine_direction(n, uniform2(rng));
}

glm::dvec3 uniform_sphere(const glm::dvec2& u) {
  const double z = 1.0 - 2.0 * u.x, phi = 2.0 * kPi * u.y;
  const double rxy = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {rxy * std::cos(phi), rxy * std::sin(phi), z};
}

glm::dvec3 uniform_cone(const glm::dvec3& w, double cos_max, const glm::dvec2& u) {
  const double cos_t = 1.0 - u.x * (1.0 - cos_max);
  const double sin_t = std::sqrt(std::max(0.0, 1.0 - cos_t * cos_t));
  const double phi = 2.0 * kPi * u.y;
  glm::dvec3 b1, b2;
  orthonormal_basis(w, b1, b2);
  return glm::normalize(cos_t * w + sin_t * (std::cos(phi) * b1 + std::sin(phi) * b2));
}

}  // namespace speclink
