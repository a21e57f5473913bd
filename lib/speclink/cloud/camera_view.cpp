#include "speclink/cloud/camera_view.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <glm/geometric.hpp>

namespace speclink {
namespace {

constexpr double kMaxHalfAngle = 80.0;  // degrees
constexpr double kMaxHidden = 0.1;
constexpr double kFarther = 1.1;  // a point this much farther than its cell's nearest is hidden
constexpr double kFaceOn = 0.5;   // ... if |cos| between its normal and line of sight is this
constexpr double kPointsPerCell = 4.0;

}  // namespace

bool CameraView::is_camera() const {
  return behind == 0 && half_angle <= kMaxHalfAngle && hidden <= kMaxHidden;
}

CameraView camera_view(const PointCloud& cloud, std::span<const glm::vec3> normals) {
  CameraView v;
  // The points in front: image coordinates (x / z, y / z) and range.
  std::vector<double> ia, ib, range;
  std::vector<glm::vec3> normal;
  ia.reserve(cloud.size()), ib.reserve(cloud.size()), range.reserve(cloud.size());
  normal.reserve(cloud.size());
  double max_tan = 0.0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const glm::dvec3& p = cloud.positions[i];
    if (p == glm::dvec3(0.0)) continue;
    if (!(p.z > 0.0)) {
      ++v.behind;
      continue;
    }
    ia.push_back(p.x / p.z);
    ib.push_back(p.y / p.z);
    max_tan = std::max(max_tan, std::hypot(ia.back(), ib.back()));
    range.push_back(glm::length(p));
    normal.push_back(normals[i]);
  }
  const std::size_t n = range.size();
  v.half_angle = v.behind || n == 0 ? 180.0 : std::atan(max_tan) * 180.0 / std::numbers::pi;
  if (v.behind || n < 3 || v.half_angle > kMaxHalfAngle) return v;

  const auto [a0, a1] = std::minmax_element(ia.begin(), ia.end());
  const auto [b0, b1] = std::minmax_element(ib.begin(), ib.end());
  const double lo_a = *a0, lo_b = *b0;
  const double span_a = std::max(*a1 - lo_a, 1e-12), span_b = std::max(*b1 - lo_b, 1e-12);
  std::vector<std::size_t> cell_of(n);
  // Cells of side `cell`, at most 4n of them; returns their count.
  auto grid = [&](double cell) {
    const auto na = std::size_t(std::clamp(std::ceil(span_a / cell), 1.0, 4.0 * double(n)));
    const auto nb =
        std::size_t(std::clamp(std::ceil(span_b / cell), 1.0, 4.0 * double(n) / double(na)));
    for (std::size_t i = 0; i < n; ++i) {
      const auto ca = std::min(na - 1, std::size_t((ia[i] - lo_a) / span_a * double(na)));
      const auto cb = std::min(nb - 1, std::size_t((ib[i] - lo_b) / span_b * double(nb)));
      cell_of[i] = cb * na + ca;
    }
    return na * nb;
  };
  // About kPointsPerCell points per cell over the area the points cover: first a grid of one
  // point per cell over the image's bounding box, then cells sized by the area it found
  // occupied.
  double cell = std::sqrt(span_a * span_b / double(n));
  std::size_t cells = grid(cell);
  {
    std::vector<char> used(cells, 0);
    std::size_t occupied = 0;
    for (std::size_t c : cell_of) occupied += used[c] ? 0 : (used[c] = 1);
    cell = std::sqrt(kPointsPerCell * double(occupied) / double(n)) * cell;
  }
  cells = grid(cell);
  std::vector<double> nearest(cells, std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < n; ++i) nearest[cell_of[i]] = std::min(nearest[cell_of[i]], range[i]);
  std::size_t hidden = 0, with_normal = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3 nrm(normal[i]);
    const double len = glm::length(nrm);
    if (!(len > 0.0)) continue;
    ++with_normal;
    const glm::dvec3 p(ia[i], ib[i], 1.0);  // along the line of sight
    const double facing = std::abs(glm::dot(nrm, p)) / (len * glm::length(p));
    hidden += range[i] > kFarther * nearest[cell_of[i]] && facing >= kFaceOn;
  }
  if (with_normal) v.hidden = double(hidden) / double(with_normal);
  return v;
}

}  // namespace speclink
