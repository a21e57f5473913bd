// Dual numbers (connect/dual.h) against central finite differences: every operation alone and
// composed as the tracer composes them (normalize, a shape operator applied, a reflection),
// with values equal to the plain double computation.
#include "speclink/connect/dual.h"

#include <cmath>
#include <functional>
#include <random>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

namespace speclink {
namespace {

// The two parameters as duals: d(u) = (1, 0), d(v) = (0, 1).
struct Params {
  Dual u, v;
  Params(double a, double b) : u(a, {1.0, 0.0}), v(b, {0.0, 1.0}) {}
};

// Central differences (Richardson-extrapolated, error O(h^4)) of f at (a, b) along each
// parameter.
template <class F>
auto central(const F& f, double a, double b, int k) {
  auto at = [&](double h) {
    const double da = k == 0 ? h : 0.0, db = k == 1 ? h : 0.0;
    return (f(Params(a + da, b + db)) - f(Params(a - da, b - db))) / (2.0 * h);
  };
  const double h = 1e-4;
  return (4.0 * at(h / 2) - at(h)) / 3.0;
}

// Scalar functions return their value, vector functions theirs, for the differences.
using ScalarFn = std::function<Dual(const Params&)>;
using VectorFn = std::function<DualVec3(const Params&)>;

void check_scalar(const char* name, const ScalarFn& f, double a, double b) {
  SCOPED_TRACE(name);
  const Dual d = f(Params(a, b));
  ASSERT_TRUE(std::isfinite(d.v));
  auto value = [&](const Params& p) { return f(p).v; };
  for (int k = 0; k < 2; ++k) {
    const double fd = central(value, a, b, k);
    EXPECT_NEAR(d.d[k], fd, 1e-7 * (1.0 + std::abs(fd)))
        << "parameter " << k << " at " << a << ", " << b;
  }
}

void check_vector(const char* name, const VectorFn& f, double a, double b) {
  SCOPED_TRACE(name);
  const DualVec3 d = f(Params(a, b));
  auto value = [&](const Params& p) { return f(p).v; };
  const glm::dvec3 fd0 = central(value, a, b, 0), fd1 = central(value, a, b, 1);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(d.d0[c], fd0[c], 1e-7 * (1.0 + std::abs(fd0[c]))) << c << " at " << a << ", " << b;
    EXPECT_NEAR(d.d1[c], fd1[c], 1e-7 * (1.0 + std::abs(fd1[c]))) << c << " at " << a << ", " << b;
  }
}

// A point moving with the parameters (not linear in them), as a dual vector.
DualVec3 moving_point(const Params& p) {
  return p.u * DualVec3(glm::dvec3(1.0, 0.2, -0.3)) + DualVec3(glm::dvec3(0.1, 1.0, 0.4)) * p.v +
         (p.u * p.v) * DualVec3(glm::dvec3(0.0, 0.5, 1.0)) + DualVec3(glm::dvec3(0.3, -0.2, 2.0));
}

TEST(Dual, ScalarOperationsMatchFiniteDifferences) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> pos(0.3, 2.0), any(-2.0, 2.0);
  for (int i = 0; i < 200; ++i) {
    const double a = pos(rng), b = i % 2 ? pos(rng) : any(rng);
    check_scalar(
        "sum", [](const Params& p) { return p.u + p.v; }, a, b);
    check_scalar(
        "difference", [](const Params& p) { return p.u - p.v; }, a, b);
    check_scalar(
        "negation", [](const Params& p) { return -(p.u * p.v); }, a, b);
    check_scalar(
        "product", [](const Params& p) { return p.u * p.v * p.v; }, a, b);
    check_scalar(
        "quotient", [](const Params& p) { return (p.v + 3.0) / p.u; }, a, b);
    check_scalar(
        "sqrt", [](const Params& p) { return sqrt(p.u * p.u + p.v * p.v + 0.1); }, a, b);
    check_scalar(
        "constants", [](const Params& p) { return 2.0 * p.u - Dual(5.0) / (p.u + 1.0); }, a, b);
  }
}

TEST(Dual, VectorOperationsMatchFiniteDifferences) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> any(-1.5, 1.5);
  // A symmetric matrix, as a shape operator.
  const glm::dmat3 s(0.7, 0.2, -0.1, 0.2, -0.4, 0.3, -0.1, 0.3, 1.1);
  for (int i = 0; i < 200; ++i) {
    const double a = any(rng), b = any(rng);
    check_vector("point", moving_point, a, b);
    check_vector(
        "sum and negation",
        [](const Params& p) { return -(moving_point(p) - DualVec3(glm::dvec3(1, 2, 3))); }, a, b);
    check_vector(
        "scaled", [](const Params& p) { return moving_point(p) * (p.u * p.u - p.v); }, a, b);
    check_scalar(
        "dot", [](const Params& p) { return dot(moving_point(p), p.v * moving_point(p)); }, a, b);
    check_vector(
        "matrix", [&s](const Params& p) { return s * moving_point(p); }, a, b);
    check_vector(
        "normalize", [](const Params& p) { return normalize(moving_point(p)); }, a, b);
    // What the tracer does at a vertex: the normal from a base normal and the shape operator
    // applied to the offset, the direction reflected about it.
    check_vector(
        "reflection",
        [&s](const Params& p) {
          const DualVec3 x = moving_point(p);
          const DualVec3 n =
              normalize(DualVec3(glm::dvec3(0.0, 0.0, 1.0)) + s * (x - DualVec3(glm::dvec3(0.3))));
          const DualVec3 d = normalize(DualVec3(glm::dvec3(0.2, -0.1, -1.0)) + p.u * n);
          return d - (2.0 * dot(d, n)) * n;
        },
        a, b);
  }
}

TEST(Dual, ValuesAreThePlainComputation) {
  const Params p(0.7, -1.3);
  const Dual q = sqrt(p.u * p.u + p.v * p.v) / (p.u - 2.0);
  EXPECT_NEAR(q.v, std::sqrt(0.49 + 1.69) / (0.7 - 2.0), 1e-15);
  const DualVec3 x = moving_point(p);
  const glm::dvec3 plain = 0.7 * glm::dvec3(1.0, 0.2, -0.3) + glm::dvec3(0.1, 1.0, 0.4) * -1.3 +
                           (0.7 * -1.3) * glm::dvec3(0.0, 0.5, 1.0) + glm::dvec3(0.3, -0.2, 2.0);
  EXPECT_NEAR(glm::length(x.v - plain), 0.0, 1e-15);
  EXPECT_NEAR(glm::length(normalize(x).v - glm::normalize(plain)), 0.0, 1e-15);
  EXPECT_NEAR(dot(x, x).v, glm::dot(plain, plain), 1e-13);
  // Constants carry no derivative.
  const Dual c(4.0);
  EXPECT_EQ(c.d, glm::dvec2(0.0));
  const DualVec3 k(glm::dvec3(1.0, 2.0, 3.0));
  EXPECT_EQ(k.d0, glm::dvec3(0.0));
  EXPECT_EQ(k.d1, glm::dvec3(0.0));
}

}  // namespace
}  // namespace speclink
