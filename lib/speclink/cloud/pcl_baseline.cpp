#include "speclink/cloud/pcl_baseline.h"

#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <chrono>

namespace speclink {

PclNormals pcl_normals(const PointCloud& cloud, int k, int threads) {
  using Clock = std::chrono::steady_clock;
  const Bounds b = compute_bounds(cloud);
  const glm::dvec3 centre = b.valid ? 0.5 * (b.min + b.max) : glm::dvec3(0.0);
  pcl::PointCloud<pcl::PointXYZ>::Ptr input(new pcl::PointCloud<pcl::PointXYZ>);
  input->resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const glm::dvec3 p = cloud.positions[i] - centre;
    (*input)[i] = pcl::PointXYZ(float(p.x), float(p.y), float(p.z));
  }
  PclNormals out;
  const auto t0 = Clock::now();
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(input);
  const auto t1 = Clock::now();
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(threads);
  ne.setInputCloud(input);
  ne.setSearchMethod(tree);
  ne.setKSearch(k);
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  const auto t2 = Clock::now();
  out.tree_seconds = std::chrono::duration<double>(t1 - t0).count();
  out.estimate_seconds = std::chrono::duration<double>(t2 - t1).count();
  out.normal.resize(normals.size());
  out.curvature.resize(normals.size());
  for (std::size_t i = 0; i < normals.size(); ++i) {
    out.normal[i] = glm::vec3(normals[i].normal_x, normals[i].normal_y, normals[i].normal_z);
    out.curvature[i] = normals[i].curvature;
  }
  return out;
}

}  // namespace speclink
