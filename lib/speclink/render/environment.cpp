#include "speclink/render/environment.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "speclink/core/error.h"
#include "speclink/core/format.h"
#include "speclink/render/sampling.h"

namespace speclink {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kGradientRings = 64;
constexpr int kMaxMapWidth = 8192;

double luminance(const glm::dvec3& c) { return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b; }

void check_colour(const glm::dvec3& c, const char* what) {
  for (int i = 0; i < 3; ++i)
    if (!(c[i] >= 0.0 && std::isfinite(c[i])))
      throw std::invalid_argument(std::string("environment: ") + what + " must be finite and >= 0");
}

}  // namespace

Environment Environment::constant(const glm::dvec3& radiance) {
  check_colour(radiance, "radiance");
  Environment e;
  e.kind_ = Kind::kConstant;
  e.colour_ = radiance;
  return e;
}

Environment Environment::gradient(const glm::dvec3& zenith, const glm::dvec3& horizon,
                                  const glm::dvec3& ground) {
  check_colour(zenith, "zenith");
  check_colour(horizon, "horizon");
  check_colour(ground, "ground");
  Environment e;
  e.kind_ = Kind::kGradient;
  e.zenith_ = zenith;
  e.horizon_ = horizon;
  e.ground_ = ground;
  // One ring per row of theta, weighted by the largest luminance over it (the radiance is
  // linear in cos(theta) on each side of the horizon, a ring edge) times its solid angle: no
  // ring that sees light has density 0.
  std::vector<double> w(kGradientRings);
  for (int j = 0; j < kGradientRings; ++j) {
    const double c0 = std::cos(kPi * j / kGradientRings);
    const double c1 = std::cos(kPi * (j + 1) / kGradientRings);
    const double l = std::max(luminance(e.radiance({0.0, std::sqrt(1.0 - c0 * c0), c0})),
                              luminance(e.radiance({0.0, std::sqrt(1.0 - c1 * c1), c1})));
    w[std::size_t(j)] = l * (c0 - c1);
  }
  e.distribution_ = Distribution2D(w, 1, kGradientRings);
  return e;
}

Environment Environment::map(const Image& image, double scale, double rotate_deg) {
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != std::size_t(image.width) * std::size_t(image.height))
    throw std::invalid_argument("environment map: empty image");
  // About 28 bytes per texel: the texel and its distribution's weight and cumulative sum.
  if (image.width > kMaxMapWidth || image.height > kMaxMapWidth / 2)
    throw std::invalid_argument(strf("environment map: %d x %d is larger than %d x %d", image.width,
                                     image.height, kMaxMapWidth, kMaxMapWidth / 2));
  if (!(scale > 0.0 && std::isfinite(scale)))
    throw std::invalid_argument("environment map: scale must be positive and finite");
  if (!std::isfinite(rotate_deg))
    throw std::invalid_argument("environment map: rotation must be finite");
  Environment e;
  e.kind_ = Kind::kMap;
  e.width_ = image.width;
  e.height_ = image.height;
  e.rotation_ = rotate_deg * kPi / 180.0;
  e.texels_.resize(image.pixels.size());
  std::vector<double> w(image.pixels.size());
  for (int y = 0; y < image.height; ++y) {
    const double sin_theta = std::sin(kPi * (y + 0.5) / image.height);
    for (int x = 0; x < image.width; ++x) {
      const glm::dvec3 c = glm::dvec3(image.at(x, y)) * scale;
      for (int i = 0; i < 3; ++i)
        if (!(c[i] >= 0.0 && std::isfinite(c[i])))
          throw std::invalid_argument(
              strf("environment map: texel (%d, %d) is negative or not finite", x, y));
      const std::size_t k = std::size_t(y) * std::size_t(image.width) + std::size_t(x);
      e.texels_[k] = glm::vec3(c);
      if (!std::isfinite(e.texels_[k].x + e.texels_[k].y + e.texels_[k].z))
        throw std::invalid_argument(
            strf("environment map: texel (%d, %d) times the scale overflows", x, y));
      w[k] = luminance(c) * sin_theta;
    }
  }
  e.distribution_ = Distribution2D(w, std::size_t(image.width), std::size_t(image.height));
  return e;
}

