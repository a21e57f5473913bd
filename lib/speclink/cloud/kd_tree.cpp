#include "speclink/cloud/kd_tree.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include <flann/algorithms/dist.h>
#include <flann/algorithms/kdtree_single_index.h>
#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include "speclink/core/parallel.h"

namespace speclink {
namespace {

// L2_3D<float>: squared distance ((0 + dx*dx) + dy*dy) + dz*dz in float, unrolled for 3-D.
using FlannIndex = flann::KDTreeSingleIndex<flann::L2_3D<float>>;

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr std::uint32_t kNoExclude = kNoNeighbour;
constexpr std::size_t kGrain = 256;  // queries per parallel block

// Bound handed to FLANN for pruning when the acceptance bound is d (>= 0). FLANN updates the
// distance from the query to a cell incrementally in float, which can overshoot by a few ulps;
// the margin keeps such cells (which may hold a point at exactly d, a tie) in the search. The
// exact test is done in addPoint.
inline float prune_bound(float d) {
  return d + d * 0x1p-16f + std::numeric_limits<float>::denorm_min();
}

using Key = std::uint64_t;
inline Key make_key(float dist2, std::uint32_t index) { return neighbour_key(dist2, index); }
inline float key_dist2(Key key) { return std::bit_cast<float>(std::uint32_t(key >> 32)); }
inline Key key_of(const Neighbour& n) { return neighbour_key(n); }

inline bool key_less(const Neighbour& a, const Neighbour& b) { return key_of(a) < key_of(b); }

// The (up to) cap smallest Neighbours (by key) with dist2 <= max_dist2, kept sorted in
// buf[0, cap) by insertion (O(k) moves per accepted candidate, yet faster than a binary heap
// even for k = 200 in tests/bench). buf[-1] must exist too: it holds a sentinel (the smallest
// key) that ends the insertion loop.
class KnnSet final : public flann::ResultSet<float> {
 public:
  KnnSet(Neighbour* buf, std::size_t cap, float max_dist2, std::uint32_t exclude)
      : buf_((buf[-1] = Neighbour{0, 0.0f}, buf)),
        cap_(cap),
        max_key_(make_key(max_dist2, kNoNeighbour)),
        bound_(prune_bound(max_dist2)),
        exclude_(exclude) {}

  bool full() const override { return count_ == cap_; }
  float worstDist() const override { return bound_; }
  void addPoint(float dist, std::size_t index) override {
    // FLANN passes every point closer than worstDist() as it was at the start of the leaf.
    const Key key = make_key(dist, static_cast<std::uint32_t>(index));
    if (key > max_key_ || index == exclude_) return;
    // When full, replaces the last. Signed, so that buf_[i - 1] at i = 0 is the sentinel slot
    // before buf_ and not an unsigned offset that wraps around.
    std::ptrdiff_t i = count_ < cap_ ? std::ptrdiff_t(count_++) : std::ptrdiff_t(cap_) - 1;
    for (; key_of(buf_[i - 1]) > key; --i) buf_[i] = buf_[i - 1];  // stops at the sentinel
    buf_[i] = std::bit_cast<Neighbour>(key);
    if (count_ == cap_) {
      max_key_ = key_of(buf_[cap_ - 1]);  // keys are distinct: `>` above rejects ties too
      bound_ = prune_bound(key_dist2(max_key_));
    }
  }
  std::size_t count() const { return count_; }

 private:
  Neighbour* buf_;
  std::size_t cap_;
  std::size_t count_ = 0;
  Key max_key_;  // largest key accepted
  float bound_;  // prune_bound(dist2 of max_key_)
  std::size_t exclude_;
};

// Points that share their float coordinates. The FLANN index holds one entry per group, so that
// a query among many copies of one point (Kinect drivers store empty pixels as 0,0,0) neither
// visits every copy nor finds them all at distance 0, which the search cannot prune.
struct Groups {
  std::vector<float> coords;         // 3 per group: the shared offsets
  std::vector<std::uint32_t> start;  // groups + 1; group g's points: members[start[g], start[g+1])
  std::vector<std::uint32_t> members;   // point indices, ascending within each group
  std::vector<std::uint32_t> group_of;  // point -> group

