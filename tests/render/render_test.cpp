// Whole renders through render(): determinism over thread counts and no NaN, the glass ball's
// shadow lit by connections, the caustic guide's skipped searches, diffuse bounces, stratified
// samples against independent ones, the camera split, the camera's centre ray, and the options'
// ranges.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "render/integrator_scenes.h"
#include "speclink/core/parallel.h"
#include "speclink/geometry/splat_cloud.h"
#include "speclink/render/integrator.h"
#include "speclink/render/planner.h"

namespace speclink {
namespace {

constexpr double kPi = std::numbers::pi;

Light point_light(const glm::dvec3& p, double intensity) {
  Light l;
  l.kind = Light::Kind::kPoint;
  l.position = p;
  l.emission = glm::dvec3(intensity);
  return l;
}

World glass_ball_scene_with_camera(Camera& cam) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}), floor, "floor");
  w.add(AnalyticShape::sphere({0, 0, 1.2}, 1.0), glass, "ball");
  w.add_light(point_light({0.3, 0.2, 5.0}, 50.0));
  w.commit();
  cam.eye = {0, -6, 4};
  cam.look_at = {0, 0, 0.6};
  cam.up = {0, 0, 1};
  cam.fov_deg = 40;
  cam.width = 24;
  cam.height = 16;
  return w;
}

TEST(Render, SameImageForAnyThreadCountAndNoNaN) {
  Camera cam;
  const World w = glass_ball_scene_with_camera(cam);
  RenderOptions o;
  o.samples = 2;
  o.connect_seeds = 4;
  // The default plan: light tracing or mis per tile of the floor seen directly, mis elsewhere.
  Image one, two;
  RenderStats s1, s2;
  {
    ThreadLimit limit(1);
    one = render(w, cam, o, &s1);
  }
  {
    ThreadLimit limit(2);
    two = render(w, cam, o, &s2);
  }
  ASSERT_EQ(one.pixels.size(), 24u * 16u);
  EXPECT_EQ(one.pixels, two.pixels);
  EXPECT_EQ(s1.camera_samples, 24u * 16u * 2u);
  EXPECT_EQ(s1.caustic_paths, s2.caustic_paths);
  EXPECT_GT(s1.caustic_paths, 0u);
  double sum = 0.0;
  for (const glm::vec3& p : one.pixels) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_TRUE(std::isfinite(p[c]));
      EXPECT_GE(p[c], 0.0f);
    }
    sum += p.x;
  }
  EXPECT_GT(sum, 0.0);
}

// Without caustics the floor under the ball is in the ball's shadow (glass blocks shadow
// rays); with connections the focused light appears there.
TEST(Render, ConnectionsLightTheShadowOfAGlassBall) {
  Camera cam;
  const World w = glass_ball_scene_with_camera(cam);
  cam.eye = {0.15, -0.1, 0.001};  // unused: rays are built below
  RenderOptions o;
  o.connect_seeds = 8;
  const glm::dvec3 x(0.15, -0.1, 0.0), n(0, 0, 1);
  for (const CausticMethod m : {CausticMethod::kNone, CausticMethod::kConnect}) {
    o.caustics = m;
    const Integrator integ(w, o);
    Rng rng(1);
    RenderStats stats;
    Integrator::Warm warm;
    // A ray straight down onto x from just above it (inside the ball's shadow).
    const Ray ray{
        x + glm::dvec3(0, 0, 0.1), {0, 0, -1}, 0.0, std::numeric_limits<double>::infinity()};
    const glm::dvec3 l = integ.radiance(ray, rng, warm, stats);
    if (m == CausticMethod::kNone)
      EXPECT_EQ(l, glm::dvec3(0.0));
    else
      EXPECT_GT(l.x, 0.0);
  }
}

