#include "speclink/cloud/normals.h"

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include <tbb/parallel_invoke.h>
#include <tbb/parallel_sort.h>
#include <glm/geometric.hpp>

#include "speclink/cloud/coincident.h"
#include "speclink/cloud/normals_detail.h"
#include "speclink/core/morton.h"
#include "speclink/core/parallel.h"

namespace speclink {

using namespace normals_detail;

namespace normals_detail {

// Offsets from point i to its neighbours, exact for nearby points far from the origin.
void fill_offsets(const std::vector<glm::dvec3>& positions, std::size_t i,
                  std::span<const Neighbour> neighbours, std::vector<glm::dvec3>& offsets) {
  const glm::dvec3 q = positions[i];
  offsets.resize(neighbours.size());
  for (std::size_t j = 0; j < neighbours.size(); ++j)
    offsets[j] = positions[neighbours[j].index] - q;
}

// Offsets below a few ulps of the coordinates are rounding noise.
double resolution_of(const glm::dvec3& q) {
  return 8.0 * DBL_EPSILON * std::max({std::abs(q.x), std::abs(q.y), std::abs(q.z)});
}

}  // namespace normals_detail

namespace {

// Above this k, neighbourhoods come from radius queries and shared candidate lists (query(),
// GroupSearch): fewer tree searches for the same neighbours.
constexpr int kLargeK = 32;
constexpr std::size_t kGroupSize = 16;  // GroupSearch: members per group, at most
constexpr double kGroupReach = 0.75;    // members within this times p0's k-th distance
constexpr double kGroupMargin = 1.05;   // members' k-th distance assumed below this times p0's
constexpr int kRings = 32;              // GroupSearch: candidate rings around p0

using Method = NormalOptions::Method;

void check_options(const NormalOptions& o) {
  if (o.k < 0 || o.k > 65535)
    throw std::invalid_argument("estimate_normals: k must be in [0, 65535], got " +
                                std::to_string(o.k));
  if (!(o.radius >= 0.0)) throw std::invalid_argument("estimate_normals: radius must be >= 0");
  if (o.k == 0 &&
      (o.scale.k_min < 3 || o.scale.k_max < o.scale.k_min || o.scale.k_max > 65535 ||
       !(o.scale.jet_constant > 0.0) || !(o.scale.pca_constant > 0.0) || o.scale.seed_stride < 1))
    throw std::invalid_argument("estimate_normals: bad ScaleOptions");
}

void check_tree(const PointCloud& cloud, const KdTree& tree) {
  if (tree.size() != cloud.size())
    throw std::invalid_argument("estimate_normals: the tree has " + std::to_string(tree.size()) +
                                " points, the cloud " + std::to_string(cloud.size()));
}

void allocate(SurfaceEstimates& out, std::size_t n, Method method) {
  out = SurfaceEstimates{};
  out.method = method;
  out.normal.assign(n, glm::vec3(0.0f));
  out.variation.assign(n, 0.0f);
  out.status.assign(n, EstimateStatus::kTooFewNeighbours);
  out.k_used.assign(n, 0);
  if (method == Method::kJet) {
    out.k1.assign(n, 0.0f);
    out.k2.assign(n, 0.0f);
    out.dir1.assign(n, glm::vec3(0.0f));
    out.shape.assign(n, std::array<float, 6>{});
  }
}

// Whether n is outside the canonical hemisphere (n.z > 0, then n.y > 0, then n.x > 0).
bool non_canonical(const glm::dvec3& n) {
  if (n.z != 0.0) return n.z < 0.0;
  if (n.y != 0.0) return n.y < 0.0;
  return n.x < 0.0;
}

// Fits point i of `positions` from its neighbourhood (which includes the point) and stores the
// result as estimate o of `out`.
void estimate_point(const std::vector<glm::dvec3>& positions, std::size_t i, std::size_t o,
                    std::span<const Neighbour> neighbours, const NormalOptions& options,
                    std::vector<glm::dvec3>& offsets, SurfaceEstimates& out) {
  const std::size_t n = neighbours.size();
  fill_offsets(positions, i, neighbours, offsets);
  const PcaFrame frame = fit_pca(offsets, resolution_of(positions[i]), options.solver);
  out.k_used[o] = static_cast<std::uint16_t>(std::min<std::size_t>(n, 65535));
  out.status[o] = frame.status;
  if (frame.status != EstimateStatus::kOk) return;
  out.variation[o] = static_cast<float>(frame.variation);
  if (options.method == Method::kPca) {
    out.normal[o] = glm::vec3(non_canonical(frame.normal) ? -frame.normal : frame.normal);
    return;
  }
  JetFit jet = fit_jet(offsets, frame, options.jet);
  out.status[o] = jet.status;
  if (non_canonical(jet.normal)) {
    jet.normal = -jet.normal;
    jet.shape = {-jet.shape.xx, -jet.shape.xy, -jet.shape.xz,
                 -jet.shape.yy, -jet.shape.yz, -jet.shape.zz};
    std::swap(jet.k1, jet.k2);
    jet.k1 = -jet.k1, jet.k2 = -jet.k2;
    std::swap(jet.dir1, jet.dir2);
  }
  out.normal[o] = glm::vec3(jet.normal);
  if (jet.status != EstimateStatus::kOk) return;
  out.k1[o] = static_cast<float>(jet.k1);
  out.k2[o] = static_cast<float>(jet.k2);
  out.dir1[o] = glm::vec3(jet.dir1);
  const SymMat3& s = jet.shape;
  out.shape[o] = {float(s.xx), float(s.xy), float(s.xz), float(s.yy), float(s.yz), float(s.zz)};
}

// Cuts `list` to its k smallest by (dist2, index) (comparing packed keys: one integer comparison
// each), sorted so, or with only the farthest of them last.
void keep_nearest(std::vector<Neighbour>& list, std::size_t k, bool sorted) {
  const auto less = [](const Neighbour& a, const Neighbour& b) {
    return neighbour_key(a) < neighbour_key(b);
  };
  if (list.size() > k) {
    std::nth_element(list.begin(), list.begin() + std::ptrdiff_t(k - 1), list.end(), less);
    list.resize(k);
  } else if (!sorted && !list.empty()) {
    std::iter_swap(std::max_element(list.begin(), list.end(), less), list.end() - 1);
  }
  if (sorted) std::sort(list.begin(), list.end(), less);
}

}  // namespace

namespace normals_detail {

// The k nearest neighbours of q (within options.radius if > 0) from a single tree query, sorted
// by (dist2, index), or, for `sorted` false and k > kLargeK, in no particular order but the
// farthest last. Large neighbourhoods come from a radius query sized by the 16th neighbour's
// distance, cut to k: the same points (both order by (dist2, index)), found faster because the
// kNN result set's insertion costs O(k) per candidate.
void query(const KdTree& tree, const glm::dvec3& q, int k, const NormalOptions& options,
           std::vector<Neighbour>& out, bool sorted) {
  const double cap =
      options.radius > 0.0 ? options.radius : std::numeric_limits<double>::infinity();
  // Large k: the 16 nearest only give the scale (fewer than 16 within the cap are all of them).
  tree.hybrid(q, k <= kLargeK ? k : 16, cap, out);
  if (k <= kLargeK || out.size() < 16) return;
  const double r16 = std::sqrt(double(out[15].dist2));
  double r = std::min(cap, 1.25 * r16 * std::sqrt(double(k) / 16.0));
  if (!(r > 0.0)) {  // duplicates: no usable scale
    tree.hybrid(q, k, cap, out);
    return;
  }
  for (;;) {
    tree.radius_unordered(q, r, out);
    if (out.size() >= std::size_t(k) || r >= cap || out.size() == tree.size()) {
      keep_nearest(out, std::size_t(k), sorted);
      return;
    }
    r = std::min(cap, 1.5 * r);
  }
}

}  // namespace normals_detail

namespace {

// Exact neighbourhoods of groups of nearby queries from one shared candidate list. A group is
// kGroupSize consecutive points of the space-filling-curve order (a fixed partition, so each
// point's path below does not depend on the schedule). Its middle point p0 gets a tree query,
// which gives its k-th neighbour distance d; the members within kGroupReach d of it share one
// radius query around p0 with R = max over members of (kGroupMargin d' + |p - p0|), d' scaled
// to the member's k. Each member takes its k nearest candidates by the tree's own float distance
// (KdTree::dist2: ((dx*dx + dy*dy) + dz*dz) on float offsets from the tree's centre), looking
// only at the candidates near enough to p0 to be within its expected k-th distance (the list is
// kept in rings around p0) unless those hold fewer than k; that is its exact answer when the
// triangle inequality shows that nothing outside the list can be nearer (e + |p - p0| < R, e its
// k-th distance), and otherwise it gets its own tree query. So every point's neighbourhood is
// KdTree::hybrid's. A member's neighbours come in the order of the selection, not sorted by
// distance (the fits need no order, and sorting k = 300 neighbours per point would cost a fifth
// of the estimate); that order depends only on the group, so results are bitwise the same for
// any thread count.
// Small neighbourhoods (k <= kLargeK) get plain queries, which are faster there.
class GroupSearch {
 public:
  GroupSearch(const KdTree& tree, const std::vector<glm::dvec3>& positions,
              const NormalOptions& options)
      : tree_(tree),
        pos_(positions),
        options_(options),
        centre_(tree.centre()),
        cap_(options.radius > 0.0 ? options.radius : std::numeric_limits<double>::infinity()),
        cap2_(options.radius > 0.0 ? float(options.radius * options.radius)
                                   : std::numeric_limits<float>::infinity()) {}

