// The renderer's caustic methods against each other (docs/method.md section 2: with a small
// spherical light, path tracing and connections must agree), their combination by multiple
// importance sampling, the seeds that find what random ones miss (photons, focusing chains),
// refraction between media (closed forms), Fresnel reflection off glass, the representations of one
// scene, and splat hits whose shading normal opposes the geometric one. The closed forms are
// integrator_test.cpp's.
#include "speclink/render/integrator.h"

#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "connect/connect_scenes.h"
#include "render/integrator_scenes.h"
#include "speclink/core/parallel.h"

namespace speclink {
namespace {

using test::add_glass_ball_under_sphere_light;
using test::estimate;
using test::glass_ball_under_sphere_light;
using test::Mean;
using test::point_light;

constexpr double kPi = std::numbers::pi;

// A glass ball (ior 1.5) over a diffuse floor under a small spherical light: the caustic
// irradiance at floor points by connections (M = 32 seeds, random light points) and by path
// tracing (cosine-sampled directions) must agree. Both use the same optical model
// (glass_reflection off: refract with weight 1 - F).
TEST(Integrator, ConnectionsAndPathTracingAgreeOnAGlassBallCaustic) {
  const World w = glass_ball_under_sphere_light(glm::dvec3(1.0, 0.9, 0.8));
  RenderOptions o;
  o.glass_reflection = false;
  o.max_events = 2;
  o.connect_seeds = 32;
  o.reuse_solutions = false;
  const Integrator integ(w, o);
  RenderOptions ou = o;
  ou.estimator = ConnectEstimator::kUnbiased;
  ou.connect_seeds = 2;
  ou.max_trials = 2048;
  const Integrator unbiased(w, ou);
  const glm::dvec3 n(0, 0, 1);
  int lit = 0;
  for (const glm::dvec3 x : {glm::dvec3(0.15, -0.1, 0), glm::dvec3(-0.1, 0.0, 0),
                             glm::dvec3(0.4, 0.3, 0), glm::dvec3(-0.5, 0.2, 0)}) {
    SCOPED_TRACE(x.x);
    Rng rng_c(5), rng_u(7), rng_p(6);
    RenderStats stats;
    Integrator::Warm warm;
    const Mean c = estimate(
        4000, [&] { return integ.caustic_irradiance_connect(x, n, rng_c, warm, stats).y; });
    const Mean u = estimate(
        1000, [&] { return unbiased.caustic_irradiance_connect(x, n, rng_u, warm, stats).y; });
    const Mean p =
        estimate(300000, [&] { return integ.caustic_irradiance_path_traced(x, n, rng_p).y; });
    const double sigma = std::hypot(c.sigma, p.sigma);
    const double sigma_u = std::hypot(u.sigma, p.sigma);
    if (p.mean > 10.0 * p.sigma) {
      ++lit;
      EXPECT_LT(sigma, 0.05 * p.mean);  // the comparison has teeth where there is a caustic
      EXPECT_LT(sigma_u, 0.1 * p.mean);
    }
    EXPECT_NEAR(c.mean, p.mean, 4.0 * sigma + 0.01 * p.mean)
        << "connect " << c.mean << " +- " << c.sigma << ", path traced " << p.mean << " +- "
        << p.sigma;
    EXPECT_NEAR(u.mean, p.mean, 4.0 * sigma_u) << "unbiased connect " << u.mean << " +- " << u.sigma
                                               << ", path traced " << p.mean << " +- " << p.sigma;
    EXPECT_EQ(stats.caustic_capped, 0u);
  }
  EXPECT_GE(lit, 2);  // the comparison is not between two zeros
}

// Connections and path tracing combined by multiple importance sampling (kMis, the balance
// heuristic over the directions at x): on the glass ball's caustic under a sphere light, along
// a radial line from the caustic's centre across its bright rim (r = 0.3, where 1 / |det J|
// makes the connection estimate heavy-tailed and the M-seed one low: 1.11 against path
// tracing's 1.43), with glass refracting only and with Fresnel reflection sampled (whose
// path-traced chains are chosen with probability F or 1 - F per glass event).
//   - The mean is path tracing's: the two weights of every chain sum to one.
//   - No sample exceeds pi L (chains / n + 1) with n = mis_paths path-traced directions: a chain
//     found by connection weighs at most what n path-traced ones would give it (pi L T / (q n)),
//     wherever |det J| goes to zero, and each of those at most pi L T / (q n).
TEST(Integrator, MisCausticKeepsTheMeanAndBoundsEverySample) {
  const World w = glass_ball_under_sphere_light(glm::dvec3(1.0));
  const double radiance = 100.0;
  const glm::dvec3 n(0, 0, 1);
  for (const bool fresnel : {false, true}) {
    SCOPED_TRACE(fresnel ? "glass reflection" : "refraction only");
    RenderOptions o;
    o.glass_reflection = fresnel;
    o.connect_seeds = 16;
    o.fresnel_seeds = 4;
    o.reuse_solutions = false;
    o.caustics = CausticMethod::kMis;
    o.mis_paths = fresnel ? 1 : 3;
    const Integrator integ(w, o);
    int lit = 0;
    std::uint64_t traced = 0;
    // The caustic's centre under the ball, seen from the light's centre: (-0.095, -0.063). The
    // caustic's peak is about 7.4 there.
    for (const double r : {0.0, 0.1, 0.3, 0.4}) {
      const glm::dvec3 x(-0.095 + r, -0.063, 0.0);
      SCOPED_TRACE(r);
      Rng rng_m(11), rng_p(13);
      RenderStats stats;
      Integrator::Warm warm;
      double largest = 0.0;
      const Mean m = estimate(2000, [&] {
        const double e = integ.caustic_irradiance_mis(x, n, rng_m, warm, stats).y;
        largest = std::max(largest, e);
        return e;
      });
      const Mean p =
          estimate(200000, [&] { return integ.caustic_irradiance_path_traced(x, n, rng_p).y; });
      const double sigma = std::hypot(m.sigma, p.sigma);
      if (p.mean > 10.0 * p.sigma) ++lit;
      EXPECT_NEAR(m.mean, p.mean, 4.0 * sigma + 0.01 * p.mean + 1e-3)
          << "mis " << m.mean << " +- " << m.sigma << ", path traced " << p.mean << " +- "
          << p.sigma;
      // At most 3 chains of up to 2 events (two refractions, twice near the rim, and with
      // Fresnel reflection the one off the outside) plus the path-traced one.
      EXPECT_LE(largest, kPi * radiance * (3.0 / o.mis_paths + 1.0) * (1.0 + 1e-9));
      traced += stats.caustic_traced;
    }
    EXPECT_GE(lit, 3);  // the comparison is not between zeros
    EXPECT_GT(traced, 20u);
  }
}

// The same under a large light close above the ball (radius 1, centre 3.3 above it), where path
// tracing carries much of the estimate: the weights must sum to one there to within the run's
// 2 %. Mutations it catches: no mis_paths factor on the connection side (+30 %), p_conn twice
// on the path side (-14 %), q left out on the path side (+3.9 %).
TEST(Integrator, MisCausticKeepsTheMeanUnderALargeLight) {
  const World w = glass_ball_under_sphere_light(glm::dvec3(1.0), {0.3, 0.2, 4.5}, 1.0, 10.0);
  const glm::dvec3 n(0, 0, 1);
  RenderOptions o;
  o.connect_seeds = 16;
  o.fresnel_seeds = 4;
  o.reuse_solutions = false;
  o.caustics = CausticMethod::kMis;
  o.mis_paths = 4;
  const Integrator integ(w, o);
  for (const glm::dvec3 x : {glm::dvec3(-0.1, -0.05, 0), glm::dvec3(0.3, -0.05, 0)}) {
    SCOPED_TRACE(x.x + x.y);
    Rng rng_m(21), rng_p(23);
    RenderStats stats;
    Integrator::Warm warm;
    const Mean m =
        estimate(8000, [&] { return integ.caustic_irradiance_mis(x, n, rng_m, warm, stats).y; });
    const Mean p =
        estimate(400000, [&] { return integ.caustic_irradiance_path_traced(x, n, rng_p).y; });
    const double sigma = std::hypot(m.sigma, p.sigma);
    EXPECT_LT(sigma, 0.015 * p.mean);  // the comparison has teeth
    EXPECT_GT(stats.caustic_traced, 5000u);
    EXPECT_NEAR(m.mean, p.mean, 4.0 * sigma)
        << "mis " << m.mean << " +- " << m.sigma << ", path traced " << p.mean << " +- " << p.sigma;
  }
}

// Two glass balls and one random seed per search, aimed at either ball: about half the
// searches miss the chain through the ball over x, so the connections alone see about half its
// caustic. kMis searches again for each path-traced chain and lets the path count the chains
// that search misses: it keeps path tracing's mean. Without that (mis_search_again = false)
// the missed chains are lost to both techniques. With the guide's photons as seeds
// (photon_seeds), which land under the near ball, the connections find the chain again.
TEST(Integrator, MisCountsTheChainsTheConnectionsMiss) {
  World w;
  add_glass_ball_under_sphere_light(w, glm::dvec3(1.0), {0.3, 0.2, 4.5}, 0.3, 30.0);
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::sphere({3.0, 0, 1.2}, 1.0), glass, "far ball");
  w.commit();
  RenderOptions o;
  o.glass_reflection = false;
  o.connect_seeds = 1;
  o.reuse_solutions = false;
  o.focus_seeds = 0;
  o.photon_seeds = 0;
  o.caustics = CausticMethod::kMis;
  o.mis_paths = 4;
  const Integrator mis(w, o);
  // The same with warm seeds (each call's solutions seed the next), focus seeds and photon
  // seeds: the second search must start from the warm seeds the first had.
  RenderOptions full = o;
  full.reuse_solutions = true;
  full.focus_seeds = RenderOptions{}.focus_seeds;
  full.photon_seeds = RenderOptions{}.photon_seeds;
  const Integrator mis_full(w, full);
  o.mis_search_again = false;
  const Integrator mis_once(w, o);
  o.caustics = CausticMethod::kConnect;
  const Integrator conn(w, o);
  o.photon_seeds = 8;
  const Integrator conn_photons(w, o);
  const glm::dvec3 x(-0.1, -0.05, 0), n(0, 0, 1);
  RenderStats sm, so, sc, sp, sf;
  Integrator::Warm wm, wo, wc, wp, wf;
  Rng rm(31), ro(32), rc(33), rp(34), rt(35), rf(36);
  const Mean m = estimate(6000, [&] { return mis.caustic_irradiance_mis(x, n, rm, wm, sm).y; });
  const Mean mf =
      estimate(6000, [&] { return mis_full.caustic_irradiance_mis(x, n, rf, wf, sf).y; });
  const Mean once =
      estimate(6000, [&] { return mis_once.caustic_irradiance_mis(x, n, ro, wo, so).y; });
  const Mean c =
      estimate(6000, [&] { return conn.caustic_irradiance_connect(x, n, rc, wc, sc).y; });
  const Mean cp =
      estimate(6000, [&] { return conn_photons.caustic_irradiance_connect(x, n, rp, wp, sp).y; });
  const Mean p = estimate(400000, [&] { return mis.caustic_irradiance_path_traced(x, n, rt).y; });
  SCOPED_TRACE(testing::Message() << "mis " << m.mean << " +- " << m.sigma << ", mis without "
                                  << "the second search " << once.mean << " +- " << once.sigma
                                  << ", connect " << c.mean << " +- " << c.sigma
                                  << ", with photon seeds " << cp.mean << " +- " << cp.sigma
                                  << ", path traced " << p.mean << " +- " << p.sigma);
  ASSERT_GT(p.mean, 20.0 * p.sigma);  // a caustic, measured
  EXPECT_LT(c.mean, 0.75 * p.mean);   // the connections miss much of it
  EXPECT_NEAR(m.mean, p.mean, 4.0 * std::hypot(m.sigma, p.sigma));
  EXPECT_NEAR(mf.mean, p.mean, 4.0 * std::hypot(mf.sigma, p.sigma))
      << mf.mean << " +- " << mf.sigma;
  EXPECT_GT(sf.caustic_missed, 0u);
  EXPECT_LT(once.mean, p.mean - 6.0 * std::hypot(once.sigma, p.sigma));
  EXPECT_GT(sm.caustic_missed, 100u);
  EXPECT_EQ(so.caustic_missed, 0u);
  EXPECT_EQ(sc.caustic_photon_seeds, 0u);
  EXPECT_GT(sp.caustic_photon_seeds, 0u);
  EXPECT_GT(cp.mean, 0.9 * p.mean);
  // Where the previous solutions seed the search, the photons near them are skipped: at x
  // again, with the solutions of the first call as warm seeds, the search aims at fewer.
  full.caustics = CausticMethod::kConnect;
  const Integrator conn_warm(w, full);
  Integrator::Warm ww;
  RenderStats first, second;
  Rng rw(37);
  ASSERT_GT(conn_warm.caustic_irradiance_connect(x, n, rw, ww, first).y, 0.0);
  EXPECT_GT(first.caustic_photon_seeds, 0u);
  conn_warm.caustic_irradiance_connect(x, n, rw, ww, second);
  EXPECT_LT(second.caustic_photon_seeds, first.caustic_photon_seeds);
}

// Two mirror walls x = +-1 reflect a point light onto the floor: two chains reach x, one per
// wall. A search seeded with the previous pixel's solution through one wall and no random seed
// finds the other only through the photons: those of the other wall are aimed at first
// (farthest from the known solution), those that left the known wall near its solution are
// skipped (photon_skip) or, after the first that finds it again, not run.
TEST(Integrator, PhotonsFindTheSolutionsTheWarmSeedsLack) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "floor"});
  const auto mirror = w.add_material({Material::Kind::kMirror, glm::dvec3(0.9), 1.0, "mirror"});
  w.add(AnalyticShape::quad({-5, -5, 0}, {10, 0, 0}, {0, 10, 0}), floor, "floor");
  w.add(AnalyticShape::quad({1, -2, 0}, {0, 0, 3}, {0, 4, 0}), mirror, "east");
  w.add(AnalyticShape::quad({-1, -2, 0}, {0, 4, 0}, {0, 0, 3}), mirror, "west");
  const glm::dvec3 light(0, 0, 2.5);
  w.add_light(point_light(light, 10.0));
  w.commit();
  const glm::dvec3 x(0.2, 0.1, 0), n(0, 0, 1);
  // The closed forms: each wall's image of the light, 0.9 I cos / r^2.
  auto image_irradiance = [&](const glm::dvec3& image) {
    const glm::dvec3 d = image - x;
    return 0.9 * 10.0 * glm::dot(n, glm::normalize(d)) / glm::dot(d, d);
  };
  const glm::dvec3 east_image(2, 0, 2.5), west_image(-2, 0, 2.5);
  const double east = image_irradiance(east_image), west = image_irradiance(west_image);
  RenderOptions o;
  o.max_events = 1;
  o.caustics = CausticMethod::kConnect;
  o.connect_seeds = 1;
  o.warm_random_seeds = 0;
  o.focus_seeds = 0;
  // The east wall's solution from x: towards its image, to where that line crosses x = 1.
  const glm::dvec3 to_image = east_image - x;
  const glm::dvec3 east_vertex = x + to_image * ((1.0 - x.x) / to_image.x);
  for (const double skip : {RenderOptions{}.photon_skip, 0.0}) {
    SCOPED_TRACE(skip);
    o.photon_skip = skip;
    const Integrator integ(w, o);
    ASSERT_EQ(integ.chain_kinds(), 1u);
    Integrator::Warm warm(1, {glm::normalize(east_vertex - x)});
    RenderStats stats;
    Rng rng(41);
    const double e = integ.caustic_irradiance_connect(x, n, rng, warm, stats).y;
    EXPECT_NEAR(e, east + west, 1e-6 * (east + west));
    EXPECT_GT(stats.caustic_photon_seeds, 0u);
    // No warm seeds: every photon in x's cell, with the random seed.
    Integrator::Warm cold;
    RenderStats cold_stats;
    EXPECT_NEAR(integ.caustic_irradiance_connect(x, n, rng, cold, cold_stats).y, east + west,
                1e-6 * (east + west));
    // Fewer than all: skipped near the east solution, and the pass stops (farthest first) at
    // the first photon that finds it again.
    EXPECT_LT(stats.caustic_photon_seeds, cold_stats.caustic_photon_seeds);
  }
  // Without photon seeds, the warm seed finds only its own wall's chain.
  o.photon_seeds = 0;
  const Integrator without(w, o);
  Integrator::Warm warm(1, {glm::normalize(east_vertex - x)});
  RenderStats stats;
  Rng rng(41);
  EXPECT_NEAR(without.caustic_irradiance_connect(x, n, rng, warm, stats).y, east, 1e-6 * east);
}

