// The planner (render/planner.h): which technique carries each light's caustics per tile, and
// how many photons, from a pilot; where more camera samples pay (the camera split); fixed and
// off settings; a plan is the same for any thread count.
#include "speclink/render/planner.h"

#include <cstdio>
#include <memory>
#include <optional>

#include <gtest/gtest.h>

#include "speclink/core/parallel.h"
#include "speclink/geometry/normal_map.h"

namespace speclink {
namespace {

// A glass ball 1.2 above a diffuse floor under a point light, seen from low at the side (the
// bundled glass-ball-caustic.json at 64 x 48): its focused caustic fills the shadow, and the
// faint light it reflects off its top spreads thinly over the rest of the floor.
World ball_world(Camera& cam) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::quad({-5, -5, 0}, {10, 0, 0}, {0, 10, 0}), floor, "floor");
  w.add(AnalyticShape::sphere({0, 0, 2.2}, 1.0), glass, "ball");
  Light l;
  l.kind = Light::Kind::kPoint;
  l.position = {0.3, 0.2, 5.0};
  l.emission = glm::dvec3(50.0);
  w.add_light(l);
  w.commit();
  cam.eye = {0, -5, 1.5};
  cam.look_at = {0, 0, 0.4};
  cam.up = {0, 0, 1};
  cam.fov_deg = 45;
  cam.width = 64;
  cam.height = 48;
  return w;
}

// The pixel where the camera sees point p, if it is in the image.
std::optional<glm::ivec2> pixel_of(const Camera& cam, const glm::dvec3& p) {
  const std::optional<glm::dvec2> r = CameraModel(cam).raster(p);
  if (!r) return std::nullopt;
  return glm::ivec2(int(r->x), int(r->y));
}

TEST(Planner, LightTracingTakesTheFocusedCausticOfAGlassBall) {
  Camera cam;
  const World w = ball_world(cam);
  RenderOptions o;
  o.samples = 4;
  const Integrator integ(w, o);
  const CameraModel model(cam);
  const RenderPlan plan = plan_render(integ, model, integ.options());
  ASSERT_TRUE(plan.piloted);
  ASSERT_EQ(plan.lights.size(), 1u);
  const LightPlan& lp = plan.lights[0];
  EXPECT_GT(lp.photons, 0u);
  EXPECT_EQ(lp.photons, plan.photons[0]);
  EXPECT_NEAR(double(lp.photons), lp.photons_per_sample * 4 * 64 * 48, 1.0);
  EXPECT_GE(lp.photons_per_sample, 1.0);
  EXPECT_LE(lp.photons_per_sample, 64.0);
  // The shadow's centre, where the light the ball focuses lands (the line from the light through
  // the ball's centre meets the floor there): light tracing.
  const glm::dvec3 light(0.3, 0.2, 5.0), centre(0.0, 0.0, 2.2);
  const glm::dvec3 shadow = light + (light.z / (light.z - centre.z)) * (centre - light);
  const std::optional<glm::ivec2> focus = pixel_of(cam, shadow);
  ASSERT_TRUE(focus);
  EXPECT_TRUE(plan.coverage.covers(0, focus->x, focus->y));
  EXPECT_GT(lp.tiles_traced, lp.tiles_camera);
}

// A point light's mirror image on a floor, seen through a narrow camera: the photons that land
// on the floor spread over metres, a handful in view, while a connection finds the one
// reflection at every pixel exactly. The camera side takes the tiles.
TEST(Planner, TheConnectionsTakeACausticWhosePhotonsLandMostlyOutOfView) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "floor"});
  const auto mirror = w.add_material({Material::Kind::kMirror, glm::dvec3(0.9), 1.0, "mirror"});
  w.add(AnalyticShape::quad({-20, -20, 0}, {40, 0, 0}, {0, 40, 0}), floor, "floor");
  w.add(AnalyticShape::quad({2, -10, 0}, {0, 0, 10}, {0, 20, 0}), mirror, "mirror");
  Light l;
  l.kind = Light::Kind::kPoint;
  l.position = {1, 0, 1};
  l.emission = glm::dvec3(10.0);
  w.add_light(l);
  w.commit();
  Camera cam;
  cam.eye = {0.5, -0.2, 3.0};
  cam.look_at = {0.5, 0.0, 0.0};
  cam.up = {0, 1, 0};
  cam.fov_deg = 4;
  cam.width = 32;
  cam.height = 24;
  RenderOptions o;
  o.samples = 4;
  o.max_events = 1;
  const Integrator integ(w, o);
  const RenderPlan plan = plan_render(integ, CameraModel(cam), integ.options());
  ASSERT_TRUE(plan.piloted);
  const LightPlan& lp = plan.lights[0];
  EXPECT_GT(lp.tiles_camera, lp.tiles_traced);
  EXPECT_FALSE(plan.coverage.covers(0, 16, 12));
}

