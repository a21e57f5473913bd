// KD-tree k-nearest-neighbour queries: speclink::KdTree (FLANN inside) against nanoflann.
//
// Clouds: 1M points uniform in a cube and 1M points uniform on a sphere, each in random order and
// in a spatially coherent order (Morton-sorted, like a scan's own order). Queries: every 10th
// point of the cloud (100k), k = 16, the query point included. Both libraries index the same
// float data (offsets from the bounding-box centre); setup checks that they find the same
// distances. Leaf sizes: ours KdTree::kDefaultLeafSize, nanoflann 10. Environment overrides for
// tuning: SPECLINK_KD_K, SPECLINK_KD_LEAF, SPECLINK_NANO_LEAF.
//
// Benchmark arguments: dataset (0 cube/random, 1 sphere/random, 2 cube/sorted, 3 sphere/sorted)
// [, threads]. The nanoflann and SpeclinkSingle forms loop over the queries in the given order
// (the 2-thread nanoflann form splits that loop in blocks over TBB); SpeclinkBatch is
// KdTree::knn_batch, which also reorders the queries spatially. Counters:
//   ns_per_query  wall time per query (all threads together for the parallel forms)
//   ratio         this benchmark's ns_per_query / nanoflann's with as many threads, measured
//                 earlier in the same process (BM_Knn_Nanoflann runs first)
// BM_Knn_Interleaved alternates single-query loops of both libraries (one thread, thread CPU
// time) for a ratio that holds up when other processes load the machine.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>
#include <nanoflann.hpp>

#include "cloud/wild_clouds.h"
#include "speclink/cloud/kd_tree.h"
#include "speclink/core/morton.h"
#include "speclink/core/parallel.h"
#include "speclink/io/cloud_io.h"

namespace speclink {
namespace {

constexpr std::size_t kPoints = 1'000'000;
constexpr std::size_t kQueries = 100'000;
// Environment overrides for tuning runs: SPECLINK_KD_K (k), SPECLINK_KD_LEAF (our leaf size),
// SPECLINK_NANO_LEAF (nanoflann's).
int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v ? std::atoi(v) : fallback;
}
const int kK = env_int("SPECLINK_KD_K", 16);
constexpr std::size_t kGrain = 256;

enum Shape : int { kCube = 0, kSphere = 1 };
// Datasets: shape + 2 * sorted.
const char* dataset_name(int dataset) {
  static const char* const kNames[] = {"cube/random", "sphere/random", "cube/sorted",
                                       "sphere/sorted"};
  return kNames[dataset];
}

// Sorts points along a Morton curve (as a real scan's order would be).
void morton_sort(std::vector<glm::dvec3>& p) {
  const std::vector<std::uint32_t> order = morton_order(p);
  std::vector<glm::dvec3> sorted(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) sorted[i] = p[order[i]];
  p = std::move(sorted);
}

std::vector<glm::dvec3> make_cloud(int dataset) {
  const int shape = dataset % 2;
  std::mt19937_64 rng(shape == kCube ? 42 : 43);
  std::vector<glm::dvec3> p(kPoints);
  if (shape == kCube) {
    std::uniform_real_distribution<double> u(0.0, 100.0);
    for (glm::dvec3& x : p) x = {u(rng), u(rng), u(rng)};
  } else {
    std::normal_distribution<double> g;
    for (glm::dvec3& x : p) {
      glm::dvec3 d;
      do d = {g(rng), g(rng), g(rng)};
      while (glm::dot(d, d) < 1e-12);
      x = glm::dvec3(50.0) + 50.0 * glm::normalize(d);
    }
  }
  if (dataset >= 2) morton_sort(p);
  return p;
}

// nanoflann's view of the float offsets.
struct FloatCloud {
  const std::vector<float>* xyz;
  std::size_t kdtree_get_point_count() const { return xyz->size() / 3; }
  float kdtree_get_pt(std::uint32_t i, std::size_t d) const { return (*xyz)[3 * i + d]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};
using NanoTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, FloatCloud, float>,
                                        FloatCloud, 3, std::uint32_t>;
const int kNanoLeaf = env_int("SPECLINK_NANO_LEAF", 10);

struct Data {
  std::vector<glm::dvec3> points;
  std::vector<glm::dvec3> queries;  // every 10th point
  std::vector<float> xyz;           // float offsets from the tree's centre
  std::vector<float> query_xyz;
  FloatCloud adaptor{&xyz};
  std::unique_ptr<KdTree> tree;
  std::unique_ptr<NanoTree> nano;
};

int our_leaf() { return env_int("SPECLINK_KD_LEAF", KdTree::kDefaultLeafSize); }

Data& data(int dataset) {
  static std::map<int, std::unique_ptr<Data>> cache;
  std::unique_ptr<Data>& d = cache[dataset];
  if (d) return *d;
  d = std::make_unique<Data>();
  d->points = make_cloud(dataset);
  for (std::size_t i = 0; i < kQueries; ++i) d->queries.push_back(d->points[i * 10]);
  d->tree = std::make_unique<KdTree>(d->points, our_leaf());
  const glm::dvec3 c = d->tree->centre();
  for (const glm::dvec3& p : d->points)
    for (int a = 0; a < 3; ++a) d->xyz.push_back(static_cast<float>(p[a] - c[a]));
  for (std::size_t i = 0; i < kQueries; ++i)
    d->query_xyz.insert(d->query_xyz.end(), &d->xyz[30 * i], &d->xyz[30 * i + 3]);
  d->nano = std::make_unique<NanoTree>(3, d->adaptor,
                                       nanoflann::KDTreeSingleIndexAdaptorParams(kNanoLeaf));
  // Both must find the same distances (indices may differ on ties).
  std::vector<Neighbour> ours;
  std::vector<std::uint32_t> idx(kK);
  std::vector<float> dist(kK);
  for (std::size_t i = 0; i < kQueries; i += 997) {
    d->tree->knn(d->queries[i], kK, ours);
    nanoflann::KNNResultSet<float, std::uint32_t> rs(kK);
    rs.init(idx.data(), dist.data());
    d->nano->findNeighbors(rs, &d->query_xyz[3 * i], nanoflann::SearchParams());
    for (int j = 0; j < kK; ++j) {
      if (ours[j].dist2 != dist[j]) {
        std::fprintf(stderr, "mismatch: %s query %zu rank %d: %g vs %g\n", dataset_name(dataset), i,
                     j, ours[j].dist2, dist[j]);
        std::abort();
      }
    }
  }
  return *d;
}

void set_per_query(benchmark::State& state, std::size_t queries) {
  state.counters["ns_per_query"] =
      benchmark::Counter(double(queries) * 1e-9, benchmark::Counter::kIsIterationInvariantRate |
                                                     benchmark::Counter::kInvert);
}

// nanoflann's ns/query per (dataset, threads), from its benchmarks earlier in this run.
std::map<std::pair<int, int>, double>& nano_ns() {
  static std::map<std::pair<int, int>, double> m;
  return m;
}

// CPU time of the calling thread: not inflated by other processes taking the core.
double thread_cpu_ns() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e9 + double(t.tv_nsec);
}

double elapsed_ns(const std::chrono::steady_clock::time_point& t0) {
  return std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
}

// Times the benchmark loop by hand (wall clock) so that ns/query can be remembered/compared.
template <class Pass>
double run_passes(benchmark::State& state, Pass pass) {
  double total = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    pass();
    const double ns = elapsed_ns(t0);
    total += ns;
    state.SetIterationTime(ns * 1e-9);
  }
  return total / (double(state.iterations()) * kQueries);
}

