#include "speclink/cloud/surface_samples.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

#include <glm/geometric.hpp>

namespace speclink {
namespace {

constexpr double kPi = std::numbers::pi;

// Uniform doubles and Gaussians from std::mt19937_64, whose output the standard fixes.
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  // Uniform in [0, 1).
  double uniform() { return double(engine_() >> 11) * 0x1p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Standard normal (Box-Muller, both values used).
  double gaussian() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    const double m = std::sqrt(-2.0 * std::log(u1));
    spare_ = m * std::sin(2.0 * kPi * u2);
    has_spare_ = true;
    return m * std::cos(2.0 * kPi * u2);
  }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// Principal curvatures and k1 direction of the symmetric tangent operator S (3x3, world)
// restricted to the plane orthogonal to n, from the orthonormal tangent basis (t1, t2).
void principal(const glm::dmat3& s, const glm::dvec3& n, const glm::dvec3& t1, SurfacePoint& out) {
  const glm::dvec3 t2 = glm::cross(n, t1);
  const double a = glm::dot(t1, s * t1), b = glm::dot(t1, s * t2), d = glm::dot(t2, s * t2);
  const double mean = 0.5 * (a + d), half = 0.5 * (a - d);
  const double rad = std::hypot(half, b);
  out.k1 = mean + rad;
  out.k2 = mean - rad;
  const double theta = 0.5 * std::atan2(b, half);
  out.dir1 = std::cos(theta) * t1 + std::sin(theta) * t2;
}

// Height field z = f(x, y) with gradient g and Hessian h at (x, y), normal on the +z side.
// S = dn/dx = -J I^-1 H I^-1 J^T / W with J = [e_x + g_x e_z, e_y + g_y e_z], I = J^T J,
// W = sqrt(1 + |g|^2) (docs/method.md section 3; the same Monge-patch formula as local_fit.cpp).
SurfacePoint height_field(double x, double y, double z, double gx, double gy, double hxx,
                          double hxy, double hyy) {
  SurfacePoint p;
  p.position = {x, y, z};
  const double w2 = 1.0 + gx * gx + gy * gy, w = std::sqrt(w2);
  p.normal = glm::dvec3(-gx, -gy, 1.0) / w;
  // I^-1 = [[1 + gy^2, -gx gy], [-gx gy, 1 + gx^2]] / W^2.
  const double i00 = (1.0 + gy * gy) / w2, i01 = -gx * gy / w2, i11 = (1.0 + gx * gx) / w2;
  // M = I^-1 H I^-1 (2x2 symmetric).
  const double a00 = i00 * hxx + i01 * hxy, a01 = i00 * hxy + i01 * hyy;
  const double a10 = i01 * hxx + i11 * hxy, a11 = i01 * hxy + i11 * hyy;
  const double m00 = a00 * i00 + a01 * i01, m01 = a00 * i01 + a01 * i11;
  const double m11 = a10 * i01 + a11 * i11;
  const glm::dvec3 jx(1.0, 0.0, gx), jy(0.0, 1.0, gy);
  glm::dmat3 s(0.0);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      s[c][r] = -(jx[r] * (m00 * jx[c] + m01 * jy[c]) + jy[r] * (m01 * jx[c] + m11 * jy[c])) / w;
  principal(s, p.normal, glm::normalize(jx - glm::dot(jx, p.normal) * p.normal), p);
  return p;
}

void check(const Surface& s) {
  const bool ok = s.half_extent > 0.0 && std::isfinite(s.half_extent) &&
                  ((s.kind != Surface::Kind::kSphere && s.kind != Surface::Kind::kCylinder &&
                    s.kind != Surface::Kind::kTorus) ||
                   (s.r > 0.0 && std::isfinite(s.r))) &&
                  (s.kind != Surface::Kind::kTorus || (s.R > s.r && std::isfinite(s.R))) &&
                  std::isfinite(s.c);
  if (!ok)
    throw std::invalid_argument("sample_surface: bad parameters for a " +
                                std::string(to_string(s.kind)));
}

}  // namespace

Surface Surface::plane(double half_side) {
  Surface s;
  s.kind = Kind::kPlane;
  s.half_extent = half_side;
  return s;
}
Surface Surface::sphere(double radius) {
  Surface s;
  s.kind = Kind::kSphere;
  s.r = radius;
  return s;
}
Surface Surface::cylinder(double radius, double half_height) {
  Surface s;
  s.kind = Kind::kCylinder;
  s.r = radius;
  s.half_extent = half_height;
  return s;
}
Surface Surface::torus(double major, double minor) {
  Surface s;
  s.kind = Kind::kTorus;
  s.R = major;
  s.r = minor;
  return s;
}
Surface Surface::paraboloid(double curvature, double disk_radius) {
  Surface s;
  s.kind = Kind::kParaboloid;
  s.c = curvature;
  s.half_extent = disk_radius;
  return s;
}
Surface Surface::saddle(double curvature, double disk_radius) {
  Surface s;
  s.kind = Kind::kSaddle;
  s.c = curvature;
  s.half_extent = disk_radius;
  return s;
}

Bounds surface_bounds(const Surface& s) {
  Bounds b;
  b.valid = true;
  const double h = s.half_extent;
  switch (s.kind) {
    case Surface::Kind::kPlane:
      b.min = {-h, -h, 0.0}, b.max = {h, h, 0.0};
      break;
    case Surface::Kind::kSphere:
      b.min = glm::dvec3(-s.r), b.max = glm::dvec3(s.r);
      break;
    case Surface::Kind::kCylinder:
      b.min = {-s.r, -s.r, -h}, b.max = {s.r, s.r, h};
      break;
    case Surface::Kind::kTorus: {
      const double e = s.R + s.r;
      b.min = {-e, -e, -s.r}, b.max = {e, e, s.r};
      break;
    }
    case Surface::Kind::kParaboloid: {
      const double z = 0.5 * s.c * h * h;
      b.min = {-h, -h, std::min(0.0, z)}, b.max = {h, h, std::max(0.0, z)};
      break;
    }
    case Surface::Kind::kSaddle: {
      const double z = 0.5 * std::abs(s.c) * h * h;
      b.min = {-h, -h, -z}, b.max = {h, h, z};
      break;
    }
  }
  return b;
}

SurfacePoint surface_point(const Surface& sf, double s, double t) {
  SurfacePoint p;
  switch (sf.kind) {
    case Surface::Kind::kPlane:
      p.position = {s, t, 0.0};
      break;
    case Surface::Kind::kSphere: {
      p.normal = {std::sin(t) * std::cos(s), std::sin(t) * std::sin(s), std::cos(t)};
      p.position = sf.r * p.normal;
      p.k1 = p.k2 = 1.0 / sf.r;
      const glm::dvec3 east(-std::sin(s), std::cos(s), 0.0);
      p.dir1 = glm::normalize(east - glm::dot(east, p.normal) * p.normal);
      break;
    }
    case Surface::Kind::kCylinder:
      p.normal = {std::cos(s), std::sin(s), 0.0};
      p.position = {sf.r * p.normal.x, sf.r * p.normal.y, t};
      p.k1 = 1.0 / sf.r;
      p.dir1 = {-std::sin(s), std::cos(s), 0.0};
      break;
    case Surface::Kind::kTorus: {
      const double ring = sf.R + sf.r * std::cos(t);
      p.normal = {std::cos(t) * std::cos(s), std::cos(t) * std::sin(s), std::sin(t)};
      p.position = {ring * std::cos(s), ring * std::sin(s), sf.r * std::sin(t)};
      const double k_tube = 1.0 / sf.r, k_ring = std::cos(t) / ring;
      const glm::dvec3 d_tube(-std::sin(t) * std::cos(s), -std::sin(t) * std::sin(s), std::cos(t));
      const glm::dvec3 d_ring(-std::sin(s), std::cos(s), 0.0);
      p.k1 = std::max(k_tube, k_ring);
      p.k2 = std::min(k_tube, k_ring);
      p.dir1 = k_tube >= k_ring ? d_tube : d_ring;
      break;
    }
    case Surface::Kind::kParaboloid:
      p = height_field(s, t, 0.5 * sf.c * (s * s + t * t), sf.c * s, sf.c * t, sf.c, 0.0, sf.c);
      break;
    case Surface::Kind::kSaddle:
      p = height_field(s, t, 0.5 * sf.c * (s * s - t * t), sf.c * s, -sf.c * t, sf.c, 0.0, -sf.c);
      break;
  }
  return p;
}

PointCloud sample_surface(const Surface& surface, std::size_t n, double noise_fraction,
                          Density density, std::uint64_t seed,
                          std::vector<glm::dvec3>* true_normals, std::vector<double>* true_k1,
                          std::vector<double>* true_k2, std::vector<glm::dvec3>* true_dir1) {
  check(surface);
  if (!(noise_fraction >= 0.0) || !std::isfinite(noise_fraction))
    throw std::invalid_argument("sample_surface: noise fraction must be finite and >= 0");
  const Bounds bounds = surface_bounds(surface);
  const double sigma = noise_fraction * bounds.diagonal();
  const double h = surface.half_extent;
  Random rng(seed);

  PointCloud cloud;
  cloud.position_type = ScalarType::kFloat64;
  cloud.positions.reserve(n);
  if (true_normals) true_normals->clear(), true_normals->reserve(n);
  if (true_k1) true_k1->clear(), true_k1->reserve(n);
  if (true_k2) true_k2->clear(), true_k2->reserve(n);
  if (true_dir1) true_dir1->clear(), true_dir1->reserve(n);

  while (cloud.positions.size() < n) {
    // A candidate (s, t) and the acceptance probability that makes it area-uniform.
    double s = 0.0, t = 0.0, accept = 1.0;
    switch (surface.kind) {
      case Surface::Kind::kPlane:
        s = rng.uniform(-h, h), t = rng.uniform(-h, h);
        break;
      case Surface::Kind::kSphere:
        s = rng.uniform(0.0, 2.0 * kPi),
        t = std::acos(std::clamp(rng.uniform(-1.0, 1.0), -1.0, 1.0));
        break;
      case Surface::Kind::kCylinder:
        s = rng.uniform(0.0, 2.0 * kPi), t = rng.uniform(-h, h);
        break;
      case Surface::Kind::kTorus:
        s = rng.uniform(0.0, 2.0 * kPi), t = rng.uniform(0.0, 2.0 * kPi);
        accept = (surface.R + surface.r * std::cos(t)) / (surface.R + surface.r);
        break;
      case Surface::Kind::kParaboloid:
      case Surface::Kind::kSaddle: {
        s = rng.uniform(-h, h), t = rng.uniform(-h, h);
        const double rho2 = s * s + t * t;
        if (rho2 > h * h) continue;
        const double c2 = surface.c * surface.c;
        accept = std::sqrt((1.0 + c2 * rho2) / (1.0 + c2 * h * h));
        break;
      }
    }
    const SurfacePoint p = surface_point(surface, s, t);
    if (density == Density::kNonUniform) {
      const double span = bounds.max.x - bounds.min.x;
      const double x = span > 0.0 ? (p.position.x - bounds.min.x) / span : 0.0;
      accept *= 0.1 + 0.9 * x * x;
    }
    if (accept < 1.0 && rng.uniform() >= accept) continue;
    glm::dvec3 q = p.position;
    if (sigma > 0.0) q += sigma * glm::dvec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
    cloud.positions.push_back(q);
    if (true_normals) true_normals->push_back(p.normal);
    if (true_k1) true_k1->push_back(p.k1);
    if (true_k2) true_k2->push_back(p.k2);
    if (true_dir1) true_dir1->push_back(p.dir1);
  }
  Scan scan;
  scan.source = "sample:" + std::string(to_string(surface.kind));
  scan.point_count = n;
  cloud.scans.push_back(scan);
  return cloud;
}

}  // namespace speclink
