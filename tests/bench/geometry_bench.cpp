// Splat clouds in Embree (geometry/splat_cloud.h, METHOD.md section 7): our user-geometry splats
// with blended smooth shading and dn/dx against Embree's built-in
// RTC_GEOMETRY_TYPE_ORIENTED_DISC_POINT on the same disks (flat, no self-hit handling), in one run.
// The throughput baseline is plain rtcIntersect1 / rtcIntersect8 on Embree's own scene of the discs
// (bench/embree_discs.h); ours is Scene::intersect on one scene of the cloud, as the renderer
// holds it: on the smooth surface, and on the disks with SplatShading::kDisks (as the caustic
// guide and the solver's coarse steps trace it).
// Clouds (arg "cloud"):
//   0  1M-point uniformly sampled unit sphere, exact normals, S = I - n n^T
//   1  the merged Stanford bunny scans (data/stanford-bunny/scans/bun.conf, ~362k points), jet
//      normals (k = 20) oriented towards the scanners, SplatCloud::from_estimates
//   2  the same with its holes filled (cloud/hole_fill.h, default options), BM_Watertight only;
//      counters fill_points, fill_s
//   3  the sphere of cloud 0 with 100k points: BM_Ratio, BM_Shading and BM_Counts only
// default SplatOptions. backend 0 = ours on the disks (the same surface as the baseline), 1 =
// Embree's discs, 2 = ours on the smooth surface (the default). BM_Build and BM_Watertight build
// and trace a scene of each (Embree's discs through Scene::add_embree_discs).
//
//   BM_Build/<cloud>/<backend>        build once (splat radii + overlap lists + BVH); counters
//                                     build_s, splat_lists_s (ours: the SplatCloud part),
//                                     bytes_per_splat (ours: SplatCloud arrays + Embree BVH;
//                                     discs: Embree, which owns its vertex/normal buffers)
//   BM_ClosestHit/<cloud>/<backend>/<threads>
//                                     incoherent rays (origins on a sphere of 3x the cloud's
//                                     half-diagonal aimed at random points of its bounding
//                                     ball), full HitRecord, batches of 16384 rays; 2 threads:
//                                     tbb parallel_for over blocks of 256 rays of the batch
//                                     (both backends the same way); real time per ray
//   BM_Packets/<cloud>/<backend>/<width>  the same rays through Scene::intersect(span, span, w);
//                                     Embree's discs through rtcIntersect8
//   BM_Ratio/<cloud>/<threads>        ours (disks, smooth) and Embree's discs in turn, 16
//                                     batches each: throughput ratios disks_vs_discs and
//                                     smooth_vs_discs, robust to the drift of a shared machine
//   BM_Shading/<cloud>                where a kDisks hit's time goes: the query alone, with
//                                     shading from the clusters tested, with shading from the
//                                     neighbour rows, and Embree's discs (ns per ray)
//   BM_Counts/<cloud>                 per hit: clusters tested, rows, splats covering the hit
//   BM_Interleaved/<cloud>            the query alone, one ray after the other against
//                                     SplatCloud::closest_hits (interleaved traversals)
//   BM_SmoothSurface/<cloud>          counter on_surface_fraction: smooth hits on f = 0, not
//                                     fallen back to their disk (first 20,000 hits)
//   BM_Watertight/<cloud>/<backend>   10^6 rays from inside towards random directions; counter
//                                     leak_fraction. Sphere: from random points within radius
//                                     0.9. Bunny: from 1000 points inside the zipper
//                                     reconstruction (bun_zipper.ply, inside by ray parity in 3
//                                     directions, at least 3 mm deep), 1000 directions each;
//                                     counters leaks_bottom (leaks leaving through the lowest
//                                     15 mm of the zipper mesh, where the scans have holes)
// SPECLINK_GEO_RADIUS_SCALE overrides radius_scale, SPECLINK_GEO_FILL_DEPTH the Poisson depth.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>

#include "bench/bench_util.h"
#include "bench/embree_discs.h"
#include "speclink/cloud/hole_fill.h"
#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/orientation.h"
#include "speclink/cloud/surface_samples.h"
#include "speclink/core/parallel.h"
#include "speclink/core/stopwatch.h"
#include "speclink/geometry/denormals.h"
#include "speclink/geometry/mesh.h"
#include "speclink/geometry/scene.h"
#include "speclink/geometry/splat_cloud.h"
#include "speclink/geometry/splat_inspect.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/ply.h"
#include "speclink/scene/cloud_object.h"

