// Normals, curvature and shape operators of a whole point cloud (docs/method.md section 3), from
// the k nearest neighbours of each point: local PCA, optionally refined by a quadric (jet) fit,
// with a per-point status, and automatic per-point neighbourhood sizes (k = 0).
//
// Signs follow cloud/local_fit.h (S = dn/dx of the normal as oriented; outward sphere: k = +1/r).
// The normals returned here are unoriented: each is put in the canonical hemisphere n.z > 0
// (n.y > 0 when n.z == 0, then n.x > 0), with its curvature and shape operator to match. Orient
// them with cloud/orientation.h.
//
// Parallel over points with TBB; every point's estimate depends only on its neighbourhood, so
// results are bitwise identical for any thread count. Neighbourhoods are exact kNN (ties by
// index, KdTree's float distance), found in space-filling-curve order; for k > 32 groups of
// nearby points share one radius query (same neighbours, fewer tree searches).
//
// Neighbourhoods count distinct positions (cloud/coincident.h): points at one position are
// estimated once, as one point, and every copy gets that estimate, so a cloud whose points are
// each repeated gives the estimates of the cloud without repeats. A position with at least as
// many copies as its neighbourhood has positions is kCoincidentPoints instead (its k nearest
// points are all copies of it: Kinect's 0,0,0 pixels). With copies, a `tree` passed in is not
// used (the estimate builds its own over the distinct positions).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/local_fit.h"
#include "speclink/cloud/point_cloud.h"
#include "speclink/core/enum_names.h"

namespace speclink {

// Automatic neighbourhood sizes (NormalOptions::k == 0); see select_scales.
struct ScaleOptions {
  int k_min = 8;    // smallest neighbourhood, including the point
  int k_max = 512;  // largest
  // C in the optimal radius h* (see select_scales), per method; calibrated on tori and spheres
  // with 0.125% and 0.6% noise, uniform and non-uniform density, 20k and 50k points.
  double jet_constant = 3.3;
  double pca_constant = 5.5;
  // The local estimates are made at every seed_stride-th point at most (in space-filling-curve
  // order) and carried to the others; 1 = all points. A cloud of n points keeps n / 16384 as
  // its stride where that is smaller, but not below min(4, seed_stride): clouds under 64k
  // points use every 4th, the merged bunny (362k) every 16th.
  int seed_stride = 16;
};

struct NormalOptions {
  enum class Method : std::uint8_t {
    kPca,  // smallest-eigenvalue eigenvector of the neighbourhood covariance; no curvature
    kJet,  // PCA frame refined by the quadric fit; curvature and shape operator
  };
  Method method = Method::kJet;
  int k = 0;            // neighbourhood size including the point itself; 0 = automatic
  double radius = 0.0;  // > 0: neighbours farther than this are left out (hybrid search)
  ScaleOptions scale;   // used when k == 0
  JetOptions jet;       // used by kJet
  EigenSolver solver = EigenSolver::kAuto;
  // The affine map from the cloud's coordinates to those of the file it was read from (a scene's
  // transform undone): the automatic sizes' depth-levels test (select_scales) reads a depth
  // camera's depth as the file's z, rounded to float as the files store it. Identity: the
  // cloud's own z, unrounded.
  glm::dmat4 file_from_cloud{1.0};
};
template <>
struct EnumNames<NormalOptions::Method> {
  static constexpr std::array<EnumName<NormalOptions::Method>, 2> kValues{{
      {NormalOptions::Method::kPca, "pca"},
      {NormalOptions::Method::kJet, "jet"},
  }};
};

struct SurfaceEstimates {
  NormalOptions::Method method = NormalOptions::Method::kJet;
  // Per point. Values without a valid estimate are 0 (see status), never NaN.
  std::vector<glm::vec3> normal;            // unit where has_normal(status)
  std::vector<float> variation;             // PCA surface variation l0 / (l0 + l1 + l2)
  std::vector<float> k1, k2;                // kJet only (else empty): k1 >= k2, 0 unless kOk
  std::vector<glm::vec3> dir1;              // kJet only: unit direction of k1, 0 unless kOk
  std::vector<std::array<float, 6>> shape;  // kJet only: S = dn/dx as xx xy xz yy yz zz
  std::vector<EstimateStatus> status;
  std::vector<std::uint16_t> k_used;  // neighbours (distinct positions) used, the point's included
  // k = 0 with kJet: the share of the scale selection's seeds whose neighbourhood lies on a few
  // depth levels (a depth camera's quantized z; select_scales), else 0.
  double depth_levels = 0.0;
  // k = 0: the points fitted again over larger neighbourhoods because their own lay on a line
  // (estimate_normals), else 0.
  std::size_t refit = 0;

