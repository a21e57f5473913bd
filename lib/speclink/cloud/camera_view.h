// Whether a cloud without a sensor pose is a camera's view from the origin: what the automatic
// orientation (cloud/orientation.h, OrientOptions::Method::kAuto) checks before it turns the
// normals to face the origin. PCL writes VIEWPOINT 0 0 0 1 0 0 0 (a sensor at the origin
// looking along +z) into every file, so the pose alone says nothing: camera-frame clouds
// (milk.pcd, cturtle.pcd) carry it, and so do scans of objects in their own coordinates
// (bun0.pcd), whose origin sits inside or beside the object.
//
// A cloud is taken for that sensor's view when
//   - every point (other than points at the origin itself, Kinect's empty pixels) lies in front
//     of it, z > 0, within 80 degrees of +z, and
//   - the sensor sees one surface along each line of sight: at most 10 % of the points are
//     hidden. The points are projected onto its image plane z = 1 in cells of about four
//     points; a point is hidden if it is more than 10 % farther than the nearest point of its
//     cell and its surface faces the line of sight (|cos| >= 0.5 with its unoriented normal; a
//     surface seen edge-on spreads along the line of sight within a cell). A closed object in
//     front of the sensor hides a quarter to a half of its points; a depth frame a few along
//     its depth edges.
#pragma once

#include <cstddef>
#include <span>

#include <glm/vec3.hpp>

#include "speclink/cloud/point_cloud.h"

namespace speclink {

struct CameraView {
  std::size_t behind = 0;   // points with z <= 0, not at the origin
  double half_angle = 180;  // largest angle (degrees) between +z and a point's line of sight
  double hidden = 1.0;      // fraction of the points with a normal that are hidden (1 when not
                            // measured: points behind, or too few points)
  bool is_camera() const;   // behind == 0, half_angle <= 80, hidden <= 0.1
};

// The view of `cloud` from the sensor at the origin looking along +z, given one (unoriented)
// normal per point; points with a zero normal are left out of the hidden count. O(n).
CameraView camera_view(const PointCloud& cloud, std::span<const glm::vec3> normals);

}  // namespace speclink
