// Splat clouds in Embree (geometry/splats.h, METHOD.md section 7): our user-geometry splats with
// blended smooth shading against Embree's built-in RTC_GEOMETRY_TYPE_ORIENTED_DISC_POINT on the
// same disks (flat, no self-hit handling), on a 1M-point uniformly sampled unit sphere with
// exact normals and S = I - n n^T, default SplatOptions.
//
//   BM_Build/<backend>        build once (splat radii + overlap lists + BVH, TBB threads for the
//                             splat part); counters build_s, splat_lists_s (ours: the
//                             SplatCloud part of build_s), bytes_per_splat (ours: SplatCloud
//                             arrays + Embree; discs: Embree only, whose vertex/normal buffers it
//                             owns)
//   BM_ClosestHit/<backend>   single thread, 1M incoherent rays (origins on the radius-3 sphere,
//                             aimed at random points of the unit ball, so nearly all hit), full
//                             HitRecord; counter hit_fraction
//   BM_Watertight/<backend>   10^6 rays from random points inside radius 0.9 in random
//                             directions; counter leak_fraction (should be 0)
// backend 0 = ours, 1 = Embree discs. SPECLINK_GEO_RADIUS_SCALE overrides radius_scale.
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>

#include "speclink/cloud/surface_samples.h"
#include "speclink/geometry/denormals.h"
#include "speclink/geometry/scene.h"
#include "speclink/geometry/splats.h"

namespace speclink {
namespace {

constexpr std::size_t kSplats = 1'000'000;
constexpr std::size_t kRays = 1'000'000;

glm::dvec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  glm::dvec3 v;
  do v = {g(rng), g(rng), g(rng)};
  while (glm::length(v) < 1e-6);
  return glm::normalize(v);
}

struct State {
  std::unique_ptr<Scene> scene[2];
  double build_s[2] = {0, 0};
  double splat_s = 0;  // ours: SplatCloud::build (radii, overlap lists) without the BVH
  double bytes_per_splat[2] = {0, 0};
  std::vector<Ray> outside, inside;

  State() {
    std::vector<glm::dvec3> normals;
    const PointCloud cloud =
        sample_surface(Surface::sphere(1.0), kSplats, 0.0, Density::kUniform, 7, &normals);
    std::vector<std::array<float, 6>> shapes(kSplats);
    for (std::size_t i = 0; i < kSplats; ++i) {
      const glm::dvec3 v = normals[i];
      shapes[i] = {float(1 - v.x * v.x), float(-v.x * v.y), float(-v.x * v.z),
                   float(1 - v.y * v.y), float(-v.y * v.z), float(1 - v.z * v.z)};
    }
    SplatOptions options;
    if (const char* c = std::getenv("SPECLINK_GEO_RADIUS_SCALE"))
      options.radius_scale = std::atof(c);
    using Clock = std::chrono::steady_clock;
    auto t0 = Clock::now();
    SplatCloud splats = SplatCloud::build(cloud.positions, normals, shapes, options);
    auto t1 = Clock::now();
    const double cloud_bytes = double(splats.memory_bytes());
    SplatCloud copy = splats;
    const auto tc = Clock::now();  // the copy for the disc baseline is not part of the build
    scene[0] = std::make_unique<Scene>();
    scene[0]->add(std::move(splats));
    scene[0]->commit();
    auto t2 = Clock::now();
    splat_s = std::chrono::duration<double>(t1 - t0).count();
    build_s[0] = splat_s + std::chrono::duration<double>(t2 - tc).count();
    bytes_per_splat[0] = (cloud_bytes + double(scene[0]->embree_memory_bytes())) / kSplats;
    auto t3 = Clock::now();
    scene[1] = std::make_unique<Scene>();
    scene[1]->add_embree_discs(std::move(copy));
    scene[1]->commit();
    auto t4 = Clock::now();
    build_s[1] = std::chrono::duration<double>(t4 - t3).count();
    bytes_per_splat[1] = double(scene[1]->embree_memory_bytes()) / kSplats;

    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    outside.resize(kRays);
    inside.resize(kRays);
    for (std::size_t i = 0; i < kRays; ++i) {
      const glm::dvec3 o = 3.0 * random_unit(rng);
      const glm::dvec3 target = std::cbrt(u(rng)) * random_unit(rng);
      outside[i] = {o, glm::normalize(target - o)};
      inside[i] = {0.9 * std::cbrt(u(rng)) * random_unit(rng), random_unit(rng)};
    }
  }
};

State& state() {
  static State s;
  return s;
}

void BM_Build(benchmark::State& bm) {
  State& s = state();
  const int b = int(bm.range(0));
  for (auto _ : bm) benchmark::DoNotOptimize(s.scene[b].get());
  bm.counters["build_s"] = s.build_s[b];
  if (b == 0) bm.counters["splat_lists_s"] = s.splat_s;
  bm.counters["bytes_per_splat"] = s.bytes_per_splat[b];
  bm.SetLabel(b == 0 ? "ours" : "embree_discs");
}
BENCHMARK(BM_Build)->Arg(0)->Arg(1)->Iterations(1);

void BM_ClosestHit(benchmark::State& bm) {
  State& s = state();
  const int b = int(bm.range(0));
  const Scene& scene = *s.scene[b];
  DenormalsZeroScope denormals;
  std::size_t i = 0, hits = 0, traced = 0;
  for (auto _ : bm) {
    const std::optional<HitRecord> hit = scene.intersect(s.outside[i]);
    hits += hit.has_value();
    benchmark::DoNotOptimize(hit);
    ++traced;
    if (++i == s.outside.size()) i = 0;
  }
  bm.SetItemsProcessed(std::int64_t(traced));
  bm.counters["hit_fraction"] = double(hits) / double(traced);
  bm.SetLabel(b == 0 ? "ours" : "embree_discs");
}
BENCHMARK(BM_ClosestHit)->Arg(0)->Arg(1)->Unit(benchmark::kNanosecond);

void BM_Watertight(benchmark::State& bm) {
  State& s = state();
  const int b = int(bm.range(0));
  const Scene& scene = *s.scene[b];
  DenormalsZeroScope denormals;
  std::size_t leaks = 0;
  for (auto _ : bm)
    for (const Ray& r : s.inside) leaks += !scene.intersect(r).has_value();
  bm.counters["leak_fraction"] = double(leaks) / double(s.inside.size());
  bm.counters["leaks"] = double(leaks);
  bm.SetLabel(b == 0 ? "ours" : "embree_discs");
}
BENCHMARK(BM_Watertight)->Arg(0)->Arg(1)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace speclink

BENCHMARK_MAIN();
