// Normal and curvature estimation: speclink's PCA and jet estimators against PCL's
// NormalEstimationOMP on the same clouds, k and thread count, plus the 3x3 eigen solvers.
// Every run reports its accuracy against the analytic truth as counters; the summary at the
// end prints the time ratios the targets are stated in.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <sys/resource.h>
#include <glm/geometric.hpp>

#include "cloud/wild_clouds.h"
#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/local_fit.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/orientation.h"
#include "speclink/cloud/surface_samples.h"
#include "speclink/core/parallel.h"
#include "speclink/core/stopwatch.h"
#include "speclink/io/cloud_io.h"
#include "speclink/scene/cloud_object.h"

namespace speclink {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;
constexpr int kThreads = 2;

// --- test clouds with truth, built once

struct Truth {
  PointCloud cloud;
  std::vector<glm::dvec3> normal;
  std::vector<double> k1, k2;
  pcl::PointCloud<pcl::PointXYZ>::Ptr pcl_cloud;
};

const Truth& torus(std::size_t n, double noise = 0.0) {
  static std::map<std::pair<std::size_t, double>, Truth> cache;
  auto [it, fresh] = cache.try_emplace({n, noise});
  Truth& t = it->second;
  if (fresh) {
    t.cloud = sample_surface(Surface::torus(2.0, 0.7), n, noise, Density::kUniform, 1, &t.normal,
                             &t.k1, &t.k2);
    t.pcl_cloud.reset(new pcl::PointCloud<pcl::PointXYZ>);
    t.pcl_cloud->resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const glm::dvec3& p = t.cloud.positions[i];
      (*t.pcl_cloud)[i] = pcl::PointXYZ(float(p.x), float(p.y), float(p.z));
    }
  }
  return t;
}

// RMS angle (degrees) between unoriented normals and the truth; invalid ones count as 90.
template <class NormalOf>
double rms_angle_deg(const Truth& t, NormalOf normal_of) {
  double sum = 0.0;
  for (std::size_t i = 0; i < t.normal.size(); ++i) {
    const glm::dvec3 n = normal_of(i);
    const double len = glm::length(n);
    const double a = len > 0.5 && std::isfinite(len)
                         ? std::acos(std::min(1.0, std::abs(glm::dot(n, t.normal[i])) / len))
                         : std::numbers::pi / 2;
    sum += a * a;
  }
  return std::sqrt(sum / double(t.normal.size())) * kDeg;
}

// RMS of the mean-curvature error relative to the largest true principal curvature (percent),
// after orienting each estimate like the truth.
double rms_mean_curvature_error(const Truth& t, const SurfaceEstimates& e) {
  double sum = 0.0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    double rel = 1.0;
    if (e.status[i] == EstimateStatus::kOk) {
      const double side = glm::dot(glm::dvec3(e.normal[i]), t.normal[i]) >= 0 ? 1.0 : -1.0;
      const double h = side * e.mean_curvature(i), h_true = 0.5 * (t.k1[i] + t.k2[i]);
      rel = (h - h_true) / std::max(std::abs(t.k1[i]), std::abs(t.k2[i]));
    }
    sum += rel * rel;
  }
  return 100.0 * std::sqrt(sum / double(e.size()));
}

// Wall-clock and process CPU seconds (all threads) per iteration of each benchmark, for the
// summary. On a loaded machine the wall time of the parallel parts stretches more than that of
// sequential ones; CPU time does not.
std::map<std::string, double>& seconds() {
  static std::map<std::string, double> s;
  return s;
}
std::map<std::string, double>& cpu_seconds() {
  static std::map<std::string, double> s;
  return s;
}

double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// "name/arg0/arg1/..." of a run, the key of seconds().
std::string key(const char* name, const benchmark::State& state, int args) {
  std::string k = name;
  for (int i = 0; i < args; ++i) {
    k += '/';
    k += std::to_string(state.range(i));
  }
  return k;
}

// Times f per iteration; `setup` (untimed) runs before each.
template <class F, class Setup>
void timed(benchmark::State& state, const std::string& name, F&& f, Setup&& setup) {
  double total = 0.0, cpu = 0.0;
  int runs = 0;
  for (auto _ : state) {
    setup();
    const double c0 = process_cpu_seconds();
    const Stopwatch clock;
    f();
    const double s = clock.seconds();
    cpu += process_cpu_seconds() - c0;
    state.SetIterationTime(s);
    total += s;
    ++runs;
  }
  seconds()[name] = total / std::max(runs, 1);
  cpu_seconds()[name] = cpu / std::max(runs, 1);
  state.counters["cpu_s"] = cpu / std::max(runs, 1);
}
template <class F>
void timed(benchmark::State& state, const std::string& name, F&& f) {
  timed(state, name, std::forward<F>(f), [] {});
}

