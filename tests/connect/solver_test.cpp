// The connection solvers on closed-form cases (mirror plane: the image point and the free-space
// geometry term; convex mirror sphere: the law of reflection at the vertex; glass sphere:
// Snell's law at both vertices) and stress cases that must end with a clear status and no NaN
// (grazing seeds, the TIR boundary, coordinates offset by 1e6, scenes scaled by 1e-4 and 1e4).
#include "speclink/connect/solver.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "connect/connect_scenes.h"
#include "speclink/connect/search.h"
#include "speclink/core/rng.h"
#include "speclink/render/integrator.h"

namespace speclink {
namespace {

bool finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

World mirror_plane_world() {
  World w;
  const auto m = w.add_material({Material::Kind::kMirror, glm::dvec3(1.0), 1.0, "m"});
  w.add(AnalyticShape::quad({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}), m);
  w.commit();
  return w;
}

SolveOptions options_for(SolverKind kind, int max_events) {
  SolveOptions o;
  o.solver = kind;
  o.trace.max_events = max_events;
  return o;
}

TEST(Solver, MirrorPlaneFindsTheImagePointWithBothSolvers) {
  const World w = mirror_plane_world();
  SpecularTracer tracer(w);
  const glm::dvec3 x0(-1, 0.3, 1), s(0.8, -0.2, 2), image(0.8, -0.2, -2);
  SolveWorkspace ws;
  for (SolverKind kind : {SolverKind::kLm, SolverKind::kGd}) {
    SCOPED_TRACE(std::string(to_string(kind)));
    SolveOptions o = options_for(kind, 1);
    o.tolerance = 1e-11;  // relative to the scene's diagonal, 28
    const Connection c = solve_connection(tracer, x0, s, glm::dvec3(0.3, 0.1, -1.0), o, ws);
    ASSERT_EQ(c.status, SolveStatus::kConverged);
    ASSERT_EQ(c.vertices.size(), 1u);
    EXPECT_LE(c.residual, 1e-11 * w.scale());
    const glm::dvec3 expected = glm::normalize(image - x0);
    EXPECT_LT(glm::length(c.direction - expected), 1e-10);
    // The vertex is where x0 -> image crosses the mirror.
    const double t = x0.z / (x0.z - image.z);
    EXPECT_LT(glm::length(c.vertices[0].p - (x0 + t * (image - x0))), 1e-9);
    // A plane mirror spreads like free space: |det J_perp| = (path length)^2 per steradian.
    const double d = glm::length(image - x0);
    EXPECT_NEAR(std::abs(c.jacobian_det), d * d, 1e-5 * d * d);
  }
}

TEST(Solver, LmNeedsFarFewerIterationsThanGd) {
  const World w = mirror_plane_world();
  SpecularTracer tracer(w);
  SolveWorkspace ws;
  const glm::dvec3 x0(-1, 0.3, 1), s(0.8, -0.2, 2);
  const Connection lm = solve_connection(tracer, x0, s, glm::dvec3(0.3, 0.1, -1.0),
                                         options_for(SolverKind::kLm, 1), ws);
  const Connection gd = solve_connection(tracer, x0, s, glm::dvec3(0.3, 0.1, -1.0),
                                         options_for(SolverKind::kGd, 1), ws);
  ASSERT_TRUE(lm.converged());
  ASSERT_TRUE(gd.converged());
  EXPECT_LE(lm.iterations, 6);
  EXPECT_GE(gd.iterations, 10 * lm.iterations);
}

// SolveOptions::record: the seed's polyline and one per accepted step, the last the solution's
// path, without changing the solve; nothing recorded without it.
TEST(Solver, RecordHoldsEachIterateWithoutChangingTheSolve) {
  const test::ConnectScene s = test::glass_sphere(test::Representation::kAnalytic);
  SpecularTracer tracer(s.world);
  SolveWorkspace ws;
  const glm::dvec3 seed = glm::normalize(glm::dvec3(0.5, 0.3, 1.0));
  for (SolverKind kind : {SolverKind::kLm, SolverKind::kGd}) {
    SCOPED_TRACE(std::string(to_string(kind)));
    SolveOptions o = options_for(kind, 2);
    o.model_step = false;  // several Gauss-Newton steps rather than one model step
    const Connection plain = solve_connection(tracer, s.x0, s.target, seed, o, ws);
    SolveRecord record;
    record.iterates.assign(3, {glm::dvec3(9.0)});  // cleared by the solve
    o.record = &record;
    const Connection c = solve_connection(tracer, s.x0, s.target, seed, o, ws);
    ASSERT_TRUE(c.converged());
    EXPECT_EQ(c.direction, plain.direction);
    EXPECT_EQ(c.iterations, plain.iterations);
    EXPECT_EQ(c.residual, plain.residual);
    ASSERT_GE(c.iterations, 2);
    ASSERT_EQ(record.iterates.size(), std::size_t(c.iterations) + 1);
    for (const std::vector<glm::dvec3>& line : record.iterates) {
      ASSERT_GE(line.size(), 2u);
      EXPECT_EQ(line.front(), s.x0);
    }
    const std::vector<glm::dvec3>& last = record.iterates.back();
    ASSERT_EQ(last.size(), c.vertices.size() + 2);
    for (std::size_t i = 0; i < c.vertices.size(); ++i) EXPECT_EQ(last[i + 1], c.vertices[i].p);
    EXPECT_EQ(last.back(), c.closest);
    EXPECT_LE(glm::length(last.back() - s.target), c.residual * (1.0 + 1e-12));
    // The seed's polyline is another path than the solution's.
    EXPECT_GT(glm::length(record.iterates.front()[1] - last[1]), 1e-3);
  }
}

// Seeds that enter the glass ball near its silhouette: there the entry point moves like the
// square root of the direction, and plain Gauss-Newton in direction space creeps inwards a
// little further each step. Mapping the step through the surface (the default) converges to
// the same solutions in far fewer traces. (Gauss-Newton steps only: the model step, whose
// first vertex moves on its quadric, has no such singularity.)
TEST(Solver, SurfaceStepConvergesFromSilhouetteSeedsInFewerTraces) {
  const test::ConnectScene s = test::glass_sphere(test::Representation::kAnalytic);
  SpecularTracer tracer(s.world);
  SolveWorkspace ws;
  const glm::dvec3 c(0.0, 0.0, 1.2);
  const double distance = glm::length(c - s.x0);
  const glm::dvec3 w = (c - s.x0) / distance;
  glm::dvec3 b1, b2;
  orthonormal_basis(w, b1, b2);
  Rng rng(11);
  std::vector<int> with, without;
  int converged_with = 0, converged_without = 0;
  for (int i = 0; i < 200; ++i) {
    // Impact parameter 0.95 .. 0.999 of the radius.
    const double sin_t = (0.95 + 0.049 * rng.uniform()) / distance;
    const double phi = 2.0 * 3.14159265358979 * rng.uniform();
    const glm::dvec3 seed =
        std::sqrt(1.0 - sin_t * sin_t) * w + sin_t * (std::cos(phi) * b1 + std::sin(phi) * b2);
    for (const bool surface : {true, false}) {
      SolveOptions o = options_for(SolverKind::kLm, s.max_events);
      o.model_step = false;
      o.surface_step = surface;
      const Connection r = solve_connection(tracer, s.x0, s.target, seed, o, ws);
      ASSERT_TRUE(r.seed_on_caster);
      if (!r.converged()) continue;
      EXPECT_LE(r.residual, o.tolerance * r.length_scale);
      (surface ? converged_with : converged_without) += 1;
      (surface ? with : without).push_back(r.evaluations);
    }
  }
  EXPECT_GE(converged_with, converged_without);
  EXPECT_GE(converged_with, 190);
  std::sort(with.begin(), with.end());
  std::sort(without.begin(), without.end());
  const int median_with = with[with.size() / 2], median_without = without[without.size() / 2];
  EXPECT_LE(median_with + 3, median_without) << median_with << " vs " << median_without;
  EXPECT_LE(median_with, 8);
}

// lm's coarse iterations on the splat disks (SolveOptions::coarse_until, the renderer's) against
// every iteration on the smooth surface (coarse_until = 0), from the same random seeds on the
// cloud versions of the glass ball and the mirror ring: about the same share converge, every
// converged direction is a connection on the smooth surface (traced there, |r| <= tolerance),
// and both find the same solutions. Scenes without a smooth cloud are not changed at all.
TEST(Solver, CoarseIterationsOnSplatDisksConvergeOnTheSurface) {
  test::SceneDetail detail;
  detail.cloud_density = 5e3;
  for (const bool ring : {false, true}) {
    const test::ConnectScene s = ring ? test::mirror_ring(test::Representation::kCloud, detail)
                                      : test::glass_sphere(test::Representation::kCloud, detail);
    SCOPED_TRACE(s.name);
    ASSERT_TRUE(s.world.scene().has_smooth_splats());
    SpecularTracer tracer(s.world);
    SolveWorkspace ws;
    SolveOptions coarse = options_for(SolverKind::kLm, s.max_events), fine = coarse;
    EXPECT_EQ(fine.coarse_until, 0.0);  // the default: always on the surface
    coarse.coarse_until = RenderOptions{}.solve.coarse_until;
    ASSERT_GT(coarse.coarse_until, 0.0);
    Rng rng(71);
    int valid = 0, converged_coarse = 0, converged_fine = 0;
    std::vector<glm::dvec3> found_coarse, found_fine;
    // One solution: directions within 1e-4 (a cloud's converged directions scatter by ~1e-6,
    // the tolerance; distinct solutions here are radians apart).
    auto add = [](std::vector<glm::dvec3>& found, const glm::dvec3& d) {
      for (const glm::dvec3& f : found)
        if (glm::length(f - d) < 1e-4) return;
      found.push_back(d);
    };
    for (int k = 0; k < 400; ++k) {
      const std::optional<glm::dvec3> seed = sample_seed(s.world, s.x0, s.casters, rng);
      if (!seed) continue;
      const Connection a = solve_connection(tracer, s.x0, s.target, *seed, coarse, ws);
      const Connection b = solve_connection(tracer, s.x0, s.target, *seed, fine, ws);
      if (!b.seed_on_caster) continue;
      ++valid;
      if (a.converged()) {
        ++converged_coarse;
        add(found_coarse, a.direction);
        TraceResult on_surface;
        tracer.trace(s.x0, centred_direction(a.direction), s.target, coarse.trace, on_surface);
        ASSERT_TRUE(on_surface.has_residual);
        EXPECT_LE(std::sqrt(on_surface.loss), coarse.tolerance * a.length_scale) << k;
        EXPECT_LE(a.residual, coarse.tolerance * a.length_scale);
      }
      if (b.converged()) {
        ++converged_fine;
        add(found_fine, b.direction);
      }
    }
    std::printf("%s: %d valid seeds, converged %d coarse / %d surface only, solutions %zu\n",
                s.name.c_str(), valid, converged_coarse, converged_fine, found_fine.size());
    ASSERT_GT(valid, 300);
    EXPECT_GT(converged_fine, valid / 2);
    EXPECT_NEAR(converged_coarse, converged_fine, 0.02 * valid);
    EXPECT_EQ(found_coarse.size(), found_fine.size());
    for (const glm::dvec3& d : found_coarse) {
      double nearest = 1.0;
      for (const glm::dvec3& f : found_fine) nearest = std::min(nearest, glm::length(d - f));
      EXPECT_LT(nearest, 1e-4);
    }
  }
  // Analytic: no cloud, no coarse phase; the same solve to the bit.
  const test::ConnectScene s = test::glass_sphere(test::Representation::kAnalytic);
  ASSERT_FALSE(s.world.scene().has_smooth_splats());
  SpecularTracer tracer(s.world);
  SolveWorkspace ws;
  SolveOptions coarse = options_for(SolverKind::kLm, s.max_events), fine = coarse;
  coarse.coarse_until = RenderOptions{}.solve.coarse_until;
  Rng rng(72);
  for (int k = 0; k < 50; ++k) {
    const std::optional<glm::dvec3> seed = sample_seed(s.world, s.x0, s.casters, rng);
    if (!seed) continue;
    const Connection a = solve_connection(tracer, s.x0, s.target, *seed, coarse, ws);
    const Connection b = solve_connection(tracer, s.x0, s.target, *seed, fine, ws);
    EXPECT_EQ(a.status, b.status);
    EXPECT_EQ(a.evaluations, b.evaluations);
    EXPECT_EQ(a.direction, b.direction);
  }
}

struct SeedRun {
  int valid = 0, converged = 0, median_iterations = -1, median_traces = -1;
  std::vector<Connection> solutions;  // the converged ones
};

// lm from `count` random seeds on the casters (the benchmark's sampler), with or without the
// model step.
SeedRun run_seeds(const test::ConnectScene& s, bool model_step, int count, std::uint64_t seed) {
  SpecularTracer tracer(s.world);
  SolveWorkspace ws;
  SolveOptions o = options_for(SolverKind::kLm, s.max_events);
  o.model_step = model_step;
  Rng rng(seed);
  SeedRun run;
  std::vector<int> iterations, traces;
  for (int i = 0; i < count; ++i) {
    const std::optional<glm::dvec3> dir = sample_seed(s.world, s.x0, s.casters, rng);
    if (!dir) continue;
    Connection c = solve_connection(tracer, s.x0, s.target, *dir, o, ws);
    if (!c.seed_on_caster) continue;
    ++run.valid;
    if (!c.converged()) continue;
    EXPECT_LE(c.residual, o.tolerance * c.length_scale);
    ++run.converged;
    iterations.push_back(c.iterations);
    traces.push_back(c.evaluations);
    run.solutions.push_back(std::move(c));
  }
  std::sort(iterations.begin(), iterations.end());
  std::sort(traces.begin(), traces.end());
  if (!iterations.empty()) {
    run.median_iterations = iterations[iterations.size() / 2];
    run.median_traces = traces[traces.size() / 2];
  }
  return run;
}

// Every path of `a` is one of `b`'s: the same objects and events, vertices within 1e-6 of the
// scene (the solves stop at |r| <= 1e-7 of it, which leaves the vertices a few 1e-7 apart).
void expect_same_paths(const SeedRun& a, const SeedRun& b, const World& world) {
  const double distance = 1e-6 * world.scale();
  for (const Connection& c : a.solutions) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const Connection& d : b.solutions) {
      if (d.vertices.size() != c.vertices.size()) continue;
      double worst = 0.0;
      for (std::size_t k = 0; k < c.vertices.size(); ++k) {
        if (c.vertices[k].object_id != d.vertices[k].object_id ||
            c.vertices[k].event != d.vertices[k].event)
          worst = std::numeric_limits<double>::infinity();
        worst = std::max(worst, glm::length(c.vertices[k].p - d.vertices[k].p));
      }
      nearest = std::min(nearest, worst);
    }
    EXPECT_LE(nearest, distance) << "a path through " << c.vertices.front().p.x << ", "
                                 << c.vertices.front().p.y << ", " << c.vertices.front().p.z;
  }
}

