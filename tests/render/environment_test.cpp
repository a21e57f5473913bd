// The environment light on its own: radiance of each kind (a map's texels where the equirect
// convention puts them), the sampling density integrating to 1 over the sphere and matching
// sample()'s own, the histogram of sampled texels against luminance x sin(theta) (chi-square),
// and the errors a bad map gives.
#include "speclink/render/environment.h"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include "speclink/core/error.h"
#include "speclink/core/rng.h"
#include "speclink/render/sampling.h"
#include "test_paths.h"

namespace speclink {
namespace {

constexpr double kPi = std::numbers::pi;

glm::dvec3 direction(double theta, double phi) {
  return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

// A 16 x 8 map of smooth values in [0.1, 1.1] with one texel 20x brighter.
Image smooth_map() {
  Image im(16, 8);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 16; ++x)
      im.at(x, y) = glm::vec3(0.6f + 0.5f * std::sin(float(x) * 0.7f + float(y)),
                              0.6f + 0.5f * std::cos(float(x * y) * 0.3f), 0.5f);
  im.at(11, 2) *= 20.0f;
  return im;
}

// The integral over the sphere of env.pdf, by the midpoint rule on a (theta, phi) grid aligned
// with 64 x 32 cells, sub x sub points each.
double pdf_integral(const Environment& env, int sub) {
  const int nt = 32 * sub, np = 64 * sub;
  double sum = 0.0;
  for (int j = 0; j < nt; ++j) {
    const double theta = kPi * (j + 0.5) / nt;
    for (int i = 0; i < np; ++i)
      sum += env.pdf(direction(theta, 2.0 * kPi * (i + 0.5) / np)) * std::sin(theta);
  }
  return sum * (kPi / nt) * (2.0 * kPi / np);
}

TEST(Environment, RadianceOfEachKind) {
  const Environment c = Environment::constant({1, 2, 3});
  EXPECT_EQ(c.radiance(glm::dvec3(0, 0, -1)), glm::dvec3(1, 2, 3));
  const Environment g = Environment::gradient({0, 0, 4}, {2, 2, 2}, {1, 0, 0});
  EXPECT_EQ(g.radiance(glm::dvec3(0, 0, 1)), glm::dvec3(0, 0, 4));
  EXPECT_EQ(g.radiance(glm::dvec3(1, 0, 0)), glm::dvec3(2, 2, 2));
  EXPECT_EQ(g.radiance(glm::dvec3(0, 0, -1)), glm::dvec3(1, 0, 0));
  const glm::dvec3 half = g.radiance(glm::normalize(glm::dvec3(1, 0, 1)));
  EXPECT_NEAR(half.z, 2.0 + 2.0 * std::sqrt(0.5), 1e-12);
  // Map: row 0 toward +z, column x at phi = 2 pi (x + 0.5) / width + rotation.
  const Image im = smooth_map();
  for (const double rotate : {0.0, 45.0, -100.0}) {
    const Environment m = Environment::map(im, 2.0, rotate);
    for (const auto& [x, y] :
         {std::pair{0, 0}, std::pair{11, 2}, std::pair{15, 7}, std::pair{5, 4}}) {
      const glm::dvec3 d =
          direction(kPi * (y + 0.5) / 8, 2.0 * kPi * (x + 0.5) / 16 + rotate * kPi / 180);
      EXPECT_EQ(m.radiance(d), 2.0 * glm::dvec3(im.at(x, y))) << x << " " << y << " " << rotate;
    }
  }
}

TEST(Environment, DensityIntegratesToOneAndMatchesSample) {
  Image sun(64, 32);
  for (glm::vec3& p : sun.pixels) p = glm::vec3(0.05f);
  for (int x = 10; x < 14; ++x) sun.at(x, 8) = sun.at(x, 9) = glm::vec3(2000, 1800, 1500);
  const Environment envs[] = {Environment::constant({1, 1, 1}),
                              Environment::gradient({0.2, 0.3, 1.0}, {1, 1, 1}, {0, 0, 0}),
                              Environment::map(sun, 1.0, 45.0), Environment::map(smooth_map())};
  for (const Environment& env : envs) {
    SCOPED_TRACE(int(env.kind()));
    // Map and gradient: exact up to rounding (pdf x sin(theta) is constant on each cell of the
    // grid); the constant's uniform density: the midpoint rule's error on sin(theta), h^2 / 24.
    EXPECT_NEAR(pdf_integral(env, 4), 1.0,
                env.kind() == Environment::Kind::kConstant ? 3e-5 : 1e-9);
    Rng rng(11);
    int mismatched = 0;
    constexpr int kN = 20000;
    for (int i = 0; i < kN; ++i) {
      const std::optional<Environment::Sample> s = env.sample(uniform2(rng));
      ASSERT_TRUE(s);
      ASSERT_NEAR(glm::length(s->dir), 1.0, 1e-12);
      ASSERT_GT(s->pdf, 0.0);
      EXPECT_EQ(s->radiance, env.radiance(s->dir));
      // A direction on a cell's edge may read back in its neighbour.
      if (std::abs(s->pdf - env.pdf(s->dir)) > 1e-9 * s->pdf) ++mismatched;
    }
    EXPECT_LE(mismatched, kN / 1000);
  }
  // Uniform sampling of the map: the same radiance, density 1 / (4 pi).
  Environment uniform = Environment::map(sun);
  uniform.set_sampling(Environment::Sampling::kUniform);
  EXPECT_EQ(uniform.pdf(glm::dvec3(0, 0, 1)), 1.0 / (4.0 * kPi));
  EXPECT_NEAR(pdf_integral(uniform, 4), 1.0, 3e-5);
}

TEST(Environment, SampledTexelsFollowLuminanceTimesSinTheta) {
  const Image im = smooth_map();
  const Environment env = Environment::map(im, 3.0, 90.0);
  std::vector<double> expected(im.pixels.size());
  double total = 0.0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const glm::vec3 c = im.at(x, y);
      const double w = (0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b) * std::sin(kPi * (y + 0.5) / 8);
      expected[std::size_t(y * 16 + x)] = w;
      total += w;
    }
  constexpr int kN = 200000;
  std::vector<double> counts(expected.size(), 0.0);
  Rng rng(5);
  for (int i = 0; i < kN; ++i) {
    const std::optional<Environment::Sample> s = env.sample(uniform2(rng));
    ASSERT_TRUE(s);
    const double theta = std::acos(std::clamp(s->dir.z, -1.0, 1.0));
    double u = (std::atan2(s->dir.y, s->dir.x) - kPi / 2) / (2.0 * kPi);
    u -= std::floor(u);
    const int x = std::min(15, int(u * 16)), y = std::min(7, int(theta / kPi * 8));
    ++counts[std::size_t(y * 16 + x)];
  }
  double chi = 0.0;
  for (std::size_t k = 0; k < counts.size(); ++k) {
    const double e = kN * expected[k] / total;
    chi += (counts[k] - e) * (counts[k] - e) / e;
  }
  // 127 degrees of freedom: mean 127, sd 15.9; Wilson-Hilferty z < 4.
  const double dof = 127.0;
  const double z =
      (std::cbrt(chi / dof) - (1.0 - 2.0 / (9.0 * dof))) / std::sqrt(2.0 / (9.0 * dof));
  EXPECT_LT(std::abs(z), 4.0) << chi;
}

TEST(Environment, BlackMapSamplesNothing) {
  const Environment env = Environment::map(Image(4, 2));
  EXPECT_FALSE(env.sample({0.3, 0.3}));
  EXPECT_EQ(env.pdf(glm::dvec3(1, 0, 0)), 0.0);
  EXPECT_EQ(env.radiance(glm::dvec3(1, 0, 0)), glm::dvec3(0.0));
}

TEST(Environment, BadInputIsRejected) {
  Image im(4, 2);
  im.at(3, 1) = glm::vec3(1, -1, 1);
  try {
    Environment::map(im);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("texel (3, 1)"), std::string::npos) << e.what();
  }
  im.at(3, 1) = glm::vec3(NAN);
  EXPECT_THROW(Environment::map(im), std::invalid_argument);
  im.at(3, 1) = glm::vec3(3e38f);
  EXPECT_THROW(Environment::map(im, 10.0), std::invalid_argument);  // overflows float
  EXPECT_THROW(Environment::map(Image()), std::invalid_argument);
  EXPECT_THROW(Environment::map(Image(8193, 1)), std::invalid_argument);
  EXPECT_THROW(Environment::map(Image(16, 4097)), std::invalid_argument);
  EXPECT_THROW(Environment::map(Image(2, 1), 0.0), std::invalid_argument);
  EXPECT_THROW(Environment::constant({1, NAN, 1}), std::invalid_argument);
  EXPECT_THROW(Environment::gradient({1, 1, 1}, {-1, 1, 1}, {1, 1, 1}), std::invalid_argument);
}

