// Scene files: every example scene in data/scenes loads, transforms reach analytic shapes
// exactly, clouds get outward normals (estimated or from the file), crops, hole filling, lights,
// camera and the log. Bad scenes and the environment's kinds are scene_file_errors_test.cpp's.
#include "speclink/scene/scene_file.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "cloud/wild_clouds.h"
#include "scene/scene_test_util.h"
#include "speclink/core/error.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/ply.h"
#include "test_paths.h"

namespace speclink {
namespace {

using test::log_mentions;
using test::scenes_dir;

double max_abs(const glm::dmat3& m) {
  double r = 0.0;
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k) r = std::max(r, std::abs(m[c][k]));
  return r;
}

struct ExampleScene {
  const char* file;
  std::size_t objects, materials, lights;
  WorldObject::Backend first_backend;
  std::size_t min_first_primitives;
  std::size_t casters = 0;  // the first objects, specular; 0: all but the floor
};

TEST(SceneFile, EveryExampleSceneLoads) {
  using B = WorldObject::Backend;
  const std::vector<ExampleScene> expected = {
      {"glass-sphere.json", 2, 2, 1, B::kAnalytic, 1},
      {"glass-ball-caustic.json", 2, 2, 1, B::kAnalytic, 1},
      {"mirror-ring.json", 2, 2, 1, B::kAnalytic, 1},
      {"slab-mirror.json", 8, 3, 1, B::kAnalytic, 1},
      {"glass-sphere-mesh.json", 2, 2, 1, B::kMesh, 5120},
      {"glass-sphere-cloud.json", 2, 2, 1, B::kCloud, 19900},
      {"glass-sphere-cloud-normals.json", 2, 2, 1, B::kCloud, 20000},
      {"bunny-mirror.json", 2, 2, 1, B::kCloud, 300000},
      {"bunny-mirror-sphere-light.json", 2, 2, 1, B::kCloud, 300000},
      {"bunny-glass.json", 2, 2, 1, B::kCloud, 300000},
      {"kinect-mirror.json", 2, 2, 1, B::kCloud, 30000},
      {"gaussian-mirror-plane.json", 2, 2, 1, B::kAnalytic, 1},
      {"fractal-mirror-plane.json", 2, 2, 1, B::kAnalytic, 1},
      {"gaussian-glass-plane.json", 2, 2, 1, B::kAnalytic, 1},
      {"fractal-glass-plane.json", 2, 2, 1, B::kAnalytic, 1},
      {"cornell-box.json", 6, 5, 1, B::kMesh, 12, 2},
      {"torus-mirror.json", 2, 2, 1, B::kMesh, 4096},
  };
  std::set<std::string> listed, present;
  for (const auto& e : expected) listed.insert(e.file);
  for (const auto& entry : std::filesystem::directory_iterator(scenes_dir()))
    if (entry.path().extension() == ".json") present.insert(entry.path().filename().string());
  EXPECT_EQ(present, listed);

  for (const ExampleScene& e : expected) {
    SCOPED_TRACE(e.file);
    const LoadedScene s = load_scene(scenes_dir() / e.file);
    const World& w = s.world;
    EXPECT_EQ(w.object_count(), e.objects);
    EXPECT_EQ(w.materials().size(), e.materials);
    EXPECT_EQ(w.lights().size(), e.lights);
    ASSERT_TRUE(w.camera().has_value());
    EXPECT_EQ(w.camera()->width, 640);
    EXPECT_EQ(s.log.size(), e.objects + 1);
    EXPECT_EQ(w.object(0).backend, e.first_backend);
    EXPECT_GE(w.object(0).primitive_count, e.min_first_primitives);
    // The casters come first and are specular, the rest is diffuse, the floor (last) at z = 0.
    const std::size_t casters = e.casters ? e.casters : e.objects - 1;
    for (std::uint32_t i = 0; i < w.object_count(); ++i)
      EXPECT_EQ(w.material(w.object(i).material_id).specular(), i < casters) << w.object(i).name;
    const WorldObject& floor = w.object(std::uint32_t(w.object_count() - 1));
    EXPECT_EQ(floor.name, "floor");
    EXPECT_EQ(w.material(floor.material_id).kind, Material::Kind::kDiffuse);
    // The casters stand on or above the floor (clouds: their points; splats reach below).
    for (std::uint32_t i = 0; i < casters; ++i) {
      if (w.object(i).backend != B::kCloud) {
        EXPECT_GT(w.object(i).bounds.min.z, -1e-6) << w.object(i).name;  // padded bounds
        continue;
      }
      double low = 1e300;
      const double n = double(w.object(i).primitive_count);
      for (double k = 0; k < n; ++k) low = std::min(low, w.sample_point(i, (k + 0.5) / n, 0, 0).z);
      EXPECT_GT(low, -0.01) << w.object(i).name;
      EXPECT_LT(low, 0.02) << w.object(i).name;
    }
    // Meshes and clouds face the camera where it sees them: rays from the eye to points on
    // the caster hit its outside first (checks the transformed sensor poses of the bunny).
    if (w.object(0).backend != B::kAnalytic) {
      std::size_t hits = 0, facing = 0;
      for (int k = 0; k < 2000; ++k) {
        const glm::dvec3 to = w.sample_point(0, (k + 0.5) / 2000.0, 0.37, 0.61);
        const glm::dvec3 dir = glm::normalize(to - w.camera()->eye);
        const auto hit = w.scene().intersect(Ray{w.camera()->eye, dir});
        if (!hit || hit->object_id != 0) continue;
        ++hits;
        facing += glm::dot(hit->ng, dir) < 0.0;
      }
      ASSERT_GT(hits, 500u);
      EXPECT_GT(double(facing) / double(hits), 0.97) << facing << " of " << hits;
      std::cout << "  " << e.file << ": " << facing << " of " << hits
                << " camera rays meet the caster's outside\n";
    }
    for (const std::string& line : s.log) std::cout << "  " << e.file << ": " << line << "\n";
  }
}

TEST(SceneFile, ExampleGeometryIsWhereTheScenesSayItIs) {
  const LoadedScene glass = load_scene(scenes_dir() / "glass-sphere.json");
  const Material& ball = glass.world.material(glass.world.object(0).material_id);
  EXPECT_EQ(ball.kind, Material::Kind::kDielectric);
  EXPECT_EQ(ball.ior, 1.5);
  const auto top = glass.world.scene().intersect(Ray{{0.0, 0.0, 10.0}, {0.0, 0.0, -1.0}});
  ASSERT_TRUE(top);
  EXPECT_EQ(top->object_id, 0u);
  EXPECT_NEAR(top->p.z, 2.0, 1e-12);

  // The mesh sphere: the same ball within the icosphere's chordal error.
  const LoadedScene mesh = load_scene(scenes_dir() / "glass-sphere-mesh.json");
  const auto mtop = mesh.world.scene().intersect(Ray{{0.01, 0.02, 10.0}, {0.0, 0.0, -1.0}});
  ASSERT_TRUE(mtop);
  EXPECT_NEAR(mtop->p.z, 2.0, 2e-3);
  EXPECT_GT(mtop->ns.z, 0.999);
  EXPECT_TRUE(log_mentions(mesh, "normals from file"));

  // The ring: a ray along -x at mid height hits the outside of the cylinder at x = 1.
  const LoadedScene ring = load_scene(scenes_dir() / "mirror-ring.json");
  const auto side = ring.world.scene().intersect(Ray{{5.0, 0.0, 0.25}, {-1.0, 0.0, 0.0}});
  ASSERT_TRUE(side);
  EXPECT_NEAR(side->p.x, 1.0, 1e-12);
  EXPECT_NEAR(side->ng.x, 1.0, 1e-12);

  // The slab: every face's normal points out of the glass.
  const LoadedScene slab = load_scene(scenes_dir() / "slab-mirror.json");
  const glm::dvec3 centre(0.0, 0.0, 0.8);
  for (const glm::dvec3 d : {glm::dvec3(0, 1, 0), glm::dvec3(0, -1, 0), glm::dvec3(1, 0, 0),
                             glm::dvec3(-1, 0, 0), glm::dvec3(0, 0, 1), glm::dvec3(0, 0, -1)}) {
    const auto hit = slab.world.scene().intersect(Ray{centre, d});
    ASSERT_TRUE(hit);
    EXPECT_GT(glm::dot(hit->ng, d), 0.999) << d.x << " " << d.y << " " << d.z;
  }
}

TEST(SceneFile, TransformsAreExactOnAnalyticShapes) {
  // Unit sphere, scaled by (2, 1, 1), turned 90 degrees about z (the long axis becomes y), then
  // moved to (1, 2, 3): an ellipsoid with semi-axes 1, 2, 1.
  const std::string json = R"({
    "materials": {"m": {"type": "mirror"}},
    "objects": [
      {"type": "sphere", "material": "m", "center": [0, 0, 0], "radius": 1,
       "transform": {"scale": [2, 1, 1], "rotate": {"axis": [0, 0, 1], "degrees": 90},
                     "translate": [1, 2, 3]}},
      {"type": "sphere", "material": "m", "center": [0, 0, 0], "radius": 1,
       "transform": {"matrix": [[0, -1, 0, 1], [2, 0, 0, 22], [0, 0, 1, 3], [0, 0, 0, 1]]}},
      {"type": "quad", "material": "m", "center": [0, 0, 0], "size": [2, 4],
       "transform": {"rotate": {"axis": [1, 0, 0], "degrees": 90}, "translate": [0, 40, 0]}}
    ]})";
  const LoadedScene s = load_scene_string(json, scenes_dir());
  const Scene& scene = s.world.scene();

  const auto tip = scene.intersect(Ray{{1.0, 10.0, 3.0}, {0.0, -1.0, 0.0}});
  ASSERT_TRUE(tip);
  EXPECT_EQ(tip->object_id, 0u);
  EXPECT_NEAR(tip->t, 6.0, 1e-12);
  EXPECT_NEAR(glm::length(tip->p - glm::dvec3(1, 4, 3)), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(tip->ng - glm::dvec3(0, 1, 0)), 0.0, 1e-12);
  // At the end of the long semi-axis a = 2 (others 1), both curvatures are a / b^2 = 2.
  EXPECT_LT(max_abs(tip->dn_dp - glm::dmat3(2, 0, 0, 0, 0, 0, 0, 0, 2)), 1e-9);

  const auto side = scene.intersect(Ray{{10.0, 2.0, 3.0}, {-1.0, 0.0, 0.0}});
  ASSERT_TRUE(side);
  EXPECT_NEAR(side->t, 8.0, 1e-12);
  EXPECT_NEAR(glm::length(side->ng - glm::dvec3(1, 0, 0)), 0.0, 1e-12);
  // At the end of a short axis: 1 / 2^2 along y (the long axis), 1 along z.
  EXPECT_LT(max_abs(side->dn_dp - glm::dmat3(0, 0, 0, 0, 0.25, 0, 0, 0, 1)), 1e-9);

  // The same ellipsoid from a row-major matrix, 20 units further along y.
  const auto tip2 = scene.intersect(Ray{{1.0, 30.0, 3.0}, {0.0, -1.0, 0.0}});
  ASSERT_TRUE(tip2);
  EXPECT_EQ(tip2->object_id, 1u);
  EXPECT_NEAR(glm::length(tip2->p - glm::dvec3(1, 24, 3)), 0.0, 1e-12);
  EXPECT_LT(max_abs(tip2->dn_dp - tip->dn_dp), 1e-9);

  // The quad's +z normal turned to -y, its 4-unit side to z.
  const auto q = scene.intersect(Ray{{0.9, 35.0, 1.9}, {0.0, 1.0, 0.0}});
  ASSERT_TRUE(q);
  EXPECT_EQ(q->object_id, 2u);
  EXPECT_NEAR(glm::length(q->ng - glm::dvec3(0, -1, 0)), 0.0, 1e-12);
  EXPECT_FALSE(scene.intersect(Ray{{1.1, 35.0, 0.0}, {0.0, 1.0, 0.0}}));
  EXPECT_FALSE(scene.intersect(Ray{{0.0, 35.0, 2.1}, {0.0, 1.0, 0.0}}));
}