  std::size_t size() const { return start.size() - 1; }
  std::uint32_t count(std::size_t g) const { return start[g + 1] - start[g]; }
  const std::uint32_t* first(std::size_t g) const { return members.data() + start[g]; }
};

inline std::uint32_t coordinate_bits(float x) {
  return std::bit_cast<std::uint32_t>(x == 0.0f ? 0.0f : x);  // -0 and +0 are one position
}

// The groups of `coords` (3 per point), or null if every point has its own coordinates. Groups
// are numbered in the order of their first point, so group order is the order of their lowest
// indices. One pass over an open-addressing table; O(n).
std::unique_ptr<Groups> find_groups(const std::vector<float>& coords) {
  const std::size_t n = coords.size() / 3;
  std::size_t slots = 16;
  while (slots < 2 * n) slots *= 2;
  const std::size_t mask = slots - 1;
  std::vector<std::uint32_t> table(slots, kNoNeighbour);  // slot -> group
  std::vector<std::uint32_t> group_of(n);
  std::vector<std::uint32_t> first_of;  // group -> its first point
  first_of.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const float* c = coords.data() + 3 * i;
    std::uint64_t h = coordinate_bits(c[0]);
    h = h * 0x9E3779B97F4A7C15ull ^ coordinate_bits(c[1]);
    h = h * 0x9E3779B97F4A7C15ull ^ coordinate_bits(c[2]);
    h *= 0xD6E8FEB86659FD93ull;
    for (std::size_t slot = (h >> 32) & mask;; slot = (slot + 1) & mask) {
      const std::uint32_t g = table[slot];
      if (g == kNoNeighbour) {
        table[slot] = static_cast<std::uint32_t>(first_of.size());
        group_of[i] = static_cast<std::uint32_t>(first_of.size());
        first_of.push_back(static_cast<std::uint32_t>(i));
        break;
      }
      const float* o = coords.data() + 3 * first_of[g];
      if (o[0] == c[0] && o[1] == c[1] && o[2] == c[2]) {
        group_of[i] = g;
        break;
      }
    }
  }
  if (first_of.size() == n) return nullptr;
  auto groups = std::make_unique<Groups>();
  const std::size_t m = first_of.size();
  groups->coords.resize(3 * m);
  groups->start.assign(m + 1, 0);
  for (std::size_t g = 0; g < m; ++g)
    std::copy_n(coords.data() + 3 * first_of[g], 3, groups->coords.data() + 3 * g);
  for (std::uint32_t g : group_of) ++groups->start[g + 1];
  for (std::size_t g = 0; g < m; ++g) groups->start[g + 1] += groups->start[g];
  groups->members.resize(n);
  std::vector<std::uint32_t> fill(groups->start.begin(), groups->start.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    groups->members[fill[group_of[i]]++] = static_cast<std::uint32_t>(i);
  groups->group_of = std::move(group_of);
  return groups;
}

// KnnSet's job over groups: the fewest nearest groups (by (dist2, group)) whose points number at
// least cap, and every group tied at the last one's distance (one of its points may have a lower
// index than the last group's). `exclude`'s group counts one point less.
class GroupKnnSet final : public flann::ResultSet<float> {
 public:
  GroupKnnSet(const Groups& groups, std::vector<Key>& entries, std::size_t cap, float max_dist2,
              std::uint32_t exclude)
      : groups_(groups),
        entries_((entries.clear(), entries)),
        cap_(cap),
        limit_(max_dist2),
        bound_(prune_bound(max_dist2)),
        exclude_group_(exclude == kNoExclude ? kNoNeighbour : groups.group_of[exclude]) {}

