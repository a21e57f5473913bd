// The differentiable tracer's Jacobian against central finite differences, for every backend
// (analytic, mesh, splats) and every event type (reflection, refraction in and out, total
// internal reflection); docs/method.md section 1.3.
#include "speclink/connect/tracer.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "connect/connect_scenes.h"
#include "speclink/connect/solver.h"
#include "speclink/core/rng.h"

namespace speclink {
namespace {

using test::ConnectScene;
using test::Representation;

bool same_path(const TraceResult& a, const TraceResult& b) {
  if (a.vertices.size() != b.vertices.size() || a.segment != b.segment || !a.has_residual ||
      !b.has_residual || a.end != b.end)
    return false;
  for (std::size_t i = 0; i < a.vertices.size(); ++i)
    if (a.vertices[i].object_id != b.vertices[i].object_id ||
        a.vertices[i].prim_id != b.vertices[i].prim_id ||
        a.vertices[i].event != b.vertices[i].event)
      return false;
  return true;
}

struct FdReport {
  int checked = 0;
  int events[5] = {0, 0, 0, 0, 0};
  double worst = 0.0;  // max relative error
};

// dr/d(angles) of the trace `base` from x0 in direction w by Richardson-extrapolated central
// differences (error O(h^4)) at h and h / 2; false where the path (objects, primitives, events,
// minimizing segment) is not the same at every step.
bool central_jacobian(const SpecularTracer& tracer, const glm::dvec3& x0, const glm::dvec3& w,
                      const glm::dvec3& target, const TraceOptions& options,
                      const TraceResult& base, double h, glm::dvec3 fd[2]) {
  TraceResult plus, minus;
  for (int k = 0; k < 2; ++k) {
    glm::dvec3 central[2];
    for (int level = 0; level < 2; ++level) {
      const double hh = level == 0 ? h : 0.5 * h;
      const glm::dvec3 wp = step_direction(w, k == 0 ? hh : 0.0, k == 1 ? hh : 0.0);
      const glm::dvec3 wm = step_direction(w, k == 0 ? -hh : 0.0, k == 1 ? -hh : 0.0);
      tracer.trace(x0, centred_direction(wp), target, options, plus);
      tracer.trace(x0, centred_direction(wm), target, options, minus);
      if (!same_path(base, plus) || !same_path(base, minus)) return false;
      central[level] = (plus.residual - minus.residual) / (2.0 * hh);
    }
    fd[k] = (4.0 * central[1] - central[0]) / 3.0;
  }
  return true;
}

// Traces random seeds towards the casters and compares dr/d(angles) with central differences
// wherever the path is the same at +-h.
FdReport check_jacobians(const ConnectScene& s, const glm::dvec3& x0, int seeds, double h,
                         std::uint32_t fresnel = 0) {
  SpecularTracer tracer(s.world);
  TraceOptions options;
  options.max_events = s.max_events;
  options.fresnel = fresnel;
  Rng rng(7);
  FdReport report;
  TraceResult base;
  for (int i = 0; i < seeds; ++i) {
    const std::uint32_t id = s.casters[rng.below(std::uint32_t(s.casters.size()))];
    const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
    const glm::dvec3 w = glm::normalize(s.world.sample_point(id, u1, u2, u3) - x0);
    tracer.trace(x0, centred_direction(w), s.target, options, base);
    if (!base.has_residual || base.vertices.empty()) continue;
    glm::dvec3 fd[2];
    if (!central_jacobian(tracer, x0, w, s.target, options, base, h, fd)) continue;
    ++report.checked;
    for (const PathVertex& v : base.vertices) ++report.events[int(v.event)];
    const double scale =
        std::max({1.0, glm::length(base.jacobian[0]), glm::length(base.jacobian[1])});
    for (int k = 0; k < 2; ++k) {
      const double err = glm::length(fd[k] - base.jacobian[k]) / scale;
      report.worst = std::max(report.worst, err);
      EXPECT_LT(err, 1e-5) << s.name << " seed " << i << " column " << k << ": analytic ("
                           << base.jacobian[k].x << ", " << base.jacobian[k].y << ", "
                           << base.jacobian[k].z << ") fd (" << fd[k].x << ", " << fd[k].y << ", "
                           << fd[k].z << ")";
    }
  }
  return report;
}

constexpr Representation kAll[] = {Representation::kAnalytic, Representation::kMesh,
                                   Representation::kCloud};

test::SceneDetail small_detail() {
  test::SceneDetail d;
  d.cloud_density = 4e3;  // enough for the jet fit, quick to build
  return d;
}

TEST(TracerJacobian, RefractionInAndOutOfGlassSphere) {
  for (Representation rep : kAll) {
    const ConnectScene s = test::glass_sphere(rep, small_detail());
    const FdReport r = check_jacobians(s, s.x0, 200, 1e-6);
    SCOPED_TRACE(s.name);
    EXPECT_GE(r.checked, 60);
    EXPECT_GT(r.events[int(SpecularEvent::kRefractIn)], 0);
    EXPECT_GT(r.events[int(SpecularEvent::kRefractOut)], 0);
  }
}

TEST(TracerJacobian, ReflectionOnMirrorRing) {
  for (Representation rep : kAll) {
    const ConnectScene s = test::mirror_ring(rep, small_detail());
    const FdReport r = check_jacobians(s, s.x0, 200, 1e-6);
    SCOPED_TRACE(s.name);
    EXPECT_GE(r.checked, 60);
    EXPECT_GT(r.events[int(SpecularEvent::kReflect)], 0);
  }
}

TEST(TracerJacobian, ThreeEventsThroughSlabOnMirror) {
  for (Representation rep : kAll) {
    const ConnectScene s = test::slab_mirror(rep, small_detail());
    const FdReport r = check_jacobians(s, s.x0, 200, 1e-6);
    SCOPED_TRACE(s.name);
    EXPECT_GE(r.checked, 60);
    EXPECT_GT(r.events[int(SpecularEvent::kRefractIn)], 0);
    EXPECT_GT(r.events[int(SpecularEvent::kReflect)], 0);
    EXPECT_GT(r.events[int(SpecularEvent::kRefractOut)], 0);
  }
}

TEST(TracerJacobian, TotalInternalReflectionInsideGlassSphere) {
  for (Representation rep : kAll) {
    ConnectScene s = test::glass_sphere(rep, small_detail());
    s.max_events = 3;
    // From inside the glass, off-centre: steep rays to the near wall are totally reflected.
    const glm::dvec3 inside(0.75, 0.1, 1.5);
    const FdReport r = check_jacobians(s, inside, 300, 1e-6);
    SCOPED_TRACE(s.name);
    EXPECT_GE(r.checked, 60);
    EXPECT_GT(r.events[int(SpecularEvent::kTotalInternalReflection)], 10);
  }
}

TEST(TracerJacobian, FresnelReflectionOffAndInsideGlassSphere) {
  for (Representation rep : kAll) {
    ConnectScene s = test::glass_sphere(rep, small_detail());
    SCOPED_TRACE(s.name);
    // Off the outside (event 0 reflects), and inside (event 1 reflects: in, back, out).
    s.max_events = 1;
    const FdReport outside = check_jacobians(s, s.x0, 200, 1e-6, 0b1);
    EXPECT_GE(outside.checked, 60);
    EXPECT_GT(outside.events[int(SpecularEvent::kFresnelReflection)], 60);
    s.max_events = 3;
    const FdReport inside = check_jacobians(s, s.x0, 300, 1e-6, 0b10);
    EXPECT_GE(inside.checked, 60);
    EXPECT_GT(inside.events[int(SpecularEvent::kFresnelReflection)], 60);
    EXPECT_GT(inside.events[int(SpecularEvent::kRefractOut)], 60);
  }
}

TEST(Tracer, OnlySegmentsAfterMinEventsAreScored) {
  // A mirror plane z = 0 and a target above it: the reflected segment passes through s when
  // aimed at the image point; the direct segment (0 events) is excluded by min_events = 1.
  World w;
  const auto m = w.add_material({Material::Kind::kMirror, glm::dvec3(1.0), 1.0, "m"});
  w.add(AnalyticShape::quad({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}), m);
  w.commit();
  SpecularTracer tracer(w);
  const glm::dvec3 x0(-1, 0.3, 1), s(0.8, -0.2, 2), image(0.8, -0.2, -2);
  TraceResult r;
  TraceOptions options;
  options.max_events = 1;
  tracer.trace(x0, centred_direction(glm::normalize(image - x0)), s, options, r);
  ASSERT_TRUE(r.has_residual);
  EXPECT_EQ(r.segment, 1);
  ASSERT_EQ(r.vertices.size(), 1u);
  EXPECT_EQ(r.vertices[0].event, SpecularEvent::kReflect);
  EXPECT_LT(std::sqrt(r.loss), 1e-12);
  EXPECT_EQ(r.end, PathEnd::kEscaped);
  // Aimed straight at s, the path misses the mirror: no residual at all.
  tracer.trace(x0, centred_direction(glm::normalize(s - x0)), s, options, r);
  EXPECT_FALSE(r.has_residual);
  EXPECT_TRUE(std::isinf(r.loss));
  // With min_events = 0 the direct segment counts and passes through s.
  options.min_events = 0;
  tracer.trace(x0, centred_direction(glm::normalize(s - x0)), s, options, r);
  ASSERT_TRUE(r.has_residual);
  EXPECT_EQ(r.segment, 0);
  EXPECT_LT(std::sqrt(r.loss), 1e-12);
}

TEST(Tracer, MinOverSegmentsScoresTheClosestSegmentLastSegmentTheLast) {
  World w;
  const auto m = w.add_material({Material::Kind::kMirror, glm::dvec3(1.0), 1.0, "m"});
  w.add(AnalyticShape::quad({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}), m);
  w.commit();
  SpecularTracer tracer(w);
  // s lies on the incoming segment x0 -> (1, 0, 0); the reflected segment misses it.
  const glm::dvec3 x0(0, 0, 1), s(0.5, 0, 0.5);
  TraceOptions options;
  options.max_events = 1;
  options.min_events = 0;
  TraceResult r;
  options.loss = LossKind::kMinOverSegments;
  tracer.trace(x0, centred_direction(glm::normalize(glm::dvec3(1, 0, -1))), s, options, r);
  ASSERT_TRUE(r.has_residual);
  EXPECT_EQ(r.segment, 0);
  EXPECT_LT(std::sqrt(r.loss), 1e-12);
  options.loss = LossKind::kLastSegment;
  tracer.trace(x0, centred_direction(glm::normalize(glm::dvec3(1, 0, -1))), s, options, r);
  ASSERT_TRUE(r.has_residual);
  EXPECT_EQ(r.segment, 1);
  // The reflected segment starts at (1, 0, 0) going (1, 0, 1): s is behind it, so the closest
  // point is clamped to the vertex.
  EXPECT_NEAR(glm::length(r.closest - glm::dvec3(1, 0, 0)), 0.0, 1e-12);
}

TEST(Tracer, DiffuseSurfacesEndThePathAndClampTheSegment) {
  World w;
  const auto d = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "d"});
  const auto m = w.add_material({Material::Kind::kMirror, glm::dvec3(1.0), 1.0, "m"});
  w.add(AnalyticShape::quad({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}), m);
  w.add(AnalyticShape::quad({-10, -10, 3}, {20, 0, 0}, {0, 20, 0}), d);  // a ceiling
  w.commit();
  SpecularTracer tracer(w);
  TraceOptions options;
  options.max_events = 4;
  TraceResult r;
  const glm::dvec3 x0(0, 0, 1), target(5, 0, 10);  // above the ceiling: unreachable
  tracer.trace(x0, centred_direction(glm::normalize(glm::dvec3(1, 0, -1))), target, options, r);
  EXPECT_EQ(r.end, PathEnd::kDiffuse);
  ASSERT_EQ(r.vertices.size(), 1u);
  ASSERT_TRUE(r.has_residual);
  // The reflected segment ends on the ceiling at (4, 0, 3): the closest point is clamped there.
  EXPECT_NEAR(glm::length(r.closest - glm::dvec3(4, 0, 3)), 0.0, 1e-12);
  // Excluding the mirror ends the path at it.
  const std::uint8_t allowed[] = {0, 0};
  options.allowed_objects = allowed;
  tracer.trace(x0, centred_direction(glm::normalize(glm::dvec3(1, 0, -1))), target, options, r);
  EXPECT_EQ(r.end, PathEnd::kExcluded);
  EXPECT_FALSE(r.has_residual);
}