// The model step (SolveOptions::model_step, the default) on casters whose surfaces are planes,
// spheres and cylinders, where the local model is the surface itself: from random seeds most
// solves converge in one step, at least as many converge as with Gauss-Newton steps alone, and
// to the same paths.
TEST(Solver, ModelStepConvergesInOneStepOnPlanesSpheresAndCylinders) {
  for (const test::ConnectScene& s : {test::glass_sphere(test::Representation::kAnalytic),
                                      test::mirror_ring(test::Representation::kAnalytic),
                                      test::slab_mirror(test::Representation::kAnalytic)}) {
    SCOPED_TRACE(s.name);
    const SeedRun with = run_seeds(s, true, 300, 21), without = run_seeds(s, false, 300, 21);
    ASSERT_EQ(with.valid, without.valid);  // the same seeds
    ASSERT_GE(without.valid, 250);
    EXPECT_GE(with.converged, without.converged);
    EXPECT_GE(with.converged, with.valid * 99 / 100);
    EXPECT_EQ(with.median_iterations, 1);
    EXPECT_EQ(with.median_traces, 1);
    EXPECT_GE(without.median_iterations, 4);
    expect_same_paths(with, without, s.world);
    expect_same_paths(without, with, s.world);
  }
}

// On triangle meshes (flat facets, interpolated normals) and splat clouds (estimated normals
// and curvature) the model is the surface only approximately: solves still take fewer traces
// than with Gauss-Newton steps alone, converge as often, and to the same paths.
TEST(Solver, ModelStepNeedsFewerTracesOnMeshesAndClouds) {
  test::SceneDetail detail;
  detail.cloud_density = 5e3;
  for (const test::ConnectScene& s : {test::glass_sphere(test::Representation::kMesh, detail),
                                      test::glass_sphere(test::Representation::kCloud, detail),
                                      test::mirror_ring(test::Representation::kCloud, detail)}) {
    SCOPED_TRACE(s.name);
    const SeedRun with = run_seeds(s, true, 200, 22), without = run_seeds(s, false, 200, 22);
    ASSERT_GE(without.valid, 150);
    ASSERT_GE(without.converged, 140);
    EXPECT_GE(with.converged + 1, without.converged);
    ASSERT_GT(with.median_traces, 0);
    EXPECT_LE(with.median_traces + 2, without.median_traces)
        << with.median_traces << " vs " << without.median_traces;
    expect_same_paths(with, without, s.world);
  }
}