  bool full() const override { return full_; }
  float worstDist() const override { return bound_; }
  void addPoint(float dist, std::size_t group) override {
    if (!(dist <= limit_)) return;
    const std::uint32_t m = points(static_cast<std::uint32_t>(group));
    if (m == 0) return;
    const Key key = make_key(dist, static_cast<std::uint32_t>(group));
    entries_.push_back(key);
    for (std::size_t i = entries_.size() - 1; i > 0 && entries_[i - 1] > key; --i)
      std::swap(entries_[i - 1], entries_[i]);
    total_ += m;
    if (total_ >= cap_) shrink();
  }

  // The cap nearest points (fewer if the groups found hold fewer), sorted by (dist2, index).
  std::size_t extract(std::uint32_t exclude, Neighbour* out, std::vector<Neighbour>& tied) const {
    std::size_t n = 0;
    for (std::size_t e = 0; e < entries_.size() && n < cap_;) {
      // The run of groups at one distance.
      const float d = key_dist2(entries_[e]);
      std::size_t end = e + 1;
      while (end < entries_.size() && key_dist2(entries_[end]) == d) ++end;
      const std::size_t need = cap_ - n;
      if (end == e + 1) {
        n += take(std::uint32_t(entries_[e]), d, exclude, need, out + n);
      } else {
        tied.clear();
        for (std::size_t t = e; t < end; ++t) {
          const std::size_t before = tied.size();
          tied.resize(before + need);
          tied.resize(before + take(std::uint32_t(entries_[t]), d, exclude, need, &tied[before]));
        }
        std::sort(tied.begin(), tied.end(), key_less);
        const std::size_t k = std::min(need, tied.size());
        std::copy_n(tied.begin(), k, out + n);
        n += k;
      }
      e = end;
    }
    return n;
  }

 private:
  std::uint32_t points(std::uint32_t g) const {
    return groups_.count(g) - (g == exclude_group_ ? 1u : 0u);
  }
  // Up to `need` points of group g in index order, leaving out `exclude`.
  std::size_t take(std::uint32_t g, float d, std::uint32_t exclude, std::size_t need,
                   Neighbour* out) const {
    std::size_t n = 0;
    const std::uint32_t* p = groups_.first(g);
    for (std::uint32_t j = 0, c = groups_.count(g); j < c && n < need; ++j)
      if (p[j] != exclude) out[n++] = Neighbour{p[j], d};
    return n;
  }
  // Keeps the groups up to the one where the count reaches cap, and those tied with it.
  void shrink() {
    std::size_t run = 0, i = 0;
    for (; i < entries_.size(); ++i) {
      run += points(std::uint32_t(entries_[i]));
      if (run >= cap_) break;
    }
    const float d = key_dist2(entries_[i]);
    std::size_t keep = i + 1;
    while (keep < entries_.size() && key_dist2(entries_[keep]) == d) ++keep;
    for (std::size_t t = keep; t < entries_.size(); ++t)
      total_ -= points(std::uint32_t(entries_[t]));
    entries_.resize(keep);
    limit_ = d;
    bound_ = prune_bound(d);
    full_ = true;
  }

  const Groups& groups_;
  std::vector<Key>& entries_;  // (dist2, group), sorted
  std::size_t cap_;
  std::size_t total_ = 0;  // points in the entries' groups
  float limit_;            // largest dist2 accepted
  float bound_;            // prune_bound(limit_)
  std::uint32_t exclude_group_;
  bool full_ = false;
};

// Every point with dist2 <= r2, unsorted.
class RadiusSet final : public flann::ResultSet<float> {
 public:
  RadiusSet(std::vector<Neighbour>& out, float r2, std::uint32_t exclude)
      : out_(out), r2_(r2), bound_(prune_bound(r2)), exclude_(exclude) {}

  bool full() const override { return true; }
  float worstDist() const override { return bound_; }
  void addPoint(float dist, std::size_t index) override {
    const auto idx = static_cast<std::uint32_t>(index);
    if (dist <= r2_ && idx != exclude_) out_.push_back(Neighbour{idx, dist});
  }