  // For every i in `group` (at most kGroupSize points), calls f(i, the k_of(i) nearest
  // neighbours of point i).
  template <class KOf, class F>
  void run(std::span<const std::uint32_t> group, const KOf& k_of, F&& f) {
    if (group.empty()) return;
    const std::uint32_t i0 = group[group.size() / 2];
    const int k0 = k_of(i0);
    query(tree_, pos_[i0], k0, options_, first_, false);
    f(i0, std::span<const Neighbour>(first_));
    const double d0 =
        first_.size() < std::size_t(k0) || k0 <= 0 ? 0.0 : std::sqrt(double(first_.back().dist2));
    // Members (the rest get their own query: small k, a small cloud, a capped or degenerate
    // first neighbourhood, or too far from p0) and the candidate radius.
    members_.clear();
    double radius = 0.0;
    const glm::vec3 l0 = local(pos_[i0]);
    for (const std::uint32_t i : group) {
      if (i == i0) continue;
      const int k = k_of(i);
      const double delta = std::sqrt(double(dist2(local(pos_[i]), l0)));
      if (k0 <= kLargeK || k <= kLargeK || !(d0 > 0.0) || !(delta <= kGroupReach * d0)) {
        query(tree_, pos_[i], k, options_, own_, false);
        f(i, std::span<const Neighbour>(own_));
        continue;
      }
      members_.push_back(i);
      const double dk = std::min(cap_, kGroupMargin * d0 * std::sqrt(double(k) / double(k0)));
      radius = std::max(radius, dk + delta);
    }
    if (members_.empty()) return;
    tree_.radius_unordered(pos_[i0], radius, candidates_);
    const std::size_t m = candidates_.size();
    // The candidates in rings of equal area around p0 (a counting sort by their distance to
    // it), so that a member looks only at those near enough to be among its nearest.
    const float ring_scale = float(kRings) / float(radius * radius);
    const bool ringed = ring_scale > 0.0f && std::isfinite(ring_scale);
    std::array<std::uint32_t, kRings + 2> ring_end{};
    ring_.resize(m);
    for (std::size_t j = 0; j < m; ++j) {
      const int r = ringed ? std::min(kRings, int(candidates_[j].dist2 * ring_scale)) : kRings;
      ring_[j] = std::uint8_t(r);
      ++ring_end[std::size_t(r) + 1];
    }
    for (int r = 0; r <= kRings; ++r) ring_end[std::size_t(r) + 1] += ring_end[std::size_t(r)];
    sorted_.resize(m);
    {
      std::array<std::uint32_t, kRings + 2> next = ring_end;
      for (std::size_t j = 0; j < m; ++j) sorted_[next[ring_[j]]++] = candidates_[j];
    }
    std::swap(candidates_, sorted_);
    cx_.resize(m), cy_.resize(m), cz_.resize(m), cd2_.resize(m);
    for (std::size_t j = 0; j < m; ++j) {
      const glm::vec3 c = local(pos_[candidates_[j].index]);
      cx_[j] = c.x, cy_[j] = c.y, cz_[j] = c.z;
    }
    for (const std::uint32_t i : members_) {
      const std::size_t k = std::size_t(k_of(i));
      const glm::vec3 q = local(pos_[i]);
      // The k nearest: first among the candidates within about the expected k-th distance
      // (kGroupMargin d'), which usually hold k; else among all within the cap. Those within
      // `guess` of q are within sqrt(guess) + |q - p0| of p0 (a margin for float rounding).
      const double expected = kGroupMargin * d0 * std::sqrt(double(k) / double(k0));
      const float guess = std::min(cap2_, float(expected * expected));
      const double delta = std::sqrt(double(dist2(q, l0)));
      const double reach = (std::sqrt(double(guess)) + delta) * (1.0 + 1e-4);
      const std::size_t near =
          ringed && reach < radius
              ? ring_end[std::size_t(std::min(kRings, int(float(reach * reach) * ring_scale))) + 1]
              : m;
      auto distances = [&](std::size_t from, std::size_t to) {
        for (std::size_t j = from; j < to; ++j) {  // FLANN's L2_3D: diff = query - point
          const float dx = q.x - cx_[j], dy = q.y - cy_[j], dz = q.z - cz_[j];
          float d2 = 0.0f;
          d2 += dx * dx;
          d2 += dy * dy;
          d2 += dz * dz;
          cd2_[j] = d2;
        }
      };
      distances(0, near);
      bool full = select_within(k, near, guess);
      if (!full) {
        distances(near, m);
        full = select_within(k, m, cap2_);
      }
      // The k-th distance, or the cap when fewer are within it.
      const double e = full ? std::sqrt(double(kth_dist2_)) : cap_;
      if (e + delta < radius * (1.0 - 1e-5)) {
        f(i, std::span<const Neighbour>(result_));
      } else {
        query(tree_, pos_[i], int(k), options_, own_, false);
        f(i, std::span<const Neighbour>(own_));
      }
    }
  }