TEST(Solver, ConvexMirrorSphereObeysTheLawOfReflection) {
  World w;
  const auto m = w.add_material({Material::Kind::kMirror, glm::dvec3(1.0), 1.0, "m"});
  w.add(AnalyticShape::sphere({0, 0, 0}, 1.0), m);
  w.commit();
  SpecularTracer tracer(w);
  SolveWorkspace ws;
  Rng rng(3);
  int converged = 0;
  for (int i = 0; i < 50; ++i) {
    const glm::dvec3 x0(3.0, 0.5, 0.0), s(-0.5, 2.5, 0.7);
    const glm::dvec3 seed = glm::normalize(
        point_on(AnalyticShape::sphere({0, 0, 0}, 1.0), rng.uniform(), rng.uniform()) - x0);
    const Connection c = solve_connection(tracer, x0, s, seed, options_for(SolverKind::kLm, 1), ws);
    if (!c.converged()) continue;
    ++converged;
    ASSERT_EQ(c.vertices.size(), 1u);
    const glm::dvec3 p = c.vertices[0].p;
    EXPECT_NEAR(glm::length(p), 1.0, 1e-12);
    // The normal bisects the directions to x0 and s (Alhazen's problem).
    const glm::dvec3 bisector = glm::normalize(glm::normalize(x0 - p) + glm::normalize(s - p));
    EXPECT_LT(glm::length(glm::cross(bisector, glm::normalize(p))), 1e-6);
    EXPECT_LT(glm::length(c.direction - glm::normalize(p - x0)), 1e-9);
  }
  // Every seed on the visible cap can reach the one solution; seeds on the far side cannot
  // hit the sphere first, so roughly half converge.
  EXPECT_GE(converged, 20);
}

