// Fits over one neighbourhood of a point cloud (docs/method.md section 3): the PCA frame (normal
// and surface variation), a robust 3x3 symmetric eigen-decomposition, and the quadric ("jet")
// height field z = a u^2 + b uv + c v^2 + d u + e v + f whose tilt refines the normal and whose
// second fundamental form gives the principal curvatures and the shape operator.
//
// SIGN CONVENTION (project-wide; the ray and solver code rely on it): the shape operator is
// S = dn/dx, the derivative of the unit normal *as oriented* along the surface, a symmetric 3x3
// world-space matrix acting on the tangent plane (S n = 0). The principal curvatures k1 >= k2 are
// its eigenvalues on the tangent plane with unit directions d1, d2, so
//     S = k1 d1 d1^T + k2 d2 d2^T,   H = (k1 + k2) / 2,   K = k1 k2.
// A sphere of radius r with OUTWARD normals has S = (I - n n^T) / r and k1 = k2 = +1/r: positive
// curvature means the surface bends away from the side the normal points to. Flipping the normal
// flips S, and (k1, k2) becomes (-k2, -k1) with d1 and d2 exchanged.
//
// Everything here is allocation-free and works on offsets p_i - q from the query point q, in
// double: far from the origin the offsets of nearby points are exact, so results do not depend
// on where the cloud sits.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "speclink/core/enum_names.h"

namespace speclink {

// Why an estimate is missing or partial. Invalid values are zero, never NaN.
enum class EstimateStatus : std::uint8_t {
  kOk,                 // normal valid (and, for the jet, curvature and shape operator)
  kTooFewNeighbours,   // fewer than 3 points: no normal
  kCoincidentPoints,   // the neighbourhood is copies of one point (see cloud/normals.h), or
                       // its spread is below rounding: no normal
  kCollinear,          // the points lie on a line: no normal
  kIllConditionedFit,  // jet only: fewer than 6 points or an ill-conditioned quadric fit; the
                       // normal is the PCA normal, curvature and shape operator are zero
};

template <>
struct EnumNames<EstimateStatus> {
  static constexpr std::array<EnumName<EstimateStatus>, 5> kValues{{
      {EstimateStatus::kOk, "ok"},
      {EstimateStatus::kTooFewNeighbours, "too few neighbours"},
      {EstimateStatus::kCoincidentPoints, "coincident points"},
      {EstimateStatus::kCollinear, "collinear points"},
      {EstimateStatus::kIllConditionedFit, "ill-conditioned fit"},
  }};
};
// Whether an estimate with this status carries a normal.
constexpr bool has_normal(EstimateStatus s) {
  return s == EstimateStatus::kOk || s == EstimateStatus::kIllConditionedFit;
}

// A symmetric 3x3 matrix by its 6 distinct entries.
struct SymMat3 {
  double xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;

