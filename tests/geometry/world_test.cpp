// World (geometry/world.h): what it checks when objects and materials are added, the bounds and
// scale it keeps, and the seed points it draws (on the object, spread by area).
#include "speclink/geometry/world.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "geometry/geometry_test_util.h"
#include "speclink/geometry/splat_cloud.h"
#include "speclink/geometry/tessellate.h"

namespace speclink {
namespace {

using test::Rng;

Material diffuse() { return Material{}; }

// Two triangles of areas 1 and 3 in the plane z = 0, apart.
TriangleMesh two_triangles() {
  TriangleMesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {5, 0, 0}, {8, 0, 0}, {5, 2, 0}};
  mesh.triangles = {{0, 1, 2}, {3, 4, 5}};
  return mesh;
}

SplatCloud small_cloud() {
  std::vector<glm::dvec3> c, n;
  for (int i = 0; i < 20; ++i) {
    c.push_back({0.1 * i, 0.05 * (i % 3), 1.0});
    n.push_back({0, 0, 1});
  }
  return SplatCloud::build_with_radii(c, n, {}, std::vector<double>(c.size(), 0.2));
}

TEST(World, MaterialsAreCheckedAndNumbered) {
  World w;
  EXPECT_EQ(w.add_material(diffuse()), 0u);
  Material glass;
  glass.kind = Material::Kind::kDielectric;
  EXPECT_EQ(w.add_material(glass), 1u);
  for (const double ior : {0.0, -1.5, std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity()}) {
    glass.ior = ior;
    EXPECT_THROW(w.add_material(glass), std::invalid_argument) << ior;
  }
  Material bad = diffuse();
  bad.albedo.y = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(w.add_material(bad), std::invalid_argument);
  // A mirror's ior is not used, so it is not checked.
  Material mirror;
  mirror.kind = Material::Kind::kMirror;
  mirror.ior = -1.0;
  EXPECT_EQ(w.add_material(mirror), 2u);
  EXPECT_EQ(w.materials().size(), 3u);
  EXPECT_EQ(to_string(Material::Kind::kDielectric), "dielectric");
}

TEST(World, ObjectsNeedAMaterialAndSomethingToHit) {
  World w;
  EXPECT_THROW(w.add(AnalyticShape::sphere({0, 0, 0}, 1.0), 0, "ball"), std::invalid_argument);
  w.add_material(diffuse());
  EXPECT_THROW(w.add(AnalyticShape::sphere({0, 0, 0}, 1.0), 1, "ball"), std::invalid_argument);
  EXPECT_THROW(w.add(TriangleMesh{}, 0, "empty"), std::invalid_argument);
  TriangleMesh flat;
  flat.positions = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}};  // collinear: zero area
  flat.triangles = {{0, 1, 2}};
  EXPECT_THROW(w.add(flat, 0, "flat"), std::invalid_argument);
  TriangleMesh out_of_range = two_triangles();
  out_of_range.triangles[1].z = 6;
  EXPECT_THROW(w.add(out_of_range, 0, "broken"), std::invalid_argument);
  EXPECT_THROW(w.add(SplatCloud{}, 0, "none"), std::invalid_argument);
  EXPECT_EQ(w.object_count(), 0u);
  // The message names the object.
  try {
    w.add(SplatCloud{}, 0, "none");
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'none'"), std::string::npos) << e.what();
  }
}

