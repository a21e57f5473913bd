// The specular events of connect/optics.h: the law of reflection, Snell's law (coplanar, eta
// sin(theta_i) = sin(theta_t)), unit outputs, and the dual versions' Jacobians against central
// differences of the plain ones.
#include "speclink/connect/optics.h"

#include <cmath>

#include <gtest/gtest.h>

#include "speclink/core/rng.h"

namespace speclink {
namespace {

glm::dvec3 random_unit(Rng& rng) {
  const double z = 2.0 * rng.uniform() - 1.0, phi = 6.283185307179586 * rng.uniform();
  const double r = std::sqrt(1.0 - z * z);
  return {r * std::cos(phi), r * std::sin(phi), z};
}

// A unit normal and a unit direction arriving against it (c = -v.n > 0.05).
void incidence(Rng& rng, glm::dvec3& v, glm::dvec3& n) {
  n = random_unit(rng);
  do v = random_unit(rng);
  while (!(-glm::dot(v, n) > 0.05));
}

TEST(Optics, ReflectionKeepsTheAngleAndThePlane) {
  Rng rng(1);
  for (int i = 0; i < 200; ++i) {
    glm::dvec3 v, n;
    incidence(rng, v, n);
    const glm::dvec3 r = reflect(v, n);
    EXPECT_NEAR(glm::length(r), 1.0, 1e-14);
    EXPECT_NEAR(glm::dot(r, n), -glm::dot(v, n), 1e-14);
    EXPECT_NEAR(glm::dot(glm::cross(v, n), r), 0.0, 1e-14);
  }
}

TEST(Optics, RefractionObeysSnellsLaw) {
  Rng rng(2);
  int refracted = 0, total = 0;
  for (const double eta : {1.0 / 1.5, 1.5, 1.0 / 2.4}) {
    for (int i = 0; i < 200; ++i) {
      glm::dvec3 v, n;
      incidence(rng, v, n);
      const double c = -glm::dot(v, n);
      const double k = refraction_k(c, eta);
      if (k <= 0.0) {
        ++total;
        EXPECT_GT(eta * std::sqrt(1.0 - c * c), 1.0);  // beyond the critical angle
        continue;
      }
      ++refracted;
      const glm::dvec3 t = refract(v, n, c, k, eta);
      EXPECT_NEAR(glm::length(t), 1.0, 1e-14);
      EXPECT_LT(glm::dot(t, n), 0.0);  // through the surface
      const double sin_i = glm::length(glm::cross(v, n)), sin_t = glm::length(glm::cross(t, n));
      EXPECT_NEAR(eta * sin_i, sin_t, 1e-13);
      EXPECT_NEAR(glm::dot(glm::cross(v, n), t), 0.0, 1e-14);
    }
  }
  EXPECT_GT(refracted, 400);
  EXPECT_GT(total, 20);  // eta 1.5: total internal reflection past 41.8 degrees
}

// The dual versions carry d/dp of a direction v(p) and a normal n(p) through both events.
TEST(Optics, DualJacobiansMatchCentralDifferences) {
  Rng rng(3);
  for (int i = 0; i < 100; ++i) {
    glm::dvec3 v0, n0;
    incidence(rng, v0, n0);
    const glm::dvec3 dv[2] = {0.3 * random_unit(rng), 0.3 * random_unit(rng)};
    const glm::dvec3 dn[2] = {0.3 * random_unit(rng), 0.3 * random_unit(rng)};
    const auto plain = [&](double p0, double p1, bool refraction) {
      const glm::dvec3 v = glm::normalize(v0 + p0 * dv[0] + p1 * dv[1]);
      const glm::dvec3 n = glm::normalize(n0 + p0 * dn[0] + p1 * dn[1]);
      if (!refraction) return reflect(v, n);
      const double c = -glm::dot(v, n);
      return refract(v, n, c, refraction_k(c, 1.0 / 1.5), 1.0 / 1.5);
    };
    const DualVec3 v = normalize(DualVec3(v0, dv[0], dv[1]));
    const DualVec3 n = normalize(DualVec3(n0, dn[0], dn[1]));
    const Dual c = -dot(v, n);
    const DualVec3 duals[2] = {reflect(v, n),
                               refract(v, n, c, refraction_k(c, 1.0 / 1.5), 1.0 / 1.5)};
    for (const bool refraction : {false, true}) {
      const DualVec3& d = duals[refraction ? 1 : 0];
      EXPECT_LT(glm::length(d.v - plain(0, 0, refraction)), 1e-15);
      const double h = 1e-6;
      const glm::dvec3 fd0 = (plain(h, 0, refraction) - plain(-h, 0, refraction)) / (2.0 * h);
      const glm::dvec3 fd1 = (plain(0, h, refraction) - plain(0, -h, refraction)) / (2.0 * h);
      EXPECT_LT(glm::length(d.d0 - fd0), 1e-7 * (1.0 + glm::length(fd0)));
      EXPECT_LT(glm::length(d.d1 - fd1), 1e-7 * (1.0 + glm::length(fd1)));
    }
  }
}

}  // namespace
}  // namespace speclink