TEST(SceneFile, MeshAndCloudTransformsAndMirroring) {
  // A mirrored (negative determinant) mesh keeps its normals outward and matching its winding.
  const std::string json = R"({
    "materials": {"m": {"type": "mirror"}},
    "objects": [
      {"type": "mesh", "material": "m", "file": "sphere.obj", "smooth": false,
       "transform": {"scale": [-0.5, 0.5, 0.5], "translate": [0, 0, 5]}}
    ]})";
  const LoadedScene s = load_scene_string(json, scenes_dir());
  const auto hit = s.world.scene().intersect(Ray{{0.01, 0.02, 10.0}, {0.0, 0.0, -1.0}});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->p.z, 5.5, 1e-3);
  EXPECT_GT(hit->ng.z, 0.99);
  EXPECT_EQ(hit->ns, hit->ng);  // flat
  EXPECT_TRUE(log_mentions(s, "flat"));
}

// Rays from a shell around the ball at random points inside it; hits on object 0 only.
struct BallHits {
  std::size_t hits = 0, outward = 0;
  double mean_angle = 0.0, max_angle = 0.0;  // ng against the exact normal at the splat centre
};
BallHits shoot_at_ball(const World& w) {
  std::mt19937 gen(7);
  std::normal_distribution<double> g;
  const glm::dvec3 c(0, 0, 1);
  BallHits out;
  for (int i = 0; i < 20000; ++i) {
    glm::dvec3 from = glm::normalize(glm::dvec3(g(gen), g(gen), std::abs(g(gen)))) * 3.0;
    glm::dvec3 to = glm::dvec3(g(gen), g(gen), g(gen)) * 0.2;
    const auto hit = w.scene().intersect(Ray{c + from, glm::normalize(to - from)});
    if (!hit || hit->object_id != 0) continue;
    ++out.hits;
    out.outward += glm::dot(hit->ng, hit->p - c) > 0.0;
    const glm::dvec3 truth = glm::normalize(hit->p - c);
    const double a = std::acos(std::clamp(glm::dot(hit->ng, truth), -1.0, 1.0));
    out.mean_angle += a;
    out.max_angle = std::max(out.max_angle, a);
  }
  if (out.hits) out.mean_angle /= double(out.hits);
  return out;
}