// Positions beyond kMaxCoordinate are refused (Embree's float rays are invalid there), naming
// what is out of range; nothing is added.
TEST(World, PositionsBeyondTheTracedRangeAreRefused) {
  World w;
  w.add_material(diffuse());
  EXPECT_THROW(w.add(AnalyticShape::sphere({0, 0, 2e15}, 1.0), 0, "far"), std::invalid_argument);
  TriangleMesh far = two_triangles();
  far.positions[0].x = -1e16;
  EXPECT_THROW(w.add(far, 0, "far mesh"), std::invalid_argument);
  EXPECT_EQ(w.object_count(), 0u);
  Light light;
  light.name = "sun";
  light.position = {0.0, 0.0, 1e20};
  try {
    w.add_light(light);
    ADD_FAILURE() << "a light at 1e20 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'sun'"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(w.lights().empty());
  Camera cam;
  cam.eye = {0.0, std::nan(""), 0.0};
  EXPECT_THROW(w.set_camera(cam), std::invalid_argument);
  EXPECT_FALSE(w.camera());
  // Every point a light is sampled at counts: a sphere's box, a quad's corners.
  Light sphere;
  sphere.kind = Light::Kind::kSphere;
  sphere.position = {0.0, 0.0, 1e15 - 1e13};
  sphere.radius = 1e14;
  EXPECT_THROW(w.add_light(sphere), std::invalid_argument);
  Light quad;
  quad.kind = Light::Kind::kQuad;
  quad.e1 = {2e15, 0.0, 0.0};
  quad.e2 = {0.0, 1.0, 0.0};
  EXPECT_THROW(w.add_light(quad), std::invalid_argument);
  EXPECT_TRUE(w.lights().empty());
  light.position = {0.0, 0.0, 1e15};  // the limit itself is traced
  w.add_light(light);
  EXPECT_EQ(w.lights().size(), 1u);
}

// One side alone keeps the camera's aspect ratio; both or neither as given.
TEST(World, ImageSizeKeepsTheAspectRatioOfOneSide) {
  Camera cam;
  cam.width = 640;
  cam.height = 480;
  EXPECT_EQ(with_image_size(cam, 40, 0).height, 30);
  EXPECT_EQ(with_image_size(cam, 0, 30).width, 40);
  EXPECT_EQ(with_image_size(cam, 1, 0).height, 1);  // at least one pixel
  const Camera both = with_image_size(cam, 10, 90);
  EXPECT_EQ(both.width, 10);
  EXPECT_EQ(both.height, 90);
  EXPECT_EQ(with_image_size(cam, 0, 0).width, 640);
  cam.width = 2;
  cam.height = 1000;
  EXPECT_THROW(with_image_size(cam, 100, 0), std::invalid_argument);  // 50,000 rows
}

TEST(World, IdsBoundsAndScale) {
  World w;
  EXPECT_EQ(w.scale(), 1.0);  // empty
  w.add_material(diffuse());
  EXPECT_EQ(w.add(AnalyticShape::sphere({0, 0, 0}, 1.0), 0, "ball"), 0u);
  EXPECT_EQ(w.add(two_triangles(), 0, "tris"), 1u);
  EXPECT_EQ(w.add(small_cloud(), 0, "cloud"), 2u);
  w.commit();
  ASSERT_EQ(w.object_count(), 3u);
  EXPECT_EQ(w.object(0).backend, WorldObject::Backend::kAnalytic);
  EXPECT_EQ(w.object(1).backend, WorldObject::Backend::kMesh);
  EXPECT_EQ(w.object(1).primitive_count, 2u);
  EXPECT_EQ(w.object(2).backend, WorldObject::Backend::kCloud);
  EXPECT_EQ(w.object(2).primitive_count, 20u);
  EXPECT_EQ(w.object(2).name, "cloud");
  // The mesh's box is its vertices'; the cloud's holds every disk (centre +- radius).
  EXPECT_EQ(w.object(1).bounds.min, glm::dvec3(0, 0, 0));
  EXPECT_EQ(w.object(1).bounds.max, glm::dvec3(8, 2, 0));
  EXPECT_NEAR(w.object(2).bounds.min.x, -0.2, 1e-6);
  EXPECT_NEAR(w.object(2).bounds.max.x, 1.9 + 0.2, 1e-6);
  EXPECT_NEAR(w.object(2).bounds.max.z, 1.2, 1e-6);
  // The union, and the scale is its diagonal.
  const Aabb& b = w.bounds();
  EXPECT_LE(b.min.x, -1.0);
  EXPECT_GE(b.max.x, 8.0);
  EXPECT_LE(b.min.z, -1.0);
  EXPECT_GE(b.max.z, 1.2 - 1e-6);
  EXPECT_NEAR(w.scale(), glm::length(b.max - b.min), 1e-12);
  // Ids reach the hit records.
  const std::optional<HitRecord> hit = w.scene().intersect(Ray{{6.0, 0.5, 3.0}, {0, 0, -1}});
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->object_id, 1u);
}