// Snell's law at a vertex: eta_in (v_in x n) = eta_out (v_out x n).
void expect_snell(const glm::dvec3& v_in, const glm::dvec3& v_out, const glm::dvec3& n,
                  double eta_in, double eta_out) {
  EXPECT_LT(glm::length(eta_in * glm::cross(v_in, n) - eta_out * glm::cross(v_out, n)), 1e-6);
}

TEST(Solver, GlassSphereObeysSnellsLawAtBothVertices) {
  const test::ConnectScene s = test::glass_sphere(test::Representation::kAnalytic);
  SpecularTracer tracer(s.world);
  SearchOptions options;
  options.solve = options_for(SolverKind::kLm, 2);
  options.seeds = 64;
  const SearchResult r = find_connections(tracer, s.x0, s.target, options);
  ASSERT_GE(r.solutions.size(), 1u);
  for (const Solution& sol : r.solutions) {
    const Connection& c = sol.connection;
    ASSERT_EQ(c.vertices.size(), 2u);
    EXPECT_EQ(c.vertices[0].event, SpecularEvent::kRefractIn);
    EXPECT_EQ(c.vertices[1].event, SpecularEvent::kRefractOut);
    const glm::dvec3 v0 = glm::normalize(c.vertices[0].p - s.x0);
    const glm::dvec3 v1 = glm::normalize(c.vertices[1].p - c.vertices[0].p);
    const glm::dvec3 v2 = glm::normalize(s.target - c.vertices[1].p);
    expect_snell(v0, v1, c.vertices[0].n, 1.0, 1.5);
    expect_snell(v1, v2, c.vertices[1].n, 1.5, 1.0);
    EXPECT_LT(glm::length(v2 - c.final_dir), 1e-6);
  }
}