// A camera-frame cloud without a sensor (a depth frame in the camera's coordinates), turned and
// moved by the scene: the automatic orientation tests it in the file's frame and turns the
// normals to the moved camera.
TEST(SceneFile, CameraFrameCloudFacesTheMovedCamera) {
  const auto file = test::scratch_dir() / "depth-frame.ply";
  write_ply(file, test::depth_frame(160, 120, 9));
  const std::string json = R"({
    "materials": {"m": {"type": "mirror"}},
    "objects": [{"type": "cloud", "material": "m", "file": ")" +
                           file.string() + R"(",
                 "transform": {"rotate": {"axis": [1, 0, 0], "degrees": 90},
                               "translate": [0, 5, 1]}}]})";
  const LoadedScene s = load_scene_string(json, scenes_dir());
  EXPECT_TRUE(log_mentions(s, "orient auto: viewpoint (a camera's view from the origin, "))
      << s.log[0];
  // The camera is now at (0, 5, 1) looking along -y (the file's +z turned about x).
  const glm::dvec3 camera(0, 5, 1);
  int hits = 0;
  for (double a = -0.3; a <= 0.3; a += 0.1) {
    for (double b = -0.2; b <= 0.2; b += 0.1) {
      const auto hit =
          s.world.scene().intersect(Ray{camera, glm::normalize(glm::dvec3(a, -1.0, b)), 0.0, 1e30});
      if (!hit) continue;
      ++hits;
      EXPECT_GT(glm::dot(hit->ns, camera - hit->p), 0.0) << a << " " << b;
    }
  }
  EXPECT_GE(hits, 25);
}

