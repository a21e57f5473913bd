// The renderer's estimators against closed forms: Fresnel, point, sphere and quad light
// irradiance, the mirror image of a point light, chains that reach a light early or only part
// of it, and stratified light samples. The caustic methods against each other are
// integrator_caustic_test.cpp's, whole renders render_test.cpp's.
#include "speclink/render/integrator.h"

#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "render/integrator_scenes.h"

namespace speclink {
namespace {

using test::estimate;
using test::glass_ball_under_sphere_light;
using test::Mean;
using test::point_light;

constexpr double kPi = std::numbers::pi;

TEST(Fresnel, NormalIncidenceGrazingAndTotalInternalReflection) {
  EXPECT_NEAR(fresnel_dielectric(1.0, 1.0 / 1.5), 0.04, 1e-12);
  EXPECT_NEAR(fresnel_dielectric(1.0, 1.5), 0.04, 1e-12);
  EXPECT_NEAR(fresnel_dielectric(1e-9, 1.0 / 1.5), 1.0, 1e-6);
  EXPECT_EQ(fresnel_dielectric(0.5, 1.5), 1.0);  // sin = 0.87 > 1 / 1.5
  EXPECT_EQ(fresnel_dielectric(1.0, 1.0), 0.0);
  // Reciprocity: the same F from either side of the interface.
  for (double cos_i : {0.2, 0.5, 0.9}) {
    const double eta = 1.0 / 1.5;
    const double cos_t = std::sqrt(1.0 - eta * eta * (1.0 - cos_i * cos_i));
    EXPECT_NEAR(fresnel_dielectric(cos_i, eta), fresnel_dielectric(cos_t, 1.0 / eta), 1e-12);
  }
}

// Diffuse floor z = 0, a mirror wall x = 2 facing -x, a light at (1, 0, 1).
World mirror_wall_world(const Light& light) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "floor"});
  const auto mirror =
      w.add_material({Material::Kind::kMirror, glm::dvec3(0.9, 0.8, 0.7), 1.0, "mirror"});
  w.add(AnalyticShape::quad({-5, -5, 0}, {10, 0, 0}, {0, 10, 0}), floor, "floor");
  w.add(AnalyticShape::quad({2, -5, 0}, {0, 0, 5}, {0, 10, 0}), mirror, "mirror");
  w.add_light(light);
  w.commit();
  return w;
}

TEST(Integrator, PointLightAndItsMirrorImageMatchTheClosedForms) {
  const glm::dvec3 light(1, 0, 1), image(3, 0, 1);
  const World w = mirror_wall_world(point_light(light, 10.0));
  RenderOptions o;
  o.max_events = 1;
  o.solve.tolerance = 1e-12;
  const Integrator integ(w, o);
  Rng rng(1);
  RenderStats stats;
  Integrator::Warm warm;
  const glm::dvec3 n(0, 0, 1);
  for (const glm::dvec3 x :
       {glm::dvec3(0.5, 0.3, 0), glm::dvec3(-1, -2, 0), glm::dvec3(1.5, 1, 0)}) {
    SCOPED_TRACE(x.x);
    const glm::dvec3 d = light - x;
    const double direct = 10.0 * d.z / std::pow(glm::length(d), 3.0);
    const glm::dvec3 e = integ.direct_irradiance(x, n, rng);
    EXPECT_NEAR(e.x, direct, 1e-12 * direct);
    // Through the mirror: the image point, attenuated by the tint (a plane mirror spreads like
    // free space, |det J_perp| = distance^2).
    const glm::dvec3 di = image - x;
    const double mirrored = 10.0 * di.z / std::pow(glm::length(di), 3.0);
    const glm::dvec3 c = integ.caustic_irradiance_connect(x, n, rng, warm, stats);
    EXPECT_NEAR(c.x, 0.9 * mirrored, 1e-6 * mirrored);
    EXPECT_NEAR(c.y, 0.8 * mirrored, 1e-6 * mirrored);
    EXPECT_NEAR(c.z, 0.7 * mirrored, 1e-6 * mirrored);
  }
  EXPECT_EQ(stats.caustic_paths, 3u);
  // Behind the floor's normal nothing arrives.
  const glm::dvec3 below = integ.caustic_irradiance_connect({0.5, 0.3, 0}, -n, rng, warm, stats);
  EXPECT_EQ(below, glm::dvec3(0.0));
}

