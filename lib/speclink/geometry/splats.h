// Point clouds as splats (METHOD.md section 7): every point is a disk (centre, oriented normal,
// radius from the local spacing) with a linear normal field n_i(x) = n_i + S_i (x - p_i), S_i the
// point's shape operator (cloud/local_fit.h sign convention). In a Scene they are Embree user
// geometry; the functions here are the exact double-precision pieces the callbacks use.
//
// Radius: r_i = radius_scale * (distance from p_i to its k-th nearest other point). With the
// defaults (k = 8, radius_scale = 1.25) neighbouring disks overlap by about 3 spacings, enough
// to close uniformly sampled closed surfaces (tests/geometry/splats_test.cpp measures leaks);
// raise radius_scale for very uneven sampling. Radii are capped at max_radius_ratio x the
// median radius of the k neighbours, so isolated outliers stay small.
//
// Shading: at a point x on splat i the normal is the blend of the fields of every splat whose
// ball contains x, N(x) = sum_j w_j(x) n_j(x), w_j = (1 - |x - p_j|^2 / r_j^2)^2 (C1, zero at the
// rim), ns = N / |N|, and dn_dp its exact derivative (weights and normalization differentiated)
// restricted to the plane of splat i (hit_record.h). The blend depends on x only, not on which
// splat was hit, so it is continuous across splat boundaries up to the small jump of the hit
// point between overlapping planes. The candidates are the splats of the hit splat's cluster's
// precomputed neighbour clusters (those holding a splat j with |p_i - p_j| < r_i + r_j for
// some i of the cluster), which contain every splat that can cover a point of disk i. Where
// every splat of that row is thin, a Scene's kDisks shading takes the candidates from the
// clusters the ray's query tested instead (Tested), with the same result.
//
// Self-intersection: the splats that overlap form a sheet of thickness h_i about plane i (the
// largest distance of an overlapping disk from it). A hit on splat j is ignored when the ray
// origin lies in that sheet: |(o - p_j) . n_j| <= h_j and |o - p_j| <= reach_j (the farthest
// point of any disk overlapping j). So a ray leaving a splat surface never re-hits it at t ~ 0,
// whatever tnear; origins closer to the sheet than its thickness count as on it. Origins farther
// than max_reach() from a splat's centre skip the test (and the load of its sheet).
//
// Normals must be consistently oriented (cloud/orientation.h); blending opposite normals fails.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "speclink/geometry/hit_record.h"

namespace speclink {

class KdTree;
struct PointCloud;
struct SurfaceEstimates;

struct SplatOptions {
  int k = 8;                   // neighbour whose distance sets the radius (excluding the point)
  double radius_scale = 1.25;  // c in r_i = c * d_k(i)
  // Outliers: r_i is at most this times the median radius of its k neighbours (<= 0: no cap).
  // A stray scan point far from the surface would otherwise get a disk the size of the object,
  // overlapping (and thickening the sheet of) everything.
  double max_radius_ratio = 3.0;
  // The surface rays hit. kSmooth (default): the zero set of f(x) = sum_j w_j d_j(x) / sum_j w_j,
  // d_j the signed distance to splat j's osculating quadric n_j.(x - p_j) + (x - p_j)^T S_j
  // (x - p_j) / 2, found by Newton's method from the disk hit: continuous (C1) across splats,
  // second-order accurate, ng = grad f / |grad f| (what the connection solver differentiates).
  // kDisks: the flat disks themselves (faster; hit points jump between overlapping disks by
  // about r^2 curvature / 2, which breaks specular connections on coarse clouds).
  enum class Surface : std::uint8_t { kSmooth, kDisks };
  Surface surface = Surface::kSmooth;
};

namespace detail {
// Large arrays on transparent huge pages (Linux madvise; elsewhere plain aligned memory): the
// traversal reads splats at random over 100+ MB, where 4 KiB pages make every access a TLB miss.
void* big_allocate(std::size_t bytes, std::size_t alignment);  // alignment: a power of 2
void big_free(void* p) noexcept;
template <class T>
struct BigAllocator {
  using value_type = T;
  BigAllocator() = default;
  template <class U>
  BigAllocator(const BigAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(big_allocate(n * sizeof(T), alignof(T))); }
  void deallocate(T* p, std::size_t) noexcept { big_free(p); }
  friend bool operator==(const BigAllocator&, const BigAllocator&) { return true; }
};
template <class T>
using BigVector = std::vector<T, BigAllocator<T>>;
}  // namespace detail

class SplatCloud {
 public:
  // What shading needs of a splat, one cache line.
  struct alignas(64) Splat {
    glm::dvec3 centre{0.0};
    glm::vec3 normal{0.0f, 0.0f, 1.0f};  // unit
    float radius = 0.0f;
    std::array<float, 6> shape{};  // S_i: xx xy xz yy yz zz
  };
  // What the float pre-tests read of one splat (a copy out of its HotCluster): centre relative
  // to origin() in float, radius, normal (the same floats as Splat::normal).
  struct HotSplat {
    glm::vec3 centre{0.0f};
    float radius = 0.0f;
    glm::vec3 normal{0.0f, 0.0f, 1.0f};
  };
  // A ray in float relative to origin(), with the error bounds of the pre-test (see may_hit).
  struct FloatRay {
    glm::vec3 origin{0.0f}, dir{0.0f};
    float tnear = 0.0f;
    float margin_a = 0.0f;  // bound on the error of (c - o) . n
    float margin_b = 0.0f;  // bound on the error of d . n
    float margin_v = 0.0f;  // bound on the error of |a d - b (c - o)|, radius-free part
  };