// The photon guide skips the searches at points no caustic reaches, and loses (almost)
// nothing: the same caustic paths and the same image as searching everywhere.
TEST(Render, CausticGuideSkipsSearchesWithoutLosingCaustics) {
  Camera cam;
  const World w = glass_ball_scene_with_camera(cam);
  cam.width = 48;
  cam.height = 32;
  RenderOptions o;
  o.samples = 2;
  o.glass_reflection = false;  // the same chain kinds (refraction only) in both renders
  o.photon_seeds = 0;          // which the guide's photons would add to (finding more)
  o.light_paths = 0.0;         // the connections on every diffuse point
  RenderStats guided, everywhere;
  const Image a = render(w, cam, o, &guided);
  o.guide_photons = 0;
  const Image b = render(w, cam, o, &everywhere);
  EXPECT_GT(guided.guide_landed, 100000u);
  EXPECT_GT(guided.guide_cells, 0u);
  EXPECT_EQ(everywhere.caustic_skipped, 0u);
  // The same diffuse vertices; in this close-up of the ball a third of them is skipped (0.6 %
  // searched in the bundled scene's wider view).
  // Per diffuse vertex one search or skip per chain kind: the guide keeps only the kind its
  // photons showed (two refractions), of the two searched without it.
  EXPECT_EQ(guided.diffuse_vertices, everywhere.diffuse_vertices);
  EXPECT_EQ(guided.chain_kinds, 1u);
  EXPECT_EQ(everywhere.chain_kinds, 2u);
  EXPECT_EQ(guided.caustic_searches + guided.caustic_skipped, guided.diffuse_vertices);
  EXPECT_EQ(everywhere.caustic_searches, 2 * everywhere.diffuse_vertices);
  EXPECT_GT(guided.caustic_skipped, 0.3 * double(guided.diffuse_vertices));
  EXPECT_GT(everywhere.caustic_paths, 100u);
  // The few paths lost (faint, near-grazing chains where photons are sparse) carry no visible
  // energy.
  EXPECT_GE(double(guided.caustic_paths), 0.95 * double(everywhere.caustic_paths));
  EXPECT_LE(guided.caustic_paths, everywhere.caustic_paths);
  double sa = 0.0, sb = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) sa += a.pixels[i].x, sb += b.pixels[i].x;
  EXPECT_NEAR(sa, sb, 1e-3 * sb);
}

// Diffuse interreflection: a lone plane cannot light itself, so a bounce adds exactly nothing;
// a wall beside it adds light to the floor (and only adds).
TEST(Render, DiffuseBouncesAddOnlyInterreflectedLight) {
  Camera cam;
  cam.eye = {0, -4, 2};
  cam.look_at = {0, 0, 0};
  cam.up = {0, 0, 1};
  cam.width = 24;
  cam.height = 16;
  for (const bool wall : {false, true}) {
    SCOPED_TRACE(wall);
    World w;
    const auto d = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.7), 1.0, "d"});
    w.add(AnalyticShape::quad({-5, -5, 0}, {10, 0, 0}, {0, 10, 0}), d, "floor");
    if (wall) w.add(AnalyticShape::quad({-5, 1, 0}, {10, 0, 0}, {0, 0, 5}), d, "wall");
    w.add_light(point_light({0.5, -0.5, 2}, 20.0));
    w.commit();
    RenderOptions o;
    o.samples = 4;
    const Image direct = render(w, cam, o);
    o.diffuse_bounces = 1;
    const Image bounced = render(w, cam, o);
    double sd = 0.0, sb = 0.0;
    for (std::size_t i = 0; i < direct.pixels.size(); ++i) {
      ASSERT_GE(bounced.pixels[i].x, direct.pixels[i].x) << i;
      sd += direct.pixels[i].x;
      sb += bounced.pixels[i].x;
    }
    if (wall)
      EXPECT_GT(sb, 1.02 * sd);
    else
      EXPECT_EQ(sb, sd);
  }
}

