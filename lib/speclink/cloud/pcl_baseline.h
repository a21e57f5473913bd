// PCL's normal estimation, run inside speclink for side-by-side comparisons (benchmarks and
// `speclink accuracy`), through the PCL module (io/pcl_module.h).
#pragma once

#include <vector>

#include <glm/vec3.hpp>

#include "speclink/cloud/point_cloud.h"

namespace speclink {

struct PclNormals {
  std::vector<glm::vec3> normal;  // PCL's output; NaN where PCL could not estimate
  std::vector<float> curvature;   // PCL's surface variation
  double tree_seconds = 0.0;      // building pcl::search::KdTree
  double estimate_seconds = 0.0;  // NormalEstimationOMP::compute
};

// pcl::NormalEstimationOMP<PointXYZ, Normal> with k nearest neighbours on `threads` threads.
// Points are shifted by the cloud's bounding-box centre first (PCL works in float).
PclNormals pcl_normals(const PointCloud& cloud, int k, int threads);

}  // namespace speclink
