#include "speclink/cloud/local_fit.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat3x3.hpp>

namespace speclink {
namespace {

constexpr double kPi = std::numbers::pi;

glm::dmat3 random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  glm::dvec3 a(g(rng), g(rng), g(rng)), b(g(rng), g(rng), g(rng));
  a = glm::normalize(a);
  b = glm::normalize(b - glm::dot(a, b) * a);
  return glm::dmat3(a, b, glm::cross(a, b));
}

SymMat3 to_sym(const glm::dmat3& m) {
  return {m[0][0], m[1][0], m[2][0], m[1][1], m[2][1], m[2][2]};
}

double max_abs(const glm::dmat3& m) {
  double r = 0;
  for (int c = 0; c < 3; ++c)
    for (int i = 0; i < 3; ++i) r = std::max(r, std::abs(m[c][i]));
  return r;
}

bool finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// --- eigen solver

struct Spectrum {
  double l0, l1, l2;
};

class LocalFitEigen : public ::testing::TestWithParam<EigenSolver> {
 protected:
  // The closed form loses about half the digits of a close pair of eigenvalues (their vectors
  // still span the right plane); the others are accurate to a few ulps.
  double tolerance() const { return GetParam() == EigenSolver::kDirect ? 1e-7 : 1e-13; }
};

TEST_P(LocalFitEigen, DecomposesKnownSpectra) {
  const EigenSolver solver = GetParam();
  const Spectrum spectra[] = {
      {1, 2, 3},
      {0, 0, 1},
      {0, 1, 1},
      {1, 1, 1},
      {1e-12, 1, 2},
      {1, 1 + 1e-9, 2},
      {-1, 0, 1},
      {1e-3, 1, 1},
      {0, 1e-6, 1},
      {-5, -5, 3},
      {1e6, 1e6 + 1, 1e6 + 2},
      {0, 0, 0},
  };
  std::mt19937_64 rng(7);
  for (const Spectrum& s : spectra) {
    for (int trial = 0; trial < 50; ++trial) {
      const glm::dmat3 q = random_rotation(rng);
      glm::dmat3 d(0.0);
      d[0][0] = s.l0, d[1][1] = s.l1, d[2][2] = s.l2;
      const glm::dmat3 a = q * d * glm::transpose(q);
      const SymEigen3 e = sym_eigen3(to_sym(a), solver);
      const double scale = std::max({std::abs(s.l0), std::abs(s.l1), std::abs(s.l2), 1e-300});
      SCOPED_TRACE(::testing::Message() << "spectrum " << s.l0 << " " << s.l1 << " " << s.l2);
      // Eigenvalues, ascending, to a few ulps of the norm.
      const double tol = tolerance() * scale;
      EXPECT_NEAR(e.values[0], s.l0, tol);
      EXPECT_NEAR(e.values[1], s.l1, tol);
      EXPECT_NEAR(e.values[2], s.l2, tol);
      // Orthonormal, right-handed.
      const glm::dmat3 vtv = glm::transpose(e.vectors) * e.vectors;
      EXPECT_LT(max_abs(vtv - glm::dmat3(1.0)), 1e-13);
      EXPECT_NEAR(glm::determinant(e.vectors), 1.0, 1e-13);
      // Residuals A v = l v.
      for (int i = 0; i < 3; ++i)
        EXPECT_LT(glm::length(a * e.vectors[i] - e.values[i] * e.vectors[i]), 10 * tol);
      // Eigenvectors of well separated eigenvalues match up to sign.
      for (int i = 0; i < 3; ++i) {
        const double li = (&s.l0)[i];
        double gap = 1e300;
        for (int j = 0; j < 3; ++j)
          if (j != i) gap = std::min(gap, std::abs(li - (&s.l0)[j]));
        if (gap < 1e-3 * scale) continue;
        EXPECT_NEAR(std::abs(glm::dot(e.vectors[i], q[i])), 1.0, 1e-12) << "vector " << i;
      }
    }
  }
}

TEST_P(LocalFitEigen, NonFiniteGivesZero) {
  SymMat3 a{1, 0, 0, std::nan(""), 0, 1};
  const SymEigen3 e = sym_eigen3(a, GetParam());
  EXPECT_EQ(e.values, glm::dvec3(0.0));
  EXPECT_EQ(e.vectors, glm::dmat3(1.0));
}

INSTANTIATE_TEST_SUITE_P(LocalFitEigen, LocalFitEigen,
                         ::testing::Values(EigenSolver::kAuto, EigenSolver::kDirect,
                                           EigenSolver::kJacobi, EigenSolver::kEigen));

// --- PCA

TEST(LocalFitPca, TiltedPlane) {
  std::mt19937_64 rng(3);
  const glm::dmat3 r = random_rotation(rng);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<glm::dvec3> off;
  for (int i = 0; i < 30; ++i) off.push_back(r * glm::dvec3(u(rng), 2 * u(rng), 0.0));
  const PcaFrame f = fit_pca(off);
  ASSERT_EQ(f.status, EstimateStatus::kOk);
  EXPECT_EQ(f.count, 30);
  EXPECT_NEAR(std::abs(glm::dot(f.normal, r[2])), 1.0, 1e-14);
  EXPECT_LT(f.variation, 1e-15);
  EXPECT_NEAR(glm::length(glm::cross(f.u, f.v) - f.normal), 0.0, 1e-14);
  EXPECT_GT(std::abs(glm::dot(f.u, r[1])), 0.9);  // the long axis
}

TEST(LocalFitPca, SurfaceVariationOfIsotropicCube) {
  std::vector<glm::dvec3> off;
  for (int x = -1; x <= 1; x += 2)
    for (int y = -1; y <= 1; y += 2)
      for (int z = -1; z <= 1; z += 2) off.push_back({x, y, z});
  const PcaFrame f = fit_pca(off);
  EXPECT_NEAR(f.variation, 1.0 / 3.0, 1e-14);
  EXPECT_NEAR(glm::length(f.normal), 1.0, 1e-14);
}

TEST(LocalFitPca, DegenerateNeighbourhoods) {
  auto expect_invalid = [](const PcaFrame& f, EstimateStatus status) {
    EXPECT_EQ(f.status, status) << to_string(f.status);
    EXPECT_EQ(f.normal, glm::dvec3(0.0));
    EXPECT_EQ(f.variation, 0.0);
    EXPECT_TRUE(finite(f.centroid) && finite(f.eigenvalues) && finite(f.u) && finite(f.v));
  };
  expect_invalid(fit_pca({}), EstimateStatus::kTooFewNeighbours);
  std::vector<glm::dvec3> two = {{0, 0, 0}, {1, 0, 0}};
  expect_invalid(fit_pca(two), EstimateStatus::kTooFewNeighbours);
  std::vector<glm::dvec3> same(10, glm::dvec3(0.0));
  expect_invalid(fit_pca(same), EstimateStatus::kCoincidentPoints);
  // Within the resolution (rounding noise of coordinates ~1e6) counts as coincident too.
  std::vector<glm::dvec3> near_same = {{0, 0, 0}, {1e-10, 0, 0}, {0, 1e-10, 0}, {0, 0, 1e-10}};
  expect_invalid(fit_pca(near_same, 1e-9), EstimateStatus::kCoincidentPoints);
  std::vector<glm::dvec3> line;
  for (int i = 0; i < 10; ++i) line.push_back(glm::dvec3(1, 2, 3) * (0.1 * i));
  expect_invalid(fit_pca(line), EstimateStatus::kCollinear);
  // Three distinct points define a plane.
  std::vector<glm::dvec3> three = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const PcaFrame f = fit_pca(three);
  EXPECT_EQ(f.status, EstimateStatus::kOk);
  EXPECT_NEAR(std::abs(f.normal.z), 1.0, 1e-15);
}

// --- jet

// The exact quadric w = a u^2 + b uv + c v^2 + d u + e v + f in the frame r (columns u, v, w),
// sampled in a disk of radius h around the query point (offset 0, not necessarily on it).
struct Quadric {
  double a, b, c, d, e, f;
  glm::dmat3 r;
  double height(double u, double v) const {
    return a * u * u + b * u * v + c * v * v + d * u + e * v + f;
  }
  glm::dvec3 point(double u, double v) const { return r * glm::dvec3(u, v, height(u, v)); }
  glm::dvec3 normal(double u, double v) const {
    const double fu = 2 * a * u + b * v + d, fv = b * u + 2 * c * v + e;
    return glm::normalize(r * glm::dvec3(-fu, -fv, 1.0));
  }
};

std::vector<glm::dvec3> sample_quadric(const Quadric& q, int n, double h, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-h, h);
  std::vector<glm::dvec3> off;
  while (int(off.size()) < n) {
    const double x = u(rng), y = u(rng);
    if (x * x + y * y <= h * h) off.push_back(q.point(x, y));
  }
  return off;
}

