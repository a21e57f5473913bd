// Helpers shared by the benchmark programs.
#pragma once

#include <random>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace speclink::bench {

// A uniformly distributed unit vector (a normalized Gaussian triple; near-zero draws rejected).
inline glm::dvec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  glm::dvec3 v;
  do v = {g(rng), g(rng), g(rng)};
  while (glm::length(v) < 1e-6);
  return glm::normalize(v);
}

}  // namespace speclink::bench
