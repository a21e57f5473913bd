// The split of the pixels that meet rough mirrors or glass or lights first (through_split.h) from a
// hand-made pilot: against the closed form where every pixel's v and c are the same, the square
// root law between pixels of different noise, the pixels where nothing varies, the bounds, and
// that the fixed point is one (E T does not fall when K moves either way); and the pilot's variance
// where a light covers a sliver of a pixel.
#include "speclink/render/through_split.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "render/integrator_scenes.h"
#include "speclink/geometry/analytic.h"
#include "speclink/geometry/world.h"
#include "speclink/render/camera.h"
#include "speclink/render/integrator.h"

namespace speclink {
namespace {

// A w x h image whose pixels with x < x1 meet a cloud, each sampled with variance var(x) and
// cost c.
template <typename Var>
ThroughPilot pilot(int w, int h, int x1, Var var, double c) {
  ThroughPilot p;
  p.width = w;
  p.height = h;
  p.pixels_through.assign(std::size_t(w * h), 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < x1; ++x) {
      const std::size_t i = std::size_t(y * w + x);
      p.pixels_through[i] = 1;
      p.sampled.push_back(std::uint32_t(i));
      p.var.push_back(var(x));
      p.cost.push_back(c);
      ++p.count;
    }
  return p;
}

// Pixel (x, y)'s v as through_split.h documents it: the mean over the sampled pixels of the
// (2 kThroughWindow + 1)^2 around it, shrunk toward the mean of all by kThroughPrior pixels.
double window_var(const ThroughPilot& p, int x, int y) {
  double all = 0.0, sum = 0.0, n = 0.0;
  for (std::size_t i = 0; i < p.sampled.size(); ++i) {
    all += p.var[i] / double(p.sampled.size());
    const int u = int(p.sampled[i] % std::uint32_t(p.width));
    const int v = int(p.sampled[i] / std::uint32_t(p.width));
    if (std::abs(u - x) <= kThroughWindow && std::abs(v - y) <= kThroughWindow) {
      sum += p.var[i];
      n += 1.0;
    }
  }
  return (sum + kThroughPrior * all) / (n + kThroughPrior);
}

// E T at the split's K (E = E_o + sum v / K, T = T / S + sum (K - 1) c), given each pixel's v.
double e_times_t(const std::vector<double>& k, const std::vector<double>& v, double c,
                 double e_other, double ts) {
  double e = e_other, t = ts;
  for (std::size_t i = 0; i < k.size(); ++i) {
    e += v[i] / k[i];
    t += (k[i] - 1.0) * c;
  }
  return e * t;
}

TEST(ThroughSplit, EqualPixelsTakeTheClosedFormsK) {
  // P pixels alike: K = sqrt(v T(K) / (c E(K))) with E(K) = E_o + P v / K and
  // T(K) = T / S + P (K - 1) c, solved for K: K^2 c E_o = v (T / S - P c).
  const int w = 40, h = 10, x1 = 20;
  const double v = 50.0, c = 4.0, e_other = 2000.0, ts = 1e6;
  const ThroughSplit s = through_split(pilot(
                                           w, h, x1, [&](int) { return v; }, c),
                                       e_other, ts);
  const double p = double(x1 * h);
  const double k = std::sqrt(v * (ts - p * c) / (c * e_other));
  ASSERT_EQ(s.k.size(), std::size_t(w * h));
  EXPECT_NEAR(s.mean, k, 0.5);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int got = s.k[std::size_t(y * w + x)];
      if (x < x1)
        EXPECT_EQ(got, int(std::lround(k))) << x << ", " << y;
      else
        EXPECT_EQ(got, 0) << x << ", " << y;  // meets no cloud
    }
}

TEST(ThroughSplit, SamplesGrowWithTheSquareRootOfTheNoise) {
  // The left 20 columns 16x noisier than the next 20: K in the ratio of the square roots of
  // their windows' v (the prior pulls both toward the mean).
  const int w = 60, h = 20, x1 = 40;
  const ThroughPilot p = pilot(
      w, h, x1, [](int x) { return x < 20 ? 160.0 : 10.0; }, 3.0);
  const ThroughSplit s = through_split(p, 500.0, 1e5);
  ASSERT_FALSE(s.k.empty());
  const double noisy = s.k[std::size_t(10 * w + 5)], quiet = s.k[std::size_t(10 * w + 32)];
  std::printf("K %g (noisy) and %g (quiet), mean %g, up to %d\n", noisy, quiet, s.mean, s.max);
  EXPECT_GT(quiet, 10.0);
  EXPECT_LT(noisy, kMaxThroughSplit);
  const double ratio = std::sqrt(window_var(p, 5, 10) / window_var(p, 32, 10));
  EXPECT_NEAR(noisy / quiet, ratio, 0.05 * ratio);
  EXPECT_GT(ratio, 3.0);
}

TEST(ThroughSplit, NothingVariesNothingSplits) {
  // No pixel varies: no split (empty). Three columns that vary: the pixels far from them keep
  // only the prior's share.
  EXPECT_TRUE(through_split(pilot(
                                30, 10, 20, [](int) { return 0.0; }, 2.0),
                            100.0, 1e5)
                  .k.empty());
  const int w = 60, h = 10;
  const ThroughPilot p = pilot(
      w, h, w, [](int x) { return x < 3 ? 400.0 : 0.0; }, 2.0);
  const ThroughSplit s = through_split(p, 100.0, 3e4);
  ASSERT_FALSE(s.k.empty());
  const double near = s.k[std::size_t(5 * w + 1)], far = s.k[std::size_t(5 * w + 50)];
  std::printf("K %g near the noisy columns, %g far from them\n", near, far);
  const double ratio = std::sqrt(window_var(p, 1, 5) / window_var(p, 50, 5));
  EXPECT_GT(ratio, 10.0);
  EXPECT_NEAR(near / far, ratio, 0.1 * ratio);
}

TEST(ThroughSplit, BoundedByOneAndTheCap) {
  // Cheap samples against a dear render: the cap binds everywhere.
  const ThroughSplit dear = through_split(pilot(
                                              20, 10, 20, [](int) { return 1e4; }, 1.0),
                                          1.0, 1e12);
  ASSERT_FALSE(dear.k.empty());
  EXPECT_EQ(dear.max, kMaxThroughSplit);
  EXPECT_DOUBLE_EQ(dear.mean, kMaxThroughSplit);
  // A cheap render beside noisy pixels that are dear to sample: none above 1, so none at all.
  EXPECT_TRUE(through_split(pilot(
                                20, 10, 20, [](int) { return 1.0; }, 100.0),
                            1e6, 10.0)
                  .k.empty());
}

TEST(ThroughSplit, TheFixedPointMinimisesETimesT) {
  // Two noise levels, so K differs between pixels: scaling every K by 0.9 or 1.1, or one
  // level's alone, does not lower E T (v per pixel as through_split sees it).
  const int w = 60, h = 12, x1 = 40;
  const double c = 2.0, e_other = 300.0, ts = 2e5;
  const ThroughPilot p = pilot(
      w, h, x1, [](int x) { return x < 20 ? 90.0 : 10.0; }, c);
  const ThroughSplit s = through_split(p, e_other, ts);
  ASSERT_FALSE(s.k.empty());
  std::vector<double> k, v;
  std::vector<int> column;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < x1; ++x) {
      k.push_back(s.k[std::size_t(y * w + x)]);
      v.push_back(window_var(p, x, y));
      column.push_back(x);
    }
  for (const double kk : k) ASSERT_GT(kk, 10.0);
  for (const double kk : k) ASSERT_LT(kk, kMaxThroughSplit);
  const double best = e_times_t(k, v, c, e_other, ts);
  for (const int group : {0, 1, 2})  // all, the noisy ones, the quiet ones
    for (const double f : {0.9, 1.1}) {
      std::vector<double> moved = k;
      for (std::size_t i = 0; i < moved.size(); ++i)
        if (group == 0 || (group == 1) == (column[i] < 20)) moved[i] *= f;
      EXPECT_GT(e_times_t(moved, v, c, e_other, ts), best) << group << " " << f;
    }
}

