// The baseline of the splat benchmarks: Embree's own RTC_GEOMETRY_TYPE_ORIENTED_DISC_POINT on a
// SplatCloud's disks (float centres, normals and radii, Embree's default build and traversal),
// queried with plain rtcIntersect1 / rtcIntersect8: what Embree's own closest hit costs, with
// what it returns (t, the disc, its unnormalized normal), and no wrapper around it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>

#include <embree3/rtcore.h>

#include "speclink/geometry/hit_record.h"
#include "speclink/geometry/splat_cloud.h"

namespace speclink::bench {

class EmbreeDiscs {
 public:
  // What one closest-hit query returns; prim kMiss where the ray hit nothing.
  static constexpr std::uint32_t kMiss = RTC_INVALID_GEOMETRY_ID;
  struct Hit {
    float t;
    std::uint32_t prim;
    std::array<float, 3> ng;
  };

  explicit EmbreeDiscs(const SplatCloud& cloud) {
    device_ = rtcNewDevice(nullptr);
    if (!device_) throw std::runtime_error("EmbreeDiscs: rtcNewDevice failed");
    scene_ = rtcNewScene(device_);
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_ORIENTED_DISC_POINT);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), cloud.size()));
    auto* n = static_cast<float*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_NORMAL, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), cloud.size()));
    if (!v || !n) {
      rtcReleaseGeometry(geom);
      rtcReleaseScene(scene_);
      rtcReleaseDevice(device_);
      throw std::runtime_error("EmbreeDiscs: cannot allocate the disc buffers");
    }
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const SplatCloud::Splat& s = cloud.splat(i);
      for (int c = 0; c < 3; ++c) {
        v[4 * i + std::size_t(c)] = float(s.centre[c]);
        n[3 * i + std::size_t(c)] = s.normal[c];
      }
      v[4 * i + 3] = s.radius;
    }
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene_, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene_);
  }
  ~EmbreeDiscs() {
    if (scene_) rtcReleaseScene(scene_);
    if (device_) rtcReleaseDevice(device_);
  }
  EmbreeDiscs(const EmbreeDiscs&) = delete;
  EmbreeDiscs& operator=(const EmbreeDiscs&) = delete;

  // Closest hit of one ray (the caller sets flush-to-zero and denormals-are-zero).
  bool intersect(const Ray& ray, Hit& hit) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    alignas(16) RTCRayHit rh;
    rh.ray.org_x = float(ray.origin.x);
    rh.ray.org_y = float(ray.origin.y);
    rh.ray.org_z = float(ray.origin.z);
    rh.ray.dir_x = float(ray.dir.x);
    rh.ray.dir_y = float(ray.dir.y);
    rh.ray.dir_z = float(ray.dir.z);
    rh.ray.tnear = float(ray.tnear);
    rh.ray.tfar = float(ray.tfar);
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xffffffffu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    hit = {rh.ray.tfar, rh.hit.primID, {rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z}};
    return true;
  }

  // Closest hits of up to 8 rays as one rtcIntersect8 packet (misses get prim kMiss).
  void intersect8(const Ray* rays, int count, Hit* hits) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    alignas(32) int valid[8];
    alignas(32) RTCRayHit8 rh;
    for (int k = 0; k < 8; ++k) {
      const Ray& r = rays[k < count ? k : 0];
      valid[k] = k < count ? -1 : 0;
      rh.ray.org_x[k] = float(r.origin.x);
      rh.ray.org_y[k] = float(r.origin.y);
      rh.ray.org_z[k] = float(r.origin.z);
      rh.ray.dir_x[k] = float(r.dir.x);
      rh.ray.dir_y[k] = float(r.dir.y);
      rh.ray.dir_z[k] = float(r.dir.z);
      rh.ray.tnear[k] = float(r.tnear);
      rh.ray.tfar[k] = float(r.tfar);
      rh.ray.time[k] = 0.0f;
      rh.ray.mask[k] = 0xffffffffu;
      rh.ray.id[k] = unsigned(k);
      rh.ray.flags[k] = 0;
      rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect8(valid, scene_, &context, &rh);
    for (int k = 0; k < count; ++k)
      hits[k] = {rh.ray.tfar[k],
                 rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID ? kMiss : rh.hit.primID[k],
                 {rh.hit.Ng_x[k], rh.hit.Ng_y[k], rh.hit.Ng_z[k]}};
  }

 private:
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

}  // namespace speclink::bench
