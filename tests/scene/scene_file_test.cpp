// Scene files: every example scene in data/scenes loads, transforms reach analytic shapes
// exactly, clouds get outward normals (estimated or from the file), and every bad scene names
// its JSON path.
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
#include "speclink/core/error.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/ply.h"
#include "test_paths.h"

namespace speclink {
namespace {

std::filesystem::path scenes_dir() { return test::data_dir() / "scenes"; }

bool log_mentions(const LoadedScene& s, const std::string& text) {
  for (const std::string& line : s.log)
    if (line.find(text) != std::string::npos) return true;
  return false;
}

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

TEST(SceneFile, MissingFilesNameThePathTried) {
  const auto path = scenes_dir() / "no-such-scene.json";
  try {
    load_scene(path);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path.string());
  }
  try {
    load_scene_string(R"({"materials": {"m": {"type": "mirror"}},
      "objects": [{"type": "cloud", "material": "m", "file": "sub/none.ply"}]})",
                      "/tmp/base", "s.json");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), "s.json");
    EXPECT_EQ(e.where(), "/objects/0/file");
    EXPECT_NE(e.message().find("/tmp/base/sub/none.ply"), std::string::npos) << e.what();
    EXPECT_NE(e.message().find("no such file"), std::string::npos) << e.what();
  }
}

struct BadScene {
  const char* name;
  std::string json;
  const char* where;    // FileError::where(): the JSON pointer (or "line N")
  const char* message;  // fragment of FileError::message()
};

void PrintTo(const BadScene& b, std::ostream* os) { *os << b.name; }

// One object in a scene with materials "glass", "steel" and "white".
std::string with_object(const std::string& object, const std::string& extra = "") {
  return R"({"materials": {"glass": {"type": "dielectric", "ior": 1.5},
                           "steel": {"type": "mirror"}, "white": {"type": "diffuse"}},
             "objects": [)" +
         object + "]" + extra + "}";
}
std::string sphere(const std::string& extra) {
  return with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1],
                         "radius": 1)" +
                     extra + "}");
}
const std::string kMaterials = R"("materials": {"m": {"type": "mirror"}})";
const std::string kOneSphere =
    R"("objects": [{"type": "sphere", "material": "m", "center": [0, 0, 0], "radius": 1}])";