// kMis loses what the guide makes kConnect lose, kind by kind: a path-traced chain of a kind the
// guide does not search at x counts nothing there, and one of a kind it searches counts by the
// balance heuristic. A red glass ball and a green mirror wall under a large light, with a guide
// of few photons: the wall's reflections (the only green light) reach the ball's caustic (the
// only red light), but too few of its photons land there for the guide to search them. The
// channels tell the kinds apart, and connect's skipped searches tell which kind was skipped.
// Without the rule, mis would add path tracing's green (about 0.3) under the ball.
TEST(Integrator, MisCountsPathTracedChainsOnlyOfTheKindsTheGuideSearches) {
  World w;
  add_glass_ball_under_sphere_light(w, {1, 0, 0}, {0.3, 0.2, 4.5}, 1.0, 10.0);
  const auto mirror = w.add_material({Material::Kind::kMirror, {0, 1, 0}, 1.0, "mirror"});
  w.add(AnalyticShape::quad({3.35, -2, 0}, {0, 4, 0}, {0, 0, 4}), mirror, "wall");
  w.commit();
  RenderOptions o;
  o.glass_reflection = false;  // two kinds: the wall's reflection, the ball's two refractions
  o.connect_seeds = 16;
  o.reuse_solutions = false;
  o.guide_photons = 500;
  o.caustics = CausticMethod::kConnect;
  const Integrator conn(w, o);
  o.caustics = CausticMethod::kMis;
  o.mis_paths = 4;
  const Integrator mis(w, o);
  const glm::dvec3 n(0, 0, 1);
  int skipped_wall = 0, searched_wall = 0;
  double traced_green = 0.0, traced_var = 0.0;
  auto check = [&](const glm::dvec3& x) {
    // Which kind connect searches at x: one search a call, and the other skipped.
    constexpr int kCalls = 20;
    Rng rng_c(25);
    RenderStats sc;
    Integrator::Warm warm_c;
    glm::dvec3 found(0.0);
    for (int i = 0; i < kCalls; ++i)
      found += conn.caustic_irradiance_connect(x, n, rng_c, warm_c, sc);
    if (sc.caustic_skipped != kCalls || sc.caustic_searches != kCalls) return;
    const bool wall = found.y > 0.0;
    if (wall == (found.x > 0.0)) return;  // neither kind found anything
    SCOPED_TRACE(testing::Message() << "x " << x.x << " " << x.y << (wall ? ": wall" : ": ball"));
    Rng rng_m(21), rng_p(23);
    RenderStats sm;
    Integrator::Warm warm_m;
    const Mean m =
        estimate(400, [&] { return mis.caustic_irradiance_mis(x, n, rng_m, warm_m, sm).y; });
    const Mean p =
        estimate(20000, [&] { return mis.caustic_irradiance_path_traced(x, n, rng_p).y; });
    if (wall) {
      ++searched_wall;
      EXPECT_NEAR(m.mean, p.mean, 4.0 * std::hypot(m.sigma, p.sigma));
    } else {
      ++skipped_wall;
      EXPECT_EQ(m.mean, 0.0) << "path tracing's green here: " << p.mean << " +- " << p.sigma;
      traced_green += p.mean;
      traced_var += p.sigma * p.sigma;
    }
  };
  for (double xx = -0.4; xx <= 0.41; xx += 0.2)
    for (double yy = -0.4; yy <= 0.41; yy += 0.2) check({xx, yy, 0});
  for (double xx = 1.5; xx <= 3.01; xx += 0.25)
    for (double yy = -1.0; yy <= 1.01; yy += 0.25) check({xx, yy, 0});
  // The comparison has teeth: the ball's caustic sees the wall's light there, and the wall is
  // searched somewhere.
  EXPECT_GE(skipped_wall, 10);
  EXPECT_GE(searched_wall, 2);
  EXPECT_GT(traced_green, 20.0 * std::sqrt(traced_var));
}

