#include "speclink/geometry/scene.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <embree3/rtcore.h>
#include <glm/geometric.hpp>

#include "speclink/core/error.h"
#include "speclink/core/rounding.h"
#include "speclink/geometry/denormals.h"

namespace speclink {
namespace {

constexpr float kInfF = std::numeric_limits<float>::infinity();

enum class Backend : std::uint8_t { kAnalytic, kMesh, kSplats, kDiscs };

struct Object {
  Backend backend;
  std::uint32_t index;  // into the backend's array
  std::uint32_t material_id;
};

// Rounded outwards and padded by 2 float ulps of the coordinates, so that Embree's float
// traversal (float ray origin) does not cull candidates the double test would accept.
void set_bounds(RTCBounds* b, glm::dvec3 lo, glm::dvec3 hi) {
  const double m = std::max({std::abs(lo.x), std::abs(lo.y), std::abs(lo.z), std::abs(hi.x),
                             std::abs(hi.y), std::abs(hi.z)});
  const glm::dvec3 pad(2.4e-7 * m);
  lo -= pad;
  hi += pad;
  b->lower_x = float_down(lo.x);
  b->lower_y = float_down(lo.y);
  b->lower_z = float_down(lo.z);
  b->upper_x = float_up(hi.x);
  b->upper_y = float_up(hi.y);
  b->upper_z = float_up(hi.z);
}

// The intersect context: Embree's first (it is passed to the callbacks by pointer), then per
// lane (packet queries; lane 0 for single rays) the caller's double ray and the best
// user-geometry hit found so far, in double.
struct Lane {
  Ray ray;
  double t = 0.0;
  std::uint32_t geom = RTC_INVALID_GEOMETRY_ID;
  std::uint32_t prim = 0;
  // The clusters tested by the query of the splat hit accepted last (tested[kept]), for its
  // shading; the other slot is scratch for the next cloud's query.
  SplatCloud::Tested tested[2];
  int kept = 0;
};

struct TraceContext {
  RTCIntersectContext rtc;
  Lane* lanes = nullptr;
};

TraceContext* trace_context(RTCIntersectContext* c) { return reinterpret_cast<TraceContext*>(c); }

// The lane of ray i of a callback's N: its ray id (set to the lane when the rays were filled),
// not i, since Embree may hand a packet's rays to the callbacks in other groupings (a packet
// size the CPU does not trace natively is split).
Lane& lane_of(const TraceContext& ctx, RTCRayN* ray, unsigned n, unsigned i) {
  return ctx.lanes[RTCRayN_id(ray, n, i)];
}

// The double ray's tfar lowered to the current closest hit of lane i.
double current_tfar(const Lane& lane, float ray_tfar, std::uint32_t hit_geom) {
  double tfar = std::min(lane.ray.tfar, double(ray_tfar));
  if (hit_geom != RTC_INVALID_GEOMETRY_ID && hit_geom == lane.geom) tfar = std::min(tfar, lane.t);
  return tfar;
}

void accept(TraceContext& ctx, Lane& lane, RTCRayHitN* rayhit, unsigned n, unsigned i, double t,
            std::uint32_t geom, std::uint32_t prim) {
  lane.t = t;
  lane.geom = geom;
  lane.prim = prim;
  RTCRayN* ray = RTCRayHitN_RayN(rayhit, n);
  RTCHitN* hit = RTCRayHitN_HitN(rayhit, n);
  RTCRayN_tfar(ray, n, i) = float_up(t);
  RTCHitN_geomID(hit, n, i) = geom;
  RTCHitN_primID(hit, n, i) = prim;
  RTCHitN_u(hit, n, i) = RTCHitN_v(hit, n, i) = 0.0f;
  RTCHitN_Ng_x(hit, n, i) = RTCHitN_Ng_y(hit, n, i) = 0.0f;
  RTCHitN_Ng_z(hit, n, i) = 1.0f;
  RTCHitN_instID(hit, n, i, 0) = ctx.rtc.instID[0];
}

// --- analytic shapes: one user primitive per shape

void analytic_bounds(const RTCBoundsFunctionArguments* args) {
  const auto* shape = static_cast<const AnalyticShape*>(args->geometryUserPtr);
  const Aabb b = shape->bounds();
  set_bounds(args->bounds_o, b.min, b.max);
}

void analytic_intersect(const RTCIntersectFunctionNArguments* args) {
  TraceContext& ctx = *trace_context(args->context);
  const auto* shape = static_cast<const AnalyticShape*>(args->geometryUserPtr);
  RTCRayN* ray = RTCRayHitN_RayN(args->rayhit, args->N);
  RTCHitN* hit = RTCRayHitN_HitN(args->rayhit, args->N);
  for (unsigned i = 0; i < args->N; ++i) {
    if (!args->valid[i]) continue;
    Lane& lane = lane_of(ctx, ray, args->N, i);
    Ray r = lane.ray;
    r.tfar = current_tfar(lane, RTCRayN_tfar(ray, args->N, i), RTCHitN_geomID(hit, args->N, i));
    if (const std::optional<double> t = shape->hit_distance(r))
      accept(ctx, lane, args->rayhit, args->N, i, *t, args->geomID, args->primID);
  }
}

void analytic_occluded(const RTCOccludedFunctionNArguments* args) {
  TraceContext& ctx = *trace_context(args->context);
  const auto* shape = static_cast<const AnalyticShape*>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i)
    if (args->valid[i] && shape->occluded(lane_of(ctx, args->ray, args->N, i).ray))
      RTCRayN_tfar(args->ray, args->N, i) = -kInfF;
}

// --- splat clouds: one user primitive per cloud, whose callbacks traverse the cloud's own BVH
// (SplatCloud::closest_hit); hits report the splat index as primID

void splat_bounds(const RTCBoundsFunctionArguments* args) {
  const auto* cloud = static_cast<const SplatCloud*>(args->geometryUserPtr);
  set_bounds(args->bounds_o, cloud->bounds_lo(), cloud->bounds_hi());
}

void splat_intersect(const RTCIntersectFunctionNArguments* args) {
  TraceContext& ctx = *trace_context(args->context);
  const auto* cloud = static_cast<const SplatCloud*>(args->geometryUserPtr);
  RTCRayN* ray = RTCRayHitN_RayN(args->rayhit, args->N);
  RTCHitN* hit = RTCRayHitN_HitN(args->rayhit, args->N);
  if (args->N == 1) {
    if (!args->valid[0]) return;
    Lane& lane = lane_of(ctx, ray, 1, 0);
    const double tfar = current_tfar(lane, RTCRayN_tfar(ray, 1, 0), RTCHitN_geomID(hit, 1, 0));
    if (const std::optional<SplatCloud::SplatHit> h =
            cloud->closest_hit(lane.ray, tfar, &lane.tested[1 - lane.kept])) {
      accept(ctx, lane, args->rayhit, 1, 0, h->t, args->geomID, h->splat);
      lane.kept = 1 - lane.kept;
    }
    return;
  }
  // Packets: the lanes' traversals interleaved (SplatCloud::closest_hits), 16 lanes at a time
  // (Embree's widest packet).
  constexpr unsigned kLanes = 16;
  SplatCloud::Query queries[kLanes];
  Lane* lanes[kLanes];
  unsigned index[kLanes];
  for (unsigned first = 0; first < args->N; first += kLanes) {
    unsigned count = 0;
    for (unsigned i = first; i < std::min(args->N, first + kLanes); ++i) {
      if (!args->valid[i]) continue;
      Lane& lane = lane_of(ctx, ray, args->N, i);
      lanes[count] = &lane;
      queries[count] = {
          &lane.ray,
          current_tfar(lane, RTCRayN_tfar(ray, args->N, i), RTCHitN_geomID(hit, args->N, i)),
          &lane.tested[1 - lane.kept], std::nullopt};
      index[count++] = i;
    }
    cloud->closest_hits(std::span<SplatCloud::Query>(queries, count));
    for (unsigned k = 0; k < count; ++k) {
      if (!queries[k].hit) continue;
      accept(ctx, *lanes[k], args->rayhit, args->N, index[k], queries[k].hit->t, args->geomID,
             queries[k].hit->splat);
      lanes[k]->kept = 1 - lanes[k]->kept;
    }
  }
}

void splat_occluded(const RTCOccludedFunctionNArguments* args) {
  TraceContext& ctx = *trace_context(args->context);
  const auto* cloud = static_cast<const SplatCloud*>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i) {
    if (!args->valid[i]) continue;
    float& tfar_f = RTCRayN_tfar(args->ray, args->N, i);
    if (!(tfar_f >= 0.0f)) continue;  // already occluded
    if (cloud->occluded(lane_of(ctx, args->ray, args->N, i).ray)) tfar_f = -kInfF;
  }
}

