// Stratified samples across the N camera samples of a pixel: Kensler's correlated multi-jittered
// sampling (A. Kensler, "Correlated Multi-Jittered Sampling", Pixar Technical Memo 13-01, 2013).
// The N points of one pattern lie one in each of N horizontal strata and, when N = m n (m =
// floor(sqrt N)), one in each cell of an m x n grid and each of N vertical strata; any N works.
// Each point is uniform in [0, 1)^2 over the patterns, so an estimator that uses sample s of a
// random pattern is unbiased; within a pattern the points cover the square evenly, so the
// average over a pixel's samples has a much smaller variance than with independent points
// wherever the integrand is smooth (a sphere light's disk, a quad light, pixel jitter).
#pragma once

#include <cstddef>
#include <cstdint>

#include <glm/vec2.hpp>

namespace speclink {

// A pseudo-random permutation of [0, l) chosen by p, applied to i < l (Kensler's permute).
std::uint32_t permute(std::uint32_t i, std::uint32_t l, std::uint32_t p);

// Point s (< n) of the correlated multi-jittered pattern p of n points, in [0, 1)^2.
glm::dvec2 cmj(std::uint32_t s, std::uint32_t n, std::uint32_t p);

// Where one camera sample stands in its pixel's set: sample `index` of `count`, in the pixel's
// own patterns (one per dimension: camera jitter, each light's sample, ...).
struct PixelSample {
  std::uint32_t index = 0, count = 1;
  std::uint64_t pixel_seed = 0;  // distinct per pixel and render seed
  // The 2D point of dimension `dim` for this sample.
  glm::dvec2 point(std::uint32_t dim) const;
};

// The pattern dimensions of a pixel sample: the camera jitter, the path-traced caustic's first
// direction, light li's direct sample (li = the number of lights: the environment's), and the light
// point of caustic search `slot` (light-major over the chain kinds, ChainKind::slot).
constexpr std::uint32_t kJitterDimension = 0, kPathDimension = 0xffffffffu;
// The environment's paths' first directions (its own sample is direct_dimension(lights)).
constexpr std::uint32_t kEnvironmentPathDimension = 0xfffffffeu;
constexpr std::uint32_t direct_dimension(std::size_t li) { return 1 + 2 * std::uint32_t(li); }
constexpr std::uint32_t caustic_dimension(std::size_t slot) { return 2 + 2 * std::uint32_t(slot); }

}  // namespace speclink