  SplatCloud() = default;

  // Radii from the spacing (SplatOptions). normals: one per centre, oriented (normalized here);
  // shapes: empty (S = 0) or one per centre. Throws std::invalid_argument on size mismatches,
  // non-finite input, zero normals, k < 1, radius_scale <= 0, or fewer than 2 points.
  static SplatCloud build(std::span<const glm::dvec3> centres, std::span<const glm::dvec3> normals,
                          std::span<const std::array<float, 6>> shapes,
                          const SplatOptions& options = {});
  // The same with given radii (> 0); any number of points.
  static SplatCloud build_with_radii(std::span<const glm::dvec3> centres,
                                     std::span<const glm::dvec3> normals,
                                     std::span<const std::array<float, 6>> shapes,
                                     std::span<const double> radii);
  // Splats at the points of `cloud` whose estimate has a normal (has_normal(status)); shape
  // operators where the status is kOk and the estimates have curvature. The normals must
  // already be oriented. prim_id of hits is the cloud's point index.
  static SplatCloud from_estimates(const PointCloud& cloud, const SurfaceEstimates& estimates,
                                   const SplatOptions& options = {});

  std::size_t size() const { return splats_.size(); }
  bool empty() const { return splats_.empty(); }
  const Splat& splat(std::size_t i) const { return splats_[i]; }
  HotSplat hot(std::size_t i) const {
    const HotCluster& c = clusters_[i / kClusterSize];
    const std::size_t k = i % kClusterSize;
    return {{c.cx[k], c.cy[k], c.cz[k]}, c.radius[k], {c.nx[k], c.ny[k], c.nz[k]}};
  }
  // The self-intersection sheet of splat i (see above), read only by the exact test.
  struct Sheet {
    float thickness = 0.0f;  // h_i: the largest distance of an overlapping disk from plane i
    float reach = 0.0f;      // farthest point of any disk overlapping splat i, from its centre
  };
  const Sheet& sheet(std::size_t i) const { return sheets_[i]; }
  // The largest reach: origins farther than it from a splat's centre are never in its sheet.
  double max_reach() const { return max_reach_; }
  float thickness(std::size_t i) const { return sheets_[i].thickness; }
  // Farthest point of any disk overlapping splat i, from its centre.
  float reach(std::size_t i) const { return sheets_[i].reach; }