TEST(SceneFile, EstimatedCloudNormalsAreOutward) {
  const LoadedScene s = load_scene(scenes_dir() / "glass-sphere-cloud.json");
  EXPECT_TRUE(log_mentions(s, "normals estimated (jet"));
  EXPECT_TRUE(log_mentions(s, "orient outward"));
  PointCloud file = read_cloud(scenes_dir() / "sphere-cloud.ply");
  ASSERT_FALSE(file.has_normals());
  const BallHits h = shoot_at_ball(s.world);
  ASSERT_GT(h.hits, 10000u);
  EXPECT_GT(double(h.outward) / double(h.hits), 0.999);
  EXPECT_LT(h.mean_angle, 2e-3);
  std::cout << "  estimated sphere-cloud normals: mean error " << h.mean_angle * 1e3
            << " mrad, max " << h.max_angle * 1e3 << " mrad over " << h.hits << " hits\n";
  RecordProperty("mean_normal_error_mrad", std::to_string(h.mean_angle * 1e3));
}

TEST(SceneFile, FileNormalsAreUsedAsTheyAre) {
  // On the disks themselves (not the smooth surface, whose normal blends the neighbours) the
  // geometric normal of a hit is its splat's normal.
  std::ifstream json_file(scenes_dir() / "glass-sphere-cloud-normals.json");
  nlohmann::json j = nlohmann::json::parse(json_file);
  j["objects"][0]["splats"] = {{"surface", "disks"}};
  const LoadedScene s = load_scene_string(j.dump(), scenes_dir(), "glass-sphere-cloud-normals");
  EXPECT_TRUE(log_mentions(s, "normals from file"));
  EXPECT_FALSE(log_mentions(s, "normals estimated"));
  PointCloud file = read_cloud(scenes_dir() / "sphere-cloud-normals.ply");
  ASSERT_TRUE(file.has_normals());
  for (glm::dvec3& p : file.positions) p += glm::dvec3(0, 0, 1);
  // The splat normal of every hit is the file's normal of that point, to float rounding.
  std::mt19937 gen(3);
  std::normal_distribution<double> g;
  std::size_t hits = 0;
  for (int i = 0; i < 5000; ++i) {
    const glm::dvec3 from = glm::normalize(glm::dvec3(g(gen), g(gen), std::abs(g(gen)))) * 3.0;
    const auto hit = s.world.scene().intersect(Ray{
        glm::dvec3(0, 0, 1) + from, glm::normalize(glm::dvec3(g(gen), g(gen), 0) * 0.1 - from)});
    if (!hit || hit->object_id != 0) continue;
    ++hits;
    ASSERT_LT(glm::length(hit->ng - glm::dvec3(file.normals.at(hit->prim_id))), 1e-6);
    // Shape operators fitted to exact normals: the blended normal field matches the sphere.
    ASSERT_GT(glm::dot(hit->ns, glm::normalize(hit->p - glm::dvec3(0, 0, 1))), 0.9999);
  }
  EXPECT_GT(hits, 2500u);
}

