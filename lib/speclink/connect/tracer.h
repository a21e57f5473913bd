// The differentiable specular tracer (docs/method.md sections 1.1 to 1.3): traces an initial
// direction v0 from x0 through up to `max_events` reflections / refractions / total internal
// reflections with ordinary ray casts, carrying the derivative of every quantity with respect to
// two parameters of v0 (connect/dual.h), and evaluates the loss of section 3 against a target s:
// the closest point s*_i to s on segment i and the residual r = s*_i - s with its 3x2 Jacobian,
// for the last segment (default) or the segment minimizing L = |s*_i - s|^2 (section 3).
//
// Written once for every backend: it sees only HitRecord (t, p, ng, ns, dn_dp, ids) and the
// World's materials. Conventions:
// - Hit distance and point: the dual ray is re-intersected with the plane of the hit
//   primitive (p, ng), which gives dt = -ng.(dx + t dv) / (ng.v) exactly (section 4).
// - Normal: dn = (dn/dx) dx with the record's shape operator.
// - Mirrors reflect on both sides. Dielectrics are entered when v.ng < 0 (normals point out of
//   the glass), with eta = 1 / ior, and left with eta = ior; k < 0 is total internal reflection;
//   events TraceOptions::fresnel selects reflect there instead of refracting.
// - Diffuse surfaces end the path (a connection may not pass them), as does a specular surface
//   the caller excluded, or a specular hit after max_events events.
#pragma once

#include <algorithm>
#include <cmath>

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "speclink/connect/dual.h"
#include "speclink/core/enum_names.h"
#include "speclink/geometry/world.h"

namespace speclink {

enum class SpecularEvent : std::uint8_t {
  kReflect,                  // mirror
  kRefractIn,                // into a dielectric
  kRefractOut,               // out of a dielectric
  kTotalInternalReflection,  // inside a dielectric, k < 0
  kFresnelReflection,        // off a dielectric where it could refract (TraceOptions::fresnel)
};

// The names the CLI's and the Python module's outputs use.
template <>
struct EnumNames<SpecularEvent> {
  static constexpr std::array<EnumName<SpecularEvent>, 5> kValues{{
      {SpecularEvent::kReflect, "reflect"},
      {SpecularEvent::kRefractIn, "refract-in"},
      {SpecularEvent::kRefractOut, "refract-out"},
      {SpecularEvent::kTotalInternalReflection, "tir"},
      {SpecularEvent::kFresnelReflection, "fresnel-reflect"},
  }};
};

struct PathVertex {
  glm::dvec3 p{0.0};
  glm::dvec3 n{0.0};  // the hit record's shading normal, turned to its geometric normal's side
  std::uint32_t object_id = 0, prim_id = 0, material_id = 0;
  SpecularEvent event = SpecularEvent::kReflect;
};

// What the solver's local model (connect/local_model.h) needs of a vertex beyond PathVertex.
struct VertexShape {
  glm::dvec3 ng{0.0};     // the hit primitive's geometric normal (PathVertex::n is on its side)
  glm::dmat3 dn_dp{0.0};  // the shape operator of PathVertex::n (negated when ns was turned)
  double eta = 0.0;       // n1 / n2 of a refraction; 0 for the reflections
};

// Why the traced path stopped.
enum class PathEnd : std::uint8_t {
  kEscaped,        // the last segment left the scene
  kDiffuse,        // hit a diffuse surface
  kMaxEvents,      // hit a specular surface after max_events events
  kExcluded,       // hit a specular surface the caller did not allow
  kTirNotAllowed,  // total internal reflection with allow_tir == false
  // The shading normal on the wrong side of the ray, the scattered direction on the wrong side
  // of the surface (reflected into it, refracted back out), or a non-finite derivative.
  kDegenerate,
};

// Which segment's closest point to s is the residual.
enum class LossKind : std::uint8_t {
  // The last segment of the path (after its final event): smooth wherever the path keeps its
  // events, and without the spurious minima of kMinOverSegments at vertices where an earlier
  // segment's clamped end is closest to s (27 % of lm solves on slab-mirror stop there).
  kLastSegment,
  kMinOverSegments,  // docs/method.md section 1.2 (the thesis): min over segments i >= min_events
};
template <>
struct EnumNames<LossKind> {
  static constexpr std::array<EnumName<LossKind>, 2> kValues{{
      {LossKind::kLastSegment, "last"},
      {LossKind::kMinOverSegments, "min"},
  }};
};

struct TraceOptions {
  int max_events = 2;
  // Segments before this many events do not count in the loss: the default excludes the direct
  // segment x0 -> s, which is not a specular connection.
  int min_events = 1;
  bool allow_tir = true;
  LossKind loss = LossKind::kLastSegment;
  // Bit j set: the path's event j (0-based), if at a dielectric that would refract, reflects
  // instead (the Fresnel-reflected branch). 0: dielectrics always refract (or reflect totally).
  std::uint32_t fresnel = 0;
  // Empty: every specular object may carry a vertex. Else allowed_objects[object_id] != 0.
  std::span<const std::uint8_t> allowed_objects;
  // Splat clouds on their disks rather than their smooth surface (Scene::SplatShading): the
  // solver's coarse iterations far from a solution (SolveOptions::coarse_until).
  bool splat_disks = false;
};

// One evaluation. Reused across calls (vectors keep their capacity).
struct TraceResult {
  std::vector<PathVertex> vertices;  // the specular vertices x1 .. xk, in order
  std::vector<VertexShape> shapes;   // parallel to vertices
  PathEnd end = PathEnd::kEscaped;
  bool end_hit = false;       // the path ended on a surface (not kEscaped)
  glm::dvec3 end_point{0.0};  // that hit point
  std::uint32_t end_object = 0;