namespace speclink {
namespace {

constexpr std::size_t kSphereSplats = 1'000'000;
constexpr std::size_t kSmallSphereSplats = 100'000;
constexpr std::size_t kRays = 1'000'000;
constexpr std::size_t kBatch = 16384;

using bench::random_unit;

SplatOptions splat_options() {
  SplatOptions options;
  if (const char* c = std::getenv("SPECLINK_GEO_RADIUS_SCALE")) options.radius_scale = std::atof(c);
  return options;
}

struct Bench {
  std::unique_ptr<Scene> scene[3];
  double build_s[2] = {0, 0};
  double splat_s = 0;
  double bytes_per_splat[2] = {0, 0};
  std::size_t splats = 0;
  std::size_t fill_points = 0;  // bunny_filled: points added by fill_holes
  double fill_s = 0;
  std::vector<Ray> outside, inside;
  std::vector<std::uint8_t> inside_bottom;    // bunny: the ray leaves the zipper mesh at the bottom
  std::unique_ptr<SplatCloud> smooth_cloud;   // a copy of scene[2]'s, for BM_SmoothSurface
  std::unique_ptr<bench::EmbreeDiscs> discs;  // the throughput baseline

  // Builds both scenes from `cloud_of` (a callable returning the SplatCloud, timed).
  template <class Make>
  void build(Make&& make) {
    const Stopwatch t0;
    SplatCloud sc = make();
    splat_s = t0.seconds();
    splats = sc.size();
    const double cloud_bytes = double(sc.memory_bytes());
    SplatCloud copy = sc, smooth = sc;
    discs = std::make_unique<bench::EmbreeDiscs>(sc);
    sc.set_surface(SplatOptions::Surface::kDisks);
    smooth.set_surface(SplatOptions::Surface::kSmooth);
    const Stopwatch t1;  // the copy for the disc baseline is not part of the build
    scene[0] = std::make_unique<Scene>();
    scene[0]->add(std::move(sc));
    scene[0]->commit();
    build_s[0] = splat_s + t1.seconds();
    bytes_per_splat[0] = (cloud_bytes + double(scene[0]->embree_memory_bytes())) / double(splats);
    const Stopwatch t2;
    // Embree's discs in Embree's default (fastest) traversal: ours needs RTC_SCENE_FLAG_ROBUST
    // for its user-geometry bounds, Embree's own primitives do not.
    SceneOptions embree_default;
    embree_default.robust = false;
    scene[1] = std::make_unique<Scene>(embree_default);
    scene[1]->add_embree_discs(std::move(copy));
    scene[1]->commit();
    build_s[1] = t2.seconds();
    bytes_per_splat[1] = double(scene[1]->embree_memory_bytes()) / double(splats);
    smooth_cloud = std::make_unique<SplatCloud>(smooth);
    scene[2] = std::make_unique<Scene>();
    scene[2]->add(std::move(smooth));
    scene[2]->commit();
  }