// A diffuse ball's soft shadow under a large sphere light and a quad light, seen from above:
// images at 4 and 16 samples per pixel against a 1024-sample one. Stratified pixel samples
// (the default) have a markedly smaller error than independent ones at the same count, and
// the same mean.
TEST(Render, StratifiedSamplesCutTheNoiseOfSoftShadows) {
  World w;
  const auto chalk = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.7), 1.0, "chalk"});
  w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}), chalk, "floor");
  w.add(AnalyticShape::sphere({0, 0, 0.6}, 0.5), chalk, "ball");
  Light sphere;
  sphere.kind = Light::Kind::kSphere;
  sphere.position = {1.0, 0.5, 2.5};
  sphere.radius = 0.6;
  sphere.emission = glm::dvec3(3.0);
  w.add_light(sphere);
  Light quad;
  quad.kind = Light::Kind::kQuad;
  quad.position = {-2.0, -1.0, 2.0};
  quad.e1 = {0, 1.5, 0};
  quad.e2 = {1.0, 0, 0};  // cross(e1, e2) = -z: faces the floor
  quad.emission = glm::dvec3(2.0);
  w.add_light(quad);
  w.commit();
  Camera cam;
  cam.eye = {0, -0.5, 6};
  cam.look_at = {0, 0, 0};
  cam.up = {0, 1, 0};
  cam.fov_deg = 50;
  cam.width = 48;
  cam.height = 36;
  RenderOptions o;
  o.caustics = CausticMethod::kNone;
  o.samples = 1024;
  o.seed = 5;
  const Image ref = render(w, cam, o);
  double ref_sum = 0.0;
  for (const glm::vec3& p : ref.pixels) ref_sum += p.x;
  for (const int spp : {4, 16}) {
    SCOPED_TRACE(spp);
    double mae[2] = {0, 0}, sum[2] = {0, 0};
    for (const bool stratified : {true, false}) {
      o.samples = spp;
      o.stratified = stratified;
      o.seed = 6;
      const Image im = render(w, cam, o);
      for (std::size_t i = 0; i < im.pixels.size(); ++i) {
        mae[stratified] += std::abs(double(im.pixels[i].x) - double(ref.pixels[i].x));
        sum[stratified] += im.pixels[i].x;
      }
    }
    std::printf("soft shadows, %d spp: mean abs. error stratified %.4g, independent %.4g (%.2fx)\n",
                spp, mae[1] / ref_sum, mae[0] / ref_sum, mae[0] / mae[1]);
    EXPECT_LT(mae[1], 0.6 * mae[0]);
    EXPECT_NEAR(sum[1], ref_sum, 0.01 * ref_sum);
    EXPECT_NEAR(sum[0], ref_sum, 0.01 * ref_sum);
  }
}

