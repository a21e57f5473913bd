// The differentiable tracer's Jacobian against central finite differences, for every backend
// (analytic, mesh, splats) and every event type (reflection, refraction in and out, total
// internal reflection); METHOD.md section 4.
#include "speclink/connect/tracer.h"

#include <cmath>
#include <numbers>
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

// Traces random seeds towards the casters and compares dr/d(angles) with central differences
// wherever the path (objects, primitives, events, minimizing segment) is the same at +-h.
FdReport check_jacobians(const ConnectScene& s, const glm::dvec3& x0, int seeds, double h,
                         std::uint32_t fresnel = 0) {
  SpecularTracer tracer(s.world);
  TraceOptions options;
  options.max_events = s.max_events;
  options.fresnel = fresnel;
  Rng rng(7);
  FdReport report;
  TraceResult base, plus, minus;
  for (int i = 0; i < seeds; ++i) {
    const std::uint32_t id = s.casters[rng.below(std::uint32_t(s.casters.size()))];
    const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
    const glm::dvec3 w = glm::normalize(s.world.sample_point(id, u1, u2, u3) - x0);
    tracer.trace(x0, centred_direction(w), s.target, options, base);
    if (!base.has_residual || base.vertices.empty()) continue;
    // Richardson-extrapolated central differences (error O(h^4)) at h and h / 2.
    bool ok = true;
    glm::dvec3 fd[2];
    for (int k = 0; k < 2 && ok; ++k) {
      glm::dvec3 central[2];
      for (int level = 0; level < 2 && ok; ++level) {
        const double hh = level == 0 ? h : 0.5 * h;
        const glm::dvec3 wp = step_direction(w, k == 0 ? hh : 0.0, k == 1 ? hh : 0.0);
        const glm::dvec3 wm = step_direction(w, k == 0 ? -hh : 0.0, k == 1 ? -hh : 0.0);
        tracer.trace(x0, centred_direction(wp), s.target, options, plus);
        tracer.trace(x0, centred_direction(wm), s.target, options, minus);
        ok = same_path(base, plus) && same_path(base, minus);
        central[level] = (plus.residual - minus.residual) / (2.0 * hh);
      }
      fd[k] = (4.0 * central[1] - central[0]) / 3.0;
    }
    if (!ok) continue;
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