  glm::dmat3 matrix() const;
  glm::dvec3 operator*(const glm::dvec3& v) const {
    return {xx * v.x + xy * v.y + xz * v.z, xy * v.x + yy * v.y + yz * v.z,
            xz * v.x + yz * v.y + zz * v.z};
  }
  // k1 d1 d1^T + k2 d2 d2^T.
  static SymMat3 from_principal(double k1, const glm::dvec3& d1, double k2, const glm::dvec3& d2);
};

// --- 3x3 symmetric eigen-decomposition

enum class EigenSolver : std::uint8_t {
  kAuto,         // kDirect, falling back to kJacobi when two eigenvalues are close (default)
  kDirect,       // closed-form eigenvalues, eigenvectors by cross products (Eberly 2014)
  kJacobi,       // cyclic Jacobi rotations to full precision
  kEigen,        // Eigen::SelfAdjointEigenSolver::compute (tridiagonal QL), for reference
  kEigenDirect,  // Eigen::SelfAdjointEigenSolver::computeDirect, for reference
};

struct SymEigen3 {
  glm::dvec3 values{0.0};   // ascending
  glm::dmat3 vectors{1.0};  // column i: unit eigenvector of values[i]; det = +1
};

// Never fails: a matrix with non-finite entries gives zero values and the identity.
SymEigen3 sym_eigen3(const SymMat3& a, EigenSolver solver = EigenSolver::kAuto);

// --- PCA frame

// Below these ratios of covariance eigenvalues a neighbourhood is degenerate.
inline constexpr double kCollinearRatio = 1e-10;  // l1 / l2: the points are on a line

struct PcaFrame {
  EstimateStatus status = EstimateStatus::kTooFewNeighbours;
  int count = 0;                // points used
  glm::dvec3 centroid{0.0};     // mean offset from the query point
  glm::dvec3 eigenvalues{0.0};  // of the covariance (divided by count), l0 <= l1 <= l2
  glm::dvec3 normal{0.0};       // unit eigenvector of l0 (sign as computed); zero unless kOk
  glm::dvec3 u{0.0}, v{0.0};    // unit eigenvectors of l2 and l1, cross(u, v) == normal
  double variation = 0.0;       // surface variation l0 / (l0 + l1 + l2), in [0, 1/3]
};

// PCA of the points q + offsets[i]: covariance accumulated in double about the offsets' mean.
// `resolution` is the length below which offsets are rounding noise (about DBL_EPSILON times the
// coordinates' magnitude): a spread below it counts as coincident points.
PcaFrame fit_pca(std::span<const glm::dvec3> offsets, double resolution = 0.0,
                 EigenSolver solver = EigenSolver::kAuto);

// --- jet (quadric) fit

struct JetOptions {
  // 2: the quadric; 3: a cubic height field (10 coefficients, needs 10 points), whose extra
  // terms absorb the quadric's main bias at large neighbourhoods. Curvature comes from the
  // quadratic part either way.
  int degree = 2;
  // Weights w_i = exp(-|o_i|^2 / (2 (bandwidth h)^2)), h the largest |o_i|; 0 = unweighted.
  double bandwidth = 0.0;
  // Fits whose smallest relative Cholesky pivot (1 - R^2 of a basis function regressed on the
  // others; 1 for orthogonal ones) falls below this are ill-conditioned.
  double min_pivot = 1e-6;
  // > 0, unweighted fits with stats: JetStats::noise_correlation over the pairs of points closer
  // than this fraction of the neighbourhood's radius (the largest |o_i|). Meaningful well below
  // the whole neighbourhood (a cubic over 64 points: up to about 0.4), where the pairs hold only
  // part of what the fit absorbs.
  double correlation_radius = 0.0;
};

struct JetFit {
  EstimateStatus status = EstimateStatus::kTooFewNeighbours;  // kOk or the reason
  glm::dvec3 normal{0.0};     // refined unit normal on the side of the frame's normal (PCA's when
                              // kIllConditionedFit, zero without a normal)
  double k1 = 0.0, k2 = 0.0;  // principal curvatures, k1 >= k2
  glm::dvec3 dir1{0.0}, dir2{0.0};  // unit principal directions; cross(dir1, dir2) == normal
  SymMat3 shape;                    // S = dn/dx (world space), S * normal == 0
  // The height field's quadratic part, world units, in the frame (u, v, w) at the query point:
  // w = a u^2 + b uv + c v^2 + d u + e v + f (+ cubic terms for degree 3, not kept).
  std::array<double, 6> coeffs{};  // a b c d e f
  glm::dvec3 frame_u{0.0}, frame_v{0.0}, frame_w{0.0};
  double min_pivot = 0.0;  // conditioning measure of the fit (see JetOptions)