  std::size_t size() const { return status.size(); }
  bool has_curvature() const { return !k1.empty(); }
  // The direction of k2: cross(normal, dir1), so that (dir1, dir2, normal) is right-handed.
  glm::vec3 dir2(std::size_t i) const;
  glm::mat3 shape_operator(std::size_t i) const;
  float mean_curvature(std::size_t i) const { return 0.5f * (k1[i] + k2[i]); }
  float gaussian_curvature(std::size_t i) const { return k1[i] * k2[i]; }
  // Reverses point i's normal and everything that depends on its sign: S -> -S,
  // (k1, k2) -> (-k2, -k1), dir1 -> the old dir2 (so dir2 becomes the old dir1).
  void flip(std::size_t i);
  // How many points have each status, indexed by the enum's value.
  std::array<std::size_t, 5> status_counts() const;
};

// Estimates every point of `cloud`. `tree` must have been built over cloud.positions; when null
// one is built. With automatic sizes (k = 0) a point whose neighbourhood at its size lies on a
// line (kCollinear: e.g. 8 neighbours along one terrace of a noise-free depth frame) is fitted
// again over twice as many, up to k_max, until they span a plane (the first such: the bias grows
// with the size); SurfaceEstimates::refit counts them. Throws std::invalid_argument for k < 0, k >
// 65535, a negative or NaN radius, or a tree of the wrong size.
SurfaceEstimates estimate_normals(const PointCloud& cloud, const NormalOptions& options = {},
                                  const KdTree* tree = nullptr);

// The same with a given neighbourhood size per point (options.k is ignored).
SurfaceEstimates estimate_normals(const PointCloud& cloud, std::span<const std::uint16_t> k,
                                  const NormalOptions& options, const KdTree& tree);

// Per-point neighbourhood sizes for options.method, as estimate_normals uses them when
// options.k == 0 (docs/method.md section 3). A plug-in rule in the spirit of Mitra & Nguyen (2003):
// the normal's error is noise variance, 8 sigma^2 / (pi rho h^4) for a fit over radius h at
// density rho, plus a bias, growing like kappa h for PCA and like sqrt(B) h^2 for the jet (whose
// quadric absorbs the first-order term; its bias comes from the third derivatives, for which
// B = kappa^4 stands in, as for curvature that varies over about its own radius, plus the
// measured ones where they stand out of the noise). Minimising their sum gives
//     PCA: h* = C (sigma^2 / (rho kappa^2))^(1/6),   jet: h* = C (sigma^2 / (rho B))^(1/8),
// and k* = pi rho h*^2, clamped to [k_min, k_max]. At every seed_stride-th point (seeds) sigma^2
// is the residual variance of a jet over 32 neighbours (in a cloud merged from several scans,
// 32 of the seed's own scan: misregistered scans add their offsets to the residual, which do
// not average out over a neighbourhood as sensor noise does), kappa^2 = k1^2 + k2^2 and rho come
// from a jet over 64. For kJet three estimates are corrected: where a cubic over the 20 nearest
// of those 32 leaves a tenth of the quadric's residual or less (a clean surface, whose quadric
// residual is its third-order terms), the cubic's residual is sigma^2; kappa^2 loses what sigma^2
// adds to its estimate (JetStats::curvature_variance); and B = kappa^4 + 8 (t^2 - n), t^2 =
// |D^3 w|^2 / 36 of a cubic over the 64 (JetStats::third_order) and n what sigma^2 adds to it,
// where t^2 > 3 n (detailed real surfaces). Each estimate is replaced by its median over the 16
// nearest seeds. kJet then measures t^2 again where those seeds chose more than 64: at every
// 4th seed over its own k* (there noise drowns the terms measured over 64), and takes
// B = kappa^4 + 24 (t^2 - n) from their medians. A kJet seed whose 64 neighbours lie on a few depth
// levels (a depth camera's quantized depth, stored as z: facing +z within 60 degrees, at most a
// third as many distinct z as points, and at least 2) is on terraces, whose steps a fit reads as
// curvature and third-order terms that change from seed to seed: there sigma^2 is at least step^2 /
// 12 (the levels' median gap along the normal) and at least that plus the rest of the residual
// variance of the cubic over the 64 nearest, times its JetStats::noise_correlation (over pairs
// within 0.35 of their radius; not in merged clouds, whose noise is measured within each scan): a
// depth camera's noise is correlated between neighbouring pixels, which the jet over 32 partly
// follows and which varies a fit as stronger white noise would (the terraces' rounding, which a
// fit over several averages out, is not multiplied). There kappa^2 and t^2 - n are at most the
// squared size of the mean of the near seeds' shape operators and cubic tensors (less what their
// spread adds, but no less than it over the number of seeds), and the seed keeps the first pass's
// bias terms (no second measurement) and takes no gradient term (below; its kappa^4 / 2 applies).
// Where a seed's size reaches 128, kJet takes the bias from the gradient of the mean curvature H as
// well: a quadric fit over a neighbourhood symmetric about the point is tilted by about h^2 |grad
// H| / 6 (the part of the third derivatives that is grad(Laplacian w); the rest is orthogonal to
// the tilt), and a plane fitted to the H of the seeds within about k* (jets over 64) gives |grad
// H|^2 and, from its residuals, what noise adds to it (g, m: medians over the 16 nearest seeds).
// There B is as above with kappa^4 / 2 in place of kappa^4, plus 100 (g - m) where g > 1.4 m: a
// sphere's H does not vary (its large neighbourhoods tilt nothing), a paraboloid's does. Seeds
// whose 64 neighbours have their centroid more than 0.15 of their radius away (an edge: one-sided
// jets, whose curvature extrapolates) are left out of those planes and keep their sizes. Each
// seed's k* is then the median of those of its 64 nearest seeds that were sized (the estimates
// behind one seed's size are noisy; the size they balance varies more slowly), and every point
// takes the geometric median of the k* of its 8 nearest seeds. Noisy clouds get large
// neighbourhoods, clean curved regions small ones (kJet: 8 on noise-free tori, spheres, paraboloids
// and saddles).
std::vector<std::uint16_t> select_scales(const PointCloud& cloud, const NormalOptions& options,
                                         const KdTree& tree);

}  // namespace speclink