// --- triangles: Embree's, each candidate re-intersected in double by this filter

void triangle_filter(const RTCFilterFunctionNArguments* args) {
  const TraceContext& ctx = *trace_context(args->context);
  const auto* mesh = static_cast<const TriangleMesh*>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i) {
    if (!args->valid[i]) continue;
    const Ray& ray = lane_of(ctx, args->ray, args->N, i).ray;
    const TriangleHit h = intersect_triangle(*mesh, RTCHitN_primID(args->hit, args->N, i), ray);
    if (!(h.t > ray.tnear && h.t < ray.tfar)) args->valid[i] = 0;
  }
}

bool memory_callback(void* user, ssize_t bytes, bool) {
  static_cast<std::atomic<std::int64_t>*>(user)->fetch_add(bytes, std::memory_order_relaxed);
  return true;
}

void error_callback(void* user, RTCError, const char* message) {
  auto* last = static_cast<std::string*>(user);
  *last = message ? message : "unknown Embree error";
}

float ray_tnear(const Ray& ray) { return std::max(0.0f, float_down(ray.tnear)); }

template <int N>
struct Packet;
template <>
struct Packet<4> {
  using RayHit = RTCRayHit4;
  using RayT = RTCRay4;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) {
    rtcIntersect4(v, s, c, r);
  }
  static void occluded(const int* v, RTCScene s, RTCIntersectContext* c, RayT* r) {
    rtcOccluded4(v, s, c, r);
  }
};
template <>
struct Packet<8> {
  using RayHit = RTCRayHit8;
  using RayT = RTCRay8;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) {
    rtcIntersect8(v, s, c, r);
  }
  static void occluded(const int* v, RTCScene s, RTCIntersectContext* c, RayT* r) {
    rtcOccluded8(v, s, c, r);
  }
};
template <>
struct Packet<16> {
  using RayHit = RTCRayHit16;
  using RayT = RTCRay16;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) {
    rtcIntersect16(v, s, c, r);
  }
  static void occluded(const int* v, RTCScene s, RTCIntersectContext* c, RayT* r) {
    rtcOccluded16(v, s, c, r);
  }
};

