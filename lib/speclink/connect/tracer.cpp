#include "speclink/connect/tracer.h"
#include "speclink/connect/optics.h"
#include "speclink/core/finite.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>

namespace speclink {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool finite(const DualVec3& v) {
  return speclink::finite(v.v) && speclink::finite(v.d0) && speclink::finite(v.d1);
}

// Section 3: closest point to s on the segment x + t v, t in [0, t_end] (t_end may be +inf),
// v unit. The clamp is inactive almost everywhere; where it is active dt* = 0.
DualVec3 closest_on_segment(const DualVec3& x, const DualVec3& v, const DualVec3* end, double t_end,
                            const glm::dvec3& s) {
  const Dual t = dot(DualVec3(s) - x, v);
  if (t.v <= 0.0) return x;
  if (t.v >= t_end && end != nullptr) return *end;
  return x + t * v;
}

}  // namespace

SpecularTracer::SpecularTracer(const World& world)
    : world_(&world), tnear_base_(1e-9 * world.scale()) {}

void SpecularTracer::trace(const glm::dvec3& x0, const DualVec3& v0, const glm::dvec3& target,
                           const TraceOptions& options, TraceResult& out) const {
  out.vertices.clear();
  out.shapes.clear();
  out.end = PathEnd::kEscaped;
  out.end_hit = false;
  out.has_residual = false;
  out.segment = -1;
  out.loss = kInf;
  out.ray_casts = 0;
  if (!finite(x0) || !finite(v0) || !finite(target) || glm::dot(v0.v, v0.v) == 0.0) {
    out.end = PathEnd::kDegenerate;
    return;
  }

  const auto consider = [&](int segment, const DualVec3& x, const DualVec3& v, const DualVec3* end,
                            double t_end) {
    if (segment < options.min_events) return;
    const DualVec3 c = closest_on_segment(x, v, end, t_end, target);
    const DualVec3 r = c - DualVec3(target);
    const double loss = glm::dot(r.v, r.v);
    const bool replace = options.loss == LossKind::kLastSegment ? true : loss < out.loss;
    if (replace && finite(r)) {
      out.has_residual = true;
      out.segment = segment;
      out.closest = c.v;
      out.residual = r.v;
      out.jacobian[0] = r.d0;
      out.jacobian[1] = r.d1;
      out.segment_dir = v.v;
      out.loss = loss;
    }
  };

  const Scene& scene = world_->scene();
  DualVec3 x(x0);
  DualVec3 v = normalize(v0);
  for (int events = 0;; ++events) {
    Ray ray{x.v, v.v, tnear(x.v), kInf};
    ++out.ray_casts;
    const std::optional<HitRecord> hit = scene.intersect(
        ray, options.splat_disks ? Scene::SplatShading::kDisks : Scene::SplatShading::kAsBuilt);
    if (!hit) {
      consider(events, x, v, nullptr, kInf);
      out.end = PathEnd::kEscaped;
      break;
    }
    // Re-intersect the dual ray with the primitive's plane: exact t and dt (section 4).
    const Dual t = dot(DualVec3(hit->ng), DualVec3(hit->p) - x) / dot(DualVec3(hit->ng), v);
    DualVec3 xh = x + t * v;
    xh.v = hit->p;  // the backend's double hit point (equal up to rounding)
    consider(events, x, v, &xh, t.v);

    const Material& material = world_->material_of(*hit);
    out.end_hit = true;
    out.end_point = hit->p;
    out.end_object = hit->object_id;
    if (!material.specular()) {
      out.end = PathEnd::kDiffuse;
      break;
    }
    if (!options.allowed_objects.empty() && (hit->object_id >= options.allowed_objects.size() ||
                                             options.allowed_objects[hit->object_id] == 0)) {
      out.end = PathEnd::kExcluded;
      break;
    }
    if (events >= options.max_events) {
      out.end = PathEnd::kMaxEvents;
      break;
    }

    const DualVec3 n(hit->ns, hit->dn_dp * xh.d0, hit->dn_dp * xh.d1);
    // The vertex keeps the shading normal on the geometric normal's side (d.n < 0: the ray came
    // from the front), as the path tracer orients it.
    const bool ns_front = glm::dot(hit->ns, hit->ng) >= 0.0;
    PathVertex vertex{hit->p,           ns_front ? hit->ns : -hit->ns, hit->object_id, hit->prim_id,
                      hit->material_id, SpecularEvent::kReflect};
    DualVec3 v_next;
    VertexShape shape{hit->ng, ns_front ? hit->dn_dp : -hit->dn_dp, 0.0};
    const bool entering = glm::dot(v.v, hit->ng) < 0.0;
    // Facing the incoming ray: the geometric normal, and the shading normal turned to its side.
    const glm::dvec3 ngf = entering ? hit->ng : -hit->ng;
    const DualVec3 nf = entering == ns_front ? n : -n;
    const Dual c = -dot(v, nf);
    // The path tracer's checks. It never traces the splats' disks: on them (the solver's coarse
    // iterations far from a solution) a mirror reflects whatever the side, and the scattered
    // direction is not checked below.
    const bool side_checks = !options.splat_disks;
    if (!(c.v > 0.0) && (side_checks || material.kind != Material::Kind::kMirror)) {
      out.end = PathEnd::kDegenerate;  // the shading normal disagrees with the geometric side
      break;
    }
    if (material.kind == Material::Kind::kMirror) {
      v_next = reflect(v, nf);
    } else {
      const double eta = entering ? 1.0 / material.ior : material.ior;
      const Dual k = refraction_k(c, eta);
      if (k.v > 0.0 && events < 32 && ((options.fresnel >> events) & 1u) != 0) {
        v_next = reflect(v, nf);
        vertex.event = SpecularEvent::kFresnelReflection;
      } else if (k.v <= 0.0) {
        if (!options.allow_tir) {
          out.end = PathEnd::kTirNotAllowed;
          break;
        }
        v_next = reflect(v, nf);
        vertex.event = SpecularEvent::kTotalInternalReflection;
      } else {
        v_next = refract(v, nf, c, k, eta);
        shape.eta = eta;
        vertex.event = entering ? SpecularEvent::kRefractIn : SpecularEvent::kRefractOut;
      }
    }
    if (!finite(v_next) || !finite(xh)) {
      out.end = PathEnd::kDegenerate;
      break;
    }
    // Scattered about the shading normal, the direction can leave on the wrong side of the
    // surface (reflected into it, refracted back out): the path tracer drops such paths.
    const bool through =
        vertex.event == SpecularEvent::kRefractIn || vertex.event == SpecularEvent::kRefractOut;
    if (side_checks &&
        (through ? glm::dot(v_next.v, ngf) >= 0.0 : glm::dot(v_next.v, ngf) <= 0.0)) {
      out.end = PathEnd::kDegenerate;
      break;
    }
    if (out.vertices.empty()) {
      out.first_dp[0] = xh.d0;
      out.first_dp[1] = xh.d1;
    }
    out.vertices.push_back(vertex);
    out.shapes.push_back(shape);
    x = xh;
    v = v_next;
  }
}

}  // namespace speclink
