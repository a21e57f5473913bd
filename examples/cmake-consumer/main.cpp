// A program built against an installed speclink (find_package(speclink), speclink::speclink):
// normals of a sampled sphere, a mirror reflection found by a specular connection, and, given a
// file, the cloud read from it. Each result is checked against the exact answer; the exit code
// is 0 only if all hold.
//   usage: consumer [CLOUD]
#include <cmath>
#include <cstdio>
#include <exception>
#include <numbers>

#include <glm/geometric.hpp>

#include "speclink/cloud/normals.h"
#include "speclink/cloud/orientation.h"
#include "speclink/connect/search.h"
#include "speclink/core/error.h"
#include "speclink/io/cloud_io.h"
#include "speclink/scene/scene_file.h"

namespace {

// Jet normals and curvature of 4000 points on a sphere of radius 2, oriented outward: each
// normal radial within 1 degree, k1 and k2 within 5 % of 1 / 2.
bool sphere_normals() {
  constexpr double kRadius = 2.0;
  constexpr int kPoints = 4000;
  speclink::PointCloud cloud;
  for (int i = 0; i < kPoints; ++i) {  // Fibonacci sphere
    const double z = 1.0 - 2.0 * (i + 0.5) / kPoints, r = std::sqrt(1.0 - z * z);
    const double phi = i * std::numbers::pi * (3.0 - std::sqrt(5.0));
    cloud.positions.push_back(kRadius * glm::dvec3(r * std::cos(phi), r * std::sin(phi), z));
  }
  speclink::NormalOptions options;
  options.k = 16;
  speclink::SurfaceEstimates e = speclink::estimate_normals(cloud, options);
  speclink::OrientOptions orient;
  orient.method = speclink::OrientOptions::Method::kOutward;
  speclink::orient_normals(cloud, e, orient);
  double worst_deg = 0.0, worst_k = 0.0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (e.status[i] != speclink::EstimateStatus::kOk) return false;
    const double c = glm::dot(glm::dvec3(e.normal[i]), glm::normalize(cloud.positions[i]));
    worst_deg = std::max(worst_deg, std::acos(std::min(1.0, c)) * 180.0 / std::numbers::pi);
    for (const float k : {e.k1[i], e.k2[i]})
      worst_k = std::max(worst_k, std::abs(k * kRadius - 1.0));
  }
  const bool ok = worst_deg < 1.0 && worst_k < 0.05;
  std::printf("sphere normals: %zu points, worst normal %.3f deg, worst curvature %.2f %% (%s)\n",
              cloud.size(), worst_deg, 100.0 * worst_k, ok ? "ok" : "FAILED");
  return ok;
}

// A connection from x0 to a target off a mirror sphere: one reflection whose normal bisects
// the directions to x0 and to the target.
bool mirror_connection() {
  const speclink::LoadedScene scene = speclink::load_scene_string(R"({
    "materials": {"chrome": {"type": "mirror", "albedo": 1}},
    "objects": [{"name": "ball", "type": "sphere", "material": "chrome",
                 "center": [0, 0, 0], "radius": 1}],
    "lights": [{"type": "point", "position": [0, 3, 1], "intensity": 1}]
  })",
                                                                  ".", "consumer.json");
  const glm::dvec3 x0(3.0, 0.5, 0.0), target(0.0, 3.0, 1.0);
  const speclink::SpecularTracer tracer(scene.world);
  speclink::SearchOptions options;
  options.solve.trace.max_events = 1;
  const speclink::SearchResult r = speclink::find_connections(tracer, x0, target, options);
  if (r.solutions.size() != 1 || r.solutions[0].connection.vertices.size() != 1) {
    std::printf("mirror connection: %zu solutions, expected 1 (FAILED)\n", r.solutions.size());
    return false;
  }
  const speclink::PathVertex& v = r.solutions[0].connection.vertices[0];
  const glm::dvec3 bisector =
      glm::normalize(glm::normalize(x0 - v.p) + glm::normalize(target - v.p));
  const double deg = std::acos(std::min(1.0, glm::dot(bisector, v.n))) * 180.0 / std::numbers::pi;
  const bool ok = std::abs(glm::length(v.p) - 1.0) < 1e-6 && deg < 1e-4;
  std::printf(
      "mirror connection: vertex (%.6f, %.6f, %.6f), law of reflection within %.2g deg (%s)\n",
      v.p.x, v.p.y, v.p.z, deg, ok ? "ok" : "FAILED");
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 2) {
    std::fprintf(stderr, "usage: consumer [CLOUD]\n");
    return 2;
  }
  try {
    bool ok = sphere_normals();
    ok = mirror_connection() && ok;
    if (argc == 2) {
      const speclink::PointCloud cloud = speclink::read_cloud(argv[1]);
      std::printf("%s: %zu points\n", argv[1], cloud.size());
      ok = ok && !cloud.empty();
    }
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
