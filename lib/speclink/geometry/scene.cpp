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

float round_down(double x) {
  float f = float(x);
  if (double(f) > x) f = std::nextafter(f, -kInfF);
  return f;
}
float round_up(double x) {
  float f = float(x);
  if (double(f) < x) f = std::nextafter(f, kInfF);
  return f;
}

// Rounded outwards and padded by 2 float ulps of the coordinates, so that Embree's float
// traversal (float ray origin) does not cull candidates the double test would accept.
void set_bounds(RTCBounds* b, glm::dvec3 lo, glm::dvec3 hi) {
  const double m = std::max({std::abs(lo.x), std::abs(lo.y), std::abs(lo.z), std::abs(hi.x),
                             std::abs(hi.y), std::abs(hi.z)});
  const glm::dvec3 pad(2.4e-7 * m);
  lo -= pad;
  hi += pad;
  b->lower_x = round_down(lo.x);
  b->lower_y = round_down(lo.y);
  b->lower_z = round_down(lo.z);
  b->upper_x = round_up(hi.x);
  b->upper_y = round_up(hi.y);
  b->upper_z = round_up(hi.z);
}

// The intersect context: Embree's first (it is passed to the callbacks by pointer), then the
// caller's double ray and the best user-geometry hit found so far, in double. Only single rays
// (N == 1) are traced.
struct TraceContext {
  RTCIntersectContext rtc;
  Ray ray;
  double t = 0.0;
  std::uint32_t geom = RTC_INVALID_GEOMETRY_ID;
  std::uint32_t prim = 0;
  const std::vector<TriangleMesh*>* meshes = nullptr;
};

TraceContext* trace_context(RTCIntersectContext* c) { return reinterpret_cast<TraceContext*>(c); }

// The double ray with tfar lowered to the current closest hit.
Ray current_ray(const TraceContext& ctx, RTCRayHit& rh) {
  Ray r = ctx.ray;
  r.tfar = std::min(r.tfar, double(rh.ray.tfar));
  if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID && rh.hit.geomID == ctx.geom)
    r.tfar = std::min(r.tfar, ctx.t);
  return r;
}

void accept(TraceContext& ctx, RTCRayHit& rh, double t, std::uint32_t geom, std::uint32_t prim) {
  ctx.t = t;
  ctx.geom = geom;
  ctx.prim = prim;
  rh.ray.tfar = round_up(t);
  rh.hit.geomID = geom;
  rh.hit.primID = prim;
  rh.hit.u = rh.hit.v = 0.0f;
  rh.hit.Ng_x = rh.hit.Ng_y = 0.0f;
  rh.hit.Ng_z = 1.0f;
  rh.hit.instID[0] = ctx.rtc.instID[0];
}

// --- analytic shapes: one user primitive per shape

void analytic_bounds(const RTCBoundsFunctionArguments* args) {
  const auto* shape = static_cast<const AnalyticShape*>(args->geometryUserPtr);
  const Aabb b = shape->bounds();
  set_bounds(args->bounds_o, b.min, b.max);
}

void analytic_intersect(const RTCIntersectFunctionNArguments* args) {
  if (args->N != 1 || !args->valid[0]) return;
  TraceContext& ctx = *trace_context(args->context);
  auto& rh = *reinterpret_cast<RTCRayHit*>(args->rayhit);
  const auto* shape = static_cast<const AnalyticShape*>(args->geometryUserPtr);
  const std::optional<HitRecord> hit = shape->intersect(current_ray(ctx, rh));
  if (hit) accept(ctx, rh, hit->t, args->geomID, args->primID);
}

void analytic_occluded(const RTCOccludedFunctionNArguments* args) {
  if (args->N != 1 || !args->valid[0]) return;
  TraceContext& ctx = *trace_context(args->context);
  auto& ray = *reinterpret_cast<RTCRay*>(args->ray);
  const auto* shape = static_cast<const AnalyticShape*>(args->geometryUserPtr);
  if (shape->occluded(ctx.ray)) ray.tfar = -kInfF;
}

// --- splat clouds: one user primitive per splat

void splat_bounds(const RTCBoundsFunctionArguments* args) {
  const auto* cloud = static_cast<const SplatCloud*>(args->geometryUserPtr);
  const SplatCloud::Splat& s = cloud->splat(args->primID);
  const glm::dvec3 n(s.normal);
  const double r = double(s.radius) * (1.0 + 1e-6);
  const glm::dvec3 half(r * std::sqrt(std::max(0.0, 1.0 - n.x * n.x)),
                        r * std::sqrt(std::max(0.0, 1.0 - n.y * n.y)),
                        r * std::sqrt(std::max(0.0, 1.0 - n.z * n.z)));
  const glm::dvec3 pad(1e-7 * r);
  set_bounds(args->bounds_o, s.centre - half - pad, s.centre + half + pad);
}

void splat_intersect(const RTCIntersectFunctionNArguments* args) {
  if (args->N != 1 || !args->valid[0]) return;
  TraceContext& ctx = *trace_context(args->context);
  auto& rh = *reinterpret_cast<RTCRayHit*>(args->rayhit);
  const auto* cloud = static_cast<const SplatCloud*>(args->geometryUserPtr);
  if (const std::optional<double> t = cloud->hit_splat(args->primID, current_ray(ctx, rh)))
    accept(ctx, rh, *t, args->geomID, args->primID);
}