// A chain that passes through a light ends there, for connections as for path tracing (which
// stops at the first light it meets): a dark sphere light on the mirrored segment of one floor
// point's chain takes that point's mirror image away, and leaves another point's.
TEST(Integrator, AConnectedChainThroughALightCountsNothing) {
  const glm::dvec3 light(1, 0, 1), x_blocked(0.5, 0.3, 0), x_free(-1, -2, 0);
  World w = mirror_wall_world(point_light(light, 10.0));
  // The reflection point of x_blocked's chain: where the line to the image (3, 0, 1) meets the
  // mirror x = 2; the blocker sits halfway between it and the light.
  const glm::dvec3 image(3, 0, 1);
  const glm::dvec3 m =
      x_blocked + (image - x_blocked) * ((2.0 - x_blocked.x) / (3.0 - x_blocked.x));
  Light dark;
  dark.kind = Light::Kind::kSphere;
  dark.position = 0.5 * (m + light);
  dark.radius = 0.05;
  dark.emission = glm::dvec3(0.0);
  w.add_light(dark);
  w.commit();
  RenderOptions o;
  o.max_events = 1;
  o.solve.tolerance = 1e-12;
  o.guide_photons = 0;
  const Integrator integ(w, o);
  Rng rng(1);
  RenderStats stats;
  Integrator::Warm warm;
  const glm::dvec3 n(0, 0, 1);
  EXPECT_EQ(integ.caustic_irradiance_connect(x_blocked, n, rng, warm, stats), glm::dvec3(0.0));
  const glm::dvec3 di = image - x_free;
  const double mirrored = 10.0 * di.z / std::pow(glm::length(di), 3.0);
  EXPECT_NEAR(integ.caustic_irradiance_connect(x_free, n, rng, warm, stats).x, 0.9 * mirrored,
              1e-6 * mirrored);
}

// A diffuse floor (z = 0, 10 x 10, albedo 0.5) and a grey mirror material (0.9), returned.
std::uint32_t add_floor_and_mirror_material(World& w) {
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "floor"});
  w.add(AnalyticShape::quad({-5, -5, 0}, {10, 0, 0}, {0, 10, 0}), floor, "floor");
  return w.add_material({Material::Kind::kMirror, glm::dvec3(0.9), 1.0, "mirror"});
}

// Two facing mirrors x = +1 and x = -1 with a point light between them: a floor point sees the
// light through four chains of at most two reflections, each the light's image point
// (reflections across x = a: x -> 2a - x). The one-reflection chains pass the light and hit the
// other mirror beyond it, so they are found only if a chain may end at the light with fewer
// events than max_events.
TEST(Integrator, ChainsThatReachTheLightBeforeMaxEventsAreFound) {
  World w;
  const auto mirror = add_floor_and_mirror_material(w);
  w.add(AnalyticShape::quad({1, -5, 0}, {0, 0, 3}, {0, 10, 0}), mirror, "a");
  w.add(AnalyticShape::quad({-1, -5, 0}, {0, 0, 3}, {0, 10, 0}), mirror, "b");
  const glm::dvec3 light(0.3, 0.0, 1.0);
  w.add_light(point_light(light, 10.0));
  w.commit();
  RenderOptions o;
  o.max_events = 2;
  o.connect_seeds = 32;
  o.reuse_solutions = false;
  o.solve.tolerance = 1e-12;
  const Integrator integ(w, o);
  Rng rng(2);
  RenderStats stats;
  Integrator::Warm warm;
  const auto mirror_x = [](double a, glm::dvec3 p) { return glm::dvec3(2.0 * a - p.x, p.y, p.z); };
  const struct {
    glm::dvec3 image;
    int reflections;
  } images[] = {{mirror_x(1, light), 1},
                {mirror_x(-1, light), 1},
                {mirror_x(-1, mirror_x(1, light)), 2},
                {mirror_x(1, mirror_x(-1, light)), 2}};
  for (const glm::dvec3 x : {glm::dvec3(0.5, 0.2, 0), glm::dvec3(-0.4, -0.3, 0)}) {
    SCOPED_TRACE(x.x);
    double expected = 0.0;
    for (const auto& im : images) {
      const glm::dvec3 d = im.image - x;
      expected += std::pow(0.9, im.reflections) * 10.0 * d.z / std::pow(glm::length(d), 3.0);
    }
    const glm::dvec3 c = integ.caustic_irradiance_connect(x, {0, 0, 1}, rng, warm, stats);
    EXPECT_NEAR(c.x, expected, 1e-6 * expected);
  }
  EXPECT_EQ(stats.caustic_paths, 8u);
}

