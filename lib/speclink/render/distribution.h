// Piecewise-constant distributions over [0, 1) and [0, 1)^2 (pbrt-v4's PiecewiseConstant1D /
// PiecewiseConstant2D): sampling by inverting the cumulative sums, and the density of a point.
// The environment map's importance sampling draws its texels from one (render/environment.h).
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include <glm/vec2.hpp>

namespace speclink {

// n cells of [0, 1) with weights f[i] >= 0 (finite): density f[i] / mean(f) on cell i.
class Distribution1D {
 public:
  Distribution1D() = default;
  // Throws std::invalid_argument for an empty span, or a negative or non-finite weight.
  explicit Distribution1D(std::span<const double> f);

  std::size_t size() const { return f_.size(); }
  // The sum of the weights; 0: nothing to sample.
  double total() const { return total_; }
  // The point x in [0, 1) whose cumulative share is u (u in [0, 1)), its cell and density.
  // Only for total() > 0; cells of weight 0 are never returned.
  struct Sample {
    double x;
    std::size_t cell;
    double pdf;
  };
  Sample sample(double u) const;
  // The density at x in [0, 1) (0 outside, and everywhere when total() is 0).
  double pdf(double x) const;
  // The probability of cell i.
  double probability(std::size_t i) const { return total_ > 0.0 ? f_[i] / total_ : 0.0; }

 private:
  std::vector<double> f_;
  std::vector<double> cdf_;  // size() + 1 entries, cdf_[0] = 0, cdf_.back() = 1
  double total_ = 0.0;
};

// A width x height grid of [0, 1)^2 (row-major, row y covering v in [y, y + 1) / height) with
// weights f >= 0: the row from the marginal over v, then the column from the row's conditional.
class Distribution2D {
 public:
  Distribution2D() = default;
  // Throws std::invalid_argument for a size mismatch or what Distribution1D throws.
  Distribution2D(std::span<const double> f, std::size_t width, std::size_t height);

  std::size_t width() const { return width_; }
  std::size_t height() const { return rows_.size(); }
  double total() const { return marginal_.total(); }
  // The point (u, v) for uniform u in [0, 1)^2 and its density over [0, 1)^2; nullopt when
  // total() is 0.
  struct Sample {
    glm::dvec2 uv;
    double pdf;
  };
  std::optional<Sample> sample(const glm::dvec2& u) const;
  double pdf(const glm::dvec2& uv) const;
  // The probability of cell (x, y).
  double probability(std::size_t x, std::size_t y) const {
    return marginal_.probability(y) * rows_[y].probability(x);
  }

 private:
  std::size_t width_ = 0;
  std::vector<Distribution1D> rows_;
  Distribution1D marginal_;
};

}  // namespace speclink