  // Clusters: splats kClusterSize c ... kClusterSize c + cluster_size(c) - 1 (the leaves of a
  // median-split k-d tree, so spatially tight) with their hot float data (SoA: what the
  // pre-test reads, in four cache lines, two aligned pairs) and the cluster's neighbour row;
  // the leaves of bvh(), pre-tested in SIMD (one AVX vector per field). 8 splats rather than 4
  // (session 9): half as many leaves to reach, and the tree a level shallower.
  static constexpr std::size_t kClusterSize = 8;
  struct alignas(128) HotCluster {
    std::array<float, kClusterSize> cx, cy, cz, radius, nx, ny, nz;
    // The cluster's neighbour row (see neighbours()): first unit, number of units, first index
    // or kWide. In the line of the normals, which the pre-test has just read, so shading finds
    // its row without another miss.
    std::uint32_t row_begin = 0, row_units = 0, row_base = 0;
    // Every splat of the row is thin (build_bvh): the shading of a hit on one of the cluster's
    // splats may blend over the clusters its ray tested (Tested) instead of the row.
    std::uint32_t shade_tested = 0;
  };
  static_assert(sizeof(HotCluster) == 32 * kClusterSize &&
                    offsetof(HotCluster, shade_tested) < 32 * kClusterSize,
                "a cluster is 7 float vectors and its row, 32 bytes per splat");
  std::size_t cluster_count() const { return clusters_.size(); }
  std::size_t cluster_size(std::size_t c) const {
    return std::min(kClusterSize, size() - c * kClusterSize);
  }
  const HotCluster& cluster(std::size_t c) const { return clusters_[c]; }
  // Cluster c's neighbour row, sorted: every cluster (c itself included) holding a splat that
  // overlaps one of c's (|p_i - p_j| < r_i + r_j), so every splat whose ball can contain a
  // point of one of c's disks. A range of std::uint32_t, stored as 16-bit offsets from the
  // row's first index (the spatial order keeps neighbours close) or, for the few rows spanning
  // more, as pairs of 16-bit halves.
  class NeighbourRow {
   public:
    class iterator {
     public:
      using value_type = std::uint32_t;
      using difference_type = std::ptrdiff_t;
      iterator() = default;
      iterator(const std::uint16_t* p, std::uint32_t base) : p_(p), base_(base) {}
      std::uint32_t operator*() const {
        return base_ == kWide ? std::uint32_t(p_[0]) | std::uint32_t(p_[1]) << 16 : base_ + p_[0];
      }
      iterator& operator++() {
        p_ += base_ == kWide ? 2 : 1;
        return *this;
      }
      iterator operator++(int) {
        iterator t = *this;
        ++*this;
        return t;
      }
      bool operator==(const iterator& o) const { return p_ == o.p_; }

     private:
      const std::uint16_t* p_ = nullptr;
      std::uint32_t base_ = 0;
    };
    NeighbourRow(const std::uint16_t* p, std::size_t units, std::uint32_t base)
        : p_(p), units_(units), base_(base) {}
    iterator begin() const { return {p_, base_}; }
    iterator end() const { return {p_ + units_, base_}; }
    std::size_t size() const { return base_ == kWide ? units_ / 2 : units_; }
    bool empty() const { return units_ == 0; }

   private:
    const std::uint16_t* p_;
    std::size_t units_;
    std::uint32_t base_;
  };
  static constexpr std::uint32_t kWide = 0xffffffffu;  // NeighbourRow base of wide rows
  // Where cluster c's row is stored (to prefetch it).
  const void* neighbours_address(std::size_t c) const {
    return row_units_.data() + clusters_[c].row_begin;
  }
  NeighbourRow neighbours(std::size_t c) const {
    const HotCluster& h = clusters_[c];
    return {row_units_.data() + h.row_begin, h.row_units, h.row_base};
  }
  // Splats are stored in spatial (k-d leaf) order so that overlapping splats sit close in memory;
  // splat i came from input point source(i), which is what hits report as prim_id.
  std::uint32_t source(std::size_t i) const { return source_[i]; }
  // The point HotSplat centres are relative to (bounding-box centre of the centres).
  const glm::dvec3& origin() const { return origin_; }
  // Heap bytes held (splats, hot copies, sheets and neighbour rows), without the Embree BVH.
  std::size_t memory_bytes() const;