// Success rate and median iterations of the analytic glass sphere under a similarity map.
struct Rates {
  int valid = 0, converged = 0;
  std::vector<int> iterations;
  int median() {
    if (iterations.empty()) return -1;
    std::nth_element(iterations.begin(), iterations.begin() + iterations.size() / 2,
                     iterations.end());
    return iterations[iterations.size() / 2];
  }
};

Rates glass_sphere_rates(double scale, const glm::dvec3& offset, int seeds) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  const auto map = [&](glm::dvec3 p) { return offset + scale * p; };
  w.add(AnalyticShape::quad(map({-4, -4, 0}), scale * glm::dvec3(8, 0, 0),
                            scale * glm::dvec3(0, 8, 0)),
        floor);
  const AnalyticShape ball = AnalyticShape::sphere(map({0, 0, 1.2}), scale);
  w.add(ball, glass);
  w.commit();
  SpecularTracer tracer(w);
  SolveWorkspace ws;
  Rng rng(5);
  Rates rates;
  const glm::dvec3 x0 = map({0.15, -0.1, 0.0}), s = map({0.3, 0.2, 5.0});
  for (int i = 0; i < seeds; ++i) {
    const glm::dvec3 seed = glm::normalize(point_on(ball, rng.uniform(), rng.uniform()) - x0);
    const Connection c = solve_connection(tracer, x0, s, seed, options_for(SolverKind::kLm, 2), ws);
    EXPECT_TRUE(finite(c.direction));
    EXPECT_FALSE(std::isnan(c.residual));
    if (!c.seed_on_caster) continue;
    ++rates.valid;
    if (c.converged()) {
      ++rates.converged;
      rates.iterations.push_back(c.iterations);
      EXPECT_LE(c.residual, 1e-7 * c.length_scale);
    }
  }
  return rates;
}