TEST(SceneFile, CropKeepsTheCloudPointsInABoxInSceneCoordinates) {
  // The ball (centre (0, 0, 1) after the transform) cropped to its upper half: z >= 1.2 in scene
  // coordinates, which is z >= 0.2 in the file's.
  std::ifstream json_file(scenes_dir() / "glass-sphere-cloud-normals.json");
  nlohmann::json j = nlohmann::json::parse(json_file);
  j["objects"][0]["crop"] = {{"min", {-2, -2, 1.2}}, {"max", {2, 2, 3}}};
  const LoadedScene s = load_scene_string(j.dump(), scenes_dir(), "cropped");
  const PointCloud file = read_cloud(scenes_dir() / "sphere-cloud-normals.ply");
  std::size_t above = 0;
  for (const glm::dvec3& p : file.positions) above += p.z >= 0.2 ? 1 : 0;
  ASSERT_GT(above, 1000u);
  ASSERT_LT(above, file.size());
  const std::string n = std::to_string(above);
  EXPECT_TRUE(log_mentions(s, "cloud, " + n +
                                  " points (sphere-cloud-normals.ply, cropped from "
                                  "20000)"))
      << s.log[0];
  EXPECT_TRUE(log_mentions(s, n + " splats")) << s.log[0];
  // From the centre the top cap is there and the bottom is gone.
  const auto up = s.world.scene().intersect(Ray{{0, 0, 1}, {0, 0, 1}});
  ASSERT_TRUE(up);
  EXPECT_EQ(up->object_id, 0u);
  EXPECT_NEAR(up->p.z, 2.0, 0.01);
  const auto down = s.world.scene().intersect(Ray{{0, 0, 1}, {0, 0, -1}});
  EXPECT_TRUE(!down || down->object_id != 0);
}