// The camera split (RenderOptions::camera_split): K - 1 extra camera samples of direct light
// alone per sample. Without caustics they are more samples of the same: the noise of what is
// seen through the glass ball (its camera paths reach the floor, or miss it, at random through
// the ball's rim) falls about K-fold in variance. With caustics the image keeps its mean (the
// samples' caustics count over the samples, the direct light over all of them) and the extra
// samples search no connections. Against references of many more samples without the split.
TEST(Render, CameraSplitKeepsTheMeanAndCutsTheNoiseThroughGlass) {
  Camera cam;
  const World w = glass_ball_scene_with_camera(cam);
  // The pixels whose centre sees the ball.
  std::vector<std::uint8_t> ball(std::size_t(cam.width * cam.height), 0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const std::optional<HitRecord> h = w.scene().intersect(camera_ray(cam, x + 0.5, y + 0.5));
      ball[std::size_t(y * cam.width + x)] = h && w.material_of(*h).specular();
    }
  EXPECT_GE(std::count(ball.begin(), ball.end(), 1), 20);
  Image direct_ref;  // without caustics
  for (const bool caustics : {false, true}) {
    SCOPED_TRACE(caustics);
    RenderOptions o;
    if (!caustics) {
      o.caustics = CausticMethod::kNone;
      o.light_paths = 0.0;
    }
    o.samples = caustics ? 256 : 2048;
    o.camera_split = 1;
    o.seed = 3;
    const Image ref = render(w, cam, o);
    double ref_sum = 0.0;
    for (const glm::vec3& p : ref.pixels) ref_sum += p.x;
    if (!caustics) direct_ref = ref;
    // With caustics: the pixels whose light is mostly the caustic (the ball's shadow), which the
    // split must count over the samples alone, neither diluted nor counted twice.
    std::vector<std::uint8_t> caustic(ref.pixels.size(), 0);
    double ref_caustic = 0.0;
    if (caustics)
      for (std::size_t i = 0; i < ref.pixels.size(); ++i)
        if (double(ref.pixels[i].x) > 2.0 * double(direct_ref.pixels[i].x) + 0.05) {
          caustic[i] = 1;
          ref_caustic += ref.pixels[i].x;
        }
    double sq[2] = {0, 0}, sum[2] = {0, 0}, sum_caustic[2] = {0, 0};
    RenderStats stats[2];
    for (const int k : {0, 1}) {
      o.samples = 8;
      o.camera_split = k ? 8 : 1;
      o.seed = 4;
      const Image im = render(w, cam, o, &stats[k]);
      for (std::size_t i = 0; i < im.pixels.size(); ++i) {
        sum[k] += im.pixels[i].x;
        if (caustic[i]) sum_caustic[k] += im.pixels[i].x;
        const double d = double(im.pixels[i].x) - double(ref.pixels[i].x);
        if (ball[i]) sq[k] += d * d;
      }
    }
    if (caustics) {
      // There the samples are the same with and without the split (the extra ones add only
      // the shadow's direct light, none), and both near the reference (at 8 spp the focus is
      // noisy).
      EXPECT_GE(std::count(caustic.begin(), caustic.end(), 1), 4);
      EXPECT_NEAR(sum_caustic[1], sum_caustic[0], 0.01 * sum_caustic[0]);
      EXPECT_NEAR(sum_caustic[0], ref_caustic, 0.1 * ref_caustic);
      std::printf("caustic pixels: %.4g with the split, %.4g without, reference %.4g\n",
                  sum_caustic[1], sum_caustic[0], ref_caustic);
    }
    std::printf(
        "camera split 8 at 8 spp%s: squared error over the ball %.4g against %.4g (%.2fx)\n",
        caustics ? "" : ", no caustics", sq[1], sq[0], sq[0] / sq[1]);
    EXPECT_EQ(stats[1].camera_samples, stats[0].camera_samples);
    EXPECT_EQ(stats[1].split_samples, 7u * stats[1].camera_samples);
    EXPECT_EQ(stats[0].split_samples, 0u);
    EXPECT_EQ(stats[1].caustic_searches, stats[0].caustic_searches);
    EXPECT_NEAR(sum[1], ref_sum, 0.02 * ref_sum);
    EXPECT_NEAR(sum[0], ref_sum, 0.02 * ref_sum);
    if (!caustics) {
      EXPECT_LT(sq[1], 0.25 * sq[0]);
    }
  }
}

// The automatic split of the pixels that meet a mirror or glass point cloud first
// (RenderPlan::through, chosen by probes at four fixed points of each pixel and by a pilot of
// their own, none of the render's samples): a chrome splat ball under a small sphere light. Those
// pixels and the ones beside them take it (and only those: the same scene with an analytic ball,
// whose light images solve the highlight, has none), more where their pilot's samples vary, the
// image keeps its mean, and the noise over the ball falls against the same samples without a
// split.
World cloud_ball_scene(Camera& cam, bool cloud) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto chrome = w.add_material({Material::Kind::kMirror, glm::dvec3(0.9), 1.0, "chrome"});
  w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}), floor, "floor");
  const glm::dvec3 centre(0, 0, 1.2);
  if (cloud) {
    constexpr int kPoints = 20000;
    std::vector<glm::dvec3> p(kPoints), n(kPoints);
    for (int i = 0; i < kPoints; ++i) {  // a Fibonacci sphere
      const double z = 1.0 - 2.0 * (i + 0.5) / kPoints, r = std::sqrt(1.0 - z * z);
      const double phi = i * std::numbers::pi * (3.0 - std::sqrt(5.0));
      n[i] = {r * std::cos(phi), r * std::sin(phi), z};
      p[i] = centre + n[i];
    }
    w.add(SplatCloud::build(p, n, {}), chrome, "ball");
  } else {
    w.add(AnalyticShape::sphere(centre, 1.0), chrome, "ball");
  }
  Light l;
  l.kind = Light::Kind::kSphere;
  l.position = {-1.5, -2.0, 4.0};
  l.radius = 0.1;
  l.emission = glm::dvec3(400.0);
  w.add_light(l);
  w.commit();
  cam.eye = {0, -6, 3};
  cam.look_at = {0, 0, 1.0};
  cam.up = {0, 0, 1};
  cam.fov_deg = 30;
  cam.width = 32;
  cam.height = 24;
  return w;
}