 private:
  // result_ = the k smallest (dist2, index) keys among the first m candidates with cd2_ <= bound,
  // in no particular order, and kth_dist2_ their largest distance; false (result_ = every one of
  // them) when fewer than k are. On a surface the candidates' squared distances are about
  // uniform, so a histogram of kBuckets equal ranges of [0, bound] leaves only the bucket that
  // holds the k-th for a selection by key. Buckets are monotone in the distance, so the set is the
  // k smallest by key.
  bool select_within(std::size_t k, std::size_t m, float bound) {
    constexpr int kBuckets = 64;
    const float scale = float(kBuckets) / bound;
    result_.clear();
    if (!(scale > 0.0f) || !std::isfinite(scale)) {  // an infinite or a vanishing bound
      keys_.clear();
      for (std::size_t j = 0; j < m; ++j)
        if (cd2_[j] <= bound) keys_.push_back(neighbour_key(cd2_[j], candidates_[j].index));
      if (keys_.size() < k) {
        for (const std::uint64_t key : keys_) result_.push_back(neighbour_of_key(key));
        return false;
      }
      std::nth_element(keys_.begin(), keys_.begin() + std::ptrdiff_t(k - 1), keys_.end());
      for (std::size_t j = 0; j < k; ++j) result_.push_back(neighbour_of_key(keys_[j]));
      kth_dist2_ = result_.back().dist2;
      return true;
    }
    std::array<std::uint32_t, kBuckets + 1> count{};
    bucket_.resize(m);
    for (std::size_t j = 0; j < m; ++j) {
      const float d2 = cd2_[j];
      const int b = d2 <= bound ? std::min(kBuckets, int(d2 * scale)) : kBuckets + 1;
      bucket_[j] = std::uint8_t(b);
      if (b <= kBuckets) ++count[std::size_t(b)];
    }
    std::size_t below = 0;  // candidates in the buckets before `last`
    int last = 0;
    for (; last <= kBuckets && below + count[std::size_t(last)] < k; ++last)
      below += count[std::size_t(last)];
    if (last > kBuckets) {  // fewer than k within the bound
      for (std::size_t j = 0; j < m; ++j)
        if (bucket_[j] <= kBuckets) result_.push_back(Neighbour{candidates_[j].index, cd2_[j]});
      return false;
    }
    keys_.clear();
    for (std::size_t j = 0; j < m; ++j) {
      if (bucket_[j] < last)
        result_.push_back(Neighbour{candidates_[j].index, cd2_[j]});
      else if (bucket_[j] == last)
        keys_.push_back(neighbour_key(cd2_[j], candidates_[j].index));
    }
    const std::size_t need = k - below;  // 1..count[last]
    std::nth_element(keys_.begin(), keys_.begin() + std::ptrdiff_t(need - 1), keys_.end());
    for (std::size_t j = 0; j < need; ++j) result_.push_back(neighbour_of_key(keys_[j]));
    kth_dist2_ = neighbour_of_key(keys_[need - 1]).dist2;
    return true;
  }