PcaFrame frame_of(const glm::dmat3& r) {
  PcaFrame f;
  f.status = EstimateStatus::kOk;
  f.count = 100;
  f.u = r[0], f.v = r[1], f.normal = r[2];
  return f;
}

// The shape operator applied to tangent t, by central differences of a normal field along the
// surface curve through (0, 0) with velocity t: (u, v)(s) = s * alpha, J alpha = t.
template <class Point, class Normal>
glm::dvec3 fd_shape(const glm::dmat3& r, Point point, Normal normal, const glm::dvec3& t) {
  // Tangent vectors X_u, X_v of the parameterisation, then alpha = I^-1 J^T t.
  const double eps = 1e-5;
  const glm::dvec3 xu = (point(eps, 0.0) - point(-eps, 0.0)) / (2 * eps);
  const glm::dvec3 xv = (point(0.0, eps) - point(0.0, -eps)) / (2 * eps);
  (void)r;
  const double i00 = glm::dot(xu, xu), i01 = glm::dot(xu, xv), i11 = glm::dot(xv, xv);
  const double bu = glm::dot(xu, t), bv = glm::dot(xv, t), det = i00 * i11 - i01 * i01;
  const double au = (i11 * bu - i01 * bv) / det, av = (i00 * bv - i01 * bu) / det;
  return (normal(eps * au, eps * av) - normal(-eps * au, -eps * av)) / (2 * eps);
}