// Near the axial focus of a glass ball under a point light a floor point has three solutions,
// one of them with a small basin (about 11 % of random seeds), and each of them focuses the
// light (|det J_perp| < 0.7 against a squared path length of about 25): the biased estimate with
// the default 8 seeds (4 beside the previous point's solutions) misses that one often. A search
// that found a focusing chain runs again with focus_seeds more, and the mean is then the
// exhaustive search's (512 seeds). Without focus seeds, the photon seeds do the same here.
TEST(Integrator, FocusingChainsGetMoreSeedsAndKeepTheirTwins) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::quad({-5, -5, 0}, {10, 0, 0}, {0, 10, 0}), floor, "floor");
  w.add(AnalyticShape::sphere({0, 0, 2.2}, 1.0), glass, "ball");
  w.add_light(point_light({0.3, 0.2, 5.0}, 50.0));
  w.commit();
  // The axis meets the floor at light + (centre - light) 5 / 2.8.
  const glm::dvec3 light(0.3, 0.2, 5.0);
  const glm::dvec3 axis = light + (glm::dvec3(0, 0, 2.2) - light) * (5.0 / 2.8);
  const glm::dvec3 n(0, 0, 1);
  RenderOptions o;
  o.glass_reflection = false;
  RenderOptions exhaustive = o;
  exhaustive.connect_seeds = 512;
  exhaustive.reuse_solutions = false;
  exhaustive.focus_seeds = 0;
  RenderOptions photons = o;
  photons.focus_seeds = 0;
  RenderOptions plain = photons;
  plain.photon_seeds = 0;
  const Integrator with_focus(w, o), without(w, plain), truth(w, exhaustive);
  const Integrator with_photons(w, photons);
  // A row of points across the focus, as a row of pixels meets them (each search seeded by the
  // previous point's solutions), summed.
  RenderStats stats, focus_stats;
  Integrator::Warm warm_f, warm_p, warm_g;
  Rng rng_t(1), rng_f(2), rng_p(3), rng_g(4);
  double sum_true = 0.0, sum_focus = 0.0, sum_plain = 0.0, sum_photons = 0.0;
  for (int i = 0; i < 200; ++i) {
    const glm::dvec3 x = axis + glm::dvec3(-0.2 + 0.002 * i, 0.01, -axis.z);
    Integrator::Warm warm_t;
    sum_true += truth.caustic_irradiance_connect(x, n, rng_t, warm_t, stats).y;
    sum_focus += with_focus.caustic_irradiance_connect(x, n, rng_f, warm_f, focus_stats).y;
    sum_plain += without.caustic_irradiance_connect(x, n, rng_p, warm_p, stats).y;
    sum_photons += with_photons.caustic_irradiance_connect(x, n, rng_g, warm_g, stats).y;
  }
  EXPECT_NEAR(sum_focus, sum_true, 0.005 * sum_true);
  EXPECT_LT(sum_plain, 0.98 * sum_true);  // 3 % low: what the focus seeds are for
  // Without focus seeds, the guide's photons find the twins in the row's first search (which
  // has no previous solutions), and each search hands them on to the next as warm seeds.
  EXPECT_NEAR(sum_photons, sum_true, 0.005 * sum_true);
  EXPECT_GT(focus_stats.caustic_focus, 0u);
  // Far from the focus (one solution, |det J| 83 against a squared length of about 25) no
  // search runs again.
  const std::uint64_t before = focus_stats.caustic_focus;
  with_focus.caustic_irradiance_connect(axis + glm::dvec3(1.0, 0.0, -axis.z), n, rng_f, warm_f,
                                        focus_stats);
  EXPECT_EQ(focus_stats.caustic_focus, before);
}