  // Offsets from the tree's centre as the tree stores them.
  glm::vec3 local(const glm::dvec3& p) const {
    return glm::vec3(float(p.x - centre_.x), float(p.y - centre_.y), float(p.z - centre_.z));
  }
  static float dist2(const glm::vec3& a, const glm::vec3& b) {
    const float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
    float d2 = 0.0f;
    d2 += dx * dx;
    d2 += dy * dy;
    d2 += dz * dz;
    return d2;
  }

  const KdTree& tree_;
  const std::vector<glm::dvec3>& pos_;
  const NormalOptions& options_;
  glm::dvec3 centre_;
  double cap_;
  float cap2_;
  std::vector<Neighbour> first_, own_, candidates_, result_;
  std::vector<std::uint32_t> members_;
  std::vector<std::uint64_t> keys_;
  std::vector<float> cx_, cy_, cz_, cd2_;
  std::vector<std::uint8_t> bucket_, ring_;
  std::vector<Neighbour> sorted_;
  float kth_dist2_ = 0.0f;
};

// Fills `out` (allocated) for every point; k_of(i) is the neighbourhood size of pos index i.
template <class KOf>
void estimate_all(const Space& space, const NormalOptions& options, const KOf& k_of,
                  SurfaceEstimates& out) {
  const std::size_t n = space.pos.size();
  static_assert(kGrain % kGroupSize == 0);  // groups do not depend on the blocks
  parallel_for(n, kGrain, [&](std::size_t begin, std::size_t end) {
    std::vector<glm::dvec3> offsets;
    GroupSearch search(space.tree, space.pos, options);
    for (std::size_t g = begin; g < end; g += kGroupSize)
      search.run(
          std::span<const std::uint32_t>(space.visit).subspan(g, std::min(kGroupSize, end - g)),
          k_of, [&](std::size_t i, std::span<const Neighbour> neighbours) {
            estimate_point(space.pos, i, space.out(i), neighbours, options, offsets, out);
          });
  });
}

// The cloud's distinct positions, one point each (the first at each position).
PointCloud distinct_points(const PointCloud& cloud, const Coincident& co) {
  PointCloud out;
  out.positions.resize(co.positions());
  for (std::size_t e = 0; e < co.positions(); ++e) out.positions[e] = cloud.positions[co.first[e]];
  out.scans = cloud.scans;
  if (!cloud.scan_of_point.empty()) {
    out.scan_of_point.resize(co.positions());
    for (std::size_t e = 0; e < co.positions(); ++e)
      out.scan_of_point[e] = cloud.scan_of_point[co.first[e]];
  }
  return out;
}

// Estimates made over the distinct positions, given to every point at each position. A position
// whose copies alone fill its neighbourhood (at least as many as the distinct positions it used,
// or three points where it found too few) has coincident points: no normal.
SurfaceEstimates scatter(const SurfaceEstimates& d, const Coincident& co) {
  const std::size_t n = co.position_of.size();
  std::vector<std::uint32_t> copies(co.positions(), 0);
  for (std::uint32_t e : co.position_of) ++copies[e];
  SurfaceEstimates out;
  allocate(out, n, d.method);
  out.depth_levels = d.depth_levels;
  out.refit = d.refit;
  parallel_for(n, 4096, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const std::size_t e = co.position_of[i];
      const std::size_t used = d.k_used[e];  // the position itself included
      if (copies[e] > 1 &&
          (copies[e] >= used ||
           (d.status[e] == EstimateStatus::kTooFewNeighbours && copies[e] + used >= 4))) {
        out.status[i] = EstimateStatus::kCoincidentPoints;
        out.k_used[i] = static_cast<std::uint16_t>(std::min<std::size_t>(copies[e], 65535));
        continue;
      }
      out.normal[i] = d.normal[e];
      out.variation[i] = d.variation[e];
      out.status[i] = d.status[e];
      out.k_used[i] = d.k_used[e];
      if (d.has_curvature()) {
        out.k1[i] = d.k1[e];
        out.k2[i] = d.k2[e];
        out.dir1[i] = d.dir1[e];
        out.shape[i] = d.shape[e];
      }
    }
  });
  return out;
}

}  // namespace