// --- speclink: tree + estimation

void BM_Speclink(benchmark::State& state, NormalOptions::Method method) {
  const std::size_t n = std::size_t(state.range(0));
  const int k = int(state.range(1));
  const double noise = double(state.range(2)) * 1e-5;
  const Truth& t = torus(n, noise);
  ThreadLimit limit(kThreads);
  NormalOptions options;
  options.method = method;
  options.k = k;
  SurfaceEstimates e;
  const char* name = method == NormalOptions::Method::kJet ? "jet" : "pca";
  timed(state, key(name, state, 3), [&] {
    e = estimate_normals(t.cloud, options);  // builds the tree too
    benchmark::DoNotOptimize(e.normal.data());
  });
  state.counters["rms_deg"] =
      rms_angle_deg(t, [&](std::size_t i) { return glm::dvec3(e.normal[i]); });
  if (e.has_curvature()) state.counters["H_err_pct"] = rms_mean_curvature_error(t, e);
  double mean_k = 0;
  for (std::uint16_t x : e.k_used) mean_k += x;
  state.counters["mean_k"] = mean_k / double(e.size());
  state.SetItemsProcessed(state.iterations() * std::int64_t(n));
}

void BM_SpeclinkJet(benchmark::State& s) { BM_Speclink(s, NormalOptions::Method::kJet); }
void BM_SpeclinkPca(benchmark::State& s) { BM_Speclink(s, NormalOptions::Method::kPca); }

// Only the tree, and only the neighbour queries, to see where the time goes.
void BM_SpeclinkTreeOnly(benchmark::State& state) {
  const Truth& t = torus(std::size_t(state.range(0)));
  ThreadLimit limit(kThreads);
  timed(state, key("tree", state, 1), [&] {
    KdTree tree(t.cloud.positions);
    benchmark::DoNotOptimize(&tree);
  });
}

void BM_SpeclinkKnnOnly(benchmark::State& state) {
  const Truth& t = torus(std::size_t(state.range(0)));
  ThreadLimit limit(kThreads);
  KdTree tree(t.cloud.positions);
  NeighbourTable table;
  timed(state, key("knn", state, 2), [&] {
    tree.knn_self(int(state.range(1)), SelfMatch::kInclude, table);
    benchmark::DoNotOptimize(table.index.data());
  });
}

// --- PCL NormalEstimationOMP, same k and threads, tree built inside compute()