// Radiance through glass whose two ends lie in different media (docs/method.md 1.7): the
// irradiance a point light gives x0 through a chain is T I (n_0 / n_s)^2 cos / |det J_perp|,
// by the conservation of etendue, and path tracing's camera-side refractions take the same
// (n1 / n2)^2. Closed forms, one refraction (glass reflection off, so T = 1 - F = 0.96 at normal
// incidence):
//   - a point light at the centre of a glass ball (r 1, centre 1.2 above the floor) leaves it
//     radially, unbent: the floor gets 0.96 I cos / d^2, the bare light's irradiance;
//   - a floor 1 below a single glass sheet, a point light 1 above it: straight below the light
//     E = 0.96 I / (h1 + h2 / n)^2 with the glass below the sheet (x0 in glass, the light in
//     air) and 0.96 I / (h1 + n h2)^2 with the glass above it (the light in glass).
// And path tracing with a small sphere light at the ball's centre agrees with the connections.
TEST(Integrator, RefractionScalesRadianceByTheMediaAtBothEnds) {
  const glm::dvec3 n(0, 0, 1);
  RenderOptions o;
  o.glass_reflection = false;
  o.max_events = 1;
  o.connect_seeds = 16;
  o.reuse_solutions = false;
  const glm::dvec3 centre(0, 0, 1.2);
  const auto ball_world = [&](const Light& light) {
    World w;
    const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
    const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
    w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}), floor, "floor");
    w.add(AnalyticShape::sphere(centre, 1.0), glass, "ball");
    w.add_light(light);
    w.commit();
    return w;
  };
  {
    SCOPED_TRACE("point light inside the ball");
    const double intensity = 10.0;
    const World w = ball_world(point_light(centre, intensity));
    const Integrator integ(w, o);
    for (const glm::dvec3 x :
         {glm::dvec3(0.0, 0.0, 0.0), glm::dvec3(0.7, -0.3, 0.0), glm::dvec3(-1.5, 1.1, 0.0)}) {
      SCOPED_TRACE(x.x);
      Rng rng(3);
      RenderStats stats;
      Integrator::Warm warm;
      const glm::dvec3 d = centre - x;
      const double expected = 0.96 * intensity * d.z / std::pow(glm::length(d), 3.0);
      const double e = integ.caustic_irradiance_connect(x, n, rng, warm, stats).y;
      EXPECT_NEAR(e, expected, 1e-6 * expected);
    }
  }
  for (const bool glass_below : {true, false}) {
    SCOPED_TRACE(glass_below ? "floor under the sheet, in glass" : "light above it, in glass");
    World w;
    const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
    const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
    w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}), floor, "floor");
    // The sheet's normal, cross(e1, e2), points out of the glass.
    w.add(glass_below ? AnalyticShape::quad({-3, -3, 1}, {6, 0, 0}, {0, 6, 0})
                      : AnalyticShape::quad({-3, -3, 1}, {0, 6, 0}, {6, 0, 0}),
          glass, "sheet");
    const double intensity = 10.0;
    w.add_light(point_light({0, 0, 2}, intensity));
    w.commit();
    const Integrator integ(w, o);
    Rng rng(4);
    RenderStats stats;
    Integrator::Warm warm;
    const double h = glass_below ? 1.0 + 1.0 / 1.5 : 1.0 + 1.5;
    const double expected = 0.96 * intensity / (h * h);
    const double e = integ.caustic_irradiance_connect({0, 0, 0}, n, rng, warm, stats).y;
    EXPECT_NEAR(e, expected, 1e-6 * expected);
  }
  {
    SCOPED_TRACE("sphere light inside the ball: path tracing against connections");
    Light l;
    l.kind = Light::Kind::kSphere;
    l.position = centre;
    l.radius = 0.3;
    l.emission = glm::dvec3(20.0);
    const World w = ball_world(l);
    const Integrator integ(w, o);
    int lit = 0;
    for (const glm::dvec3 x : {glm::dvec3(0.2, 0.1, 0.0), glm::dvec3(-1.0, 0.6, 0.0)}) {
      SCOPED_TRACE(x.x);
      Rng rng_c(5), rng_p(6);
      RenderStats stats;
      Integrator::Warm warm;
      const Mean c = estimate(
          2000, [&] { return integ.caustic_irradiance_connect(x, n, rng_c, warm, stats).y; });
      const Mean p =
          estimate(100000, [&] { return integ.caustic_irradiance_path_traced(x, n, rng_p).y; });
      const double sigma = std::hypot(c.sigma, p.sigma);
      if (p.mean > 10.0 * p.sigma) ++lit;
      EXPECT_LT(sigma, 0.03 * p.mean);
      EXPECT_NEAR(c.mean, p.mean, 4.0 * sigma)
          << "connect " << c.mean << ", path traced " << p.mean;
    }
    EXPECT_EQ(lit, 2);
  }
}

