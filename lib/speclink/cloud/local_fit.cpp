#include "speclink/cloud/local_fit.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Eigenvalues>
#include <glm/geometric.hpp>

namespace speclink {
namespace {

bool finite3(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// --- Eberly, "A Robust Eigensolver for 3x3 Symmetric Matrices" (2014, rev. 2021).

struct Sym {
  double a00, a01, a02, a11, a12, a22;
};

// Unit eigenvector of eigenvalue e from the largest cross product of two rows of A - e I.
glm::dvec3 eigenvector0(const Sym& a, double e) {
  const glm::dvec3 r0(a.a00 - e, a.a01, a.a02), r1(a.a01, a.a11 - e, a.a12),
      r2(a.a02, a.a12, a.a22 - e);
  const glm::dvec3 c01 = glm::cross(r0, r1), c02 = glm::cross(r0, r2), c12 = glm::cross(r1, r2);
  const double d01 = glm::dot(c01, c01), d02 = glm::dot(c02, c02), d12 = glm::dot(c12, c12);
  if (d01 >= d02 && d01 >= d12) return c01 / std::sqrt(d01);
  if (d02 >= d12) return c02 / std::sqrt(d02);
  return c12 / std::sqrt(d12);
}

// Unit vectors u, v with (u, v, w) right-handed orthonormal, for unit w.
void orthogonal_complement(const glm::dvec3& w, glm::dvec3& u, glm::dvec3& v) {
  if (std::abs(w.x) > std::abs(w.y)) {
    const double inv = 1.0 / std::sqrt(w.x * w.x + w.z * w.z);
    u = glm::dvec3(-w.z * inv, 0.0, w.x * inv);
  } else {
    const double inv = 1.0 / std::sqrt(w.y * w.y + w.z * w.z);
    u = glm::dvec3(0.0, w.z * inv, -w.y * inv);
  }
  v = glm::cross(w, u);
}

// Unit eigenvector of eigenvalue e orthogonal to the unit eigenvector w0, from the 2x2 system
// on the orthogonal complement of w0.
glm::dvec3 eigenvector1(const Sym& a, const glm::dvec3& w0, double e) {
  glm::dvec3 u, v;
  orthogonal_complement(w0, u, v);
  const glm::dvec3 au(a.a00 * u.x + a.a01 * u.y + a.a02 * u.z,
                      a.a01 * u.x + a.a11 * u.y + a.a12 * u.z,
                      a.a02 * u.x + a.a12 * u.y + a.a22 * u.z);
  const glm::dvec3 av(a.a00 * v.x + a.a01 * v.y + a.a02 * v.z,
                      a.a01 * v.x + a.a11 * v.y + a.a12 * v.z,
                      a.a02 * v.x + a.a12 * v.y + a.a22 * v.z);
  double m00 = glm::dot(u, au) - e, m01 = glm::dot(u, av), m11 = glm::dot(v, av) - e;
  const double abs00 = std::abs(m00), abs01 = std::abs(m01), abs11 = std::abs(m11);
  if (abs00 >= abs11) {
    if (std::max(abs00, abs01) == 0.0) return u;
    if (abs00 >= abs01) {
      m01 /= m00;
      m00 = 1.0 / std::sqrt(1.0 + m01 * m01);
      m01 *= m00;
    } else {
      m00 /= m01;
      m01 = 1.0 / std::sqrt(1.0 + m00 * m00);
      m00 *= m01;
    }
    return m01 * u - m00 * v;
  }
  if (std::max(abs11, abs01) == 0.0) return u;
  if (abs11 >= abs01) {
    m01 /= m11;
    m11 = 1.0 / std::sqrt(1.0 + m01 * m01);
    m01 *= m11;
  } else {
    m11 /= m01;
    m01 = 1.0 / std::sqrt(1.0 + m11 * m11);
    m11 *= m01;
  }
  return m11 * u - m01 * v;
}

// Sorts ascending (vectors with their values) and makes the frame right-handed.
void sort_and_orient(SymEigen3& e) {
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2 - i; ++j)
      if (e.values[j] > e.values[j + 1]) {
        std::swap(e.values[j], e.values[j + 1]);
        std::swap(e.vectors[j], e.vectors[j + 1]);
      }
  if (glm::dot(e.vectors[0], glm::cross(e.vectors[1], e.vectors[2])) < 0.0)
    e.vectors[0] = -e.vectors[0];
}

// The closed form on a matrix scaled to max |entry| = 1. Returns false (and leaves e alone)
// when kAuto should use Jacobi instead: two eigenvalues closer than about 1% of their spread,
// where the closed form's values lose half their digits.
bool direct(const Sym& a, SymEigen3& e, bool allow_fallback) {
  const double off = a.a01 * a.a01 + a.a02 * a.a02 + a.a12 * a.a12;
  if (off == 0.0) {  // diagonal
    e.values = {a.a00, a.a11, a.a22};
    e.vectors = glm::dmat3(1.0);
    sort_and_orient(e);
    return true;
  }
  const double q = (a.a00 + a.a11 + a.a22) / 3.0;
  const double b00 = a.a00 - q, b11 = a.a11 - q, b22 = a.a22 - q;
  const double p = std::sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off) / 6.0);
  const double c00 = b11 * b22 - a.a12 * a.a12, c01 = a.a01 * b22 - a.a12 * a.a02,
               c02 = a.a01 * a.a12 - b11 * a.a02;
  const double det = (b00 * c00 - a.a01 * c01 + a.a02 * c02) / (p * p * p);
  const double half_det = std::clamp(0.5 * det, -1.0, 1.0);
  if (allow_fallback && 1.0 - std::abs(half_det) < 1e-3) return false;
  const double angle = std::acos(half_det) / 3.0;
  constexpr double kTwoThirdsPi = 2.09439510239319549;
  const double beta2 = 2.0 * std::cos(angle), beta0 = 2.0 * std::cos(angle + kTwoThirdsPi);
  const double beta1 = -(beta0 + beta2);
  e.values = {q + p * beta0, q + p * beta1, q + p * beta2};
  // Start from the best separated eigenvalue (the smallest when half_det < 0).
  if (half_det >= 0.0) {
    e.vectors[2] = eigenvector0(a, e.values[2]);
    e.vectors[1] = eigenvector1(a, e.vectors[2], e.values[1]);
    e.vectors[0] = glm::cross(e.vectors[1], e.vectors[2]);
  } else {
    e.vectors[0] = eigenvector0(a, e.values[0]);
    e.vectors[1] = eigenvector1(a, e.vectors[0], e.values[1]);
    e.vectors[2] = glm::cross(e.vectors[0], e.vectors[1]);
  }
  return true;
}