void report_ratio(benchmark::State& state, int dataset, int threads, double ns) {
  auto it = nano_ns().find({dataset, threads});
  if (it != nano_ns().end()) state.counters["ratio"] = ns / it->second;
}

// ---------------------------------------------------------------------------------------------
void nano_pass(const Data& d, std::size_t begin, std::size_t end, std::uint32_t* out_idx,
               float* out_dist) {
  for (std::size_t i = begin; i < end; ++i) {
    nanoflann::KNNResultSet<float, std::uint32_t> rs(kK);
    rs.init(out_idx + i * kK, out_dist + i * kK);
    d.nano->findNeighbors(rs, &d.query_xyz[3 * i], nanoflann::SearchParams());
  }
}

void BM_Knn_Nanoflann(benchmark::State& state) {
  const int dataset = int(state.range(0));
  const int threads = int(state.range(1));
  const Data& d = data(dataset);
  std::vector<std::uint32_t> idx(kQueries * kK);
  std::vector<float> dist(kQueries * kK);
  ThreadLimit limit(threads);
  const double ns = run_passes(state, [&] {
    if (threads == 1) {
      nano_pass(d, 0, kQueries, idx.data(), dist.data());
    } else {
      parallel_for(kQueries, kGrain, [&](std::size_t b, std::size_t e) {
        nano_pass(d, b, e, idx.data(), dist.data());
      });
    }
    benchmark::DoNotOptimize(idx.data());
  });
  nano_ns()[{dataset, threads}] = ns;
  set_per_query(state, kQueries);
  state.SetLabel(std::string(dataset_name(dataset)) + (threads == 1 ? " loop" : " tbb"));
}

void BM_Knn_SpeclinkSingle(benchmark::State& state) {
  const int dataset = int(state.range(0));
  const Data& d = data(dataset);
  std::vector<Neighbour> out;
  std::vector<std::uint32_t> idx(kQueries * kK);
  const double ns = run_passes(state, [&] {
    for (std::size_t i = 0; i < kQueries; ++i) {
      d.tree->knn(d.queries[i], kK, out);
      idx[i * kK] = out[kK - 1].index;
    }
    benchmark::DoNotOptimize(idx.data());
  });
  set_per_query(state, kQueries);
  report_ratio(state, dataset, 1, ns);
  state.SetLabel(std::string(dataset_name(dataset)) + " loop");
}