TEST(SolverStress, SameSuccessAndIterationsAtAnyScaleAndOffset) {
  Rates unit = glass_sphere_rates(1.0, glm::dvec3(0.0), 400);
  ASSERT_GT(unit.valid, 300);
  const double unit_rate = double(unit.converged) / unit.valid;
  EXPECT_GE(unit_rate, 0.95);
  const int unit_median = unit.median();
  struct Case {
    double scale;
    glm::dvec3 offset;
  };
  for (const Case& c : {Case{1e-4, glm::dvec3(0.0)}, Case{1e4, glm::dvec3(0.0)},
                        Case{1.0, glm::dvec3(1e6, -1e6, 1e6)}}) {
    SCOPED_TRACE("scale " + std::to_string(c.scale) + " offset " + std::to_string(c.offset.x));
    Rates r = glass_sphere_rates(c.scale, c.offset, 400);
    EXPECT_EQ(r.valid, unit.valid);
    EXPECT_NEAR(double(r.converged) / r.valid, unit_rate, 0.01);
    EXPECT_NEAR(r.median(), unit_median, 1);
  }
}

TEST(SolverStress, GrazingAndTangentSeedsEndWithAStatus) {
  const test::ConnectScene s = test::glass_sphere(test::Representation::kAnalytic);
  SpecularTracer tracer(s.world);
  SolveWorkspace ws;
  // Directions tangent to the ball from x0: the cone around x0 -> centre with half-angle
  // asin(r / d), perturbed by +-1e-9 rad so that some just hit and some just miss.
  const glm::dvec3 c(0, 0, 1.5);
  const glm::dvec3 axis = glm::normalize(c - s.x0);
  const double half = std::asin(1.0 / glm::length(c - s.x0));
  glm::dvec3 b1, b2;
  orthonormal_basis(axis, b1, b2);
  for (int i = 0; i < 64; ++i) {
    const double ph = 2.0 * 3.14159265358979 * i / 64.0;
    const double a = half + (i % 3 - 1) * 1e-9;
    const glm::dvec3 seed =
        std::cos(a) * axis + std::sin(a) * (std::cos(ph) * b1 + std::sin(ph) * b2);
    const Connection r =
        solve_connection(tracer, s.x0, s.target, seed, options_for(SolverKind::kLm, 2), ws);
    EXPECT_TRUE(finite(r.direction)) << i;
    EXPECT_FALSE(std::isnan(r.residual)) << i;
    if (r.converged()) {
      EXPECT_LE(r.residual, 1e-7 * r.length_scale);
    }
  }
}