  // The disk the exact tests intersect: they read the cluster (which the pre-test has just
  // loaded), not splat(i), so its centre is origin() + the float offset, within 1.1e-7 of the
  // cloud's extent of splat(i).centre (the sheet is widened by twice that); normal and radius
  // are splat(i)'s floats. Shading and the smooth surface use splat(i).centre.
  glm::dvec3 disk_centre(std::size_t i) const {
    const HotCluster& c = clusters_[i / kClusterSize];
    const std::size_t k = i % kClusterSize;
    return origin_ + glm::dvec3(glm::vec3(c.cx[k], c.cy[k], c.cz[k]));
  }
  glm::dvec3 normal_of(std::size_t i) const {
    const HotCluster& c = clusters_[i / kClusterSize];
    const std::size_t k = i % kClusterSize;
    return {c.nx[k], c.ny[k], c.nz[k]};
  }
  // Ray parameter of the crossing of splat i's disk, if any (no tnear/tfar/self test).
  std::optional<double> intersect_disk(std::size_t i, const Ray& ray) const {
    const glm::dvec3 centre = disk_centre(i), n = normal_of(i);
    const double radius = clusters_[i / kClusterSize].radius[i % kClusterSize];
    const double dn = glm::dot(ray.dir, n);
    if (dn == 0.0) return std::nullopt;
    const double t = glm::dot(centre - ray.origin, n) / dn;
    if (!std::isfinite(t)) return std::nullopt;
    const glm::dvec3 d = ray.origin + t * ray.dir - centre;
    if (glm::dot(d, d) > radius * radius) return std::nullopt;
    return t;
  }
  // Whether `origin` lies in the sheet of splat i (hits on i from there are ignored).
  bool in_sheet(std::size_t i, const glm::dvec3& origin) const {
    const glm::dvec3 d = origin - disk_centre(i);
    // Farther than any splat's reach (rays from the camera or the light): no need to load the
    // sheet.
    if (glm::dot(d, d) > max_reach_ * max_reach_) return false;
    const Sheet& sh = sheets_[i];
    const double reach = sh.reach;
    return std::abs(glm::dot(d, normal_of(i))) <= double(sh.thickness) &&
           glm::dot(d, d) <= reach * reach;
  }
  // A valid hit on splat i: crosses the disk, t in (tnear, tfar), origin not in its sheet.
  std::optional<double> hit_splat(std::size_t i, const Ray& ray) const {
    return hit_splat(i, ray, ray.tfar);
  }
  // The same with tfar replaced.
  std::optional<double> hit_splat(std::size_t i, const Ray& ray, double tfar) const {
    const std::optional<double> t = intersect_disk(i, ray);
    if (!t || !(*t > ray.tnear && *t < tfar) || in_sheet(i, ray.origin)) return std::nullopt;
    return t;
  }

