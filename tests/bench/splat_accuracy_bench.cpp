// Splat accuracy against the analytic shape it samples (issue 4): a unit sphere sampled
// uniformly with N = 1e4, 3e4, 1e5, 3e5, 1e6 points, jet normals (k = 20, with shape operators)
// oriented outward (sign of n . p), SplatCloud::from_estimates on the smooth surface (default)
// and on the disks, one Scene each. 200k incoherent rays (origins on the radius-3 sphere aimed at
// random points of the unit ball, so all hit the analytic sphere) traced single-threaded:
//   dist_*    | |p| - 1 |, distance of the splat hit to the analytic sphere
//   hit_*     | p - p* |, distance to the analytic ray-sphere hit p*
//   normal_*  angle between the shading normal ns and the analytic normal p / |p| (degrees)
// as mean / RMS / max, plus ns per ray, build time (splats + BVH, normals not included) and the
// fraction of rays that miss the cloud. Writes CSV to the path given as the first non-flag
// argument (or --csv=PATH; default: next to --benchmark_out, else ./splat_accuracy.csv).
// Plot: /usr/bin/python3 scripts/plot_splat_accuracy.py CSV PNG.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "bench/bench_util.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/surface_samples.h"
#include "speclink/geometry/denormals.h"
#include "speclink/geometry/scene.h"
#include "speclink/geometry/splat_cloud.h"

namespace speclink {
namespace {

using bench::random_unit;

using Clock = std::chrono::steady_clock;

struct Stat {
  double sum = 0, sum2 = 0, max = 0;
  std::size_t n = 0;
  void add(double v) {
    sum += v;
    sum2 += v * v;
    max = std::max(max, v);
    ++n;
  }
  double mean() const { return n ? sum / double(n) : 0.0; }
  double rms() const { return n ? std::sqrt(sum2 / double(n)) : 0.0; }
};

// Analytic first hit of the unit sphere (the ray starts outside).
std::optional<glm::dvec3> sphere_hit(const Ray& r) {
  const double b = glm::dot(r.origin, r.dir), c = glm::dot(r.origin, r.origin) - 1.0;
  const double disc = b * b - c;
  if (disc < 0) return std::nullopt;
  const double t = -b - std::sqrt(disc);
  return r.origin + t * r.dir;
}

int run(const std::string& csv_path) {
  constexpr std::size_t kRays = 200'000;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Ray> rays(kRays);
  for (Ray& r : rays) {
    const glm::dvec3 o = 3.0 * random_unit(rng);
    r = {o, glm::normalize(std::cbrt(u(rng)) * random_unit(rng) - o)};
  }
  std::FILE* f = std::fopen(csv_path.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "cannot write %s\n", csv_path.c_str());
    return 1;
  }
  std::fprintf(
      f,
      "surface,n,splats,build_s,ns_per_ray,miss_fraction,dist_mean,dist_rms,dist_max,hit_mean,"
      "hit_rms,hit_max,normal_mean_deg,normal_rms_deg,normal_max_deg\n");
  std::printf("%7s %8s %8s %8s %10s %10s %10s %10s %10s %9s %9s\n", "surface", "N", "build_s",
              "ns/ray", "miss", "dist_rms", "dist_max", "hit_rms", "hit_max", "n_rms_deg",
              "n_max_deg");
  for (const SplatOptions::Surface surface :
       {SplatOptions::Surface::kSmooth, SplatOptions::Surface::kDisks})
    for (std::size_t n : {10'000, 30'000, 100'000, 300'000, 1'000'000}) {
      const char* surface_name = surface == SplatOptions::Surface::kSmooth ? "smooth" : "disks";
      const PointCloud cloud =
          sample_surface(Surface::sphere(1.0), n, 0.0, Density::kUniform, 17, nullptr);
      NormalOptions options;
      options.k = 20;
      SurfaceEstimates est = estimate_normals(cloud, options);
      for (std::size_t i = 0; i < est.size(); ++i)
        if (glm::dot(glm::dvec3(est.normal[i]), cloud.positions[i]) < 0) est.flip(i);
      const auto t0 = Clock::now();
      SplatOptions splat_options;
      splat_options.surface = surface;
      SplatCloud splats = SplatCloud::from_estimates(cloud, est, splat_options);
      const std::size_t count = splats.size();
      Scene scene;
      scene.add(std::move(splats));
      scene.commit();
      const double build_s = std::chrono::duration<double>(Clock::now() - t0).count();

      std::vector<std::optional<HitRecord>> hits(kRays);
      const auto t1 = Clock::now();
      {
        DenormalsZeroScope denormals;
        for (std::size_t i = 0; i < kRays; ++i) hits[i] = scene.intersect(rays[i]);
      }
      const double ns = std::chrono::duration<double, std::nano>(Clock::now() - t1).count() / kRays;
      Stat dist, hit, normal;
      std::size_t misses = 0;
      for (std::size_t i = 0; i < kRays; ++i) {
        const std::optional<glm::dvec3> want = sphere_hit(rays[i]);
        if (!want) continue;
        if (!hits[i]) {
          ++misses;
          continue;
        }
        const glm::dvec3 p = hits[i]->p;
        dist.add(std::abs(glm::length(p) - 1.0));
        hit.add(glm::length(p - *want));
        const double c = std::clamp(glm::dot(hits[i]->ns, glm::normalize(p)), -1.0, 1.0);
        normal.add(std::acos(c) * 180.0 / M_PI);
      }
      const double miss = double(misses) / double(kRays);
      std::fprintf(f, "%s,%zu,%zu,%.4f,%.1f,%.3g,%.4g,%.4g,%.4g,%.4g,%.4g,%.4g,%.4g,%.4g,%.4g\n",
                   surface_name, n, count, build_s, ns, miss, dist.mean(), dist.rms(), dist.max,
                   hit.mean(), hit.rms(), hit.max, normal.mean(), normal.rms(), normal.max);
      std::fflush(f);
      std::printf("%7s %8zu %8.3f %8.0f %10.3g %10.3g %10.3g %10.3g %10.3g %9.4f %9.4f\n",
                  surface_name, n, build_s, ns, miss, dist.rms(), dist.max, hit.rms(), hit.max,
                  normal.rms(), normal.max);
      std::fflush(stdout);
    }
  std::fclose(f);
  std::printf("wrote %s\n", csv_path.c_str());
  return 0;
}

}  // namespace
}  // namespace speclink

int main(int argc, char** argv) {
  std::string csv, bench_out;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--csv=", 0) == 0)
      csv = a.substr(6);
    else if (a.rfind("--benchmark_out=", 0) == 0)
      bench_out = a.substr(16);
    else if (a.rfind("--", 0) != 0)
      csv = a;
  }
  if (csv.empty())
    csv = bench_out.empty()
              ? std::string("splat_accuracy.csv")
              : (std::filesystem::path(bench_out).parent_path() / "splat_accuracy.csv").string();
  return speclink::run(csv);
}