TEST(LocalFitJet, RecoversExactQuadricAtATiltedPoint) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    std::uniform_real_distribution<double> c(-2, 2);
    const Quadric q{
        c(rng), c(rng), c(rng), 0.3 * c(rng), 0.3 * c(rng), 0.01 * c(rng), random_rotation(rng)};
    const std::vector<glm::dvec3> off = sample_quadric(q, 40, 0.1, rng);
    const JetFit jet = fit_jet(off, frame_of(q.r));
    ASSERT_EQ(jet.status, EstimateStatus::kOk);
    const double want[6] = {q.a, q.b, q.c, q.d, q.e, q.f};
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(jet.coeffs[i], want[i], 1e-9) << "coefficient " << i;
    EXPECT_NEAR(glm::length(jet.normal - q.normal(0, 0)), 0.0, 1e-12);
    // Shape operator: tangent, symmetric by construction, and equal to the derivative of the
    // exact normal field along the surface.
    EXPECT_LT(glm::length(jet.shape * jet.normal), 1e-12);
    for (const glm::dvec3& t : {jet.dir1, jet.dir2}) {
      const glm::dvec3 fd = fd_shape(
          q.r, [&](double u, double v) { return q.point(u, v); },
          [&](double u, double v) { return q.normal(u, v); }, t);
      EXPECT_NEAR(glm::length(jet.shape * t - fd), 0.0, 1e-6);
    }
    EXPECT_GE(jet.k1, jet.k2);
    EXPECT_NEAR(glm::length(jet.shape * jet.dir1 - jet.k1 * jet.dir1), 0.0, 1e-12);
    EXPECT_NEAR(glm::length(jet.shape * jet.dir2 - jet.k2 * jet.dir2), 0.0, 1e-12);
    EXPECT_NEAR(glm::length(glm::cross(jet.dir1, jet.dir2) - jet.normal), 0.0, 1e-12);
  }
}