  // Float pre-test (closest_hit and occluded run it before hit_splat). Conservative: false only
  // when hit_splat(i, ray, t) with t <= tfar is certainly empty; the margins bound the float
  // rounding of the inputs and of every operation (a = (c - o) . n, b = d . n, the disk test
  // |a d - b (c - o)| <= r |b| and tnear < a / b < tfar without a division). NaN passes.
  FloatRay float_ray(const Ray& ray) const;
  bool may_hit(std::size_t i, const FloatRay& r, float tfar) const {
    const HotSplat h = hot(i);
    const glm::vec3 w = h.centre - r.origin;
    float a = glm::dot(w, h.normal), b = glm::dot(r.dir, h.normal);
    if (b < 0.0f) {
      a = -a;
      b = -b;
    }
    constexpr float kU = 1.2e-7f;  // 2 ulp(1)
    // a / b < tfar and a / b > tnear, with tfar = inf or b = 0 never rejecting (either bound may
    // be negative: the error terms take its magnitude).
    const float btf = b * tfar, btn = b * r.tnear;
    if (a - btf > r.margin_a + r.margin_b * std::abs(tfar) + kU * (std::abs(a) + std::abs(btf)))
      return false;
    if (btn - a > r.margin_a + r.margin_b * std::abs(r.tnear) + kU * (std::abs(a) + std::abs(btn)))
      return false;
    const glm::vec3 v = a * r.dir - b * w;
    const float lim = h.radius * (b + r.margin_b) + r.margin_v;
    return !(glm::dot(v, v) > lim * lim * (1.0f + 1e-5f));
  }
  // may_hit for every splat of cluster c at once: bit k set iff may_hit(kClusterSize c + k, r,
  // tfar) (the same float operations, in SIMD), for k < cluster_size(c). depth (optional): the
  // float estimates (c - o) . n / (d . n) of the ray parameters, to test the nearest first.
  unsigned may_hit_cluster(std::size_t c, const FloatRay& r, float tfar,
                           float* depth = nullptr) const {
    using V = float __attribute__((vector_size(4 * kClusterSize)));
    using M = int __attribute__((vector_size(4 * kClusterSize)));
    const HotCluster& h = clusters_[c];
    // By reference: vectors as values would change the ABI with and without AVX (-Wpsabi).
    auto load = [](V& v, const std::array<float, kClusterSize>& a) {
      __builtin_memcpy(&v, a.data(), sizeof(v));
    };
    V nx, ny, nz, wx, wy, wz, rad;
    load(nx, h.nx);
    load(ny, h.ny);
    load(nz, h.nz);
    load(wx, h.cx);
    load(wy, h.cy);
    load(wz, h.cz);
    load(rad, h.radius);
    wx -= r.origin.x;
    wy -= r.origin.y;
    wz -= r.origin.z;
    V a = (wx * nx + wy * ny) + wz * nz;
    V b = (r.dir.x * nx + r.dir.y * ny) + r.dir.z * nz;
    const M neg = b < 0.0f;
    a = neg ? -a : a;
    b = neg ? -b : b;
    const V abs_a = a < 0.0f ? -a : a;
    constexpr float kU = 1.2e-7f;
    const V btf = b * tfar, btn = b * r.tnear;
    const V abs_btf = btf < 0.0f ? -btf : btf, abs_btn = btn < 0.0f ? -btn : btn;
    M ok = ~((a - btf) > (r.margin_a + r.margin_b * std::abs(tfar)) + kU * (abs_a + abs_btf));
    ok &= ~((btn - a) > (r.margin_a + r.margin_b * std::abs(r.tnear)) + kU * (abs_a + abs_btn));
    const V vx = a * r.dir.x - b * wx, vy = a * r.dir.y - b * wy, vz = a * r.dir.z - b * wz;
    const V lim = rad * (b + r.margin_b) + r.margin_v;
    ok &= ~(((vx * vx + vy * vy) + vz * vz) > lim * lim * (1.0f + 1e-5f));
    unsigned mask = 0;
    for (std::size_t k = 0; k < kClusterSize; ++k) mask |= unsigned(ok[k] & 1) << k;
    if (depth) {
      const V t = a / b;
      __builtin_memcpy(depth, &t, sizeof(t));
    }
    return mask & ((1u << cluster_size(c)) - 1u);
  }
  // The cloud's own BVH over its clusters, built with it: 8 children per node (four cache lines,
  // one AVX compare per slab), each child's box in float relative to origin(), rounded outwards.
  // A leaf child is a cluster, whose HotCluster is then all the leaf test reads, so
  // a Scene makes the whole cloud one Embree user primitive whose callbacks run this traversal
  // (rather than one primitive per cluster, where Embree's leaf record and the callback's dispatch
  // come before that line). The hierarchy is the k-d tree that ordered the clusters
  // (sort_spatially), collapsed to 8-wide nodes by expanding the child of largest surface area.
  // Node 0 is the root. 8-wide rather than 4: a ray waits on about one node miss per level, and
  // the wider tree has a third fewer levels (docs/benchmarks.md, session 9).
  static constexpr std::int32_t kNoChild = std::numeric_limits<std::int32_t>::min();
  static constexpr std::size_t kBvhWidth = 8;
  struct alignas(64) BvhNode {
    // Child k's box; an empty slot (child kNoChild) has lo = +inf, hi = -inf. The order of the
    // arrays matters: the traversal picks each axis's near and far planes by offset.
    std::array<float, kBvhWidth> lo_x, hi_x, lo_y, hi_y, lo_z, hi_z;
    std::array<std::int32_t, kBvhWidth> child;  // >= 0: node; < 0: cluster ~child; or kNoChild
    struct Box {
      glm::vec3 lo, hi;
    };
    Box box(std::size_t k) const {
      return {{lo_x[k], lo_y[k], lo_z[k]}, {hi_x[k], hi_y[k], hi_z[k]}};
    }
  };
  std::span<const BvhNode> bvh() const { return {nodes_.data(), nodes_.size()}; }
  // The box of every splat's disk, in world coordinates (outward-rounded doubles).
  const glm::dvec3& bounds_lo() const { return bounds_lo_; }
  const glm::dvec3& bounds_hi() const { return bounds_hi_; }
  // The nearest valid hit (hit_splat) with t < tfar over every splat, by the BVH: the same t as
  // the brute force over every splat. Candidates are pre-tested a cluster at a time in float,
  // nearest first, and the records a hit's shading reads are prefetched.
  struct SplatHit {
    double t = 0.0;
    std::uint32_t splat = 0;
  };
  // Thin splats: sheet thickness <= kThinSheet radii. Their boxes hold their sheet within their
  // ball, and a cluster whose row holds only thin splats has HotCluster::shade_tested.
  static constexpr double kThinSheet = 0.125;
  bool thin(std::size_t i) const {
    return double(sheets_[i].thickness) <= kThinSheet * double(splats_[i].radius);
  }
  // The leaves (clusters) a closest_hit query tested, in the order it tested them. Every cluster
  // whose box holds a point of the ray in (tnear, t] is tested, and a thin splat's box holds
  // every point of its sheet that lies in its ball (build_bvh), so these include every thin
  // splat whose ball holds the hit point: where the hit cluster has shade_tested, the kDisks
  // shading blends over them (lines the traversal has just read) instead of the hit cluster's
  // neighbour row. complete: no overflow.
  struct Tested {
    static constexpr std::uint32_t kSize = 64;
    std::uint32_t count = 0;
    bool complete = true;
    std::uint32_t cluster[kSize];
    void clear() {
      count = 0;
      complete = true;
    }
    void add(std::size_t c) {
      if (count < kSize)
        cluster[count++] = std::uint32_t(c);
      else
        complete = false;
    }
  };
  // tested (optional): cleared, then filled with the clusters tested.
  std::optional<SplatHit> closest_hit(const Ray& ray, double tfar, Tested* tested = nullptr) const;
  // closest_hit for many rays at once: queries[k].hit = closest_hit(*ray, tfar, tested) of each,
  // exactly (tested, if not null, filled the same). kInFlight traversals run interleaved, a node
  // or a cluster of each in turn, so that each ray's cache misses overlap the others' work (the
  // single traversal waits on almost every node); a finished one takes the next query.
  struct Query {
    const Ray* ray = nullptr;
    double tfar = 0.0;
    Tested* tested = nullptr;
    std::optional<SplatHit> hit;  // out
  };
  static constexpr int kInFlight = 8;
  void closest_hits(std::span<Query> queries) const;
  // Whether any splat has a valid hit (hit_splat) on `ray`.
  bool occluded(const Ray& ray) const;