// Cyclic Jacobi: rotations zero each off-diagonal entry in turn until none is left above
// rounding level (quadratic convergence; a handful of sweeps).
void jacobi(const Sym& s, SymEigen3& e) {
  double a[3][3] = {{s.a00, s.a01, s.a02}, {s.a01, s.a11, s.a12}, {s.a02, s.a12, s.a22}};
  double v[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};  // v[row][col], columns are vectors
  for (int sweep = 0; sweep < 32; ++sweep) {
    const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    const double diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
    if (off == 0.0 || off <= 1e-36 * diag) break;
    for (int p = 0; p < 2; ++p) {
      for (int q = p + 1; q < 3; ++q) {
        const double apq = a[p][q];
        if (apq == 0.0) continue;
        const double tau = (a[q][q] - a[p][p]) / (2.0 * apq);
        const double t = (tau >= 0.0 ? 1.0 : -1.0) / (std::abs(tau) + std::sqrt(1.0 + tau * tau));
        const double c = 1.0 / std::sqrt(1.0 + t * t), sn = t * c;
        for (int k = 0; k < 3; ++k) {  // A <- A G (columns p, q)
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - sn * akq;
          a[k][q] = sn * akp + c * akq;
        }
        for (int k = 0; k < 3; ++k) {  // A <- G^T A (rows p, q)
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - sn * aqk;
          a[q][k] = sn * apk + c * aqk;
        }
        a[p][q] = a[q][p] = 0.0;
        for (int k = 0; k < 3; ++k) {
          const double vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - sn * vkq;
          v[k][q] = sn * vkp + c * vkq;
        }
      }
    }
  }
  for (int i = 0; i < 3; ++i) {
    e.values[i] = a[i][i];
    e.vectors[i] = glm::dvec3(v[0][i], v[1][i], v[2][i]);
  }
}