TEST(LocalFitJet, ShapeOperatorMatchesFiniteDifferencesOfFittedNormalField) {
  // A noisy sphere patch: the fit is not exact, but S must still be the derivative of the
  // fitted surface's own normal field.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 1e-3);
  std::uniform_real_distribution<double> u(-0.25, 0.25);
  const glm::dvec3 q(0.1, -0.2, std::sqrt(1 - 0.05));  // query near the surface
  std::vector<glm::dvec3> off;
  while (off.size() < 60) {
    const glm::dvec3 p = glm::normalize(q + glm::dvec3(u(rng), u(rng), 0.0));
    off.push_back(p + glm::dvec3(g(rng), g(rng), g(rng)) - q);
  }
  const PcaFrame frame = fit_pca(off);
  ASSERT_EQ(frame.status, EstimateStatus::kOk);
  JetOptions opt;
  opt.bandwidth = 0.5;
  const JetFit jet = fit_jet(off, frame, opt);
  ASSERT_EQ(jet.status, EstimateStatus::kOk);
  const glm::dmat3 r(jet.frame_u, jet.frame_v, jet.frame_w);
  EXPECT_NEAR(glm::length(jet.normal - jet.normal_at(0, 0)), 0.0, 1e-15);
  for (const glm::dvec3& t : {jet.dir1, jet.dir2, glm::normalize(jet.dir1 + 0.3 * jet.dir2)}) {
    const glm::dvec3 fd = fd_shape(
        r, [&](double a, double b) { return jet.point(a, b); },
        [&](double a, double b) { return jet.normal_at(a, b); }, t);
    EXPECT_NEAR(glm::length(jet.shape * t - fd), 0.0, 1e-7);
  }
}

TEST(LocalFitJet, SphereHasCurvatureOneOverRadius) {
  // Outward-oriented: S = (I - n n^T) / r, k1 = k2 = 1/r.
  const double radius = 0.5;
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 10; ++trial) {
    const glm::dvec3 n0 = glm::normalize(glm::dvec3(g(rng), g(rng), g(rng)));
    const glm::dvec3 q = radius * n0;
    std::vector<glm::dvec3> off;
    while (off.size() < 30) {
      const glm::dvec3 p = radius * glm::normalize(n0 + 0.02 * glm::dvec3(g(rng), g(rng), g(rng)));
      off.push_back(p - q);
    }
    const PcaFrame frame = fit_pca(off);
    JetFit jet = fit_jet(off, frame);
    ASSERT_EQ(jet.status, EstimateStatus::kOk);
    const double side = glm::dot(jet.normal, n0) > 0 ? 1.0 : -1.0;  // orient outward
    EXPECT_NEAR(side * glm::dot(jet.normal, n0), 1.0, 1e-8);
    const double k1 = side > 0 ? jet.k1 : -jet.k2, k2 = side > 0 ? jet.k2 : -jet.k1;
    // A quadric cannot follow the sphere's quartic term: bias O((h / r)^2), h / r < 0.1 here.
    EXPECT_NEAR(k1, 1 / radius, 5e-3 / radius);
    EXPECT_NEAR(k2, 1 / radius, 5e-3 / radius);
    const glm::dmat3 want = (glm::dmat3(1.0) - glm::outerProduct(n0, n0)) / radius;
    EXPECT_LT(max_abs(side * jet.shape.matrix() - want), 5e-3 / radius);
  }
}

TEST(LocalFitJet, ReversedFrameFlipsNormalAndCurvature) {
  std::mt19937_64 rng(21);
  const Quadric q{0.7, 0.4, -0.3, 0.1, -0.2, 0.0, random_rotation(rng)};
  const std::vector<glm::dvec3> off = sample_quadric(q, 30, 0.2, rng);
  const PcaFrame up = frame_of(q.r);
  PcaFrame down = up;
  down.u = up.v, down.v = up.u, down.normal = -up.normal;  // still right-handed
  const JetFit a = fit_jet(off, up), b = fit_jet(off, down);
  ASSERT_EQ(a.status, EstimateStatus::kOk);
  ASSERT_EQ(b.status, EstimateStatus::kOk);
  EXPECT_NEAR(glm::length(a.normal + b.normal), 0.0, 1e-12);
  EXPECT_NEAR(a.k1, -b.k2, 1e-10);
  EXPECT_NEAR(a.k2, -b.k1, 1e-10);
  EXPECT_LT(max_abs(a.shape.matrix() + b.shape.matrix()), 1e-10);
  EXPECT_NEAR(std::abs(glm::dot(a.dir1, b.dir2)), 1.0, 1e-10);
}