  // Fills p = x, ng = n_i, ns, dn_dp and prim_id = source(i) for a point x on disk i.
  void shade(std::size_t i, const glm::dvec3& x, HitRecord& hit) const;
  // The hit of `ray` on the cloud's surface (SplatOptions::surface) given its crossing of disk i
  // at t: t, p, ng, ns, dn_dp and prim_id. kDisks: shade(i, o + t d). kSmooth: Newton steps on
  // f(o + t d) = 0 from t, at most kSmoothIterations, each blending over a splat whose ball holds
  // the iterate (found along the neighbour rows once it leaves splat i's; prim_id is that
  // splat's). Safeguarded: steps of at most r / 2 until a sign change brackets the root, then
  // bisection where Newton leaves the bracket; an iterate off the sheet (in no ball) goes back
  // half way. Falls back to the disk hit if the root is not found within kSmoothReach radii.
  // tested (optional): what closest_hit(ray, ...) filled when it found this hit; the kDisks
  // shading then blends over its clusters (the same record, found faster). disks: shade as
  // kDisks whatever surface() is.
  void surface_hit(std::size_t i, const Ray& ray, double t, HitRecord& hit,
                   const Tested* tested = nullptr, bool disks = false) const;
  SplatOptions::Surface surface() const { return surface_; }
  void set_surface(SplatOptions::Surface s) { surface_ = s; }
  // Nearest valid hit over all splats, shaded (reference for tests; the Scene uses closest_hit).
  std::optional<HitRecord> intersect_brute_force(const Ray& ray) const;
  // The smooth surface's implicit function f(x) (SplatOptions::kSmooth) summed over the given
  // splats (indices as in splat(i); the result is exact if they include every splat whose ball
  // holds x), or nullopt where none of their balls holds x. For tests and benchmarks.
  std::optional<double> implicit(const glm::dvec3& x,
                                 std::span<const std::uint32_t> candidates) const;
  // The same over every splat.
  std::optional<double> implicit_brute_force(const glm::dvec3& x) const;