TEST(Render, PixelsThatMeetAMirrorCloudFirstTakeTheirOwnSplit) {
  Camera cam;
  const World w = cloud_ball_scene(cam, true);
  std::uint64_t probed = 0;  // the pixels whose probes meet the ball first
  std::vector<std::uint8_t> ball(std::size_t(cam.width * cam.height), 0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      bool any = false;
      for (const glm::dvec2 at : {glm::dvec2(0.25, 0.25), glm::dvec2(0.75, 0.25),
                                  glm::dvec2(0.25, 0.75), glm::dvec2(0.75, 0.75)}) {
        const std::optional<HitRecord> h = w.scene().intersect(camera_ray(cam, x + at.x, y + at.y));
        any = any || (h && w.material_of(*h).specular());
      }
      probed += any;
      ball[std::size_t(y * cam.width + x)] = any;
    }
  ASSERT_GE(probed, 50u);
  RenderOptions o;
  o.samples = 512;
  o.camera_split = 1;
  o.seed = 3;
  const Image ref = render(w, cam, o);
  double ref_sum = 0.0;
  for (const glm::vec3& p : ref.pixels) ref_sum += p.x;
  double sq[2] = {0, 0}, sum[2] = {0, 0};
  RenderStats stats[2];
  RenderPlan plan;
  for (const int k : {0, 1}) {
    o.samples = 4;
    o.camera_split = k ? RenderOptions::kAutoSplit : 1;
    o.seed = 4;
    const Image im = render(w, cam, o, &stats[k], {}, k ? &plan : nullptr);
    for (std::size_t i = 0; i < im.pixels.size(); ++i) {
      sum[k] += im.pixels[i].x;
      const double d = double(im.pixels[i].x) - double(ref.pixels[i].x);
      if (ball[i]) sq[k] += d * d;
    }
  }
  std::printf(
      "through split %.3g (up to %d) at %llu pixels: squared error over the ball %.4g "
      "against %.4g\n",
      plan.through_split, plan.through_split_max, (unsigned long long)stats[1].through_split_pixels,
      sq[1], sq[0]);
  ASSERT_GT(plan.through_split, 1.0);
  ASSERT_EQ(plan.through.size(), ball.size());
  // The probed pixels and those beside them (the ball's silhouette), and no other.
  std::uint64_t beside = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      bool near = false;
      for (int v = std::max(0, y - 1); v <= std::min(cam.height - 1, y + 1); ++v)
        for (int u = std::max(0, x - 1); u <= std::min(cam.width - 1, x + 1); ++u)
          near = near || ball[std::size_t(v * cam.width + u)];
      const std::size_t i = std::size_t(y * cam.width + x);
      EXPECT_EQ(plan.through[i] > 0, near) << x << ", " << y;
      beside += near && !ball[i];
    }
  EXPECT_GT(beside, 0u);
  EXPECT_GT(stats[1].through_split_pixels, 0u);
  EXPECT_LE(stats[1].through_split_pixels, probed + beside);
  EXPECT_EQ(stats[0].through_split_pixels, 0u);
  // Each pixel's split follows its pilot's variance: the ball's pixels that reflect the lit
  // floor (its direct light varies with the point of the pixel and of the light) take more than
  // those that reflect the black sky three pixels and more away from them, where nothing varies.
  std::vector<std::uint8_t> lit(ball.size(), 0);
  for (std::size_t i = 0; i < ball.size(); ++i) lit[i] = ball[i] && ref.pixels[i].x > 0.05f;
  double k_lit = 0.0, n_lit = 0.0, k_dark = 0.0, n_dark = 0.0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const std::size_t i = std::size_t(y * cam.width + x);
      if (!ball[i]) continue;
      if (lit[i]) {
        k_lit += plan.through[i], n_lit += 1.0;
        continue;
      }
      bool near = ref.pixels[i].x != 0.0f;
      for (int dy = -3; dy <= 3; ++dy)
        for (int dx = -3; dx <= 3; ++dx) {
          const int u = x + dx, v = y + dy;
          near = near || (u >= 0 && v >= 0 && u < cam.width && v < cam.height &&
                          lit[std::size_t(v * cam.width + u)]);
        }
      if (!near) k_dark += plan.through[i], n_dark += 1.0;
    }
  std::printf("split %.3g at %g pixels that reflect the floor, %.3g at %g that reflect the sky\n",
              k_lit / n_lit, n_lit, k_dark / n_dark, n_dark);
  ASSERT_GE(n_lit, 20.0);
  ASSERT_GE(n_dark, 10.0);
  EXPECT_GT(k_lit / n_lit, 2.0 * k_dark / n_dark);
  EXPECT_NEAR(sum[1], ref_sum, 0.03 * ref_sum);
  EXPECT_NEAR(sum[0], ref_sum, 0.03 * ref_sum);
  EXPECT_LT(sq[1], 0.9 * sq[0]);
  // The analytic ball: its highlight is the light images', no pixel takes a split of its own.
  Camera cam2;
  const World analytic = cloud_ball_scene(cam2, false);
  RenderStats st;
  RenderPlan plan2;
  o.camera_split = RenderOptions::kAutoSplit;
  render(analytic, cam2, o, &st, {}, &plan2);
  EXPECT_EQ(plan2.through_split, 1.0);
  EXPECT_TRUE(plan2.through.empty());
  EXPECT_EQ(st.through_split_pixels, 0u);
}

