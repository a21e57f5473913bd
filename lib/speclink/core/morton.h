// Morton (Z-curve) order of 3D points: nearby points get nearby positions, so that queries
// and builds walking the points in this order touch the same memory.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

namespace speclink {

// Spreads the low 21 bits of x to every third bit.
constexpr std::uint64_t spread3(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

// Indices of `points` sorted by the Morton code of their cell in a 2^21 grid over their
// bounding cube, ties by index: deterministic for any thread count.
std::vector<std::uint32_t> morton_order(std::span<const glm::dvec3> points);

}  // namespace speclink