 private:
  std::vector<Neighbour>& out_;
  float r2_, bound_;
  std::uint32_t exclude_;
};

// Query q as float offsets from c; false if that is not finite.
inline bool to_local(const glm::dvec3& q, const glm::dvec3& c, float* out) {
  for (int d = 0; d < 3; ++d) {
    out[d] = static_cast<float>(q[d] - c[d]);
    if (!std::isfinite(out[d])) return false;  // also catches a NaN or infinite q
  }
  return true;
}

// float(r * r); false for a negative or NaN r.
inline bool to_radius2(double r, float& r2) {
  if (!(r >= 0.0)) return false;
  r2 = static_cast<float>(r * r);
  return true;
}

// A table of `rows` rows without neighbours.
void empty_table(std::size_t rows, NeighbourTable& out) {
  out.k = 0;
  out.index.clear();
  out.dist2.clear();
  out.count.assign(rows, 0);
}

// Lists of `rows` rows without neighbours.
void empty_lists(std::size_t rows, NeighbourLists& out) {
  out.offset.assign(rows + 1, 0);
  out.index.clear();
  out.dist2.clear();
}

inline float local_dist2(const float* a, const float* b) { return flann::L2_3D<float>()(a, b, 3); }

}  // namespace

struct KdTree::Impl {
  std::vector<float> coords;       // 3 per point: offsets from the centre
  std::unique_ptr<Groups> groups;  // null when no two points share their coordinates
  FlannIndex index;                // over the points, or over the groups
  flann::SearchParams params{flann::FLANN_CHECKS_UNLIMITED, 0.0f, true};  // exact
  float lo[3], inv_extent[3];  // the points' box in offsets: low corner, 1 / size (0 if flat)

  Impl(std::vector<float> c, const glm::dvec3& extent, int leaf_size)
      : coords(std::move(c)),
        groups(find_groups(coords)),
        index(groups ? flann::Matrix<float>(groups->coords.data(), groups->size(), 3)
                     : flann::Matrix<float>(coords.data(), coords.size() / 3, 3),
              flann::KDTreeSingleIndexParams(leaf_size, /*reorder=*/true)) {
    index.buildIndex();
    for (int a = 0; a < 3; ++a) {
      lo[a] = static_cast<float>(-0.5 * extent[a]);
      inv_extent[a] = extent[a] > 0 ? static_cast<float>(1.0 / extent[a]) : 0.0f;
    }
  }

  const float* point(std::size_t i) const { return coords.data() + 3 * i; }

  // Qualified calls: no virtual dispatch to the index. buf: see KnnSet.
  std::size_t knn(const float* q, std::size_t cap, float max_dist2, std::uint32_t exclude,
                  Neighbour* buf) const {
    if (groups) {
      thread_local std::vector<Key> entries;
      thread_local std::vector<Neighbour> tied;
      GroupKnnSet set(*groups, entries, cap, max_dist2, exclude);
      index.FlannIndex::findNeighbors(set, q, params);
      return set.extract(exclude, buf, tied);
    }
    KnnSet set(buf, cap, max_dist2, exclude);
    index.FlannIndex::findNeighbors(set, q, params);
    return set.count();
  }

  void radius(const float* q, float r2, std::uint32_t exclude, std::vector<Neighbour>& out,
              bool sorted = true) const {
    out.clear();
    RadiusSet set(out, r2, groups ? kNoExclude : exclude);
    index.FlannIndex::findNeighbors(set, q, params);
    if (groups) {  // out holds groups: replace each by its points
      const std::size_t found = out.size();
      for (std::size_t j = 0; j < found; ++j) {
        const Neighbour g = out[j];
        const std::uint32_t* p = groups->first(g.index);
        bool first = true;
        for (std::uint32_t m = 0, c = groups->count(g.index); m < c; ++m) {
          if (p[m] == exclude) continue;
          if (first)
            out[j].index = p[m], first = false;
          else
            out.push_back(Neighbour{p[m], g.dist2});
        }
        if (first) out[j].index = kNoNeighbour;  // the group was the excluded point alone
      }
      if (exclude != kNoExclude)
        out.erase(std::remove_if(out.begin(), out.end(),
                                 [](const Neighbour& nb) { return nb.index == kNoNeighbour; }),
                  out.end());
    }
    if (sorted) std::sort(out.begin(), out.end(), key_less);
  }

