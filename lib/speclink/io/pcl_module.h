// PCL, loaded when first needed. The library asks three things of PCL: reading a PCD file
// (io/pcd.cpp), PCL's own normal estimation (cloud/pcl_baseline.cpp, the baseline of
// `speclink accuracy` and the benchmarks) and Poisson surface reconstruction
// (cloud/hole_fill.cpp). They are the shared module libspeclink_pcl.so (lib/pcl_module/), the
// only code that links PCL; the library loads it on first use, so that a process that needs none
// of the three does not load PCL and the VTK, OpenNI and Boost libraries behind it (about 80
// shared libraries, a tenth of a second to relocate). The types cross the boundary as plain
// structs: the module includes this header and PCL's, the library this header only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace speclink::pcl_module {

// A field's type, with the values of pcl::PCLPointField::PointFieldTypes.
enum class FieldType : std::uint8_t {
  kInt8 = 1,
  kUInt8,
  kInt16,
  kUInt16,
  kInt32,
  kUInt32,
  kFloat32,
  kFloat64,
  kInt64,
  kUInt64,
};

struct PcdField {
  std::string name;
  std::uint32_t offset = 0;  // bytes from the start of a point
  FieldType type = FieldType::kFloat32;
  std::uint32_t count = 1;
};

// A PCD file as PCL's PCDReader reads it (pcl::PCLPointCloud2 and the sensor pose).
struct PcdCloud {
  std::uint32_t width = 0, height = 0, point_step = 0, row_step = 0;
  std::vector<PcdField> fields;
  std::vector<std::uint8_t> data;
  float origin[3] = {0, 0, 0};
  float orientation[4] = {1, 0, 0, 0};  // w x y z
};

// pcl::NormalEstimationOMP<PointXYZ, Normal> on a pcl::search::KdTree, k nearest neighbours.
struct PclNormals {
  std::vector<float> normal;     // 3 per point; NaN where PCL could not estimate
  std::vector<float> curvature;  // PCL's surface variation
  double tree_seconds = 0.0, estimate_seconds = 0.0;
};

// pcl::Poisson<PointNormal>'s surface (manifold), polygons fanned into triangles whose indices
// are all valid.
struct PoissonMesh {
  std::vector<float> vertices;           // 3 per vertex
  std::vector<std::uint32_t> triangles;  // 3 per triangle
};

inline constexpr std::uint32_t kApiVersion = 1;

// What the module offers. Each function returns "" on success, otherwise what went wrong
// (no exception crosses the boundary).
struct Api {
  std::uint32_t version;  // kApiVersion
  std::uint64_t layout;   // kLayout of the sources the module was built from
  std::string (*read_pcd)(const std::string& path, PcdCloud& out);
  std::string (*normals)(const float* xyz, std::size_t n, int k, int threads, PclNormals& out);
  // xyz_normal: 6 floats per point; threads 0: all cores.
  std::string (*poisson)(const float* xyz_normal, std::size_t n, int depth, int threads,
                         float scale, PoissonMesh& out);
};

// The sizes of the types above, so that a module built from other sources is refused rather
// than called with structs of another layout.
inline constexpr std::uint64_t kLayout =
    std::uint64_t(sizeof(PcdField)) | std::uint64_t(sizeof(PcdCloud)) << 12 |
    std::uint64_t(sizeof(PclNormals)) << 24 | std::uint64_t(sizeof(PoissonMesh)) << 36 |
    std::uint64_t(sizeof(Api)) << 48;

// Where to look for the module before the place beside the executable (a program that knows
// where its module is: the build tree's Python module; a program built with
// find_package(speclink), whose package config compiles in a call with the install's module).
// Call before the first use.
void add_search_path(std::string path);

// The module's functions, loaded on the first call (thread-safe; once per process: a failure is
// not retried). Looked for, in order: in the process already (a program linked to
// libspeclink_pcl.so); at $SPECLINK_PCL_MODULE (the only place looked in when it is set); at the
// paths given to add_search_path; beside the running executable (BINDIR/../LIBDIR of the
// install, which is build/bin/../lib in the build tree). A module of another version or layout
// is refused. Throws Error, naming `purpose` (e.g. "reading a PCD file") and every place looked
// in, when none loads.
const Api& api(std::string_view purpose);

// Where the module was loaded from (a path, or "linked into this program"), loading it if it was
// not yet; "not found: looked in ..." when it cannot be loaded. For `speclink --version`.
std::string location();

}  // namespace speclink::pcl_module

// The module's one exported symbol.
extern "C" const speclink::pcl_module::Api* speclink_pcl_module_v1();