TEST(LocalFitJet, SaddleAndParaboloidSigns) {
  const glm::dmat3 id(1.0);
  std::mt19937_64 rng(1);
  // Saddle w = (u^2 - v^2) / 2 with the normal on +w: k1 = +1 along v, k2 = -1 along u.
  const Quadric saddle{0.5, 0, -0.5, 0, 0, 0, id};
  JetFit s = fit_jet(sample_quadric(saddle, 40, 0.3, rng), frame_of(id));
  ASSERT_EQ(s.status, EstimateStatus::kOk);
  EXPECT_NEAR(s.k1, 1.0, 1e-10);
  EXPECT_NEAR(s.k2, -1.0, 1e-10);
  EXPECT_NEAR(std::abs(s.dir1.y), 1.0, 1e-10);
  EXPECT_NEAR(s.mean_curvature(), 0.0, 1e-10);
  EXPECT_NEAR(s.gaussian_curvature(), -1.0, 1e-10);
  // Paraboloid w = (u^2 + v^2) / 2 opening towards the normal: k1 = k2 = -1 at the apex.
  const Quadric bowl{0.5, 0, 0.5, 0, 0, 0, id};
  JetFit p = fit_jet(sample_quadric(bowl, 40, 0.3, rng), frame_of(id));
  ASSERT_EQ(p.status, EstimateStatus::kOk);
  EXPECT_NEAR(p.k1, -1.0, 1e-10);
  EXPECT_NEAR(p.k2, -1.0, 1e-10);
}

TEST(LocalFitJet, HeightFieldShapeOfTiltedSphereCap) {
  // Lower hemisphere w = -sqrt(r^2 - u^2 - v^2) + r... use the upper cap w = sqrt(r^2 - |x|^2),
  // normal on +w = outward: S = (I - n n^T) / r at any point of it.
  const double r = 2.0, u = 0.6, v = -0.8;
  const double w = std::sqrt(r * r - u * u - v * v);
  const glm::dvec2 g(-u / w, -v / w);
  const double w3 = w * w * w;
  const glm::dvec3 h(-(r * r - v * v) / w3, -u * v / w3, -(r * r - u * u) / w3);
  const SymMat3 s = height_field_shape(g, h);
  const glm::dvec3 n = glm::dvec3(u, v, w) / r;
  const glm::dmat3 want = (glm::dmat3(1.0) - glm::outerProduct(n, n)) / r;
  EXPECT_LT(max_abs(s.matrix() - want), 1e-14);
}

TEST(LocalFitJet, DegenerateFitsFallBackToPca) {
  auto expect_no_curvature = [](const JetFit& j) {
    EXPECT_EQ(j.k1, 0.0);
    EXPECT_EQ(j.k2, 0.0);
    EXPECT_EQ(j.shape.matrix(), glm::dmat3(0.0));
    EXPECT_EQ(j.dir1, glm::dvec3(0.0));
    EXPECT_EQ(j.dir2, glm::dvec3(0.0));
  };
  // Five coplanar points: PCA works, a quadric needs six.
  std::vector<glm::dvec3> five = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0.5, 0}, {0.3, -1, 0}};
  const PcaFrame f5 = fit_pca(five);
  ASSERT_EQ(f5.status, EstimateStatus::kOk);
  const JetFit j5 = fit_jet(five, f5);
  EXPECT_EQ(j5.status, EstimateStatus::kIllConditionedFit);
  EXPECT_EQ(j5.normal, f5.normal);
  expect_no_curvature(j5);
  // A cross (points on two lines in the tangent plane): uv vanishes on all of them.
  std::vector<glm::dvec3> cross;
  for (int i = -4; i <= 4; ++i) {
    if (i == 0) continue;
    cross.push_back({0.1 * i, 0, 0.01 * i * i});
    cross.push_back({0, 0.1 * i, 0.02 * i * i});
  }
  cross.push_back({0, 0, 0});
  const PcaFrame fc = fit_pca(cross);
  ASSERT_EQ(fc.status, EstimateStatus::kOk);
  const JetFit jc = fit_jet(cross, fc);
  EXPECT_EQ(jc.status, EstimateStatus::kIllConditionedFit);
  EXPECT_EQ(jc.normal, fc.normal);
  EXPECT_LT(jc.min_pivot, 1e-6);
  expect_no_curvature(jc);
  // A failed frame passes through without a normal.
  std::vector<glm::dvec3> same(8, glm::dvec3(0.0));
  const JetFit js = fit_jet(same, fit_pca(same));
  EXPECT_EQ(js.status, EstimateStatus::kCoincidentPoints);
  EXPECT_EQ(js.normal, glm::dvec3(0.0));
  expect_no_curvature(js);
}