const std::vector<BadScene>& bad_scenes() {
  static const std::vector<BadScene> scenes = {
      {"syntax", "{\n  \"objects\": [\n  }", "line 3", "invalid JSON"},
      {"not_an_object", "[]", "/", "expected an object, got an array"},
      {"no_objects", "{" + kMaterials + "}", "/", "missing key 'objects'"},
      {"empty_objects", R"({"objects": []})", "/objects", "expected at least one object"},
      {"unknown_top_key", "{" + kMaterials + ", " + kOneSphere + R"(, "lihgts": []})", "/lihgts",
       "unknown key 'lihgts', expected one of: description, materials, objects"},
      {"duplicate_key",
       R"({"materials": {"m": {"type": "mirror"}, "m": {"type": "diffuse"}},)" + kOneSphere + "}",
       "/materials/m", "duplicate key 'm'"},
      {"negative_radius",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1],
                       "radius": -1})"),
       "/objects/0/radius", "expected a positive number, got -1"},
      {"huge_number", "{\n\"objects\": [{\"type\": \"sphere\", \"radius\": 1e999}]}", "line 2",
       "invalid JSON: number overflow parsing '1e999'"},
      {"radius_string", with_object(R"({"type": "sphere", "material": "glass",
                                        "center": [0, 0, 1], "radius": "1"})"),
       "/objects/0/radius", "expected a number, got \"1\""},
      {"center_two_numbers", with_object(R"({"type": "sphere", "material": "glass",
                                             "center": [0, 1], "radius": 1})"),
       "/objects/0/center", "expected an array of 3 numbers, got [0,1]"},
      {"missing_radius",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1]})"), "/objects/0",
       "missing key 'radius'"},
      {"typo_key", sphere(R"(, "radus": 2)"), "/objects/0/radus", "unknown key 'radus'"},
      {"type_typo", with_object(R"({"type": "sphear", "material": "glass"})"), "/objects/0/type",
       "expected one of 'sphere', 'quad'"},
      {"unknown_material", with_object(R"({"type": "sphere", "material": "gold",
                                           "center": [0, 0, 1], "radius": 1})"),
       "/objects/0/material", "unknown material 'gold', expected 'glass', 'steel', 'white'"},
      {"duplicate_name",
       with_object(R"({"name": "a", "type": "sphere", "material": "glass", "center": [0, 0, 1],
                       "radius": 1},
                      {"name": "a", "type": "sphere", "material": "glass", "center": [0, 0, 5],
                       "radius": 1})"),
       "/objects/1/name", "duplicate object name 'a'"},
      {"zero_axis", with_object(R"({"type": "cylinder", "material": "steel", "center": [0, 0, 0],
                                    "axis": [0, 0, 0], "radius": 1, "half_height": 1})"),
       "/objects/0/axis", "expected a non-zero direction"},
      {"zero_half_height",
       with_object(R"({"type": "cylinder", "material": "steel", "center": [0, 0, 0],
                       "axis": [0, 0, 1], "radius": 1, "half_height": 0})"),
       "/objects/0/half_height", "expected a positive number, got 0"},
      {"disk_zero_normal", with_object(R"({"type": "disk", "material": "white",
                                           "center": [0, 0, 0], "normal": [0, 0, 0],
                                           "radius": 1})"),
       "/objects/0/normal", "non-zero direction"},
      {"quad_both_forms", with_object(R"({"type": "quad", "material": "white",
                                          "center": [0, 0, 0], "size": [1, 1],
                                          "corner": [0, 0, 0], "e1": [1, 0, 0],
                                          "e2": [0, 1, 0]})"),
       "/objects/0", "either corner, e1, e2 or center, size"},
      {"quad_parallel_edges", with_object(R"({"type": "quad", "material": "white",
                                              "corner": [0, 0, 0], "e1": [1, 0, 0],
                                              "e2": [2, 0, 0]})"),
       "/objects/0/e2", "parallel"},
      {"plane_negative_size", with_object(R"({"type": "plane", "material": "white",
                                              "center": [0, 0, 0], "size": [1, -1]})"),
       "/objects/0/size", "expected two positive numbers"},
      {"singular_scale", sphere(R"(, "transform": {"scale": [1, 0, 1]})"),
       "/objects/0/transform/scale", "expected non-zero scale factors"},
      {"singular_matrix",
       sphere(R"(, "transform": {"matrix": [[1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0],
                                            [0, 0, 0, 1]]})"),
       "/objects/0/transform", "the transform is singular"},
      {"projective_matrix",
       sphere(R"(, "transform": {"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                                            [0, 0, 1, 1]]})"),
       "/objects/0/transform/matrix", "last row [0, 0, 0, 1]"},
      {"rotate_zero_axis",
       sphere(R"(, "transform": {"rotate": {"axis": [0, 0, 0], "degrees": 10}})"),
       "/objects/0/transform/rotate/axis", "non-zero direction"},
      {"rotate_missing_degrees", sphere(R"(, "transform": {"rotate": {"axis": [0, 0, 1]}})"),
       "/objects/0/transform/rotate", "missing key 'degrees'"},
      {"transform_typo", sphere(R"(, "transform": {"translation": [0, 0, 1]})"),
       "/objects/0/transform/translation", "unknown key 'translation'"},
      {"ior_zero",
       R"({"materials": {"glass": {"type": "dielectric", "ior": 0}},)" + kOneSphere + "}",
       "/materials/glass/ior", "expected a positive number, got 0"},
      {"ior_on_mirror",
       R"({"materials": {"m": {"type": "mirror", "ior": 1.5}},)" + kOneSphere + "}",
       "/materials/m/ior", "'ior' applies only to dielectric materials"},
      {"material_without_type", R"({"materials": {"m": {"albedo": 0.5}},)" + kOneSphere + "}",
       "/materials/m", "missing key 'type'"},
      {"albedo_above_one",
       R"({"materials": {"m": {"type": "diffuse", "albedo": [0.5, 1.5, 0]}},)" + kOneSphere + "}",
       "/materials/m/albedo", "expected values in [0, 1]"},
      {"mesh_missing_file",
       with_object(R"({"type": "mesh", "material": "glass", "file": "nope.obj"})"),
       "/objects/0/file", "no such file"},
      {"mesh_unknown_format",
       with_object(R"({"type": "mesh", "material": "glass", "file": "sphere.stl"})"),
       "/objects/0/file", "unknown mesh format '.stl', expected .obj or .ply"},
      {"mesh_bad_obj", with_object(R"({"type": "mesh", "material": "glass",
                               "file": "../../tests/data/bad/obj_index_zero.obj"})"),
       "/objects/0/file", "obj_index_zero.obj: line 4: face corner '0'"},
      {"mesh_ply_without_faces",
       with_object(R"({"type": "mesh", "material": "glass", "file": "sphere-cloud.ply"})"),
       "/objects/0/file", "the PLY file has no faces"},
      {"mesh_smooth_not_bool", with_object(R"({"type": "mesh", "material": "glass",
                                               "file": "sphere.obj", "smooth": 1})"),
       "/objects/0/smooth", "expected true or false"},
      {"cloud_source_file_without_normals",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "normals": {"source": "file"}})"),
       "/objects/0/normals/source", "'sphere-cloud.ply' has no normals"},
      {"cloud_orient_sensor_without_sensor",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "normals": {"orient": "sensor"}})"),
       "/objects/0/normals/orient", "has no sensor poses"},
      {"cloud_viewpoint_without_orient",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "normals": {"viewpoint": [0, 0, 0]}})"),
       "/objects/0/normals/viewpoint", "needs \"orient\": \"viewpoint\""},
      {"cloud_orient_viewpoint_without_point",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "normals": {"orient": "viewpoint"}})"),
       "/objects/0/normals", "missing key 'viewpoint'"},
      {"cloud_method_with_file_normals",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "normals": {"source": "file", "method": "pca"}})"),
       "/objects/0/normals/method", "only when normals are estimated"},
      {"cloud_k_two", with_object(R"({"type": "cloud", "material": "glass",
                                      "file": "sphere-cloud.ply", "normals": {"k": 2}})"),
       "/objects/0/normals/k", "expected 0 (automatic) or at least 3, got 2"},
      {"cloud_k_fraction", with_object(R"({"type": "cloud", "material": "glass",
                                           "file": "sphere-cloud.ply", "normals": {"k": 8.5}})"),
       "/objects/0/normals/k", "expected an integer in 0..65535"},
      {"cloud_bad_method", with_object(R"({"type": "cloud", "material": "glass",
                                           "file": "sphere-cloud.ply",
                                           "normals": {"method": "svd"}})"),
       "/objects/0/normals/method", "expected one of 'pca', 'jet', got 'svd'"},
      {"cloud_radius_scale_zero",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "splats": {"radius_scale": 0}})"),
       "/objects/0/splats/radius_scale", "expected a positive number, got 0"},
      {"cloud_crop_inverted",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "crop": {"min": [0, 0, 0], "max": [1, -1, 1]}})"),
       "/objects/0/crop/max", "expected max > min in every coordinate, got -1 <= 0 in y"},
      {"cloud_crop_empty",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "crop": {"min": [5, 5, 5], "max": [6, 6, 6]}})"),
       "/objects/0/crop", "keeps 0 of the 20000 points of 'sphere-cloud.ply'"},
      {"cloud_crop_typo",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "crop": {"min": [0, 0, 0], "maximum": [1, 1, 1]}})"),
       "/objects/0/crop/maximum", "unknown key 'maximum', expected one of: min, max"},
      {"cloud_fill_holes_depth",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "fill_holes": {"depth": 3}})"),
       "/objects/0/fill_holes/depth", "expected 0 (automatic) or a depth in 5..10, got 3"},
      {"cloud_fill_holes_gap",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "fill_holes": {"gap": 0.1}})"),
       "/objects/0/fill_holes/gap", "expected a gap in [0.5, 100], got 0.1"},
      {"cloud_fill_holes_not_bool",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "fill_holes": "yes"})"),
       "/objects/0/fill_holes", "expected true or false, got \"yes\""},
      {"cloud_missing_file",
       with_object(R"({"type": "cloud", "material": "glass", "file": "none.pcd"})"),
       "/objects/0/file", "no such file"},
      {"normal_map_on_sphere", sphere(R"(, "normal_map": {"type": "gaussian"})"),
       "/objects/0/normal_map", "unknown key 'normal_map'"},
      {"normal_map_type_typo",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "gauss"}})"),
       "/objects/0/normal_map/type", "expected one of 'gaussian', 'fractal', 'image'"},
      {"normal_map_not_object",
       with_object(R"({"type": "plane", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": "bumps.png"})"),
       "/objects/0/normal_map", "expected an object, got a string"},
      {"normal_map_zero_amplitude",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "gaussian", "amplitude": 0}})"),
       "/objects/0/normal_map/amplitude", "expected an amplitude in (0, 1], got 0"},
      {"normal_map_wide_bumps",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "gaussian", "scale": 0.5}})"),
       "/objects/0/normal_map/scale", "expected a scale in (0, 0.25], got 0.5"},
      {"normal_map_count_fraction",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "gaussian", "count": 2.5}})"),
       "/objects/0/normal_map/count", "expected an integer in 1..4096, got 2.5"},
      {"normal_map_negative_seed",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "fractal", "seed": -1}})"),
       "/objects/0/normal_map/seed", "expected an integer in 0..9007199254740991, got -1"},
      {"normal_map_octaves",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "fractal", "octaves": 13}})"),
       "/objects/0/normal_map/octaves", "expected an integer in 1..12, got 13"},
      {"normal_map_fine_lattice",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "fractal", "scale": 0.001}})"),
       "/objects/0/normal_map/scale", "expected a scale in [1/256, 1], got 0.001"},
      {"normal_map_count_on_fractal",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "fractal", "count": 3}})"),
       "/objects/0/normal_map/count", "unknown key 'count', expected one of: type, seed, octaves"},
      {"normal_map_bad_repeat",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "gaussian", "repeat": [2, -1]}})"),
       "/objects/0/normal_map/repeat", "expected a number or [rs, rt], each in (0, 1e6]"},
      {"normal_map_image_without_file",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "image"}})"),
       "/objects/0/normal_map", "missing key 'file'"},
      {"normal_map_image_missing",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "image", "file": "nope.png"}})"),
       "/objects/0/normal_map/file", "nope.png: no such file"},
      {"normal_map_image_not_an_image",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "image", "file": "glass-sphere.json"}})"),
       "/objects/0/normal_map/file", "not a PNG or OpenEXR image"},
      {"normal_map_image_strength",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "image", "file": "x.png", "strength": 0}})"),
       "/objects/0/normal_map/strength", "expected a strength in (0, 100], got 0"},
      {"normal_map_mesh_without_texcoords",
       with_object(R"({"type": "mesh", "material": "steel", "file": "sphere.obj",
                       "normal_map": {"type": "gaussian"}})"),
       "/objects/0/normal_map",
       "'sphere.obj' has no texture coordinates (vt on every face corner)"},
      {"light_negative",
       with_object(R"({"type": "sphere", "material": "glass",
                                         "center": [0, 0, 1], "radius": 1})",
                   R"(, "lights": [{"type": "point", "position": [0, 0, 5],
                                                     "intensity": [1, -1, 1]}])"),
       "/lights/0/intensity", "expected values in [0, 1e+12]"},
      {"light_typo",
       with_object(R"({"type": "sphere", "material": "glass",
                                     "center": [0, 0, 1], "radius": 1})",
                   R"(, "lights": [{"type": "point", "position": [0, 0, 5],
                                                 "color": 1}])"),
       "/lights/0/color", "unknown key 'color'"},
      {"light_zero_radius",
       with_object(R"({"type": "sphere", "material": "glass",
                                            "center": [0, 0, 1], "radius": 1})",
                   R"(, "lights": [{"type": "sphere", "center": [0, 0, 5],
                                                        "radius": 0}])"),
       "/lights/0/radius", "expected a positive number, got 0"},
      {"camera_width_zero",
       with_object(R"({"type": "sphere", "material": "glass",
                                            "center": [0, 0, 1], "radius": 1})",
                   R"(, "camera": {"eye": [0, -5, 1], "look_at": [0, 0, 0], "width": 0})"),
       "/camera/width", "expected an integer in 1..16384, got 0"},
      {"camera_height_huge",
       with_object(R"({"type": "sphere", "material": "glass",
                                             "center": [0, 0, 1], "radius": 1})",
                   R"(, "camera": {"eye": [0, -5, 1], "look_at": [0, 0, 0], "height": 20000})"),
       "/camera/height", "expected an integer in 1..16384, got 20000"},
      {"camera_fov",
       with_object(R"({"type": "sphere", "material": "glass",
                                     "center": [0, 0, 1], "radius": 1})",
                   R"(, "camera": {"eye": [0, -5, 1], "look_at": [0, 0, 0], "fov": 180})"),
       "/camera/fov", "expected a vertical field of view in (0, 180)"},
      {"camera_eye_is_target",
       with_object(R"({"type": "sphere", "material": "glass",
                                               "center": [0, 0, 1], "radius": 1})",
                   R"(, "camera": {"eye": [1, 1, 1],
                                                          "look_at": [1, 1, 1]})"),
       "/camera", "eye and look_at coincide"},
      {"camera_up_parallel",
       with_object(R"({"type": "sphere", "material": "glass",
                                             "center": [0, 0, 1], "radius": 1})",
                   R"(, "camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0],
                                                        "up": [0, 0, 1]})"),
       "/camera/up", "up is parallel to the view direction"},
      {"environment_type",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1], "radius": 1})",
                   R"(, "environment": {"type": "sky"})"),
       "/environment/type", "expected one of 'constant', 'gradient', 'map', got 'sky'"},
      {"environment_negative",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1], "radius": 1})",
                   R"(, "environment": {"type": "constant", "radiance": [1, -1, 1]})"),
       "/environment/radiance", "expected values in [0, 1e+12]"},
      {"environment_typo",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1], "radius": 1})",
                   R"(, "environment": {"type": "gradient", "zenith": 1, "horizon": 1,
                                        "groud": 0})"),
       "/environment/groud", "unknown key 'groud'"},
      {"environment_map_scale",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1], "radius": 1})",
                   R"(, "environment": {"type": "map", "file": "sky.exr", "scale": 0})"),
       "/environment/scale", "expected a scale in (0, 1e12]"},
      {"environment_not_object",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1], "radius": 1})",
                   R"(, "environment": 1)"),
       "/environment", "expected an object, got a number"},
  };
  return scenes;
}