TEST(Planner, FixedAndOffSettingsNeedNoPilot) {
  Camera cam;
  const World w = ball_world(cam);
  RenderOptions o;
  o.samples = 2;
  o.light_paths = 3.0;
  {
    const Integrator integ(w, o);
    const RenderPlan plan = plan_render(integ, CameraModel(cam), integ.options());
    EXPECT_FALSE(plan.piloted);
    EXPECT_EQ(plan.photons[0], std::uint64_t(3 * 2 * 64 * 48));
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) EXPECT_TRUE(plan.coverage.covers(0, x, y));
  }
  o.light_paths = 0.0;
  {
    const Integrator integ(w, o);
    const RenderPlan plan = plan_render(integ, CameraModel(cam), integ.options());
    EXPECT_EQ(plan.photons[0], 0u);
    EXPECT_FALSE(plan.coverage.any(0));
    EXPECT_TRUE(plan.split.empty());  // no pilot: no camera split
  }
}

// Nothing of the caustic is seen directly: the floor is seen only through a mirror (the camera
// looks at a mirror wall, its view of the floor blocked by a diffuse screen). Light tracing has
// no pixel to splat into, and the plan gives it no photon.
TEST(Planner, ACausticSeenOnlyThroughAMirrorGetsNoPhotons) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto mirror = w.add_material({Material::Kind::kMirror, glm::dvec3(0.9), 1.0, "mirror"});
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::quad({-5, -5, 0}, {10, 0, 0}, {0, 10, 0}), floor, "floor");
  w.add(AnalyticShape::sphere({0, 0, 1.2}, 0.8), glass, "ball");
  w.add(AnalyticShape::quad({-3, 3, 0}, {0, 0, 4}, {6, 0, 0}), mirror, "mirror");
  Light l;
  l.kind = Light::Kind::kPoint;
  l.position = {0.3, 0.2, 4.0};
  l.emission = glm::dvec3(20.0);
  w.add_light(l);
  w.commit();
  Camera cam;
  cam.eye = {0, -1, 3.0};  // just above the ball, looking at the mirror only
  cam.look_at = {0, 3, 2.2};
  cam.up = {0, 0, 1};
  cam.fov_deg = 20;
  cam.width = 32;
  cam.height = 24;
  RenderOptions o;
  o.samples = 2;
  const Integrator integ(w, o);
  const RenderPlan plan = plan_render(integ, CameraModel(cam), integ.options());
  EXPECT_TRUE(plan.piloted);
  EXPECT_EQ(plan.photons[0], 0u);
  EXPECT_FALSE(plan.coverage.any(0));
}

// The camera pass's pilot is sized to the render it plans: a short render gets a coarse pilot
// (planning tiles of several tiles, one pixel each) that costs a small share of the render, a
// long one a finer pilot with more pixels per tile.
TEST(Planner, ThePilotGrowsWithTheRenderAndStaysASmallShareOfIt) {
  Camera cam;
  const World w = ball_world(cam);
  const auto run = [&](int samples, RenderStats& stats) {
    RenderOptions o;
    o.samples = samples;
    RenderPlan plan;
    render(w, cam, o, &stats, {}, &plan);
    EXPECT_TRUE(plan.piloted);
    EXPECT_GT(plan.pilot_camera_cost, 0.0);
    EXPECT_GT(plan.render_cost_estimate, 0.0);
    EXPECT_EQ(plan.pilot_tile % LightCoverage::kTile, 0);
    return plan;
  };
  RenderStats short_stats, long_stats;
  const RenderPlan short_plan = run(1, short_stats);
  const RenderPlan long_plan = run(64, long_stats);
  // Pilot pixels per pixel of the image.
  const auto density = [](const RenderPlan& p) {
    return double(p.pilot_pixels) / (double(p.pilot_tile) * p.pilot_tile);
  };
  EXPECT_GT(density(long_plan), density(short_plan));
  EXPECT_GT(short_plan.pilot_tile, LightCoverage::kTile);
  // The render's own cost (its camera pass and photons, counted alike) against the pilot's.
  for (const auto& [plan, stats] :
       {std::pair{&short_plan, &short_stats}, {&long_plan, &long_stats}}) {
    const double render_cost = double(stats->rays) + kSolverRayCost * double(stats->solver_rays);
    EXPECT_LT(plan->pilot_camera_cost, 0.25 * render_cost) << plan->pilot_tile;
  }
}

