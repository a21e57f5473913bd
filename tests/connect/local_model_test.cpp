// The solver's local model of a traced path (connect/local_model.h): at the traced path it has
// the tracer's residual and Jacobian (the same linearization), its own Jacobian is its residual's
// derivative (central differences), and on planar casters it is exact: its solution, traced in
// the scene, is the connection.
#include "speclink/connect/local_model.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "connect/connect_scenes.h"
#include "speclink/connect/solver.h"
#include "speclink/core/rng.h"

namespace speclink {
namespace {

struct Case {
  test::ConnectScene scene;
  std::vector<glm::dvec3> seeds;  // directions from x0 whose path has a residual after a vertex
};

// Up to `count` seed directions towards random points of the casters whose traced path models.
Case make_case(test::ConnectScene scene, int count, std::uint64_t seed) {
  Case c{std::move(scene), {}};
  const World& w = c.scene.world;
  SpecularTracer tracer(w);
  TraceOptions options;
  options.max_events = c.scene.max_events;
  TraceResult path;
  LocalModel model;
  Rng rng(seed);
  for (int i = 0; i < 40 * count && int(c.seeds.size()) < count; ++i) {
    const std::uint32_t caster =
        c.scene.casters[std::size_t(rng.uniform() * double(c.scene.casters.size())) %
                        c.scene.casters.size()];
    const glm::dvec3 aim = w.sample_point(caster, rng.uniform(), rng.uniform(), rng.uniform());
    const glm::dvec3 dir = glm::normalize(aim - c.scene.x0);
    tracer.trace(c.scene.x0, centred_direction(dir), c.scene.target, options, path);
    if (model.build(c.scene.x0, c.scene.target, path)) c.seeds.push_back(dir);
  }
  return c;
}

std::vector<Case> all_cases(int seeds) {
  test::SceneDetail detail;
  detail.cloud_density = 5e3;
  std::vector<Case> cases;
  for (const auto rep : {test::Representation::kAnalytic, test::Representation::kMesh,
                         test::Representation::kCloud}) {
    cases.push_back(make_case(test::glass_sphere(rep, detail), seeds, 1));
    cases.push_back(make_case(test::mirror_ring(rep, detail), seeds, 2));
    cases.push_back(make_case(test::slab_mirror(rep, detail), seeds, 3));
  }
  return cases;
}

const std::vector<Case>& cases() {
  static const std::vector<Case> all = all_cases(30);
  return all;
}

// Traces each seed of `c` and calls visit(path, model) with that path's model built.
template <typename Visit>
void for_each_model(const Case& c, Visit visit) {
  SpecularTracer tracer(c.scene.world);
  TraceOptions options;
  options.max_events = c.scene.max_events;
  TraceResult path;
  LocalModel model;
  for (const glm::dvec3& dir : c.seeds) {
    tracer.trace(c.scene.x0, centred_direction(dir), c.scene.target, options, path);
    ASSERT_TRUE(model.build(c.scene.x0, c.scene.target, path));
    visit(path, model);
  }
}

// Checks the Jacobian of e = f(a, b) against central differences of f's residual. False (and
// nothing checked) where an evaluation near (a, b) fails.
template <typename F>
bool expect_central_differences(const F& f, double a, double b, const LocalModel::Evaluation& e) {
  const double h = 1e-6;
  const LocalModel::Evaluation pa = f(a + h, b), ma = f(a - h, b);
  const LocalModel::Evaluation pb = f(a, b + h), mb = f(a, b - h);
  if (!pa.ok || !ma.ok || !pb.ok || !mb.ok) return false;
  const glm::dvec3 fd[2] = {(pa.residual - ma.residual) / (2.0 * h),
                            (pb.residual - mb.residual) / (2.0 * h)};
  for (int j = 0; j < 2; ++j)
    EXPECT_LT(glm::length(e.jacobian[j] - fd[j]), 1e-6 * (glm::length(fd[j]) + 1e-3))
        << "column " << j << " at (" << a << ", " << b << ")";
  return true;
}

TEST(LocalModel, HasTheTracersResidualAndJacobianAtThePath) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.scene.name);
    ASSERT_GE(c.seeds.size(), 20u);
    for_each_model(c, [](const TraceResult& path, const LocalModel& model) {
      const LocalModel::Evaluation e = model.evaluate(0.0, 0.0);
      ASSERT_TRUE(e.ok);
      const double scale = glm::length(path.residual) + 1.0;
      EXPECT_LT(glm::length(e.residual - path.residual), 1e-12 * scale);
      // The tracer's parameters move the first vertex by first_dp; the model's are that motion's
      // tangent components: dr/dp_j = sum_k (dr/du_k) (t_k . dx1/dp_j).
      for (int j = 0; j < 2; ++j) {
        const glm::dvec3 chained = e.jacobian[0] * glm::dot(model.tangent(0), path.first_dp[j]) +
                                   e.jacobian[1] * glm::dot(model.tangent(1), path.first_dp[j]);
        const double size = glm::length(path.jacobian[j]);
        EXPECT_LT(glm::length(chained - path.jacobian[j]), 1e-8 * size) << "column " << j;
      }
    });
  }
}

