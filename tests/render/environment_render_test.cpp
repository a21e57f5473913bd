// The environment light in the renderer: the white furnace (a diffuse sphere of albedo a in a
// constant sky renders as a times the sky, at every bounce budget; a mirror sphere as its tint,
// a clear glass sphere as the sky itself), the sky through a mirror and through a glass slab as
// path-traced caustics against their closed forms, a map with a small bright sun by importance
// sampling + MIS and by uniform sampling against quadrature and against each other in renders
// (statistical tests), and the techniques that do not carry the environment (guide, light
// tracing) doing the same work with it as without.
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include "speclink/render/environment.h"
#include "speclink/render/integrator.h"

namespace speclink {
namespace {

constexpr double kPi = std::numbers::pi;

// The mean and standard error of n one-sample estimates.
struct Moments {
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  void add(double v) {
    sum += v;
    sum2 += v * v;
    ++n;
  }
  double mean() const { return sum / n; }
  double sd() const { return std::sqrt(std::max(0.0, sum2 / n - mean() * mean())); }
  double error() const { return sd() / std::sqrt(double(n)); }
};

std::shared_ptr<const Environment> constant_sky(const glm::dvec3& l) {
  return std::make_shared<const Environment>(Environment::constant(l));
}

// One sphere of the material at the origin, a camera whose view it fills.
World sphere_world(const Material& m) {
  World w;
  w.add(AnalyticShape::sphere({0, 0, 0}, 1.0), w.add_material(m), "ball");
  Camera cam;
  cam.eye = {0, -4, 0.3};
  cam.look_at = {0, 0, 0};
  cam.up = {0, 0, 1};
  cam.fov_deg = 12.0;
  cam.width = cam.height = 16;
  w.set_camera(cam);
  w.commit();
  return w;
}

Moments channel_moments(const Image& im, int c) {
  Moments m;
  for (const glm::vec3& p : im.pixels) m.add(p[c]);
  return m;
}

TEST(EnvironmentRender, WhiteFurnaceDiffuseSphereRendersAsItsAlbedo) {
  const glm::dvec3 sky(1.0, 0.8, 0.5);
  const double albedo = 0.6;
  const World w = sphere_world({Material::Kind::kDiffuse, glm::dvec3(albedo), 1.0, "white"});
  for (const int bounces : {0, 1, 3}) {
    SCOPED_TRACE(bounces);
    RenderOptions o;
    o.samples = 8;
    o.diffuse_bounces = bounces;
    o.environment = constant_sky(sky);
    const Image im = render(w, *w.camera(), o);
    for (int c = 0; c < 3; ++c) {
      const Moments m = channel_moments(im, c);
      EXPECT_NEAR(m.mean(), albedo * sky[c], 4.0 * m.error() + 1e-4) << c;
      for (const glm::vec3& p : im.pixels) ASSERT_NEAR(p[c], albedo * sky[c], 0.35 * sky[c]);
    }
  }
}

TEST(EnvironmentRender, FurnaceMirrorShowsItsTintAndClearGlassTheSky) {
  const glm::dvec3 sky(1.0, 0.8, 0.5);
  RenderOptions o;
  o.samples = 4;
  o.environment = constant_sky(sky);
  const World mirror = sphere_world({Material::Kind::kMirror, glm::dvec3(0.7), 1.0, "chrome"});
  for (const glm::vec3& p : render(mirror, *mirror.camera(), o).pixels)
    for (int c = 0; c < 3; ++c) ASSERT_NEAR(p[c], 0.7 * sky[c], 1e-6);
  // Every camera path through clear glass leaves it with weight 1 (Fresnel choices sampled);
  // only paths cut at max_depth (grazing, F near 1) see black.
  const World glass = sphere_world({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  const Image im = render(glass, *glass.camera(), o);
  int exact = 0;
  for (const glm::vec3& p : im.pixels) exact += std::abs(p.x - sky.x) < 1e-6;
  EXPECT_GE(exact, int(0.95 * double(im.pixels.size())));
  EXPECT_NEAR(channel_moments(im, 0).mean(), sky.x, 1e-3);
}

// x at the origin (normal +z) beside a mirror wall x = 1 (tint c): half the cosine-weighted sky
// arrives through the mirror, E = pi L (1 + c) / 2; without caustics pi L / 2.
TEST(EnvironmentRender, SkyThroughAMirrorIsAPathTracedCaustic) {
  World w;
  const double tint = 0.5;
  w.add(AnalyticShape::quad({1, -1e4, -1e4}, {0, 2e4, 0}, {0, 0, 2e4}),
        w.add_material({Material::Kind::kMirror, glm::dvec3(tint), 1.0, "mirror"}), "wall");
  w.commit();
  RenderOptions o;
  o.max_events = 1;
  o.environment = constant_sky(glm::dvec3(1.0));
  const Integrator integ(w, o);
  Rng rng(9);
  for (const bool caustics : {true, false}) {
    SCOPED_TRACE(caustics);
    Moments m;
    for (int i = 0; i < 20000; ++i)
      m.add(integ.environment_irradiance({0, 0, 0}, {0, 0, 1}, rng, caustics).x);
    const double expected = kPi * (caustics ? (1.0 + tint) / 2.0 : 0.5);
    EXPECT_NEAR(m.mean(), expected, 4.5 * m.error() + 2e-3 * expected);
  }
}

// x at the origin under a clear glass slab 1 < z < 2 (ior 1.5) that covers the sky: all of
// the sky's light arrives through the glass, a path-traced caustic of two refractions,
// E = 2 pi L integral of (1 - F(theta))^2 cos sin dtheta (F the same at both faces). With
// Fresnel reflection sampled, the sky below (no floor here) adds F of what the bottom face
// reflects; max_events = 2 cuts the paths that reflect inside.
TEST(EnvironmentRender, SkyThroughAGlassSlabIsAPathTracedCaustic) {
  World w;
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::quad({-1e4, -1e4, 2}, {2e4, 0, 0}, {0, 2e4, 0}), glass, "top");
  w.add(AnalyticShape::quad({-1e4, -1e4, 1}, {0, 2e4, 0}, {2e4, 0, 0}), glass, "bottom");
  w.commit();
  double through = 0.0, reflected = 0.0;
  constexpr int kSteps = 20000;
  for (int i = 0; i < kSteps; ++i) {
    const double theta = 0.5 * kPi * (i + 0.5) / kSteps;
    const double f = fresnel_dielectric(std::cos(theta), 1.0 / 1.5);
    const double dw = 2.0 * kPi * std::cos(theta) * std::sin(theta) * 0.5 * kPi / kSteps;
    through += (1.0 - f) * (1.0 - f) * dw;
    reflected += f * dw;
  }
  for (const bool reflection : {false, true}) {
    const double expected = through + (reflection ? reflected : 0.0);
    SCOPED_TRACE(reflection);
    RenderOptions o;
    o.max_events = 2;
    o.glass_reflection = reflection;
    o.environment = constant_sky(glm::dvec3(1.0));
    const Integrator integ(w, o);
    Rng rng(13);
    Moments m;
    for (int i = 0; i < 20000; ++i)
      m.add(integ.environment_irradiance({0, 0, 0}, {0, 0, 1}, rng, true).x);
    EXPECT_NEAR(m.mean(), expected, 4.5 * m.error() + 2e-3 * expected);
    Moments none;
    for (int i = 0; i < 100; ++i)
      none.add(integ.environment_irradiance({0, 0, 0}, {0, 0, 1}, rng, false).x);
    EXPECT_EQ(none.mean(), 0.0);  // the glass blocks the sky's direct light
  }
}

// A 64 x 32 sky of 0.05 with a sun of 4 x 2 texels 40000 times brighter, and a diffuse ball
// that shades part of it from a floor point at the origin.
struct SunScene {
  World world;
  Image map{64, 32};
  SunScene() {
    for (glm::vec3& p : map.pixels) p = glm::vec3(0.05f);
    for (int x = 10; x < 14; ++x) map.at(x, 8) = map.at(x, 9) = glm::vec3(2000, 1800, 1500);
    const double theta = kPi * 9.0 / 32, phi = 2.0 * kPi * 11.0 / 64;
    const glm::dvec3 d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                       std::cos(theta));
    world.add(AnalyticShape::sphere(3.0 * d, 0.3),
              world.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "ball"}), "ball");
    world.commit();
  }
};

