// PLY reading: speclink::read_ply against pcl::io::loadPLYFile<pcl::PointNormal>.
//
// Data: 1M points, float x y z nx ny nz, uniform in a cube with random unit normals, written
// once by speclink::write_ply into a temporary folder as binary_little_endian (24 MB) and ascii.
// Both readers read the same files from the page cache. Benchmark argument: 0 binary, 1 ascii.
// Counters:
//   ms     wall time per read
//   ratio  speclink's ms / PCL's ms for the same file, PCL measured earlier in the same process
// BM_ReadPly_Interleaved alternates one read of each per iteration and reports the medians and
// their ratio, which is robust against other load on the machine.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <pcl/console/print.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <glm/geometric.hpp>

#include "speclink/io/ply.h"

namespace speclink {
namespace {

constexpr std::size_t kPoints = 1'000'000;

const char* encoding_name(int which) { return which == 0 ? "binary" : "ascii"; }

// The two files, written on first use and removed at exit.
class Files {
 public:
  static const Files& get() {
    static const Files files;
    return files;
  }
  const std::filesystem::path& path(int which) const { return which == 0 ? binary_ : ascii_; }
  const PointCloud& cloud() const { return cloud_; }

  ~Files() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

 private:
  Files() {
    dir_ = std::filesystem::temp_directory_path() /
           ("speclink-ply-bench-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    std::mt19937 rng(42);
    std::uniform_real_distribution<float> coord(-50.0f, 50.0f), unit(-1.0f, 1.0f);
    cloud_.positions.reserve(kPoints);
    cloud_.normals.reserve(kPoints);
    for (std::size_t i = 0; i < kPoints; ++i) {
      cloud_.positions.emplace_back(coord(rng), coord(rng), coord(rng));
      glm::vec3 n(unit(rng), unit(rng), unit(rng));
      cloud_.normals.push_back(glm::length(n) > 1e-3f ? glm::normalize(n) : glm::vec3(0, 0, 1));
    }
    binary_ = dir_ / "cloud_binary.ply";
    ascii_ = dir_ / "cloud_ascii.ply";
    write_ply(binary_, cloud_, PlyEncoding::kBinaryLittleEndian);
    write_ply(ascii_, cloud_, PlyEncoding::kAscii);
    std::fprintf(stderr, "ply_bench: %zu points; binary %.1f MB, ascii %.1f MB in %s\n", kPoints,
                 std::filesystem::file_size(binary_) / 1e6,
                 std::filesystem::file_size(ascii_) / 1e6, dir_.c_str());
  }

  std::filesystem::path dir_, binary_, ascii_;
  PointCloud cloud_;
};

// Both readers must see the same data, or the comparison means nothing.
void check_pcl(const pcl::PointCloud<pcl::PointNormal>& pcl_cloud, benchmark::State& state) {
  const PointCloud& ref = Files::get().cloud();
  const std::size_t last = kPoints - 1;
  if (pcl_cloud.size() != kPoints ||
      pcl_cloud[last].x != static_cast<float>(ref.positions[last].x) ||
      pcl_cloud[last].normal_z != ref.normals[last].z) {
    state.SkipWithError("PCL read different data");
  }
}
void check_ours(const PointCloud& cloud, benchmark::State& state) {
  const PointCloud& ref = Files::get().cloud();
  if (cloud.size() != kPoints || cloud.positions.back() != ref.positions.back() ||
      cloud.normals.back() != ref.normals.back()) {
    state.SkipWithError("speclink read different data");
  }
}

double pcl_ms[2] = {0, 0};  // per encoding, from BM_ReadPly_Pcl

double elapsed_ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

void BM_ReadPly_Pcl(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  const std::string path = Files::get().path(which).string();
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  double total = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    pcl::PointCloud<pcl::PointNormal> cloud;
    if (pcl::io::loadPLYFile(path, cloud) != 0) state.SkipWithError("PCL failed");
    total += elapsed_ms(start);
    check_pcl(cloud, state);
  }
  pcl_ms[which] = total / static_cast<double>(state.iterations());
  state.counters["ms"] = pcl_ms[which];
  state.SetLabel(encoding_name(which));
}

void BM_ReadPly_Speclink(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  const std::filesystem::path& path = Files::get().path(which);
  double total = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    const PointCloud cloud = read_ply(path);
    total += elapsed_ms(start);
    check_ours(cloud, state);
    benchmark::DoNotOptimize(cloud.positions.data());
  }
  const double ms = total / static_cast<double>(state.iterations());
  state.counters["ms"] = ms;
  if (pcl_ms[which] > 0) state.counters["ratio"] = ms / pcl_ms[which];
  state.SetLabel(encoding_name(which));
}

void BM_ReadPly_Interleaved(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  const std::filesystem::path& path = Files::get().path(which);
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  std::vector<double> ours, theirs;
  for (auto _ : state) {
    auto start = std::chrono::steady_clock::now();
    {
      const PointCloud cloud = read_ply(path);
      benchmark::DoNotOptimize(cloud.positions.data());
    }
    ours.push_back(elapsed_ms(start));
    start = std::chrono::steady_clock::now();
    {
      pcl::PointCloud<pcl::PointNormal> cloud;
      pcl::io::loadPLYFile(path.string(), cloud);
      benchmark::DoNotOptimize(cloud.data());
    }
    theirs.push_back(elapsed_ms(start));
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  state.counters["speclink_ms"] = median(ours);
  state.counters["pcl_ms"] = median(theirs);
  state.counters["ratio"] = median(ours) / std::max(median(theirs), 1e-9);
  state.SetLabel(encoding_name(which));
}

BENCHMARK(BM_ReadPly_Pcl)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadPly_Speclink)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadPly_Interleaved)->Arg(0)->Arg(1)->Iterations(5)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace speclink

BENCHMARK_MAIN();
