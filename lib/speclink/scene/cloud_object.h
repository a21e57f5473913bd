// A point cloud made into a scene object: normals (estimated, or the file's with shape operators
// fitted to them), orientation, optional hole filling and splats, in one place shared by the
// scene loader (scene/scene_file.h), `speclink normals` and the tests.
//
//   cloud -> normals (cloud/normals.h or cloud/shape_from_normals.h)
//         -> orientation (cloud/orientation.h)
//         -> hole filling (cloud/hole_fill.h, opt in)
//         -> splats (geometry/splats.h, opt in)
//
// What was done, with counts and times, comes back as a CloudReport; describe() formats it for
// logs. Nothing here reads files or parses options.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "speclink/cloud/hole_fill.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/orientation.h"
#include "speclink/cloud/point_cloud.h"
#include "speclink/geometry/splat_cloud.h"

namespace speclink {

struct CloudObjectOptions {
  enum class Normals : std::uint8_t {
    kAuto,      // the file's normals when the cloud has them, else estimated
    kFromFile,  // the cloud's own normals (an error if it has none)
    kEstimate,  // estimated, whatever the cloud carries
  };
  Normals normals = Normals::kAuto;
  NormalOptions estimate;  // when estimated
  int shape_k = 0;         // normals from the file: neighbours of the shape-operator fit, 0 = 16
  // The orientation. The default (nullopt): OrientOptions::Method::kAuto (the sensors, a camera
  // at the origin, or outward); normals from the file are kept as they are.
  std::optional<OrientOptions> orient;
  // Where the cloud came from, for kAuto (OrientOptions::file_from_cloud) and the depth-levels
  // test of the automatic sizes (NormalOptions::file_from_cloud): the affine map from the
  // cloud's coordinates to its file's.
  glm::dmat4 file_from_cloud{1.0};
  std::optional<HoleFillOptions> fill_holes;  // opt in; needs an orientation
  std::optional<SplatOptions> splats;         // nullopt: stop after the estimates
};

struct FillReport {
  std::size_t points = 0;  // points added
  int depth = 0;           // Poisson depth used
  double gap = 0.0;        // HoleFillOptions::gap
  double spacing = 0.0;    // the cloud's sample spacing
  double seconds = 0.0;
};

struct CloudReport {
  std::size_t points = 0;  // the cloud's points (before hole filling)
  bool normals_from_file = false;
  NormalOptions::Method method = NormalOptions::Method::kJet;
  int k = 0;                  // requested: the estimate's k (0 = automatic) or the shape fit's
  double mean_k = 0.0;        // neighbourhood size used, averaged over the points
  double depth_levels = 0.0;  // SurfaceEstimates::depth_levels
  std::size_t refit = 0;      // SurfaceEstimates::refit
  OrientOptions::Method orient = OrientOptions::Method::kNone;  // requested (orientation.used:
                                                                // what kAuto chose)
  OrientReport orientation;
  std::array<std::size_t, 5> status{};  // per EstimateStatus, over the cloud's points
  // Points at a position an earlier point has (cloud/coincident.h: estimated as one), and the
  // position with the most points.
  std::size_t repeats = 0;
  std::size_t most_copies = 0;
  glm::dvec3 most_copied{0.0};
  std::optional<FillReport> fill;
  std::optional<SplatOptions> splat_options;  // set when splats were built
  std::size_t splats = 0;
  double estimate_seconds = 0.0, orient_seconds = 0.0, splat_seconds = 0.0;

  // Points without a normal, and with a normal but no curvature.
  std::size_t without_normal() const { return status[1] + status[2] + status[3]; }
  std::size_t without_curvature() const { return status[4]; }
};

struct CloudObject {
  PointCloud cloud;              // the input, with the hole-filling points appended
  SurfaceEstimates estimates;    // one per point of `cloud`, oriented
  std::size_t first_filled = 0;  // index of the first hole-filling point (cloud.size() if none)
  SplatCloud splats;             // empty unless CloudObjectOptions::splats
  CloudReport report;
};

// Runs the pipeline above on `cloud`. Throws std::invalid_argument with a message that names
// the step ("cannot estimate normals: ...", "cannot fill holes: ...", "cannot build splats:
// ...") for bad options or a cloud a step cannot work on, and for kFromFile without normals.
CloudObject build_cloud_object(PointCloud cloud, const CloudObjectOptions& options);

// The orientation for logs, e.g. "orient auto: viewpoint (a camera's view from the origin, 0.2 %
// of the points hidden; 241020 flipped, 0 unoriented)".
std::string describe_orientation(OrientOptions::Method requested, const OrientReport& report);
// What the automatic sizes found, for logs: "; depth levels at N % of seeds" where they found a
// depth camera's quantized z (SurfaceEstimates::depth_levels > 0), "; M refit over more
// neighbours" where points on a line were fitted again over larger ones (SurfaceEstimates::refit >
// 0); else empty.
std::string describe_sizes(double depth_levels, std::size_t refit);

// One line for logs, e.g. "normals estimated (jet, k auto, mean 14.2) in 0.812 s, orient outward
// (180000 flipped, 0 unoriented) in 0.210 s, 362272 splats (k 8, radius_scale 1.25, smooth
// surface) in 1.204 s".
std::string describe(const CloudReport& report);

}  // namespace speclink