// A quad (z = 0, winding normal +z) whose shading normals lean 30 degrees towards +x: a
// direction scattered about the shading normal can leave on the wrong side of the surface. The
// path tracer drops such a path, so the tracer ends it too (kDegenerate): for a mirror, a
// Fresnel reflection and a refraction out of glass. Steeper rays on the same quad go on.
// (The quad is hit off its diagonal: the rays aim at (0.1, 0.3, 0).)
TEST(Tracer, ScatteringToTheWrongSideOfTheSurfaceEndsThePath) {
  TriangleMesh quad;
  quad.positions = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  quad.triangles = {{0, 1, 2}, {0, 2, 3}};
  quad.normals.assign(4, glm::dvec3(0.5, 0.0, std::sqrt(0.75)));
  auto along_x = [](double elevation_degrees) {
    const double e = elevation_degrees * std::numbers::pi / 180.0;
    return glm::dvec3(std::cos(e), 0.0, std::sin(e));
  };
  // Down at 40 degrees: the cosine to the shading normal is 0.17 and the mirror direction
  // (0.94, 0, -0.34) goes down; at 70 degrees it goes up. Up from below at 19 degrees: the
  // refracted direction (0.94, 0, -0.34) goes back down; at 45 degrees it leaves upwards.
  struct Case {
    Material::Kind kind;
    std::uint32_t fresnel;
    double wrong, right;  // elevations
    SpecularEvent event;
  };
  for (const Case& c :
       {Case{Material::Kind::kMirror, 0u, -40, -70, SpecularEvent::kReflect},
        Case{Material::Kind::kDielectric, 1u, -40, -70, SpecularEvent::kFresnelReflection},
        Case{Material::Kind::kDielectric, 0u, 19, 45, SpecularEvent::kRefractOut}}) {
    SCOPED_TRACE(int(c.event));
    World w;
    const auto m = w.add_material({c.kind, glm::dvec3(1.0), 1.5, "m"});
    w.add(quad, m);
    w.commit();
    SpecularTracer tracer(w);
    TraceOptions options;
    options.fresnel = c.fresnel;
    TraceResult r;
    const glm::dvec3 wrong = along_x(c.wrong), right = along_x(c.right), aim(0.1, 0.3, 0.0);
    tracer.trace(aim - wrong, centred_direction(wrong), {0, 0, 5}, options, r);
    EXPECT_EQ(r.end, PathEnd::kDegenerate);
    EXPECT_TRUE(r.vertices.empty());
    EXPECT_FALSE(r.has_residual);
    tracer.trace(aim - right, centred_direction(right), {0, 0, 5}, options, r);
    EXPECT_EQ(r.end, PathEnd::kEscaped);
    ASSERT_EQ(r.vertices.size(), 1u);
    EXPECT_EQ(r.vertices[0].event, c.event);
    // The solver's coarse iterations (on splat disks, which the path tracer never traces) do
    // not check the scattered direction: they only lead towards a solution.
    options.splat_disks = true;
    tracer.trace(aim - wrong, centred_direction(wrong), {0, 0, 5}, options, r);
    EXPECT_EQ(r.end, PathEnd::kEscaped);
    EXPECT_EQ(r.vertices.size(), 1u);
  }
}