// The camera split (RenderPlan::split): where the camera's own samples are noisy and cheap
// beside what the render spends per sample, as through the glass ball's rim (its camera paths
// reach the floor or miss it at random), the plan takes more of them; on the floor seen
// directly under the point light, whose direct light has no noise, none. A fixed
// --camera-split leaves the plan's empty.
TEST(Planner, MoreCameraSamplesGoWhereTheyAreNoisyAndCheap) {
  Camera cam;
  const World w = ball_world(cam);
  RenderOptions o;
  o.samples = 16;
  const Integrator integ(w, o);
  const RenderPlan plan = plan_render(integ, CameraModel(cam), integ.options());
  ASSERT_TRUE(plan.piloted);
  ASSERT_EQ(plan.split.size(), std::size_t(plan.coverage.tiles_x() * plan.coverage.tiles_y()));
  int through = 0, through_split = 0, floor = 0, floor_split = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const int k = plan.split_at(x, y);
      EXPECT_GE(k, 1);
      EXPECT_LE(k, 16);
      const std::optional<HitRecord> h = w.scene().intersect(camera_ray(cam, x + 0.5, y + 0.5));
      if (h && w.material_of(*h).specular()) {
        ++through;
        through_split += k > 1;
      } else if (h && y > 40) {  // the near floor, far from the ball's shadow
        ++floor;
        floor_split += k > 1;
      }
    }
  std::printf("camera split: %d of %d pixels through the ball, %d of %d on the near floor\n",
              through_split, through, floor_split, floor);
  EXPECT_GT(through_split, through / 4);
  EXPECT_EQ(floor_split, 0);
  EXPECT_GT(plan.split_tiles, 0u);
  // An analytic ball: the lights seen through it are the light images', no pixel takes a split
  // of its own (RenderPlan::through_split is for mirror and glass clouds).
  EXPECT_EQ(plan.through_split, 1.0);
  EXPECT_TRUE(plan.through.empty());
  o.camera_split = 4;
  const Integrator fixed(w, o);
  EXPECT_TRUE(plan_render(fixed, CameraModel(cam), fixed.options()).split.empty());
}

// At a few samples (a coarse pilot) and at many (a finer one).
TEST(Planner, ThePlanDoesNotDependOnTheThreadCount) {
  Camera cam;
  const World w = ball_world(cam);
  for (const int samples : {2, 64}) {
    RenderOptions o;
    o.samples = samples;
    const Integrator integ(w, o);
    const CameraModel model(cam);
    RenderPlan one, two;
    {
      ThreadLimit limit(1);
      one = plan_render(integ, model, integ.options());
    }
    {
      ThreadLimit limit(2);
      two = plan_render(integ, model, integ.options());
    }
    EXPECT_EQ(one.photons, two.photons);
    EXPECT_EQ(one.pilot_tile, two.pilot_tile);
    EXPECT_EQ(one.pilot_pixels, two.pilot_pixels);
    EXPECT_EQ(one.split, two.split);
    EXPECT_EQ(one.through_split, two.through_split);
    EXPECT_EQ(one.through, two.through);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x)
        EXPECT_EQ(one.coverage.at(x, y)[0], two.coverage.at(x, y)[0]);
  }
}

// The pixels that take a split of their own (RenderPlan::through) are those that meet a rough
// mirror or glass first: a point cloud or a normal-mapped surface, whose glints the light images
// miss. A smooth mirror quad is not one; the same quad with a fractal normal map is, whatever its
// backend.
TEST(Planner, ANormalMappedMirrorIsRoughAndASmoothOneIsNot) {
  for (const bool mapped : {false, true}) {
    World w;
    const auto chrome = w.add_material({Material::Kind::kMirror, glm::dvec3(0.9), 1.0, "chrome"});
    const AnalyticShape quad = AnalyticShape::quad({-1, -1, 0}, {2, 0, 0}, {0, 2, 0});
    const std::uint32_t id =
        w.add(mapped ? quad.with_normal_map(std::make_shared<NormalMap>(FractalNoise{})) : quad,
              chrome, "plane");
    Light l;
    l.kind = Light::Kind::kSphere;
    l.position = {0, 0, 3};
    l.radius = 0.1;
    w.add_light(l);
    w.commit();
    EXPECT_EQ(w.object(id).normal_mapped, mapped);
    const Integrator integ(w, RenderOptions{});
    const Ray down{{0.02, 0.03, 2.0}, {0.0, 0.0, -1.0}, 0.0, 1e9};
    using Met = Integrator::FirstMet;
    EXPECT_EQ(integ.first_met(down), mapped ? Met::kRoughSpecular : Met::kOther);
    const Ray up{{0.02, 0.03, 2.0}, {0.0, 0.0, 1.0}, 0.0, 1e9};  // to the light
    EXPECT_EQ(integ.first_met(up), Met::kLight);
  }
}

}  // namespace
}  // namespace speclink