void eigen_lib(const Sym& s, SymEigen3& e, bool use_direct) {
  Eigen::Matrix3d m;
  m << s.a00, s.a01, s.a02, s.a01, s.a11, s.a12, s.a02, s.a12, s.a22;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  if (use_direct)
    solver.computeDirect(m);
  else
    solver.compute(m);
  for (int i = 0; i < 3; ++i) {
    e.values[i] = solver.eigenvalues()(i);
    const auto c = solver.eigenvectors().col(i);
    e.vectors[i] = glm::dvec3(c(0), c(1), c(2));
  }
}

}  // namespace

glm::dmat3 SymMat3::matrix() const { return glm::dmat3(xx, xy, xz, xy, yy, yz, xz, yz, zz); }

SymMat3 SymMat3::from_principal(double k1, const glm::dvec3& d1, double k2, const glm::dvec3& d2) {
  return {k1 * d1.x * d1.x + k2 * d2.x * d2.x, k1 * d1.x * d1.y + k2 * d2.x * d2.y,
          k1 * d1.x * d1.z + k2 * d2.x * d2.z, k1 * d1.y * d1.y + k2 * d2.y * d2.y,
          k1 * d1.y * d1.z + k2 * d2.y * d2.z, k1 * d1.z * d1.z + k2 * d2.z * d2.z};
}

SymEigen3 sym_eigen3(const SymMat3& m, EigenSolver solver) {
  SymEigen3 e;
  const double entries[6] = {m.xx, m.xy, m.xz, m.yy, m.yz, m.zz};
  double scale = 0.0;
  for (double x : entries) {
    if (!std::isfinite(x)) return e;
    scale = std::max(scale, std::abs(x));
  }
  if (scale == 0.0) return e;
  // Scaling by a power of two keeps every entry exact and avoids overflow and underflow.
  const double inv = std::ldexp(1.0, -std::ilogb(scale));
  const Sym a{m.xx * inv, m.xy * inv, m.xz * inv, m.yy * inv, m.yz * inv, m.zz * inv};
  switch (solver) {
    case EigenSolver::kAuto:
      if (!direct(a, e, /*allow_fallback=*/true)) jacobi(a, e);
      break;
    case EigenSolver::kDirect:
      direct(a, e, false);
      break;
    case EigenSolver::kJacobi:
      jacobi(a, e);
      break;
    case EigenSolver::kEigen:
      eigen_lib(a, e, false);
      break;
    case EigenSolver::kEigenDirect:
      eigen_lib(a, e, true);
      break;
  }
  sort_and_orient(e);
  e.values /= inv;
  return e;
}

PcaFrame fit_pca(std::span<const glm::dvec3> offsets, double resolution, EigenSolver solver) {
  PcaFrame f;
  const std::size_t n = offsets.size();
  f.count = static_cast<int>(n);
  if (n < 3) return f;
  glm::dvec3 mean(0.0);
  for (const glm::dvec3& o : offsets) mean += o;
  mean /= double(n);
  SymMat3 c;
  for (const glm::dvec3& o : offsets) {
    const glm::dvec3 d = o - mean;
    c.xx += d.x * d.x, c.xy += d.x * d.y, c.xz += d.x * d.z;
    c.yy += d.y * d.y, c.yz += d.y * d.z, c.zz += d.z * d.z;
  }
  const double inv_n = 1.0 / double(n);
  c = {c.xx * inv_n, c.xy * inv_n, c.xz * inv_n, c.yy * inv_n, c.yz * inv_n, c.zz * inv_n};
  f.centroid = mean;
  const double trace = c.xx + c.yy + c.zz;
  if (!(trace > resolution * resolution)) {
    f.status = std::isfinite(trace) ? EstimateStatus::kCoincidentPoints
                                    : EstimateStatus::kTooFewNeighbours;
    if (!finite3(mean)) f.centroid = glm::dvec3(0.0);
    return f;
  }
  const SymEigen3 e = sym_eigen3(c, solver);
  f.eigenvalues = glm::max(e.values, glm::dvec3(0.0));
  f.u = e.vectors[2];
  f.v = e.vectors[1];
  if (!(f.eigenvalues[1] > kCollinearRatio * f.eigenvalues[2])) {
    f.status = EstimateStatus::kCollinear;
    return f;
  }
  f.normal = glm::cross(f.u, f.v);
  f.variation = f.eigenvalues[0] / (f.eigenvalues[0] + f.eigenvalues[1] + f.eigenvalues[2]);
  f.status = EstimateStatus::kOk;
  return f;
}

