// Clouds shaped like real files that are not bundled: Kinect frames as drivers and PCL's tools
// write them (unorganized, PCL's default VIEWPOINT, empty pixels stored as 0,0,0) and runs of
// coincident points. Shared by tests/cloud/*_test.cpp and tests/bench/normals_bench.cpp.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/geometric.hpp>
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

// A depth camera's frame of a small scene, as an unorganized cloud in the camera's frame (PCL's
// convention: x right, y down, z forward, the camera at the origin), no sensor: what a
// RealSense or Kinect driver writes after dropping its empty pixels. width x height pixels over
// a 58 x 45 degree field of view; the scene is a floor (y = 0.8), a back wall (z = 4), a ball
// (radius 0.3 at (0.3, 0.5, 2)) and a box ((-0.9, 0.2, 1.6) .. (-0.3, 0.8, 2.2)). Depth noise
// grows with z^2 as a structured-light sensor's (sigma = 0.0012 + 0.0019 (z - 0.4)^2, along the
// ray). true_normals, if given, get each point's surface normal facing the camera.
inline PointCloud depth_frame(int width, int height, std::uint64_t seed,
                              std::vector<glm::dvec3>* true_normals = nullptr) {
  PointCloud out;
  out.position_type = ScalarType::kFloat32;
  std::uint64_t state = seed * 0x9E3779B97F4A7C15ull + 1;
  auto uniform = [&state] {  // (0, 1)
    state ^= state << 13, state ^= state >> 7, state ^= state << 17;
    return (double(state >> 11) + 0.5) / 9007199254740992.0;
  };
  auto gauss = [&] {
    return std::sqrt(-2.0 * std::log(uniform())) * std::cos(6.283185307179586 * uniform());
  };
  const double tx = std::tan(0.5 * 58.0 * 3.141592653589793 / 180.0);
  const double ty = std::tan(0.5 * 45.0 * 3.141592653589793 / 180.0);
  const glm::dvec3 centre(0.3, 0.5, 2.0), lo(-0.9, 0.2, 1.6), hi(-0.3, 0.8, 2.2);
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const glm::dvec3 d = glm::normalize(glm::dvec3((2.0 * (col + 0.5) / width - 1.0) * tx,
                                                     (2.0 * (row + 0.5) / height - 1.0) * ty, 1.0));
      double t = 1e30;
      glm::dvec3 n(0.0);
      if (d.y > 0.0 && 0.8 / d.y < t) t = 0.8 / d.y, n = {0, -1, 0};  // floor
      if (4.0 / d.z < t) t = 4.0 / d.z, n = {0, 0, -1};               // wall
      const double b = glm::dot(d, centre), c = glm::dot(centre, centre) - 0.09;
      if (b * b - c > 0.0) {
        const double ts = b - std::sqrt(b * b - c);
        if (ts > 0.0 && ts < t) t = ts, n = glm::normalize(ts * d - centre);
      }
      double t0 = 0.0, t1 = 1e30;
      int axis = -1;
      for (int a = 0; a < 3; ++a) {
        const double ta = lo[a] / d[a], tb = hi[a] / d[a];
        const double near = std::min(ta, tb), far = std::max(ta, tb);
        if (near > t0) t0 = near, axis = a;
        t1 = std::min(t1, far);
      }
      if (axis >= 0 && t0 < t1 && t0 < t) {
        t = t0;
        n = glm::dvec3(0.0);
        n[axis] = d[axis] > 0.0 ? -1.0 : 1.0;
      }
      const glm::dvec3 p = t * d;
      const double sigma = 0.0012 + 0.0019 * (p.z - 0.4) * (p.z - 0.4);
      out.positions.push_back((t + sigma * gauss()) * d);
      if (true_normals) true_normals->push_back(n);
    }
  }
  out.scans.push_back(Scan{"depth frame", Sensor{}, out.positions.size()});
  return out;
}

}  // namespace speclink::test
