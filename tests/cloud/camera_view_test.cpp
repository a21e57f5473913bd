// The automatic orientation of clouds without a sensor (cloud/camera_view.h,
// OrientOptions::Method::kAuto): camera-frame clouds as PCL's tools write them face the camera
// at the origin, scans of objects in their own coordinates face outward.
#include "speclink/cloud/camera_view.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include <glm/geometric.hpp>

#include "cloud/wild_clouds.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/orientation.h"
#include "speclink/cloud/reference_surface.h"
#include "speclink/cloud/surface_samples.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/ply.h"
#include "test_paths.h"

namespace speclink {
namespace {

using Method = OrientOptions::Method;

// One point per cell of a grid of side h (what PCL's VoxelGrid leaves, roughly).
PointCloud voxel_subsample(const PointCloud& c, double h) {
  std::map<std::tuple<long, long, long>, glm::dvec3> cells;
  for (const glm::dvec3& p : c.positions)
    cells.try_emplace(
        {long(std::floor(p.x / h)), long(std::floor(p.y / h)), long(std::floor(p.z / h))}, p);
  PointCloud out;
  for (const auto& [key, p] : cells) out.positions.push_back(p);
  out.scans.push_back(Scan{"voxel", Sensor{}, out.positions.size()});
  return out;
}

struct Oriented {
  SurfaceEstimates e;
  OrientReport report;
};

Oriented auto_oriented(const PointCloud& c, int k = 16) {
  NormalOptions no;
  no.k = k;
  Oriented o{estimate_normals(c, no), {}};
  o.report = orient_normals(c, o.e, OrientOptions{});  // kAuto is the default
  return o;
}

// Of the points with a normal, the share facing the camera at the origin.
double facing_camera(const PointCloud& c, const SurfaceEstimates& e) {
  std::size_t facing = 0, valid = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!has_normal(e.status[i])) continue;
    ++valid;
    facing += glm::dot(glm::dvec3(e.normal[i]), -c.positions[i]) > 0.0;
  }
  return double(facing) / double(valid);
}

TEST(CameraView, CameraFrameCloudsFaceTheCamera) {
  // The bundled Kinect frames written as PCL's filters write them (unorganized, default
  // VIEWPOINT: no sensor), at full density, voxel-subsampled (as milk.pcd and cturtle.pcd are)
  // and with Kinect's empty pixels stored as 0,0,0.
  for (const char* name :
       {"milk_cartoon_all_small_clorox", "table_scene_mug_stereo_textured", "office1"}) {
    const PointCloud frame = read_cloud(test::data_dir() / "pcl" / (std::string(name) + ".pcd"));
    const PointCloud full = test::unorganized(frame);
    std::vector<PointCloud> clouds = {voxel_subsample(full, 0.01), voxel_subsample(full, 0.03)};
    if (name[0] == 'm') clouds.insert(clouds.end(), {full, test::with_zero_pixels(frame)});
    for (const PointCloud& c : clouds) {
      const Oriented o = auto_oriented(c);
      ASSERT_TRUE(o.report.view) << name;
      EXPECT_EQ(o.report.used, Method::kViewpoint) << name << " " << c.size();
      EXPECT_LT(o.report.view->hidden, 0.1) << name << " " << c.size();
      EXPECT_GE(facing_camera(c, o.e), 0.95) << name << " " << c.size();
    }
  }
}

TEST(CameraView, SyntheticDepthFrameFacesTheCameraAndItsSurfaces) {
  // A RealSense-like frame of a floor, a wall, a ball and a box with depth noise.
  std::vector<glm::dvec3> truth;
  const PointCloud c = test::depth_frame(320, 240, 3, &truth);
  const Oriented o = auto_oriented(c, 24);
  EXPECT_EQ(o.report.used, Method::kViewpoint);
  EXPECT_GE(facing_camera(c, o.e), 0.95);
  std::size_t agree = 0, valid = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!has_normal(o.e.status[i])) continue;
    ++valid;
    agree += glm::dot(glm::dvec3(o.e.normal[i]), truth[i]) > 0.0;
  }
  EXPECT_GE(double(agree) / double(valid), 0.99);
  // Spanning-tree propagation alone does not know which side the camera is on.
  NormalOptions no;
  no.k = 24;
  SurfaceEstimates mst = estimate_normals(c, no);
  orient_normals(c, mst, OrientOptions{Method::kMst});
  EXPECT_LT(facing_camera(c, mst), 0.5);
}