TEST(LocalModel, JacobianMatchesCentralDifferences) {
  Rng rng(5);
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.scene.name);
    int checked = 0;
    for_each_model(c, [&](const TraceResult&, const LocalModel& model) {
      // Away from the traced point, where the quadrics' second-order terms matter.
      const double a = 0.1 * (rng.uniform() - 0.5), b = 0.1 * (rng.uniform() - 0.5);
      const LocalModel::Evaluation e = model.evaluate(a, b);
      const auto f = [&](double fa, double fb) { return model.evaluate(fa, fb); };
      if (e.ok && expect_central_differences(f, a, b, e)) ++checked;
    });
    EXPECT_GE(checked, 15);
  }
}

// The charts solve() re-centres to, away from the traced vertex (there the height's terms in
// u^T F m and m^T F m no longer vanish): their points lie on the first vertex's quadric, the
// chart at a point gives the same path as the offset that reached it, and its Jacobian matches
// central differences.
TEST(LocalModel, RecentredChartsStayOnTheQuadricWithTheirJacobian) {
  Rng rng(6);
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.scene.name);
    int checked = 0;
    for_each_model(c, [&](const TraceResult&, const LocalModel& model) {
      // A third of the way to the rim of the unit ball and ring.
      const double a = 0.6 * (rng.uniform() - 0.5), b = 0.6 * (rng.uniform() - 0.5);
      const LocalModel::Evaluation there = model.evaluate(a, b);
      if (!there.ok) return;
      EXPECT_LT(std::abs(model.implicit(there.first_vertex)), 1e-12);
      const LocalModel::Chart chart = model.chart_at(there.first_vertex);
      const LocalModel::Evaluation same = model.evaluate<DualVec3>(chart, 0.0, 0.0);
      ASSERT_TRUE(same.ok);
      EXPECT_LT(glm::length(same.residual - there.residual),
                1e-12 * (1.0 + glm::length(there.residual)));
      const double ca = 0.1 * (rng.uniform() - 0.5), cb = 0.1 * (rng.uniform() - 0.5);
      const LocalModel::Evaluation e = model.evaluate<DualVec3>(chart, ca, cb);
      if (!e.ok) return;
      EXPECT_LT(std::abs(model.implicit(e.first_vertex)), 1e-12);
      // Differences of the value-only evaluation, which is the same function.
      const auto f = [&](double fa, double fb) {
        return model.evaluate<glm::dvec3>(chart, fa, fb);
      };
      const LocalModel::Evaluation value = f(ca, cb);
      ASSERT_TRUE(value.ok);
      EXPECT_LT(glm::length(value.residual - e.residual), 1e-13 * (1.0 + glm::length(e.residual)));
      if (expect_central_differences(f, ca, cb, e)) ++checked;
    });
    EXPECT_GE(checked, 10);
  }
}

// On planes (the glass layer over a mirror), spheres (the glass ball) and cylinders (the mirror
// ring) the model's quadrics are the surfaces: its solution is the connection, so tracing the
// ray through its first vertex meets the target (the paraboloid alone, without the closing
// curvature, misses by up to 0.6).
TEST(LocalModel, IsExactOnPlanesSpheresAndCylinders) {
  const std::vector<Case> exact_cases = [] {
    std::vector<Case> all;
    all.push_back(make_case(test::slab_mirror(test::Representation::kAnalytic), 60, 9));
    all.push_back(make_case(test::glass_sphere(test::Representation::kAnalytic), 60, 10));
    all.push_back(make_case(test::mirror_ring(test::Representation::kAnalytic), 60, 11));
    return all;
  }();
  for (const Case& c : exact_cases) {
    SCOPED_TRACE(c.scene.name);
    SpecularTracer tracer(c.scene.world);
    TraceOptions options;
    options.max_events = c.scene.max_events;
    TraceResult check;
    const double scale = c.scene.world.scale();
    int solved = 0, full = 0;
    for_each_model(c, [&](const TraceResult& path, const LocalModel& model) {
      // A path that leaves the layer's edge before its third event models a two-event
      // connection, which the scene does not have.
      if (path.vertices.size() != std::size_t(c.scene.max_events)) return;
      ++full;
      LocalModel::Solution solution;
      if (!model.solve(1e-13 * scale, 12, solution)) return;
      const glm::dvec3 aim = glm::normalize(solution.first_vertex - c.scene.x0);
      tracer.trace(c.scene.x0, centred_direction(aim), c.scene.target, options, check);
      ASSERT_TRUE(check.has_residual);
      ASSERT_EQ(check.vertices.size(), path.vertices.size());
      for (std::size_t k = 0; k < path.vertices.size(); ++k) {
        EXPECT_EQ(check.vertices[k].object_id, path.vertices[k].object_id);
        EXPECT_EQ(check.vertices[k].event, path.vertices[k].event);
      }
      // Within the solver's tolerance, 1e-7 of the scene: converged in one trace. (Not to
      // rounding: the traced sphere's own roots lose digits where the ray enters at 80 degrees
      // or more, 2e-7 at worst here.)
      EXPECT_LT(std::sqrt(check.loss), 1e-7 * scale);
      ++solved;
    });
    EXPECT_GE(full, 40);
    // Seeds on the ring's far side, or in a part of the ball that no refracted path to the
    // light crosses, have no model solution from there.
    EXPECT_GE(solved, full * 3 / 4);
  }
}

}  // namespace
}  // namespace speclink