TEST(SolverStress, TirBoundaryEndsWithAStatusWhenTirIsNotAllowed) {
  // From inside a glass ball towards a target outside: seeds around the critical angle.
  World w;
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::sphere({0, 0, 0}, 1.0), glass);
  w.commit();
  SpecularTracer tracer(w);
  SolveWorkspace ws;
  SolveOptions o = options_for(SolverKind::kLm, 1);
  o.trace.allow_tir = false;
  const glm::dvec3 x0(0.0, 0.0, 0.0);  // at the centre every ray leaves normally...
  const glm::dvec3 x1(0.9, 0.0, 0.0);  // ...off-centre, steep rays are totally reflected
  int tir = 0, converged = 0;
  Rng rng(9);
  for (int i = 0; i < 200; ++i) {
    const glm::dvec3 from = i % 2 ? x0 : x1;
    const glm::dvec3 seed = glm::normalize(
        point_on(AnalyticShape::sphere({0, 0, 0}, 1.0), rng.uniform(), rng.uniform()) - from);
    const Connection c = solve_connection(tracer, from, {0.0, 3.0, 0.5}, seed, o, ws);
    EXPECT_TRUE(finite(c.direction));
    EXPECT_FALSE(std::isnan(c.residual));
    if (c.status == SolveStatus::kTotalInternalReflection) ++tir;
    if (c.converged()) {
      ++converged;
      EXPECT_NE(c.vertices.at(0).event, SpecularEvent::kTotalInternalReflection);
    }
  }
  EXPECT_GT(tir, 0);
  EXPECT_GT(converged, 0);
}

TEST(Solver, InvalidInputIsReportedNotTraced) {
  const World w = mirror_plane_world();
  SpecularTracer tracer(w);
  SolveWorkspace ws;
  const double nan = std::nan("");
  EXPECT_EQ(solve_connection(tracer, {0, 0, 1}, {1, 0, 1}, {0, 0, 0}, {}, ws).status,
            SolveStatus::kInvalidInput);
  EXPECT_EQ(solve_connection(tracer, {nan, 0, 1}, {1, 0, 1}, {0, 0, -1}, {}, ws).status,
            SolveStatus::kInvalidInput);
  EXPECT_EQ(solve_connection(tracer, {0, 0, 1}, {1, 0, 1}, {0, 0, 1}, {}, ws).status,
            SolveStatus::kLeftCaster);
}

}  // namespace
}  // namespace speclink
