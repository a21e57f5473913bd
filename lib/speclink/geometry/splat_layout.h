// A SplatCloud's storage, by who reads it (docs/architecture.md, "Splats"). Private to the splat
// sources: splat_build.cpp and splat_inspect.cpp (plain flags), splat_traversal.cpp and
// splat_shading.cpp (SPECLINK_NATIVE: -march=native). Data and declarations only: each member
// function is defined in the one source that uses it, the kernels of the native sources
// `inline` there, and the few helpers several sources use are static (each source compiles its
// own copy). So no inline function is compiled with the native flags in one translation unit
// and without them in another (the NativeCode test checks the objects).
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "speclink/geometry/hit_record.h"
#include "speclink/geometry/splat_cloud.h"
#include "speclink/geometry/splat_inspect.h"

namespace speclink {

class KdTree;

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

struct SplatCloud::Layout {
  using Splat = SplatCloud::Splat;
  static constexpr std::size_t kClusterSize = splat_inspect::kClusterSize;
  static constexpr std::size_t kBvhWidth = splat_inspect::kBvhWidth;
  static constexpr std::int32_t kNoChild = splat_inspect::kNoChild;

  // Clusters: 8 splats (the leaves of a median-split k-d tree, so spatially tight) with the hot
  // float data the pre-test reads, SoA in four cache lines (one AVX vector per field), and the
  // cluster's neighbour row. 8 rather than 4: half as many leaves to reach, a level shallower.
  struct alignas(128) HotCluster {
    std::array<float, kClusterSize> cx, cy, cz, radius, nx, ny, nz;  // centre - origin_
    // The neighbour row: first unit, number of units, first index or kWide. In the line of the
    // normals, which the pre-test has just read, so shading finds its row without another miss.
    std::uint32_t row_begin = 0, row_units = 0, row_base = 0;
    // Every splat of the row is thin: hits on the cluster are shaded from the clusters their
    // ray tested (Tested) instead of the row.
    std::uint32_t shade_tested = 0;
  };
  static_assert(sizeof(HotCluster) == 32 * kClusterSize &&
                    offsetof(HotCluster, shade_tested) < 32 * kClusterSize,
                "a cluster is 7 float vectors and its row, 32 bytes per splat");
  // Rows are 16-bit offsets from the row's first index (the spatial order keeps neighbours
  // close) or, for the few rows spanning more (row_base kWide), pairs of 16-bit halves.
  static constexpr std::uint32_t kWide = 0xffffffffu;

  // The self-intersection sheet of a splat, read by the exact test only.
  struct Sheet {
    float thickness = 0.0f;  // h_i: the largest distance of an overlapping disk from plane i
    float reach = 0.0f;      // farthest point of any disk overlapping splat i, from its centre
  };
  // Thin splats: sheet thickness <= kThinSheet radii. Their boxes hold their sheet within their
  // ball, and a cluster whose row holds only thin splats has HotCluster::shade_tested.
  static constexpr double kThinSheet = 0.125;

  // The cloud's own BVH over its clusters: 8 children per node (four cache lines, one AVX
  // compare per slab), boxes in float relative to origin_, rounded outwards. It is the k-d tree
  // that ordered the clusters, collapsed by expanding the child of largest surface area; 8-wide
  // rather than 4: a ray waits on about one node miss per level, and the tree has a third fewer.
  struct alignas(64) BvhNode {
    // Child k's box; an empty slot (child kNoChild) has lo = +inf, hi = -inf. The order of the
    // arrays matters: the traversal picks each axis's near and far planes by offset.
    std::array<float, kBvhWidth> lo_x, hi_x, lo_y, hi_y, lo_z, hi_z;
    std::array<std::int32_t, kBvhWidth> child;  // >= 0: node; < 0: cluster ~child; or kNoChild
  };

  // What the float pre-tests read of one splat (a copy out of its HotCluster).
  struct HotSplat {
    glm::vec3 centre{0.0f};  // relative to origin_
    float radius = 0.0f;
    glm::vec3 normal{0.0f, 0.0f, 1.0f};
  };
  // A ray in float relative to origin_, with the error bounds of the pre-test (may_hit).
  struct FloatRay {
    glm::vec3 origin{0.0f}, dir{0.0f};
    float tnear = 0.0f;
    float margin_a = 0.0f;  // bound on the error of (c - o) . n
    float margin_b = 0.0f;  // bound on the error of d . n
    float margin_v = 0.0f;  // bound on the error of |a d - b (c - o)|, radius-free part
  };

  // Sums over the splats whose ball contains x: the normal field blend and the implicit
  // function f and its gradient.
  struct Blend {
    double w = 0.0, wd = 0.0;  // sum w_j, sum w_j d_j
    glm::dvec3 grad_w{0.0};    // sum grad w_j
    glm::dvec3 grad_wd{0.0};   // sum grad (w_j d_j)
    glm::dvec3 big_n{0.0};     // sum w_j n_j(x)
    glm::dmat3 jac{0.0};       // d big_n / dx
  };
  // The candidates found for a point x0, reusable within `slack` of it (blend()).
  struct BlendCache {
    static constexpr std::uint32_t kSize = 96;
    std::size_t anchor = std::size_t(-1);  // the i they were found for; kNone: empty
    glm::dvec3 x0{0.0};
    double slack = 0.0;
    std::uint32_t count = 0;
    std::uint32_t index[kSize];
  };
  // Smooth hits: Newton steps, and how far (in radii of the disk hit) the root may lie from it.
  static constexpr int kSmoothIterations = 16;
  static constexpr double kSmoothReach = 6.0;
  // A Newton iterate after |f| <= kNearRoot r is likely within the tolerance: its blend sums the
  // normals too (saves a pass over the candidates).
  static constexpr double kNearRoot = 1e-6;
  static constexpr std::size_t kNone = std::size_t(-1);