  double mean_curvature() const { return 0.5 * (k1 + k2); }
  double gaussian_curvature() const { return k1 * k2; }
  // The fitted surface point above (u, v) and its unit normal (on the frame_w side), as offsets
  // from the query point. The estimates above are these at (u, v) = (0, 0).
  glm::dvec3 point(double u, double v) const;
  glm::dvec3 normal_at(double u, double v) const;
};

// Uncertainty of a jet fit (weighted least squares with residual noise sigma along w), as used
// by scale selection. All zero unless the fit's status is kOk.
struct JetStats {
  // Effective residual degrees of freedom: sum(w) - tr(M^-1 M2), M = sum w phi phi^T,
  // M2 = sum w^2 phi phi^T (n - 6 unweighted).
  double dof = 0.0;
  // Unbiased estimate of sigma^2 (world units^2): weighted residual sum of squares / dof.
  double residual_variance = 0.0;
  // Variance of the normal's tilt (radians^2, summed over both tangent axes) per unit sigma^2
  // (1 / length^2): the (d, e) block of M^-1 M2 M^-1, unscaled.
  double tilt_variance = 0.0;
  // What noise adds to the estimate of k1^2 + k2^2, per unit sigma^2 (1 / length^4):
  // E[estimate] = k1^2 + k2^2 + sigma^2 curvature_variance, from the variances of the quadric's
  // coefficients (4 var a + 2 var b + 4 var c for z = a u^2 + b uv + c v^2 + ..., exact where
  // the fit's tilt d, e is 0).
  double curvature_variance = 0.0;
  // Degree 3 only: the squared size of the third derivatives, |D^3 w|^2 / 36 = c30^2 + c21^2 / 3
  // + c12^2 / 3 + c03^2 for w = ... + c30 u^3 + c21 u^2 v + c12 u v^2 + c03 v^3 (world units,
  // 1 / length^4; the same in any frame rotated about the normal), and what noise adds to its
  // estimate per unit sigma^2 (1 / length^6).
  double third_order = 0.0, third_order_variance = 0.0;
  // Degree 3 only: c30, c21, c12, c03 (world units, 1 / length^2) in the fit's frame
  // (JetFit::frame_u, frame_v, frame_w).
  std::array<double, 4> third_coeffs{};
  // With JetOptions::correlation_radius (unweighted fits): how many times more the fit's
  // coefficients vary than white noise of residual_variance would make them, from the residuals'
  // correlation over the pairs within that radius: noise correlated over about that distance (a
  // depth camera's, whose neighbouring pixels' depths are matched over shared windows and rounded
  // to shared levels) both varies a fit more and is partly absorbed by it. Model: the noise's
  // correlation coefficients sum to c within the radius, so the residuals (I - H) e, H the hat
  // matrix, have covariance s^2 (R - c H); the pairs' products and the residual sum of squares
  // give c and s^2, and this is c s^2 / residual_variance, in [0, 10 n / P] for n points and P
  // coefficients. About 1 for white noise; one fit's is a noisy estimate (take a median or a
  // mean over several). 1 where it cannot be told: no residual, or a radius holding nearly all
  // of what the fit absorbs. 0 without.
  double noise_correlation = 0.0;
};

// Weighted least-squares height-field fit over the points q + offsets[i] in the frame
// (frame.u, frame.v, frame.normal) centred at q, with u, v scaled by the neighbourhood radius for
// conditioning. A frame whose status is not kOk is passed through (no normal); fewer than 6 points
// (10 for degree 3) or an ill-conditioned fit give kIllConditionedFit with the frame's normal.
// `stats`, if given, receives the fit's uncertainty (costs a second pass over the points).
JetFit fit_jet(std::span<const glm::dvec3> offsets, const PcaFrame& frame,
               const JetOptions& options = {}, JetStats* stats = nullptr);

// The shape operator of the height field w = f(u, v) at a point with gradient g = (f_u, f_v) and
// Hessian h = (f_uu, f_uv, f_vv), in the frame's own coordinates with the normal on the +w side:
// S = -J I^-1 H I^-1 J^T / sqrt(1 + |g|^2), J = [(1, 0, f_u), (0, 1, f_v)], I = J^T J.
SymMat3 height_field_shape(glm::dvec2 g, glm::dvec3 h);

// Principal curvatures and directions of a symmetric tangent operator s at unit normal n:
// fills k1 >= k2, d1, d2 with cross(d1, d2) == n, and replaces s by its exactly tangent, exactly
// symmetric reconstruction k1 d1 d1^T + k2 d2 d2^T.
void principal_curvatures(const glm::dvec3& n, SymMat3& s, double& k1, double& k2, glm::dvec3& d1,
                          glm::dvec3& d2);

}  // namespace speclink
