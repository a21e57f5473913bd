// Building a SplatCloud (splat_cloud.h): radii, the spatial order, sheets and neighbour rows,
// the BVH; and the cloud's plain accessors. Plain compiler flags (splat_layout.h).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <limits>
#include <new>
#include <stdexcept>
#include <utility>

#ifdef __linux__
#include <sys/mman.h>
#endif

#include <tbb/parallel_invoke.h>

#include <glm/geometric.hpp>

#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/point_cloud.h"
#include "speclink/core/morton.h"
#include "speclink/core/parallel.h"
#include "speclink/core/rounding.h"
#include "speclink/geometry/splat_cloud.h"
#include "speclink/geometry/splat_layout.h"

namespace speclink {

void* detail::big_allocate(std::size_t bytes, std::size_t alignment) {
  constexpr std::size_t kHuge = std::size_t(2) << 20;
  const std::size_t align =
      bytes >= kHuge / 2 ? std::max(kHuge, alignment) : std::max<std::size_t>(64, alignment);
  const std::size_t size = (std::max<std::size_t>(bytes, 1) + align - 1) / align * align;
  void* p = std::aligned_alloc(align, size);
  if (!p) throw std::bad_alloc();
#ifdef __linux__
  if (align == kHuge) madvise(p, size, MADV_HUGEPAGE);  // a hint; failure is harmless
#endif
  return p;
}

void detail::big_free(void* p) noexcept { std::free(p); }

namespace {

bool finite3(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

detail::BigVector<SplatCloud::Splat> make_splats(std::span<const glm::dvec3> centres,
                                                 std::span<const glm::dvec3> normals,
                                                 std::span<const std::array<float, 6>> shapes) {
  if (normals.size() != centres.size())
    throw std::invalid_argument("SplatCloud: need one normal per centre");
  if (!shapes.empty() && shapes.size() != centres.size())
    throw std::invalid_argument("SplatCloud: shapes must be empty or one per centre");
  detail::BigVector<SplatCloud::Splat> splats(centres.size());
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const double len = glm::length(normals[i]);
    if (!finite3(centres[i]) || !finite3(normals[i]) || !(len > 0.0))
      throw std::invalid_argument("SplatCloud: non-finite centre or zero / non-finite normal");
    splats[i].centre = centres[i];
    splats[i].normal = glm::vec3(normals[i] / len);
    if (!shapes.empty()) {
      for (float v : shapes[i])
        if (!std::isfinite(v)) throw std::invalid_argument("SplatCloud: non-finite shape");
      splats[i].shape = shapes[i];
    }
  }
  return splats;
}

}  // namespace
SplatCloud SplatCloud::build(std::span<const glm::dvec3> centres,
                             std::span<const glm::dvec3> normals,
                             std::span<const std::array<float, 6>> shapes,
                             const SplatOptions& options) {
  if (options.k < 1 || !(options.radius_scale > 0.0) || std::isnan(options.max_radius_ratio))
    throw std::invalid_argument("SplatCloud: need k >= 1 and radius_scale > 0");
  if (centres.size() < 2) throw std::invalid_argument("SplatCloud: need at least 2 points");
  SplatCloud out;
  Layout& cloud = *out.layout_;
  cloud.surface_ = options.surface;
  cloud.splats_ = make_splats(centres, normals, shapes);
  cloud.sort_spatially();
  std::vector<glm::dvec3> sorted(cloud.splats_.size());
  for (std::size_t i = 0; i < sorted.size(); ++i) sorted[i] = cloud.splats_[i].centre;
  const KdTree tree(sorted);
  NeighbourTable table;
  tree.knn_self(options.k, SelfMatch::kExclude, table);
  const std::size_t n = cloud.splats_.size();
  std::vector<float> raw(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::span<const float> d2 = table.dist2s(i);
    raw[i] = float(options.radius_scale * std::sqrt(double(d2.back())));
  }
  parallel_for(n, 4096, [&](std::size_t begin, std::size_t end) {
    std::vector<float> r;
    for (std::size_t i = begin; i < end; ++i) {
      float radius = raw[i];
      if (options.max_radius_ratio > 0.0) {
        r.clear();
        for (std::uint32_t j : table.indices(i)) r.push_back(raw[j]);
        std::nth_element(r.begin(), r.begin() + std::ptrdiff_t(r.size() / 2), r.end());
        radius = std::min(radius, float(options.max_radius_ratio * double(r[r.size() / 2])));
      }
      cloud.splats_[i].radius = radius;
    }
  });
  cloud.finish(&tree);
  return out;
}

SplatCloud SplatCloud::build_with_radii(std::span<const glm::dvec3> centres,
                                        std::span<const glm::dvec3> normals,
                                        std::span<const std::array<float, 6>> shapes,
                                        std::span<const double> radii) {
  if (radii.size() != centres.size())
    throw std::invalid_argument("SplatCloud: need one radius per centre");
  SplatCloud out;
  Layout& cloud = *out.layout_;
  cloud.splats_ = make_splats(centres, normals, shapes);
  for (std::size_t i = 0; i < radii.size(); ++i) {
    if (!(radii[i] > 0.0) || !std::isfinite(radii[i]))
      throw std::invalid_argument("SplatCloud: radii must be positive");
    cloud.splats_[i].radius = float(radii[i]);
  }
  cloud.sort_spatially();
  cloud.finish(nullptr);
  return out;
}

SplatCloud SplatCloud::from_estimates(const PointCloud& cloud, const SurfaceEstimates& estimates,
                                      const SplatOptions& options) {
  if (estimates.size() != cloud.size())
    throw std::invalid_argument("SplatCloud: estimates do not match the cloud");
  std::vector<glm::dvec3> centres, normals;
  std::vector<std::array<float, 6>> shapes;
  std::vector<std::uint32_t> kept;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!has_normal(estimates.status[i])) continue;
    kept.push_back(std::uint32_t(i));
    centres.push_back(cloud.positions[i]);
    normals.push_back(glm::dvec3(estimates.normal[i]));
    std::array<float, 6> s{};
    if (estimates.has_curvature() && estimates.status[i] == EstimateStatus::kOk)
      s = estimates.shape[i];
    shapes.push_back(s);
  }
  if (centres.size() < 2 && cloud.size() >= 2) {
    // Say why (build's "need at least 2 points" would count the points without normals too).
    const std::array<std::size_t, 5> counts = estimates.status_counts();
    std::string why;
    for (std::size_t k = 0; k < counts.size(); ++k)
      if (counts[k] > 0 && !has_normal(EstimateStatus(k)))
        why += (why.empty() ? "" : ", ") + std::to_string(counts[k]) + " " +
               std::string(to_string(EstimateStatus(k)));
    throw std::invalid_argument("SplatCloud: splats need at least 2 points with normals; " +
                                std::to_string(centres.size()) + " of the " +
                                std::to_string(cloud.size()) + " have one (" + why + ")");
  }
  SplatCloud out = build(centres, normals, shapes, options);
  for (std::uint32_t& s : out.layout_->source_) s = kept[s];
  return out;
}
namespace {

// Order of the centres in which every aligned run of `leaf` indices is a leaf of a median-split
// k-d tree (longest axis of the range's box, split points at multiples of `leaf`): the runs
// become the clusters, spatially tighter than runs of the Morton order. Starts from the Morton
// order so that ties stay spatially coherent.
// Where kd_order splits the range [begin, end) of more than `leaf` indices: at a multiple of
// `leaf` from begin, near the middle. build_bvh rebuilds the same tree from it.
std::size_t kd_split(std::size_t begin, std::size_t end, std::size_t leaf) {
  return begin + (end - begin + leaf) / (2 * leaf) * leaf;
}

std::vector<std::uint32_t> kd_order(std::span<const glm::dvec3> centres, std::size_t leaf) {
  struct Item {
    glm::dvec3 p;
    std::uint32_t index;
  };
  const std::vector<std::uint32_t> morton = morton_order(centres);
  std::vector<Item> items(centres.size());
  parallel_for(items.size(), 1 << 16, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) items[i] = {centres[morton[i]], morton[i]};
  });
  // The two halves of a split are disjoint ranges, ordered in parallel above kSerial items: the
  // same order as one thread's (each step depends only on its range).
  constexpr std::size_t kSerial = 1 << 15;
  auto split = [&](auto& self, std::size_t begin, std::size_t end) -> void {
    const std::size_t m = end - begin;
    if (m <= leaf) return;
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
    for (std::size_t i = begin; i < end; ++i) {
      lo = glm::min(lo, items[i].p);
      hi = glm::max(hi, items[i].p);
    }
    const glm::dvec3 ext = hi - lo;
    const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : ext.y >= ext.z ? 1 : 2;
    const std::size_t mid = kd_split(begin, end, leaf);
    std::nth_element(items.begin() + std::ptrdiff_t(begin), items.begin() + std::ptrdiff_t(mid),
                     items.begin() + std::ptrdiff_t(end), [axis](const Item& a, const Item& b) {
                       return a.p[axis] < b.p[axis] ||
                              (a.p[axis] == b.p[axis] && a.index < b.index);
                     });
    if (m > kSerial) {
      tbb::parallel_invoke([&] { self(self, begin, mid); }, [&] { self(self, mid, end); });
    } else {
      self(self, begin, mid);
      self(self, mid, end);
    }
  };
  split(split, 0, items.size());
  std::vector<std::uint32_t> order(items.size());
  for (std::size_t i = 0; i < items.size(); ++i) order[i] = items[i].index;
  return order;
}

}  // namespace
void SplatCloud::Layout::sort_spatially() {
  const std::size_t n = splats_.size();
  std::vector<glm::dvec3> centres(n);
  for (std::size_t i = 0; i < n; ++i) centres[i] = splats_[i].centre;
  source_ = kd_order(centres, kClusterSize);
  // splats_[i] = old splats_[source_[i]], in place along the permutation's cycles (a second
  // array of huge pages costs more to fault in than the moves).
  std::vector<bool> placed(n, false);
  for (std::size_t start = 0; start < n; ++start) {
    if (placed[start]) continue;
    const Splat first = splats_[start];
    std::size_t i = start;
    for (;;) {
      placed[i] = true;
      const std::size_t j = source_[i];
      if (j == start) {
        splats_[i] = first;
        break;
      }
      splats_[i] = splats_[j];
      i = j;
    }
  }
  // The frame of the float copies: the bounding-box centre.
  glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
  for (const Splat& s : splats_) {
    lo = glm::min(lo, s.centre);
    hi = glm::max(hi, s.centre);
  }
  origin_ = n ? 0.5 * (lo + hi) : glm::dvec3(0.0);
}