// Hits on a splat knife edge whose blended shading normal points to the other side of the
// geometric normal (ns . ng < 0; tests/geometry/geometry_test_util.h), on the smooth surface and on
// the disks. As documented in tracer.h: the vertex keeps ns turned to ng's side, the side of a
// dielectric (entering or leaving, hence eta) comes from ng alone, the event scatters about
// the turned normal facing the ray, and a path on which that normal faces away from the ray,
// or whose scattered direction leaves on the wrong side of ng, ends kDegenerate. The Jacobian
// (whose dn flips with the normal) matches central differences, and nothing is NaN.
TEST(Tracer, SplatHitsWithTheShadingNormalOpposingTheGeometricNormal) {
  for (SplatOptions::Surface surface :
       {SplatOptions::Surface::kSmooth, SplatOptions::Surface::kDisks}) {
    for (Material::Kind kind : {Material::Kind::kMirror, Material::Kind::kDielectric}) {
      SCOPED_TRACE(std::string(surface == SplatOptions::Surface::kSmooth ? "smooth" : "disks") +
                   (kind == Material::Kind::kMirror ? " mirror" : " glass"));
      World w;
      const auto m = w.add_material({kind, glm::dvec3(1.0), 1.5, "m"});
      w.add(test::knife_edge_splats(surface), m);
      w.commit();
      SpecularTracer tracer(w);
      TraceOptions options;
      options.max_events = 1;
      const glm::dvec3 target(0.5, 0.2, 2.0);
      Rng rng(31);
      int opposed = 0, kept = 0, dropped = 0, checked = 0;
      TraceResult r;
      for (int k = 0; k < 6000; ++k) {
        // Towards a point of the wedge's inside near the edge, from 3 away in any direction.
        const double z = 2.0 * rng.uniform() - 1.0, phi = 2.0 * std::numbers::pi * rng.uniform();
        const double rho = std::sqrt(1.0 - z * z);
        const DualVec3 v0 = centred_direction({rho * std::cos(phi), rho * std::sin(phi), z});
        const glm::dvec3 d = normalize(v0).v;  // the tracer's first ray, to the last bit
        const glm::dvec3 aim(-0.15 * rng.uniform(), 1.6 * rng.uniform() - 0.8, 0.0);
        const glm::dvec3 x0 = aim - 3.0 * d;
        const std::optional<HitRecord> hit = w.scene().intersect(
            Ray{x0, d, tracer.tnear(x0), std::numeric_limits<double>::infinity()});
        if (!hit || !(glm::dot(hit->ns, hit->ng) < 0.0)) continue;
        ++opposed;
        const bool entering = glm::dot(d, hit->ng) < 0.0;
        const glm::dvec3 ngf = entering ? hit->ng : -hit->ng;  // facing the ray
        const glm::dvec3 nf = entering ? -hit->ns : hit->ns;   // ns turned to ngf's side
        const double cos_i = -glm::dot(d, nf);
        tracer.trace(x0, v0, target, options, r);
        ASSERT_GE(r.ray_casts, 1);
        if (r.vertices.empty()) {
          ++dropped;
          EXPECT_EQ(r.end, PathEnd::kDegenerate);
          EXPECT_FALSE(r.has_residual);
          continue;
        }
        ++kept;
        const PathVertex& v = r.vertices[0];
        EXPECT_EQ(v.p, hit->p);
        EXPECT_EQ(v.n, -hit->ns);  // turned to the geometric normal's side
        EXPECT_GT(cos_i, 0.0) << "kept a vertex whose turned shading normal faces away";
        ASSERT_TRUE(r.has_residual);
        EXPECT_TRUE(std::isfinite(r.loss));
        for (const glm::dvec3& c : {r.residual, r.jacobian[0], r.jacobian[1], r.segment_dir})
          EXPECT_TRUE(std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z));
        const glm::dvec3 out = r.segment_dir;
        if (kind == Material::Kind::kMirror) {
          EXPECT_EQ(v.event, SpecularEvent::kReflect);
          EXPECT_LT(glm::length(out - (d + 2.0 * cos_i * nf)), 1e-12);
          EXPECT_GT(glm::dot(out, ngf), 0.0);
        } else {
          // The side from ng, whatever ns says: into the glass (d . ng < 0) with eta = 1 / 1.5,
          // else out of it with eta = 1.5.
          const double eta = entering ? 1.0 / 1.5 : 1.5;
          const bool tir = eta * eta * (1.0 - cos_i * cos_i) >= 1.0;
          EXPECT_EQ(v.event, tir        ? SpecularEvent::kTotalInternalReflection
                             : entering ? SpecularEvent::kRefractIn
                                        : SpecularEvent::kRefractOut);
          if (!tir) {  // Snell's law about the turned normal, through the surface
            EXPECT_NEAR(glm::length(glm::cross(out, nf)), eta * glm::length(glm::cross(d, nf)),
                        1e-12);
            EXPECT_LT(glm::dot(out, ngf), 0.0);
          }
        }
        glm::dvec3 fd[2];
        if (!central_jacobian(tracer, x0, d, target, options, r, 1e-6, fd)) continue;
        ++checked;
        const double scale =
            std::max({1.0, glm::length(r.jacobian[0]), glm::length(r.jacobian[1])});
        for (int c = 0; c < 2; ++c)
          EXPECT_LT(glm::length(fd[c] - r.jacobian[c]) / scale, 1e-5) << k << " column " << c;
      }
      std::printf("%d hits with ns.ng < 0: %d kept, %d dropped, %d Jacobians checked\n", opposed,
                  kept, dropped, checked);
      EXPECT_GE(kept, 10);
      EXPECT_GE(dropped, 100);
      EXPECT_GE(checked, 10);
    }
  }
}

