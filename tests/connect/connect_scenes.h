// The connection benchmark's scenes (issue 5), each in three representations of the same
// surfaces: analytic shapes, triangle meshes with exact vertex normals, and point clouds
// sampled from the shapes whose normals and curvature are estimated (jet fit) and splatted.
// Shared by tests/connect/*_test.cpp and tests/bench/connect_bench.cpp.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "geometry/geometry_test_util.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/point_cloud.h"
#include "speclink/geometry/splat_cloud.h"
#include "speclink/geometry/tessellate.h"
#include "speclink/geometry/world.h"

namespace speclink::test {

enum class Representation : std::uint8_t { kAnalytic, kMesh, kCloud };

inline const char* to_string(Representation r) {
  switch (r) {
    case Representation::kAnalytic:
      return "analytic";
    case Representation::kMesh:
      return "mesh";
    case Representation::kCloud:
      return "cloud";
  }
  return "?";
}

struct SceneDetail {
  int mesh_segments = 128;     // tessellate(): divisions around
  double cloud_density = 2e4;  // points per unit area for clouds
  int normal_k = 20;           // jet neighbourhood for clouds
};

// Adds `shape` to `world` in representation `rep`. outward(p, n) says whether an estimated
// normal n at p points the way the analytic one does (orientation of the cloud).
template <typename Outward>
std::uint32_t add_shape(World& world, const AnalyticShape& shape, Representation rep,
                        std::uint32_t material, const std::string& name, double area,
                        const SceneDetail& detail, std::uint64_t seed, Outward outward) {
  switch (rep) {
    case Representation::kAnalytic:
      return world.add(shape, material, name);
    case Representation::kMesh:
      return world.add(tessellate(shape, detail.mesh_segments), material, name);
    case Representation::kCloud: {
      PointCloud cloud;
      cloud.positions = sample_points(shape, std::size_t(area * detail.cloud_density), seed);
      NormalOptions options;
      options.method = NormalOptions::Method::kJet;
      options.k = detail.normal_k;
      SurfaceEstimates est = estimate_normals(cloud, options);
      for (std::size_t i = 0; i < est.size(); ++i)
        if (!outward(cloud.positions[i], glm::dvec3(est.normal[i]))) est.flip(i);
      return world.add(SplatCloud::from_estimates(cloud, est), material, name);
    }
  }
  return 0;
}

struct ConnectScene {
  std::string name;
  World world;
  glm::dvec3 x0{0.0};      // a diffuse point (on the floor)
  glm::dvec3 target{0.0};  // the light
  int max_events = 1;
  std::vector<std::uint32_t> casters;
};

// A glass ball (ior 1.5, radius 1, centre (0, 0, centre_height)) over a diffuse floor; x0 on
// the floor under it, the light above: two refractions. The ball's focal length is 1.5 from its
// centre: at centre_height 1.5 the floor point is in focus and the direction-to-target map folds
// (a hard case); the default 1.2 is the magnifier regime.
inline ConnectScene glass_sphere(Representation rep, const SceneDetail& detail = {},
                                 double centre_height = 1.2) {
  ConnectScene s;
  s.name =
      std::string(centre_height == 1.2 ? "glass-sphere/" : "glass-sphere-focus/") + to_string(rep);
  World& w = s.world;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}), floor, "floor");
  const glm::dvec3 c(0, 0, centre_height);
  s.casters.push_back(
      add_shape(w, AnalyticShape::sphere(c, 1.0), rep, glass, "ball", 4.0 * 3.14159265358979,
                detail, 11, [&](glm::dvec3 p, glm::dvec3 n) { return glm::dot(n, p - c) > 0; }));
  w.commit();
  s.x0 = {0.15, -0.1, 0.0};
  s.target = {0.3, 0.2, 5.0};
  s.max_events = 2;
  return s;
}

// The inside of a mirror ring (open cylinder, radius 1, from z = 0.05 to 0.55) on a diffuse
// floor, a point light just above the rim over the inside, off-axis: one reflection (the
// cardioid caustic). With the light outside the ring ({-1.6, 0.4, 1.6}), half the wall is unlit
// from x0's side and seeds there cannot converge (a hard case).
inline ConnectScene mirror_ring(Representation rep, const SceneDetail& detail = {},
                                const glm::dvec3& light = {-0.3, 0.4, 0.6}) {
  ConnectScene s;
  s.name = std::string(light.z < 0.7 ? "mirror-ring/" : "mirror-ring-outside/") + to_string(rep);
  World& w = s.world;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto mirror = w.add_material({Material::Kind::kMirror, glm::dvec3(0.95), 1.0, "mirror"});
  w.add(AnalyticShape::quad({-3, -3, 0}, {6, 0, 0}, {0, 6, 0}), floor, "floor");
  s.casters.push_back(
      add_shape(w, AnalyticShape::cylinder({0, 0, 0.3}, {0, 0, 1}, 1.0, 0.25), rep, mirror, "ring",
                2.0 * 3.14159265358979 * 0.5, detail, 12,
                [](glm::dvec3 p, glm::dvec3 n) { return n.x * p.x + n.y * p.y > 0; }));
  w.commit();
  s.x0 = {0.35, 0.1, 0.0};
  s.target = light;
  s.max_events = 1;
  return s;
}

// A glass layer (ior 1.5) on a mirror: a refracting quad at z = 0.4 (normal +z, out of the
// glass) over a mirror quad at z = 0.1; x0 and the light above: refract in, reflect, refract
// out.
inline ConnectScene slab_mirror(Representation rep, const SceneDetail& detail = {}) {
  ConnectScene s;
  s.name = std::string("slab-mirror/") + to_string(rep);
  World& w = s.world;
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  const auto mirror = w.add_material({Material::Kind::kMirror, glm::dvec3(0.95), 1.0, "mirror"});
  const auto up = [](glm::dvec3, glm::dvec3 n) { return n.z > 0; };
  s.casters.push_back(add_shape(w, AnalyticShape::quad({-1.5, -1.5, 0.4}, {3, 0, 0}, {0, 3, 0}),
                                rep, glass, "glass", 9.0, detail, 13, up));
  s.casters.push_back(add_shape(w, AnalyticShape::quad({-1.5, -1.5, 0.1}, {3, 0, 0}, {0, 3, 0}),
                                rep, mirror, "mirror", 9.0, detail, 14, up));
  w.commit();
  s.x0 = {-0.6, -0.2, 1.2};
  s.target = {0.5, 0.3, 1.5};
  s.max_events = 3;
  return s;
}

}  // namespace speclink::test