SymMat3 height_field_shape(glm::dvec2 g, glm::dvec3 h) {
  const double w2 = 1.0 + g.x * g.x + g.y * g.y, w = std::sqrt(w2);
  // I^-1 = [[1 + g_v^2, -g_u g_v], [-g_u g_v, 1 + g_u^2]] / W^2.
  const double i00 = (1.0 + g.y * g.y) / w2, i01 = -g.x * g.y / w2, i11 = (1.0 + g.x * g.x) / w2;
  // M = I^-1 H I^-1, symmetric.
  const double p00 = i00 * h.x + i01 * h.y, p01 = i00 * h.y + i01 * h.z;
  const double p10 = i01 * h.x + i11 * h.y, p11 = i01 * h.y + i11 * h.z;
  const double m00 = p00 * i00 + p01 * i01, m01 = p00 * i01 + p01 * i11;
  const double m11 = p10 * i01 + p11 * i11;
  // S = -J M J^T / W with the columns of J: (1, 0, g_u) and (0, 1, g_v).
  const double s = -1.0 / w;
  SymMat3 out;
  out.xx = s * m00;
  out.xy = s * m01;
  out.yy = s * m11;
  out.xz = s * (m00 * g.x + m01 * g.y);
  out.yz = s * (m01 * g.x + m11 * g.y);
  out.zz = s * (g.x * (m00 * g.x + m01 * g.y) + g.y * (m01 * g.x + m11 * g.y));
  return out;
}

void principal_curvatures(const glm::dvec3& n, SymMat3& s, double& k1, double& k2, glm::dvec3& d1,
                          glm::dvec3& d2) {
  glm::dvec3 t1, t2;
  orthogonal_complement(n, t1, t2);
  const glm::dvec3 st1 = s * t1, st2 = s * t2;
  const double a = glm::dot(t1, st1), d = glm::dot(t2, st2);
  const double b = 0.5 * (glm::dot(t1, st2) + glm::dot(t2, st1));
  const double mean = 0.5 * (a + d), half = 0.5 * (a - d);
  const double rad = std::hypot(half, b);
  k1 = mean + rad;
  k2 = mean - rad;
  // Eigenvector of k1 of [[a, b], [b, d]]: (half + rad, b), or (b, rad - half) when half < 0,
  // whichever avoids cancellation; t1 when umbilic.
  double c1 = 1.0, c2 = 0.0;
  if (rad > 0.0) {
    if (half >= 0.0)
      c1 = half + rad, c2 = b;
    else
      c1 = b, c2 = rad - half;
    const double inv = 1.0 / std::hypot(c1, c2);
    c1 *= inv, c2 *= inv;
  }
  d1 = c1 * t1 + c2 * t2;
  d2 = glm::cross(n, d1);
  s = SymMat3::from_principal(k1, d1, k2, d2);
}

glm::dvec3 JetFit::point(double u, double v) const {
  const auto& c = coeffs;
  const double w = c[0] * u * u + c[1] * u * v + c[2] * v * v + c[3] * u + c[4] * v + c[5];
  return u * frame_u + v * frame_v + w * frame_w;
}

glm::dvec3 JetFit::normal_at(double u, double v) const {
  const auto& c = coeffs;
  const double fu = 2.0 * c[0] * u + c[1] * v + c[3], fv = c[1] * u + 2.0 * c[2] * v + c[4];
  return glm::normalize(frame_w - fu * frame_u - fv * frame_v);
}