// E at x (normal +z) by quadrature: each texel's radiance times its visible projected solid
// angle, finer on the bright texels.
double sun_irradiance(const SunScene& s, const Environment& env) {
  double e = 0.0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 64; ++x) {
      const bool bright = s.map.at(x, y).x > 1.0f;
      const int sub = bright ? 48 : 4;
      for (int j = 0; j < sub; ++j) {
        const double theta = kPi * (y + (j + 0.5) / sub) / 32;
        const double cos_t = std::cos(theta);
        if (!(cos_t > 0.0)) continue;
        for (int i = 0; i < sub; ++i) {
          const double phi = 2.0 * kPi * (x + (i + 0.5) / sub) / 64;
          const glm::dvec3 d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                             cos_t);
          if (s.world.scene().occluded(Ray{{0, 0, 0}, d, 1e-9, 1e30})) continue;
          e += env.radiance(d).x * cos_t * std::sin(theta) * (kPi / (32 * sub)) *
               (2.0 * kPi / (64 * sub));
        }
      }
    }
  return e;
}

TEST(EnvironmentRender, SunMapImportanceSamplingAgreesWithUniformSampling) {
  const SunScene s;
  auto importance = std::make_shared<Environment>(Environment::map(s.map));
  auto uniform = std::make_shared<Environment>(Environment::map(s.map));
  uniform->set_sampling(Environment::Sampling::kUniform);
  const double reference = sun_irradiance(s, *importance);
  Moments m[2];
  int k = 0;
  for (const auto& env : {importance, uniform}) {
    RenderOptions o;
    o.environment = env;
    const Integrator integ(s.world, o);
    Rng rng(21);
    const int n = k == 0 ? 20000 : 400000;
    for (int i = 0; i < n; ++i)
      m[k].add(integ.environment_irradiance({0, 0, 0}, {0, 0, 1}, rng, true).x);
    EXPECT_NEAR(m[k].mean(), reference, 4.5 * m[k].error() + 2e-3 * reference) << k;
    ++k;
  }
  std::printf(
      "sun: quadrature %.4f, importance %.4f +- %.4f (sd %.3g), uniform %.4f +- %.4f "
      "(sd %.3g): variance ratio %.0f\n",
      reference, m[0].mean(), m[0].error(), m[0].sd(), m[1].mean(), m[1].error(), m[1].sd(),
      (m[1].sd() * m[1].sd()) / (m[0].sd() * m[0].sd()));
  EXPECT_LT(m[0].sd(), 0.1 * m[1].sd());
}