glm::vec3 SurfaceEstimates::dir2(std::size_t i) const { return glm::cross(normal[i], dir1[i]); }

glm::mat3 SurfaceEstimates::shape_operator(std::size_t i) const {
  const std::array<float, 6>& s = shape[i];
  return glm::mat3(s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5]);
}

void SurfaceEstimates::flip(std::size_t i) {
  if (has_curvature()) {
    const glm::vec3 d2 = dir2(i);
    const float a = k1[i];
    k1[i] = -k2[i];
    k2[i] = -a;
    dir1[i] = d2;
    for (float& x : shape[i]) x = -x;
  }
  normal[i] = -normal[i];
}

std::array<std::size_t, 5> SurfaceEstimates::status_counts() const {
  std::array<std::size_t, 5> counts{};
  for (EstimateStatus s : status) ++counts[static_cast<std::size_t>(s)];
  return counts;
}

namespace {

// Automatic sizes: a point whose neighbourhood at its size lies on a line (no normal: e.g. 8
// neighbours along one terrace of a noise-free depth frame) is fitted again over twice as many,
// up to k_max, until they span a plane: the smallest such doubling of its size (the bias grows
// with the size). kJet's ill-conditioned quadrics keep their size and their PCA normal: over
// more neighbours a quadric straddles the terraces, which tilts its normal (office1's wall:
// 4.4 degrees RMS at 8 by PCA, 13.7 by the jet at 16). Returns how many points were fitted again.
std::size_t refit_collinear(const Space& space, const NormalOptions& options,
                            std::vector<std::uint16_t>& k, SurfaceEstimates& out) {
  const int k_max = int(std::min<std::size_t>(std::size_t(options.scale.k_max), space.pos.size()));
  std::vector<std::uint32_t> todo;
  for (std::size_t i = 0; i < space.pos.size(); ++i)
    if (out.status[space.out(i)] == EstimateStatus::kCollinear && k[i] < k_max)
      todo.push_back(std::uint32_t(i));
  const std::size_t refit = todo.size();
  while (!todo.empty()) {
    parallel_for(todo.size(), kGrain, [&](std::size_t begin, std::size_t end) {
      std::vector<Neighbour> neighbours;
      std::vector<glm::dvec3> offsets;
      for (std::size_t t = begin; t < end; ++t) {
        const std::size_t i = todo[t];
        k[i] = std::uint16_t(std::min(2 * int(k[i]), k_max));
        query(space.tree, space.pos[i], k[i], options, neighbours);
        estimate_point(space.pos, i, space.out(i), neighbours, options, offsets, out);
      }
    });
    std::erase_if(todo, [&](std::uint32_t i) {
      // Within a radius cap the neighbourhood may stop growing: no further refits then.
      return out.status[space.out(i)] != EstimateStatus::kCollinear || k[i] >= k_max ||
             out.k_used[space.out(i)] < k[i];
    });
  }
  return refit;
}

}  // namespace

