// Light tracing (render/light_tracer.h) against closed forms (a point light's mirror image on a
// floor), against path tracing through a glass ball (the two must agree where the camera sees
// the floor directly, and nothing may count twice), and its pieces: the camera's projection and
// pixel density, the caster directions' density.
#include "speclink/render/light_tracer.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "speclink/core/parallel.h"
#include "speclink/render/integrator.h"

namespace speclink {
namespace {

constexpr double kPi = std::numbers::pi;

// Light tracing over the whole image for every light.
LightCoverage everywhere(const Camera& cam, std::size_t lights) {
  LightCoverage c(cam.width, cam.height, lights);
  for (std::size_t li = 0; li < lights; ++li) c.set_all(li, true);
  return c;
}

Camera camera_looking_down(const glm::dvec3& at, double height, int w, int h) {
  Camera cam;
  cam.eye = at + glm::dvec3(0.0, -0.3, height);
  cam.look_at = at;
  cam.up = {0, 1, 0};
  cam.fov_deg = 40;
  cam.width = w;
  cam.height = h;
  return cam;
}

TEST(CameraModel, RasterInvertsCameraRaysAndPixelDensityIsTheProjectedArea) {
  const Camera cam = camera_looking_down({0.4, 0.0, 0.0}, 4.0, 64, 48);
  const CameraModel model(cam);
  for (const glm::dvec2 p :
       {glm::dvec2(0.5, 0.5), glm::dvec2(31.2, 20.7), glm::dvec2(63.9, 47.1)}) {
    const Ray r = camera_ray(cam, p.x, p.y);
    const std::optional<glm::dvec2> back = model.raster(r.origin + 3.7 * r.dir);
    ASSERT_TRUE(back);
    EXPECT_NEAR(back->x, p.x, 1e-9);
    EXPECT_NEAR(back->y, p.y, 1e-9);
  }
  EXPECT_FALSE(model.raster(2.0 * cam.eye - cam.look_at));  // behind the camera
  EXPECT_FALSE(model.raster({40.0, 0.0, -10.0}));           // outside the image
  // A small square on a tilted plane, projected: its image area over its area.
  const glm::dvec3 x(0.9, 0.3, 0.2), n = glm::normalize(glm::dvec3(0.3, -0.2, 1.0));
  const glm::dvec3 a = glm::normalize(glm::cross(n, glm::dvec3(1, 0, 0))), b = glm::cross(n, a);
  const double h = 1e-4;
  const glm::dvec2 p0 = *model.raster(x), pa = *model.raster(x + h * a),
                   pb = *model.raster(x + h * b);
  const double image_area = std::abs((pa - p0).x * (pb - p0).y - (pa - p0).y * (pb - p0).x);
  const double cos_x = glm::dot(n, glm::normalize(cam.eye - x));
  EXPECT_NEAR(model.pixel_density(x, cos_x), image_area / (h * h), 1e-3 * image_area / (h * h));
}

TEST(CasterDirections, DensityIntegratesToOneAndMatchesItsSamples) {
  World w;
  const auto mirror = w.add_material({Material::Kind::kMirror, glm::dvec3(1.0), 1.0, "m"});
  w.add(AnalyticShape::sphere({0, 0, 0}, 1.0), mirror, "a");
  w.add(AnalyticShape::sphere({1.2, 0.5, 0}, 0.7), mirror, "b");  // overlapping cones
  w.add(AnalyticShape::sphere({-3, 4, 1}, 0.3), mirror, "c");
  w.commit();
  const RenderScene scene(w, TraceOptions{});
  const CasterDirections dirs(scene);
  Rng rng(7);
  for (const glm::dvec3 y : {glm::dvec3(0, 0, 5), glm::dvec3(0.2, 0.1, 0.3)}) {  // outside, inside
    // E over uniform directions of 4 pi pdf = 1.
    double sum = 0.0;
    const int n = 400000;
    for (int i = 0; i < n; ++i) {
      const double u1 = rng.uniform(), u2 = rng.uniform();
      const double z = 1.0 - 2.0 * u1, phi = 2.0 * kPi * u2, r = std::sqrt(1.0 - z * z);
      sum += 4.0 * kPi * dirs.pdf(y, {r * std::cos(phi), r * std::sin(phi), z});
    }
    EXPECT_NEAR(sum / n, 1.0, 0.01);
    for (int i = 0; i < 100; ++i) {
      const double u0 = rng.uniform();
      const double u1 = rng.uniform();
      const CasterDirections::Sample s = dirs.sample(y, u0, {u1, rng.uniform()});
      EXPECT_NEAR(glm::length(s.dir), 1.0, 1e-12);
      EXPECT_GT(s.pdf, 0.0);
      EXPECT_DOUBLE_EQ(s.pdf, dirs.pdf(y, s.dir));
    }
  }
}

// Diffuse floor z = 0 (albedo 0.5), a mirror wall x = 2 facing -x (tint 0.9, 0.8, 0.7), a point
// light at (1, 0, 1): the caustic on the floor is the light's mirror image at (3, 0, 1),
// E = T I cos / d^2. The camera looks down at the floor beside the wall.
TEST(LightTracer, PointLightsMirrorImageOnTheFloorMatchesTheClosedForm) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "floor"});
  const auto mirror =
      w.add_material({Material::Kind::kMirror, glm::dvec3(0.9, 0.8, 0.7), 1.0, "mirror"});
  w.add(AnalyticShape::quad({-5, -5, 0}, {10, 0, 0}, {0, 10, 0}), floor, "floor");
  w.add(AnalyticShape::quad({2, -5, 0}, {0, 0, 5}, {0, 10, 0}), mirror, "mirror");
  Light l;
  l.kind = Light::Kind::kPoint;
  l.position = {1, 0, 1};
  l.emission = glm::dvec3(10.0);
  w.add_light(l);
  w.commit();
  const Camera cam = camera_looking_down({0.5, 0.0, 0.0}, 3.0, 16, 12);
  RenderOptions o;
  o.max_events = 1;
  const RenderScene scene(w, o.solve.trace);
  const CameraModel model(cam);
  const std::uint64_t photons = 4'000'000;
  const LightTracer lt(scene, model, o, {photons}, everywhere(cam, 1));
  LightFilm film;
  RenderStats stats;
  lt.trace(film, stats);
  EXPECT_EQ(stats.light_photons, photons);
  EXPECT_GT(stats.light_splats, photons / 40);
  int checked = 0;
  double sum = 0.0, sum_expected = 0.0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const Ray r = camera_ray(cam, x + 0.5, y + 0.5);
      const double t = -r.origin.z / r.dir.z;
      const glm::dvec3 p = r.origin + t * r.dir;
      if (!(p.x < 1.9)) continue;
      const glm::dvec3 d = glm::dvec3(3, 0, 1) - p;
      const double e = 10.0 * d.z / std::pow(glm::length(d), 3.0);
      const glm::dvec3 expected = 0.5 / kPi * e * glm::dvec3(0.9, 0.8, 0.7);
      const glm::dvec3 got = film.pixels[std::size_t(y) * cam.width + x];
      // About 800 photons per pixel: 5 % noise; 4 sigma.
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], expected[c], 0.2 * expected[c]);
      sum += got.x;
      sum_expected += expected.x;
      ++checked;
    }
  EXPECT_GT(checked, 100);
  EXPECT_NEAR(sum, sum_expected, 0.015 * sum_expected);
}

