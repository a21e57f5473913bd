// Clouds shaped like real files that are not bundled: Kinect frames as drivers and PCL's tools
// write them (unorganized, PCL's default VIEWPOINT, empty pixels stored as 0,0,0) and runs of
// coincident points. Shared by tests/cloud/*_test.cpp and tests/bench/normals_bench.cpp.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/cloud/point_cloud.h"

namespace speclink::test {

// The finite points of an organized frame as an unorganized cloud without a sensor: what PCL
// writes after a filter (milk.pcd, cturtle.pcd: width = points, height 1, the default
// VIEWPOINT, which is no sensor). Channels and normals are dropped.
inline PointCloud unorganized(const PointCloud& frame) {
  PointCloud out;
  out.positions = frame.positions;
  out.position_type = frame.position_type;
  out.scans.push_back(Scan{"unorganized", Sensor{}, out.positions.size()});
  return out;
}

// The whole frame in pixel order with every empty pixel stored as the point (0, 0, 0), as
// Kinect drivers write them (PCL's five_people.pcd: 68k such points), unorganized, no sensor.
inline PointCloud with_zero_pixels(const PointCloud& frame) {
  PointCloud out;
  out.position_type = frame.position_type;
  out.positions.reserve(frame.grid.cell_point.size());
  for (std::int32_t p : frame.grid.cell_point)
    out.positions.push_back(p < 0 ? glm::dvec3(0.0) : frame.positions[std::size_t(p)]);
  out.scans.push_back(Scan{"zero pixels", Sensor{}, out.positions.size()});
  return out;
}

// `copies` points at (0.5, 0.5, 0) followed by a regular grid of `plane` points over the unit
// square z = 0 (spacing 1 / sqrt(plane)), interleaved one copy per plane point while both last.
inline PointCloud copies_and_plane(std::size_t copies, std::size_t plane) {
  PointCloud out;
  out.position_type = ScalarType::kFloat64;
  std::size_t side = 1;
  while ((side + 1) * (side + 1) <= plane) ++side;
  std::vector<glm::dvec3> grid;
  for (std::size_t i = 0; i < plane; ++i)
    grid.push_back(
        {(double(i % side) + 0.25) / double(side), (double(i / side) + 0.25) / double(side), 0.0});
  for (std::size_t i = 0; i < std::max(copies, plane); ++i) {
    if (i < copies) out.positions.push_back({0.5, 0.5, 0.0});
    if (i < plane) out.positions.push_back(grid[i]);
  }
  out.scans.push_back(Scan{"copies", Sensor{}, out.positions.size()});
  return out;
}

}  // namespace speclink::test
