// The render tests' shared pieces (integrator_test.cpp, integrator_caustic_test.cpp,
// render_test.cpp, through_split_test.cpp): a point light, a glass ball over a floor under a
// sphere light, the mean of one-sample estimates with its standard error, and the share of a
// pixel a sphere light covers.
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "speclink/geometry/analytic.h"
#include "speclink/geometry/world.h"
#include "speclink/render/camera.h"

namespace speclink::test {

inline Light point_light(const glm::dvec3& p, double intensity) {
  Light l;
  l.kind = Light::Kind::kPoint;
  l.position = p;
  l.emission = glm::dvec3(intensity);
  return l;
}

// The share of pixel (x, y) whose camera rays meet sphere light l (nothing in front), from n x n
// points of it.
inline double sphere_light_share(const Camera& cam, const Light& l, int x, int y, int n) {
  double share = 0.0;
  for (int j = 0; j < n * n; ++j) {
    const Ray r = camera_ray(cam, x + (j % n + 0.5) / n, y + (j / n + 0.5) / n);
    const glm::dvec3 oc = r.origin - l.position;
    const double b = glm::dot(oc, r.dir), c = glm::dot(oc, oc) - l.radius * l.radius;
    share += (b * b - c > 0.0) / double(n * n);
  }
  return share;
}

// The mean and standard error of n one-sample estimates (x component).
struct Mean {
  double mean, sigma;
};
template <typename F>
inline Mean estimate(int n, F&& sample) {
  double s = 0.0, s2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double v = sample();
    s += v;
    s2 += v * v;
  }
  const double m = s / n;
  return {m, std::sqrt(std::max(0.0, s2 / n - m * m) / n)};
}

// A glass ball (ior 1.5, radius 1, centre 1.2 above a diffuse floor, `tint`) under a spherical
// light, added to w (not committed).
inline void add_glass_ball_under_sphere_light(World& w, const glm::dvec3& tint,
                                              const glm::dvec3& centre, double radius,
                                              double radiance) {
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto glass = w.add_material({Material::Kind::kDielectric, tint, 1.5, "glass"});
  w.add(AnalyticShape::quad({-4, -4, 0}, {8, 0, 0}, {0, 8, 0}), floor, "floor");
  w.add(AnalyticShape::sphere({0, 0, 1.2}, 1.0), glass, "ball");
  Light l;
  l.kind = Light::Kind::kSphere;
  l.position = centre;
  l.radius = radius;
  l.emission = glm::dvec3(radiance);
  w.add_light(l);
}

// The same, committed; the light by default small (radius 0.15, radiance 100) at (0.3, 0.2, 5).
inline World glass_ball_under_sphere_light(const glm::dvec3& tint,
                                           const glm::dvec3& centre = {0.3, 0.2, 5.0},
                                           double radius = 0.15, double radiance = 100.0) {
  World w;
  add_glass_ball_under_sphere_light(w, tint, centre, radius, radiance);
  w.commit();
  return w;
}

}  // namespace speclink::test