// With glass_reflection on (the default) connections also follow the light a glass ball
// reflects onto the floor around it (a Fresnel reflection, weight F). Under a point light, at
// floor points beside the ball where only reflected light arrives, that is exactly F(cos_i) times
// what the same ball as a perfect mirror gives through the same reflection point.
TEST(Integrator, FresnelReflectionOffGlassIsTheMirrorChainTimesF) {
  const auto ball_world = [](Material::Kind kind) {
    World w;
    const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
    const auto ball = w.add_material({kind, glm::dvec3(1.0), 1.5, "ball"});
    w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}), floor, "floor");
    w.add(AnalyticShape::sphere({0, 0, 1.2}, 1.0), ball, "ball");
    w.add_light(point_light({2.0, 0.5, 3.0}, 10.0));
    w.commit();
    return w;
  };
  const World glass = ball_world(Material::Kind::kDielectric);
  const World mirror = ball_world(Material::Kind::kMirror);
  RenderOptions o;
  o.max_events = 1;
  o.connect_seeds = 32;
  o.fresnel_seeds = 32;
  o.reuse_solutions = false;
  o.solve.tolerance = 1e-12;
  const Integrator with_reflection(glass, o);
  {
    // The reflecting kind runs fresnel_seeds random seeds per search, the mirror connect_seeds.
    RenderOptions few = o;
    few.fresnel_seeds = 3;
    few.photon_seeds = 0;
    const Integrator glass_few(glass, few), mirror_few(mirror, few);
    Rng rng(4);
    Integrator::Warm warm;
    RenderStats on_glass, on_mirror;
    glass_few.caustic_irradiance_connect({1.3, 0.2, 0}, {0, 0, 1}, rng, warm, on_glass);
    mirror_few.caustic_irradiance_connect({1.3, 0.2, 0}, {0, 0, 1}, rng, warm, on_mirror);
    EXPECT_EQ(on_glass.caustic_searches, 1u);
    EXPECT_EQ(on_glass.caustic_solves, 3u);
    EXPECT_EQ(on_mirror.caustic_solves, 32u);
  }
  const Integrator on_mirror(mirror, o);
  RenderOptions off = o;
  off.glass_reflection = false;
  const Integrator without(glass, off);
  EXPECT_EQ(with_reflection.chain_kinds(), 1u);  // one event, reflecting: (1, 0b1)
  EXPECT_EQ(without.chain_kinds(), 0u);          // no photon lands after one refraction
  const glm::dvec3 n(0, 0, 1);
  for (const glm::dvec3 x : {glm::dvec3(1.3, 0.2, 0), glm::dvec3(1.8, -0.4, 0),
                             glm::dvec3(2.4, 0.9, 0), glm::dvec3(1.1, 1.0, 0)}) {
    SCOPED_TRACE(x.x);
    Rng rng(5);
    RenderStats stats;
    Integrator::Warm warm;
    const double e_glass = with_reflection.caustic_irradiance_connect(x, n, rng, warm, stats).x;
    const double e_mirror = on_mirror.caustic_irradiance_connect(x, n, rng, warm, stats).x;
    EXPECT_EQ(without.caustic_irradiance_connect(x, n, rng, warm, stats).x, 0.0);
    // The mirror's reflection point gives the incidence angle.
    SpecularTracer tracer(mirror);
    SearchOptions so;
    so.solve = o.solve;
    so.solve.trace.max_events = 1;
    so.seeds = 32;
    const SearchResult r = find_connections(tracer, x, {2.0, 0.5, 3.0}, so);
    ASSERT_EQ(r.solutions.size(), 1u);
    const PathVertex& v = r.solutions[0].connection.vertices.at(0);
    const double cos_i = std::abs(glm::dot(glm::normalize(v.p - x), v.n));
    const double f = fresnel_dielectric(cos_i, 1.0 / 1.5);
    ASSERT_GT(e_mirror, 0.0);
    EXPECT_NEAR(e_glass, f * e_mirror, 1e-6 * f * e_mirror) << "F = " << f;
  }
}