namespace {

// The height-field basis in scaled coordinates: (1, u, v, u^2, uv, v^2[, u^3, u^2 v, u v^2, v^3]).
template <int P>
void basis_of(double u, double v, double (&phi)[P]) {
  phi[0] = 1.0, phi[1] = u, phi[2] = v;
  phi[3] = u * u, phi[4] = u * v, phi[5] = v * v;
  if constexpr (P == 10) {
    phi[6] = phi[3] * u, phi[7] = phi[3] * v, phi[8] = u * phi[5], phi[9] = v * phi[5];
  }
}

// Solves L D L^T x = b in place (l: unit lower triangle below the diagonal).
template <int P>
void ldlt_solve(const double (&l)[P][P], const double (&diag)[P], double (&x)[P]) {
  for (int i = 0; i < P; ++i)
    for (int k = 0; k < i; ++k) x[i] -= l[i][k] * x[k];
  for (int i = 0; i < P; ++i) x[i] /= diag[i];
  for (int i = P - 1; i >= 0; --i)
    for (int k = i + 1; k < P; ++k) x[i] -= l[k][i] * x[k];
}

// Lower triangles of M = sum w phi phi^T (and M2 = sum w^2 phi phi^T), rhs = sum w phi z.
template <int P, bool kWeighted, bool kSecondMoments>
void accumulate(std::span<const glm::dvec3> offsets, const glm::dvec3& fu, const glm::dvec3& fv,
                const glm::dvec3& fw, double inv_bw2, double (&m)[P][P], double (&m2)[P][P],
                double (&rhs)[P], double& weight_sum) {
  for (const glm::dvec3& o : offsets) {
    const double u = glm::dot(o, fu), v = glm::dot(o, fv), z = glm::dot(o, fw);
    const double w = kWeighted ? std::exp(-glm::dot(o, o) * inv_bw2) : 1.0;
    double basis[P];
    basis_of<P>(u, v, basis);
    for (int i = 0; i < P; ++i) {
      const double wi = w * basis[i];
      for (int j = 0; j <= i; ++j) m[i][j] += wi * basis[j];
      if constexpr (kSecondMoments)
        for (int j = 0; j <= i; ++j) m2[i][j] += w * wi * basis[j];
      rhs[i] += wi * z;
    }
    weight_sum += w;
  }
}

// The quadric's normal equations from the 15 moments sum w u^i v^j (i + j <= 4) and the 6
// moments sum w z u^i v^j (i + j <= 2): a third of the work of the generic triangle.
template <bool kWeighted>
void accumulate_quadric(std::span<const glm::dvec3> offsets, const glm::dvec3& fu,
                        const glm::dvec3& fv, const glm::dvec3& fw, double inv_bw2,
                        double (&m)[6][6], double (&rhs)[6], double& weight_sum) {
  // s[0..14]: 1 u v uu uv vv uuu uuv uvv vvv uuuu uuuv uuvv uvvv vvvv; t: z zu zv zuu zuv zvv.
  double s[15] = {}, t[6] = {};
  for (const glm::dvec3& o : offsets) {
    const double u = o.x * fu.x + o.y * fu.y + o.z * fu.z;
    const double v = o.x * fv.x + o.y * fv.y + o.z * fv.z;
    const double z = o.x * fw.x + o.y * fw.y + o.z * fw.z;
    double w = 1.0;
    if constexpr (kWeighted) w = std::exp(-(o.x * o.x + o.y * o.y + o.z * o.z) * inv_bw2);
    const double wu = w * u, wv = w * v;
    const double wuu = wu * u, wuv = wu * v, wvv = wv * v;
    const double wuuu = wuu * u, wuuv = wuu * v, wuvv = wuv * v, wvvv = wvv * v;
    s[0] += w, s[1] += wu, s[2] += wv, s[3] += wuu, s[4] += wuv, s[5] += wvv;
    s[6] += wuuu, s[7] += wuuv, s[8] += wuvv, s[9] += wvvv;
    s[10] += wuuu * u, s[11] += wuuu * v, s[12] += wuuv * v, s[13] += wuvv * v, s[14] += wvvv * v;
    t[0] += w * z, t[1] += wu * z, t[2] += wv * z, t[3] += wuu * z, t[4] += wuv * z,
        t[5] += wvv * z;
  }
  // Basis (1, u, v, uu, uv, vv): entry (i, j) is the moment of basis_i * basis_j.
  static constexpr int kMoment[6][6] = {{0, 1, 2, 3, 4, 5},    {1, 3, 4, 6, 7, 8},
                                        {2, 4, 5, 7, 8, 9},    {3, 6, 7, 10, 11, 12},
                                        {4, 7, 8, 11, 12, 13}, {5, 8, 9, 12, 13, 14}};
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j <= i; ++j) m[i][j] = s[kMoment[i][j]];
    rhs[i] = t[i];
  }
  weight_sum = s[0];
}