void SplatCloud::Layout::finish(const KdTree* given_tree) {
  const std::size_t n = splats_.size();
  if (n > std::numeric_limits<std::uint32_t>::max() - 1)
    throw std::invalid_argument("SplatCloud: too many splats");
  KdTree own_tree;
  if (!given_tree) {
    std::vector<glm::dvec3> centres(n);
    for (std::size_t i = 0; i < n; ++i) centres[i] = splats_[i].centre;
    own_tree = KdTree(centres);
  }
  const KdTree& tree = given_tree ? *given_tree : own_tree;
  // Each overlapping pair (|p_i - p_j| < r_i + r_j) is found once, from the splat with the
  // larger radius (ties: the larger index; r_j < r_i || (r_j == r_i && j < i): i owns the pair),
  // whose query radius 2 r_i then covers it. The owner updates both splats' sheet bounds (each
  // side's own expression, so the same values as if each splat had visited the other) and
  // records the pair of their clusters: the rows need only those, a twentieth of the splat
  // pairs. Maxima by compare-and-swap, in any order, so the result does not depend on threads.
  auto raise = [](double& slot, double v) {
    std::atomic_ref<double> a(slot);
    double now = a.load(std::memory_order_relaxed);
    while (v > now && !a.compare_exchange_weak(now, v, std::memory_order_relaxed)) {
    }
  };
  std::vector<double> thickness(n, 0.0), reach(n);
  for (std::size_t i = 0; i < n; ++i) reach[i] = splats_[i].radius;
  constexpr std::size_t kGrain = 4096;  // a multiple of kClusterSize: blocks of whole clusters
  static_assert(kGrain % kClusterSize == 0);
  const std::size_t blocks = n == 0 ? 0 : (n - 1) / kGrain + 1;
  const std::size_t clusters = (n + kClusterSize - 1) / kClusterSize;
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> cluster_pairs(blocks);
  // met[d]: the last cluster that recorded a pair with cluster d, to skip most repeats (a block
  // may overwrite another's mark: a repeated pair, which the rows' unique() removes).
  std::vector<std::uint32_t> met(clusters, std::numeric_limits<std::uint32_t>::max());
  parallel_for(n, kGrain, [&](std::size_t begin, std::size_t end) {
    std::vector<Neighbour> found;
    std::vector<float> fx, fy, fz, fr;  // the candidates, relative to the query's centre
    std::vector<std::uint32_t> pick;
    auto& out = cluster_pairs[begin / kGrain];
    for (std::size_t c0 = begin; c0 < end; c0 += kClusterSize) {
      const std::uint32_t current = std::uint32_t(c0 / kClusterSize);
      const std::size_t c1 = std::min(end, c0 + kClusterSize);
      // One query for the cluster: a ball holding each of its splats' balls of radius 2 r_i
      // (unordered: the pairs feed maxima and sorted rows, whatever their order).
      glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
      for (std::size_t i = c0; i < c1; ++i) {
        lo = glm::min(lo, splats_[i].centre);
        hi = glm::max(hi, splats_[i].centre);
      }
      const glm::dvec3 mid = 0.5 * (lo + hi);
      double query = 0.0;
      for (std::size_t i = c0; i < c1; ++i)
        query =
            std::max(query, glm::length(splats_[i].centre - mid) + 2.0 * double(splats_[i].radius));
      tree.radius_unordered(mid, query * (1.0 + 1e-5), found);
      const std::size_t m = found.size();
      fx.resize(m);
      fy.resize(m);
      fz.resize(m);
      fr.resize(m);
      pick.resize(m);
      for (std::size_t k = 0; k < m; ++k) {
        const Splat& o = splats_[found[k].index];
        const glm::vec3 off(o.centre - mid);
        fx[k] = off.x;
        fy[k] = off.y;
        fz[k] = off.z;
        fr[k] = o.radius;
      }
      for (std::size_t i = c0; i < c1; ++i) {
        const Splat& s = splats_[i];
        const glm::dvec3 ni(s.normal);
        const double ri = s.radius;
        double h_i = 0.0, reach_i = ri;
        // Branch-free pre-filter: the splats i owns (exact: the same float radii; never i
        // itself) that are near in float (widened far beyond its rounding); then the exact test.
        const glm::vec3 xi(s.centre - mid);
        const float rf = s.radius;
        std::size_t count = 0;
        for (std::size_t k = 0; k < m; ++k) {
          const float dx = fx[k] - xi.x, dy = fy[k] - xi.y, dz = fz[k] - xi.z, sum = rf + fr[k];
          const bool near = (dx * dx + dy * dy) + dz * dz <= sum * sum * 1.001f;
          const bool owned = fr[k] < rf || (fr[k] == rf && found[k].index < i);
          pick[count] = std::uint32_t(k);
          count += std::size_t(near & owned);
        }
        for (std::size_t p = 0; p < count; ++p) {
          const Neighbour& nb = found[pick[p]];
          const Splat& o = splats_[nb.index];
          const glm::dvec3 d = o.centre - s.centre;
          const double rj = o.radius, sum = ri + rj;
          if (!(glm::dot(d, d) < sum * sum)) continue;
          const glm::dvec3 nj(o.normal), back = s.centre - o.centre;
          h_i = std::max(h_i, std::abs(glm::dot(d, ni)) + rj * glm::length(glm::cross(ni, nj)));
          reach_i = std::max(reach_i, glm::length(d) + rj);
          raise(thickness[nb.index],
                std::abs(glm::dot(back, nj)) + ri * glm::length(glm::cross(nj, ni)));
          raise(reach[nb.index], glm::length(back) + ri);
          const std::uint32_t dc = std::uint32_t(nb.index / kClusterSize);
          std::atomic_ref<std::uint32_t> mark(met[dc]);
          if (dc != current && mark.load(std::memory_order_relaxed) != current) {
            mark.store(current, std::memory_order_relaxed);
            out.emplace_back(current, dc);
          }
        }
        raise(thickness[i], h_i);
        raise(reach[i], reach_i);
      }
    }
  });

  glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
  for (const Splat& s : splats_) {
    lo = glm::min(lo, s.centre);
    hi = glm::max(hi, s.centre);
  }
  const glm::dvec3 half = n ? glm::max(hi - origin_, origin_ - lo) : glm::dvec3(0.0);
  extent_ = float(std::max({half.x, half.y, half.z}) * (1.0 + 1e-6));
  clusters_.assign(clusters, HotCluster{});
  sheets_.assign(n, Sheet{});
  parallel_for(n, kGrain, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const Splat& s = splats_[i];
      const double ri = s.radius;
      double h = thickness[i], far = reach[i];
      // Floor: rounding of hit points (~64 ulp of the coordinates) and of the float normal.
      const double coord =
          std::max({std::abs(s.centre.x), std::abs(s.centre.y), std::abs(s.centre.z)});
      h = std::max(h, 1e-6 * ri + 64.0 * std::numeric_limits<double>::epsilon() * coord);
      // The exact test's disk (disk_centre) is the centre rounded to a float offset: widen the
      // sheet by twice that rounding, so that points of the exact surface stay in it.
      const glm::dvec3 off = s.centre - origin_;
      const double rounding = 2.0 * std::sqrt(3.0) * 0x1p-24 *
                              std::max({std::abs(off.x), std::abs(off.y), std::abs(off.z)});
      h += rounding;
      far += rounding;
      HotCluster& hc = clusters_[i / kClusterSize];
      const std::size_t k = i % kClusterSize;
      const glm::vec3 c(s.centre - origin_);
      hc.cx[k] = c.x;
      hc.cy[k] = c.y;
      hc.cz[k] = c.z;
      hc.radius[k] = s.radius;
      hc.nx[k] = s.normal.x;
      hc.ny[k] = s.normal.y;
      hc.nz[k] = s.normal.z;
      sheets_[i] = {float(h * (1.0 + 1e-6)), float(far * (1.0 + 1e-6))};
    }
  });
  max_reach_ = 0.0;
  for (const Sheet& sh : sheets_) max_reach_ = std::max(max_reach_, double(sh.reach));
  // Cluster rows: the clusters of every splat overlapping one of the cluster's, and itself.
  std::vector<std::vector<std::uint32_t>> rows(clusters);
  for (const auto& block : cluster_pairs)
    for (const auto& [c, d] : block) {
      rows[c].push_back(d);
      rows[d].push_back(c);
    }
  cluster_pairs.clear();
  cluster_pairs.shrink_to_fit();
  parallel_for(clusters, 1024, [&](std::size_t begin, std::size_t end) {
    for (std::size_t c = begin; c < end; ++c) {
      std::vector<std::uint32_t>& row = rows[c];
      row.push_back(std::uint32_t(c));
      std::sort(row.begin(), row.end());
      row.erase(std::unique(row.begin(), row.end()), row.end());
      row.shrink_to_fit();
    }
  });
  // Compressed rows: 16-bit offsets from the first index, or both halves of each index.
  std::uint64_t units = 0;
  for (std::size_t c = 0; c < clusters; ++c) {
    const std::vector<std::uint32_t>& row = rows[c];
    const bool wide = row.back() - row.front() > 0xffffu;
    const std::uint64_t count = row.size() * (wide ? 2 : 1);
    if (units + count > std::numeric_limits<std::uint32_t>::max())
      throw std::invalid_argument("SplatCloud: too many overlapping pairs");
    HotCluster& hc = clusters_[c];
    hc.row_begin = std::uint32_t(units);
    hc.row_units = std::uint32_t(count);
    hc.row_base = wide ? kWide : row.front();
    units += count;
  }
  row_units_.resize(units);
  parallel_for(clusters, 1024, [&](std::size_t begin, std::size_t end) {
    for (std::size_t c = begin; c < end; ++c) {
      const HotCluster& hc = clusters_[c];
      std::uint16_t* out = row_units_.data() + hc.row_begin;
      for (std::uint32_t d : rows[c]) {
        if (hc.row_base == kWide) {
          *out++ = std::uint16_t(d & 0xffffu);
          *out++ = std::uint16_t(d >> 16);
        } else {
          *out++ = std::uint16_t(d - hc.row_base);
        }
      }
    }
  });
  build_bvh(rows);
}

