// The environment light: the radiance of the directions in which rays leave the scene (world
// +z up), as a constant, a gradient sky, or an equirectangular map (row 0 toward +z, the last
// row toward -z; the column's share of the row is (phi - rotation) / (2 pi), phi = atan2(y, x)).
// A map is importance sampled by a piecewise-constant 2D distribution over its texels, weighted
// by luminance x sin(theta) (docs/method.md, "The environment"); the gradient by one over 64
// rings; the constant uniformly over the sphere. Mitsuba's emitter interface: sample, pdf, eval.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "speclink/render/distribution.h"
#include "speclink/render/image.h"
#include "speclink/scene/environment_spec.h"

namespace speclink {

class Environment {
 public:
  using Kind = EnvironmentSpec::Kind;
  using Sampling = EnvironmentSpec::Sampling;

  // Throws std::invalid_argument for a negative or non-finite colour.
  static Environment constant(const glm::dvec3& radiance);
  static Environment gradient(const glm::dvec3& zenith, const glm::dvec3& horizon,
                              const glm::dvec3& ground);
  // Throws std::invalid_argument for an empty image or one above 8192 x 4096, a texel that is
  // negative or not finite (named by its column and row), or a scale that is not positive and
  // finite.
  static Environment map(const Image& image, double scale = 1.0, double rotate_deg = 0.0);

  Kind kind() const { return kind_; }
  // kUniform: sample directions uniformly over the sphere instead (a reference to test the
  // importance sampling against; the constant is always sampled so).
  void set_sampling(Sampling s) { sampling_ = s; }
  Sampling sampling() const { return sampling_; }

  // The radiance arriving from direction d (unit), i.e. seen along a ray leaving in d.
  glm::dvec3 radiance(const glm::dvec3& d) const;

  // A direction from u uniform in [0, 1)^2, its radiance and density per solid angle; nullopt
  // where nothing is to be sampled (a black map) or at a pole (a set of measure zero).
  struct Sample {
    glm::dvec3 dir;
    glm::dvec3 radiance;
    double pdf;
  };
  std::optional<Sample> sample(const glm::dvec2& u) const;
  // The density per solid angle with which sample() returns direction d (unit).
  double pdf(const glm::dvec3& d) const;

 private:
  Environment() = default;
  // Equirectangular coordinates of a direction, and back.
  glm::dvec2 to_uv(const glm::dvec3& d) const;
  glm::dvec3 from_uv(const glm::dvec2& uv) const;

  Kind kind_ = Kind::kConstant;
  Sampling sampling_ = Sampling::kImportance;
  glm::dvec3 colour_{0.0}, zenith_{0.0}, horizon_{0.0}, ground_{0.0};
  int width_ = 0, height_ = 0;
  std::vector<glm::vec3> texels_;  // the map times its scale
  double rotation_ = 0.0;          // radians about +z
  Distribution2D distribution_;    // gradient and map
};

// The environment a scene file asks for; for a map, reads its EXR. Throws speclink::FileError at
// the spec's scene file and "file" key naming the path tried, for a map that cannot be read or
// holds negative or non-finite texels.
std::shared_ptr<const Environment> make_environment(const EnvironmentSpec& spec);

}  // namespace speclink