glm::dvec2 Environment::to_uv(const glm::dvec3& d) const {
  const double theta = std::acos(std::clamp(d.z, -1.0, 1.0));
  double u = (std::atan2(d.y, d.x) - rotation_) / (2.0 * kPi);
  u -= std::floor(u);
  if (u >= 1.0) u = 0.0;
  return {u, std::min(theta / kPi, std::nextafter(1.0, 0.0))};
}

glm::dvec3 Environment::from_uv(const glm::dvec2& uv) const {
  const double theta = kPi * uv.y, phi = 2.0 * kPi * uv.x + rotation_;
  const double s = std::sin(theta);
  return {s * std::cos(phi), s * std::sin(phi), std::cos(theta)};
}

glm::dvec3 Environment::radiance(const glm::dvec3& d) const {
  switch (kind_) {
    case Kind::kConstant:
      return colour_;
    case Kind::kGradient: {
      const double z = std::clamp(d.z, -1.0, 1.0);
      return z >= 0.0 ? horizon_ + z * (zenith_ - horizon_) : horizon_ - z * (ground_ - horizon_);
    }
    case Kind::kMap: {
      const glm::dvec2 uv = to_uv(d);
      const int x = std::min(width_ - 1, int(uv.x * width_));
      const int y = std::min(height_ - 1, int(uv.y * height_));
      return glm::dvec3(texels_[std::size_t(y) * std::size_t(width_) + std::size_t(x)]);
    }
  }
  return glm::dvec3(0.0);
}

std::optional<Environment::Sample> Environment::sample(const glm::dvec2& u) const {
  if (kind_ == Kind::kConstant || sampling_ == Sampling::kUniform) {
    const glm::dvec3 d = uniform_sphere(u);
    return Sample{d, radiance(d), 1.0 / (4.0 * kPi)};
  }
  const std::optional<Distribution2D::Sample> s = distribution_.sample(u);
  if (!s) return std::nullopt;
  const double sin_theta = std::sin(kPi * s->uv.y);
  if (!(sin_theta > 0.0)) return std::nullopt;
  const glm::dvec3 d = from_uv(s->uv);
  return Sample{d, radiance(d), s->pdf / (2.0 * kPi * kPi * sin_theta)};
}

double Environment::pdf(const glm::dvec3& d) const {
  if (kind_ == Kind::kConstant || sampling_ == Sampling::kUniform) return 1.0 / (4.0 * kPi);
  const double sin_theta = std::sqrt(d.x * d.x + d.y * d.y);
  if (!(sin_theta > 0.0)) return 0.0;
  return distribution_.pdf(to_uv(d)) / (2.0 * kPi * kPi * sin_theta);
}

std::shared_ptr<const Environment> make_environment(const EnvironmentSpec& spec) {
  std::optional<Environment> env;
  switch (spec.kind) {
    case EnvironmentSpec::Kind::kConstant:
      env = Environment::constant(spec.radiance);
      break;
    case EnvironmentSpec::Kind::kGradient:
      env = Environment::gradient(spec.zenith, spec.horizon, spec.ground);
      break;
    case EnvironmentSpec::Kind::kMap: {
      Image image;
      try {
        image = read_exr(spec.file);
        env = Environment::map(image, spec.scale, spec.rotate_deg);
      } catch (const std::exception& e) {
        throw FileError(spec.scene_file, spec.file_key,
                        "cannot read '" + spec.file.string() + "': " + e.what());
      }
      break;
    }
  }
  env->set_sampling(spec.sampling);
  return std::make_shared<const Environment>(std::move(*env));
}

}  // namespace speclink