// A quad light seen through a small mirror, so that only part of it reaches a floor point by
// reflection (its centre does not): the caustic irradiance is the integral over the light
// points whose image line crosses the mirror, E = rho L int cos_0 cos_l / d^2 dA (d from the
// floor point to the light point's mirror image), here by a fine midpoint rule. Connections
// aim at sampled light points, so they must find that part.
TEST(Integrator, AChainThatReachesOnlyPartOfAnAreaLightCounts) {
  World w;
  const auto mirror = add_floor_and_mirror_material(w);
  w.add(AnalyticShape::quad({2, -0.5, 0}, {0, 0, 2}, {0, 1, 0}), mirror, "mirror");
  Light l;
  l.kind = Light::Kind::kQuad;
  l.position = {1.0, 0.3, 1.0};  // corner; faces +x (cross(e1, e2)), towards the mirror
  l.e1 = {0, 1, 0};
  l.e2 = {0, 0, 0.5};
  l.emission = glm::dvec3(3.0);
  w.add_light(l);
  w.commit();
  const glm::dvec3 x(0, 0, 0), n(0, 0, 1);
  // Reference: midpoint rule over the light, 2000 x 1000 cells.
  double reference = 0.0;
  const int nu = 2000, nv = 1000;
  const double da = 1.0 * 0.5 / (nu * nv);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const glm::dvec3 s = l.position + (i + 0.5) / nu * l.e1 + (j + 0.5) / nv * l.e2;
      const glm::dvec3 image(4.0 - s.x, s.y, s.z);  // across x = 2
      const glm::dvec3 d = image - x;
      const double f = (2.0 - x.x) / d.x;  // where x -> image crosses the mirror plane
      const glm::dvec3 m = x + f * d;
      if (std::abs(m.y) > 0.5 || m.z < 0.0 || m.z > 2.0) continue;
      const double dist = glm::length(d);
      reference += 0.9 * 3.0 * (d.z / dist) * (d.x / dist) / (dist * dist) * da;
    }
  // The light's centre (1, 0.8, 1.25) reflects outside the mirror (y 0.53 > 0.5).
  ASSERT_GT(reference, 0.0);
  RenderOptions o;
  o.max_events = 1;
  o.reuse_solutions = false;
  const Integrator integ(w, o);
  Rng rng(3);
  RenderStats stats;
  Integrator::Warm warm;
  const Mean c =
      estimate(4000, [&] { return integ.caustic_irradiance_connect(x, n, rng, warm, stats).x; });
  EXPECT_LT(c.sigma, 0.05 * reference);
  EXPECT_NEAR(c.mean, reference, 4.0 * c.sigma + 0.005 * reference)
      << "connect " << c.mean << " +- " << c.sigma << ", reference " << reference;
}

// A diffuse floor at z = -1 under a sphere light of radiance 2.
World floor_under_sphere_light(const glm::dvec3& centre, double radius) {
  World w;
  const auto d = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "d"});
  w.add(AnalyticShape::quad({-5, -5, -1}, {10, 0, 0}, {0, 10, 0}), d);
  Light l;
  l.kind = Light::Kind::kSphere;
  l.position = centre;
  l.radius = radius;
  l.emission = glm::dvec3(2.0);
  w.add_light(l);
  w.commit();
  return w;
}

TEST(Integrator, SphereAndQuadLightIrradianceMatchTheClosedForms) {
  // Sphere of radius 0.5 and radiance 2, 3 above the point: E = pi L sin^2(theta_max).
  {
    const World w = floor_under_sphere_light({0, 0, 3}, 0.5);
    const Integrator integ(w, RenderOptions{});
    Rng rng(2);
    const Mean m = estimate(20000, [&] {
      return integ.direct_irradiance({0, 0, 0}, {0, 0, 1}, rng).x;
    });
    const double expected = kPi * 2.0 * (0.5 / 3.0) * (0.5 / 3.0);
    EXPECT_NEAR(m.mean, expected, 4.0 * m.sigma + 1e-12);
  }
  // A 1 x 2 quad light 1.5 above a corner, facing down: E = pi L F with the corner form factor.
  {
    World w;
    const auto d = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "d"});
    w.add(AnalyticShape::quad({-5, -5, -1}, {10, 0, 0}, {0, 10, 0}), d);
    Light l;
    l.kind = Light::Kind::kQuad;
    l.position = {0, 0, 1.5};
    l.e1 = {0, 2, 0};
    l.e2 = {1, 0, 0};  // cross(e1, e2) = -z: emits downwards
    l.emission = glm::dvec3(3.0);
    w.add_light(l);
    w.commit();
    const Integrator integ(w, RenderOptions{});
    Rng rng(3);
    const Mean m = estimate(40000, [&] {
      return integ.direct_irradiance({0, 0, 0}, {0, 0, 1}, rng).x;
    });
    const double a = 1.0 / 1.5, b = 2.0 / 1.5;
    const double f = (a / std::sqrt(1 + a * a) * std::atan(b / std::sqrt(1 + a * a)) +
                      b / std::sqrt(1 + b * b) * std::atan(a / std::sqrt(1 + b * b))) /
                     (2.0 * kPi);
    EXPECT_NEAR(m.mean, kPi * 3.0 * f, 4.0 * m.sigma);
    // From above the light's back nothing arrives.
    EXPECT_EQ(integ.direct_irradiance({0.5, 0.5, 3}, {0, 0, -1}, rng), glm::dvec3(0.0));
  }
}

