// Shape operators from given normals (docs/method.md section 3): when a file already carries
// oriented normals, each point's S = dn/dx is the least-squares fit over its k nearest
// neighbours of
//     P (n_j - n_i) = S (p_j - p_i),   S symmetric and tangent (S n_i = 0),
// with both sides projected into the tangent plane P of n_i, i.e. a symmetric 2x2 matrix in a
// tangent frame (3 unknowns, 2 equations per neighbour). Sign convention of cloud/local_fit.h:
// an outward sphere of radius r gives S = (I - n n^T) / r, k1 = k2 = +1/r. On a sphere or a
// cylinder with exact normals the relation is exact; elsewhere the error is first order in the
// neighbourhood radius times the curvature's rate of change.
//
// A neighbour whose normal points into the other hemisphere of n_i is flipped before the fit,
// so the result follows each point's own normal even if the input is not consistently
// oriented. Parallel over points (TBB), bitwise identical for any thread count.
#pragma once

#include <cstddef>
#include <span>

#include <glm/vec3.hpp>

#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/point_cloud.h"

namespace speclink {

struct ShapeFromNormalsOptions {
  int k = 16;  // neighbourhood size including the point itself, >= 3
  // Fits whose normal-equation matrix has eigenvalue ratio (min / max) below this are
  // ill-conditioned (e.g. all neighbours on a line): normal kept, S = 0.
  double min_conditioning = 1e-6;
};

// A SurfaceEstimates (method kJet, so it has curvature and works with SplatCloud::from_estimates
// and orient_normals) whose normals are the given ones, normalized. Per point status:
//   kOk                 S, k1 >= k2 and dir1 from the fit
//   kIllConditionedFit  normal kept, S = 0 (fewer than 2 usable neighbours or ill-conditioned)
//   kTooFewNeighbours   the given normal is zero or not finite: no normal (everything 0)
// variation is the PCA surface variation of the neighbourhood; k_used counts the point and the
// neighbours with a usable normal. `tree` must be built over cloud.positions (built when null).
// Throws std::invalid_argument if normals.size() != cloud.size(), k < 3 or k > 65535, or the tree
// has the wrong size.
SurfaceEstimates shape_from_normals(const PointCloud& cloud, std::span<const glm::vec3> normals,
                                    const ShapeFromNormalsOptions& options = {},
                                    const KdTree* tree = nullptr);

}  // namespace speclink