  void outside_rays(glm::dvec3 centre, double radius, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    outside.resize(kRays);
    for (Ray& r : outside) {
      const glm::dvec3 o = centre + 3.0 * radius * random_unit(rng);
      const glm::dvec3 target = centre + radius * std::cbrt(u(rng)) * random_unit(rng);
      r = {o, glm::normalize(target - o)};
    }
  }
};

Bench make_sphere(std::size_t points) {
  Bench b;
  std::vector<glm::dvec3> normals;
  const PointCloud cloud =
      sample_surface(Surface::sphere(1.0), points, 0.0, Density::kUniform, 7, &normals);
  std::vector<std::array<float, 6>> shapes(points);
  for (std::size_t i = 0; i < points; ++i) {
    const glm::dvec3 v = normals[i];
    shapes[i] = {float(1 - v.x * v.x), float(-v.x * v.y), float(-v.x * v.z),
                 float(1 - v.y * v.y), float(-v.y * v.z), float(1 - v.z * v.z)};
  }
  b.build([&] { return SplatCloud::build(cloud.positions, normals, shapes, splat_options()); });
  b.outside_rays(glm::dvec3(0.0), 1.0, 11);
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  b.inside.resize(kRays);
  for (Ray& r : b.inside) r = {0.9 * std::cbrt(u(rng)) * random_unit(rng), random_unit(rng)};
  return b;
}

// Crossings of the ray's line beyond its origin with the mesh scene (parity = inside).
int crossings(const Scene& mesh, Ray ray, glm::dvec3* last = nullptr) {
  int n = 0;
  while (const std::optional<HitRecord> h = mesh.intersect(ray)) {
    ++n;
    if (last) *last = h->p;
    ray.tnear = h->t + 1e-9;
    if (n > 1000) break;
  }
  return n;
}

// filled: with cloud/hole_fill.h's points added (the unscanned bottom closed).
Bench make_bunny(bool filled) {
  Bench b;
  PointCloud cloud = read_cloud(SPECLINK_DATA_DIR "/stanford-bunny/scans/bun.conf");
  std::vector<glm::uvec3> tris;
  const PointCloud zipper = read_ply(
      SPECLINK_DATA_DIR "/stanford-bunny/reconstruction/bun_zipper.ply", {}, nullptr, &tris);
  double normals_s = 0;
  b.build([&] {
    CloudObjectOptions options;
    options.estimate.k = 20;
    options.orient = OrientOptions{OrientOptions::Method::kSensor};
    if (filled) {
      HoleFillOptions fo;
      if (const char* d = std::getenv("SPECLINK_GEO_FILL_DEPTH")) fo.depth = std::atoi(d);
      options.fill_holes = fo;
    }
    options.splats = splat_options();
    CloudObject object = build_cloud_object(cloud, options);
    const CloudReport& r = object.report;
    if (r.fill) {
      std::fprintf(stderr,
                   "bunny hole fill: %zu points (spacing %.2f mm, Poisson depth %d) in %.2f s\n",
                   r.fill->points, 1e3 * r.fill->spacing, r.fill->depth, r.fill->seconds);
      b.fill_points = r.fill->points;
      b.fill_s = r.fill->seconds;
    }
    normals_s = r.estimate_seconds + r.orient_seconds + (r.fill ? r.fill->seconds : 0.0);
    std::fprintf(stderr, "bunny: %zu points, %zu splats, normals %.2f s, splats %.2f s\n",
                 object.cloud.size(), object.splats.size(), normals_s, r.splat_seconds);
    cloud = std::move(object.cloud);
    return std::move(object.splats);
  });
  // The build counters are the splat part only (build() timed make() whole: normals too).
  b.splat_s -= normals_s;
  b.build_s[0] -= normals_s;
  const Bounds box = compute_bounds(cloud);
  const glm::dvec3 centre = 0.5 * (box.min + box.max);
  b.outside_rays(centre, 0.5 * glm::length(box.max - box.min), 13);

  Scene mesh;
  mesh.add(make_mesh(zipper, tris));
  mesh.commit();
  const Bounds zb = compute_bounds(zipper);
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<glm::dvec3> points;
  while (points.size() < 1000) {
    const glm::dvec3 p = zb.min + glm::dvec3(u(rng), u(rng), u(rng)) * (zb.max - zb.min);
    int odd = 0;
    for (int k = 0; k < 3; ++k) odd += crossings(mesh, {p, random_unit(rng)}) % 2;
    if (odd != 3) continue;
    bool deep = true;
    for (int k = 0; k < 14 && deep; ++k)
      if (const auto h = mesh.intersect({p, random_unit(rng)})) deep = h->t > 3e-3;
    if (deep) points.push_back(p);
  }
  b.inside.resize(kRays);
  b.inside_bottom.resize(kRays);
  const double bottom = zb.min.y + 0.015;
  for (std::size_t i = 0; i < kRays; ++i) {
    b.inside[i] = {points[i % points.size()], random_unit(rng)};
    glm::dvec3 exit(0.0);
    crossings(mesh, b.inside[i], &exit);
    b.inside_bottom[i] = exit.y < bottom;
  }
  return b;
}

Bench& bench(int cloud) {
  static std::unique_ptr<Bench> b[4];
  if (!b[cloud])
    b[cloud] = std::make_unique<Bench>(cloud == 0   ? make_sphere(kSphereSplats)
                                       : cloud == 3 ? make_sphere(kSmallSphereSplats)
                                                    : make_bunny(cloud == 2));
  return *b[cloud];
}

const char* cloud_name(int cloud) {
  static const char* names[4] = {"sphere", "bunny", "bunny_filled", "sphere100k"};
  return names[cloud];
}

const char* backend_name(int backend) {
  static const char* names[3] = {"ours_disks", "embree_discs", "ours_smooth"};
  return names[backend];
}

std::string label(int cloud, int backend) {
  return std::string(cloud_name(cloud)) + " " + backend_name(backend);
}

// The first ray of batch k of the outside rays (whole batches only, cycling).
std::size_t batch_start(const Bench& s, std::size_t k) {
  return k % (s.outside.size() / kBatch) * kBatch;
}

// One closest hit of `backend` (0 ours on the disks, 1 Embree's discs, 2 ours on the smooth
// surface); whether it hit. The caller sets flush-to-zero and denormals-are-zero.
bool trace(const Bench& s, int backend, const Ray& ray) {
  if (backend == 1) {
    bench::EmbreeDiscs::Hit hit;
    const bool found = s.discs->intersect(ray, hit);
    benchmark::DoNotOptimize(hit);
    return found;
  }
  const std::optional<HitRecord> h = s.scene[2]->intersect(
      ray, backend == 0 ? Scene::SplatShading::kDisks : Scene::SplatShading::kAsBuilt);
  benchmark::DoNotOptimize(h);
  return h.has_value();
}

void BM_Build(benchmark::State& bm) {
  Bench& s = bench(int(bm.range(0)));
  const int b = int(bm.range(1));
  for (auto _ : bm) benchmark::DoNotOptimize(s.scene[b].get());
  bm.counters["build_s"] = s.build_s[b];
  if (b == 0) bm.counters["splat_lists_s"] = s.splat_s;
  bm.counters["bytes_per_splat"] = s.bytes_per_splat[b];
  bm.counters["splats"] = double(s.splats);
  bm.SetLabel(label(int(bm.range(0)), b));
}
BENCHMARK(BM_Build)->ArgsProduct({{0, 1}, {0, 1}})->Iterations(1);

void BM_ClosestHit(benchmark::State& bm) {
  Bench& s = bench(int(bm.range(0)));
  const int b = int(bm.range(1));
  const int threads = int(bm.range(2));
  ThreadLimit limit(threads);
  std::size_t base = 0, hits = 0, traced = 0;
  std::vector<std::uint8_t> hit(kBatch);
  for (auto _ : bm) {
    const Ray* rays = s.outside.data() + base;
    auto run = [&](std::size_t begin, std::size_t end) {
      DenormalsZeroScope denormals;
      for (std::size_t i = begin; i < end; ++i) hit[i] = trace(s, b, rays[i]);
    };
    if (threads == 1)
      run(0, kBatch);
    else
      parallel_for(kBatch, 256, run);
    for (std::uint8_t h : hit) hits += h;
    traced += kBatch;
    base += kBatch;
    if (base + kBatch > s.outside.size()) base = 0;
  }
  bm.SetItemsProcessed(std::int64_t(traced));
  bm.counters["hit_fraction"] = double(hits) / double(traced);
  bm.counters["ns_per_ray"] = benchmark::Counter(
      double(traced) * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  bm.SetLabel(label(int(bm.range(0)), b));
}
BENCHMARK(BM_ClosestHit)
    ->ArgsProduct({{0, 1}, {0, 1, 2}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// Ours against Embree's discs in turn: each round traces the same kStretch batches with ours on
// the disks, then Embree's discs (plain rtcIntersect1), then ours on the smooth surface (one
// scene of the cloud for both of ours, trace()), so that the drift of a shared machine (other
// tenants, memory bandwidth) hits all three alike, while each runs long enough on its own for
// its data to settle in the caches as it would alone (a switch after every batch charges each
// for the other's evictions, the smaller footprint most). Counters: the throughput ratios
// disks_vs_discs and smooth_vs_discs (>= 1: ours is faster) and the three times per ray (wall).
// Threads 1 or 2 (tbb, blocks of 256 rays, as BM_ClosestHit).
constexpr std::size_t kStretch = 16;
void BM_Ratio(benchmark::State& bm) {
  Bench& s = bench(int(bm.range(0)));
  const int threads = int(bm.range(1));
  ThreadLimit limit(threads);
  double seconds[3] = {0, 0, 0};
  std::size_t base = 0, traced = 0;
  for (auto _ : bm) {
    for (int b : {0, 1, 2}) {
      const Stopwatch t0;
      for (std::size_t k = 0; k < kStretch; ++k) {
        const Ray* rays = s.outside.data() + batch_start(s, base + k);
        auto run = [&](std::size_t begin, std::size_t end) {
          DenormalsZeroScope denormals;
          for (std::size_t i = begin; i < end; ++i) trace(s, b, rays[i]);
        };
        if (threads == 1)
          run(0, kBatch);
        else
          parallel_for(kBatch, 256, run);
      }
      seconds[b] += t0.seconds();
    }
    traced += kStretch * kBatch;
    base += kStretch;
  }
  bm.counters["disks_vs_discs"] = seconds[1] / seconds[0];
  bm.counters["smooth_vs_discs"] = seconds[1] / seconds[2];
  for (int b : {0, 1, 2})
    bm.counters[std::string(backend_name(b)) + "_ns"] = 1e9 * seconds[b] / double(traced);
  bm.SetLabel(cloud_name(int(bm.range(0))));
}
BENCHMARK(BM_Ratio)->ArgsProduct({{0, 1, 3}, {1, 2}})->UseRealTime()->Unit(benchmark::kMillisecond);

// The share of smooth-surface hits that lie on the surface (|f| <= 1e-9 x the median radius,
// f evaluated over every splat within the largest radius) rather than on the disk they fell
// back to (SplatCloud::surface_hit), over the first 20,000 outside rays that hit.
void BM_SmoothSurface(benchmark::State& bm) {
  Bench& s = bench(int(bm.range(0)));
  const SplatCloud& cloud = *s.smooth_cloud;
  std::vector<glm::dvec3> centres(cloud.size());
  std::vector<float> radii(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    centres[i] = cloud.splat(i).centre;
    radii[i] = cloud.splat(i).radius;
  }
  const float max_r = *std::max_element(radii.begin(), radii.end());
  std::nth_element(radii.begin(), radii.begin() + std::ptrdiff_t(radii.size() / 2), radii.end());
  const double tol = 1e-9 * double(radii[radii.size() / 2]);
  const KdTree tree(centres);
  std::size_t hits = 0, on = 0;
  for (auto _ : bm) {
    std::vector<Neighbour> found;
    std::vector<std::uint32_t> candidates;
    for (std::size_t i = 0; i < s.outside.size() && hits < 20000; ++i) {
      const std::optional<HitRecord> h = s.scene[2]->intersect(s.outside[i]);
      if (!h) continue;
      ++hits;
      tree.radius(h->p, double(max_r), found);
      candidates.clear();
      for (const Neighbour& nb : found) candidates.push_back(nb.index);
      const std::optional<double> f = cloud.implicit(h->p, candidates);
      on += f && std::abs(*f) <= tol;
    }
  }
  bm.counters["on_surface_fraction"] = double(on) / double(hits);
  bm.counters["hits"] = double(hits);
  bm.SetLabel(label(int(bm.range(0)), 2));
}
BENCHMARK(BM_SmoothSurface)->DenseRange(0, 1)->Iterations(1)->Unit(benchmark::kMillisecond);

void BM_Packets(benchmark::State& bm) {
  Bench& s = bench(int(bm.range(0)));
  const int b = int(bm.range(1));
  const int width = int(bm.range(2));
  const Scene& scene = *s.scene[b];
  std::size_t base = 0, traced = 0;
  std::vector<std::optional<HitRecord>> hits(kBatch);
  std::vector<bench::EmbreeDiscs::Hit> disc_hits(kBatch);
  for (auto _ : bm) {
    if (b == 1) {  // Embree's discs: plain rtcIntersect8 (width 8)
      DenormalsZeroScope denormals;
      for (std::size_t i = 0; i < kBatch; i += 8)
        s.discs->intersect8(s.outside.data() + base + i, int(std::min<std::size_t>(8, kBatch - i)),
                            disc_hits.data() + i);
      benchmark::DoNotOptimize(disc_hits.data());
    } else {
      scene.intersect(std::span<const Ray>(s.outside.data() + base, kBatch), hits, width);
      benchmark::DoNotOptimize(hits.data());
    }
    traced += kBatch;
    base += kBatch;
    if (base + kBatch > s.outside.size()) base = 0;
  }
  bm.SetItemsProcessed(std::int64_t(traced));
  bm.counters["ns_per_ray"] = benchmark::Counter(
      double(traced) * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  bm.SetLabel(label(int(bm.range(0)), b));
}
BENCHMARK(BM_Packets)
    ->ArgsProduct({{0, 1}, {0, 1}, {8}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

void BM_Watertight(benchmark::State& bm) {
  Bench& s = bench(int(bm.range(0)));
  const int b = int(bm.range(1));
  const Scene& scene = *s.scene[b];
  std::vector<std::uint8_t> leak(s.inside.size());
  for (auto _ : bm)
    parallel_for(s.inside.size(), 4096, [&](std::size_t begin, std::size_t end) {
      DenormalsZeroScope denormals;
      for (std::size_t i = begin; i < end; ++i) leak[i] = !scene.intersect(s.inside[i]);
    });
  std::size_t leaks = 0, bottom = 0;
  for (std::size_t i = 0; i < leak.size(); ++i) {
    leaks += leak[i];
    if (!s.inside_bottom.empty()) bottom += leak[i] && s.inside_bottom[i];
  }
  bm.counters["leak_fraction"] = double(leaks) / double(s.inside.size());
  bm.counters["leaks"] = double(leaks);
  if (!s.inside_bottom.empty()) bm.counters["leaks_bottom"] = double(bottom);
  if (s.fill_points) {
    bm.counters["fill_points"] = double(s.fill_points);
    bm.counters["fill_s"] = s.fill_s;
  }
  bm.SetLabel(label(int(bm.range(0)), b));
}
BENCHMARK(BM_Watertight)
    ->ArgsProduct({{0, 1, 2}, {0, 1}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

// Where the time of a kDisks hit goes, per ray (wall, one thread), each part on the same
// kStretch batches of the outside rays in turn (as BM_Ratio): query_ns (SplatCloud::closest_hit
// alone), tested_ns (closest_hit collecting the clusters it tested, then surface_hit shading from
// them where the hit cluster allows it), rows_ns (closest_hit, then surface_hit from the neighbour
// rows), discs_ns (Embree's discs, plain rtcIntersect1: the baseline), scene_ns (ours through
// Scene::intersect with SplatShading::kDisks: the tested path plus Embree's dispatch of the user
// primitive and the record's fields).
void BM_Shading(benchmark::State& bm) {
  Bench& s = bench(int(bm.range(0)));
  SplatCloud cloud = *s.smooth_cloud;
  cloud.set_surface(SplatOptions::Surface::kDisks);
  double seconds[5] = {0, 0, 0, 0, 0};
  std::size_t base = 0, traced = 0;
  for (auto _ : bm) {
    DenormalsZeroScope denormals;
    for (int part = 0; part < 5; ++part) {
      const Stopwatch t0;
      for (std::size_t k = 0; k < kStretch; ++k) {
        const Ray* rays = s.outside.data() + batch_start(s, base + k);
        for (std::size_t i = 0; i < kBatch; ++i) {
          if (part >= 3) {
            trace(s, part == 3 ? 1 : 0, rays[i]);
            continue;
          }
          SplatCloud::Tested tested;
          SplatCloud::Tested* t = part == 1 ? &tested : nullptr;
          const std::optional<SplatCloud::SplatHit> h = cloud.closest_hit(rays[i], rays[i].tfar, t);
          if (part == 0 || !h) {
            benchmark::DoNotOptimize(h);
            continue;
          }
          HitRecord rec;
          cloud.surface_hit(h->splat, rays[i], h->t, rec, t);
          benchmark::DoNotOptimize(rec);
        }
      }
      seconds[part] += t0.seconds();
    }
    traced += kStretch * kBatch;
    base += kStretch;
  }
  const char* names[5] = {"query_ns", "tested_ns", "rows_ns", "discs_ns", "scene_ns"};
  for (int part = 0; part < 5; ++part)
    bm.counters[names[part]] = 1e9 * seconds[part] / double(traced);
  bm.SetLabel(cloud_name(int(bm.range(0))));
}
BENCHMARK(BM_Shading)->Arg(0)->Arg(1)->Arg(3)->UseRealTime()->Unit(benchmark::kMillisecond);

// Per hit of the first 20,000 outside rays that hit: clusters the query tested, whether the hit
// cluster shades from them (shade_tested), the hit cluster's row (clusters, 64-byte lines of
// offsets), and the splats whose ball holds the hit point and the clusters they are in.
void BM_Counts(benchmark::State& bm) {
  Bench& s = bench(int(bm.range(0)));
  const SplatCloud& cloud = *s.smooth_cloud;
  double hits = 0, tested_n = 0, shade_tested = 0, row = 0, row_lines = 0, covering = 0,
         covering_clusters = 0;
  for (auto _ : bm) {
    for (std::size_t i = 0; i < s.outside.size() && hits < 20000; ++i) {
      const Ray& r = s.outside[i];
      SplatCloud::Tested tested;
      const std::optional<SplatCloud::SplatHit> h = cloud.closest_hit(r, r.tfar, &tested);
      if (!h) continue;
      ++hits;
      tested_n += tested.count;
      const std::size_t c = h->splat / splat_inspect::kClusterSize;
      shade_tested += splat_inspect::shade_tested(cloud, c);
      const glm::dvec3 x = r.origin + h->t * r.dir;
      const std::vector<std::uint32_t> nr = splat_inspect::neighbours(cloud, c);
      row += double(nr.size());
      row_lines += double(splat_inspect::row_lines(cloud, c));
      for (std::uint32_t d : nr) {
        bool any = false;
        for (std::size_t j = d * splat_inspect::kClusterSize;
             j < d * splat_inspect::kClusterSize + splat_inspect::cluster_size(cloud, d); ++j) {
          const SplatCloud::Splat& sp = cloud.splat(j);
          if (glm::length(x - sp.centre) < double(sp.radius)) {
            ++covering;
            any = true;
          }
        }
        covering_clusters += any;
      }
    }
  }
  bm.counters["tested_clusters"] = tested_n / hits;
  bm.counters["shade_tested"] = shade_tested / hits;
  bm.counters["row_clusters"] = row / hits;
  bm.counters["row_lines"] = row_lines / hits;
  bm.counters["covering_splats"] = covering / hits;
  bm.counters["covering_clusters"] = covering_clusters / hits;
  bm.SetLabel(cloud_name(int(bm.range(0))));
}
BENCHMARK(BM_Counts)->Arg(0)->Arg(1)->Arg(3)->Iterations(1);

// SplatCloud::closest_hits (traversals interleaved, SplatCloud::kInFlight at a time) against
// closest_hit one ray after the other, each part on its own batch in turn, the clusters tested
// collected as a Scene does: single_ns, stream_ns (the whole batch in one call) and group8_ns
// (calls of 8 rays, as a Scene's packets of 8), per ray (wall, one thread).
void BM_Interleaved(benchmark::State& bm) {
  Bench& s = bench(int(bm.range(0)));
  SplatCloud cloud = *s.smooth_cloud;
  cloud.set_surface(SplatOptions::Surface::kDisks);
  double seconds[3] = {0, 0, 0};
  std::size_t base = 0, traced = 0;
  std::vector<SplatCloud::Query> q(kBatch);
  std::vector<SplatCloud::Tested> tested(kBatch);
  for (auto _ : bm) {
    DenormalsZeroScope denormals;
    for (int part = 0; part < 3; ++part) {
      const Ray* rays = s.outside.data() + batch_start(s, base + std::size_t(part));
      const Stopwatch t0;
      if (part == 0) {
        for (std::size_t i = 0; i < kBatch; ++i) {
          benchmark::DoNotOptimize(cloud.closest_hit(rays[i], rays[i].tfar, &tested[i]));
        }
      } else {
        for (std::size_t i = 0; i < kBatch; ++i) q[i] = {&rays[i], rays[i].tfar, &tested[i], {}};
        const std::size_t g = part == 1 ? kBatch : 8;
        for (std::size_t i = 0; i < kBatch; i += g)
          cloud.closest_hits(std::span<SplatCloud::Query>(q.data() + i, g));
        benchmark::DoNotOptimize(q.data());
      }
      seconds[part] += t0.seconds();
    }
    traced += kBatch;
    ++base;
  }
  const char* names[3] = {"single_ns", "stream_ns", "group8_ns"};
  for (int part = 0; part < 3; ++part)
    bm.counters[names[part]] = 1e9 * seconds[part] / double(traced);
  bm.SetLabel(cloud_name(int(bm.range(0))));
}
BENCHMARK(BM_Interleaved)->Arg(0)->Arg(1)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace speclink

BENCHMARK_MAIN();