TEST(LocalFitJet, FarFromOriginOffsetsAreExact) {
  // Offsets of points near (1e6, 1e6, 1e6) computed in double are exact differences, so the
  // fit only sees the local geometry.
  std::mt19937_64 rng(2);
  const Quadric q{0.5, 0.1, 0.3, 0.05, 0.02, 0.0, random_rotation(rng)};
  const std::vector<glm::dvec3> local = sample_quadric(q, 30, 0.05, rng);
  const glm::dvec3 base(1e6, 1e6, 1e6);
  std::vector<glm::dvec3> far;
  for (const glm::dvec3& o : local) far.push_back((base + o) - base);
  const JetFit a = fit_jet(local, fit_pca(local)), b = fit_jet(far, fit_pca(far));
  ASSERT_EQ(b.status, EstimateStatus::kOk);
  EXPECT_NEAR(glm::length(a.normal - b.normal), 0.0, 1e-6);
  EXPECT_NEAR(a.k1, b.k1, 1e-3 * std::abs(a.k1));
}

// The fit's uncertainty against Monte Carlo: the same 40 sample sites on a tilted quadric,
// fresh Gaussian noise of sigma along w each trial.
TEST(LocalFitJet, StatsMatchMonteCarlo) {
  std::mt19937_64 rng(17);
  const Quadric q{0.4, -0.2, 0.3, 0.1, 0.05, 0.0, random_rotation(rng)};
  const std::vector<glm::dvec3> clean = sample_quadric(q, 40, 0.2, rng);
  const double sigma = 1e-3;
  const glm::dvec3 n0 = q.normal(0, 0);
  for (const double bandwidth : {0.0, 0.5}) {
    JetOptions opt;
    opt.bandwidth = bandwidth;
    std::normal_distribution<double> g(0.0, sigma);
    double var_sum = 0, tilt_predicted = 0, tilt_sq = 0, dof = 0;
    const int trials = 4000;
    for (int t = 0; t < trials; ++t) {
      std::vector<glm::dvec3> off = clean;
      for (glm::dvec3& o : off) o += g(rng) * q.r[2];
      JetStats stats;
      const JetFit jet = fit_jet(off, frame_of(q.r), opt, &stats);
      ASSERT_EQ(jet.status, EstimateStatus::kOk);
      var_sum += stats.residual_variance;
      tilt_predicted += stats.tilt_variance * sigma * sigma;
      const double a =
          std::atan2(glm::length(glm::cross(jet.normal, n0)), glm::dot(jet.normal, n0));
      tilt_sq += a * a;
      dof = stats.dof;
    }
    SCOPED_TRACE(::testing::Message() << "bandwidth " << bandwidth);
    if (bandwidth == 0.0) {
      EXPECT_DOUBLE_EQ(dof, 34.0);
    }
    EXPECT_NEAR(var_sum / trials, sigma * sigma, 0.03 * sigma * sigma);
    EXPECT_NEAR(tilt_sq / trials, tilt_predicted / trials, 0.06 * tilt_predicted / trials);
  }
}

// What noise adds to the squared curvature's and the third-order terms' estimates, against
// Monte Carlo: on a plane (neither) with Gaussian noise of sigma along its normal, the mean of
// k1^2 + k2^2 over the trials is sigma^2 curvature_variance, that of a cubic fit's third_order
// sigma^2 third_order_variance.
TEST(LocalFitJet, CurvatureVarianceMatchesMonteCarlo) {
  std::mt19937_64 rng(29);
  const Quadric plane{0, 0, 0, 0, 0, 0, random_rotation(rng)};
  const std::vector<glm::dvec3> clean = sample_quadric(plane, 64, 0.2, rng);
  for (const double sigma : {1e-4, 1e-3}) {
    std::normal_distribution<double> g(0.0, sigma);
    double k2_sum = 0, predicted = 0, t2_sum = 0, t2_predicted = 0;
    const int trials = 4000;
    JetOptions cubic;
    cubic.degree = 3;
    for (int t = 0; t < trials; ++t) {
      std::vector<glm::dvec3> off = clean;
      for (glm::dvec3& o : off) o += g(rng) * plane.r[2];
      JetStats stats, stats3;
      const JetFit jet = fit_jet(off, frame_of(plane.r), JetOptions{}, &stats);
      ASSERT_EQ(jet.status, EstimateStatus::kOk);
      k2_sum += jet.k1 * jet.k1 + jet.k2 * jet.k2;
      predicted += stats.curvature_variance * sigma * sigma;
      ASSERT_EQ(fit_jet(off, frame_of(plane.r), cubic, &stats3).status, EstimateStatus::kOk);
      t2_sum += stats3.third_order;
      t2_predicted += stats3.third_order_variance * sigma * sigma;
    }
    SCOPED_TRACE(::testing::Message() << "sigma " << sigma);
    EXPECT_GT(predicted, 0.0);
    EXPECT_NEAR(k2_sum / trials, predicted / trials, 0.05 * predicted / trials);
    EXPECT_GT(t2_predicted, 0.0);
    EXPECT_NEAR(t2_sum / trials, t2_predicted / trials, 0.05 * t2_predicted / trials);
  }
}

