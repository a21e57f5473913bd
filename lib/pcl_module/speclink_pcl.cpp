// libspeclink_pcl.so: the library's uses of PCL behind plain structs (speclink/io/pcl_module.h).
// It links PCL and nothing of speclink's, so loading it into a process that holds the static
// library duplicates no state.
#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/poisson.h>

#include <chrono>
#include <cstring>
#include <exception>
#include <mutex>
#include <string>

#include "speclink/io/pcl_module.h"

namespace {

namespace pm = speclink::pcl_module;

static_assert(int(pm::FieldType::kInt8) == pcl::PCLPointField::INT8 &&
                  int(pm::FieldType::kUInt8) == pcl::PCLPointField::UINT8 &&
                  int(pm::FieldType::kInt16) == pcl::PCLPointField::INT16 &&
                  int(pm::FieldType::kUInt16) == pcl::PCLPointField::UINT16 &&
                  int(pm::FieldType::kInt32) == pcl::PCLPointField::INT32 &&
                  int(pm::FieldType::kUInt32) == pcl::PCLPointField::UINT32 &&
                  int(pm::FieldType::kFloat32) == pcl::PCLPointField::FLOAT32 &&
                  int(pm::FieldType::kFloat64) == pcl::PCLPointField::FLOAT64 &&
                  int(pm::FieldType::kInt64) == pcl::PCLPointField::INT64 &&
                  int(pm::FieldType::kUInt64) == pcl::PCLPointField::UINT64,
              "speclink's field types are PCL's");

// The message of a failure; a short fixed one (no allocation) when even that cannot be built.
std::string failure(const char* what, const char* detail) noexcept {
  try {
    return std::string(what) + detail;
  } catch (...) {
    return std::string("PCL failed");
  }
}

std::string read_pcd(const std::string& path, pm::PcdCloud& out) noexcept {
  static std::once_flag quiet;
  std::call_once(quiet, [] { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); });
  try {
    pcl::PCLPointCloud2 blob;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0;
    pcl::PCDReader reader;
    if (reader.read(path, blob, origin, orientation, version, 0) < 0)
      return "PCL's PCD reader could not read the file";
    out.width = blob.width;
    out.height = blob.height;
    out.point_step = blob.point_step;
    out.row_step = blob.row_step;
    out.fields.clear();
    for (const pcl::PCLPointField& f : blob.fields) {
      if (f.datatype < pcl::PCLPointField::INT8 || f.datatype > pcl::PCLPointField::UINT64 ||
          pcl::getFieldSize(f.datatype) == 0)
        return "PCL's PCD reader returned field '" + f.name + "' of a type speclink does not read";
      out.fields.push_back({f.name, f.offset, pm::FieldType(f.datatype), f.count});
    }
    out.data = std::move(blob.data);
    for (int i = 0; i < 3; ++i) out.origin[i] = origin[i];
    out.orientation[0] = orientation.w();
    out.orientation[1] = orientation.x();
    out.orientation[2] = orientation.y();
    out.orientation[3] = orientation.z();
    return "";
  } catch (const std::exception& e) {
    return failure("PCL's PCD reader failed: ", e.what());
  } catch (...) {
    return failure("PCL's PCD reader failed", "");
  }
}

std::string normals(const float* xyz, std::size_t n, int k, int threads,
                    pm::PclNormals& out) noexcept {
  using Clock = std::chrono::steady_clock;
  try {
    pcl::PointCloud<pcl::PointXYZ>::Ptr input(new pcl::PointCloud<pcl::PointXYZ>);
    input->resize(n);
    for (std::size_t i = 0; i < n; ++i)
      (*input)[i] = pcl::PointXYZ(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    const auto t0 = Clock::now();
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(input);
    const auto t1 = Clock::now();
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(threads);
    ne.setInputCloud(input);
    ne.setSearchMethod(tree);
    ne.setKSearch(k);
    pcl::PointCloud<pcl::Normal> result;
    ne.compute(result);
    const auto t2 = Clock::now();
    out.tree_seconds = std::chrono::duration<double>(t1 - t0).count();
    out.estimate_seconds = std::chrono::duration<double>(t2 - t1).count();
    out.normal.resize(3 * result.size());
    out.curvature.resize(result.size());
    for (std::size_t i = 0; i < result.size(); ++i) {
      out.normal[3 * i] = result[i].normal_x;
      out.normal[3 * i + 1] = result[i].normal_y;
      out.normal[3 * i + 2] = result[i].normal_z;
      out.curvature[i] = result[i].curvature;
    }
    return "";
  } catch (const std::exception& e) {
    return failure("PCL's normal estimation failed: ", e.what());
  } catch (...) {
    return failure("PCL's normal estimation failed", "");
  }
}

std::string poisson(const float* xyz_normal, std::size_t n, int depth, int threads, float scale,
                    pm::PoissonMesh& out) noexcept {
  try {
    pcl::PointCloud<pcl::PointNormal>::Ptr input(new pcl::PointCloud<pcl::PointNormal>);
    input->resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const float* p = xyz_normal + 6 * i;
      pcl::PointNormal& q = (*input)[i];
      q.x = p[0];
      q.y = p[1];
      q.z = p[2];
      q.normal_x = p[3];
      q.normal_y = p[4];
      q.normal_z = p[5];
    }
    pcl::Poisson<pcl::PointNormal> poisson;
    poisson.setDepth(depth);
    poisson.setThreads(threads);
    poisson.setManifold(true);
    poisson.setScale(scale);
    poisson.setInputCloud(input);
    pcl::PointCloud<pcl::PointNormal> mesh_points;
    std::vector<pcl::Vertices> polygons;
    poisson.reconstruct(mesh_points, polygons);
    const std::size_t nv = mesh_points.size();
    out.vertices.resize(3 * nv);
    for (std::size_t i = 0; i < nv; ++i) {
      out.vertices[3 * i] = mesh_points[i].x;
      out.vertices[3 * i + 1] = mesh_points[i].y;
      out.vertices[3 * i + 2] = mesh_points[i].z;
    }
    out.triangles.clear();
    for (const pcl::Vertices& poly : polygons) {
      const auto& v = poly.vertices;
      const auto valid = [nv](auto i) { return i >= 0 && std::size_t(i) < nv; };
      for (std::size_t j = 2; j < v.size(); ++j)  // fans, in case a polygon is not a triangle
        if (valid(v[0]) && valid(v[j - 1]) && valid(v[j]))
          for (auto i : {v[0], v[j - 1], v[j]}) out.triangles.push_back(std::uint32_t(i));
    }
    return "";
  } catch (const std::exception& e) {
    return failure("PCL's Poisson reconstruction failed: ", e.what());
  } catch (...) {
    return failure("PCL's Poisson reconstruction failed", "");
  }
}

constexpr pm::Api kApi{pm::kApiVersion, pm::kLayout, read_pcd, normals, poisson};

}  // namespace

extern "C" __attribute__((visibility("default"))) const speclink::pcl_module::Api*
speclink_pcl_module_v1() {
  return &kApi;
}
