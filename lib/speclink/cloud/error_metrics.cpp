#include "speclink/cloud/error_metrics.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <glm/geometric.hpp>

namespace speclink {

double unoriented_angle_deg(const glm::dvec3& a, const glm::dvec3& b) {
  const double s = glm::length(glm::cross(a, b)), c = std::abs(glm::dot(a, b));
  if (!std::isfinite(s) || !std::isfinite(c)) return 90.0;
  return std::atan2(s, c) * (180.0 / std::numbers::pi);
}

ErrorStats error_stats(std::span<const double> errors, std::span<const std::uint8_t> valid) {
  if (!valid.empty() && valid.size() != errors.size())
    throw std::invalid_argument("error_stats: valid has a different size");
  ErrorStats s;
  std::vector<double> e;
  e.reserve(errors.size());
  double sum = 0, sum2 = 0;
  for (std::size_t i = 0; i < errors.size(); ++i) {
    if ((!valid.empty() && !valid[i]) || !std::isfinite(errors[i])) {
      ++s.invalid;
      continue;
    }
    const double x = std::abs(errors[i]);
    e.push_back(x);
    sum += x;
    sum2 += x * x;
  }
  s.count = e.size();
  if (e.empty()) return s;
  s.mean = sum / double(e.size());
  s.rms = std::sqrt(sum2 / double(e.size()));
  const std::size_t rank =
      std::min(e.size() - 1, std::size_t(std::ceil(0.95 * double(e.size()))) - 1);
  std::nth_element(e.begin(), e.begin() + rank, e.end());
  s.p95 = e[rank];
  s.max = *std::max_element(e.begin(), e.end());
  return s;
}

}  // namespace speclink