void splat_occluded(const RTCOccludedFunctionNArguments* args) {
  if (args->N != 1 || !args->valid[0]) return;
  TraceContext& ctx = *trace_context(args->context);
  auto& ray = *reinterpret_cast<RTCRay*>(args->ray);
  const auto* cloud = static_cast<const SplatCloud*>(args->geometryUserPtr);
  if (cloud->hit_splat(args->primID, ctx.ray)) ray.tfar = -kInfF;
}

// --- triangles: Embree's, each candidate re-intersected in double by this filter

void triangle_filter(const RTCFilterFunctionNArguments* args) {
  const TraceContext& ctx = *trace_context(args->context);
  const auto* mesh = static_cast<const TriangleMesh*>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i) {
    if (!args->valid[i]) continue;
    if (args->N != 1) continue;  // only single rays carry a double ray
    const TriangleHit h = intersect_triangle(*mesh, RTCHitN_primID(args->hit, args->N, i), ctx.ray);
    if (!(h.t > ctx.ray.tnear && h.t < ctx.ray.tfar)) args->valid[i] = 0;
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

}  // namespace

struct Scene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::string last_error;
  std::atomic<std::int64_t> embree_bytes{0};
  bool committed = false;
  std::vector<Object> objects;
  std::vector<std::unique_ptr<AnalyticShape>> shapes;
  std::vector<std::unique_ptr<TriangleMesh>> meshes;
  std::vector<std::unique_ptr<SplatCloud>> splats;  // kSplats and kDiscs

  Impl() {
    device = rtcNewDevice(nullptr);
    if (!device) throw Error("Embree: cannot create a device");
    rtcSetDeviceErrorFunction(device, error_callback, &last_error);
    rtcSetDeviceMemoryMonitorFunction(device, memory_callback, &embree_bytes);
    scene = rtcNewScene(device);
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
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
};

Scene::Scene() : impl_(std::make_unique<Impl>()) {}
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
  RTCGeometry geom = m.user_geometry(sc.size(), &sc, splat_bounds, splat_intersect, splat_occluded);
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
}

std::optional<HitRecord> Scene::intersect(const Ray& ray) const {
  const Impl& m = *impl_;
  if (!m.committed) return std::nullopt;
  DenormalsZeroScope denormals;
  TraceContext ctx;
  rtcInitIntersectContext(&ctx.rtc);
  ctx.ray = ray;
  alignas(16) RTCRayHit rh;
  rh.ray.org_x = float(ray.origin.x);
  rh.ray.org_y = float(ray.origin.y);
  rh.ray.org_z = float(ray.origin.z);
  rh.ray.dir_x = float(ray.dir.x);
  rh.ray.dir_y = float(ray.dir.y);
  rh.ray.dir_z = float(ray.dir.z);
  rh.ray.tnear = std::max(0.0f, round_down(ray.tnear));
  rh.ray.tfar = round_up(ray.tfar);
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(m.scene, &ctx.rtc, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;

  const Object& object = m.objects[rh.hit.geomID];
  const std::uint32_t prim = rh.hit.primID;
  HitRecord hit;
  switch (object.backend) {
    case Backend::kAnalytic: {
      hit.t = ctx.t;
      hit.p = ray.origin + ctx.t * ray.dir;
      m.shapes[object.index]->normal_and_shape(hit.p, hit.ng, hit.dn_dp);
      hit.ns = hit.ng;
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
      hit.t = ctx.t;
      m.splats[object.index]->shade(prim, ray.origin + ctx.t * ray.dir, hit);
      break;
    }
    case Backend::kDiscs: {
      const SplatCloud& sc = *m.splats[object.index];
      const glm::dvec3 n = glm::normalize(glm::dvec3(sc.splat(prim).normal));
      const double dn = glm::dot(ray.dir, n);
      const double t = dn != 0.0 ? glm::dot(sc.splat(prim).centre - ray.origin, n) / dn : 0.0;
      hit.t = std::isfinite(t) && t > 0.0 ? t : double(rh.ray.tfar);
      hit.p = ray.origin + hit.t * ray.dir;
      hit.ng = hit.ns = n;
      hit.dn_dp = glm::dmat3(0.0);
      hit.prim_id = sc.source(prim);
      break;
    }
  }
  hit.object_id = rh.hit.geomID;
  hit.material_id = object.material_id;
  return hit;
}

bool Scene::occluded(const Ray& ray) const {
  const Impl& m = *impl_;
  if (!m.committed) return false;
  DenormalsZeroScope denormals;
  TraceContext ctx;
  rtcInitIntersectContext(&ctx.rtc);
  ctx.ray = ray;
  alignas(16) RTCRay r;
  r.org_x = float(ray.origin.x);
  r.org_y = float(ray.origin.y);
  r.org_z = float(ray.origin.z);
  r.dir_x = float(ray.dir.x);
  r.dir_y = float(ray.dir.y);
  r.dir_z = float(ray.dir.z);
  r.tnear = std::max(0.0f, round_down(ray.tnear));
  r.tfar = round_up(ray.tfar);
  r.time = 0.0f;
  r.mask = 0xffffffffu;
  r.id = 0;
  r.flags = 0;
  rtcOccluded1(m.scene, &ctx.rtc, &r);
  return r.tfar < 0.0f;
}

}  // namespace speclink