template <class R>
void fill_ray(R& r, int k, const Ray& ray) {
  r.org_x[k] = float(ray.origin.x);
  r.org_y[k] = float(ray.origin.y);
  r.org_z[k] = float(ray.origin.z);
  r.dir_x[k] = float(ray.dir.x);
  r.dir_y[k] = float(ray.dir.y);
  r.dir_z[k] = float(ray.dir.z);
  r.tnear[k] = ray_tnear(ray);
  r.tfar[k] = float_up(ray.tfar);
  r.time[k] = 0.0f;
  r.mask[k] = 0xffffffffu;
  r.id[k] = unsigned(k);
  r.flags[k] = 0;
}

}  // namespace

struct Scene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::string last_error;
  std::atomic<std::int64_t> embree_bytes{0};
  bool committed = false;
  bool smooth_splats = false;  // some cloud has SplatOptions::Surface::kSmooth (at commit)
  std::vector<Object> objects;
  std::vector<std::unique_ptr<AnalyticShape>> shapes;
  std::vector<std::unique_ptr<TriangleMesh>> meshes;
  std::vector<std::unique_ptr<SplatCloud>> splats;  // kSplats and kDiscs

  explicit Impl(const SceneOptions& options) {
    device = rtcNewDevice(nullptr);
    if (!device) throw Error("Embree: cannot create a device");
    rtcSetDeviceErrorFunction(device, error_callback, &last_error);
    rtcSetDeviceMemoryMonitorFunction(device, memory_callback, &embree_bytes);
    scene = rtcNewScene(device);
    if (options.robust) rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  }
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  std::uint32_t attach(RTCGeometry geom, Backend backend, std::uint32_t index,
                       std::uint32_t material) {
    const auto id = std::uint32_t(objects.size());
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(scene, geom, id);
    rtcReleaseGeometry(geom);
    objects.push_back({backend, index, material});
    committed = false;
    check("adding a geometry");
    return id;
  }

  void check(const char* what) {
    if (rtcGetDeviceError(device) != RTC_ERROR_NONE || !last_error.empty()) {
      std::string message = "Embree error while " + std::string(what) + ": " + last_error;
      last_error.clear();
      throw Error(message);
    }
  }

  RTCGeometry user_geometry(std::size_t count, void* user, RTCBoundsFunction bounds,
                            RTCIntersectFunctionN intersect, RTCOccludedFunctionN occluded) {
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(geom, unsigned(count));
    rtcSetGeometryUserData(geom, user);
    rtcSetGeometryBoundsFunction(geom, bounds, user);
    rtcSetGeometryIntersectFunction(geom, intersect);
    rtcSetGeometryOccludedFunction(geom, occluded);
    return geom;
  }

  // The record of a hit Embree reported (geom valid) for `lane`.
  HitRecord record(const Lane& lane, std::uint32_t geom, std::uint32_t prim, float tfar,
                   SplatShading shading = SplatShading::kAsBuilt) const {
    const Impl& m = *this;
    const Ray& ray = lane.ray;
    const Object& object = m.objects[geom];
    HitRecord hit;
    switch (object.backend) {
      case Backend::kAnalytic: {
        hit.t = lane.t;
        hit.p = ray.origin + lane.t * ray.dir;
        m.shapes[object.index]->shade(hit.p, hit);
        hit.prim_id = 0;
        break;
      }
      case Backend::kMesh: {
        const TriangleMesh& mesh = *m.meshes[object.index];
        const TriangleHit h = intersect_triangle(mesh, prim, ray);
        shade_triangle(mesh, prim, h.u, h.v, hit);
        hit.t = h.t;
        hit.p = ray.origin + h.t * ray.dir;
        break;
      }
      case Backend::kSplats: {
        m.splats[object.index]->surface_hit(prim, ray, lane.t, hit, &lane.tested[lane.kept],
                                            shading == SplatShading::kDisks);
        break;
      }
      case Backend::kDiscs: {
        const SplatCloud& sc = *m.splats[object.index];
        const glm::dvec3 n = glm::normalize(glm::dvec3(sc.splat(prim).normal));
        const double dn = glm::dot(ray.dir, n);
        const double t = dn != 0.0 ? glm::dot(sc.splat(prim).centre - ray.origin, n) / dn : 0.0;
        hit.t = std::isfinite(t) && t > 0.0 ? t : double(tfar);
        hit.p = ray.origin + hit.t * ray.dir;
        hit.ng = hit.ns = n;
        hit.dn_dp = glm::dmat3(0.0);
        hit.prim_id = sc.source(prim);
        break;
      }
    }
    hit.object_id = geom;
    hit.material_id = object.material_id;
    return hit;
  }

  template <int N>
  void intersect_packets(std::span<const Ray> rays,
                         std::span<std::optional<HitRecord>> hits) const {
    const Impl& m = *this;
    using P = Packet<N>;
    for (std::size_t base = 0; base < rays.size(); base += N) {
      const int count = int(std::min<std::size_t>(N, rays.size() - base));
      Lane lanes[N];
      alignas(64) int valid[N];
      alignas(64) typename P::RayHit rh;
      for (int k = 0; k < N; ++k) {
        const bool on = k < count && traceable(rays[base + k]);
        valid[k] = on ? -1 : 0;
        fill_ray(rh.ray, k, on ? rays[base + k] : Ray{});
        rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
        if (k < count) lanes[k].ray = rays[base + k];
      }
      TraceContext ctx;
      rtcInitIntersectContext(&ctx.rtc);
      ctx.lanes = lanes;
      P::intersect(valid, m.scene, &ctx.rtc, &rh);
      for (int k = 0; k < count; ++k) {
        if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID)
          hits[base + k].reset();
        else
          hits[base + k] = m.record(lanes[k], rh.hit.geomID[k], rh.hit.primID[k], rh.ray.tfar[k]);
      }
    }
  }

  template <int N>
  void occluded_packets(std::span<const Ray> rays, std::span<std::uint8_t> out) const {
    const Impl& m = *this;
    using P = Packet<N>;
    for (std::size_t base = 0; base < rays.size(); base += N) {
      const int count = int(std::min<std::size_t>(N, rays.size() - base));
      Lane lanes[N];
      alignas(64) int valid[N];
      alignas(64) typename P::RayT r;
      for (int k = 0; k < N; ++k) {
        const bool on = k < count && traceable(rays[base + k]);
        valid[k] = on ? -1 : 0;
        fill_ray(r, k, on ? rays[base + k] : Ray{});
        if (k < count) lanes[k].ray = rays[base + k];
      }
      TraceContext ctx;
      rtcInitIntersectContext(&ctx.rtc);
      ctx.lanes = lanes;
      P::occluded(valid, m.scene, &ctx.rtc, &r);
      for (int k = 0; k < count; ++k) out[base + k] = r.tfar[k] < 0.0f;
    }
  }
};

