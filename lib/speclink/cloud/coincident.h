// Points that share a position (equal coordinates, -0 = +0): Kinect drivers store empty pixels
// as 0,0,0, merges repeat points, and a neighbourhood of k points among copies spans fewer than
// k positions. Estimators and the orientation work on the distinct positions and give every copy
// its position's result.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

namespace speclink {

struct Coincident {
  // One entry per distinct position: the index of its first point, ascending.
  std::vector<std::uint32_t> first;
  // point -> its position's entry in `first`; empty when every point has its own position.
  std::vector<std::uint32_t> position_of;
  std::size_t largest = 1;             // most points at one position
  std::uint32_t largest_position = 0;  // that position's entry in `first`

  bool all_distinct() const { return position_of.empty(); }
  std::size_t positions() const { return first.size(); }
  // Points that repeat an earlier point's position.
  std::size_t repeats(std::size_t points) const { return points - first.size(); }
};

// O(n) (one hash table pass). Throws std::invalid_argument for more than 2^32 - 1 points.
Coincident find_coincident(std::span<const glm::dvec3> positions);

}  // namespace speclink