// The same glass ball as analytic sphere, triangle mesh and point cloud (smooth splats from
// jet normals): the caustic irradiance a point light gives floor points must agree: the
// cloud's within 0.1 % (measured 5e-5), the faceted mesh's within 5 % (measured 0.1-2.3 %).
TEST(Integrator, CausticIrradianceAgreesAcrossRepresentations) {
  using test::Representation;
  const glm::dvec3 points[] = {{0.15, -0.1, 0}, {-0.1, 0.05, 0}, {0.05, 0.1, 0}};
  std::vector<std::vector<double>> e;
  for (const Representation rep :
       {Representation::kAnalytic, Representation::kMesh, Representation::kCloud}) {
    test::ConnectScene s = test::glass_sphere(rep);
    s.world.add_light(point_light(s.target, 50.0));
    RenderOptions o;
    o.connect_seeds = 32;
    o.reuse_solutions = false;
    const Integrator integ(s.world, o);
    std::vector<double> row;
    for (const glm::dvec3& x : points) {
      Rng rng(3);
      RenderStats stats;
      Integrator::Warm warm;
      row.push_back(integ.caustic_irradiance_connect(x, {0, 0, 1}, rng, warm, stats).x);
    }
    e.push_back(row);
  }
  for (std::size_t i = 0; i < std::size(points); ++i) {
    SCOPED_TRACE(i);
    EXPECT_GT(e[0][i], 1.0);  // in the caustic (direct light there is blocked by the ball)
    EXPECT_NEAR(e[1][i], e[0][i], 0.05 * e[0][i]) << "mesh";
    EXPECT_NEAR(e[2][i], e[0][i], 1e-3 * e[0][i]) << "cloud";
  }
}

