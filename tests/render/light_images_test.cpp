// The lights seen through mirrors and glass (render/light_images.h): a point light's image in a
// flat mirror against its closed form (a virtual point light), a point light inside a glass ball
// against its closed form, and sphere lights seen in a
// mirror ball and through a glass ball against the camera paths alone (both unbiased, so their
// means agree; the light images' noise is far lower), independent of the thread count; and the
// second-order image beside a grazing reflection in the bundled mirror torus.
#include "speclink/render/light_images.h"

#include <cmath>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "render/integrator_scenes.h"
#include "speclink/core/parallel.h"
#include "speclink/render/integrator.h"
#include "speclink/scene/scene_file.h"
#include "test_paths.h"

namespace speclink {
namespace {

Camera front_camera(int w, int h) {
  Camera cam;
  cam.eye = {0, -5, 0};
  cam.look_at = {0, 0, 0};
  cam.up = {0, 0, 1};
  cam.fov_deg = 30;
  cam.width = w;
  cam.height = h;
  return cam;
}

// A flat mirror (tint 0.9) facing the camera, a point light between them: its image is the
// light mirrored in the plane, seen at distance d with irradiance 0.9 I / d^2, all in the pixel
// it projects to: 0.9 I ppsr / d^2 there (ppsr: the pixels per steradian in that direction).
TEST(LightImages, APointLightsImageInAFlatMirrorIsTheMirroredLight) {
  World w;
  const auto mirror = w.add_material({Material::Kind::kMirror, glm::dvec3(0.9), 1.0, "mirror"});
  w.add(AnalyticShape::quad({-3, 1, -3}, {0, 0, 6}, {6, 0, 0}), mirror, "mirror");
  Light l;
  l.kind = Light::Kind::kPoint;
  l.position = {0.4, -2.0, 0.3};
  l.emission = glm::dvec3(7.0);
  w.add_light(l);
  w.commit();
  const Camera cam = front_camera(40, 30);
  RenderOptions o;
  const RenderScene scene(w, o.solve.trace);
  const CameraModel model(cam);
  const LightImages images(scene, model, o);
  ASSERT_EQ(images.families(), 1u);
  EXPECT_EQ(images.samples(0), 1u);
  ASSERT_EQ(images.blocks(), 1u);
  std::vector<LightSplat> splats;
  RenderStats stats;
  images.trace_block(0, splats, stats);
  ASSERT_EQ(splats.size(), 1u);
  const glm::dvec3 image = {0.4, 4.0, 0.3};  // mirrored in y = 1
  const std::optional<glm::dvec2> px = model.raster(image);
  ASSERT_TRUE(px);
  EXPECT_EQ(splats[0].pixel, std::uint32_t(int(px->y) * cam.width + int(px->x)));
  const glm::dvec3 to = image - cam.eye;
  const double expected =
      0.9 * 7.0 * model.pixel_density(cam.eye + glm::normalize(to), 1.0) / glm::dot(to, to);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(splats[0].value[c], expected, 1e-9 * expected);
  // The whole render: that pixel gets it (nothing else sees the light).
  const Image im = render(w, cam, o);
  EXPECT_NEAR(im.at(int(px->x), int(px->y)).x, expected, 1e-5 * expected);
}

// A sphere light seen in a mirror ball (one reflection) or through a glass ball (refracted, and
// reflected off it), nothing else in the scene: the image's sum over the pixels, by the camera
// paths alone (light_image_samples 0) at many samples and by the default at few.
World ball_and_light(bool glass) {
  World w;
  const auto m = glass
                     ? w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"})
                     : w.add_material({Material::Kind::kMirror, glm::dvec3(0.8), 1.0, "mirror"});
  w.add(AnalyticShape::sphere({0, 0, 0}, 1.0), m, "ball");
  Light l;
  l.kind = Light::Kind::kSphere;
  l.position = glass ? glm::dvec3(0.6, 5.0, 0.4) : glm::dvec3(1.6, -3.0, 1.4);
  l.radius = 0.5;
  l.emission = glm::dvec3(10.0);
  w.add_light(l);
  w.commit();
  return w;
}

double image_sum(const Image& im) {
  double s = 0.0;
  for (const glm::vec3& p : im.pixels) s += double(p.x);
  return s;
}

// A point light at the centre of a glass ball, seen from outside: its rays leave radially,
// unbent, so the eye at distance D gets T I / D^2 (T = 0.96 at normal incidence; glass
// reflection off), all in the pixel the centre projects to. The chain from the eye ends inside
// the glass, a kind by which no eye path leaves the casters: searched because the light lies
// inside glass.
TEST(LightImages, APointLightInsideGlassIsSeenThroughIt) {
  World w;
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::sphere({0, 0, 0}, 1.0), glass, "ball");
  const Light l = test::point_light({0.0, 0.0, 0.0}, 7.0);
  w.add_light(l);
  w.commit();
  const Camera cam = front_camera(41, 31);
  RenderOptions o;
  o.glass_reflection = false;
  const RenderScene scene(w, o.solve.trace);
  const CameraModel model(cam);
  const LightImages images(scene, model, o);
  ASSERT_EQ(images.families(), 1u);
  const Image im = render(w, cam, o);
  const glm::dvec3 to = l.position - cam.eye;
  const double expected =
      0.96 * 7.0 * model.pixel_density(cam.eye + glm::normalize(to), 1.0) / glm::dot(to, to);
  EXPECT_NEAR(image_sum(im), expected, 1e-6 * expected);
  const std::optional<glm::dvec2> px = model.raster(l.position);
  ASSERT_TRUE(px);
  EXPECT_NEAR(im.at(int(px->x), int(px->y)).x, expected, 1e-6 * expected);
}

TEST(LightImages, SphereLightsInAndThroughBallsAgreeWithTheCameraPathsAlone) {
  const Camera cam = front_camera(24, 18);
  for (const bool glass : {false, true}) {
    SCOPED_TRACE(glass ? "glass" : "mirror");
    const World w = ball_and_light(glass);
    constexpr int kSeeds = 4;
    // 0: the camera paths alone, many samples; 1: the same, few; 2: the default, few.
    double mean[3] = {0, 0, 0}, var[3] = {0, 0, 0};
    for (int t = 0; t < 3; ++t) {
      double v[kSeeds];
      for (int seed = 0; seed < kSeeds; ++seed) {
        RenderOptions o;
        o.light_image_samples = t < 2 ? 0 : 256;
        o.samples = t == 0 ? 2048 : 16;
        o.seed = 7 + std::uint64_t(seed);
        RenderStats stats;
        v[seed] = image_sum(render(w, cam, o, &stats));
        if (t == 2) {
          EXPECT_GT(stats.light_image_families, 0u);
          EXPECT_GT(stats.light_image_splats, 1000u);
        } else {
          EXPECT_EQ(stats.light_image_splats, 0u);
        }
        mean[t] += v[seed] / kSeeds;
      }
      for (const double x : v) var[t] += (x - mean[t]) * (x - mean[t]) / (kSeeds - 1);
    }
    ASSERT_GT(mean[0], 0.1);
    const double sigma = std::sqrt(var[0] / kSeeds + var[2] / kSeeds);
    EXPECT_NEAR(mean[2], mean[0], 4.0 * sigma + 0.005 * mean[0]) << mean[0] << " " << mean[2];
    // At the same samples per pixel the camera paths alone scatter far more (through the
    // glass ball the light's image is magnified and the camera paths keep a larger share).
    EXPECT_LT(std::sqrt(var[2]), (glass ? 0.5 : 0.25) * std::sqrt(var[1]))
        << var[1] << " " << var[2];
  }
}

// The bundled mirror torus at 160 x 120: its small light's image after one reflection is a
// streak in column 97 (rows 44-45), where the reflection grazes the tube, and the image after two
// reflections lies right below it, in pixel (97, 46), under 1 % of that pixel's area. The
// random paths from the eye seed no search into it (the camera paths alone found it once in
// 64 samples a pixel, at 300x the pixel's mean), so the search seeds a ring around every smooth
// family for the next order's kind.
TEST(LightImages, TheNextOrdersImageBesideAGrazingReflectionIsFound) {
  const LoadedScene s = load_scene(test::data_dir() / "scenes" / "torus-mirror.json");
  Camera cam = *s.world.camera();
  cam.width = 160;
  cam.height = 120;
  RenderOptions o;
  o.samples = 4;
  const RenderScene scene(s.world, o.solve.trace);
  const CameraModel model(cam);
  double sums[2][2] = {};  // per thread count: the pixel below the streak, the streak
  std::size_t families[2] = {};
  for (const int threads : {1, 2}) {
    ThreadLimit limit(threads);
    const LightImages images(scene, model, o);
    families[threads - 1] = images.families();
    RenderStats stats;
    for (std::size_t b = 0; b < images.blocks(); ++b) {
      std::vector<LightSplat> splats;
      images.trace_block(b, splats, stats);
      for (const LightSplat& sp : splats) {
        if (sp.pixel == 46u * 160u + 97u) sums[threads - 1][0] += sp.value.x;
        if (sp.pixel == 45u * 160u + 97u) sums[threads - 1][1] += sp.value.x;
      }
    }
  }
  EXPECT_GE(families[0], 7u);
  EXPECT_GT(sums[0][1], 0.0);
  // About 6 of the pixel's 8.9 (path tracing, 8192 samples); the rest is chains that meet the
  // light after three or more reflections, the camera's.
  EXPECT_GT(sums[0][0], 2.0) << sums[0][1];
  // The rounds' searches run in parallel with the merge: the same families for any thread count.
  EXPECT_EQ(families[0], families[1]);
  EXPECT_EQ(sums[0][0], sums[1][0]);
  EXPECT_EQ(sums[0][1], sums[1][1]);
}

TEST(LightImages, TheImageDoesNotDependOnTheThreadCount) {
  const Camera cam = front_camera(24, 18);
  const World w = ball_and_light(true);
  RenderOptions o;
  o.samples = 4;
  Image one, two;
  {
    ThreadLimit limit(1);
    one = render(w, cam, o);
  }
  {
    ThreadLimit limit(2);
    two = render(w, cam, o);
  }
  EXPECT_EQ(one.pixels, two.pixels);
}

TEST(LightImages, OptionsOutOfRangeAreRefused) {
  RenderOptions o;
  o.light_image_samples = -1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.light_image_samples = 65537;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.light_image_samples = 0;
  EXPECT_NO_THROW(o.validate());
}

}  // namespace
}  // namespace speclink
