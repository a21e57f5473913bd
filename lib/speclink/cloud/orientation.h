// Consistent orientation of estimated normals (docs/method.md section 3): towards the sensor that
// captured each point, towards one viewpoint, or by propagation over a minimum spanning tree of
// the kNN graph (Hoppe et al. 1992, "Surface reconstruction from unorganized points").
//
// Reversing a normal reverses everything that depends on its sign (SurfaceEstimates::flip):
// S -> -S and (k1, k2) -> (-k2, -k1), so a sphere oriented outward has k1 = k2 = +1/r and
// oriented inward -1/r (see cloud/local_fit.h). Points without a normal are left alone.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "speclink/cloud/camera_view.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/point_cloud.h"
#include "speclink/core/enum_names.h"

namespace speclink {

struct OrientOptions {
  enum class Method : std::uint8_t {
    kNone,       // leave the normals as estimated (canonical hemisphere n.z > 0)
    kSensor,     // towards each point's sensor (PointCloud::scans / scan_of_point): a
                 // Sensor::kPoint towards its origin, a kDirection along its direction; points
                 // whose scan has no sensor are left alone (counted as unoriented)
    kViewpoint,  // every normal towards `viewpoint`
    kMst,        // propagation along a minimum spanning tree of the symmetric kNN graph of the
                 // points with a normal, edge weights 1 - |n_i . n_j|, from the highest point
                 // (max z; ties: lowest index) of each connected component, whose normal is
                 // turned to n.z >= 0
    kOutward,    // for closed surfaces: kMst, then every connected component whose normals
                 // point inward on balance (sum over it of n . (p - c) < 0, c its centroid) is
                 // flipped as a whole
    kAuto,       // kSensor when every scan has a sensor; else kViewpoint at the origin when the
                 // cloud is a camera's view from there (cloud/camera_view.h: in front of PCL's
                 // default pose, one surface per line of sight); else kOutward
  };
  Method method = Method::kAuto;
  glm::dvec3 viewpoint{0.0};  // kViewpoint
  int k = 10;  // kMst, kOutward: neighbours per point in the graph (the point excluded)
  // kAuto: the affine map from the cloud's coordinates to the file's, where PCL's default pose
  // (the origin, looking along +z) is tested (a scene's transform, inverted). Its camera is
  // then at file_from_cloud^-1 (0).
  glm::dmat4 file_from_cloud{1.0};
};

struct OrientReport {
  OrientOptions::Method used = OrientOptions::Method::kNone;  // the method, kAuto's choice
  std::size_t flipped = 0;                                    // normals reversed
  std::size_t unoriented = 0;      // normals the method could not orient (no sensor; on the
                                   // sensor's or viewpoint's plane, n . (v - p) == 0)
  std::size_t components = 0;      // kMst, kOutward: connected components (points with a normal)
  std::optional<CameraView> view;  // kAuto without sensors: the test of the origin's view
};

// The methods' names as the scene format and the CLI spell them.
template <>
struct EnumNames<OrientOptions::Method> {
  static constexpr std::array<EnumName<OrientOptions::Method>, 6> kValues{{
      {OrientOptions::Method::kNone, "none"},
      {OrientOptions::Method::kSensor, "sensor"},
      {OrientOptions::Method::kViewpoint, "viewpoint"},
      {OrientOptions::Method::kMst, "mst"},
      {OrientOptions::Method::kOutward, "outward"},
      {OrientOptions::Method::kAuto, "auto"},
  }};
};

// Whether the cloud lists scans and every one has a sensor (kSensor can orient every point).
bool knows_sensors(const PointCloud& cloud);

// Orients `estimates` (made over `cloud`) in place. kMst and kOutward work on the distinct
// positions (cloud/coincident.h; copies of a point would fill each other's neighbourhoods): each
// is represented by its first point with a normal, and the other points there are turned to it.
// Deterministic for any thread count (ties broken by index). Throws std::invalid_argument on
// size mismatches or k < 1 for kMst or kOutward.
OrientReport orient_normals(const PointCloud& cloud, SurfaceEstimates& estimates,
                            const OrientOptions& options);

// The same for bare normals (one per point, e.g. PointCloud::normals); zero normals count as
// missing.
OrientReport orient_normals(const PointCloud& cloud, std::span<glm::vec3> normals,
                            const OrientOptions& options);

}  // namespace speclink
