// Analytic shapes with exact intersection, normal and shape operator in double (docs/method.md
// sections 2 and 4): sphere, parallelogram (quad), disk and open finite cylinder, each the image
// of a canonical local shape under an affine world_from_local transform (non-uniform scales and
// shears are exact too: a scaled sphere is an ellipsoid).
//
// Canonical local shapes (f(y) = 0 implicit form, normal along grad f):
//   kSphere    |y| = 1                                   outward normal
//   kQuad      y.z = 0, |y.x| <= 1, |y.y| <= 1            +z side
//   kDisk      y.z = 0, y.x^2 + y.y^2 <= 1                +z side
//   kCylinder  y.x^2 + y.y^2 = 1, |y.z| <= 1, no caps     outward normal
// With world x = A y + b, the world normal is along A^-T grad f and the shape operator is
// dn/dx = P A^-T H_f A^-1 P / |A^-T grad f|, P = I - n n^T (H_f the Hessian of f).
//
// A quad may carry a tangent-space normal map (geometry/normal_map.h): its texture coordinates
// are (s, t) = (a, b) of corner + a e1 + b e2, +s along e1; ns and dn_dp then follow the map
// while ng stays the plane's.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "speclink/geometry/hit_record.h"

namespace speclink {

class NormalMap;

struct Aabb {
  glm::dvec3 min{0.0}, max{0.0};
};

class AnalyticShape {
 public:
  enum class Kind : std::uint8_t { kSphere, kQuad, kDisk, kCylinder };

  // world = linear * local + offset. Throws std::invalid_argument if `linear` is singular or
  // anything is not finite.
  AnalyticShape(Kind kind, const glm::dmat3& linear, const glm::dvec3& offset);

  static AnalyticShape sphere(const glm::dvec3& centre, double radius);
  // The parallelogram corner + a e1 + b e2, a, b in [0, 1]; normal along cross(e1, e2).
  static AnalyticShape quad(const glm::dvec3& corner, const glm::dvec3& e1, const glm::dvec3& e2);
  static AnalyticShape disk(const glm::dvec3& centre, const glm::dvec3& normal, double radius);
  // Axis from centre - half_height * axis to centre + half_height * axis (axis made unit).
  static AnalyticShape cylinder(const glm::dvec3& centre, const glm::dvec3& axis, double radius,
                                double half_height);

  Kind kind() const { return kind_; }
  const glm::dmat3& linear() const { return linear_; }
  const glm::dvec3& offset() const { return offset_; }

  // This quad with a normal map (nullptr: none). Throws std::invalid_argument for other kinds.
  AnalyticShape with_normal_map(std::shared_ptr<const NormalMap> map) const;
  const std::shared_ptr<const NormalMap>& normal_map() const { return normal_map_; }

  // Nearest hit with t in (ray.tnear, ray.tfar). object/material ids are left 0.
  std::optional<HitRecord> intersect(const Ray& ray) const;
  // The nearest hit's t alone (intersect without shading).
  std::optional<double> hit_distance(const Ray& ray) const;
  // Whether any hit has t in (ray.tnear, ray.tfar).
  bool occluded(const Ray& ray) const;
  // Conservative world bounds.
  Aabb bounds() const;

  // The exact unit normal and shape operator at a point on (or near) the surface: the level-set
  // normal of f through that point. Used by intersect and by tests.
  void normal_and_shape(const glm::dvec3& p, glm::dvec3& n, glm::dmat3& dn_dp) const;
  // A hit's ng (normal_and_shape's n), ns and dn_dp at p: those of the normal map where there
  // is one, else ns = ng.
  void shade(const glm::dvec3& p, HitRecord& hit) const;

 private:
  // Roots (ascending, up to 2) of the local intersection, in ray parameter t; count returned.
  int local_roots(const Ray& ray, std::array<double, 2>& t) const;

  Kind kind_;
  glm::dmat3 linear_;         // A
  glm::dmat3 inv_linear_;     // A^-1
  glm::dmat3 normal_matrix_;  // A^-T
  glm::dmat3 world_hessian_;  // A^-T H_f A^-1
  glm::dvec3 offset_;         // b
  std::shared_ptr<const NormalMap> normal_map_;
};

}  // namespace speclink