Scene::Scene() : Scene(SceneOptions{}) {}
Scene::Scene(const SceneOptions& options) : impl_(std::make_unique<Impl>(options)) {}
Scene::~Scene() = default;
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;

std::size_t Scene::object_count() const { return impl_->objects.size(); }

std::size_t Scene::embree_memory_bytes() const {
  return std::size_t(std::max<std::int64_t>(0, impl_->embree_bytes.load()));
}

std::uint32_t Scene::add(AnalyticShape shape, std::uint32_t material_id) {
  Impl& m = *impl_;
  m.shapes.push_back(std::make_unique<AnalyticShape>(shape));
  RTCGeometry geom = m.user_geometry(1, m.shapes.back().get(), analytic_bounds, analytic_intersect,
                                     analytic_occluded);
  return m.attach(geom, Backend::kAnalytic, std::uint32_t(m.shapes.size() - 1), material_id);
}

std::uint32_t Scene::add(TriangleMesh mesh, std::uint32_t material_id) {
  mesh.check();
  Impl& m = *impl_;
  m.meshes.push_back(std::make_unique<TriangleMesh>(std::move(mesh)));
  TriangleMesh& tm = *m.meshes.back();
  RTCGeometry geom = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), tm.positions.size()));
  auto* t = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), tm.triangles.size()));
  if ((!v && !tm.positions.empty()) || (!t && !tm.triangles.empty())) {
    rtcReleaseGeometry(geom);
    m.check("allocating mesh buffers");
    throw Error("Embree: cannot allocate mesh buffers");
  }
  for (std::size_t i = 0; i < tm.positions.size(); ++i)
    for (int c = 0; c < 3; ++c) v[3 * i + c] = float(tm.positions[i][c]);
  for (std::size_t i = 0; i < tm.triangles.size(); ++i)
    for (int c = 0; c < 3; ++c) t[3 * i + c] = tm.triangles[i][c];
  rtcSetGeometryUserData(geom, &tm);
  rtcSetGeometryIntersectFilterFunction(geom, triangle_filter);
  rtcSetGeometryOccludedFilterFunction(geom, triangle_filter);
  return m.attach(geom, Backend::kMesh, std::uint32_t(m.meshes.size() - 1), material_id);
}