  bool has_residual = false;  // some segment with >= min_events events exists
  int segment = -1;           // i*: the minimizing segment leaves vertex i* (0 = x0)
  glm::dvec3 closest{0.0};    // s*_{i*}
  glm::dvec3 residual{0.0};   // r = s* - s
  glm::dvec3 jacobian[2]{glm::dvec3(0.0), glm::dvec3(0.0)};  // dr/dp0, dr/dp1
  glm::dvec3 segment_dir{0.0};                               // unit direction of segment i*
  double loss = 0.0;                                         // |r|^2 (infinity without a residual)
  int ray_casts = 0;
  // The first specular vertex x1 (valid when vertices is not empty): dx1/dp0, dx1/dp1 (tangent
  // to the surface). The lm solver maps its step through the surface with them and the first
  // vertex's normal and shape operator (SolveOptions::surface_step).
  glm::dvec3 first_dp[2]{glm::dvec3(0.0), glm::dvec3(0.0)};
};

// The small per-thread state of the tracer (its tolerances come from the world's scale).
class SpecularTracer {
 public:
  explicit SpecularTracer(const World& world);

  // Traces v0 (a unit direction whose Jacobian columns are dv0/dp0, dv0/dp1) from x0 against
  // target s. Never throws; non-finite input gives end kDegenerate and no residual.
  void trace(const glm::dvec3& x0, const DualVec3& v0, const glm::dvec3& target,
             const TraceOptions& options, TraceResult& out) const;

  const World& world() const { return *world_; }
  // The self-intersection offset of a ray leaving x: 1e-9 of the scene scale plus the rounding
  // of x's coordinates.
  double tnear(const glm::dvec3& x) const {
    return tnear_base_ + 4e-15 * std::max({std::abs(x.x), std::abs(x.y), std::abs(x.z)});
  }

 private:
  const World* world_;
  double tnear_base_;  // absolute part of the self-intersection offset (1e-9 x scene scale)
};

}  // namespace speclink