// Camera rays at a splat knife edge (tests/geometry/geometry_test_util.h) whose first hit has its
// blended shading normal on the other side of the geometric normal (ns . ng < 0), on the
// smooth surface and on the disks. Diffuse: the edge gathers on the side the ray came from,
// about ns turned to that side (lit by point lights above and below). Mirror and glass inside
// a sphere light: the camera path goes on where the connections' tracer does and is dropped
// where the tracer ends the path kDegenerate (integrator.h: both techniques see the same
// chains); a mirror chain of k reflections sees the light times 0.9^k. Nothing is NaN.
TEST(Integrator, SplatHitsWithTheShadingNormalOpposingTheGeometricNormal) {
  for (SplatOptions::Surface surface :
       {SplatOptions::Surface::kSmooth, SplatOptions::Surface::kDisks}) {
    for (Material::Kind kind :
         {Material::Kind::kDiffuse, Material::Kind::kMirror, Material::Kind::kDielectric}) {
      SCOPED_TRACE(std::string(surface == SplatOptions::Surface::kSmooth ? "smooth " : "disks ") +
                   (kind == Material::Kind::kDiffuse  ? "diffuse"
                    : kind == Material::Kind::kMirror ? "mirror"
                                                      : "glass"));
      World w;
      const auto m = w.add_material({kind, glm::dvec3(0.9), 1.5, "m"});
      w.add(test::knife_edge_splats(surface), m);
      if (kind == Material::Kind::kDiffuse) {
        w.add_light(point_light({-0.5, 0.3, 2.0}, 10.0));
        w.add_light(point_light({-0.5, -0.3, -2.0}, 10.0));
      } else {
        Light sky;
        sky.kind = Light::Kind::kSphere;
        sky.radius = 20.0;
        w.add_light(sky);
      }
      w.commit();
      RenderOptions o;
      o.caustics = CausticMethod::kNone;
      o.guide_photons = 0;
      o.glass_reflection = false;
      const Integrator integ(w, o);
      const SpecularTracer tracer(w);
      TraceOptions trace;
      trace.max_events = o.max_depth;
      Rng rng(41);
      int opposed = 0, lit = 0, dark = 0;
      TraceResult r;
      for (int k = 0; k < 6000; ++k) {
        const double z = 2.0 * rng.uniform() - 1.0, phi = 2.0 * kPi * rng.uniform();
        const double rho = std::sqrt(1.0 - z * z);
        const DualVec3 v0 = centred_direction({rho * std::cos(phi), rho * std::sin(phi), z});
        const glm::dvec3 d = normalize(v0).v;  // the tracer's first ray, to the last bit
        const glm::dvec3 aim(-0.15 * rng.uniform(), 1.6 * rng.uniform() - 0.8, 0.0);
        const Ray camera{aim - 3.0 * d, d, tracer.tnear(aim - 3.0 * d)};
        const std::optional<HitRecord> hit = w.scene().intersect(camera);
        if (!hit || !(glm::dot(hit->ns, hit->ng) < 0.0)) continue;
        ++opposed;
        Rng pixel(k);
        RenderStats stats;
        Integrator::Warm warm;
        const glm::dvec3 l = integ.radiance(camera, pixel, warm, stats);
        ASSERT_TRUE(std::isfinite(l.x) && std::isfinite(l.y) && std::isfinite(l.z)) << k;
        if (kind == Material::Kind::kDiffuse) {
          const glm::dvec3 n = glm::dot(d, hit->ng) < 0.0 ? -hit->ns : hit->ns;
          EXPECT_EQ(l, 0.9 * integ.direct_irradiance(hit->p, n, pixel) / kPi) << k;
        } else {
          tracer.trace(camera.origin, v0, {0, 0, 0}, trace, r);
          if (r.end == PathEnd::kEscaped) {
            EXPECT_GT(l.x, 0.0) << k;
            if (kind == Material::Kind::kMirror) {
              EXPECT_NEAR(l.x, std::pow(0.9, double(r.vertices.size())), 1e-12) << k;
            }
          } else {
            EXPECT_EQ(l, glm::dvec3(0.0)) << k << " tracer end " << int(r.end);
          }
        }
        ++(l.x > 0.0 ? lit : dark);
      }
      std::printf("%d camera rays hit with ns.ng < 0: %d lit, %d dark\n", opposed, lit, dark);
      EXPECT_GE(opposed, 200);
      EXPECT_GE(lit, 10);
      if (kind != Material::Kind::kDiffuse) {
        EXPECT_GE(dark, 100);  // dropped paths
      }
    }
  }
}

}  // namespace
}  // namespace speclink
