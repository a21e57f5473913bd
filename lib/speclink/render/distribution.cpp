#include "speclink/render/distribution.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace speclink {

Distribution1D::Distribution1D(std::span<const double> f) : f_(f.begin(), f.end()) {
  if (f_.empty()) throw std::invalid_argument("distribution: no cells");
  cdf_.resize(f_.size() + 1);
  cdf_[0] = 0.0;
  for (std::size_t i = 0; i < f_.size(); ++i) {
    if (!(f_[i] >= 0.0 && std::isfinite(f_[i])))
      throw std::invalid_argument("distribution: a weight is negative or not finite");
    cdf_[i + 1] = cdf_[i] + f_[i];
  }
  total_ = cdf_.back();
  if (!std::isfinite(total_)) throw std::invalid_argument("distribution: the weights overflow");
  if (total_ > 0.0)
    for (double& c : cdf_) c /= total_;
  cdf_.back() = 1.0;
}

Distribution1D::Sample Distribution1D::sample(double u) const {
  // The last cell i with cdf_[i] <= u, skipping cells of weight 0 (equal cdf entries).
  const auto it = std::upper_bound(cdf_.begin(), cdf_.end(), u);
  std::size_t i = std::size_t(std::max<std::ptrdiff_t>(0, (it - cdf_.begin()) - 1));
  i = std::min(i, f_.size() - 1);
  while (f_[i] == 0.0 && i > 0) --i;  // u == 1 - eps landing past trailing zero cells
  const double width = cdf_[i + 1] - cdf_[i];
  const double t = width > 0.0 ? std::clamp((u - cdf_[i]) / width, 0.0, 1.0) : 0.5;
  const double n = double(f_.size());
  double x = (double(i) + t) / n;
  if (x >= 1.0) x = std::nextafter(1.0, 0.0);
  return {x, i, f_[i] * n / total_};
}

double Distribution1D::pdf(double x) const {
  if (!(total_ > 0.0) || !(x >= 0.0 && x < 1.0)) return 0.0;
  const std::size_t i = std::min(f_.size() - 1, std::size_t(x * double(f_.size())));
  return f_[i] * double(f_.size()) / total_;
}

Distribution2D::Distribution2D(std::span<const double> f, std::size_t width, std::size_t height)
    : width_(width) {
  if (width == 0 || height == 0 || f.size() != width * height)
    throw std::invalid_argument("distribution: the weights do not fill a width x height grid");
  rows_.reserve(height);
  std::vector<double> row_sums(height);
  for (std::size_t y = 0; y < height; ++y) {
    rows_.emplace_back(f.subspan(y * width, width));
    row_sums[y] = rows_.back().total();
  }
  marginal_ = Distribution1D(row_sums);
}

std::optional<Distribution2D::Sample> Distribution2D::sample(const glm::dvec2& u) const {
  if (!(total() > 0.0)) return std::nullopt;
  const Distribution1D::Sample v = marginal_.sample(u.y);
  const Distribution1D::Sample x = rows_[v.cell].sample(u.x);
  return Sample{{x.x, v.x}, x.pdf * v.pdf};
}

double Distribution2D::pdf(const glm::dvec2& uv) const {
  if (!(uv.y >= 0.0 && uv.y < 1.0)) return 0.0;
  const std::size_t y = std::min(rows_.size() - 1, std::size_t(uv.y * double(rows_.size())));
  return marginal_.pdf(uv.y) * rows_[y].pdf(uv.x);
}

}  // namespace speclink