  // The rows of a batch of queries (float offsets, 3 per row) in an order that walks through
  // space coherently, so that consecutive queries touch the same parts of the tree: rows sorted
  // by the Morton code of their cell in a grid over the tree's box (counting sort, O(rows)).
  std::vector<std::size_t> coherent_order(const float* q, std::size_t rows) const {
    std::vector<std::size_t> order(rows);
    int bits = 0;  // per axis: about 4 rows per occupied cell of a volume-filling cloud
    while (bits < 6 && std::size_t(1) << (3 * (bits + 1) + 2) <= rows) ++bits;
    if (bits == 0) {
      for (std::size_t i = 0; i < rows; ++i) order[i] = i;
      return order;
    }
    const float cells = float(1 << bits);
    std::vector<std::uint32_t> code(rows);
    parallel_for(rows, 4096, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        std::uint32_t c = 0;
        for (int a = 0; a < 3; ++a) {
          // Outside the box clamps to the border cells; NaN (invalid rows) goes to cell 0.
          const float t = (q[3 * i + a] - lo[a]) * inv_extent[a] * cells;
          const auto cell = std::uint32_t(t >= 0.0f ? std::min(t, cells - 1.0f) : 0.0f);
          for (int b = 0; b < bits; ++b) c |= (cell >> b & 1u) << (3 * b + a);
        }
        code[i] = c;
      }
    });
    std::vector<std::size_t> start(std::size_t(1) << (3 * bits), 0);
    for (std::uint32_t c : code) ++start[c];
    std::size_t sum = 0;
    for (std::size_t& s : start) sum += std::exchange(s, sum);
    for (std::size_t i = 0; i < rows; ++i) order[start[code[i]]++] = i;
    return order;
  }

  // Fills a NeighbourTable with stride cap: row i answers the query q[3i..3i+3) (NaN: invalid,
  // no neighbours), leaving out point i if exclude_self.
  void table(const float* q, std::size_t rows, std::size_t cap, float max_dist2, bool exclude_self,
             NeighbourTable& out) const {
    out.k = cap;
    out.index.resize(rows * cap);
    out.dist2.resize(rows * cap);
    out.count.resize(rows);
    const std::vector<std::size_t> order = coherent_order(q, rows);
    parallel_for(rows, kGrain, [&](std::size_t begin, std::size_t end) {
      std::vector<Neighbour> scratch(cap + 1);
      Neighbour* buf = scratch.data() + 1;
      for (std::size_t p = begin; p < end; ++p) {
        const std::size_t i = order[p];
        const float* qi = q + 3 * i;
        const std::uint32_t exclude = exclude_self ? static_cast<std::uint32_t>(i) : kNoExclude;
        const std::size_t n =
            cap > 0 && !std::isnan(qi[0]) ? knn(qi, cap, max_dist2, exclude, buf) : 0;
        std::uint32_t* index_row = out.index.data() + i * cap;
        float* dist2_row = out.dist2.data() + i * cap;
        for (std::size_t j = 0; j < n; ++j) {
          index_row[j] = buf[j].index;
          dist2_row[j] = buf[j].dist2;
        }
        std::fill(index_row + n, index_row + cap, kNoNeighbour);
        std::fill(dist2_row + n, dist2_row + cap, kInf);
        out.count[i] = static_cast<std::uint32_t>(n);
      }
    });
  }

  // Fills NeighbourLists: row i lists the points with dist2 <= r2 from the query q[3i..3i+3)
  // (NaN: invalid, none), leaving out point i if exclude_self.
  void lists(const float* q, std::size_t rows, float r2, bool exclude_self,
             NeighbourLists& out) const {
    out.offset.assign(rows + 1, 0);
    const std::vector<std::size_t> order = coherent_order(q, rows);
    // Block b of `order` keeps its rows' neighbours, one row after the other, in parts[b].
    const std::size_t blocks = rows == 0 ? 0 : (rows - 1) / kGrain + 1;
    std::vector<std::vector<Neighbour>> parts(blocks);
    parallel_for(rows, kGrain, [&](std::size_t begin, std::size_t end) {
      std::vector<Neighbour>& part = parts[begin / kGrain];
      std::vector<Neighbour> row;
      for (std::size_t p = begin; p < end; ++p) {
        const std::size_t i = order[p];
        const float* qi = q + 3 * i;
        if (std::isnan(qi[0])) continue;
        radius(qi, r2, exclude_self ? static_cast<std::uint32_t>(i) : kNoExclude, row);
        part.insert(part.end(), row.begin(), row.end());
        out.offset[i + 1] = row.size();
      }
    });
    for (std::size_t i = 0; i < rows; ++i) out.offset[i + 1] += out.offset[i];
    out.index.resize(out.offset[rows]);
    out.dist2.resize(out.offset[rows]);
    parallel_for(blocks, 1, [&](std::size_t begin, std::size_t end) {
      for (std::size_t b = begin; b < end; ++b) {
        const Neighbour* from = parts[b].data();
        for (std::size_t p = b * kGrain; p < std::min(rows, (b + 1) * kGrain); ++p) {
          const std::size_t i = order[p];
          for (std::size_t j = out.offset[i]; j < out.offset[i + 1]; ++j, ++from) {
            out.index[j] = from->index;
            out.dist2[j] = from->dist2;
          }
        }
      }
    });
  }
};

