// Helpers shared by the geometry tests.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

namespace speclink::test {

class Rng {
 public:
  explicit Rng(std::uint32_t seed) : gen_(seed) {}
  double uniform(double lo = 0.0, double hi = 1.0) {
    return std::uniform_real_distribution<double>(lo, hi)(gen_);
  }
  glm::dvec3 unit() {
    std::normal_distribution<double> g;
    glm::dvec3 v;
    do v = {g(gen_), g(gen_), g(gen_)};
    while (glm::length(v) < 1e-6);
    return glm::normalize(v);
  }
  glm::dvec3 box(double h) { return {uniform(-h, h), uniform(-h, h), uniform(-h, h)}; }
  std::uint32_t index(std::uint32_t n) {
    return std::uniform_int_distribution<std::uint32_t>(0, n - 1)(gen_);
  }

 private:
  std::mt19937 gen_;
};

inline double max_abs(const glm::dmat3& m) {
  double r = 0.0;
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k) r = std::max(r, std::abs(m[c][k]));
  return r;
}

// A unit vector orthogonal to n.
inline glm::dvec3 tangent_of(const glm::dvec3& n, const glm::dvec3& hint) {
  glm::dvec3 t = hint - n * glm::dot(hint, n);
  if (glm::length(t) < 1e-6)
    t = glm::cross(n, std::abs(n.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0));
  return glm::normalize(t);
}

}  // namespace speclink::test