namespace {

struct BuildBox {
  glm::dvec3 lo{std::numeric_limits<double>::infinity()},
      hi{-std::numeric_limits<double>::infinity()};
  void grow(const BuildBox& b) {
    lo = glm::min(lo, b.lo);
    hi = glm::max(hi, b.hi);
  }
  double half_area() const {
    const glm::dvec3 e = hi - lo;
    return e.x * e.y + e.y * e.z + e.z * e.x;
  }
};

}  // namespace

void SplatCloud::Layout::build_bvh(std::span<const std::vector<std::uint32_t>> rows) {
  nodes_.clear();
  const std::size_t n = splats_.size(), clusters = clusters_.size();
  if (clusters == 0) {
    bounds_lo_ = bounds_hi_ = origin_;
    box_extent_ = 0.0f;
    return;
  }
  // Cluster boxes relative to origin_: the disks the exact test meets (the float centre and
  // normal of the cluster, its float radius), whose extent along axis a is
  // r sqrt(n_b^2 + n_c^2) / |n|, padded by 1e-6 r (the float boxes are rounded outwards on top).
  // A thin splat (sheet thickness h <= kThinSheet r) also gets h |n_a| / |n| plus the rounding
  // of its centre to float: its box then holds every point within h of its plane and inside its
  // ball (|x - p| < r, p the double centre: |x_a - p_a| <= r sqrt(1 - n_a^2) + h |n_a|), which
  // is where the hit points whose shading blends it lie. A cluster whose row holds only thin
  // splats shades its hits from the clusters the ray tested (Tested, HotCluster::shade_tested).
  std::vector<std::uint8_t> is_thin(n);
  for (std::size_t j = 0; j < n; ++j) is_thin[j] = thin(j);
  std::vector<BuildBox> cluster_box(clusters);
  parallel_for(clusters, 1024, [&](std::size_t begin, std::size_t end) {
    for (std::size_t c = begin; c < end; ++c) {
      const HotCluster& h = clusters_[c];
      BuildBox& box = cluster_box[c];
      bool all_thin = true;
      for (std::uint32_t d : rows[c])
        for (std::size_t j = d * kClusterSize; j < d * kClusterSize + cluster_size(*this, d); ++j)
          all_thin = all_thin && is_thin[j];
      clusters_[c].shade_tested = all_thin;
      for (std::size_t k = 0; k < cluster_size(*this, c); ++k) {
        const glm::dvec3 centre(h.cx[k], h.cy[k], h.cz[k]), nrm(h.nx[k], h.ny[k], h.nz[k]);
        const double r = double(h.radius[k]) * (1.0 + 1e-6), len = glm::length(nrm);
        glm::dvec3 half = r / len *
                              glm::dvec3(std::sqrt(nrm.y * nrm.y + nrm.z * nrm.z),
                                         std::sqrt(nrm.x * nrm.x + nrm.z * nrm.z),
                                         std::sqrt(nrm.x * nrm.x + nrm.y * nrm.y)) +
                          1e-6 * r;
        if (is_thin[c * kClusterSize + k]) {
          const double sheet = sheets_[c * kClusterSize + k].thickness;
          const double rounding =
              0x1p-23 * std::max({std::abs(centre.x), std::abs(centre.y), std::abs(centre.z)});
          half += sheet / len * glm::abs(nrm) + rounding;
        }
        box.lo = glm::min(box.lo, centre - half);
        box.hi = glm::max(box.hi, centre + half);
      }
    }
  });
  // The binary k-d tree of sort_spatially (kd_order's splits, kd_split): refs >= 0 are binary
  // nodes, < 0 clusters ~ref.
  struct Binary {
    BuildBox box;
    std::int32_t left, right;
  };
  std::vector<Binary> binary;
  binary.reserve(clusters);
  auto box_of = [&](std::int32_t ref) -> const BuildBox& {
    return ref < 0 ? cluster_box[std::size_t(~ref)] : binary[std::size_t(ref)].box;
  };
  auto make = [&](auto& self, std::size_t begin, std::size_t end) -> std::int32_t {
    if (end - begin <= kClusterSize) return ~std::int32_t(begin / kClusterSize);
    const std::size_t mid = kd_split(begin, end, kClusterSize);
    const std::int32_t l = self(self, begin, mid), r = self(self, mid, end);
    Binary b{box_of(l), l, r};
    b.box.grow(box_of(r));
    binary.push_back(b);
    return std::int32_t(binary.size() - 1);
  };
  const std::int32_t root = make(make, 0, n);
  // Collapse to kBvhWidth-wide nodes, depth first (a node's first inner child follows it).
  constexpr int kW = int(kBvhWidth);
  using Kids = std::array<std::int32_t, kBvhWidth>;
  auto emit = [&](auto& self, Kids kids, int count) -> std::int32_t {
    for (;;) {  // expand the inner child of largest area until there are kW
      int pick = -1;
      for (int k = 0; k < count; ++k)
        if (kids[k] >= 0 &&
            (pick < 0 || box_of(kids[k]).half_area() > box_of(kids[pick]).half_area()))
          pick = k;
      if (count == kW || pick < 0) break;
      const Binary& b = binary[std::size_t(kids[pick])];
      kids[pick] = b.left;
      kids[count++] = b.right;
    }
    const std::int32_t index = std::int32_t(nodes_.size());
    nodes_.emplace_back();
    Kids child;
    child.fill(kNoChild);
    for (int k = 0; k < count; ++k) {
      const BuildBox& b = box_of(kids[k]);
      BvhNode& node = nodes_[std::size_t(index)];
      node.lo_x[k] = float_down(b.lo.x);
      node.lo_y[k] = float_down(b.lo.y);
      node.lo_z[k] = float_down(b.lo.z);
      node.hi_x[k] = float_up(b.hi.x);
      node.hi_y[k] = float_up(b.hi.y);
      node.hi_z[k] = float_up(b.hi.z);
      if (kids[k] < 0) {
        child[k] = kids[k];
      } else {
        const Binary& inner = binary[std::size_t(kids[k])];
        child[k] = self(self, Kids{inner.left, inner.right}, 2);
      }
    }
    BvhNode& node = nodes_[std::size_t(index)];
    for (int k = count; k < kW; ++k) {
      node.lo_x[k] = node.lo_y[k] = node.lo_z[k] = std::numeric_limits<float>::infinity();
      node.hi_x[k] = node.hi_y[k] = node.hi_z[k] = -std::numeric_limits<float>::infinity();
    }
    node.child = child;
    return index;
  };
  // An estimate: full nodes would need binary.size() / 7, and those near the leaves are not
  // full (about 5 children on average on the benchmark clouds).
  nodes_.reserve(binary.size() / 4 + 1);
  if (root < 0)
    emit(emit, Kids{root}, 1);
  else
    emit(emit, Kids{binary[std::size_t(root)].left, binary[std::size_t(root)].right}, 2);
  nodes_.shrink_to_fit();
  const BuildBox& all = box_of(root);
  box_extent_ = float_up(std::max({std::abs(all.lo.x), std::abs(all.lo.y), std::abs(all.lo.z),
                                   std::abs(all.hi.x), std::abs(all.hi.y), std::abs(all.hi.z)}));
  // World bounds: the float boxes' corners, plus the rounding of adding origin_.
  const double pad = 4.0 * std::numeric_limits<double>::epsilon() *
                     (std::max({std::abs(origin_.x), std::abs(origin_.y), std::abs(origin_.z)}) +
                      double(box_extent_));
  bounds_lo_ =
      origin_ + glm::dvec3(float_down(all.lo.x), float_down(all.lo.y), float_down(all.lo.z)) - pad;
  bounds_hi_ =
      origin_ + glm::dvec3(float_up(all.hi.x), float_up(all.hi.y), float_up(all.hi.z)) + pad;
}

