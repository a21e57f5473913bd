#include "speclink/geometry/analytic.h"
#include "speclink/core/finite.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/matrix.hpp>

#include "speclink/geometry/normal_map.h"

namespace speclink {
namespace {

// Frame (u, v, w) with w = unit(n).
void orthonormal_frame(const glm::dvec3& n, glm::dvec3& u, glm::dvec3& v, glm::dvec3& w) {
  w = glm::normalize(n);
  const glm::dvec3 a = std::abs(w.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
  u = glm::normalize(glm::cross(a, w));
  v = glm::cross(w, u);
}

// Real roots of a t^2 + 2 bh t + c = 0 in ascending order (numerically stable form).
int solve_quadratic(double a, double bh, double c, std::array<double, 2>& t) {
  if (a <= 0.0) return 0;  // a = |e|^2 >= 0; 0: the ray is parallel (no proper intersection)
  const double disc = bh * bh - a * c;
  if (disc < 0.0) return 0;
  const double q = -(bh + std::copysign(std::sqrt(disc), bh));
  if (q == 0.0) {  // bh == 0 and disc == 0: c == 0, tangent at the origin
    t[0] = 0.0;
    return 1;
  }
  double t0 = q / a, t1 = c / q;
  if (t0 > t1) std::swap(t0, t1);
  t[0] = t0;
  t[1] = t1;
  return 2;
}

}  // namespace

AnalyticShape::AnalyticShape(Kind kind, const glm::dmat3& linear, const glm::dvec3& offset)
    : kind_(kind), linear_(linear), offset_(offset) {
  const double det = glm::determinant(linear);
  if (!std::isfinite(det) || det == 0.0 || !finite(offset) || !finite(linear[0]) ||
      !finite(linear[1]) || !finite(linear[2]))
    throw std::invalid_argument("AnalyticShape: singular or non-finite transform");
  inv_linear_ = glm::inverse(linear);
  normal_matrix_ = glm::transpose(inv_linear_);
  // A^-T H_f A^-1, constant for every kind (f is at most quadratic).
  glm::dmat3 hess(0.0);
  if (kind_ == Kind::kSphere) hess = glm::dmat3(2.0);
  if (kind_ == Kind::kCylinder) hess[0][0] = hess[1][1] = 2.0;
  world_hessian_ = normal_matrix_ * hess * inv_linear_;
}

AnalyticShape AnalyticShape::sphere(const glm::dvec3& centre, double radius) {
  return AnalyticShape(Kind::kSphere, glm::dmat3(radius), centre);
}

AnalyticShape AnalyticShape::quad(const glm::dvec3& corner, const glm::dvec3& e1,
                                  const glm::dvec3& e2) {
  const glm::dvec3 c = glm::cross(e1, e2);
  const double len = glm::length(c);
  // The third column only fixes the normal direction; any length works, use a comparable one.
  const glm::dvec3 w = len > 0.0 ? c / std::sqrt(len) : glm::dvec3(0.0);
  return AnalyticShape(Kind::kQuad, glm::dmat3(0.5 * e1, 0.5 * e2, w), corner + 0.5 * (e1 + e2));
}

AnalyticShape AnalyticShape::disk(const glm::dvec3& centre, const glm::dvec3& normal,
                                  double radius) {
  glm::dvec3 u, v, w;
  orthonormal_frame(normal, u, v, w);
  return AnalyticShape(Kind::kDisk, glm::dmat3(radius * u, radius * v, radius * w), centre);
}

AnalyticShape AnalyticShape::cylinder(const glm::dvec3& centre, const glm::dvec3& axis,
                                      double radius, double half_height) {
  glm::dvec3 u, v, w;
  orthonormal_frame(axis, u, v, w);
  return AnalyticShape(Kind::kCylinder, glm::dmat3(radius * u, radius * v, half_height * w),
                       centre);
}

int AnalyticShape::local_roots(const Ray& ray, std::array<double, 2>& t) const {
  const glm::dvec3 y0 = inv_linear_ * (ray.origin - offset_);
  const glm::dvec3 e = inv_linear_ * ray.dir;
  switch (kind_) {
    case Kind::kSphere:
      return solve_quadratic(glm::dot(e, e), glm::dot(y0, e), glm::dot(y0, y0) - 1.0, t);
    case Kind::kCylinder:
      return solve_quadratic(e.x * e.x + e.y * e.y, y0.x * e.x + y0.y * e.y,
                             y0.x * y0.x + y0.y * y0.y - 1.0, t);
    case Kind::kQuad:
    case Kind::kDisk:
      if (e.z == 0.0) return 0;  // parallel to the plane
      t[0] = -y0.z / e.z;
      return std::isfinite(t[0]) ? 1 : 0;
  }
  return 0;
}

std::optional<double> AnalyticShape::hit_distance(const Ray& ray) const {
  std::array<double, 2> roots{};
  const int count = local_roots(ray, roots);
  const glm::dvec3 y0 = inv_linear_ * (ray.origin - offset_);
  const glm::dvec3 e = inv_linear_ * ray.dir;
  for (int i = 0; i < count; ++i) {
    const double t = roots[i];
    if (!(t > ray.tnear && t < ray.tfar)) continue;
    const glm::dvec3 y = y0 + t * e;
    bool inside = true;
    switch (kind_) {
      case Kind::kSphere:
        break;
      case Kind::kCylinder:
        inside = std::abs(y.z) <= 1.0;
        break;
      case Kind::kQuad:
        inside = std::abs(y.x) <= 1.0 && std::abs(y.y) <= 1.0;
        break;
      case Kind::kDisk:
        inside = y.x * y.x + y.y * y.y <= 1.0;
        break;
    }
    if (inside) return t;
  }
  return std::nullopt;
}

std::optional<HitRecord> AnalyticShape::intersect(const Ray& ray) const {
  const std::optional<double> t = hit_distance(ray);
  if (!t) return std::nullopt;
  HitRecord hit;
  hit.t = *t;
  hit.p = ray.origin + *t * ray.dir;
  shade(hit.p, hit);
  return hit;
}

bool AnalyticShape::occluded(const Ray& ray) const { return hit_distance(ray).has_value(); }

void AnalyticShape::normal_and_shape(const glm::dvec3& p, glm::dvec3& n, glm::dmat3& dn_dp) const {
  const glm::dvec3 y = inv_linear_ * (p - offset_);
  glm::dvec3 grad(0.0, 0.0, 1.0);
  switch (kind_) {
    case Kind::kSphere:
      grad = 2.0 * y;
      break;
    case Kind::kCylinder:
      grad = {2.0 * y.x, 2.0 * y.y, 0.0};
      break;
    case Kind::kQuad:
    case Kind::kDisk:
      break;
  }
  const glm::dvec3 big_n = normal_matrix_ * grad;
  const double len = glm::length(big_n);
  if (!(len > 0.0)) {  // the centre of a sphere or the axis of a cylinder: no normal
    n = glm::dvec3(0.0);
    dn_dp = glm::dmat3(0.0);
    return;
  }
  n = big_n / len;
  if (kind_ == Kind::kQuad || kind_ == Kind::kDisk) {
    dn_dp = glm::dmat3(0.0);
    return;
  }
  // P H P / len with P = I - n n^T, expanded: H - n (n^T H) - (H n) n^T + (n^T H n) n n^T.
  const glm::dmat3& h = world_hessian_;  // symmetric
  const glm::dvec3 hn = h * n;
  const double nhn = glm::dot(n, hn);
  const double inv = 1.0 / len;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      dn_dp[c][r] = (h[c][r] - n[r] * hn[c] - hn[r] * n[c] + nhn * n[r] * n[c]) * inv;
}

AnalyticShape AnalyticShape::with_normal_map(std::shared_ptr<const NormalMap> map) const {
  if (map && kind_ != Kind::kQuad)
    throw std::invalid_argument("AnalyticShape: normal maps apply to quads only");
  AnalyticShape out = *this;
  out.normal_map_ = std::move(map);
  return out;
}

void AnalyticShape::shade(const glm::dvec3& p, HitRecord& hit) const {
  normal_and_shape(p, hit.ng, hit.dn_dp);
  hit.ns = hit.ng;
  if (!normal_map_ || hit.ng == glm::dvec3(0.0)) return;
  // Surface parameters (a, b) = the local (y.x, y.y), in [-1, 1]; (s, t) = ((a + 1) / 2,
  // (b + 1) / 2). The frame is constant over the plane.
  const glm::dvec3 y = inv_linear_ * (p - offset_);
  TangentFrame frame;
  frame.normal[0] = hit.ng;
  frame.normal[1] = frame.normal[2] = glm::dvec3(0.0);
  frame.tangent[0] = linear_[0];
  frame.tangent[1] = frame.tangent[2] = glm::dvec3(0.0);
  frame.handedness = glm::dot(glm::cross(hit.ng, linear_[0]), linear_[1]) < 0.0 ? -1.0 : 1.0;
  frame.st[0] = {0.5 * (y.x + 1.0), 0.5 * (y.y + 1.0)};
  frame.st[1] = {0.5, 0.0};
  frame.st[2] = {0.0, 0.5};
  glm::dvec3 n[3];
  if (!map_normal(*normal_map_, frame, n)) return;
  // da/dx and db/dx are the first two rows of A^-1 (columns of A^-T); exact on the plane.
  const glm::dmat3 jacobian =
      glm::outerProduct(n[1], normal_matrix_[0]) + glm::outerProduct(n[2], normal_matrix_[1]);
  hit.ns = n[0];
  hit.dn_dp = tangent_shape_operator(jacobian, 1.0, hit.ns, hit.ng);
}

Aabb AnalyticShape::bounds() const {
  const double zext = (kind_ == Kind::kQuad || kind_ == Kind::kDisk) ? 0.0 : 1.0;
  // |A| applied to the local half-extents gives the exact box of the transformed local box.
  glm::dvec3 half(0.0);
  for (int r = 0; r < 3; ++r)
    half[r] = std::abs(linear_[0][r]) + std::abs(linear_[1][r]) + zext * std::abs(linear_[2][r]);
  const double pad =
      1e-9 * (std::max({half.x, half.y, half.z}) +
              std::max({std::abs(offset_.x), std::abs(offset_.y), std::abs(offset_.z)}));
  return {offset_ - half - pad, offset_ + half + pad};
}

}  // namespace speclink