TEST(Environment, MapFromASceneSpec) {
  const std::filesystem::path dir = test::scratch_dir();
  const Image im = smooth_map();
  write_exr(dir / "sky.exr", im);
  EnvironmentSpec spec;
  spec.kind = EnvironmentSpec::Kind::kMap;
  spec.file = dir / "sky.exr";
  spec.scale = 0.5;
  spec.sampling = EnvironmentSpec::Sampling::kUniform;
  spec.scene_file = "scene.json";
  spec.file_key = "/environment/file";
  const std::shared_ptr<const Environment> env = make_environment(spec);
  EXPECT_EQ(env->kind(), Environment::Kind::kMap);
  EXPECT_EQ(env->sampling(), Environment::Sampling::kUniform);
  EXPECT_EQ(env->radiance(direction(kPi * 2.5 / 8, 2.0 * kPi * 11.5 / 16)),
            0.5 * glm::dvec3(im.at(11, 2)));
  // A file that is missing, or not an EXR: the scene file and key, and the path tried.
  for (const char* name : {"none.exr", "not.exr"}) {
    if (std::string(name) == "not.exr") {
      std::FILE* f = std::fopen((dir / name).c_str(), "w");
      ASSERT_TRUE(f);
      std::fputs("not an image", f);
      std::fclose(f);
    }
    spec.file = dir / name;
    try {
      make_environment(spec);
      FAIL() << name;
    } catch (const FileError& e) {
      EXPECT_EQ(e.file(), "scene.json");
      EXPECT_EQ(e.where(), "/environment/file");
      EXPECT_NE(e.message().find((dir / name).string()), std::string::npos) << e.what();
    }
  }
  // Negative texels in the file.
  Image bad = im;
  bad.at(0, 0) = glm::vec3(-1.0f);
  write_exr(dir / "bad.exr", bad);
  spec.file = dir / "bad.exr";
  try {
    make_environment(spec);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(e.message().find("texel (0, 0) is negative"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace speclink