  detail::BigVector<Splat> splats_;
  detail::BigVector<HotCluster> clusters_;
  detail::BigVector<Sheet> sheets_;
  detail::BigVector<std::uint16_t> row_units_;
  detail::BigVector<BvhNode> nodes_;
  std::vector<std::uint32_t> source_;
  glm::dvec3 origin_{0.0};
  glm::dvec3 bounds_lo_{0.0}, bounds_hi_{0.0};
  float box_extent_ = 0.0f;  // the largest |coordinate| of any BVH box (relative to origin_)
  float extent_ = 0.0f;      // max |c - origin_| over the centres, per coordinate
  double max_reach_ = 0.0;   // the largest Sheet::reach
  SplatOptions::Surface surface_ = SplatOptions::Surface::kSmooth;

  // --- splat_build.cpp
  void sort_spatially();  // k-d leaf order of the centres (clusters); fills source_ and origin_
  // Sheets, neighbour rows and the hot copies from centres, normals, radii; tree: over the
  // centres, or null to build one. Then build_bvh.
  void finish(const KdTree* tree);
  // nodes_, bounds and shade_tested from the clusters and their rows (sorted, unique).
  void build_bvh(std::span<const std::vector<std::uint32_t>> rows);
  bool thin(std::size_t i) const;

  // --- splat_traversal.cpp (native)
  FloatRay float_ray(const Ray& ray) const;
  inline glm::dvec3 disk_centre(std::size_t i) const;  // origin_ + the float offset
  inline glm::dvec3 normal_of(std::size_t i) const;    // the float normal
  // Ray parameter of the crossing of splat i's disk, if any (no tnear/tfar/self test).
  inline std::optional<double> intersect_disk(std::size_t i, const Ray& ray) const;
  inline bool in_sheet(std::size_t i, const glm::dvec3& origin) const;
  inline std::optional<double> hit_splat(std::size_t i, const Ray& ray, double tfar) const;
  // Conservative float pre-test of splat i (false only when hit_splat(i, ray, t <= tfar) is
  // certainly empty), and of a whole cluster in SIMD: bit k iff may_hit(8 c + k). depth
  // (optional): the float estimates of the ray parameters, to test the nearest first.
  inline bool may_hit(std::size_t i, const FloatRay& r, float tfar) const;
  inline unsigned may_hit_cluster(std::size_t c, const FloatRay& r, float tfar,
                                  float* depth = nullptr) const;
  // The leaf test of closest_hit: cluster c's splats, nearest first; lowers tfar / tfar_f and
  // sets best on a hit.
  void hit_cluster(std::size_t c, const Ray& ray, const FloatRay& fray, double& tfar, float& tfar_f,
                   std::optional<SplatHit>& best) const;
  std::optional<SplatHit> closest_hit(const Ray& ray, double tfar, Tested* tested) const;
  void closest_hits(std::span<Query> queries) const;
  bool occluded(const Ray& ray) const;

  // --- splat_shading.cpp (native)
  struct BlendSum;  // Blend's sums, four splats at a time in SIMD
  // Bit k set if the ball of splat 8 c + k may hold x (float, relative to origin_, widened).
  inline unsigned covers_cluster(std::size_t c, const glm::vec3& x, float margin) const;
  // The blend at x over splat i's cluster's row, or (tested complete, shade_tested) over the
  // clusters the ray tested: the same sums in the same order (ascending splat index). normals
  // false: only f's sums (w, wd and their gradients; big_n and jac stay 0), for Newton steps.
  void blend(std::size_t i, const glm::dvec3& x, Blend& b, BlendCache* cache = nullptr,
             const Tested* tested = nullptr, bool normals = true) const;
  bool in_ball(std::size_t a, const glm::dvec3& x) const;  // |x - p_a| <= r_a
  // A splat whose ball holds x, walking the neighbour rows from a; kNone if none is found.
  std::size_t find_ball(std::size_t a, const glm::dvec3& x) const;
  void shade_blend(std::size_t i, const glm::dvec3& x, const Blend& b, const glm::dvec3* ng,
                   HitRecord& hit) const;
  void surface_hit(std::size_t i, const Ray& ray, double t, HitRecord& hit, const Tested* tested,
                   bool disks) const;
  std::optional<double> implicit(const glm::dvec3& x,
                                 std::span<const std::uint32_t> candidates) const;
};

// Helpers several splat sources use, static: each source compiles its own copy with its flags.
static inline std::size_t cluster_size(const SplatCloud::Layout& l, std::size_t c) {
  return std::min(SplatCloud::Layout::kClusterSize,
                  l.splats_.size() - c * SplatCloud::Layout::kClusterSize);
}
static inline SplatCloud::Layout::HotSplat hot(const SplatCloud::Layout& l, std::size_t i) {
  const SplatCloud::Layout::HotCluster& c = l.clusters_[i / SplatCloud::Layout::kClusterSize];
  const std::size_t k = i % SplatCloud::Layout::kClusterSize;
  return {{c.cx[k], c.cy[k], c.cz[k]}, c.radius[k], {c.nx[k], c.ny[k], c.nz[k]}};
}

}  // namespace speclink