// JetStats::noise_correlation of an unweighted fit in scaled coordinates (fu, fv, fw: the frame
// over the radius h, so the radius is `radius` itself): coefficients x, M = L D L^T, residual sum
// of squares rss. Model: noise of variance s^2 and correlation matrix R whose rows sum to c within
// the radius (and R acts on the fit's smooth basis as c times the identity), so the residuals r =
// (I - H) e, H the hat matrix of trace P, have covariance s^2 (R - c H): over the pairs a != b
// within the radius, E[sum r_a r_b] = s^2 (n (c - 1) - c h), h = sum H_ab, and E[rss] = s^2 (n - c
// P). Their ratio gives c; the coefficients vary as c s^2 against rss / (n - P) for white noise.
template <int P>
double noise_correlation(std::span<const glm::dvec3> offsets, const glm::dvec3& fu,
                         const glm::dvec3& fv, const glm::dvec3& fw, const double (&x)[P],
                         const double (&l)[P][P], const double (&diag)[P], double radius,
                         double rss) {
  const std::size_t n = offsets.size();
  if (!(rss > 0.0) || n <= std::size_t(P)) return 1.0;
  struct Point {
    glm::dvec3 p;              // scaled
    double r;                  // residual
    double phi[P], solved[P];  // basis, M^-1 basis
  };
  thread_local std::vector<Point> pts;
  pts.resize(n);
  for (std::size_t a = 0; a < n; ++a) {
    Point& q = pts[a];
    const double u = glm::dot(offsets[a], fu), v = glm::dot(offsets[a], fv);
    q.p = glm::dvec3(u, v, glm::dot(offsets[a], fw));
    basis_of<P>(u, v, q.phi);
    q.r = q.p.z;
    for (int i = 0; i < P; ++i) q.r -= x[i] * q.phi[i], q.solved[i] = q.phi[i];
    ldlt_solve<P>(l, diag, q.solved);
  }
  const double r2 = radius * radius;
  double cross = 0.0, hat = 0.0;
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b) {
      const glm::dvec3 d = pts[a].p - pts[b].p;
      if (glm::dot(d, d) > r2) continue;
      double h = 0.0;
      for (int i = 0; i < P; ++i) h += pts[a].phi[i] * pts[b].solved[i];
      cross += 2.0 * pts[a].r * pts[b].r;
      hat += 2.0 * h;
    }
  // c from E[cross] / E[rss] = (n (c - 1) - c h) / (n - c P); then s^2 = E[rss] / (n - c P), of
  // which no more than 10x the white share (rss / (n - P)) is trusted. The pairs' hat entries
  // sum to at most n - P (all pairs: exactly); where they take nearly all of it the radius holds
  // most of what the fit absorbs, the ratio no longer tells c apart, and the answer is 1.
  const double m = double(n), ratio = cross / rss;
  const double below = m + ratio * P - hat;
  if (m - P - hat < 0.1 * (m - P) || !(below > 0.0)) return 1.0;
  const double c = std::clamp(m * (1.0 + ratio) / below, 0.0, m / P);
  const double left = std::max(m - c * P, 0.1 * (m - P));
  return c * (m - P) / left;
}

