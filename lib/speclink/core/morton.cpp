#include "speclink/core/morton.h"

#include <tbb/parallel_sort.h>

#include <algorithm>

#include <glm/common.hpp>

#include "speclink/core/parallel.h"

namespace speclink {

std::vector<std::uint32_t> morton_order(std::span<const glm::dvec3> p) {
  const std::size_t n = p.size();
  std::vector<std::uint32_t> order(n);
  if (n == 0) return order;
  glm::dvec3 lo = p[0], hi = p[0];
  for (const glm::dvec3& x : p) lo = glm::min(lo, x), hi = glm::max(hi, x);
  const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  const double scale = extent > 0.0 ? double((1 << 21) - 1) / extent : 0.0;
  std::vector<std::uint64_t> key(n);
  parallel_for(n, 4096, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const glm::dvec3 c = (p[i] - lo) * scale;
      key[i] = spread3(std::uint64_t(c.x)) | spread3(std::uint64_t(c.y)) << 1 |
               spread3(std::uint64_t(c.z)) << 2;
      order[i] = static_cast<std::uint32_t>(i);
    }
  });
  // (key, index) is a total order, so the result does not depend on the sort's schedule.
  tbb::parallel_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return key[a] < key[b] || (key[a] == key[b] && a < b);
  });
  return order;
}

}  // namespace speclink
