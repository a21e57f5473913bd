// The automatic neighbourhood sizes of estimate_normals (k = 0; normals.h, select_scales): noise,
// curvature, density and third-order terms measured at seeds, the bias-variance size from
// them, and each point's size from its nearest seeds.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/mat4x4.hpp>

#include "speclink/cloud/normals_detail.h"
#include "speclink/core/parallel.h"

namespace speclink::normals_detail {
namespace {

// Scale selection: neighbourhood sizes of the noise estimate, of kJet's clean-surface check and
// of the curvature and density estimates; how much smaller the check's residual must be to
// replace the noise estimate; seeds whose estimates are pooled (median); seeds whose choices a
// point takes the geometric median of.
constexpr int kNoiseScale = 32;
constexpr std::size_t kCleanScale = 20;
constexpr double kCleanRatio = 10.0;
constexpr int kModelScale = 64;
constexpr int kSmoothSeeds = 16;
constexpr int kSpreadSeeds = 8;
constexpr int kScaleSeeds = 64;  // seeds whose sizes each seed takes the median of (step 2d)
// kJet's bias: kappa^4 plus this times the squared third-order terms where those exceed
// kThirdOrderSignificance times what noise adds to their estimate.
constexpr double kThirdOrderWeight = 8.0;
constexpr double kThirdOrderSignificance = 3.0;
// The same weight for the terms measured at the chosen sizes (step 2b).
constexpr double kRefinedThirdOrderWeight = 24.0;
constexpr std::size_t kRefineStride = 4;  // step 2b measures at every 4th seed
// On depth levels: the noise's correlation is summed over the pairs within this fraction of the
// kModelScale neighbourhood's radius (about each point's 8 nearest; JetStats::noise_correlation).
constexpr double kCorrelationRadius = 0.35;
// Step 2c (kJet, where a size reaches kGradientScale): the squared gradient of the mean
// curvature over the seeds within about that size joins the bias with this weight where it
// exceeds kGradientSignificance times what noise adds to it, and the kappa^4 stand-in keeps
// kStandInShare of its weight there. Seeds whose kModelScale neighbourhood has its centroid
// farther than kEdgeRatio times its radius from the seed (a boundary: a one-sided fit, whose
// curvature extrapolates) are left out of the gradient and keep their sizes.
constexpr double kGradientWeight = 100.0;
constexpr double kGradientSignificance = 1.4;
constexpr int kGradientScale = 128;
constexpr double kStandInShare = 0.5;
constexpr double kEdgeRatio = 0.15;
constexpr int kGradientMinSeeds = 16, kGradientMaxSeeds = 256;
constexpr std::size_t kMinSeeds = 16384;  // a cloud keeps this many seeds, or stride 4

using Method = NormalOptions::Method;

// Whether a neighbourhood lies on a few depth levels, and their step along the normal n: a depth
// camera's depth is quantized (in disparity) and stored as z (a camera frame looks along +z: PCD
// VIEWPOINT, Kinect and stereo frames; z in the file, where a scene moved the cloud), so where
// the surface faces the camera within 60 degrees
// (|n.z| >= kQuantizedAxis) its points take at least 2 and at most 1 / kQuantizedShare as many
// distinct z as there are points; the step is the median gap between those values times |n.z|
// (0: not on levels). Such a surface is a flight of terraces, whose steps a fit reads as
// curvature and third-order terms that change from seed to seed. (A scanner's raster, x or y
// alike on a scan line, is not a depth level: only z is tested. A height field sampled on an
// x-y grid with z alike along its rows looks the same, and is taken for levels.)
constexpr double kQuantizedAxis = 0.5;
constexpr std::size_t kQuantizedShare = 3;
// `file` maps the cloud's coordinates to the file's (NormalOptions::file_from_cloud): not the
// identity, the depth is the file's z rounded to float (as stored; the map's rounding is far
// below a float's), and the step is in the cloud's units.
double depth_step(const std::vector<glm::dvec3>& pos, std::span<const Neighbour> nearest,
                  const glm::dvec3& n, const glm::dmat4& file, std::vector<double>& levels) {
  const bool own = file == glm::dmat4(1.0);
  // The file's z axis in the cloud's coordinates, and its length (the map's scale).
  const glm::dvec3 axis =
      own ? glm::dvec3(0.0, 0.0, 1.0) : glm::dvec3(file[0][2], file[1][2], file[2][2]);
  const double scale = glm::length(axis);
  if (!(scale > 0.0)) return 0.0;
  const double facing = std::abs(glm::dot(axis, n)) / scale;
  if (nearest.size() < 2 * kQuantizedShare || facing < kQuantizedAxis) return 0.0;
  levels.clear();
  for (const Neighbour& nb : nearest)
    levels.push_back(own ? pos[nb.index].z
                         : double(float(glm::dot(axis, pos[nb.index]) + file[3][2])));
  std::sort(levels.begin(), levels.end());
  const std::size_t distinct =
      std::size_t(std::unique(levels.begin(), levels.end()) - levels.begin());
  if (distinct < 2 || distinct * kQuantizedShare > nearest.size()) return 0.0;
  for (std::size_t j = 0; j + 1 < distinct; ++j) levels[j] = levels[j + 1] - levels[j];
  const auto mid = levels.begin() + (distinct - 1) / 2;
  std::nth_element(levels.begin(), mid, levels.begin() + (distinct - 1));
  return *mid * facing / scale;
}

// A cubic height term c30 u^3 + c21 u^2 v + c12 u v^2 + c03 v^3 in the frame (u, v, w) as a
// symmetric world tensor T (T(x, x, x) = the cubic at u = x.u, v = x.v), its 10 distinct entries
// T_ijk, i <= j <= k, times `sign` (-1: taken along -w).
using Cubic = std::array<double, 10>;
constexpr std::array<int, 10> kCubicMultiplicity = {1, 3, 3, 3, 6, 3, 1, 3, 3, 1};
Cubic world_cubic(const std::array<double, 4>& c, const glm::dvec3& u, const glm::dvec3& v,
                  double sign) {
  const double t[2][2][2] = {{{c[0], c[1] / 3.0}, {c[1] / 3.0, c[2] / 3.0}},
                             {{c[1] / 3.0, c[2] / 3.0}, {c[2] / 3.0, c[3]}}};
  const glm::dvec3 e[2] = {u, v};
  Cubic out{};
  int n = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = i; j < 3; ++j)
      for (int k = j; k < 3; ++k, ++n) {
        double sum = 0.0;
        for (int a = 0; a < 2; ++a)
          for (int b = 0; b < 2; ++b)
            for (int g = 0; g < 2; ++g) sum += t[a][b][g] * e[a][i] * e[b][j] * e[g][k];
        out[n] = sign * sum;
      }
  return out;
}

// The median of sizes (sorted in place); of an even count, the geometric mean of the middle two.
std::uint16_t geometric_median(std::vector<std::uint16_t>& v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size();
  return m % 2 ? v[m / 2] : std::uint16_t(std::lround(std::sqrt(double(v[m / 2 - 1]) * v[m / 2])));
}

}  // namespace