// The glass ball over the floor under a sphere light; blocker: a second, dim light in the
// focused beam; inside: the light (radius 0.3) at the ball's centre instead, in the glass.
World ball_under_sphere_light(Camera& cam, bool blocker, bool inside = false) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto glass =
      w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0, 0.9, 0.8), 1.5, "glass"});
  w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}), floor, "floor");
  w.add(AnalyticShape::sphere({0, 0, 1.2}, 1.0), glass, "ball");
  Light l;
  l.kind = Light::Kind::kSphere;
  l.position = {0.3, 0.2, 4.5};
  l.radius = 0.6;
  l.emission = glm::dvec3(8.0);
  if (inside) {
    l.position = {0, 0, 1.2};
    l.radius = 0.3;
    l.emission = glm::dvec3(4.0);
  }
  w.add_light(l);
  if (blocker) {  // a dim light in the focused beam: chains through it end there
    l.position = {0.05, 0.05, 0.12};
    l.radius = 0.1;
    l.emission = glm::dvec3(0.5);
    w.add_light(l);
  }
  w.commit();
  cam.eye = {0, -4.5, 3.5};
  cam.look_at = {0, 0, 0.3};
  cam.up = {0, 0, 1};
  cam.fov_deg = 40;
  cam.width = 32;
  cam.height = 24;
  return w;
}