TEST(World, SeedPointsLieOnTheObjectsSpreadByArea) {
  World w;
  w.add_material(diffuse());
  const AnalyticShape ball = AnalyticShape::sphere({1, 2, 3}, 0.5);
  w.add(ball, 0, "ball");
  w.add(two_triangles(), 0, "tris");
  const SplatCloud cloud = small_cloud();
  w.add(cloud, 0, "cloud");
  Rng rng(31);
  int on_big = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
    EXPECT_NEAR(glm::length(w.sample_point(0, u1, u2, u3) - glm::dvec3(1, 2, 3)), 0.5, 1e-12);
    EXPECT_EQ(w.sample_point(0, u1, u2, u3), point_on(ball, u1, u2));
    const glm::dvec3 p = w.sample_point(1, u1, u2, u3);
    EXPECT_EQ(p.z, 0.0);
    // Inside one of the triangles: x + y / 2 <= 1 (area 1) or 5 <= x, (x - 5) / 3 + y / 2 <= 1.
    const bool small = p.x >= 0 && p.y >= 0 && p.x + 0.5 * p.y <= 1 + 1e-12;
    const bool big = p.x >= 5 && p.y >= 0 && (p.x - 5) / 3 + 0.5 * p.y <= 1 + 1e-12;
    EXPECT_TRUE(small || big) << p.x << " " << p.y;
    on_big += big;
  }
  // Area 3 of 4: 15000 expected, standard deviation ~61.
  EXPECT_NEAR(on_big, 0.75 * n, 400);
  // Clouds: a splat centre, every one reachable, the last even for u1 just below 1.
  std::vector<int> seen(cloud.size(), 0);
  for (int i = 0; i < 2000; ++i) {
    const glm::dvec3 p = w.sample_point(2, rng.uniform(), 0.5, 0.5);
    bool found = false;
    for (std::size_t k = 0; k < cloud.size(); ++k)
      if (cloud.splat(k).centre == p) {
        ++seen[k];
        found = true;
      }
    EXPECT_TRUE(found);
  }
  for (int s : seen) EXPECT_GT(s, 0);
  EXPECT_NO_THROW(w.sample_point(2, std::nextafter(1.0, 0.0), 0.0, 0.0));
  EXPECT_NO_THROW(w.sample_point(1, 1.0, 1.0, 1.0));
  EXPECT_THROW(w.sample_point(3, 0.5, 0.5, 0.5), std::out_of_range);
}

// geometry(id): what the object was built from (for drawing it).
TEST(World, GeometryIsTheShapeTheTrianglesOrTheSplatCentres) {
  World w;
  w.add_material(diffuse());
  w.add(AnalyticShape::sphere({1, 2, 3}, 0.5), 0, "ball");
  const TriangleMesh mesh = two_triangles();
  w.add(mesh, 0, "tris");
  const SplatCloud cloud = small_cloud();
  w.add(cloud, 0, "cloud");
  const ObjectGeometry ball = w.geometry(0);
  ASSERT_NE(ball.shape, nullptr);
  EXPECT_EQ(ball.shape->kind(), AnalyticShape::Kind::kSphere);
  EXPECT_EQ(ball.shape->offset(), glm::dvec3(1, 2, 3));
  EXPECT_TRUE(ball.points.empty());
  const ObjectGeometry tris = w.geometry(1);
  EXPECT_EQ(tris.shape, nullptr);
  ASSERT_EQ(tris.points.size(), mesh.positions.size());
  ASSERT_EQ(tris.triangles.size(), mesh.triangles.size());
  EXPECT_EQ(tris.points[4], mesh.positions[4]);
  EXPECT_EQ(tris.triangles[1], mesh.triangles[1]);
  const ObjectGeometry points = w.geometry(2);
  EXPECT_EQ(points.shape, nullptr);
  EXPECT_TRUE(points.triangles.empty());
  ASSERT_EQ(points.points.size(), cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) EXPECT_EQ(points.points[i], cloud.splat(i).centre);
  EXPECT_THROW(w.geometry(3), std::out_of_range);
}

TEST(World, LightExtentAndCentre) {
  Light point;
  point.position = {1, 2, 3};
  EXPECT_EQ(point.extent(), 0.0);
  EXPECT_EQ(point.centre(), glm::dvec3(1, 2, 3));
  Light sphere = point;
  sphere.kind = Light::Kind::kSphere;
  sphere.radius = 0.25;
  EXPECT_EQ(sphere.extent(), 0.25);
  EXPECT_EQ(sphere.centre(), glm::dvec3(1, 2, 3));
  Light quad = point;
  quad.kind = Light::Kind::kQuad;
  quad.e1 = {2, 0, 0};
  quad.e2 = {0, 0, 0.5};
  EXPECT_EQ(quad.extent(), 2.0);
  EXPECT_EQ(quad.centre(), glm::dvec3(2, 2, 3.25));
}

}  // namespace
}  // namespace speclink