// Pixel estimates (the mean of a pixel's N samples) with the light points from the pixel's
// stratified patterns (PixelSample) against independent points: the same mean (unbiased) and a
// smaller spread. `one(ps, rng)` is one sample's estimate; ps is null for independent points.
struct PixelSpread {
  double mean_strat, mean_random, sigma_mean, rms_strat, rms_random, mae_strat, mae_random;
};
template <typename F>
PixelSpread pixel_spread(int pixels, std::uint32_t n, double truth, F&& one) {
  double sum_s = 0.0, sum_r = 0.0, se_s = 0.0, se_r = 0.0, sq_r = 0.0, ae_s = 0.0, ae_r = 0.0;
  Rng rng(17);
  for (int k = 0; k < pixels; ++k) {
    double strat = 0.0, random = 0.0;
    for (std::uint32_t s = 0; s < n; ++s) {
      const PixelSample ps{s, n, Rng::mix(41, std::uint64_t(k))};
      strat += one(&ps, rng);
      const double r = one(nullptr, rng);
      random += r;
      sq_r += r * r;
    }
    strat /= n;
    random /= n;
    sum_s += strat;
    sum_r += random;
    se_s += (strat - truth) * (strat - truth);
    se_r += (random - truth) * (random - truth);
    ae_s += std::abs(strat - truth);
    ae_r += std::abs(random - truth);
  }
  const double samples = double(pixels) * n, mean_r = sum_r / pixels;
  // The spread of single independent samples bounds both means' errors.
  const double sigma = std::sqrt(std::max(0.0, sq_r / samples - mean_r * mean_r) / samples);
  return {sum_s / pixels,           mean_r,        sigma,        std::sqrt(se_s / pixels),
          std::sqrt(se_r / pixels), ae_s / pixels, ae_r / pixels};
}

TEST(Integrator, StratifiedLightSamplesKeepTheMeanAndCutTheNoise) {
  // Direct light of a sphere light (E = pi L sin^2(theta_max) at a point facing it).
  {
    const World w = floor_under_sphere_light({1, 0, 3}, 0.8);
    const Integrator integ(w, RenderOptions{});
    const glm::dvec3 n = glm::normalize(glm::dvec3(1, 0, 3));
    const double sin2 = 0.8 * 0.8 / 10.0, expected = kPi * 2.0 * sin2;
    const PixelSpread p = pixel_spread(400, 16, expected, [&](const PixelSample* ps, Rng& rng) {
      return integ.direct_irradiance({0, 0, 0}, n, rng, ps).x;
    });
    EXPECT_NEAR(p.mean_strat, expected, 4.0 * p.sigma_mean);
    EXPECT_NEAR(p.mean_random, expected, 4.0 * p.sigma_mean);
    EXPECT_LT(p.rms_strat, 0.25 * p.rms_random) << p.rms_strat << " vs " << p.rms_random;
  }
  // The caustic under a glass ball lit by a sphere light (connections, a light point per search),
  // in the middle of the ball's shadow, on its axis: a point light's irradiance is singular
  // there, so each sample is heavy-tailed (the light's extent keeps the mean finite). The mean
  // absolute error of the pixel means, as in render_bench.
  {
    const World w = glass_ball_under_sphere_light(glm::dvec3(1.0));
    RenderOptions o;
    o.glass_reflection = false;
    o.connect_seeds = 16;
    o.reuse_solutions = false;
    const Integrator integ(w, o);
    const glm::dvec3 x(-0.1, -0.06, 0), n(0, 0, 1);
    RenderStats stats;
    Integrator::Warm warm;
    Rng rng_ref(23);
    const Mean ref = estimate(
        3000, [&] { return integ.caustic_irradiance_connect(x, n, rng_ref, warm, stats).x; });
    ASSERT_GT(ref.mean, 20.0 * ref.sigma);  // a caustic is there
    const PixelSpread p = pixel_spread(120, 16, ref.mean, [&](const PixelSample* ps, Rng& rng) {
      return integ.caustic_irradiance_connect(x, n, rng, warm, stats, ps).x;
    });
    const double sigma = std::hypot(p.sigma_mean, ref.sigma);
    EXPECT_NEAR(p.mean_strat, ref.mean, 4.0 * sigma);
    EXPECT_NEAR(p.mean_random, ref.mean, 4.0 * sigma);
    EXPECT_LT(p.mae_strat, 0.8 * p.mae_random) << p.mae_strat << " vs " << p.mae_random;
    std::printf("caustic pixel MAE: stratified %.4g, independent %.4g (mean %.4g +- %.2g)\n",
                p.mae_strat, p.mae_random, ref.mean, ref.sigma);
  }
}

}  // namespace
}  // namespace speclink
