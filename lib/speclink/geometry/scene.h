// One Embree scene holding any mix of analytic shapes, triangle meshes and splat clouds
// (docs/architecture.md; docs/method.md sections 1.1 and 3). Embree stays inside scene.cpp: callers
// see Ray and HitRecord only. Analytic shapes and splats are Embree user geometry whose
// callbacks intersect in double against the caller's double ray; triangles are Embree's
// built-in ones with a filter that re-intersects every candidate in double, so tnear / tfar are
// honoured exactly for every backend. A geomID table (geomID == object id) dispatches hits to
// the backend: a closed set, no virtual calls.
//
// A splat cloud is one Embree user primitive whose callbacks run the cloud's own BVH
// (SplatCloud::closest_hit / occluded: clusters pre-tested in float SIMD, conservatively, then
// exactly in double; in packets, closest_hits runs the lanes interleaved); only the final hit is
// shaded, from the clusters its query tested where they suffice (SplatCloud::Tested).
//
// Build: add objects, then commit() (required before tracing; adding after commit needs another
// commit). intersect / occluded are const and may be called from many threads at once.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>

#include "speclink/geometry/analytic.h"
#include "speclink/geometry/hit_record.h"
#include "speclink/geometry/mesh.h"
#include "speclink/geometry/splat_cloud.h"

namespace speclink {

struct SceneOptions {
  // Embree's RTC_SCENE_FLAG_ROBUST, which its user-geometry bounds need (without it, rays from
  // far away can miss a cloud's or shape's box by rounding and lose grazing hits). Off only for
  // baselines of Embree's own geometry (benchmarks), where Embree's default is the fair one.
  bool robust = true;
};

class Scene {
 public:
  Scene();
  explicit Scene(const SceneOptions& options);
  ~Scene();
  Scene(Scene&&) noexcept;
  Scene& operator=(Scene&&) noexcept;
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  // Each returns the new object's id (HitRecord::object_id), 0, 1, 2, ... in order of adding.
  std::uint32_t add(AnalyticShape shape, std::uint32_t material_id = 0);
  // Throws std::invalid_argument if mesh.check() fails.
  std::uint32_t add(TriangleMesh mesh, std::uint32_t material_id = 0);
  std::uint32_t add(SplatCloud splats, std::uint32_t material_id = 0);
  // The same disks as Embree's built-in RTC_GEOMETRY_TYPE_ORIENTED_DISC_POINT: flat shading
  // (ns = ng, dn_dp = 0), float intersection refined in double, no self-hit handling beyond
  // tnear. A baseline for benchmarks, not for specular work.
  std::uint32_t add_embree_discs(SplatCloud splats, std::uint32_t material_id = 0);

  // Builds the BVH. Throws speclink::Error if Embree reports an error.
  void commit();
  std::size_t object_count() const;
  // Bytes Embree currently holds for this scene (BVH and its own buffers).
  std::size_t embree_memory_bytes() const;

  // How a splat cloud's hit is shaded: on the cloud's own surface (SplatOptions::surface), or
  // on its disks (SplatOptions::Surface::kDisks: the disk hit with the blended normal and its
  // derivative, a fraction of the smooth surface's Newton steps) for searches still far from
  // a solution.
  enum class SplatShading : std::uint8_t { kAsBuilt, kDisks };
  // Nearest hit with t in (ray.tnear, ray.tfar); nullopt on a miss or before commit().
  std::optional<HitRecord> intersect(const Ray& ray,
                                     SplatShading shading = SplatShading::kAsBuilt) const;
  // Whether some splat cloud is shaded on its smooth surface (where kDisks changes anything), as
  // of the last commit(); read once per solve, so it is kept rather than searched.
  bool has_smooth_splats() const;
  // Whether anything is hit with t in (ray.tnear, ray.tfar).
  bool occluded(const Ray& ray) const;
  // Many rays at once: hits[i] == intersect(rays[i]) for every backend, traced as Embree packets
  // of packet_width (1 = rtcIntersect1 per ray; 4, 8, 16 = rtcIntersect4/8/16, whose
  // user-geometry callbacks and filters handle every valid lane). Coherent rays (camera tiles)
  // gain from packets; so do incoherent ones on large splat clouds, whose callback runs the
  // lanes' traversals interleaved (SplatCloud::closest_hits). Throws std::invalid_argument on a
  // size mismatch or another width.
  void intersect(std::span<const Ray> rays, std::span<std::optional<HitRecord>> hits,
                 int packet_width = 8) const;
  // occluded[i] = occluded(rays[i]) (1 or 0), the same way.
  void occluded(std::span<const Ray> rays, std::span<std::uint8_t> occluded,
                int packet_width = 8) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace speclink