KdTree::KdTree() = default;
KdTree::~KdTree() = default;

KdTree::KdTree(KdTree&& other) noexcept
    : impl_(std::move(other.impl_)),
      size_(std::exchange(other.size_, 0)),
      centre_(std::exchange(other.centre_, glm::dvec3(0.0))) {}

KdTree& KdTree::operator=(KdTree&& other) noexcept {
  impl_ = std::move(other.impl_);
  size_ = std::exchange(other.size_, 0);
  centre_ = std::exchange(other.centre_, glm::dvec3(0.0));
  return *this;
}

KdTree::KdTree(std::span<const glm::dvec3> points, int leaf_size) {
  if (leaf_size < 1) throw std::invalid_argument("KdTree: leaf size must be at least 1");
  if (points.size() > std::size_t(INT_MAX))
    throw std::invalid_argument("KdTree: more than 2^31 - 1 points");
  if (points.empty()) return;
  glm::dvec3 lo = points[0], hi = points[0];
  for (std::size_t i = 0; i < points.size(); ++i) {
    const glm::dvec3& p = points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw std::invalid_argument("KdTree: point " + std::to_string(i) + " is not finite");
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const double span = glm::length(hi - lo);
  if (span > kMaxSpan || (span > 0.0 && span < kMinSpan)) {
    char what[160];
    std::snprintf(what, sizeof what,
                  "KdTree: the points span %.3g; its float distances need a span within %g .. "
                  "%g (rescale the coordinates)",
                  span, kMinSpan, kMaxSpan);
    throw std::invalid_argument(what);
  }
  const glm::dvec3 centre = lo + 0.5 * (hi - lo);
  std::vector<float> coords(3 * points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!to_local(points[i], centre, &coords[3 * i]))
      throw std::invalid_argument("KdTree: point " + std::to_string(i) +
                                  " lies beyond float range of the centre");
  }
  impl_ = std::make_unique<Impl>(std::move(coords), hi - lo, leaf_size);
  size_ = points.size();
  centre_ = centre;
}

float KdTree::dist2(const glm::dvec3& q, std::uint32_t i) const {
  float ql[3];
  if (!impl_ || i >= size_ || !to_local(q, centre_, ql))
    return std::numeric_limits<float>::quiet_NaN();
  return local_dist2(ql, impl_->point(i));
}