TEST(SceneFile, FillHolesClosesACroppedCloud) {
  // The ball (centre (0, 0, 1), radius 1) without its bottom (z < 0.4), which is then filled:
  // a ray down from the centre hits the fill, near the crop plane and above the floor.
  std::ifstream json_file(scenes_dir() / "glass-sphere-cloud-normals.json");
  nlohmann::json j = nlohmann::json::parse(json_file);
  j["objects"][0]["crop"] = {{"min", {-2, -2, 0.4}}, {"max", {2, 2, 3}}};
  j["objects"][0]["fill_holes"] = true;
  const LoadedScene s = load_scene_string(j.dump(), scenes_dir(), "filled");
  const std::string& line = s.log[0];
  const std::size_t at = line.find(" points filling holes (Poisson depth ");
  ASSERT_NE(at, std::string::npos) << line;
  const std::size_t filled = std::stoul(line.substr(line.rfind(", ", at) + 2));
  EXPECT_GT(filled, 1000u) << line;
  const std::size_t kept = s.world.object(0).primitive_count - filled;
  EXPECT_TRUE(log_mentions(s, "cloud, " + std::to_string(kept) + " points")) << line;
  const auto down = s.world.scene().intersect(Ray{{0, 0, 1}, {0, 0, -1}});
  ASSERT_TRUE(down);
  EXPECT_EQ(down->object_id, 0u);
  EXPECT_NEAR(down->p.z, 0.3, 0.2) << down->p.z;
  // false is the default: no fill.
  j["objects"][0]["fill_holes"] = false;
  const LoadedScene plain = load_scene_string(j.dump(), scenes_dir(), "plain");
  EXPECT_EQ(plain.log[0].find("filling holes"), std::string::npos);
  EXPECT_EQ(plain.world.object(0).primitive_count, kept);
}

TEST(SceneFile, LogDescribesWhatWasBuilt) {
  const LoadedScene s = load_scene(scenes_dir() / "glass-sphere-cloud-normals.json");
  ASSERT_EQ(s.log.size(), 3u);
  EXPECT_NE(s.log[0].find("object 0 'ball' (material 'glass', dielectric): cloud, 20000 points "
                          "(sphere-cloud-normals.ply)"),
            std::string::npos)
      << s.log[0];
  EXPECT_NE(s.log[0].find("20000 splats"), std::string::npos) << s.log[0];
  EXPECT_NE(s.log[1].find("object 1 'floor' (material 'floor', diffuse): plane (analytic)"),
            std::string::npos)
      << s.log[1];
  EXPECT_NE(s.log[2].find("scene: 2 objects, 2 materials, 1 light, camera"), std::string::npos)
      << s.log[2];
}

TEST(SceneFile, LightsCameraAndDefaults) {
  const std::string json = R"({
    "description": "defaults",
    "materials": {"d": {"type": "diffuse"}, "g": {"type": "dielectric"}},
    "objects": [
      {"type": "disk", "material": "d", "center": [0, 0, 0], "normal": [0, 0, 2], "radius": 3},
      {"type": "sphere", "material": "g", "center": [0, 0, 1], "radius": 0.5}
    ],
    "lights": [
      {"type": "point", "position": [0, 0, 5]},
      {"type": "sphere", "center": [1, 2, 3], "radius": 0.25, "radiance": [1, 2, 3]},
      {"type": "quad", "name": "panel", "corner": [0, 0, 4], "e1": [1, 0, 0], "e2": [0, 2, 0],
       "radiance": 5}
    ],
    "camera": {"eye": [0, -5, 2], "look_at": [0, 0, 0.5]}
  })";
  const LoadedScene s = load_scene_string(json, scenes_dir());
  const World& w = s.world;
  EXPECT_EQ(w.object(0).name, "disk 0");
  EXPECT_EQ(w.material(0).albedo, glm::dvec3(0.8));
  EXPECT_EQ(w.material(1).albedo, glm::dvec3(1.0));
  EXPECT_EQ(w.material(1).ior, 1.5);
  ASSERT_EQ(w.lights().size(), 3u);
  EXPECT_EQ(w.lights()[0].kind, Light::Kind::kPoint);
  EXPECT_EQ(w.lights()[0].emission, glm::dvec3(1.0));
  EXPECT_EQ(w.lights()[1].kind, Light::Kind::kSphere);
  EXPECT_EQ(w.lights()[1].radius, 0.25);
  EXPECT_EQ(w.lights()[1].emission, glm::dvec3(1, 2, 3));
  EXPECT_EQ(w.lights()[2].name, "panel");
  EXPECT_EQ(w.lights()[2].e2, glm::dvec3(0, 2, 0));
  EXPECT_EQ(w.lights()[2].emission, glm::dvec3(5.0));
  ASSERT_TRUE(w.camera());
  EXPECT_EQ(w.camera()->up, glm::dvec3(0, 0, 1));  // scenes are z-up by default
  EXPECT_EQ(w.camera()->width, Camera{}.width);
  const auto hit = w.scene().intersect(Ray{{2.5, 0.0, 1.0}, {0.0, 0.0, -1.0}});
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->object_id, 0u);
  EXPECT_NEAR(hit->ng.z, 1.0, 1e-15);
}

}  // namespace
}  // namespace speclink
