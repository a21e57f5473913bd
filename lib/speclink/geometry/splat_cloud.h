// Point clouds as splats (docs/architecture.md, "Splats"): every point is a disk (centre,
// oriented normal, radius from the local spacing) with a linear normal field
// n_i(x) = n_i + S_i (x - p_i), S_i the point's shape operator (cloud/local_fit.h convention).
// In a Scene a cloud is one Embree user primitive whose callbacks run the cloud's own BVH.
//
// Radius: r_i = radius_scale * (distance to the k-th nearest other point), capped at
// max_radius_ratio x the median radius of those k neighbours (isolated outliers stay small).
// Shading at x blends the fields of every splat whose ball holds x with weights
// w_j = (1 - |x - p_j|^2 / r_j^2)^2: continuous across disks, with its exact derivative dn_dp.
// A ray whose origin lies in a splat's sheet (how far overlapping disks stray from its plane)
// does not re-hit it. Normals must be consistently oriented (cloud/orientation.h).
//
// The storage layout and the SIMD kernels are private (splat_layout.h, used by the splat
// sources only); tests inspect them through geometry/splat_inspect.h.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>

#include <glm/vec3.hpp>

#include "speclink/geometry/hit_record.h"

namespace speclink {

struct PointCloud;
struct SurfaceEstimates;

struct SplatOptions {
  int k = 8;                      // neighbour whose distance sets the radius (excluding the point)
  double radius_scale = 1.25;     // c in r_i = c * d_k(i)
  double max_radius_ratio = 3.0;  // cap relative to the neighbours' median radius (<= 0: none)
  // The surface rays hit. kSmooth: the zero set of f(x) = sum_j w_j d_j(x) / sum_j w_j, d_j the
  // signed distance to splat j's osculating quadric, found by Newton's method from the disk hit
  // (C1 across splats, ng = grad f / |grad f|). kDisks: the flat disks (faster; hit points jump
  // between overlapping disks by about r^2 curvature / 2).
  enum class Surface : std::uint8_t { kSmooth, kDisks };
  Surface surface = Surface::kSmooth;
};

class SplatCloud {
 public:
  // A splat as shading reads it, one cache line.
  struct alignas(64) Splat {
    glm::dvec3 centre{0.0};
    glm::vec3 normal{0.0f, 0.0f, 1.0f};  // unit
    float radius = 0.0f;
    std::array<float, 6> shape{};  // S_i: xx xy xz yy yz zz
  };
  struct SplatHit {
    double t = 0.0;
    std::uint32_t splat = 0;  // index as in splat(i)
  };
  // The clusters (8 splats each: splat i is in cluster i / 8) a closest_hit query tested, in
  // order; they hold every thin splat whose ball holds the hit point, so a kDisks hit can be
  // shaded from them. complete: fewer than kSize were tested.
  struct Tested {
    static constexpr std::uint32_t kSize = 64;
    std::uint32_t count = 0;
    bool complete = true;
    std::uint32_t cluster[kSize];
  };
  struct Query {  // one ray of closest_hits
    const Ray* ray = nullptr;
    double tfar = 0.0;
    Tested* tested = nullptr;     // optional
    std::optional<SplatHit> hit;  // out
  };
  static constexpr int kInFlight = 8;  // traversals closest_hits interleaves

  SplatCloud();
  ~SplatCloud();
  SplatCloud(const SplatCloud& other);
  SplatCloud& operator=(const SplatCloud& other);
  SplatCloud(SplatCloud&&) noexcept;  // a moved-from cloud may only be assigned or destroyed
  SplatCloud& operator=(SplatCloud&&) noexcept;

  // Radii from the spacing. normals: one per centre, oriented (normalized here); shapes: empty
  // (S = 0) or one per centre. Throws std::invalid_argument on size mismatches, non-finite
  // input, zero normals, k < 1, radius_scale <= 0, or fewer than 2 points.
  static SplatCloud build(std::span<const glm::dvec3> centres, std::span<const glm::dvec3> normals,
                          std::span<const std::array<float, 6>> shapes,
                          const SplatOptions& options = {});
  // The same with given radii (> 0); any number of points.
  static SplatCloud build_with_radii(std::span<const glm::dvec3> centres,
                                     std::span<const glm::dvec3> normals,
                                     std::span<const std::array<float, 6>> shapes,
                                     std::span<const double> radii);
  // Splats at the points whose estimate has a normal; shape operators where the status is kOk.
  // The normals must already be oriented. prim_id of hits is the cloud's point index.
  static SplatCloud from_estimates(const PointCloud& cloud, const SurfaceEstimates& estimates,
                                   const SplatOptions& options = {});

  std::size_t size() const;
  bool empty() const;
  // Splats are stored in spatial order; splat i came from input point source(i) (the prim_id).
  const Splat& splat(std::size_t i) const;
  std::uint32_t source(std::size_t i) const;
  // The sheet of splat i: thickness (largest distance of an overlapping disk from its plane)
  // and reach (farthest point of any overlapping disk from its centre).
  float thickness(std::size_t i) const;
  float reach(std::size_t i) const;
  // The box of every disk, in world coordinates (outward-rounded).
  glm::dvec3 bounds_lo() const;
  glm::dvec3 bounds_hi() const;
  std::size_t memory_bytes() const;  // heap bytes held, without Embree's
  SplatOptions::Surface surface() const;
  void set_surface(SplatOptions::Surface s);

  // Exact double test of splat i: crosses the disk with t in (tnear, tfar), origin not in its
  // sheet; or with tfar in place of ray.tfar.
  std::optional<double> hit_splat(std::size_t i, const Ray& ray) const;
  std::optional<double> hit_splat(std::size_t i, const Ray& ray, double tfar) const;
  // The nearest hit_splat with t < tfar, by the BVH (the same t as testing every splat).
  // tested (optional): filled with the clusters tested.
  std::optional<SplatHit> closest_hit(const Ray& ray, double tfar, Tested* tested = nullptr) const;
  // closest_hit of each query, exactly, with kInFlight traversals interleaved.
  void closest_hits(std::span<Query> queries) const;
  bool occluded(const Ray& ray) const;  // any hit_splat in (tnear, tfar)

  // p = x, ng = n_i, ns, dn_dp and prim_id for a point x on disk i.
  void shade(std::size_t i, const glm::dvec3& x, HitRecord& hit) const;
  // The hit on the cloud's surface given ray's crossing of disk i at t (t, p, ng, ns, dn_dp,
  // prim_id): kDisks shades the disk hit; kSmooth takes safeguarded Newton steps on f = 0 and
  // falls back to the disk hit if the root is not found. tested: what closest_hit filled for
  // this hit (kDisks shading then blends over its clusters: the same record). disks: shade as
  // kDisks whatever surface() is.
  void surface_hit(std::size_t i, const Ray& ray, double t, HitRecord& hit,
                   const Tested* tested = nullptr, bool disks = false) const;
  // Nearest valid hit over all splats, shaded (a reference for tests).
  std::optional<HitRecord> intersect_brute_force(const Ray& ray) const;
  // The smooth surface's f(x) over the given splats (exact if they include every splat whose
  // ball holds x), or nullopt where none of their balls holds x; and over every splat.
  std::optional<double> implicit(const glm::dvec3& x,
                                 std::span<const std::uint32_t> candidates) const;
  std::optional<double> implicit_brute_force(const glm::dvec3& x) const;

  struct Layout;                 // splat_layout.h
  const Layout& layout() const;  // for the splat sources (splat_inspect.h)

 private:
  std::unique_ptr<Layout> layout_;
};

}  // namespace speclink
