// Error statistics for estimated normals and curvatures against ground truth.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

namespace speclink {

// Angle between two directions ignoring orientation, in degrees, in [0, 90]. Computed as
// atan2(|a x b|, |a . b|), accurate for tiny angles (acos is not). NaN input gives 90.
double unoriented_angle_deg(const glm::dvec3& a, const glm::dvec3& b);

struct ErrorStats {
  std::size_t count = 0;    // samples with a valid estimate
  std::size_t invalid = 0;  // samples without one (left out of the statistics)
  double rms = 0, p95 = 0, max = 0, mean = 0;
};

// Statistics of per-sample errors; entries with valid[i] == 0 are counted as invalid. An empty
// `valid` means all valid. p95 is the nearest-rank 95th percentile.
ErrorStats error_stats(std::span<const double> errors, std::span<const std::uint8_t> valid = {});

}  // namespace speclink