// JetStats::noise_correlation on a 16 x 16 grid of a tilted plane, against Monte Carlo (its
// mean over the trials: one fit's is noisy): the fitted normal's tilt varies as much more than
// the white-noise prediction from the residual variance (JetStats::tilt_variance times it) as it
// says, about 1 for white noise and 8.6 for noise averaged over 3 x 3 grid points (each point's
// correlated with its 24 nearest, the coefficients summing to 9, less what the fit absorbs).
TEST(LocalFitJet, NoiseCorrelationMatchesMonteCarlo) {
  std::mt19937_64 rng(31);
  const glm::dmat3 r = random_rotation(rng);
  constexpr int kSide = 16;
  const double spacing = 1.0 / kSide;
  std::normal_distribution<double> g(0.0, 1e-3);
  for (const bool correlated : {false, true}) {
    double c_sum = 0.0, tilt2 = 0.0, predicted = 0.0;
    const int trials = 600;
    JetOptions cubic;
    cubic.degree = 3;
    cubic.correlation_radius = 0.25;
    for (int t = 0; t < trials; ++t) {
      std::vector<double> white((kSide + 2) * (kSide + 2));
      for (double& w : white) w = g(rng);
      std::vector<glm::dvec3> off;
      for (int y = 0; y < kSide; ++y)
        for (int x = 0; x < kSide; ++x) {
          double e = white[(y + 1) * (kSide + 2) + x + 1];
          if (correlated) {
            e = 0.0;
            for (int dy = 0; dy < 3; ++dy)
              for (int dx = 0; dx < 3; ++dx) e += white[(y + dy) * (kSide + 2) + x + dx] / 3.0;
          }
          const double u = (x - 7.5) * spacing, v = (y - 7.5) * spacing;
          off.push_back(r * glm::dvec3(u, v, e));
        }
      JetStats stats;
      const JetFit fit = fit_jet(off, frame_of(r), cubic, &stats);
      ASSERT_EQ(fit.status, EstimateStatus::kOk);
      c_sum += stats.noise_correlation;
      const double tilt = std::acos(std::min(1.0, glm::dot(fit.normal, r[2])));
      tilt2 += tilt * tilt;
      predicted += stats.tilt_variance * stats.residual_variance;
    }
    const double c = c_sum / trials, inflation = tilt2 / predicted;
    SCOPED_TRACE(::testing::Message()
                 << (correlated ? "correlated" : "white") << ": noise_correlation " << c
                 << ", tilt variance / white prediction " << inflation);
    if (correlated) {
      EXPECT_GT(inflation, 5.0);
      EXPECT_NEAR(c, inflation, 0.15 * inflation);  // c alone (no s^2 correction): 7.2
    } else {
      EXPECT_NEAR(inflation, 1.0, 0.15);
      EXPECT_NEAR(c, 1.0, 0.15);
    }
  }
  // As scale selection uses it: 64 random points of a disk, pairs within 0.35 of its radius.
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  JetOptions cubic;
  cubic.degree = 3;
  cubic.correlation_radius = 0.35;
  double c_sum = 0.0;
  const int trials = 2000;
  for (int t = 0; t < trials; ++t) {
    std::vector<glm::dvec3> off;
    while (off.size() < 64) {
      const double u = unit(rng), v = unit(rng);
      if (u * u + v * v <= 1.0) off.push_back(r * glm::dvec3(0.1 * u, 0.1 * v, g(rng)));
    }
    JetStats stats;
    ASSERT_EQ(fit_jet(off, frame_of(r), cubic, &stats).status, EstimateStatus::kOk);
    EXPECT_GE(stats.noise_correlation, 0.0);
    EXPECT_LE(stats.noise_correlation, 10.0 * 64 / 10);
    c_sum += stats.noise_correlation;
  }
  EXPECT_NEAR(c_sum / trials, 1.0, 0.2) << "64 points, white noise";
  // A radius holding nearly every pair: cannot be told, 1.
  cubic.correlation_radius = 2.0;
  std::vector<glm::dvec3> off;
  for (int k = 0; k < 64; ++k)
    off.push_back(r * glm::dvec3(0.01 * (k % 8), 0.01 * (k / 8), g(rng)));
  JetStats stats;
  ASSERT_EQ(fit_jet(off, frame_of(r), cubic, &stats).status, EstimateStatus::kOk);
  EXPECT_EQ(stats.noise_correlation, 1.0);
}