template <int P>
JetFit fit(std::span<const glm::dvec3> offsets, const PcaFrame& frame, const JetOptions& options,
           JetStats* stats) {
  JetFit out;
  out.frame_u = frame.u, out.frame_v = frame.v, out.frame_w = frame.normal;
  out.status = frame.status;
  if (frame.status != EstimateStatus::kOk) return out;
  out.status = EstimateStatus::kIllConditionedFit;
  out.normal = frame.normal;
  if (offsets.size() < std::size_t(P)) return out;

  double h2 = 0.0;
  for (const glm::dvec3& o : offsets) h2 = std::max(h2, glm::dot(o, o));
  if (!(h2 > 0.0)) return out;
  const double h = std::sqrt(h2), inv_h = 1.0 / h;
  const bool weighted = options.bandwidth > 0.0;
  const double inv_bw2 = weighted ? 1.0 / (2.0 * options.bandwidth * options.bandwidth * h2) : 0.0;

  // Normal equations in scaled coordinates (|u|, |v| <= 1).
  double m[P][P] = {}, m2[P][P], rhs[P] = {}, weight_sum = 0.0;  // m2 only with stats
  if (stats) std::fill(&m2[0][0], &m2[0][0] + P * P, 0.0);
  const glm::dvec3 fu = frame.u * inv_h, fv = frame.v * inv_h, fw = frame.normal * inv_h;
  if (weighted && stats) {
    accumulate<P, true, true>(offsets, fu, fv, fw, inv_bw2, m, m2, rhs, weight_sum);
  } else if constexpr (P == 6) {
    if (weighted)
      accumulate_quadric<true>(offsets, fu, fv, fw, inv_bw2, m, rhs, weight_sum);
    else
      accumulate_quadric<false>(offsets, fu, fv, fw, inv_bw2, m, rhs, weight_sum);
  } else if (weighted) {
    accumulate<P, true, false>(offsets, fu, fv, fw, inv_bw2, m, m2, rhs, weight_sum);
  } else {
    accumulate<P, false, false>(offsets, fu, fv, fw, inv_bw2, m, m2, rhs, weight_sum);
  }
  if (!weighted && stats) std::copy(&m[0][0], &m[0][0] + P * P, &m2[0][0]);
  // LDL^T in place; relative pivot d_j / m_jj = 1 - R^2 of basis j on the ones before it.
  double diag[P], min_pivot = 1.0;
  for (int j = 0; j < P; ++j) {
    double d = m[j][j];
    for (int k = 0; k < j; ++k) d -= m[j][k] * m[j][k] * diag[k];
    const double rel = m[j][j] > 0.0 ? d / m[j][j] : 0.0;
    min_pivot = std::min(min_pivot, rel);
    if (!(rel >= options.min_pivot) || !(rel > 0.0)) {
      out.min_pivot = std::isfinite(min_pivot) ? std::max(0.0, min_pivot) : 0.0;
      return out;
    }
    diag[j] = d;
    for (int i = j + 1; i < P; ++i) {
      double x = m[i][j];
      for (int k = 0; k < j; ++k) x -= m[i][k] * m[j][k] * diag[k];
      m[i][j] = x / d;
    }
  }
  out.min_pivot = min_pivot;
  double x[P];
  std::copy(rhs, rhs + P, x);
  ldlt_solve<P>(m, diag, x);
  // Back to world units: w/h = f' + d' u/h + ... + c' (v/h)^2.
  const double a = x[3] * inv_h, b = x[4] * inv_h, c = x[5] * inv_h;
  const double d = x[1], e = x[2], f = x[0] * h;
  const glm::dvec3 normal = glm::normalize(frame.normal - d * frame.u - e * frame.v);
  const SymMat3 sl = height_field_shape({d, e}, {2.0 * a, b, 2.0 * c});
  // World shape operator R S_local R^T, R = [u v w].
  const glm::dmat3 r(frame.u, frame.v, frame.normal);
  const glm::dmat3 sw = r * sl.matrix() * glm::transpose(r);
  SymMat3 s{sw[0][0], 0.5 * (sw[1][0] + sw[0][1]), 0.5 * (sw[2][0] + sw[0][2]),
            sw[1][1], 0.5 * (sw[2][1] + sw[1][2]), sw[2][2]};
  double k1, k2;
  glm::dvec3 d1, d2;
  principal_curvatures(normal, s, k1, k2, d1, d2);
  if (!finite3(normal) || !std::isfinite(k1) || !std::isfinite(k2) || !finite3(d1)) return out;
  out.status = EstimateStatus::kOk;
  out.normal = normal;
  out.k1 = k1, out.k2 = k2;
  out.dir1 = d1, out.dir2 = d2;
  out.shape = s;
  out.coeffs = {a, b, c, d, e, f};
  if (!stats) return out;

  // Uncertainty: M2 in full, columns of M^-1 (up to c; all when weighted, for the trace).
  double full2[P][P];
  for (int i = 0; i < P; ++i)
    for (int j = 0; j <= i; ++j) full2[i][j] = full2[j][i] = m2[i][j];
  double col[P][P];
  const int columns = weighted || P == 10 ? P : 6;  // the quadric's: up to c
  for (int j = 0; j < columns; ++j) {
    for (int i = 0; i < P; ++i) col[j][i] = i == j ? 1.0 : 0.0;
    ldlt_solve<P>(m, diag, col[j]);
  }
  auto quad = [&](const double(&g)[P]) {
    double q = 0.0;
    for (int i = 0; i < P; ++i)
      for (int j = 0; j < P; ++j) q += g[i] * full2[i][j] * g[j];
    return q;
  };
  double trace = P;  // tr(M^-1 M2)
  if (weighted) {
    trace = 0.0;
    for (int j = 0; j < P; ++j)
      for (int k = 0; k < P; ++k) trace += col[j][k] * full2[k][j];
  }
  double rss = 0.0;
  for (const glm::dvec3& o : offsets) {
    const double u = glm::dot(o, fu), v = glm::dot(o, fv), z = glm::dot(o, fw);
    const double w = weighted ? std::exp(-glm::dot(o, o) * inv_bw2) : 1.0;
    double basis[P];
    basis_of<P>(u, v, basis);
    double res = z;
    for (int i = 0; i < P; ++i) res -= x[i] * basis[i];
    rss += w * res * res;
  }
  const double dof = weight_sum - trace;
  if (dof > 0.0 && !weighted && options.correlation_radius > 0.0)
    stats->noise_correlation =
        noise_correlation<P>(offsets, fu, fv, fw, x, m, diag, options.correlation_radius, rss);
  if (dof > 0.0) {
    stats->dof = dof;
    stats->residual_variance = h2 * rss / dof;
    stats->tilt_variance = (quad(col[1]) + quad(col[2])) / h2;
    // k1^2 + k2^2 = 4 a^2 + 2 b^2 + 4 c^2 at the frame's centre (d = e = 0), a = x3 / h ...
    stats->curvature_variance =
        (4.0 * quad(col[3]) + 2.0 * quad(col[4]) + 4.0 * quad(col[5])) / (h2 * h2);
    if constexpr (P == 10) {
      // |D^3 w|^2 / 36 = c30^2 + c21^2 / 3 + c12^2 / 3 + c03^2, the same in any frame rotated
      // about w (basis 6..9: u^3, u^2 v, u v^2, v^3; c = x / h^2).
      constexpr double kWeight[4] = {1.0, 1.0 / 3.0, 1.0 / 3.0, 1.0};
      stats->third_order = 0.0;
      stats->third_order_variance = 0.0;
      for (int j = 6; j < 10; ++j) {
        stats->third_coeffs[j - 6] = x[j] / h2;
        stats->third_order += kWeight[j - 6] * x[j] * x[j] / (h2 * h2);
        stats->third_order_variance += kWeight[j - 6] * quad(col[j]) / (h2 * h2 * h2);
      }
    }
  }
  return out;
}

}  // namespace

JetFit fit_jet(std::span<const glm::dvec3> offsets, const PcaFrame& frame,
               const JetOptions& options, JetStats* stats) {
  if (stats) *stats = JetStats{};
  return options.degree == 3 ? fit<10>(offsets, frame, options, stats)
                             : fit<6>(offsets, frame, options, stats);
}

}  // namespace speclink