void BM_Pcl(benchmark::State& state) {
  const std::size_t n = std::size_t(state.range(0));
  const int k = int(state.range(1));
  const double noise = double(state.range(2)) * 1e-5;
  const Truth& t = torus(n, noise);
  pcl::PointCloud<pcl::Normal> normals;
  timed(state, key("pcl", state, 3), [&] {
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(kThreads);
    ne.setInputCloud(t.pcl_cloud);
    ne.setSearchMethod(
        pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
    ne.setKSearch(k);
    ne.compute(normals);
    benchmark::DoNotOptimize(normals.data());
  });
  state.counters["rms_deg"] = rms_angle_deg(t, [&](std::size_t i) {
    const pcl::Normal& p = normals[i];
    return glm::dvec3(p.normal_x, p.normal_y, p.normal_z);
  });
  state.SetItemsProcessed(state.iterations() * std::int64_t(n));
}

// --- orientation: the spanning-tree propagation (kMst) and kOutward over the estimate of a
// noise-free torus, against that estimate's own time (BM_SpeclinkJet, same points, k 0 = auto)

void BM_Orient(benchmark::State& state) {
  const std::size_t n = std::size_t(state.range(0));
  const auto method = static_cast<OrientOptions::Method>(state.range(1));
  const Truth& t = torus(n);
  ThreadLimit limit(kThreads);
  const SurfaceEstimates estimated = estimate_normals(t.cloud);
  OrientOptions options;
  options.method = method;
  SurfaceEstimates e;
  std::size_t wrong = 0;
  timed(
      state, key("orient", state, 2), [&] { orient_normals(t.cloud, e, options); },
      [&] { e = estimated; });
  for (std::size_t i = 0; i < e.size(); ++i)
    wrong += glm::dot(glm::dvec3(e.normal[i]), t.normal[i]) < 0.0;
  state.SetLabel(std::string(to_string(method)));
  state.counters["facing_out"] = 1.0 - double(wrong) / double(e.size());
}

// --- coincident points: `speclink normals --k 16` (estimate and orient) on a Kinect frame whose
// empty pixels are stored as 0,0,0, against the same frame without them, and on runs of copies

const PointCloud& coincident_case(int c) {
  static std::map<int, PointCloud> cache;
  auto [it, fresh] = cache.try_emplace(c);
  if (fresh) {
    if (c <= 1) {
      const PointCloud frame =
          read_cloud(SPECLINK_DATA_DIR "/pcl/milk_cartoon_all_small_clorox.pcd");
      it->second = c == 0 ? test::unorganized(frame) : test::with_zero_pixels(frame);
    } else {
      it->second = test::copies_and_plane(50000, c == 2 ? 20000 : 0);
    }
  }
  return it->second;
}

const char* kCoincidentNames[] = {"clean frame", "frame + zero pixels", "50k copies + 20k plane",
                                  "50k copies"};

void BM_Coincident(benchmark::State& state) {
  const int c = int(state.range(0));
  const PointCloud& cloud = coincident_case(c);
  ThreadLimit limit(kThreads);
  CloudObjectOptions options;
  options.normals = CloudObjectOptions::Normals::kEstimate;
  options.estimate.k = 16;
  options.orient = OrientOptions{OrientOptions::Method::kMst};
  CloudReport report;
  timed(state, key("coincident", state, 1), [&] {
    CloudObject o = build_cloud_object(cloud, options);
    report = o.report;
    benchmark::DoNotOptimize(o.estimates.normal.data());
  });
  state.SetLabel(kCoincidentNames[c]);
  state.counters["points"] = double(cloud.size());
  state.counters["estimate_s"] = report.estimate_seconds;
  state.counters["orient_s"] = report.orient_seconds;
  state.counters["ok"] = double(report.status[0]);
}

// --- 3x3 symmetric eigen solvers: accuracy (printed once) and speed

// Covariance-like matrices: random rotations of spectra typical of neighbourhoods (planar,
// curved, noisy, collinear-ish, isotropic, close pairs).
std::vector<SymMat3> eigen_cases(std::vector<glm::dvec3>* spectra, std::vector<glm::dmat3>* rot) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<SymMat3> out;
  for (int i = 0; i < 4096; ++i) {
    glm::dvec3 a = glm::normalize(glm::dvec3(g(rng), g(rng), g(rng)));
    glm::dvec3 b(g(rng), g(rng), g(rng));
    b = glm::normalize(b - glm::dot(a, b) * a);
    const glm::dmat3 r(a, b, glm::cross(a, b));
    glm::dvec3 l;
    switch (i % 6) {
      case 0:
        l = {0.0, 0.5 + u(rng), 1.0};
        break;  // exact plane
      case 1:
        l = {1e-4 * u(rng), 0.5 + 0.5 * u(rng), 1.0};
        break;  // curved
      case 2:
        l = {0.1 * u(rng), 0.5 + 0.5 * u(rng), 1.0};
        break;  // noisy
      case 3:
        l = {1e-3 * u(rng), 1.0, 1.0 + 1e-6 * u(rng)};
        break;  // isotropic tangent
      case 4:
        l = {1e-6, 1e-6 * (1 + 1e-7 * u(rng)), 1.0};
        break;  // nearly collinear
      default:
        l = {u(rng), u(rng), u(rng)};
        break;  // anything
    }
    std::sort(&l[0], &l[0] + 3);
    glm::dmat3 d(0.0);
    d[0][0] = l[0], d[1][1] = l[1], d[2][2] = l[2];
    const glm::dmat3 m = r * d * glm::transpose(r);
    out.push_back({m[0][0], m[1][0], m[2][0], m[1][1], m[2][1], m[2][2]});
    spectra->push_back(l);
    rot->push_back(r);
  }
  return out;
}

const char* solver_name(EigenSolver s) {
  switch (s) {
    case EigenSolver::kAuto:
      return "auto";
    case EigenSolver::kDirect:
      return "direct";
    case EigenSolver::kJacobi:
      return "jacobi";
    case EigenSolver::kEigen:
      return "eigen_compute";
    case EigenSolver::kEigenDirect:
      return "eigen_computeDirect";
  }
  return "?";
}