// The same sky over a floor with the ball, rendered: the image's mean by importance sampling +
// MIS and by uniform sampling agree (over seeds), the first with far less noise per sample.
TEST(EnvironmentRender, SunMapRendersAgreeAcrossSamplingMethods) {
  SunScene s;
  World w;
  w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}),
        w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"}), "floor");
  w.add(AnalyticShape::sphere({0.4, 0.9, 0.8}, 0.4),
        w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "ball"}), "ball");
  w.commit();
  Camera cam;
  cam.eye = {0, -3, 3};
  cam.look_at = {0, 0, 0};
  cam.up = {0, 0, 1};
  cam.width = cam.height = 8;
  Moments m[2];
  double variance[2] = {0.0, 0.0};  // one sample's, per pixel, averaged over the pixels
  for (int k = 0; k < 2; ++k) {
    auto env = std::make_shared<Environment>(Environment::map(s.map));
    if (k == 1) env->set_sampling(Environment::Sampling::kUniform);
    RenderOptions o;
    o.environment = env;
    o.samples = k == 0 ? 16 : 256;
    std::vector<Moments> pixels(64);
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
      o.seed = seed;
      const Image im = render(w, cam, o);
      m[k].add(channel_moments(im, 0).mean());
      for (std::size_t i = 0; i < 64; ++i) pixels[i].add(im.pixels[i].x);
    }
    for (const Moments& p : pixels) variance[k] += p.sd() * p.sd() * 8.0 / 7.0 * o.samples / 64;
  }
  const double se = std::hypot(m[0].error(), m[1].error());
  EXPECT_NEAR(m[0].mean(), m[1].mean(), 4.5 * se + 1e-3 * m[1].mean());
  std::printf(
      "sun render: importance %.4f +- %.4f, uniform %.4f +- %.4f; variance per sample "
      "%.3g vs %.3g\n",
      m[0].mean(), m[0].error(), m[1].mean(), m[1].error(), variance[0], variance[1]);
  EXPECT_LT(10.0 * variance[0], variance[1]);
}