TEST(LocalFitJet, CubicFitIsExactOnCubics) {
  // A cubic height field: the quadric is biased at a tilted point, the degree-3 jet is not.
  std::mt19937_64 rng(23);
  const glm::dmat3 id(1.0);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::vector<glm::dvec3> off;
  auto f = [](double x, double y) { return 0.3 * x * x + 0.2 * x * y * y + 0.5 * x * x * x; };
  while (off.size() < 60) {
    const double x = u(rng), y = u(rng);
    off.push_back({x, y, f(x, y)});
  }
  JetOptions cubic;
  cubic.degree = 3;
  const JetFit j3 = fit_jet(off, frame_of(id), cubic), j2 = fit_jet(off, frame_of(id));
  ASSERT_EQ(j3.status, EstimateStatus::kOk);
  EXPECT_NEAR(glm::length(j3.normal - glm::dvec3(0, 0, 1)), 0.0, 1e-12);
  EXPECT_NEAR(j3.coeffs[0], 0.3, 1e-12);
  EXPECT_GT(glm::length(j2.normal - glm::dvec3(0, 0, 1)), 1e-3);
  // Its third-order terms 0.5 u^3 + 0.2 u v^2, whatever the frame's turn about the normal.
  for (const double turn : {0.0, 0.4, 0.785398, 2.0}) {
    const glm::dmat3 r(glm::dvec3(std::cos(turn), std::sin(turn), 0.0),
                       glm::dvec3(-std::sin(turn), std::cos(turn), 0.0), glm::dvec3(0, 0, 1));
    JetStats stats;
    ASSERT_EQ(fit_jet(off, frame_of(r), cubic, &stats).status, EstimateStatus::kOk);
    EXPECT_NEAR(stats.third_order, 0.5 * 0.5 + 0.2 * 0.2 / 3.0, 1e-10) << "turn " << turn;
    // Its coefficients in the turned frame are the same cubic.
    const std::array<double, 4>& c = stats.third_coeffs;
    for (const glm::dvec2 p :
         {glm::dvec2(0.3, -0.2), glm::dvec2(-0.4, 0.1), glm::dvec2(0.2, 0.5)}) {
      const double a = glm::dot(glm::dvec3(p, 0.0), r[0]), b = glm::dot(glm::dvec3(p, 0.0), r[1]);
      EXPECT_NEAR(c[0] * a * a * a + c[1] * a * a * b + c[2] * a * b * b + c[3] * b * b * b,
                  0.5 * p.x * p.x * p.x + 0.2 * p.x * p.y * p.y, 1e-10)
          << "turn " << turn;
    }
  }
  // Too few points for ten coefficients.
  const std::vector<glm::dvec3> nine(off.begin(), off.begin() + 9);
  EXPECT_EQ(fit_jet(nine, frame_of(id), cubic).status, EstimateStatus::kIllConditionedFit);
}

TEST(LocalFitStatus, Names) {
  EXPECT_EQ(to_string(EstimateStatus::kOk), "ok");
  EXPECT_EQ(to_string(EstimateStatus::kIllConditionedFit), "ill-conditioned fit");
  EXPECT_TRUE(has_normal(EstimateStatus::kIllConditionedFit));
  EXPECT_FALSE(has_normal(EstimateStatus::kCollinear));
}

}  // namespace
}  // namespace speclink