// Fixed k for every point, or per-point sizes selected over the same space (k == 0).
static void estimate_space(const Space& space, const NormalOptions& options,
                           SurfaceEstimates& out) {
  if (options.k > 0) {
    estimate_all(
        space, options, [k = options.k](std::size_t) { return k; }, out);
    return;
  }
  std::vector<std::uint16_t> k = scales(space, options, &out.depth_levels);
  estimate_all(
      space, options, [&k](std::size_t i) { return int(k[i]); }, out);
  out.refit = refit_collinear(space, options, k, out);
}

SurfaceEstimates estimate_normals(const PointCloud& cloud, const NormalOptions& options,
                                  const KdTree* tree) {
  check_options(options);
  if (tree) check_tree(cloud, *tree);
  if (const Coincident co = find_coincident(cloud.positions); !co.all_distinct())
    return scatter(estimate_normals(distinct_points(cloud, co), options), co);
  const std::size_t n = cloud.size();
  SurfaceEstimates out;
  if (tree) {
    check_tree(cloud, *tree);
    allocate(out, n, options.method);
    const Space space{cloud.positions, *tree, morton_order(cloud.positions), nullptr, cloud};
    estimate_space(space, options, out);
    return out;
  }
  // Own tree: over the points in space-filling-curve order, so that neighbours are close in
  // memory too; the tree build (sequential) overlaps with the allocation of the results.
  const std::vector<std::uint32_t> order = morton_order(cloud.positions);
  std::vector<glm::dvec3> sorted(n);
  std::vector<std::uint32_t> identity(n);
  parallel_for(n, 4096, [&](std::size_t b, std::size_t e) {
    for (std::size_t t = b; t < e; ++t) {
      sorted[t] = cloud.positions[order[t]];
      identity[t] = static_cast<std::uint32_t>(t);
    }
  });
  KdTree own;
  tbb::parallel_invoke([&] { own = KdTree(sorted); }, [&] { allocate(out, n, options.method); });
  const Space space{sorted, own, std::move(identity), &order, cloud};
  estimate_space(space, options, out);
  return out;
}