void BM_Knn_SpeclinkBatch(benchmark::State& state) {
  const int dataset = int(state.range(0));
  const int threads = int(state.range(1));
  const Data& d = data(dataset);
  NeighbourTable table;
  ThreadLimit limit(threads);
  const double ns = run_passes(state, [&] {
    d.tree->knn_batch(d.queries, kK, table);
    benchmark::DoNotOptimize(table.index.data());
  });
  set_per_query(state, kQueries);
  report_ratio(state, dataset, threads, ns);
  state.SetLabel(std::string(dataset_name(dataset)) + " knn_batch");
}

// Alternates one single-query loop of each library per iteration (one thread), timed in thread
// CPU time. Counters: mean and best ns/query of each, and their ratios (ours / nanoflann); the
// best-of ratio is the one least disturbed by other load on the machine.
void BM_Knn_Interleaved(benchmark::State& state) {
  const int dataset = int(state.range(0));
  const Data& d = data(dataset);
  std::vector<Neighbour> out;
  std::vector<std::uint32_t> idx(kQueries * kK);
  std::vector<float> dist(kQueries * kK);
  double ours = 0, nano = 0;
  double ours_best = 1e300, nano_best = 1e300;
  for (auto _ : state) {
    const double t0 = thread_cpu_ns();
    for (std::size_t i = 0; i < kQueries; ++i) {
      d.tree->knn(d.queries[i], kK, out);
      idx[i * kK] = out[kK - 1].index;
    }
    const double t1 = thread_cpu_ns();
    nano_pass(d, 0, kQueries, idx.data(), dist.data());
    const double t2 = thread_cpu_ns();
    const double a = t1 - t0, b = t2 - t1;
    benchmark::DoNotOptimize(idx.data());
    ours += a;
    nano += b;
    ours_best = std::min(ours_best, a);
    nano_best = std::min(nano_best, b);
    state.SetIterationTime((a + b) * 1e-9);
  }
  const double n = double(state.iterations()) * kQueries;
  state.counters["ns_ours"] = ours / n;
  state.counters["ns_nanoflann"] = nano / n;
  state.counters["ratio"] = ours / nano;
  state.counters["best_ns_ours"] = ours_best / kQueries;
  state.counters["best_ns_nanoflann"] = nano_best / kQueries;
  state.counters["best_ratio"] = ours_best / nano_best;
  state.SetLabel(dataset_name(dataset));
}

void BM_Build_Speclink(benchmark::State& state) {
  const Data& d = data(int(state.range(0)));
  const int leaf = our_leaf();
  for (auto _ : state) {
    KdTree tree(d.points, leaf);
    benchmark::DoNotOptimize(tree.size());
  }
  state.SetLabel(dataset_name(int(state.range(0))));
}

void BM_Build_Nanoflann(benchmark::State& state) {
  const Data& d = data(int(state.range(0)));
  for (auto _ : state) {
    NanoTree tree(3, d.adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(kNanoLeaf));
    benchmark::DoNotOptimize(&tree);
  }
  state.SetLabel(dataset_name(int(state.range(0))));
}

// nanoflann first: the speclink benchmarks take their ratio from it.
// Coincident points: every point's 16 nearest (itself included, 2 threads) in a Kinect frame as
// PCL's tools write it (milk_cartoon_all_small_clorox.pcd unorganized), the same frame with its
// 65,793 empty pixels stored as 0,0,0, and 50k copies of one point beside a 20k-point plane.
void BM_Knn_Coincident(benchmark::State& state) {
  static const PointCloud frame =
      read_cloud(SPECLINK_DATA_DIR "/pcl/milk_cartoon_all_small_clorox.pcd");
  const int c = int(state.range(0));
  const PointCloud cloud = c == 0   ? test::unorganized(frame)
                           : c == 1 ? test::with_zero_pixels(frame)
                                    : test::copies_and_plane(50000, 20000);
  static const char* const kNames[] = {"clean frame", "frame + zero pixels",
                                       "50k copies + 20k plane"};
  ThreadLimit limit(2);
  const KdTree tree(cloud.positions);
  NeighbourTable table;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    tree.knn_self(16, SelfMatch::kInclude, table);
    state.SetIterationTime(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    benchmark::DoNotOptimize(table.index.data());
  }
  state.SetLabel(kNames[c]);
  state.counters["points"] = double(cloud.size());
}

BENCHMARK(BM_Knn_Coincident)
    ->DenseRange(0, 2)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_Knn_Nanoflann)
    ->ArgsProduct({{0, 1, 2, 3}, {1, 2}})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Knn_SpeclinkSingle)->DenseRange(0, 3)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Knn_SpeclinkBatch)
    ->ArgsProduct({{0, 1, 2, 3}, {1, 2}})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Knn_Interleaved)->DenseRange(0, 3)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Build_Speclink)->DenseRange(0, 3)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Build_Nanoflann)->DenseRange(0, 3)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace speclink

BENCHMARK_MAIN();
