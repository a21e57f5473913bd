#include "speclink/cloud/coincident.h"

#include <bit>
#include <limits>
#include <stdexcept>

namespace speclink {
namespace {

std::uint64_t bits(double x) { return std::bit_cast<std::uint64_t>(x == 0.0 ? 0.0 : x); }

}  // namespace

Coincident find_coincident(std::span<const glm::dvec3> positions) {
  const std::size_t n = positions.size();
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw std::invalid_argument("find_coincident: more than 2^32 - 1 points");
  Coincident out;
  out.first.reserve(n);
  if (n == 0) return out;
  std::size_t slots = 16;
  while (slots < 2 * n) slots *= 2;
  const std::size_t mask = slots - 1;
  constexpr std::uint32_t kEmpty = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> table(slots, kEmpty);  // slot -> position entry
  std::vector<std::uint32_t> position_of(n);
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3& p = positions[i];
    std::uint64_t h = bits(p.x);
    h = (h ^ (h >> 29)) * 0x9E3779B97F4A7C15ull ^ bits(p.y);
    h = (h ^ (h >> 29)) * 0x9E3779B97F4A7C15ull ^ bits(p.z);
    h = (h ^ (h >> 32)) * 0xD6E8FEB86659FD93ull;
    for (std::size_t slot = (h >> 32) & mask;; slot = (slot + 1) & mask) {
      const std::uint32_t e = table[slot];
      if (e == kEmpty) {
        table[slot] = static_cast<std::uint32_t>(out.first.size());
        position_of[i] = static_cast<std::uint32_t>(out.first.size());
        out.first.push_back(static_cast<std::uint32_t>(i));
        break;
      }
      const glm::dvec3& q = positions[out.first[e]];
      if (q.x == p.x && q.y == p.y && q.z == p.z) {
        position_of[i] = e;
        break;
      }
    }
  }
  if (out.first.size() == n) return out;
  std::vector<std::uint32_t> count(out.first.size(), 0);
  for (std::uint32_t e : position_of) ++count[e];
  for (std::size_t e = 0; e < count.size(); ++e)
    if (count[e] > out.largest) out.largest = count[e], out.largest_position = std::uint32_t(e);
  out.position_of = std::move(position_of);
  return out;
}

}  // namespace speclink
