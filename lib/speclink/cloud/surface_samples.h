// Analytic test surfaces sampled into point clouds, with their exact normals and principal
// curvatures at every sample: ground truth for the estimators of cloud/normals.h.
//
// Sign convention (the project's, see cloud/local_fit.h): curvatures are the eigenvalues of the
// shape operator S = dn/dx of the normal as given, k1 >= k2. Closed surfaces (sphere, cylinder,
// torus) get outward normals, so a sphere of radius r has k1 = k2 = +1/r. Height fields (plane,
// paraboloid, saddle) get the normal on their +z side, so the paraboloid z = c (x^2 + y^2) / 2
// has k1 = k2 = -c at its apex and the saddle z = c (x^2 - y^2) / 2 has k1 = c > 0 > k2 = -c.
//
// Sampling is deterministic for a seed (own generator and distributions, no std:: distribution
// whose output is implementation-defined) and sequential.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/cloud/point_cloud.h"
#include "speclink/core/enum_names.h"

namespace speclink {

struct Surface {
  enum class Kind : std::uint8_t {
    kPlane,       // z = 0 over [-half_extent, half_extent]^2
    kSphere,      // radius r about the origin
    kCylinder,    // radius r about the z axis, |z| <= half_extent, open (no caps)
    kTorus,       // tube radius r about a circle of radius R in the xy plane
    kParaboloid,  // z = c (x^2 + y^2) / 2 over the disk x^2 + y^2 <= half_extent^2
    kSaddle,      // z = c (x^2 - y^2) / 2 over the same disk
  };
  Kind kind = Kind::kTorus;
  double R = 2.0;            // torus: major radius
  double r = 0.7;            // sphere, cylinder, torus tube: radius
  double half_extent = 1.0;  // plane half side, cylinder half height, height-field disk radius
  double c = 1.0;            // paraboloid, saddle: curvature at the origin

  static Surface plane(double half_side = 1.0);
  static Surface sphere(double radius = 1.0);
  static Surface cylinder(double radius = 1.0, double half_height = 1.0);
  static Surface torus(double major = 2.0, double minor = 0.7);
  static Surface paraboloid(double curvature = 1.0, double disk_radius = 1.0);
  static Surface saddle(double curvature = 1.0, double disk_radius = 1.0);
};

template <>
struct EnumNames<Surface::Kind> {
  static constexpr std::array<EnumName<Surface::Kind>, 6> kValues{{
      {Surface::Kind::kPlane, "plane"},
      {Surface::Kind::kSphere, "sphere"},
      {Surface::Kind::kCylinder, "cylinder"},
      {Surface::Kind::kTorus, "torus"},
      {Surface::Kind::kParaboloid, "paraboloid"},
      {Surface::Kind::kSaddle, "saddle"},
  }};
};

// How samples are spread over the surface.
enum class Density : std::uint8_t {
  kUniform,     // uniform per unit area (rejection sampling where the parameterisation is not)
  kNonUniform,  // area density ramping 10:1 along x: proportional to 0.1 + 0.9 t^2,
                // t = (x - x_min) / (x_max - x_min) over the surface's bounding box
};

// Exact local geometry of a surface point.
struct SurfacePoint {
  glm::dvec3 position{0.0};
  glm::dvec3 normal{0.0, 0.0, 1.0};  // unit, oriented as in the header comment
  double k1 = 0.0, k2 = 0.0;         // principal curvatures, k1 >= k2
  glm::dvec3 dir1{1.0, 0.0, 0.0};    // unit principal direction of k1 (any tangent if umbilic)
};

// Bounding box of the noise-free surface, and its diagonal (the noise scale).
Bounds surface_bounds(const Surface& surface);

// The exact geometry at the surface point with parameters (s, t): plane/height fields x = s,
// y = t; sphere longitude s, polar angle t from +z; cylinder angle s, height t; torus angle s
// about z and tube angle t (t = 0 on the outer equator).
SurfacePoint surface_point(const Surface& surface, double s, double t);

// n samples of `surface`. Each position is a noise-free sample displaced by isotropic Gaussian
// noise of standard deviation noise_fraction * surface_bounds(surface).diagonal() per axis. The
// true_* outputs (each optional) get the exact normal, k1, k2 and k1 direction at the
// noise-free sample. The cloud has position_type kFloat64 and one scan without a sensor.
PointCloud sample_surface(const Surface& surface, std::size_t n, double noise_fraction,
                          Density density, std::uint64_t seed,
                          std::vector<glm::dvec3>* true_normals = nullptr,
                          std::vector<double>* true_k1 = nullptr,
                          std::vector<double>* true_k2 = nullptr,
                          std::vector<glm::dvec3>* true_dir1 = nullptr);

}  // namespace speclink
