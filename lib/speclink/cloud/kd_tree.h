// Exact nearest-neighbour search over a point set: k nearest, all within a radius, and hybrid
// (k nearest within a radius), one query at a time or batched in parallel.
//
// The tree (FLANN's single kd-tree, hidden behind this interface) stores the points as float
// offsets from the centre of their bounding box, so that clouds far from the origin (~1e6) keep
// their precision. Queries are given in double world coordinates and shifted the same way.
// Squared distances are in world units, computed in float as ((dx*dx + dy*dy) + dz*dz) from
// those offsets (see KdTree::dist2); estimators needing more should recompute from the doubles.
//
// Results are exact for that float distance: sorted by (dist2, index), so ties go to the lower
// index and results do not depend on the tree's shape or the thread count. Points with the same
// float offsets are held as one entry with its list of indices, so a query among many copies of
// one point costs what it costs among distinct points (plus the copies it returns). Queries never
// throw: an empty tree, k <= 0, a negative or NaN radius, or a non-finite query give no neighbours.
// All const members may be called concurrently.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

namespace speclink {

struct Neighbour {
  std::uint32_t index;  // into the points the tree was built from
  float dist2;          // squared distance to the query

  friend bool operator==(const Neighbour&, const Neighbour&) = default;
};

// (dist2, index) packed so that one integer comparison orders Neighbours lexicographically: the
// bits of a float >= 0 (or +inf) order like its value. The packing is Neighbour's own layout on a
// little-endian machine, so keys and Neighbours convert with a bit_cast.
static_assert(std::endian::native == std::endian::little);
static_assert(sizeof(Neighbour) == 8 && offsetof(Neighbour, index) == 0 &&
              offsetof(Neighbour, dist2) == 4);
inline std::uint64_t neighbour_key(float dist2, std::uint32_t index) {
  return std::uint64_t(std::bit_cast<std::uint32_t>(dist2)) << 32 | index;
}
inline std::uint64_t neighbour_key(const Neighbour& n) { return std::bit_cast<std::uint64_t>(n); }
inline Neighbour neighbour_of_key(std::uint64_t key) { return std::bit_cast<Neighbour>(key); }

// Marks unused slots of a NeighbourTable row.
inline constexpr std::uint32_t kNoNeighbour = std::numeric_limits<std::uint32_t>::max();

// Bounded neighbour lists of many queries, one row per query, in flat row-major arrays. Row r
// holds count[r] <= k neighbours, sorted; its remaining slots hold kNoNeighbour and +inf.
struct NeighbourTable {
  std::size_t k = 0;                 // row stride: min(requested k, neighbours attainable)
  std::vector<std::uint32_t> index;  // rows() * k
  std::vector<float> dist2;          // rows() * k
  std::vector<std::uint32_t> count;  // rows()

  std::size_t rows() const { return count.size(); }
  std::span<const std::uint32_t> indices(std::size_t row) const {
    return {index.data() + row * k, count[row]};
  }
  std::span<const float> dist2s(std::size_t row) const {
    return {dist2.data() + row * k, count[row]};
  }
  friend bool operator==(const NeighbourTable&, const NeighbourTable&) = default;
};

// Unbounded neighbour lists (radius queries) of many queries, compressed row storage.
struct NeighbourLists {
  std::vector<std::size_t> offset;  // rows() + 1 entries; row r is [offset[r], offset[r + 1])
  std::vector<std::uint32_t> index;
  std::vector<float> dist2;

  std::size_t rows() const { return offset.empty() ? 0 : offset.size() - 1; }
  std::size_t count(std::size_t row) const { return offset[row + 1] - offset[row]; }
  std::span<const std::uint32_t> indices(std::size_t row) const {
    return {index.data() + offset[row], count(row)};
  }
  std::span<const float> dist2s(std::size_t row) const {
    return {dist2.data() + offset[row], count(row)};
  }
  friend bool operator==(const NeighbourLists&, const NeighbourLists&) = default;
};

// Whether a query over the tree's own points may return the query point itself. Other points
// at the same position (duplicates) are returned either way.
enum class SelfMatch : std::uint8_t { kInclude, kExclude };

class KdTree {
 public:
  // Most points per leaf. 32 was fastest for k = 6..32 on 1M-point clouds (tests/bench).
  static constexpr int kDefaultLeafSize = 32;

  // An empty tree.
  KdTree();
  // Builds the tree over `points` (not kept; indices refer to it). Throws std::invalid_argument
  // if a point is not finite or lies beyond float range of the centre, if the points span (the
  // box's diagonal) more than kMaxSpan or less than kMinSpan but more than 0 (the float squared
  // distances would overflow, or underflow to 0 between neighbours), if there are more than
  // 2^31 - 1 points, or if leaf_size < 1.
  static constexpr double kMaxSpan = 1e18, kMinSpan = 1e-15;
  explicit KdTree(std::span<const glm::dvec3> points, int leaf_size = kDefaultLeafSize);
  ~KdTree();
  KdTree(KdTree&& other) noexcept;
  KdTree& operator=(KdTree&& other) noexcept;
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;

  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  // The point the stored float offsets are relative to (bounding-box centre; 0 when empty).
  const glm::dvec3& centre() const { return centre_; }
  // Squared distance from q to point i exactly as the searches compute it (i < size()).
  float dist2(const glm::dvec3& q, std::uint32_t i) const;

  // --- single queries: `out` is overwritten (its capacity is reused), sorted by (dist2, index).

  // The min(k, size()) points nearest to q.
  void knn(const glm::dvec3& q, int k, std::vector<Neighbour>& out) const;
  // All points with dist2 <= float(r * r).
  void radius(const glm::dvec3& q, double r, std::vector<Neighbour>& out) const;
  // The same points in no particular order (no sort: for callers that only collect or filter).
  void radius_unordered(const glm::dvec3& q, double r, std::vector<Neighbour>& out) const;
  // The k nearest points among those with dist2 <= float(r * r).
  void hybrid(const glm::dvec3& q, int k, double r, std::vector<Neighbour>& out) const;

  // --- batches, parallel over queries (TBB; see ThreadLimit), answered in a spatially coherent
  // order (much faster than a loop when the queries come in random order). Row i answers
  // queries[i], or point i for the *_self forms; rows hold what the single query would return,
  // for any thread count. `out` is overwritten; its buffers are reused.

  // knn() for each query.
  void knn_batch(std::span<const glm::dvec3> queries, int k, NeighbourTable& out) const;
  // hybrid() for each query.
  void hybrid_batch(std::span<const glm::dvec3> queries, int k, double r,
                    NeighbourTable& out) const;
  // radius() for each query.
  void radius_batch(std::span<const glm::dvec3> queries, double r, NeighbourLists& out) const;

  // knn() from each of the tree's points; with kExclude, k others (at most size() - 1).
  void knn_self(int k, SelfMatch self, NeighbourTable& out) const;
  // hybrid() from each of the tree's points.
  void hybrid_self(int k, double r, SelfMatch self, NeighbourTable& out) const;
  // radius() from each of the tree's points.
  void radius_self(double r, SelfMatch self, NeighbourLists& out) const;

 private:
  struct Impl;
  std::vector<float> local_queries(std::span<const glm::dvec3> queries) const;

  std::unique_ptr<Impl> impl_;  // null when empty
  std::size_t size_ = 0;
  glm::dvec3 centre_{0.0};
};

// The k nearest neighbours of every point of `tree` (convenience over KdTree::knn_self).
NeighbourTable knn_all(const KdTree& tree, int k, SelfMatch self = SelfMatch::kExclude);

}  // namespace speclink