TEST(Tracer, NonFiniteInputIsDegenerateNotNan) {
  World w;
  const auto m = w.add_material({Material::Kind::kMirror, glm::dvec3(1.0), 1.0, "m"});
  w.add(AnalyticShape::sphere({0, 0, 0}, 1.0), m);
  w.commit();
  SpecularTracer tracer(w);
  TraceResult r;
  const double nan = std::nan("");
  tracer.trace({nan, 0, 0}, centred_direction({1, 0, 0}), {0, 0, 5}, {}, r);
  EXPECT_EQ(r.end, PathEnd::kDegenerate);
  EXPECT_FALSE(r.has_residual);
  tracer.trace({0, 0, 5}, DualVec3(glm::dvec3(0.0)), {0, 0, 5}, {}, r);
  EXPECT_EQ(r.end, PathEnd::kDegenerate);
}

}  // namespace
}  // namespace speclink

namespace speclink {
namespace {

// The CLI's JSON and the Python module name events by to_string: distinct names, none unknown.
TEST(SpecularEventNames, EachEventHasItsOwnName) {
  const SpecularEvent all[] = {SpecularEvent::kReflect, SpecularEvent::kRefractIn,
                               SpecularEvent::kRefractOut, SpecularEvent::kTotalInternalReflection,
                               SpecularEvent::kFresnelReflection};
  const char* expected[] = {"reflect", "refract-in", "refract-out", "tir", "fresnel-reflect"};
  for (std::size_t i = 0; i < std::size(all); ++i) EXPECT_EQ(to_string(all[i]), expected[i]);
}

}  // namespace
}  // namespace speclink