SplatCloud::SplatCloud() : layout_(std::make_unique<Layout>()) {}
SplatCloud::~SplatCloud() = default;
SplatCloud::SplatCloud(const SplatCloud& other)
    : layout_(std::make_unique<Layout>(*other.layout_)) {}
SplatCloud& SplatCloud::operator=(const SplatCloud& other) {
  if (this != &other) layout_ = std::make_unique<Layout>(*other.layout_);
  return *this;
}
SplatCloud::SplatCloud(SplatCloud&&) noexcept = default;
SplatCloud& SplatCloud::operator=(SplatCloud&&) noexcept = default;

std::size_t SplatCloud::size() const { return layout_->splats_.size(); }
bool SplatCloud::empty() const { return layout_->splats_.empty(); }
const SplatCloud::Splat& SplatCloud::splat(std::size_t i) const { return layout_->splats_[i]; }
std::uint32_t SplatCloud::source(std::size_t i) const { return layout_->source_[i]; }
float SplatCloud::thickness(std::size_t i) const { return layout_->sheets_[i].thickness; }
float SplatCloud::reach(std::size_t i) const { return layout_->sheets_[i].reach; }
glm::dvec3 SplatCloud::bounds_lo() const { return layout_->bounds_lo_; }
glm::dvec3 SplatCloud::bounds_hi() const { return layout_->bounds_hi_; }
SplatOptions::Surface SplatCloud::surface() const { return layout_->surface_; }
void SplatCloud::set_surface(SplatOptions::Surface s) { layout_->surface_ = s; }
const SplatCloud::Layout& SplatCloud::layout() const { return *layout_; }

std::size_t SplatCloud::memory_bytes() const {
  const Layout& l = *layout_;
  return l.splats_.capacity() * sizeof(Layout::Splat) +
         l.clusters_.capacity() * sizeof(Layout::HotCluster) +
         l.sheets_.capacity() * sizeof(Layout::Sheet) +
         l.row_units_.capacity() * sizeof(std::uint16_t) +
         l.source_.capacity() * sizeof(std::uint32_t) +
         l.nodes_.capacity() * sizeof(Layout::BvhNode);
}

bool SplatCloud::Layout::thin(std::size_t i) const {
  return double(sheets_[i].thickness) <= kThinSheet * double(splats_[i].radius);
}

}  // namespace speclink
