// The two specular events, written once over plain vectors (glm::dvec3, double) and dual ones
// (connect/dual.h: with their Jacobian), shared by the tracer and the solver's local model:
// reflection, and refraction by Snell's law in vector form.
#pragma once

#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "speclink/connect/dual.h"

namespace speclink {

template <typename V>
struct ScalarOf;
template <>
struct ScalarOf<glm::dvec3> {
  using type = double;
};
template <>
struct ScalarOf<DualVec3> {
  using type = Dual;
};
template <typename V>
using Scalar = typename ScalarOf<V>::type;

inline double value(double s) { return s; }
inline double value(const Dual& s) { return s.v; }
inline const glm::dvec3& value(const glm::dvec3& v) { return v; }
inline const glm::dvec3& value(const DualVec3& v) { return v.v; }

// v reflected about the unit normal n (either side).
template <typename V>
V reflect(const V& v, const V& n) {
  return v - (Scalar<V>(2.0) * dot(v, n)) * n;
}

// v (unit) refracted through the unit normal nf facing it, c = -v.nf > 0, with eta = n1 / n2:
// eta v + (eta c - sqrt(k)) nf. k = 1 - eta^2 (1 - c^2) must be positive (k <= 0 is total
// internal reflection).
template <typename S>
S refraction_k(const S& c, double eta) {
  return S(1.0) - S(eta * eta) * (S(1.0) - c * c);
}
template <typename V>
V refract(const V& v, const V& nf, const Scalar<V>& c, const Scalar<V>& k, double eta) {
  using std::sqrt;
  using S = Scalar<V>;
  return S(eta) * v + (S(eta) * c - sqrt(k)) * nf;
}

}  // namespace speclink