SurfaceEstimates estimate_normals(const PointCloud& cloud, std::span<const std::uint16_t> k,
                                  const NormalOptions& options, const KdTree& tree) {
  check_tree(cloud, tree);
  if (k.size() != cloud.size())
    throw std::invalid_argument("estimate_normals: one neighbourhood size per point expected");
  NormalOptions o = options;
  o.k = 1;
  check_options(o);
  if (const Coincident co = find_coincident(cloud.positions); !co.all_distinct()) {
    const PointCloud d = distinct_points(cloud, co);
    std::vector<std::uint16_t> dk(co.positions());
    for (std::size_t e = 0; e < dk.size(); ++e) dk[e] = k[co.first[e]];
    return scatter(estimate_normals(d, dk, options, KdTree(d.positions)), co);
  }
  SurfaceEstimates out;
  allocate(out, cloud.size(), options.method);
  const Space space{cloud.positions, tree, morton_order(cloud.positions), nullptr, cloud};
  estimate_all(
      space, options, [&](std::size_t i) { return int(k[i]); }, out);
  return out;
}

std::vector<std::uint16_t> select_scales(const PointCloud& cloud, const NormalOptions& options,
                                         const KdTree& tree) {
  check_tree(cloud, tree);
  NormalOptions o = options;
  o.k = 0;
  check_options(o);
  if (const Coincident co = find_coincident(cloud.positions); !co.all_distinct()) {
    const PointCloud d = distinct_points(cloud, co);
    const std::vector<std::uint16_t> dk = select_scales(d, options, KdTree(d.positions));
    std::vector<std::uint16_t> k(cloud.size());
    for (std::size_t i = 0; i < k.size(); ++i) k[i] = dk[co.position_of[i]];
    return k;
  }
  return scales(Space{cloud.positions, tree, morton_order(cloud.positions), nullptr, cloud},
                options);
}

}  // namespace speclink