std::uint32_t Scene::add(SplatCloud splats, std::uint32_t material_id) {
  Impl& m = *impl_;
  m.splats.push_back(std::make_unique<SplatCloud>(std::move(splats)));
  SplatCloud& sc = *m.splats.back();
  RTCGeometry geom =
      m.user_geometry(sc.empty() ? 0 : 1, &sc, splat_bounds, splat_intersect, splat_occluded);
  return m.attach(geom, Backend::kSplats, std::uint32_t(m.splats.size() - 1), material_id);
}

std::uint32_t Scene::add_embree_discs(SplatCloud splats, std::uint32_t material_id) {
  Impl& m = *impl_;
  m.splats.push_back(std::make_unique<SplatCloud>(std::move(splats)));
  SplatCloud& sc = *m.splats.back();
  RTCGeometry geom = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_ORIENTED_DISC_POINT);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), sc.size()));
  auto* n = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_NORMAL, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), sc.size()));
  if (!v || !n) {
    rtcReleaseGeometry(geom);
    m.check("allocating disc buffers");
    throw Error("Embree: cannot allocate disc buffers");
  }
  for (std::size_t i = 0; i < sc.size(); ++i) {
    const SplatCloud::Splat& s = sc.splat(i);
    for (int c = 0; c < 3; ++c) {
      v[4 * i + c] = float(s.centre[c]);
      n[3 * i + c] = s.normal[c];
    }
    v[4 * i + 3] = s.radius;
  }
  return m.attach(geom, Backend::kDiscs, std::uint32_t(m.splats.size() - 1), material_id);
}

