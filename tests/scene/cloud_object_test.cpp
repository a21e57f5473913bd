// build_cloud_object: the one pipeline from a cloud to oriented estimates and splats, with the
// report the scene log and `speclink normals` print.
#include "speclink/scene/cloud_object.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "speclink/cloud/surface_samples.h"

namespace speclink {
namespace {

PointCloud sphere(std::size_t n, std::vector<glm::dvec3>* truth = nullptr) {
  return sample_surface(Surface::sphere(1.0), n, 0.0, Density::kUniform, 7, truth);
}

std::size_t facing_out(const CloudObject& o) {
  std::size_t out = 0;
  for (std::size_t i = 0; i < o.cloud.size(); ++i)
    out += glm::dot(glm::dvec3(o.estimates.normal[i]), o.cloud.positions[i]) > 0.0;
  return out;
}

TEST(CloudObject, EstimatesOrientsOutwardAndSplatsByDefault) {
  CloudObjectOptions options;
  options.estimate.k = 16;
  options.splats = SplatOptions{};
  const CloudObject o = build_cloud_object(sphere(4000), options);
  const CloudReport& r = o.report;
  EXPECT_EQ(r.points, 4000u);
  EXPECT_FALSE(r.normals_from_file);
  EXPECT_EQ(r.orient, OrientOptions::Method::kAuto);
  EXPECT_EQ(r.orientation.used, OrientOptions::Method::kOutward);  // no sensor, no camera view
  EXPECT_EQ(r.status[0], 4000u);
  EXPECT_DOUBLE_EQ(r.mean_k, 16.0);
  EXPECT_EQ(facing_out(o), 4000u);
  EXPECT_EQ(o.splats.size(), 4000u);
  EXPECT_EQ(r.splats, 4000u);
  EXPECT_EQ(o.first_filled, 4000u);
  const std::string text = describe(r);
  EXPECT_NE(text.find("normals estimated (jet, k 16, mean 16.0)"), std::string::npos) << text;
  EXPECT_NE(text.find("orient auto: outward (not a camera's view from the origin: "),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("4000 splats (k 8"), std::string::npos) << text;
}

TEST(CloudObject, WithoutSplatOptionsStopsAfterTheEstimates) {
  CloudObjectOptions options;
  options.estimate.k = 12;
  options.estimate.method = NormalOptions::Method::kPca;
  const CloudObject o = build_cloud_object(sphere(2000), options);
  EXPECT_TRUE(o.splats.empty());
  EXPECT_FALSE(o.report.splat_options);
  EXPECT_EQ(o.estimates.size(), 2000u);
  const std::string text = describe(o.report);
  EXPECT_NE(text.find("(pca, k 12, mean 12.0, no curvature)"), std::string::npos) << text;
  EXPECT_EQ(text.find("splats"), std::string::npos) << text;
}

TEST(CloudObject, UsesTheFilesNormalsAsTheyAre) {
  // Normals given inward: kAuto takes them, fits shape operators, and does not reorient them.
  std::vector<glm::dvec3> truth;
  PointCloud cloud = sphere(3000, &truth);
  for (const glm::dvec3& n : truth) cloud.normals.push_back(glm::vec3(-n));
  CloudObjectOptions options;
  options.shape_k = 20;
  const CloudObject o = build_cloud_object(cloud, options);
  EXPECT_TRUE(o.report.normals_from_file);
  EXPECT_EQ(o.report.orient, OrientOptions::Method::kNone);
  EXPECT_EQ(o.report.k, 20);
  EXPECT_EQ(facing_out(o), 0u);
  for (std::size_t i = 0; i < 3000; i += 97) {
    EXPECT_NEAR(glm::dot(glm::dvec3(o.estimates.normal[i]), -truth[i]), 1.0, 1e-6);
    EXPECT_NEAR(o.estimates.k1[i], -1.0, 0.05);  // inward: the sphere curves towards them
  }
  EXPECT_NE(describe(o.report).find("normals from file, shape operators fitted to them (k 20)"),
            std::string::npos);
  // kEstimate ignores them (and orients outward).
  options.normals = CloudObjectOptions::Normals::kEstimate;
  options.estimate.k = 16;
  const CloudObject e = build_cloud_object(cloud, options);
  EXPECT_FALSE(e.report.normals_from_file);
  EXPECT_EQ(facing_out(e), 3000u);
}

// The default sizes read depth levels in the file's z (CloudObjectOptions::file_from_cloud, as
// a scene's transform sets it): a tilted plane whose z is rounded to 2 mm steps, turned.
TEST(CloudObject, FindsDepthLevelsInTheFilesFrame) {
  const glm::dmat3 turn(glm::dvec3(0, 0, 1), glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0));
  PointCloud cloud;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 120; ++x) {
      const double u = 0.001 * x, v = 0.001 * y;
      const glm::dvec3 file(u, v, double(float(std::round((0.5 + 0.3 * u) / 0.002) * 0.002)));
      cloud.positions.push_back(turn * file);
    }
  CloudObjectOptions options;
  options.orient = OrientOptions{};
  options.orient->method = OrientOptions::Method::kNone;
  EXPECT_LT(build_cloud_object(cloud, options).report.depth_levels, 0.01);
  options.file_from_cloud = glm::dmat4(glm::transpose(turn));
  const CloudObject o = build_cloud_object(cloud, options);
  EXPECT_GT(o.report.depth_levels, 0.9);
  EXPECT_NE(describe(o.report).find("; depth levels at "), std::string::npos) << describe(o.report);
}