// A sphere light seen directly (a chrome ball beside it): the pixels its outline crosses are lit
// by the share of their samples that land on it, which the plan's probes and the outline itself
// find (their own split, RenderPlan::through), while the pixels deep inside it, where nothing
// varies, take only the pilot's prior share; the image keeps its mean and the outline's error
// falls against the same samples without a split.
TEST(Render, PixelsOnALightsOutlineTakeTheirOwnSplit) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}), floor, "floor");
  // A chrome ball beside it: with a mirror or glass in the world the plan has its pilot.
  const auto chrome = w.add_material({Material::Kind::kMirror, glm::dvec3(0.9), 1.0, "chrome"});
  w.add(AnalyticShape::sphere({1.6, 0.5, 0.4}, 0.4), chrome, "ball");
  Light l;
  l.kind = Light::Kind::kSphere;
  l.position = {0.0, 0.0, 1.5};
  l.radius = 0.8;
  l.emission = glm::dvec3(50.0);
  w.add_light(l);
  w.commit();
  Camera cam;
  cam.eye = {0, -6, 2};
  cam.look_at = {0, 0, 1.2};
  cam.up = {0, 0, 1};
  cam.fov_deg = 30;
  cam.width = 64;
  cam.height = 48;
  // Each pixel's share of the light's disk, from 8 x 8 points of it.
  std::vector<double> cover(std::size_t(cam.width * cam.height), 0.0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      cover[std::size_t(y * cam.width + x)] = test::sphere_light_share(cam, l, x, y, 8);
  RenderOptions o;
  o.samples = 1024;
  o.camera_split = 1;
  o.seed = 3;
  const Image ref = render(w, cam, o);
  double sq[2] = {0, 0}, sum[2] = {0, 0}, ref_sum = 0.0;
  for (const glm::vec3& p : ref.pixels) ref_sum += p.x;
  RenderPlan plan;
  for (const int k : {0, 1}) {
    o.samples = 64;  // a render dear enough for the probes (a 20th of it)
    o.camera_split = k ? RenderOptions::kAutoSplit : 1;
    o.seed = 4;
    const Image im = render(w, cam, o, nullptr, {}, k ? &plan : nullptr);
    for (std::size_t i = 0; i < im.pixels.size(); ++i) {
      sum[k] += im.pixels[i].x;
      const double d = double(im.pixels[i].x) - double(ref.pixels[i].x);
      if (cover[i] > 0.0 && cover[i] < 1.0) sq[k] += d * d;
    }
  }
  ASSERT_EQ(plan.through.size(), cover.size());
  double k_edge = 0.0, n_edge = 0.0, k_inside = 0.0, n_inside = 0.0;
  for (std::size_t i = 0; i < cover.size(); ++i) {
    if (cover[i] > 0.05 && cover[i] < 0.95) {
      EXPECT_GT(plan.through[i], 0) << i;
      k_edge += plan.through[i], n_edge += 1.0;
    }
    // Whole within the disk, and so are the pixels three and fewer away (the pilot's window).
    const int x = int(i % std::size_t(cam.width)), y = int(i / std::size_t(cam.width));
    bool inside = true;
    for (int v = y - 3; v <= y + 3; ++v)
      for (int u = x - 3; u <= x + 3; ++u)
        inside = inside && u >= 0 && v >= 0 && u < cam.width && v < cam.height &&
                 cover[std::size_t(v * cam.width + u)] == 1.0;
    if (inside) k_inside += plan.through[i], n_inside += 1.0;
  }
  std::printf(
      "outline: %g pixels at K %.3g on average, %g inside at %.3g; squared error %.4g against "
      "%.4g without the split\n",
      n_edge, k_edge / n_edge, n_inside, k_inside / n_inside, sq[1], sq[0]);
  ASSERT_GE(n_edge, 8.0);
  ASSERT_GE(n_inside, 4.0);
  EXPECT_GT(k_edge / n_edge, 4.0);
  EXPECT_LT(k_inside / n_inside, k_edge / n_edge / 3.0);
  EXPECT_NEAR(sum[1], ref_sum, 0.03 * ref_sum);
  EXPECT_LT(sq[1], 0.5 * sq[0]);
}