TEST(CameraView, ObjectScansInTheirOwnCoordinatesFaceOutward) {
  // bun0.pcd (PCL's bunny scan, object coordinates, default VIEWPOINT): the origin is under the
  // bunny, so points lie on both sides of z = 0. Scored against the zipper reconstruction's
  // outward normals.
  std::vector<glm::uvec3> triangles;
  PointCloud zipper =
      read_ply(test::data_dir() / "stanford-bunny" / "reconstruction" / "bun_zipper.ply", {},
               nullptr, &triangles);
  const ReferenceSurface surface(std::move(zipper.positions), std::move(triangles), 0.01);
  PointCloud bun0 = read_cloud(test::data_dir() / "pcl" / "bun0.pcd");
  bun0.normals.clear();
  const Oriented o = auto_oriented(bun0, 0);
  EXPECT_EQ(o.report.used, Method::kOutward);
  ASSERT_TRUE(o.report.view);
  EXPECT_GT(o.report.view->behind, 0u);
  std::size_t out = 0, scored = 0;
  for (std::size_t i = 0; i < bun0.size(); ++i) {
    const auto c = surface.closest(bun0.positions[i]);
    if (!c || !has_normal(o.e.status[i])) continue;
    ++scored;
    out += glm::dot(glm::dvec3(o.e.normal[i]), c->normal) > 0.0;
  }
  EXPECT_GT(scored, 390u);
  EXPECT_GE(double(out) / double(scored), 0.9);

  // A closed object in front of the camera's axis is no single view: half of it is hidden.
  PointCloud torus = sample_surface(Surface::torus(), 20000, 0.0, Density::kUniform, 2);
  for (glm::dvec3& p : torus.positions) p.z += 6.0;
  const Oriented t = auto_oriented(torus);
  EXPECT_EQ(t.report.used, Method::kOutward);
  EXPECT_GT(t.report.view->hidden, 0.2);
  // Nor a cloud far away, seen edge-on (UTM coordinates).
  PointCloud terrain = sample_surface(Surface::plane(50), 5000, 0.0005, Density::kUniform, 2);
  for (glm::dvec3& p : terrain.positions) p += glm::dvec3(5e5, 4e6, 100);
  EXPECT_EQ(auto_oriented(terrain).report.used, Method::kOutward);
  // A sensor wins over the camera test.
  PointCloud sensed = test::depth_frame(80, 60, 1);
  sensed.scans[0].sensor = Sensor{Sensor::Kind::kPoint, glm::dvec3(0, 0, 9)};
  EXPECT_EQ(auto_oriented(sensed).report.used, Method::kSensor);
}

TEST(CameraView, TheTestRunsInTheFilesFrame) {
  // A camera-frame cloud moved by a scene transform: OrientOptions::file_from_cloud maps it
  // back, and the normals face the moved camera.
  PointCloud c = test::depth_frame(160, 120, 5);
  const glm::dvec3 shift(1.0, -2.0, 0.5);
  for (glm::dvec3& p : c.positions) p = glm::dvec3(p.x, -p.z, p.y) + shift;  // x, z up
  NormalOptions no;
  no.k = 16;
  SurfaceEstimates e = estimate_normals(c, no);
  SurfaceEstimates moved = e;
  EXPECT_EQ(orient_normals(c, moved, OrientOptions{}).used, Method::kOutward);
  OrientOptions o;
  o.file_from_cloud = glm::dmat4(glm::dvec4(1, 0, 0, 0), glm::dvec4(0, 0, -1, 0),
                                 glm::dvec4(0, 1, 0, 0), glm::dvec4(0, 0, 0, 1)) *
                      glm::dmat4(glm::dvec4(1, 0, 0, 0), glm::dvec4(0, 1, 0, 0),
                                 glm::dvec4(0, 0, 1, 0), glm::dvec4(-shift, 1));
  const OrientReport r = orient_normals(c, e, o);
  EXPECT_EQ(r.used, Method::kViewpoint);
  std::size_t facing = 0;
  for (std::size_t i = 0; i < c.size(); ++i)
    facing += glm::dot(glm::dvec3(e.normal[i]), shift - c.positions[i]) > 0.0;
  EXPECT_GE(double(facing) / double(c.size()), 0.99);
}

TEST(CameraView, FieldsOfTheTest) {
  PointCloud c = test::depth_frame(64, 48, 7);
  std::vector<glm::vec3> normals(c.size(), glm::vec3(0, 0, 1));
  CameraView v = camera_view(c, normals);
  EXPECT_EQ(v.behind, 0u);
  EXPECT_NEAR(v.half_angle, 35.0, 1.5);  // the corner of a 58 x 45 degree field of view
  EXPECT_LT(v.hidden, 0.1);
  EXPECT_TRUE(v.is_camera());
  c.positions.push_back({0, 0, 0});  // an empty pixel: ignored
  normals.push_back(glm::vec3(0, 0, 1));
  EXPECT_TRUE(camera_view(c, normals).is_camera());
  c.positions.push_back({0, 0, -1});  // behind
  normals.push_back(glm::vec3(0, 0, 1));
  v = camera_view(c, normals);
  EXPECT_EQ(v.behind, 1u);
  EXPECT_FALSE(v.is_camera());
  EXPECT_FALSE(camera_view(PointCloud{}, {}).is_camera());
}

}  // namespace
}  // namespace speclink