void KdTree::knn(const glm::dvec3& q, int k, std::vector<Neighbour>& out) const {
  hybrid(q, k, std::numeric_limits<double>::infinity(), out);
}

void KdTree::hybrid(const glm::dvec3& q, int k, double r, std::vector<Neighbour>& out) const {
  float ql[3], r2;
  if (!impl_ || k <= 0 || !to_radius2(r, r2) || !to_local(q, centre_, ql)) {
    out.clear();
    return;
  }
  // Search into out[1, cap]; out[0] is KnnSet's sentinel.
  const std::size_t cap = std::min<std::size_t>(std::size_t(k), size_);
  out.resize(cap + 1);
  const std::size_t n = impl_->knn(ql, cap, r2, kNoExclude, out.data() + 1);
  out.erase(out.begin());
  out.resize(n);
}

void KdTree::radius(const glm::dvec3& q, double r, std::vector<Neighbour>& out) const {
  radius_unordered(q, r, out);
  std::sort(out.begin(), out.end(), key_less);
}

void KdTree::radius_unordered(const glm::dvec3& q, double r, std::vector<Neighbour>& out) const {
  float ql[3], r2;
  if (!impl_ || !to_radius2(r, r2) || !to_local(q, centre_, ql)) {
    out.clear();
    return;
  }
  impl_->radius(ql, r2, kNoExclude, out, false);
}

// Float offsets of the queries, 3 per row; NaN for a query that is not valid.
std::vector<float> KdTree::local_queries(std::span<const glm::dvec3> queries) const {
  std::vector<float> q(3 * queries.size());
  parallel_for(queries.size(), 4096, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i)
      if (!to_local(queries[i], centre_, &q[3 * i]))
        q[3 * i] = std::numeric_limits<float>::quiet_NaN();
  });
  return q;
}

void KdTree::knn_batch(std::span<const glm::dvec3> queries, int k, NeighbourTable& out) const {
  hybrid_batch(queries, k, std::numeric_limits<double>::infinity(), out);
}

void KdTree::hybrid_batch(std::span<const glm::dvec3> queries, int k, double r,
                          NeighbourTable& out) const {
  float r2 = 0.0f;
  if (!impl_ || k <= 0 || !to_radius2(r, r2)) {
    empty_table(queries.size(), out);
    return;
  }
  const std::size_t cap = std::min<std::size_t>(std::size_t(k), size_);
  impl_->table(local_queries(queries).data(), queries.size(), cap, r2, false, out);
}

void KdTree::radius_batch(std::span<const glm::dvec3> queries, double r,
                          NeighbourLists& out) const {
  float r2 = 0.0f;
  if (!impl_ || !to_radius2(r, r2)) {
    empty_lists(queries.size(), out);
    return;
  }
  impl_->lists(local_queries(queries).data(), queries.size(), r2, false, out);
}

void KdTree::knn_self(int k, SelfMatch self, NeighbourTable& out) const {
  hybrid_self(k, std::numeric_limits<double>::infinity(), self, out);
}

void KdTree::hybrid_self(int k, double r, SelfMatch self, NeighbourTable& out) const {
  float r2 = 0.0f;
  if (!impl_ || k <= 0 || !to_radius2(r, r2)) {
    empty_table(size_, out);
    return;
  }
  const bool exclude = self == SelfMatch::kExclude;
  const std::size_t cap = std::min<std::size_t>(std::size_t(k), exclude ? size_ - 1 : size_);
  impl_->table(impl_->coords.data(), size_, cap, r2, exclude, out);
}

void KdTree::radius_self(double r, SelfMatch self, NeighbourLists& out) const {
  float r2 = 0.0f;
  if (!impl_ || !to_radius2(r, r2)) {
    empty_lists(size_, out);
    return;
  }
  impl_->lists(impl_->coords.data(), size_, r2, self == SelfMatch::kExclude, out);
}

NeighbourTable knn_all(const KdTree& tree, int k, SelfMatch self) {
  NeighbourTable table;
  tree.knn_self(k, self, table);
  return table;
}

}  // namespace speclink