TEST(Render, CameraRayThroughTheImageCentreIsTheViewDirection) {
  Camera cam;
  cam.eye = {1, 2, 3};
  cam.look_at = {4, 6, 3};
  cam.up = {0, 0, 1};
  cam.width = 64;
  cam.height = 32;
  cam.fov_deg = 60;
  const Ray centre = camera_ray(cam, 32, 16);
  EXPECT_LT(glm::length(centre.dir - glm::dvec3(0.6, 0.8, 0)), 1e-12);
  // The top edge is fov / 2 above it, and up is up.
  const Ray top = camera_ray(cam, 32, 0);
  EXPECT_NEAR(std::acos(glm::dot(top.dir, centre.dir)), kPi / 6, 1e-12);
  EXPECT_GT(top.dir.z, 0.0);
  const Ray right = camera_ray(cam, 64, 16);
  EXPECT_GT(glm::dot(right.dir, glm::dvec3(0.8, -0.6, 0)), 0.0);
}

TEST(Render, OptionsOutOfRangeAreRejected) {
  Camera cam;
  const World w = glass_ball_scene_with_camera(cam);
  RenderOptions o;
  o.samples = 0;
  EXPECT_THROW(Integrator(w, o), std::invalid_argument);
  o = RenderOptions{};
  o.max_events = 0;
  EXPECT_THROW(Integrator(w, o), std::invalid_argument);
  o = RenderOptions{};
  o.connect_seeds = -1;
  EXPECT_THROW(Integrator(w, o), std::invalid_argument);
  o = RenderOptions{};
  o.fresnel_seeds = -1;
  EXPECT_THROW(Integrator(w, o), std::invalid_argument);
  for (const int split : {-1, RenderOptions::kMaxSplit + 1}) {
    o = RenderOptions{};
    o.camera_split = split;
    EXPECT_THROW(Integrator(w, o), std::invalid_argument) << split;
  }
}

}  // namespace
}  // namespace speclink