TEST(SceneFile, EnvironmentKinds) {
  const auto load_env = [](const std::string& env) {
    return load_scene_string(
        with_object(R"({"type": "sphere", "material": "white", "center": [0, 0, 1],
                        "radius": 1})",
                    R"(, "environment": )" + env),
        "/tmp/base", "s.json");
  };
  const LoadedScene c = load_env(R"({"type": "constant", "radiance": [1, 2, 3]})");
  ASSERT_TRUE(c.environment);
  EXPECT_EQ(c.environment->radiance, glm::dvec3(1, 2, 3));
  EXPECT_TRUE(log_mentions(c, "constant sky"));
  const LoadedScene g = load_env(R"({"type": "gradient", "zenith": [0.2, 0.3, 0.9],
                                      "horizon": 1})");
  ASSERT_TRUE(g.environment);
  EXPECT_EQ(g.environment->kind, EnvironmentSpec::Kind::kGradient);
  EXPECT_EQ(g.environment->zenith, glm::dvec3(0.2, 0.3, 0.9));
  EXPECT_EQ(g.environment->ground, glm::dvec3(1.0));  // the horizon's by default
  const LoadedScene m = load_env(R"({"type": "map", "file": "maps/sky.exr", "scale": 2,
                                      "rotate": 90, "sampling": "uniform"})");
  ASSERT_TRUE(m.environment);
  EXPECT_EQ(m.environment->kind, EnvironmentSpec::Kind::kMap);
  EXPECT_EQ(m.environment->file, std::filesystem::path("/tmp/base/maps/sky.exr"));
  EXPECT_EQ(m.environment->scale, 2.0);
  EXPECT_EQ(m.environment->rotate_deg, 90.0);
  EXPECT_EQ(m.environment->sampling, EnvironmentSpec::Sampling::kUniform);
  EXPECT_EQ(m.environment->scene_file, "s.json");
  EXPECT_EQ(m.environment->file_key, "/environment/file");
  EXPECT_FALSE(load_scene_string(with_object(R"({"type": "sphere", "material": "white",
                                                 "center": [0, 0, 1], "radius": 1})"),
                                 "/tmp/base")
                   .environment);
}

class SceneFileBad : public ::testing::TestWithParam<BadScene> {};

TEST_P(SceneFileBad, NamesTheJsonPath) {
  const BadScene& b = GetParam();
  try {
    load_scene_string(b.json, scenes_dir(), "scene.json");
    FAIL() << b.name << " loaded without error";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), "scene.json") << e.what();
    EXPECT_EQ(e.where(), b.where) << e.what();
    EXPECT_NE(e.message().find(b.message), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(Table, SceneFileBad, ::testing::ValuesIn(bad_scenes()),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(SceneFile, ErrorTextReadsFilePathMessage) {
  try {
    load_scene_string(bad_scenes()[6].json, scenes_dir(), "scene.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "scene.json: /objects/0/radius: expected a positive number, got -1");
  }
}

}  // namespace
}  // namespace speclink