// A sphere light whose image covers a few % of a pixel: the pilot's few samples there nearly
// always miss it, yet its variance is at least that of the light seen over the pixel's points,
// L^2 f (1 - f) for the share f it covers (here read on a 32 x 32 grid, nothing in front).
TEST(ThroughPilot, ALightCoveringASliverOfAPixelReadsItsVariance) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.5), 1.0, "floor"});
  w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}), floor, "floor");
  Camera cam;
  cam.eye = {0, -6, 2};
  cam.look_at = {0, 0, 1};
  cam.up = {0, 0, 1};
  cam.fov_deg = 30;
  cam.width = 32;
  cam.height = 24;
  // Centred on pixel (20, 6)'s right edge, a tenth of a pixel across.
  const Ray at = camera_ray(cam, 21.0, 6.5);
  Light l;
  l.kind = Light::Kind::kSphere;
  l.position = at.origin + 6.0 * at.dir;
  l.radius = 0.1 * 6.0 * std::tan(0.5 * 30.0 * 3.14159265358979 / 180.0) / 12.0;
  l.emission = glm::dvec3(1000.0);
  w.add_light(l);
  w.commit();
  const double f = test::sphere_light_share(cam, l, 20, 6, 32);
  ASSERT_GT(f, 0.002);
  ASSERT_LT(f, 0.05);
  const double expected = 1000.0 * 1000.0 * f * (1.0 - f);
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    RenderOptions o;
    o.seed = seed;
    const Integrator integrator(w, o);
    // The least budget with which the pilot probes and samples, and none (a render too short for
    // probes: the lights' outlines alone, unsampled, their variance from the grid).
    for (const double budget : {4.8 * 32 * 24 + 10.0, 0.0}) {
      const ThroughPilot p = pilot_through(integrator, cam, o, budget);
      bool found = false;
      for (std::size_t i = 0; i < p.sampled.size(); ++i)
        if (p.sampled[i] == 6u * 32u + 20u) {
          found = true;
          EXPECT_GT(p.var[i], 0.5 * expected) << "seed " << seed << ", f " << f;
          EXPECT_GT(p.cost[i], 0.0);
        }
      EXPECT_TRUE(found) << budget;
      if (budget == 0.0) {
        EXPECT_EQ(p.pilot_cost, 0.0);
        EXPECT_LT(p.count, 32u);  // the outline and the pixels beside it, not the image
      }
    }
  }
}

}  // namespace
}  // namespace speclink
