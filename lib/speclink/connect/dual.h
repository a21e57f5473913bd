// Forward-mode derivatives with respect to two parameters (the polar angles of the initial
// direction, docs/method.md section 1.3): a value and its 1x2 gradient, and 3-vectors of them (a
// value and its 3x2 Jacobian). The specular tracer is written once over these types; every backend
// only supplies t, the hit point, the normal and dn/dx (geometry/hit_record.h).
#pragma once

#include <cmath>

#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace speclink {

struct Dual {
  double v = 0.0;
  glm::dvec2 d{0.0};

  constexpr Dual() = default;
  constexpr Dual(double value) : v(value) {}  // NOLINT: constants promote implicitly
  constexpr Dual(double value, glm::dvec2 grad) : v(value), d(grad) {}
};

inline Dual operator+(Dual a, Dual b) { return {a.v + b.v, a.d + b.d}; }
inline Dual operator-(Dual a, Dual b) { return {a.v - b.v, a.d - b.d}; }
inline Dual operator-(Dual a) { return {-a.v, -a.d}; }
inline Dual operator*(Dual a, Dual b) { return {a.v * b.v, a.d * b.v + b.d * a.v}; }
inline Dual operator/(Dual a, Dual b) {
  const double inv = 1.0 / b.v;
  return {a.v * inv, (a.d - b.d * (a.v * inv)) * inv};
}
inline Dual sqrt(Dual a) {
  const double s = std::sqrt(a.v);
  return {s, a.d * (0.5 / s)};
}

// A 3-vector with its Jacobian: x, y, z each carry their gradient.
struct DualVec3 {
  glm::dvec3 v{0.0};
  glm::dvec3 d0{0.0}, d1{0.0};  // columns of the 3x2 Jacobian

  DualVec3() = default;
  DualVec3(const glm::dvec3& value) : v(value) {}  // NOLINT: constants promote implicitly
  DualVec3(const glm::dvec3& value, const glm::dvec3& j0, const glm::dvec3& j1)
      : v(value), d0(j0), d1(j1) {}
};

inline DualVec3 operator+(const DualVec3& a, const DualVec3& b) {
  return {a.v + b.v, a.d0 + b.d0, a.d1 + b.d1};
}
inline DualVec3 operator-(const DualVec3& a, const DualVec3& b) {
  return {a.v - b.v, a.d0 - b.d0, a.d1 - b.d1};
}
inline DualVec3 operator-(const DualVec3& a) { return {-a.v, -a.d0, -a.d1}; }
inline DualVec3 operator*(Dual s, const DualVec3& a) {
  return {s.v * a.v, s.v * a.d0 + s.d.x * a.v, s.v * a.d1 + s.d.y * a.v};
}
inline DualVec3 operator*(const DualVec3& a, Dual s) { return s * a; }
inline Dual dot(const DualVec3& a, const DualVec3& b) {
  return {glm::dot(a.v, b.v),
          {glm::dot(a.d0, b.v) + glm::dot(a.v, b.d0), glm::dot(a.d1, b.v) + glm::dot(a.v, b.d1)}};
}
// A constant matrix applied to a dual vector (the shape operator to dx: dn = (dn/dx) dx).
inline DualVec3 operator*(const glm::dmat3& m, const DualVec3& a) {
  return {m * a.v, m * a.d0, m * a.d1};
}
inline DualVec3 normalize(const DualVec3& a) { return (Dual(1.0) / sqrt(dot(a, a))) * a; }

}  // namespace speclink