// A glass ball on a floor with a point light: the guide and the light paths do the same work
// with a sky as without (they carry the world's lights only), and a sky alone renders too.
TEST(EnvironmentRender, GuideAndLightTracingSkipTheEnvironment) {
  const auto glass_world = [](bool light) {
    World w;
    w.add(AnalyticShape::quad({-5, -5, 0}, {10, 0, 0}, {0, 10, 0}),
          w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"}), "floor");
    w.add(AnalyticShape::sphere({0, 0, 1}, 0.5),
          w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"}), "ball");
    if (light) {
      Light l;
      l.position = {0.3, 0.2, 4};
      l.emission = glm::dvec3(20.0);
      w.add_light(l);
    }
    Camera cam;
    cam.eye = {0, -4, 2};
    cam.look_at = {0, 0, 0.5};
    cam.up = {0, 0, 1};
    cam.width = 24;
    cam.height = 16;
    w.set_camera(cam);
    w.commit();
    return w;
  };
  RenderOptions o;
  o.samples = 2;
  o.guide_photons = 20000;
  o.light_paths = 1.0;
  const World lit = glass_world(true);
  RenderStats without, with;
  const Image a = render(lit, *lit.camera(), o, &without);
  o.environment = std::make_shared<const Environment>(
      Environment::gradient({0.3, 0.5, 1}, {1, 1, 1}, glm::dvec3(0.2)));
  const Image b = render(lit, *lit.camera(), o, &with);
  EXPECT_EQ(with.guide_landed, without.guide_landed);
  EXPECT_EQ(with.light_photons, without.light_photons);
  EXPECT_EQ(with.light_splats, without.light_splats);
  double mean_a = 0.0, mean_b = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    ASSERT_TRUE(std::isfinite(b.pixels[i].x + b.pixels[i].y + b.pixels[i].z));
    mean_a += a.pixels[i].x;
    mean_b += b.pixels[i].x;
  }
  EXPECT_GT(mean_b, mean_a);
  // The sky alone, with the default plan (no light to trace or connect to).
  o.light_paths = RenderOptions::kAutoLightPaths;
  const World dark = glass_world(false);
  RenderStats sky_only;
  const Image c = render(dark, *dark.camera(), o, &sky_only);
  EXPECT_EQ(sky_only.light_photons, 0u);
  for (const glm::vec3& p : c.pixels) {
    ASSERT_TRUE(std::isfinite(p.x + p.y + p.z));
    ASSERT_GT(p.x + p.y + p.z, 0.0f);
  }
}

}  // namespace
}  // namespace speclink
