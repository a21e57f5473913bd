// The connection solvers on normal-mapped planes (the thesis's glint scenes, docs/method.md
// section 1.5): from seeds near a known solution, lm converges to it on mirror and glass planes,
// analytic and tessellated, and the tracer's Jacobian (which uses the map's dn/dx) matches central
// differences of the residual.
#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "speclink/connect/solver.h"
#include "speclink/connect/tracer.h"
#include "speclink/core/rng.h"
#include "speclink/geometry/normal_map.h"
#include "speclink/geometry/tessellate.h"
#include "speclink/geometry/world.h"

namespace speclink {
namespace {

struct MappedPlane {
  World world;
  glm::dvec3 x0{-0.6, -0.4, 1.2};
};

// A 2 x 2 plane at z = 0 of `kind` with `map`, as an analytic quad or a tessellated mesh.
MappedPlane mapped_plane(Material::Kind kind, std::shared_ptr<const NormalMap> map, bool mesh) {
  MappedPlane s;
  const auto m = s.world.add_material({kind, glm::dvec3(1.0), 1.5, "m"});
  const AnalyticShape quad =
      AnalyticShape::quad({-1, -1, 0}, {2, 0, 0}, {0, 2, 0}).with_normal_map(map);
  if (mesh) {
    TriangleMesh tm = tessellate(quad, 16);
    set_normal_map(tm, map);
    s.world.add(std::move(tm), m, "plane");
  } else {
    s.world.add(quad, m, "plane");
  }
  s.world.commit();
  return s;
}

std::vector<std::shared_ptr<const NormalMap>> maps() {
  return {std::make_shared<const NormalMap>(GaussianBumps{4, 40, 0.01, 0.05}),
          std::make_shared<const NormalMap>(FractalNoise{6, 4, 0.01, 0.25, 0.5})};
}

// A target on the specular continuation of x0 -> x1 (x1 on the plane), from the hit there.
glm::dvec3 target_through(const World& w, const glm::dvec3& x0, const glm::dvec3& x1,
                          Material::Kind kind) {
  const glm::dvec3 d = glm::normalize(x1 - x0);
  const auto hit = w.scene().intersect(Ray{x0, d});
  EXPECT_TRUE(hit);
  const glm::dvec3 n = hit->ns;
  glm::dvec3 out;
  if (kind == Material::Kind::kMirror) {
    out = d - 2.0 * glm::dot(d, n) * n;
  } else {  // entering the glass (n faces the ray), eta = 1 / 1.5
    const double eta = 1.0 / 1.5, c = -glm::dot(d, n), k = 1.0 - eta * eta * (1.0 - c * c);
    out = eta * d + (eta * c - std::sqrt(k)) * n;
  }
  return hit->p + 1.1 * out;
}

TEST(NormalMapSolver, LmConvergesFromSeedsNearASolution) {
  for (const bool mesh : {false, true})
    for (const Material::Kind kind : {Material::Kind::kMirror, Material::Kind::kDielectric})
      for (const auto& map : maps()) {
        SCOPED_TRACE(testing::Message()
                     << (mesh ? "mesh " : "quad ") << int(kind) << " " << map->describe());
        const MappedPlane s = mapped_plane(kind, map, mesh);
        SpecularTracer tracer(s.world);
        SolveWorkspace ws;
        SolveOptions o;
        o.trace.max_events = 1;
        Rng rng(17);
        int converged = 0, here = 0;
        const int trials = 40;
        for (int i = 0; i < trials; ++i) {
          const glm::dvec3 x1(rng.uniform() - 0.5, rng.uniform() - 0.5, 0.0);
          const glm::dvec3 target = target_through(s.world, s.x0, x1, kind);
          // Seeds within 0.002 of the solution's vertex (a fraction of a bump's width, 0.1).
          const glm::dvec3 seed = glm::normalize(
              x1 + glm::dvec3(0.004 * (rng.uniform() - 0.5), 0.004 * (rng.uniform() - 0.5), 0.0) -
              s.x0);
          const Connection c = solve_connection(tracer, s.x0, target, seed, o, ws);
          if (!c.converged()) continue;
          ++converged;
          EXPECT_LE(c.residual, 1e-7 * s.world.scale());
          ASSERT_EQ(c.vertices.size(), 1u);
          here += glm::length(c.vertices[0].p - x1) < 1e-6;
          EXPECT_LE(c.iterations, 12);
        }
        EXPECT_GE(converged, trials - 1);
        EXPECT_GE(here, trials - 2);  // the solution it started next to, not a neighbour
      }
}

TEST(NormalMapSolver, TracerJacobianMatchesCentralDifferences) {
  for (const bool mesh : {false, true})
    for (const Material::Kind kind : {Material::Kind::kMirror, Material::Kind::kDielectric})
      for (const auto& map : maps()) {
        const MappedPlane s = mapped_plane(kind, map, mesh);
        SpecularTracer tracer(s.world);
        TraceOptions to;
        to.max_events = 1;
        const glm::dvec3 target(0.4, 0.3, kind == Material::Kind::kMirror ? 1.0 : -1.0);
        Rng rng(5);
        double worst = 0.0;
        for (int i = 0; i < 50; ++i) {
          const glm::dvec3 x1(1.6 * rng.uniform() - 0.8, 1.6 * rng.uniform() - 0.8, 0.0);
          const glm::dvec3 w = glm::normalize(x1 - s.x0);
          TraceResult r, plus, minus;
          tracer.trace(s.x0, centred_direction(w), target, to, r);
          if (!r.has_residual || r.segment != 1) continue;
          for (int k = 0; k < 2; ++k) {
            const double h = 1e-7;
            const double dt = k == 0 ? h : 0.0, dp = k == 1 ? h : 0.0;
            tracer.trace(s.x0, centred_direction(step_direction(w, dt, dp)), target, to, plus);
            tracer.trace(s.x0, centred_direction(step_direction(w, -dt, -dp)), target, to, minus);
            if (plus.segment != 1 || minus.segment != 1) continue;
            const glm::dvec3 fd = (plus.residual - minus.residual) / (2.0 * h);
            worst = std::max(worst, glm::length(fd - r.jacobian[k]) / (1.0 + glm::length(fd)));
          }
        }
        EXPECT_LT(worst, 1e-4) << (mesh ? "mesh " : "quad ") << map->describe();
      }
}

}  // namespace
}  // namespace speclink
