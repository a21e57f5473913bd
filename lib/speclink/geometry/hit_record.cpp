#include "speclink/geometry/hit_record.h"

#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

namespace speclink {

bool within_coordinate_range(const glm::dvec3& p) {
  return std::abs(p.x) <= kMaxCoordinate && std::abs(p.y) <= kMaxCoordinate &&
         std::abs(p.z) <= kMaxCoordinate;
}

bool traceable(const Ray& ray) {
  const glm::dvec3& d = ray.dir;
  return within_coordinate_range(ray.origin) && within_coordinate_range(d) &&
         (d.x != 0.0 || d.y != 0.0 || d.z != 0.0) && !std::isnan(ray.tnear) &&
         !std::isnan(ray.tfar);
}

glm::dmat3 tangent_shape_operator(const glm::dmat3& jacobian, double len, const glm::dvec3& n,
                                  const glm::dvec3& ng) {
  const glm::dmat3 left = glm::dmat3(1.0) - glm::outerProduct(n, n);
  double c = glm::dot(ng, n);
  // ng and n nearly orthogonal cannot happen for sane data; fall back to the plain projection.
  const glm::dvec3 axis = std::abs(c) > 1e-6 ? ng / c : n;
  const glm::dmat3 right = glm::dmat3(1.0) - glm::outerProduct(n, axis);
  return left * jacobian * right * (1.0 / len);
}

}  // namespace speclink