 private:
  // Thickness, reach and neighbour rows from centres, normals, radii; tree: over the centres,
  // or null to build one. Fills the hot copies.
  void finish(const KdTree* tree);
  void sort_spatially();  // k-d leaf order of the centres (clusters); fills source_
  void build_bvh();       // nodes_ and bounds from the clusters (after finish's hot copies)
  // The leaf test of closest_hit: cluster c's splats against the ray, nearest first; lowers
  // tfar / tfar_f and sets best on a hit.
  void hit_cluster(std::size_t c, const Ray& ray, const FloatRay& fray, double& tfar, float& tfar_f,
                   std::optional<SplatHit>& best) const;

  detail::BigVector<Splat> splats_;
  detail::BigVector<HotCluster> clusters_;
  detail::BigVector<Sheet> sheets_;
  detail::BigVector<std::uint16_t> row_units_;
  detail::BigVector<BvhNode> nodes_;
  glm::dvec3 bounds_lo_{0.0}, bounds_hi_{0.0};
  float box_extent_ = 0.0f;  // the largest |coordinate| of any BVH box (relative to origin_)
  std::vector<std::uint32_t> source_;
  // Sums over the splats whose ball contains x (splat i's cluster's row): the normal field blend
  // and the implicit function f and its gradient.
  struct Blend {
    double w = 0.0, wd = 0.0;  // sum w_j, sum w_j d_j
    glm::dvec3 grad_w{0.0};    // sum grad w_j
    glm::dvec3 grad_wd{0.0};   // sum grad (w_j d_j)
    glm::dvec3 big_n{0.0};     // sum w_j n_j(x)
    glm::dmat3 jac{0.0};       // d big_n / dx
  };
  // Sums Blend over splats given one at a time, four at a time in SIMD (splats.cpp): the result
  // depends only on the sequence of splats, not on how it is batched.
  struct BlendSum;
  // The candidates found for a point x0, reusable within `slack` of it (blend()).
  struct BlendCache {
    static constexpr std::uint32_t kSize = 96;
    std::size_t anchor = std::size_t(-1);  // the i they were found for; kNone: empty
    glm::dvec3 x0{0.0};
    double slack = 0.0;
    std::uint32_t count = 0;
    std::uint32_t index[kSize];
  };
  // tested (complete, from closest_hit for the hit at x): candidates from its clusters rather than
  // the row of i's cluster; the same sums in the same order (ascending splat index).
  void blend(std::size_t i, const glm::dvec3& x, Blend& b, BlendCache* cache = nullptr,
             const Tested* tested = nullptr) const;
  // Bit k set if the ball of splat kClusterSize c + k may hold x (float, relative to origin(),
  // widened by margin).
  unsigned covers_cluster(std::size_t c, const glm::vec3& x, float margin) const;
  // Smooth hits: Newton steps, and how far (in radii of the disk hit) the root may lie from it.
  static constexpr int kSmoothIterations = 16;
  static constexpr double kSmoothReach = 6.0;
  static constexpr std::size_t kNone = std::size_t(-1);
  bool in_ball(std::size_t a, const glm::dvec3& x) const;  // |x - p_a| <= r_a
  // A splat whose ball holds x, walking the neighbour rows from a; kNone if none is found.
  std::size_t find_ball(std::size_t a, const glm::dvec3& x) const;
  void shade_blend(std::size_t i, const glm::dvec3& x, const Blend& b, const glm::dvec3* ng,
                   HitRecord& hit) const;

  glm::dvec3 origin_{0.0};
  SplatOptions::Surface surface_ = SplatOptions::Surface::kSmooth;
  float extent_ = 0.0f;     // max |c - origin| over the centres, per coordinate
  double max_reach_ = 0.0;  // the largest Sheet::reach
};

}  // namespace speclink