TEST(CloudObject, DefaultOrientationFacesTheSensors) {
  PointCloud cloud = sphere(3000);
  cloud.scans[0].sensor.kind = Sensor::Kind::kPoint;
  cloud.scans[0].sensor.origin = {0.0, 0.0, 0.0};  // inside: normals face in
  CloudObjectOptions options;
  options.estimate.k = 16;
  const CloudObject o = build_cloud_object(cloud, options);
  EXPECT_EQ(o.report.orientation.used, OrientOptions::Method::kSensor);
  EXPECT_EQ(facing_out(o), 0u);
}

TEST(CloudObject, ErrorsNameTheStep) {
  CloudObjectOptions from_file;
  from_file.normals = CloudObjectOptions::Normals::kFromFile;
  try {
    build_cloud_object(sphere(100), from_file);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the cloud has none"), std::string::npos) << e.what();
  }
  CloudObjectOptions bad_k;
  bad_k.estimate.k = -1;
  try {
    build_cloud_object(sphere(100), bad_k);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("cannot estimate normals: ", 0), 0u) << e.what();
  }
  CloudObjectOptions bad_splats;
  bad_splats.estimate.k = 8;
  bad_splats.splats = SplatOptions{};
  bad_splats.splats->k = 0;
  try {
    build_cloud_object(sphere(100), bad_splats);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("cannot build splats: ", 0), 0u) << e.what();
  }
  // Points without normals: the error counts them by why, not as missing points.
  PointCloud line;
  for (int i = 0; i < 5; ++i) line.positions.push_back({0.1 * i, 0.0, 0.0});
  CloudObjectOptions on_a_line;
  on_a_line.splats = SplatOptions{};
  try {
    build_cloud_object(line, on_a_line);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("splats need at least 2 points with normals; 0 of the 5 have one"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("5 collinear points"), std::string::npos) << what;
  }
}

TEST(CloudObject, HoleFillingAppendsPointsAfterTheCloud) {
  // The unit sphere without its bottom cap: the fill's points come after the cloud's, with
  // estimates of their own, and the splats cover both.
  PointCloud cloud = sphere(6000);
  crop(cloud, glm::dvec3(-2, -2, -0.6), glm::dvec3(2, 2, 2));
  const std::size_t kept = cloud.size();
  CloudObjectOptions options;
  options.estimate.k = 16;
  options.fill_holes = HoleFillOptions{};
  options.splats = SplatOptions{};
  const CloudObject o = build_cloud_object(cloud, options);
  EXPECT_EQ(o.first_filled, kept);
  ASSERT_TRUE(o.report.fill);
  EXPECT_GT(o.report.fill->points, 50u);
  EXPECT_EQ(o.cloud.size(), kept + o.report.fill->points);
  EXPECT_EQ(o.estimates.size(), o.cloud.size());
  EXPECT_EQ(o.report.points, kept);
  for (std::size_t i = kept; i < o.cloud.size(); ++i) EXPECT_LT(o.cloud.positions[i].z, -0.5);
  EXPECT_EQ(facing_out(o), o.cloud.size());
  EXPECT_EQ(o.splats.size(), o.cloud.size());
}

}  // namespace
}  // namespace speclink
