#include "speclink/cloud/pcl_baseline.h"

#include "speclink/core/error.h"
#include "speclink/io/pcl_module.h"

namespace speclink {

PclNormals pcl_normals(const PointCloud& cloud, int k, int threads) {
  const pcl_module::Api& pcl = pcl_module::api("PCL's normal estimation");
  const Bounds b = compute_bounds(cloud);
  const glm::dvec3 centre = b.valid ? 0.5 * (b.min + b.max) : glm::dvec3(0.0);
  std::vector<float> xyz(3 * cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const glm::dvec3 p = cloud.positions[i] - centre;
    for (int c = 0; c < 3; ++c) xyz[3 * i + c] = float(p[c]);
  }
  pcl_module::PclNormals result;
  if (const std::string e = pcl.normals(xyz.data(), cloud.size(), k, threads, result); !e.empty())
    throw Error(e);
  PclNormals out;
  out.tree_seconds = result.tree_seconds;
  out.estimate_seconds = result.estimate_seconds;
  out.normal.resize(result.curvature.size());
  for (std::size_t i = 0; i < out.normal.size(); ++i)
    out.normal[i] =
        glm::vec3(result.normal[3 * i], result.normal[3 * i + 1], result.normal[3 * i + 2]);
  out.curvature = std::move(result.curvature);
  return out;
}

}  // namespace speclink