// The floor the camera sees directly: path tracing alone against path tracing with light
// tracing carrying those pixels' caustics. Both unbiased, so their means agree within their
// noise (estimated from four seeds each); counted twice the caustic would double. With the light
// inside the glass, the camera side's radiance scaling at one refraction (docs/method.md 1.7)
// must meet the photons' power, which takes none: without it, 2.25x.
TEST(LightTracer, AgreesWithPathTracingWhereTheCameraSeesTheFloor) {
  for (const int setup : {0, 1, 2}) {
    const bool blocker = setup == 1, inside = setup == 2;
    SCOPED_TRACE(inside ? "light inside the glass" : blocker ? "blocker" : "plain");
    Camera cam;
    const World w = ball_under_sphere_light(cam, blocker, inside);
    std::vector<std::uint8_t> mask(std::size_t(cam.width) * cam.height, 0);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const auto h = w.scene().intersect(camera_ray(cam, x + 0.5, y + 0.5));
        mask[std::size_t(y) * cam.width + x] = h && h->object_id == 0 ? 1 : 0;
      }
    const auto floor_mean = [&](const Image& im) {
      double s = 0.0;
      int n = 0;
      for (std::size_t i = 0; i < im.pixels.size(); ++i)
        if (mask[i]) s += im.pixels[i].x + im.pixels[i].y + im.pixels[i].z, ++n;
      return s / n;
    };
    // Path tracing alone; light tracing on the floor (path tracing elsewhere); the default (the
    // planner's choice per tile between light tracing and mis). Four seeds per technique: their
    // scatter estimates each mean's standard error.
    constexpr int kSeeds = 4;
    double mean[3] = {0.0, 0.0, 0.0}, var[3] = {0.0, 0.0, 0.0};
    for (int t = 0; t < 3; ++t) {
      double m[kSeeds];
      for (int seed = 0; seed < kSeeds; ++seed) {
        RenderOptions o;
        o.caustics = t < 2 ? CausticMethod::kPathTrace : CausticMethod::kMis;
        o.light_paths = t == 0 ? 0.0 : t == 1 ? 64.0 : RenderOptions::kAutoLightPaths;
        o.samples = t == 0 ? (inside ? 256 : 1024) : 4;
        o.seed = 100 + 10 * std::uint64_t(t) + std::uint64_t(seed);
        m[seed] = floor_mean(render(w, cam, o));
        mean[t] += m[seed] / kSeeds;
      }
      for (const double v : m) var[t] += (v - mean[t]) * (v - mean[t]) / (kSeeds - 1);
    }
    const double pt = mean[0];
    for (int t = 1; t < 3; ++t) {
      const double sigma = std::sqrt(var[0] / kSeeds + var[t] / kSeeds);
      EXPECT_NEAR(mean[t], pt, 4.0 * sigma + 0.003 * pt) << t << ": " << pt << " " << mean[t];
    }
    const double sigma = std::sqrt(var[0] / kSeeds + var[1] / kSeeds);
    RenderOptions o;
    // Without the caustic the floor is darker by far more than that noise.
    o.caustics = CausticMethod::kNone;
    o.samples = 64;
    const double none = floor_mean(render(w, cam, o));
    EXPECT_GT(pt - none, 20.0 * sigma + 0.02 * pt);
  }
}

TEST(LightTracer, TheFilmDoesNotDependOnTheThreadCount) {
  Camera cam;
  const World w = ball_under_sphere_light(cam, true);
  RenderOptions o;
  const RenderScene scene(w, o.solve.trace);
  const CameraModel model(cam);
  const LightTracer lt(scene, model, o, {300'000, 100'000}, everywhere(cam, 2));
  LightFilm one, two;
  RenderStats s1, s2;
  {
    ThreadLimit limit(1);
    lt.trace(one, s1);
  }
  {
    ThreadLimit limit(2);
    lt.trace(two, s2);
  }
  EXPECT_EQ(one.pixels, two.pixels);
  EXPECT_EQ(s1.light_splats, s2.light_splats);
  EXPECT_GT(s1.light_splats, 1000u);
}

}  // namespace
}  // namespace speclink