void Scene::commit() {
  DenormalsZeroScope denormals;
  rtcCommitScene(impl_->scene);
  impl_->check("building the scene");
  impl_->committed = true;
  impl_->smooth_splats = false;
  for (const Object& object : impl_->objects)
    if (object.backend == Backend::kSplats &&
        impl_->splats[object.index]->surface() == SplatOptions::Surface::kSmooth)
      impl_->smooth_splats = true;
}

bool Scene::has_smooth_splats() const { return impl_->smooth_splats; }

std::optional<HitRecord> Scene::intersect(const Ray& ray, SplatShading shading) const {
  const Impl& m = *impl_;
  if (!m.committed || !traceable(ray)) return std::nullopt;
  DenormalsZeroScope denormals;
  Lane lane;
  lane.ray = ray;
  TraceContext ctx;
  rtcInitIntersectContext(&ctx.rtc);
  ctx.lanes = &lane;
  alignas(16) RTCRayHit rh;
  rh.ray.org_x = float(ray.origin.x);
  rh.ray.org_y = float(ray.origin.y);
  rh.ray.org_z = float(ray.origin.z);
  rh.ray.dir_x = float(ray.dir.x);
  rh.ray.dir_y = float(ray.dir.y);
  rh.ray.dir_z = float(ray.dir.z);
  rh.ray.tnear = ray_tnear(ray);
  rh.ray.tfar = float_up(ray.tfar);
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(m.scene, &ctx.rtc, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  return m.record(lane, rh.hit.geomID, rh.hit.primID, rh.ray.tfar, shading);
}

bool Scene::occluded(const Ray& ray) const {
  const Impl& m = *impl_;
  if (!m.committed || !traceable(ray)) return false;
  DenormalsZeroScope denormals;
  Lane lane;
  lane.ray = ray;
  TraceContext ctx;
  rtcInitIntersectContext(&ctx.rtc);
  ctx.lanes = &lane;
  alignas(16) RTCRay r;
  r.org_x = float(ray.origin.x);
  r.org_y = float(ray.origin.y);
  r.org_z = float(ray.origin.z);
  r.dir_x = float(ray.dir.x);
  r.dir_y = float(ray.dir.y);
  r.dir_z = float(ray.dir.z);
  r.tnear = ray_tnear(ray);
  r.tfar = float_up(ray.tfar);
  r.time = 0.0f;
  r.mask = 0xffffffffu;
  r.id = 0;
  r.flags = 0;
  rtcOccluded1(m.scene, &ctx.rtc, &r);
  return r.tfar < 0.0f;
}

void Scene::intersect(std::span<const Ray> rays, std::span<std::optional<HitRecord>> hits,
                      int packet_width) const {
  if (hits.size() != rays.size())
    throw std::invalid_argument("Scene::intersect: need one hit slot per ray");
  if (!impl_->committed) {
    for (auto& h : hits) h.reset();
    return;
  }
  DenormalsZeroScope denormals;
  switch (packet_width) {
    case 1:
      for (std::size_t i = 0; i < rays.size(); ++i) hits[i] = intersect(rays[i]);
      break;
    case 4:
      impl_->intersect_packets<4>(rays, hits);
      break;
    case 8:
      impl_->intersect_packets<8>(rays, hits);
      break;
    case 16:
      impl_->intersect_packets<16>(rays, hits);
      break;
    default:
      throw std::invalid_argument("Scene::intersect: packet width must be 1, 4, 8 or 16");
  }
}

void Scene::occluded(std::span<const Ray> rays, std::span<std::uint8_t> out,
                     int packet_width) const {
  if (out.size() != rays.size())
    throw std::invalid_argument("Scene::occluded: need one slot per ray");
  if (!impl_->committed) {
    std::fill(out.begin(), out.end(), std::uint8_t{0});
    return;
  }
  DenormalsZeroScope denormals;
  switch (packet_width) {
    case 1:
      for (std::size_t i = 0; i < rays.size(); ++i) out[i] = occluded(rays[i]);
      break;
    case 4:
      impl_->occluded_packets<4>(rays, out);
      break;
    case 8:
      impl_->occluded_packets<8>(rays, out);
      break;
    case 16:
      impl_->occluded_packets<16>(rays, out);
      break;
    default:
      throw std::invalid_argument("Scene::occluded: packet width must be 1, 4, 8 or 16");
  }
}

}  // namespace speclink
