// Seeding, multi-start, distinct solutions and the two probability estimates of docs/method.md
// section 6.
#include "speclink/connect/search.h"

#include <cmath>

#include <gtest/gtest.h>

#include "connect/connect_scenes.h"

namespace speclink {
namespace {

TEST(Search, MirrorPlaneHasExactlyOneSolution) {
  World w;
  const auto m = w.add_material({Material::Kind::kMirror, glm::dvec3(1.0), 1.0, "m"});
  w.add(AnalyticShape::quad({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}), m);
  w.commit();
  SpecularTracer tracer(w);
  SearchOptions o;
  o.solve.trace.max_events = 1;
  o.seeds = 32;
  const glm::dvec3 x0(-1, 0.3, 1), s(0.8, -0.2, 2);
  const glm::dvec3 extra[] = {glm::normalize(glm::dvec3(0.9, -0.25, -3.0))};
  const SearchResult r = find_connections(tracer, x0, s, o, extra);
  EXPECT_EQ(r.stats.seeds, 33);
  ASSERT_EQ(r.solutions.size(), 1u);
  EXPECT_EQ(r.solutions[0].found, r.stats.converged);
  EXPECT_GE(r.stats.converged, 30);
  EXPECT_GT(r.stats.iterations, 0);
  EXPECT_GE(r.stats.ray_casts, 2 * r.stats.seeds);
}

// One reflection off the ring, 400 seeds: every solution found.
SearchOptions ring_search() {
  SearchOptions o;
  o.solve.trace.max_events = 1;
  o.seeds = 400;
  return o;
}

TEST(Search, MirrorRingHasSeveralDistinctSolutionsEachObeyingReflection) {
  const test::ConnectScene s = test::mirror_ring(test::Representation::kAnalytic);
  SpecularTracer tracer(s.world);
  SearchOptions o = ring_search();
  const SearchResult r = find_connections(tracer, s.x0, s.target, o);
  ASSERT_GE(r.solutions.size(), 2u);
  int found = 0;
  for (std::size_t i = 0; i < r.solutions.size(); ++i) {
    const Connection& c = r.solutions[i].connection;
    found += r.solutions[i].found;
    ASSERT_EQ(c.vertices.size(), 1u);
    const glm::dvec3 p = c.vertices[0].p;
    EXPECT_NEAR(std::hypot(p.x, p.y), 1.0, 1e-9);
    const glm::dvec3 n = glm::normalize(glm::dvec3(p.x, p.y, 0.0));
    const glm::dvec3 bisector =
        glm::normalize(glm::normalize(s.x0 - p) + glm::normalize(s.target - p));
    EXPECT_LT(glm::length(glm::cross(bisector, n)), 1e-6);
    for (std::size_t j = 0; j < i; ++j)
      EXPECT_FALSE(same_solution(c, r.solutions[j].connection, o.distinct_angle));
  }
  EXPECT_EQ(found, r.stats.converged);
}

// SearchOptions::until stops the search at the first converged solution it accepts: the ring's
// search for one given solution runs only until it is found, and finds it as the full search
// does.
TEST(Search, UntilStopsAtTheWantedSolution) {
  const test::ConnectScene s = test::mirror_ring(test::Representation::kAnalytic);
  SpecularTracer tracer(s.world);
  SearchOptions o = ring_search();
  const SearchResult all = find_connections(tracer, s.x0, s.target, o);
  ASSERT_GE(all.solutions.size(), 2u);
  const Connection& wanted = all.solutions.back().connection;
  int asked = 0;
  o.until = [&](const Connection& c) {
    ++asked;
    return same_solution(c, wanted, o.distinct_angle);
  };
  const SearchResult some = find_connections(tracer, s.x0, s.target, o);
  EXPECT_LT(some.stats.seeds, all.stats.seeds);
  EXPECT_EQ(asked, some.stats.converged);  // asked of every converged solve, then stopped
  ASSERT_FALSE(some.solutions.empty());
  bool has = false;
  for (const Solution& sol : some.solutions)
    has = has || same_solution(sol.connection, wanted, o.distinct_angle);
  EXPECT_TRUE(has);
}

TEST(Search, BernoulliTrialsEstimateTheInverseProbabilityOfASolution) {
  const test::ConnectScene s = test::mirror_ring(test::Representation::kAnalytic);
  SpecularTracer tracer(s.world);
  SearchOptions o;
  o.solve.trace.max_events = 1;
  o.seeds = 4000;
  o.rng_seed = 21;
  const SearchResult r = find_connections(tracer, s.x0, s.target, o);
  ASSERT_GE(r.solutions.size(), 2u);
  // The least likely solution: p from the 4000-seed search, 1/p from geometric trials.
  const Solution* rare = &r.solutions[0];
  for (const Solution& sol : r.solutions)
    if (sol.found < rare->found) rare = &sol;
  const double p = double(rare->found) / r.stats.seeds;
  ASSERT_GT(p, 0.02);
  Rng rng(99);
  const int estimates = 400;
  double sum = 0.0;
  for (int i = 0; i < estimates; ++i) {
    const InverseProbability e =
        estimate_inverse_probability(tracer, s.x0, s.target, rare->connection, o, rng, 10000);
    ASSERT_FALSE(e.capped);
    sum += e.trials;
  }
  const double mean = sum / estimates;
  // Geometric trials: mean 1/p, standard deviation of the mean sqrt((1 - p) / p^2 / n).
  const double sigma = std::sqrt((1.0 - p) / (p * p) / estimates);
  EXPECT_NEAR(mean, 1.0 / p, 4.0 * sigma + 0.05 / p);
}

// Two facing mirrors x = +1 and x = -1, the target between them: four chains of at most two
// reflections (the target's images across x = a: x -> 2a - x). Both one-reflection chains pass
// the target and go on to the other mirror, so a single search through up to two events follows
// them there and misses them; a search per event count finds all four, none twice.
TEST(Search, EachEventCountFindsChainsThatPassTheTargetBeforeTheNextCaster) {
  World w;
  const auto m = w.add_material({Material::Kind::kMirror, glm::dvec3(1.0), 1.0, "m"});
  w.add(AnalyticShape::quad({1, -5, 0}, {0, 0, 3}, {0, 10, 0}), m, "a");
  w.add(AnalyticShape::quad({-1, -5, 0}, {0, 0, 3}, {0, 10, 0}), m, "b");
  w.commit();
  SpecularTracer tracer(w);
  const glm::dvec3 x0(0.5, 0.2, 0.0), s(0.3, 0.0, 1.0);
  const auto image = [](double a, glm::dvec3 p) { return glm::dvec3(2.0 * a - p.x, p.y, p.z); };
  const glm::dvec3 images[] = {image(1, s), image(-1, s), image(-1, image(1, s)),
                               image(1, image(-1, s))};
  SearchOptions o;
  o.solve.trace.max_events = 2;
  o.seeds = 64;
  o.solve.tolerance = 1e-12;
  const SearchResult each = find_connections(tracer, x0, s, o);
  EXPECT_EQ(each.stats.seeds, 2 * 64);  // one pass per event count
  ASSERT_EQ(each.solutions.size(), 4u);
  for (const glm::dvec3& im : images) {
    // The chain towards an image point starts along x0 -> image.
    const glm::dvec3 d = glm::normalize(im - x0);
    int matches = 0;
    for (const Solution& sol : each.solutions)
      matches += glm::length(sol.connection.direction - d) < 1e-6 ? 1 : 0;
    EXPECT_EQ(matches, 1) << im.x;
  }
  EXPECT_EQ(each.solutions[0].connection.vertices.size(), 1u);  // found in order of events
  EXPECT_EQ(each.solutions[3].connection.vertices.size(), 2u);

  o.events = SearchOptions::Events::kUpTo;  // the single search: only the two-reflection chains
  const SearchResult up_to = find_connections(tracer, x0, s, o);
  EXPECT_EQ(up_to.solutions.size(), 2u);
  for (const Solution& sol : up_to.solutions) EXPECT_EQ(sol.connection.vertices.size(), 2u);

  o.events = SearchOptions::Events::kExact;  // exactly max_events
  o.solve.trace.max_events = 1;
  const SearchResult exact = find_connections(tracer, x0, s, o);
  EXPECT_EQ(exact.solutions.size(), 2u);
  for (const Solution& sol : exact.solutions) EXPECT_EQ(sol.connection.vertices.size(), 1u);
}

// A glass ball beside a floor point, the target above it: with `fresnel` the search also finds
// the chain that reflects off the ball's outside (one vertex, law of reflection), besides the
// refracted ones, and counts each once (six passes: 1 and 2 events, each subset reflecting).
TEST(Search, FresnelFindsTheReflectionOffGlass) {
  World w;
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::sphere({0, 0, 1}, 1.0), glass, "ball");
  w.commit();
  SpecularTracer tracer(w);
  const glm::dvec3 x0(1.6, 0.2, 0.0), s(0.3, 0.1, 4.0);
  SearchOptions o;
  o.solve.trace.max_events = 2;
  o.seeds = 64;
  const SearchResult plain = find_connections(tracer, x0, s, o);
  for (const Solution& sol : plain.solutions) EXPECT_EQ(fresnel_mask(sol.connection), 0u);
  o.fresnel = true;
  const SearchResult r = find_connections(tracer, x0, s, o);
  EXPECT_EQ(r.stats.seeds, 6 * 64);
  int reflections = 0, refracted = 0;
  for (std::size_t i = 0; i < r.solutions.size(); ++i) {
    const Connection& c = r.solutions[i].connection;
    for (std::size_t j = 0; j < i; ++j)
      EXPECT_FALSE(same_solution(c, r.solutions[j].connection, o.distinct_angle));
    if (fresnel_mask(c) == 0) {
      ++refracted;
      continue;
    }
    ASSERT_EQ(c.vertices.size(), 1u);
    ASSERT_EQ(c.vertices[0].event, SpecularEvent::kFresnelReflection);
    ++reflections;
    const glm::dvec3 p = c.vertices[0].p;
    EXPECT_NEAR(glm::length(p - glm::dvec3(0, 0, 1)), 1.0, 1e-9);
    const glm::dvec3 bisector = glm::normalize(glm::normalize(x0 - p) + glm::normalize(s - p));
    EXPECT_LT(glm::length(glm::cross(bisector, glm::normalize(p - glm::dvec3(0, 0, 1)))), 1e-6);
  }
  EXPECT_EQ(reflections, 1);  // a convex ball has one reflection point
  EXPECT_EQ(refracted, int(plain.solutions.size()));
}

// SearchOptions::record_iterates keeps each solution's iterates, ending at its path, and finds
// the same solutions; SearchOptions::time_limit stops starting seeds once it has passed.
TEST(Search, RecordsIteratesAndStopsAtTheTimeLimit) {
  const test::ConnectScene s = test::mirror_ring(test::Representation::kAnalytic);
  SpecularTracer tracer(s.world);
  SearchOptions o = ring_search();
  o.seeds = 64;
  const SearchResult plain = find_connections(tracer, s.x0, s.target, o);
  EXPECT_FALSE(plain.stats.timed_out);
  o.record_iterates = true;
  const SearchResult r = find_connections(tracer, s.x0, s.target, o);
  ASSERT_GE(r.solutions.size(), 2u);
  ASSERT_EQ(r.solutions.size(), plain.solutions.size());
  EXPECT_EQ(r.stats.seeds, plain.stats.seeds);
  for (std::size_t i = 0; i < r.solutions.size(); ++i) {
    const Connection& c = r.solutions[i].connection;
    EXPECT_TRUE(plain.solutions[i].record.iterates.empty());
    EXPECT_EQ(c.direction, plain.solutions[i].connection.direction);
    const auto& iterates = r.solutions[i].record.iterates;
    ASSERT_EQ(iterates.size(), std::size_t(c.iterations) + 1);
    ASSERT_EQ(iterates.back().size(), 3u);  // x0, the ring's vertex, the closest point
    EXPECT_EQ(iterates.back()[1], c.vertices[0].p);
  }

  o.record_iterates = false;
  o.seeds = 1'000'000;
  o.time_limit = 0.05;
  const SearchResult limited = find_connections(tracer, s.x0, s.target, o);
  EXPECT_TRUE(limited.stats.timed_out);
  EXPECT_LT(limited.stats.seeds, o.seeds);
  EXPECT_GT(limited.stats.seeds, 0);
  // Stops within a solve of the limit (generous: the machine is shared).
  EXPECT_LT(limited.stats.seconds, 5.0);
}

TEST(Search, NoCasterMeansNoSeeds) {
  World w;
  const auto d = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "d"});
  w.add(AnalyticShape::quad({-1, -1, 0}, {2, 0, 0}, {0, 2, 0}), d);
  w.commit();
  SpecularTracer tracer(w);
  SearchOptions o;
  EXPECT_TRUE(default_casters(w, o.solve.trace).empty());
  const SearchResult r = find_connections(tracer, {0, 0, 1}, {0, 0, 2}, o);
  EXPECT_TRUE(r.solutions.empty());
  EXPECT_EQ(r.stats.converged, 0);
}

}  // namespace
}  // namespace speclink
