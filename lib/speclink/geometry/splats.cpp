#include "speclink/geometry/splats.h"

// Compiled with -march=native (lib/CMakeLists.txt, SPECLINK_NATIVE): include no Eigen or PCL
// header here, directly or through a speclink header.

#include <algorithm>
#include <atomic>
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

#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat3x3.hpp>

#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/point_cloud.h"
#include "speclink/core/morton.h"
#include "speclink/core/parallel.h"
#include "speclink/core/rounding.h"

#ifdef EIGEN_WORLD_VERSION
#error "compiled with -march=native: Eigen's layouts would not match the precompiled libraries"
#endif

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

glm::dmat3 shape_matrix(const std::array<float, 6>& s) {
  // glm is column-major; the matrix is symmetric so the layout does not matter.
  return glm::dmat3(s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5]);
}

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
  SplatCloud cloud;
  cloud.surface_ = options.surface;
  cloud.splats_ = make_splats(centres, normals, shapes);
  cloud.sort_spatially();
  std::vector<glm::dvec3> sorted(cloud.size());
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
  return cloud;
}

SplatCloud SplatCloud::build_with_radii(std::span<const glm::dvec3> centres,
                                        std::span<const glm::dvec3> normals,
                                        std::span<const std::array<float, 6>> shapes,
                                        std::span<const double> radii) {
  if (radii.size() != centres.size())
    throw std::invalid_argument("SplatCloud: need one radius per centre");
  SplatCloud cloud;
  cloud.splats_ = make_splats(centres, normals, shapes);
  for (std::size_t i = 0; i < radii.size(); ++i) {
    if (!(radii[i] > 0.0) || !std::isfinite(radii[i]))
      throw std::invalid_argument("SplatCloud: radii must be positive");
    cloud.splats_[i].radius = float(radii[i]);
  }
  cloud.sort_spatially();
  cloud.finish(nullptr);
  return cloud;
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
  SplatCloud out = build(centres, normals, shapes, options);
  for (std::uint32_t& s : out.source_) s = kept[s];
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

void SplatCloud::sort_spatially() {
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

void SplatCloud::finish(const KdTree* given_tree) {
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
  build_bvh();
}

std::size_t SplatCloud::memory_bytes() const {
  return splats_.capacity() * sizeof(Splat) + clusters_.capacity() * sizeof(HotCluster) +
         sheets_.capacity() * sizeof(Sheet) + row_units_.capacity() * sizeof(std::uint16_t) +
         source_.capacity() * sizeof(std::uint32_t) + nodes_.capacity() * sizeof(BvhNode);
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

void SplatCloud::build_bvh() {
  nodes_.clear();
  const std::size_t n = size(), clusters = cluster_count();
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
      for (std::uint32_t d : neighbours(c))
        for (std::size_t j = d * kClusterSize; j < d * kClusterSize + cluster_size(d); ++j)
          all_thin = all_thin && is_thin[j];
      clusters_[c].shade_tested = all_thin;
      for (std::size_t k = 0; k < cluster_size(c); ++k) {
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

namespace {

// Stack-based traversal of a SplatCloud's BVH for one ray (FloatRay, relative to the cloud's
// origin). Each slab test is widened by eps in space: it bounds the float rounding of the ray's
// origin (from double) and of the boxes' and the slab parameters' arithmetic, so that no box is
// culled whose splats the exact double test would accept.
static_assert(offsetof(SplatCloud::BvhNode, lo_x) == 0 &&
                  offsetof(SplatCloud::BvhNode, hi_z) ==
                      5 * SplatCloud::kBvhWidth * sizeof(float) &&
                  offsetof(SplatCloud::BvhNode, child) == 6 * SplatCloud::kBvhWidth * sizeof(float),
              "traverse reads a node's boxes as 6 consecutive arrays of floats");
// One ray's traversal as a resumable state: step() runs one node (pushing the children the ray
// meets, going on to the nearest) or one leaf, so that several rays' traversals can be
// interleaved (SplatCloud::closest_hits) as well as run one after the other (traverse).
class Traversal {
 public:
  Traversal(const SplatCloud::FloatRay& r, float box_extent) : tnear_(r.tnear) {
    const float eps =
        2e-6f *
        (box_extent + std::max({std::abs(r.origin.x), std::abs(r.origin.y), std::abs(r.origin.z)}));
    for (int a = 0; a < 3; ++a) {
      const float d = r.dir[a];
      const bool neg = std::signbit(d);
      // A (near) zero component: a large finite reciprocal, so that no 0 x inf appears.
      const float dd = std::abs(d) < 1e-18f ? (neg ? -1e-18f : 1e-18f) : d;
      inv_[a] = 1.0f / dd;
      near_plane_[a] = 2 * kW * a + (neg ? kW : 0);  // float offset of lo_a (or hi_a) in a node
      far_plane_[a] = 2 * kW * a + (neg ? 0 : kW);
      near_o_[a] = r.origin[a] + (neg ? -eps : eps);
      far_o_[a] = r.origin[a] - (neg ? -eps : eps);
    }
  }
  // Ordered: children nearest first (closest hit). leaf(c) tests cluster c and may lower tfar;
  // it returns true to stop. False once the traversal is over.
  template <bool kOrdered, class Leaf>
  bool step(std::span<const SplatCloud::BvhNode> nodes, const SplatCloud::HotCluster* clusters,
            const float& tfar, Leaf&& leaf) {
    using V = float __attribute__((vector_size(4 * SplatCloud::kBvhWidth)));
    using M = int __attribute__((vector_size(4 * SplatCloud::kBvhWidth)));
    if (ref_ >= 0) {
      const SplatCloud::BvhNode& node = nodes[std::size_t(ref_)];
      const float* f = reinterpret_cast<const float*>(&node);
      // By reference: vectors as values would change the ABI with and without AVX (-Wpsabi).
      auto plane = [f](V& v, int offset) { __builtin_memcpy(&v, f + offset, sizeof(v)); };
      V nx, ny, nz, fx, fy, fz;
      plane(nx, near_plane_[0]);
      plane(ny, near_plane_[1]);
      plane(nz, near_plane_[2]);
      plane(fx, far_plane_[0]);
      plane(fy, far_plane_[1]);
      plane(fz, far_plane_[2]);
      nx = (nx - near_o_[0]) * inv_[0];
      ny = (ny - near_o_[1]) * inv_[1];
      nz = (nz - near_o_[2]) * inv_[2];
      fx = (fx - far_o_[0]) * inv_[0];
      fy = (fy - far_o_[1]) * inv_[1];
      fz = (fz - far_o_[2]) * inv_[2];
      V t0 = nx > ny ? nx : ny;
      t0 = t0 > nz ? t0 : nz;
      t0 = t0 > tnear_ ? t0 : tnear_ + V{};
      V t1 = fx < fy ? fx : fy;
      t1 = t1 < fz ? t1 : fz;
      const float tf = tfar;
      t1 = t1 < tf ? t1 : tf + V{};
      const M hit = t0 <= t1;
      Entry found[kW];
      int count = 0;
      for (int k = 0; k < kW; ++k) {
        if (!hit[k]) continue;
        const std::int32_t c = node.child[std::size_t(k)];
        const void* p = c >= 0 ? static_cast<const void*>(&nodes[std::size_t(c)])
                               : static_cast<const void*>(&clusters[std::size_t(~c)]);
        // Every line of the child (four, node or cluster).
        const std::size_t lines =
            (c >= 0 ? sizeof(SplatCloud::BvhNode) : sizeof(SplatCloud::HotCluster)) / 64;
        for (std::size_t line = 0; line < lines; ++line)
          __builtin_prefetch(static_cast<const char*>(p) + 64 * line);
        // Insertion, farthest first.
        int at = count++;
        if constexpr (kOrdered)
          for (; at > 0 && found[at - 1].t < t0[k]; --at) found[at] = found[at - 1];
        found[at] = {c, t0[k]};
      }
      if (count > 0) {
        for (int k = 0; k < count - 1; ++k) stack_[sp_++] = found[k];
        ref_ = found[count - 1].ref;
        return true;
      }
    } else if (leaf(std::size_t(~ref_))) {
      return false;
    }
    for (;;) {  // pop the next entry still in front of tfar
      if (sp_ == 0) return false;
      const Entry e = stack_[--sp_];
      if (e.t <= tfar) {
        ref_ = e.ref;
        return true;
      }
    }
  }

 private:
  static constexpr int kW = int(SplatCloud::kBvhWidth);
  struct Entry {
    std::int32_t ref;
    float t;
  };
  int near_plane_[3], far_plane_[3];
  float inv_[3], near_o_[3], far_o_[3];
  float tnear_;  // rounded down; may be negative (hits behind the origin)
  int sp_ = 0;
  std::int32_t ref_ = 0;  // the root
  // Depth <= 32 (the binary k-d depth for 2^32 splats), at most kW - 1 pushes per level.
  Entry stack_[32 * (kW - 1) + 1];
};

template <bool kOrdered, class Leaf>
void traverse(std::span<const SplatCloud::BvhNode> nodes, const SplatCloud::HotCluster* clusters,
              const SplatCloud::FloatRay& r, float box_extent, const float& tfar, Leaf&& leaf) {
  Traversal t(r, box_extent);
  while (t.step<kOrdered>(nodes, clusters, tfar, leaf)) {
  }
}

}  // namespace

void SplatCloud::hit_cluster(std::size_t c, const Ray& ray, const FloatRay& fray, double& tfar,
                             float& tfar_f, std::optional<SplatHit>& best) const {
  float depth[kClusterSize];
  unsigned mask = may_hit_cluster(c, fray, tfar_f, depth);
  if (!mask) return;
  const std::size_t first = c * kClusterSize;
  // The exact test reads the cluster's floats and the candidates' sheets (one miss); a hit's
  // splat record and row, which its shading reads, are prefetched when it is found.
  {
    // Only rays that start near the cluster test a sheet (in_sheet; its other splats lie
    // within about a reach of the first).
    const glm::dvec3 d = ray.origin - disk_centre(first);
    const double near = 2.0 * max_reach_;
    if (glm::dot(d, d) <= near * near) __builtin_prefetch(&sheets_[first]);
  }
  while (mask) {
    // Nearest estimate first (NaN last; ties in index order): a hit there usually lets the
    // pre-test with the lowered tfar reject the others without their double test.
    unsigned k = unsigned(__builtin_ctz(mask));
    for (unsigned rest = mask & (mask - 1); rest; rest &= rest - 1) {
      const unsigned l = unsigned(__builtin_ctz(rest));
      if (depth[l] < depth[k] || std::isnan(depth[k])) k = l;
    }
    mask &= ~(1u << k);
    const std::size_t j = first + k;
    if (const std::optional<double> t = hit_splat(j, ray, tfar)) {
      best = SplatHit{*t, std::uint32_t(j)};
      // For its shading: the row, unless the clusters tested will do.
      if (!clusters_[c].shade_tested) __builtin_prefetch(neighbours_address(c));
      __builtin_prefetch(&splats_[j]);
      __builtin_prefetch(&source_[j]);
      tfar = *t;
      tfar_f = float_up(*t);
      if (mask) mask &= may_hit_cluster(c, fray, tfar_f);
    }
  }
}

std::optional<SplatCloud::SplatHit> SplatCloud::closest_hit(const Ray& ray, double tfar,
                                                            Tested* tested) const {
  std::optional<SplatHit> best;
  if (tested) tested->clear();
  if (nodes_.empty() || !(tfar > ray.tnear)) return best;
  const FloatRay fray = float_ray(ray);
  float tfar_f = float_up(tfar);
  traverse<true>(nodes_, clusters_.data(), fray, box_extent_, tfar_f, [&](std::size_t c) {
    if (tested) tested->add(c);
    hit_cluster(c, ray, fray, tfar, tfar_f, best);
    return false;
  });
  return best;
}

void SplatCloud::closest_hits(std::span<Query> queries) const {
  // kInFlight traversals at once, a step (a node or a cluster) of each in turn: by the time a
  // ray's turn comes again, the lines its last step prefetched have arrived. A finished slot
  // takes the next query.
  struct Slot {
    Query* query;
    FloatRay fray;
    double tfar;
    float tfar_f;
    std::optional<Traversal> traversal;
  };
  Slot slots[kInFlight];
  int order[kInFlight];  // the slots running, in turn
  std::size_t next = 0;
  auto start = [&](Slot& slot) {
    while (next < queries.size()) {
      Query& q = queries[next++];
      q.hit.reset();
      if (q.tested) q.tested->clear();
      if (nodes_.empty() || !(q.tfar > q.ray->tnear)) continue;
      slot.query = &q;
      slot.fray = float_ray(*q.ray);
      slot.tfar = q.tfar;
      slot.tfar_f = float_up(q.tfar);
      slot.traversal.emplace(slot.fray, box_extent_);
      return true;
    }
    return false;
  };
  int running = 0;
  for (int k = 0; k < kInFlight && start(slots[k]); ++k) order[running++] = k;
  while (running > 0) {
    for (int k = 0; k < running;) {
      Slot& slot = slots[order[k]];
      Query& q = *slot.query;
      const bool more =
          slot.traversal->step<true>(nodes_, clusters_.data(), slot.tfar_f, [&](std::size_t c) {
            if (q.tested) q.tested->add(c);
            hit_cluster(c, *q.ray, slot.fray, slot.tfar, slot.tfar_f, q.hit);
            return false;
          });
      if (more || start(slot))
        ++k;
      else
        order[k] = order[--running];
    }
  }
}

bool SplatCloud::occluded(const Ray& ray) const {
  if (nodes_.empty() || !(ray.tfar > ray.tnear)) return false;
  const FloatRay fray = float_ray(ray);
  const float tfar_f = float_up(ray.tfar);
  bool found = false;
  traverse<false>(nodes_, clusters_.data(), fray, box_extent_, tfar_f, [&](std::size_t c) {
    for (unsigned mask = may_hit_cluster(c, fray, tfar_f); mask; mask &= mask - 1)
      if (hit_splat(c * kClusterSize + std::size_t(__builtin_ctz(mask)), ray)) return found = true;
    return false;
  });
  return found;
}

SplatCloud::FloatRay SplatCloud::float_ray(const Ray& ray) const {
  FloatRay r;
  const glm::dvec3 o = ray.origin - origin_;
  r.origin = glm::vec3(o);
  r.dir = glm::vec3(ray.dir);
  r.tnear = float_down(ray.tnear);
  // A bounds every coordinate of c - origin, o - origin and c - o; the double test's own
  // rounding (relative to the absolute coordinates) is covered by the last term.
  const double big = std::max({std::abs(origin_.x), std::abs(origin_.y), std::abs(origin_.z)});
  const double a =
      double(extent_) + std::max({std::abs(o.x), std::abs(o.y), std::abs(o.z)}) + 1e-8 * big;
  const double dlen = glm::length(ray.dir);
  // About 16x the worst-case float rounding (u = 2^-24) of each quantity (splats.h).
  r.margin_a = float(2e-6 * a);
  r.margin_b = float(1e-6 * dlen);
  r.margin_v = float(6e-6 * a * dlen);
  return r;
}

unsigned SplatCloud::covers_cluster(std::size_t c, const glm::vec3& x, float margin) const {
  using V = float __attribute__((vector_size(4 * kClusterSize)));
  using M = int __attribute__((vector_size(4 * kClusterSize)));
  const HotCluster& h = clusters_[c];
  V dx, dy, dz, lim;
  __builtin_memcpy(&dx, h.cx.data(), sizeof(V));
  __builtin_memcpy(&dy, h.cy.data(), sizeof(V));
  __builtin_memcpy(&dz, h.cz.data(), sizeof(V));
  __builtin_memcpy(&lim, h.radius.data(), sizeof(V));
  dx = x.x - dx;
  dy = x.y - dy;
  dz = x.z - dz;
  lim += margin;
  const M in = ((dx * dx + dy * dy) + dz * dz) <= lim * lim * (1.0f + 1e-5f);
  unsigned mask = 0;
  for (std::size_t k = 0; k < kClusterSize; ++k) mask |= unsigned(in[k] & 1) << k;
  return mask & ((1u << cluster_size(c)) - 1u);
}

// Blend's sums, lane k of each vector over the splats added at positions k mod 4; finish()
// adds the lanes as (0 + 1) + (2 + 3). A splat adds nothing where q <= 0 (x outside its ball)
// or q is NaN, as if skipped.
struct SplatCloud::BlendSum {
  using D = double __attribute__((vector_size(32)));
  glm::dvec3 x;
  D w{}, wd{}, gw[3]{}, gwd[3]{}, bn[3]{}, jac[3][3]{};
  alignas(32) double e[3][4], r2[4], n[3][4], sh[6][4];
  int staged = 0;

  explicit BlendSum(const glm::dvec3& at) : x(at) {}
  void add(const Splat& s) {
    const glm::dvec3 d = x - s.centre;
    for (int a = 0; a < 3; ++a) {
      e[a][staged] = d[a];
      n[a][staged] = s.normal[a];
    }
    r2[staged] = double(s.radius) * double(s.radius);
    for (int k = 0; k < 6; ++k) sh[k][staged] = s.shape[std::size_t(k)];
    if (++staged == 4) step();
  }
  void step() {
    // By reference (a vector returned by value changes the ABI with and without AVX).
    auto load = [](D& v, const double* p) { __builtin_memcpy(&v, p, sizeof(v)); };
    D ex, ey, ez, rr, sxx, sxy, sxz, syy, syz, szz, nx, ny, nz;
    load(ex, e[0]);
    load(ey, e[1]);
    load(ez, e[2]);
    load(rr, r2);
    load(sxx, sh[0]);
    load(sxy, sh[1]);
    load(sxz, sh[2]);
    load(syy, sh[3]);
    load(syz, sh[4]);
    load(szz, sh[5]);
    load(nx, n[0]);
    load(ny, n[1]);
    load(nz, n[2]);
    const D q = 1.0 - ((ex * ex + ey * ey) + ez * ez) / rr;
    const auto valid = q > 0.0;
    const D zero{};
    const D ww = valid ? q * q : zero;
    const D c = valid ? (-4.0 * q) / rr : zero;
    const D g[3] = {c * ex, c * ey, c * ez};
    const D se[3] = {(sxx * ex + sxy * ey) + sxz * ez, (sxy * ex + syy * ey) + syz * ez,
                     (sxz * ex + syz * ey) + szz * ez};
    const D f[3] = {nx + se[0], ny + se[1], nz + se[2]};
    const D dist = ((nx * ex + ny * ey) + nz * ez) + 0.5 * ((ex * se[0] + ey * se[1]) + ez * se[2]);
    const D S[3][3] = {{sxx, sxy, sxz}, {sxy, syy, syz}, {sxz, syz, szz}};
    w += ww;
    wd += valid ? ww * dist : zero;
    for (int a = 0; a < 3; ++a) {
      gw[a] += g[a];
      gwd[a] += valid ? ww * f[a] + dist * g[a] : zero;
      bn[a] += valid ? ww * f[a] : zero;
      for (int r = 0; r < 3; ++r)  // column a, row r: f_r g_a + w S_ar (glm::outerProduct)
        jac[a][r] += valid ? f[r] * g[a] + ww * S[a][r] : zero;
    }
    staged = 0;
  }
  void finish(Blend& b) {
    if (staged > 0) {
      for (int k = staged; k < 4; ++k) {  // inert lanes: outside their ball
        e[0][k] = 2.0;
        e[1][k] = e[2][k] = 0.0;
        r2[k] = 1.0;
        for (int a = 0; a < 3; ++a) n[a][k] = 0.0;
        for (int m = 0; m < 6; ++m) sh[m][k] = 0.0;
      }
      step();
    }
    auto sum = [](const D& v) { return (v[0] + v[1]) + (v[2] + v[3]); };
    b.w = sum(w);
    b.wd = sum(wd);
    for (int a = 0; a < 3; ++a) {
      b.grad_w[a] = sum(gw[a]);
      b.grad_wd[a] = sum(gwd[a]);
      b.big_n[a] = sum(bn[a]);
      for (int r = 0; r < 3; ++r) b.jac[a][r] = sum(jac[a][r]);
    }
  }
};

void SplatCloud::blend(std::size_t i, const glm::dvec3& x, Blend& b, BlendCache* cache,
                       const Tested* tested) const {
  BlendSum sum(x);
  // The candidates of an earlier call near x (Newton iterates): every splat whose ball reaches
  // within `slack` of x0, so every one whose ball holds x.
  if (cache && cache->anchor == i) {
    const glm::dvec3 dx = x - cache->x0;
    if (glm::dot(dx, dx) <= cache->slack * cache->slack) {
      for (std::uint32_t k = 0; k < cache->count; ++k) sum.add(splats_[cache->index[k]]);
      sum.finish(b);
      return;
    }
  }
  // Float pre-filter, a cluster at a time: skips only splats whose ball certainly misses x
  // (those add nothing), so the blend equals testing every splat of the row in double. First
  // every cluster's mask, prefetching the records of the splats that pass (independent misses),
  // then the sums. With a cache, the filter is widened by its slack and what passes is kept.
  const glm::dvec3 xo = x - origin_;
  const glm::vec3 xf(xo);
  float margin =
      float(4e-6 * (double(extent_) + std::max({std::abs(xo.x), std::abs(xo.y), std::abs(xo.z)})));
  if (tested && tested->complete && !cache && clusters_[i / kClusterSize].shade_tested) {
    // The clusters the ray's traversal tested (in cache): every splat that passes, in ascending
    // order, as the row would give them.
    std::uint32_t pass[Tested::kSize * kClusterSize];
    std::size_t count = 0;
    for (std::uint32_t k = 0; k < tested->count; ++k) {
      const std::uint32_t c = tested->cluster[k];
      for (unsigned m = covers_cluster(c, xf, margin); m; m &= m - 1) {
        const std::uint32_t j = c * std::uint32_t(kClusterSize) + unsigned(__builtin_ctz(m));
        __builtin_prefetch(&splats_[j]);
        std::size_t at = count++;
        for (; at > 0 && pass[at - 1] > j; --at) pass[at] = pass[at - 1];
        pass[at] = j;
      }
    }
    for (std::size_t k = 0; k < count; ++k) sum.add(splats_[pass[k]]);
    sum.finish(b);
    return;
  }
  const NeighbourRow row = neighbours(i / kClusterSize);
  // Independent cache misses first (the rows of random hits are rarely cached): each row
  // cluster's first two lines, its centres and radii.
  for (std::uint32_t c : row) {
    __builtin_prefetch(&clusters_[c]);
    __builtin_prefetch(reinterpret_cast<const char*>(&clusters_[c]) + 64);
  }
  if (cache) {
    cache->anchor = kNone;
    cache->x0 = x;
    cache->slack = 0.0625 * double(splats_[i].radius);
    cache->count = 0;
    margin += float(cache->slack);
  }
  constexpr std::size_t kBatch = 64;
  std::uint32_t pass[kBatch];
  std::size_t count = 0;
  bool fits = true;
  auto flush = [&] {
    for (std::size_t k = 0; k < count; ++k) {
      sum.add(splats_[pass[k]]);
      if (cache && fits) {
        if (cache->count < BlendCache::kSize)
          cache->index[cache->count++] = pass[k];
        else
          fits = false;
      }
    }
    count = 0;
  };
  for (std::uint32_t c : row) {
    for (unsigned m = covers_cluster(c, xf, margin); m; m &= m - 1) {
      const std::uint32_t j = c * std::uint32_t(kClusterSize) + unsigned(__builtin_ctz(m));
      __builtin_prefetch(&splats_[j]);
      pass[count++] = j;
    }
    if (count > kBatch - kClusterSize) flush();
  }
  flush();
  sum.finish(b);
  if (cache && fits) cache->anchor = i;
}

void SplatCloud::shade_blend(std::size_t i, const glm::dvec3& x, const Blend& b,
                             const glm::dvec3* ng, HitRecord& hit) const {
  const Splat& si = splats_[i];
  hit.prim_id = source_[i];
  hit.p = x;
  hit.ng = ng ? *ng : glm::normalize(glm::dvec3(si.normal));
  glm::dvec3 big_n = b.big_n;
  glm::dmat3 jac = b.jac;
  double len = glm::length(big_n);
  if (!(len > 1e-200)) {  // x on the rim of an isolated splat: its own field
    const glm::dmat3 shape = shape_matrix(si.shape);
    big_n = glm::dvec3(si.normal) + shape * (x - si.centre);
    jac = shape;
    len = glm::length(big_n);
  }
  hit.ns = big_n / len;
  hit.dn_dp = tangent_shape_operator(jac, len, hit.ns, hit.ng);
}

void SplatCloud::shade(std::size_t i, const glm::dvec3& x, HitRecord& hit) const {
  Blend b;
  blend(i, x, b);
  shade_blend(i, x, b, nullptr, hit);
}

void SplatCloud::surface_hit(std::size_t i, const Ray& ray, double t, HitRecord& hit,
                             const Tested* tested, bool disks) const {
  Blend b;
  const glm::dvec3 x_disk = ray.origin + t * ray.dir;
  if (disks || surface_ == SplatOptions::Surface::kDisks) {
    blend(i, x_disk, b, nullptr, tested);
    hit.t = t;
    shade_blend(i, x_disk, b, nullptr, hit);
    return;
  }
  const double r = double(splats_[i].radius);
  const double dir_len = glm::length(ray.dir);
  // Converged when f is at the rounding level of the coordinates or 1e-13 of the splat size.
  const double f_tol = std::max(
      1e-13 * r, 8e-16 * std::max({std::abs(x_disk.x), std::abs(x_disk.y), std::abs(x_disk.z)}));
  // Start from the ray's crossing of splat i's own osculating quadric (its neighbours' nearly
  // agree, so f is already small there): d_i(o + t d) = a t^2 + b t + c, the root nearest the
  // disk hit by Newton from it (one blend evaluation fewer than starting on the disk).
  double tk = t;
  {
    const Splat& s = splats_[i];
    const glm::dmat3 shape = shape_matrix(s.shape);
    const glm::dvec3 n(s.normal), e0 = x_disk - s.centre;
    const glm::dvec3 se0 = shape * e0, sd = shape * ray.dir;
    const double qa = 0.5 * glm::dot(ray.dir, sd);
    const double qb = glm::dot(n, ray.dir) + glm::dot(ray.dir, se0);
    double u = 0.0;  // t - t_disk; d_i(u) = qa u^2 + qb u + qc
    const double qc = glm::dot(n, e0) + 0.5 * glm::dot(e0, se0);
    for (int it = 0; it < 4; ++it) {
      const double slope = 2.0 * qa * u + qb;
      if (!(std::abs(slope) > 0.0)) break;
      u -= (qa * u * u + qb * u + qc) / slope;
    }
    if (std::isfinite(u) && std::abs(u) * dir_len <= 0.5 * r) tk = t + u;
  }
  glm::dvec3 x = ray.origin + tk * ray.dir;
  bool ok = false;
  glm::dvec3 grad(0.0);
  // blend(a, x) is exact while x is in splat a's ball; when an iterate leaves it (oblique rays
  // on misregistered scans meet the blended sheet radii away from the disk), move on to a
  // splat whose ball holds x.
  std::size_t a = i;
  BlendCache cache;
  // Newton's method, safeguarded: where f wiggles along an oblique ray (the blend of layers a
  // fraction of r apart), a Newton step can shoot off or stall. Until a sign change brackets
  // the root, steps longer than r / 2 become r / 2 towards where the disk's orientation puts
  // the surface; once bracketed, steps that leave the bracket bisect it.
  const double max_step = 0.5 * r / dir_len;
  double sigma = 0.0;  // march direction in t, from the first f
  double t_prev = 0.0, f_prev = 0.0;
  bool have_prev = false, bracketed = false;
  double t_pos = 0.0, t_neg = 0.0;  // bracket: f(t_pos) > 0 > f(t_neg)
  for (int it = 0; it < kSmoothIterations; ++it) {
    if (!in_ball(a, x)) {
      const std::size_t found = find_ball(a, x);
      if (found == kNone) {
        // Off the sheet (no ball holds x): back half way to the last iterate.
        if (!have_prev) break;
        tk = 0.5 * (tk + t_prev);
        x = ray.origin + tk * ray.dir;
        continue;
      }
      a = found;
    }
    blend(a, x, b, &cache);
    if (!(b.w > 0.0)) break;
    const double f = b.wd / b.w;
    grad = (b.grad_wd - f * b.grad_w) / b.w;
    if (std::abs(f) <= f_tol) {
      ok = true;
      break;
    }
    if (!std::isfinite(f)) break;
    if (bracketed) {
      (f > 0.0 ? t_pos : t_neg) = tk;
    } else if (have_prev && (f > 0.0) != (f_prev > 0.0)) {
      bracketed = true;
      t_pos = f > 0.0 ? tk : t_prev;
      t_neg = f > 0.0 ? t_prev : tk;
    }
    if (sigma == 0.0) {
      const double dn = glm::dot(ray.dir, glm::dvec3(splats_[i].normal));
      sigma = (f > 0.0) != (dn > 0.0) ? 1.0 : -1.0;  // f falls along the ray where d . n < 0
    }
    t_prev = tk;
    f_prev = f;
    have_prev = true;
    const double slope = glm::dot(grad, ray.dir);
    const bool steep = std::abs(slope) > 1e-3 * glm::length(grad) * dir_len;
    double next = steep ? tk - f / slope : std::numeric_limits<double>::quiet_NaN();
    if (bracketed) {
      if (!(next > std::min(t_pos, t_neg) && next < std::max(t_pos, t_neg)))
        next = 0.5 * (t_pos + t_neg);
    } else if (!(std::abs(next - tk) <= max_step)) {
      next = tk + sigma * max_step;
    }
    tk = next;
    x = ray.origin + tk * ray.dir;
    if (!(glm::length(x - x_disk) <= kSmoothReach * r)) break;
  }
  const double glen = glm::length(grad);
  if (!ok || !(glen > 0.0) || !(tk > ray.tnear && tk < ray.tfar)) {
    blend(i, x_disk, b, nullptr, tested);
    hit.t = t;
    shade_blend(i, x_disk, b, nullptr, hit);
    return;
  }
  const glm::dvec3 ng = grad / glen;
  hit.t = tk;
  shade_blend(a, x, b, &ng, hit);
}

bool SplatCloud::in_ball(std::size_t a, const glm::dvec3& x) const {
  const Splat& s = splats_[a];
  const glm::dvec3 e = x - s.centre;
  return glm::dot(e, e) <= double(s.radius) * double(s.radius);
}

std::size_t SplatCloud::find_ball(std::size_t a, const glm::dvec3& x) const {
  // Greedy walk over the neighbour rows towards the splat with the smallest |x - p_j| / r_j
  // (float ranking, double check of the winner); a handful of steps at most in practice.
  const glm::vec3 xf(x - origin_);
  auto ratio = [&](std::size_t j) {
    const HotSplat h = hot(j);
    const glm::vec3 d = xf - h.centre;
    return glm::dot(d, d) / (h.radius * h.radius);
  };
  float best = ratio(a);
  for (int step = 0; step < 8; ++step) {
    std::size_t next = a;
    for (std::uint32_t c : neighbours(a / kClusterSize))
      for (std::size_t j = c * kClusterSize; j < c * kClusterSize + cluster_size(c); ++j) {
        const float q = ratio(j);
        if (q < best) {
          best = q;
          next = j;
        }
      }
    if (next == a) return kNone;
    a = next;
    if (in_ball(a, x)) return a;
  }
  return kNone;
}

std::optional<double> SplatCloud::implicit(const glm::dvec3& x,
                                           std::span<const std::uint32_t> candidates) const {
  double w_sum = 0.0, wd = 0.0;
  for (std::uint32_t j : candidates) {
    const Splat& s = splats_[j];
    const glm::dvec3 e = x - s.centre;
    const double q = 1.0 - glm::dot(e, e) / (double(s.radius) * double(s.radius));
    if (!(q > 0.0)) continue;
    const glm::dvec3 n(s.normal);
    w_sum += q * q;
    wd += q * q * (glm::dot(n, e) + 0.5 * glm::dot(e, shape_matrix(s.shape) * e));
  }
  if (!(w_sum > 0.0)) return std::nullopt;
  return wd / w_sum;
}

std::optional<double> SplatCloud::implicit_brute_force(const glm::dvec3& x) const {
  std::vector<std::uint32_t> all(size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = std::uint32_t(i);
  return implicit(x, all);
}

std::optional<HitRecord> SplatCloud::intersect_brute_force(const Ray& ray) const {
  Ray r = ray;
  std::size_t best = size();
  for (std::size_t i = 0; i < size(); ++i) {
    if (const std::optional<double> t = hit_splat(i, r)) {
      r.tfar = *t;
      best = i;
    }
  }
  if (best == size()) return std::nullopt;
  HitRecord hit;
  surface_hit(best, ray, r.tfar, hit);
  return hit;
}

}  // namespace speclink