std::vector<std::uint16_t> scales(const Space& space, const NormalOptions& options,
                                  double* depth_levels) {
  const ScaleOptions& so = options.scale;
  const std::vector<glm::dvec3>& pos = space.pos;
  const KdTree& tree = space.tree;
  const std::vector<std::uint32_t>& order = space.visit;
  const std::size_t n = pos.size();
  if (n == 0) return {};

  // Seeds: every stride-th point along the space-filling curve (see ScaleOptions::seed_stride).
  const std::size_t max_stride = std::size_t(so.seed_stride);
  const std::size_t stride =
      std::clamp<std::size_t>(n / kMinSeeds, std::min<std::size_t>(4, max_stride), max_stride);
  const std::size_t seeds = (n - 1) / stride + 1;
  std::vector<glm::dvec3> seed_pos(seeds);
  for (std::size_t s = 0; s < seeds; ++s) seed_pos[s] = pos[order[s * stride]];
  const KdTree seed_tree(seed_pos);

  // 1. At every seed: noise variance (a jet's residual over kNoiseScale neighbours), squared
  // curvature k1^2 + k2^2 and density (jet and k-th neighbour distance over kModelScale).
  // kJet also corrects these estimates (select_scales in normals.h): on a clean surface, where a
  // cubic over the kCleanScale nearest leaves under 1 / kCleanRatio of the quadric's residual,
  // that residual is the surface's third-order terms and the cubic's is the noise; the curvature
  // loses what noise adds to its estimate; and the third-order terms (a cubic over kModelScale)
  // join the bias where they stand out of their noise. kPca keeps the estimates as they are,
  // which its constant is calibrated on.
  const bool jet = options.method == Method::kJet;
  const int k_noise = std::clamp(kNoiseScale, so.k_min, so.k_max);
  const int k_model = std::max(k_noise, std::clamp(kModelScale, so.k_min, so.k_max));
  std::vector<double> noise(seeds, -1.0), curv2(seeds, -1.0), curv_var(seeds, -1.0),
      density(seeds, -1.0), third(seeds, -1.0), third_var(seeds, -1.0);
  // kJet, step 2c: each seed's mean curvature along its normal (both from the jet over
  // kModelScale; valid where the normal is non-zero) and whether that jet is one-sided.
  std::vector<double> mean_curv(seeds, 0.0);
  std::vector<glm::dvec3> seed_normal(seeds, glm::dvec3(0.0));
  std::vector<SymMat3> seed_shape(jet ? seeds : 0);
  std::vector<Cubic> third_tensor(jet ? seeds : 0);
  std::vector<std::uint8_t> quantized(seeds, 0);
  std::vector<std::uint8_t> at_edge(seeds, 1);
  const bool merged = space.cloud.scans.size() > 1 && !space.cloud.scan_of_point.empty();
  const double cap =
      options.radius > 0.0 ? options.radius : std::numeric_limits<double>::infinity();
  JetOptions cubic;
  cubic.degree = 3;
  parallel_for(seeds, kGrain, [&](std::size_t begin, std::size_t end) {
    Workspace ws;
    for (std::size_t s = begin; s < end; ++s) {
      const std::size_t i = order[s * stride];
      const double res = resolution_of(pos[i]);
      // A merged cloud's seed looks among its 4 k_noise nearest for k_noise of its own scan
      // (below); the first k_model of them are the k_model nearest (sorted).
      // (KdTree's kNN set: faster than query()'s radius search for these sorted lists.)
      tree.hybrid(pos[i], merged ? std::max(k_model, 4 * k_noise) : k_model, cap, ws.neighbours);
      const std::span<const Neighbour> nearest =
          std::span<const Neighbour>(ws.neighbours)
              .first(std::min<std::size_t>(ws.neighbours.size(), k_model));
      fill_offsets(pos, i, nearest, ws.offsets);
      const std::span<const glm::dvec3> all(ws.offsets);
      std::span<const glm::dvec3> inner = all.first(std::min<std::size_t>(all.size(), k_noise));
      if (merged) {
        // The sensor's noise: the nearest k_noise points of the seed's own scan (misregistered
        // scans add their offsets, which do not average out over a neighbourhood as noise does).
        const std::size_t scan = space.scan(i);
        ws.own_offsets.clear();
        for (const Neighbour& nb : ws.neighbours)
          if (ws.own_offsets.size() < std::size_t(k_noise) && space.scan(nb.index) == scan)
            ws.own_offsets.push_back(pos[nb.index] - pos[i]);
        if (ws.own_offsets.size() >= 12) inner = ws.own_offsets;
      }
      const PcaFrame frame = fit_pca(inner, res, options.solver);
      JetStats stats;
      const JetFit jn = fit_jet(inner, frame, JetOptions{}, &stats);
      if (jn.status == EstimateStatus::kOk && stats.dof >= 4.0) {
        noise[s] = stats.residual_variance;
        const std::span<const glm::dvec3> near = inner.first(std::min(inner.size(), kCleanScale));
        JetStats clean;
        if (jet &&
            fit_jet(near, fit_pca(near, res, options.solver), cubic, &clean).status ==
                EstimateStatus::kOk &&
            clean.dof >= 4.0 && kCleanRatio * clean.residual_variance < stats.residual_variance)
          noise[s] = clean.residual_variance;
      }
      JetStats model;  // kJet's noise terms; zero dof (k_model <= 6): none
      const PcaFrame mframe = fit_pca(all, res, options.solver);
      const JetFit jm = fit_jet(all, mframe, JetOptions{}, jet ? &model : nullptr);
      if (jm.status == EstimateStatus::kOk) {
        curv2[s] = jm.k1 * jm.k1 + jm.k2 * jm.k2;
        if (model.dof > 0.0) curv_var[s] = model.curvature_variance;
        if (jet) {
          mean_curv[s] = 0.5 * (jm.k1 + jm.k2);
          seed_normal[s] = jm.normal;
          seed_shape[s] = jm.shape;
        }
      }
      const double step =
          jet && mframe.status == EstimateStatus::kOk
              ? depth_step(pos, nearest, mframe.normal, options.file_from_cloud, ws.levels)
              : 0.0;
      quantized[s] = step > 0.0;
      JetStats t;
      JetOptions third_options = cubic;
      if (quantized[s] && !merged) third_options.correlation_radius = kCorrelationRadius;
      const JetFit jt = jet ? fit_jet(all, mframe, third_options, &t) : JetFit{};
      if (jet && jt.status == EstimateStatus::kOk && t.dof > 0.0) {
        third[s] = t.third_order;
        third_var[s] = t.third_order_variance;
        third_tensor[s] = world_cubic(t.third_coeffs, jt.frame_u, jt.frame_v,
                                      glm::dot(jt.frame_w, seed_normal[s]) < 0.0 ? -1.0 : 1.0);
      }
      if (quantized[s] && noise[s] >= 0.0) {
        // The levels' rounding is noise of at least q = step^2 / 12 (a neighbourhood within a
        // terrace or two fits it exactly). The depth noise besides it is correlated between
        // neighbouring pixels (matched over shared windows), which the jet over k_noise partly
        // follows and which varies a fit's coefficients more than white noise of its residual
        // variance would: at least q plus the rest of the cubic's residual over k_model times its
        // noise_correlation (the terraces' own correlation is their rounding's, counted in q;
        // not in a merged cloud, whose misregistered scans would read as correlated noise: its
        // noise is measured within each scan).
        const double q = step * step / 12.0;
        noise[s] = std::max(noise[s], q);
        if (t.dof > 0.0 && !merged)
          noise[s] =
              std::max(noise[s], q + t.noise_correlation * std::max(0.0, t.residual_variance - q));
      }
      const double r2 = nearest.empty() ? 0.0 : double(nearest.back().dist2);
      if (r2 > 0.0 && mframe.status == EstimateStatus::kOk)
        at_edge[s] = glm::length(mframe.centroid) > kEdgeRatio * std::sqrt(r2);
      if (r2 > 0.0 && all.size() >= 3) density[s] = double(all.size()) / (std::numbers::pi * r2);
    }
  });

  if (depth_levels)
    *depth_levels =
        double(std::count(quantized.begin(), quantized.end(), std::uint8_t(1))) / double(seeds);

  // 2. Medians over nearby seeds, then the neighbourhood that balances the variance of the
  // normal, 8 sigma^2 / (pi rho h^4), against its bias (kPca: kappa h; kJet: sqrt(B) h^2):
  // h* = C (sigma^2 / (rho kappa^2))^(1/6) or C (sigma^2 / (rho B))^(1/8), k* = pi rho h*^2.
  NeighbourTable near_seeds;
  seed_tree.knn_self(kSmoothSeeds, SelfMatch::kInclude, near_seeds);
  const double c_h = jet ? so.jet_constant : so.pca_constant;
  std::vector<std::uint16_t> seed_k(seeds, std::uint16_t(so.k_min));
  // The pieces of a choice (the medians and the bias strength), for step 2c.
  struct Choice {
    double sigma2 = -1.0, rho = 0.0, kappa4 = 0.0, bias = 0.0;
  };
  // k* from sigma^2, rho and the bias strength.
  auto size_of = [&](double sigma2, double rho, double kappa2, double bias) {
    double k = so.k_max;
    if (kappa2 > 0.0 || bias > 0.0) {
      const double h = jet ? c_h * std::pow(sigma2 / (rho * bias), 1.0 / 8.0)
                           : c_h * std::pow(sigma2 / (rho * kappa2), 1.0 / 6.0);
      k = std::numbers::pi * rho * h * h;
    }
    return std::uint16_t(std::clamp(k, double(so.k_min), double(so.k_max)) + 0.5);
  };
  // The squared size of the mean of the seeds' tensors `entry(j)` (N distinct entries, each
  // counted `mult` times in the squared norm) over the near seeds valid[j] >= 0 with a normal,
  // each taken along seed `self`'s normal, less what their spread adds to it (an unbiased
  // estimate of the squared mean where the seeds' errors are independent) but no less than the
  // squared size over the count (positive, so a noise-free neighbourhood keeps a bias); infinity
  // where fewer than two seeds count.
  auto coherent = [&]<std::size_t N>(std::size_t self, std::span<const std::uint32_t> near,
                                     const std::vector<double>& valid, auto entry,
                                     const std::array<int, N>& mult) {
    const double none = std::numeric_limits<double>::infinity();
    const glm::dvec3 n0 = seed_normal[self];
    if (n0 == glm::dvec3(0.0)) return none;
    std::array<double, N> m{};
    double sq = 0.0;
    int count = 0;
    for (std::uint32_t j : near) {
      if (seed_normal[j] == glm::dvec3(0.0) || valid[j] < 0.0) continue;
      const double sign = glm::dot(seed_normal[j], n0) < 0.0 ? -1.0 : 1.0;
      const std::array<double, N> e = entry(j);
      for (std::size_t c = 0; c < N; ++c) m[c] += sign * e[c], sq += mult[c] * e[c] * e[c];
      ++count;
    }
    if (count < 2) return none;
    double mean2 = 0.0;
    for (std::size_t c = 0; c < N; ++c) m[c] /= count, mean2 += mult[c] * m[c] * m[c];
    const double spread = (sq / count - mean2) * count / (count - 1.0);
    return std::max(mean2 / count, mean2 - spread / count);
  };
  auto shape_entries = [&](std::uint32_t j) {
    const SymMat3& a = seed_shape[j];
    return std::array<double, 6>{a.xx, a.xy, a.xz, a.yy, a.yz, a.zz};
  };
  constexpr std::array<int, 6> kShapeMultiplicity = {1, 2, 2, 1, 2, 1};
  // The size at seed `self` from the medians over its near seeds; third_of / third_var_of /
  // tensor_of: the third-order terms measured, what noise adds to them and their tensors (empty:
  // none), weighted by `weight` in the bias. kJet, at a seed on depth levels (depth_step) with
  // tensors: the curvature and the third-order terms are at most the squared size of their near
  // seeds' mean tensor (coherent): a surface's are alike from seed to seed, the terraces' steps'
  // are not.
  auto choose = [&](std::size_t self, std::span<const std::uint32_t> near, std::vector<double>& v,
                    const std::vector<double>& third_of, const std::vector<double>& third_var_of,
                    const std::vector<Cubic>& tensor_of, double weight, Choice* parts = nullptr,
                    std::uint8_t* sized = nullptr) {
    auto median = [&](const std::vector<double>& x) {
      v.clear();
      for (std::uint32_t j : near)
        if (x[j] >= 0.0) v.push_back(x[j]);
      if (v.empty()) return -1.0;
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      return v[v.size() / 2];
    };
    const double sigma2 = median(noise), rho = median(density);
    // kJet: the squared curvature less what the noise adds to its estimate.
    double kappa2 =
        median(curv2) - (jet ? std::max(0.0, sigma2) * std::max(0.0, median(curv_var)) : 0.0);
    const bool terraced = jet && quantized[self] && !tensor_of.empty();
    if (terraced)
      kappa2 = std::min(kappa2, coherent(self, near, curv2, shape_entries, kShapeMultiplicity));
    if (sigma2 < 0.0 || rho <= 0.0) return std::uint16_t(so.k_min);
    if (sized) *sized = 1;
    // kJet's bias strength: kappa^4 (its stand-in for the third derivatives) plus the
    // measured third-order terms where they stand out of their noise.
    double bias = std::max(0.0, kappa2) * std::max(0.0, kappa2);
    if (jet) {
      const double t2 = median(third_of);
      const double t2_noise = std::max(0.0, sigma2) * std::max(0.0, median(third_var_of));
      if (t2 > kThirdOrderSignificance * t2_noise) {
        double excess = t2 - t2_noise;
        if (terraced)
          excess = std::min(excess,
                            coherent(
                                self, near, third_of, [&](std::uint32_t j) { return tensor_of[j]; },
                                kCubicMultiplicity));
        bias += weight * std::max(0.0, excess);
      }
    }
    if (parts) *parts = {sigma2, rho, std::max(0.0, kappa2) * std::max(0.0, kappa2), bias};
    return size_of(sigma2, rho, kappa2, bias);
  };
  std::vector<Choice> parts(jet ? seeds : 0);
  std::vector<std::uint8_t> sized(seeds, 0);  // the seed's near seeds gave noise and density
  parallel_for(seeds, kGrain, [&](std::size_t begin, std::size_t end) {
    std::vector<double> v;
    for (std::size_t s = begin; s < end; ++s)
      seed_k[s] = choose(s, near_seeds.indices(s), v, third, third_var, third_tensor,
                         kThirdOrderWeight, jet ? &parts[s] : nullptr, &sized[s]);
  });
  // 2b. kJet: where the sizes exceed kModelScale (a near seed's does), the third-order terms
  // again, at every kRefineStride-th such seed over its own chosen size, and the sizes from
  // their medians. Large sizes are chosen where
  // noise dominates, and there the terms measured over kModelScale neighbours are drowned in
  // it; over the chosen size they stand out (the second pass of a plug-in scale selection).
  // Seeds on depth levels keep the first pass's choice (its bias terms, for step 2c too): a
  // fourth of their near seeds is too few to tell the terraces' terms from a surface's by their
  // mean (choose), so no tensors are kept here.
  if (jet) {
    std::vector<double> third_at(seeds, -1.0), third_var_at(seeds, -1.0);
    std::vector<std::uint8_t> refined(seeds, 0);
    parallel_for(seeds, kGrain, [&](std::size_t begin, std::size_t end) {
      Workspace ws;
      for (std::size_t s = begin; s < end; ++s) {
        bool any = false;
        for (std::uint32_t j : near_seeds.indices(s)) any |= seed_k[j] > k_model;
        if (!any) continue;
        refined[s] = 1;
        if (s % kRefineStride != 0) continue;
        const int kk = std::max<int>(k_model, seed_k[s]);
        const std::size_t i = order[s * stride];
        tree.hybrid(pos[i], kk, cap, ws.neighbours);
        fill_offsets(pos, i, ws.neighbours, ws.offsets);
        const PcaFrame frame = fit_pca(ws.offsets, resolution_of(pos[i]), options.solver);
        JetStats t;
        if (fit_jet(ws.offsets, frame, cubic, &t).status == EstimateStatus::kOk && t.dof > 0.0) {
          third_at[s] = t.third_order;
          third_var_at[s] = t.third_order_variance;
        }
      }
    });
    std::vector<std::uint16_t> k2(seed_k);
    parallel_for(seeds, kGrain, [&](std::size_t begin, std::size_t end) {
      std::vector<double> v;
      for (std::size_t s = begin; s < end; ++s)
        if (refined[s]) {
          bool measured = false;
          for (std::uint32_t j : near_seeds.indices(s)) measured |= third_at[j] >= 0.0;
          if (measured && !quantized[s])
            k2[s] = choose(s, near_seeds.indices(s), v, third_at, third_var_at, {},
                           kRefinedThirdOrderWeight, &parts[s]);
        }
    });
    seed_k.swap(k2);  // k2: the first pass's sizes

    // 2c. Where the sizes reach kGradientScale, the bias from the gradient of the mean curvature
    // (normals.h): a least-squares plane H = H0 + g . (u, v) in the seed's tangent plane over the
    // seeds within about its size (kGradientMinSeeds to kGradientMaxSeeds of them, those at an
    // edge left out; none at a seed on depth levels, whose neighbours' curvature is the
    // terraces'), |g|^2 and what noise adds to it (the plane's residual variance times
    // tr((X^T X)^-1)). A quadric fit over a neighbourhood symmetric about the point is tilted
    // by the part of the third derivatives that is this gradient (the rest is orthogonal to the
    // tilt), and the curvature measured at the seeds around it shows that part far above its
    // noise where one cubic over the neighbourhood does not.
    std::vector<double> grad(seeds, -1.0), grad_noise(seeds, -1.0);
    parallel_for(seeds, kGrain, [&](std::size_t begin, std::size_t end) {
      std::vector<Neighbour> nb;
      for (std::size_t s = begin; s < end; ++s) {
        const glm::dvec3 n0 = seed_normal[s];
        if (n0 == glm::dvec3(0.0)) continue;
        const int m = std::clamp(int(std::max(seed_k[s], k2[s])) / int(stride), kGradientMinSeeds,
                                 kGradientMaxSeeds);
        seed_tree.knn(seed_pos[s], m, nb);
        glm::dvec3 t1, t2;
        const glm::dvec3 a = std::abs(n0.x) > 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
        t1 = glm::normalize(glm::cross(n0, a));
        t2 = glm::cross(n0, t1);
        // The seed's neighbours' curvature, signed along n0, and their tangent coordinates.
        auto sample = [&](std::size_t j, double& u, double& w, double& hj) {
          if (seed_normal[j] == glm::dvec3(0.0) || at_edge[j]) return false;
          const glm::dvec3 d = seed_pos[j] - seed_pos[s];
          u = glm::dot(d, t1), w = glm::dot(d, t2);
          hj = glm::dot(seed_normal[j], n0) < 0.0 ? -mean_curv[j] : mean_curv[j];
          return true;
        };
        double count = 0, su = 0, sv = 0, suu = 0, suv = 0, svv = 0, sh = 0, shu = 0, shv = 0;
        for (const Neighbour& x : nb) {
          double u, w, hj;
          if (!sample(x.index, u, w, hj)) continue;
          count += 1, su += u, sv += w, suu += u * u, suv += u * w, svv += w * w;
          sh += hj, shu += hj * u, shv += hj * w;
        }
        if (count < 6) continue;
        const double mu = su / count, mv = sv / count, mh = sh / count;
        const double cuu = suu - count * mu * mu, cuv = suv - count * mu * mv,
                     cvv = svv - count * mv * mv;
        const double chu = shu - count * mh * mu, chv = shv - count * mh * mv;
        const double det = cuu * cvv - cuv * cuv;
        if (!(det > 0.0)) continue;
        const double gu = (cvv * chu - cuv * chv) / det, gv = (cuu * chv - cuv * chu) / det;
        double rss = 0.0;
        for (const Neighbour& x : nb) {
          double u, w, hj;
          if (!sample(x.index, u, w, hj)) continue;
          const double r = hj - mh - gu * (u - mu) - gv * (w - mv);
          rss += r * r;
        }
        grad[s] = gu * gu + gv * gv;
        grad_noise[s] = rss / (count - 3.0) * (cuu + cvv) / det;
      }
    });
    parallel_for(seeds, kGrain, [&](std::size_t begin, std::size_t end) {
      std::vector<double> g, gn;
      for (std::size_t s = begin; s < end; ++s) {
        const Choice& c = parts[s];
        if (at_edge[s] || std::max(seed_k[s], k2[s]) < kGradientScale || c.sigma2 < 0.0 ||
            c.rho <= 0.0)
          continue;
        double bias = c.bias - (1.0 - kStandInShare) * c.kappa4;
        g.clear(), gn.clear();
        for (std::uint32_t j : near_seeds.indices(s))
          if (grad[j] >= 0.0) g.push_back(grad[j]), gn.push_back(grad_noise[j]);
        if (!g.empty() && !quantized[s]) {
          std::nth_element(g.begin(), g.begin() + g.size() / 2, g.end());
          std::nth_element(gn.begin(), gn.begin() + gn.size() / 2, gn.end());
          const double gm = g[g.size() / 2], gnm = gn[gn.size() / 2];
          if (gm > kGradientSignificance * gnm) bias += kGradientWeight * (gm - gnm);
        }
        seed_k[s] = size_of(c.sigma2, c.rho, 0.0, bias);
      }
    });
  }

  // The geometric median of the sizes of the `count` seeds nearest x, those with only[j] set
  // (null: all), or `fallback` where none is. One kNN per call, no table (64 neighbours of every
  // seed would be 0.5 KB each).
  auto size_near = [&](const glm::dvec3& x, int count, const std::vector<std::uint8_t>* only,
                       std::uint16_t fallback, std::vector<Neighbour>& near,
                       std::vector<std::uint16_t>& v) {
    seed_tree.knn(x, count, near);
    v.clear();
    for (const Neighbour& nb : near)
      if (!only || (*only)[nb.index]) v.push_back(seed_k[nb.index]);
    return v.empty() ? fallback : geometric_median(v);
  };

  // 2d. Every seed's size becomes the (geometric) median of the sizes of its kScaleSeeds nearest
  // seeds that were sized (its own included): the estimates behind one seed's size come from
  // 32-64 points and are noisy, and the size they balance varies over the surface more slowly
  // than that noise. A seed with no sized seed among them keeps its k_min.
  std::vector<std::uint16_t> smoothed(seeds);
  parallel_for(seeds, kGrain, [&](std::size_t begin, std::size_t end) {
    std::vector<Neighbour> near;
    std::vector<std::uint16_t> v;
    for (std::size_t s = begin; s < end; ++s)
      smoothed[s] = size_near(seed_pos[s], kScaleSeeds, &sized, seed_k[s], near, v);
  });
  seed_k.swap(smoothed);

  // 3. Every point: the geometric median of the sizes chosen at its nearest seeds.
  std::vector<std::uint16_t> k(n);
  parallel_for(n, kGrain, [&](std::size_t begin, std::size_t end) {
    std::vector<Neighbour> near;
    std::vector<std::uint16_t> v;
    for (std::size_t i = begin; i < end; ++i)
      k[i] = size_near(pos[i], kSpreadSeeds, nullptr, std::uint16_t(so.k_min), near, v);
  });
  return k;
}

}  // namespace speclink::normals_detail