void BM_Eigen3(benchmark::State& state) {
  const auto solver = static_cast<EigenSolver>(state.range(0));
  std::vector<glm::dvec3> spectra;
  std::vector<glm::dmat3> rot;
  const std::vector<SymMat3> cases = eigen_cases(&spectra, &rot);
  // Accuracy: worst residual |A v - l v| / |A| and worst angle of the smallest eigenvector
  // where it is well separated (l1 - l0 > 1e-3 l2).
  double residual = 0.0, angle = 0.0;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const SymEigen3 e = sym_eigen3(cases[i], solver);
    const glm::dmat3 a = cases[i].matrix();
    for (int j = 0; j < 3; ++j)
      residual = std::max(
          residual, glm::length(a * e.vectors[j] - e.values[j] * e.vectors[j]) / spectra[i][2]);
    if (spectra[i][1] - spectra[i][0] > 1e-3 * spectra[i][2])
      angle = std::max(angle, std::atan2(glm::length(glm::cross(e.vectors[0], rot[i][0])),
                                         std::abs(glm::dot(e.vectors[0], rot[i][0]))));
  }
  std::size_t j = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(sym_eigen3(cases[j], solver));
    j = (j + 1) % cases.size();
  }
  state.SetLabel(solver_name(solver));
  state.counters["max_residual"] = residual;
  state.counters["max_normal_angle_rad"] = angle;
}

// Args: points, k, noise in units of 1e-5 of the bbox diagonal.
BENCHMARK(BM_SpeclinkJet)->Args({50000, 16, 0})->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SpeclinkPca)->Args({50000, 16, 0})->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pcl)->Args({50000, 16, 0})->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SpeclinkTreeOnly)->Args({50000})->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SpeclinkKnnOnly)->Args({50000, 16})->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SpeclinkJet)
    ->Args({1000000, 16, 0})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);
BENCHMARK(BM_Pcl)
    ->Args({1000000, 16, 0})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);
BENCHMARK(BM_SpeclinkJet)
    ->Args({1000000, 0, 0})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
// Automatic scales (the default) on noisy clouds, and the fixed k that is best there.
BENCHMARK(BM_SpeclinkJet)
    ->Args({50000, 0, 125})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_SpeclinkJet)
    ->Args({50000, 256, 125})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_SpeclinkJet)
    ->Args({50000, 0, 600})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_SpeclinkJet)
    ->Args({50000, 256, 600})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_Pcl)
    ->Args({50000, 256, 600})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_Eigen3)->DenseRange(0, 4);
BENCHMARK(BM_SpeclinkJet)
    ->Args({200000, 0, 0})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK(BM_Orient)
    ->Args({200000, int(OrientOptions::Method::kMst)})
    ->Args({200000, int(OrientOptions::Method::kOutward)})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK(BM_Coincident)
    ->DenseRange(0, 3)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

void print_summary() {
  const auto& s = seconds();
  const auto& c = cpu_seconds();
  auto ratio = [&](const std::string& a, const std::string& b) {
    const auto ia = s.find(a), ib = s.find(b);
    if (ia == s.end() || ib == s.end() || ib->second <= 0) return;
    std::printf("  %-40s / %-26s = %.3f wall, %.3f CPU\n", a.c_str(), b.c_str(),
                ia->second / ib->second, c.at(a) / c.at(b));
  };
  std::printf("\nTime ratios (target: jet k=16 <= 0.5 x PCL):\n");
  ratio("jet/50000/16/0", "pcl/50000/16/0");
  ratio("pca/50000/16/0", "pcl/50000/16/0");
  ratio("jet/1000000/16/0", "pcl/1000000/16/0");
  ratio("jet/50000/256/600", "pcl/50000/256/600");
  std::printf("Auto scales against PCL at the best fixed k (target <= 1):\n");
  ratio("jet/50000/0/600", "pcl/50000/256/600");
  ratio("jet/50000/0/125", "pcl/50000/256/600");
  std::printf("Orientation against the estimate (target < 1):\n");
  ratio("orient/200000/" + std::to_string(int(OrientOptions::Method::kMst)), "jet/200000/0/0");
  ratio("orient/200000/" + std::to_string(int(OrientOptions::Method::kOutward)), "jet/200000/0/0");
  std::printf("Coincident points (target: <= 2x the clean frame; 50k copies + plane <= 3 s):\n");
  ratio("coincident/1", "coincident/0");
  for (const char* name : {"coincident/2", "coincident/3"})
    if (s.count(name)) std::printf("  %-50s %.3f s\n", name, s.at(name));
  const auto m = s.find("jet/1000000/16/0");
  if (m != s.end())
    std::printf("1M points, jet k=16, 2 threads: %.3f s (target < 2 s)\n", m->second);
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("peak resident memory of this benchmark process: %.0f MB\n",
              double(usage.ru_maxrss) / 1024.0);
}

}  // namespace
}  // namespace speclink

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  speclink::print_summary();
  benchmark::Shutdown();
  return 0;
}
