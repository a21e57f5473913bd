// Tangent-space normal maps on quads and triangle meshes (docs/scene-format.md, "Normal maps";
// docs/method.md section 1.5: the thesis's Gaussian- and fractal-mapped planes). A map turns
// texture coordinates (s, t) into a tangent-space normal m (x along +s, y along +t, z out of the
// surface) with its derivatives dm/ds, dm/dt; `map_normal` carries it into world space with
// the derivatives along the surface, from which each backend forms the hit's shape operator.
//
// Every map has period 1 in s and t (one tile; `repeat` tiles it), and its normal is C1
// everywhere, across texels and tile seams too, so that dn/dx is continuous (Newton and lm
// need it):
//   gaussian  a height field of Gaussian bumps h = sum amplitude exp(-|x - c_i|^2 / 2 scale^2),
//             centres c_i uniform in the tile from the seed; m = (-dh/ds, -dh/dt, 1). Each bump
//             is summed where it exceeds 2^-60 of its height (9.1 scale), its nearest periodic
//             copies included: C-infinity up to that cut.
//   fractal   a height field of periodic gradient noise (Perlin's, with the quintic fade,
//             which makes it C2) in `octaves` octaves of doubling frequency and amplitudes
//             amplitude x gain^k; the first octave's lattice has 1 / scale cells per tile
//             (rounded to an integer, so the map tiles).
//   image     decoded texels blended by the uniform cubic B-spline (C2; it smooths: a texel
//             keeps 4/9 of its own value at its centre). Its weights are positive, so the blend
//             of unit normals with z > 0 keeps z > 0.
// Texel (i, j) of a W x H image (row j from the top) is centred at s = (i + 0.5) / W,
// t = 1 - (j + 0.5) / H: t runs up the image, and green is +t (OpenGL's convention).
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace speclink {

struct TextureImage;

// A tangent-space normal (not unit; z > 0) and its derivatives in texture coordinates.
struct NormalSample {
  glm::dvec3 m{0.0, 0.0, 1.0};
  glm::dvec3 dm_ds{0.0}, dm_dt{0.0};
};

struct GaussianBumps {
  std::uint64_t seed = 1;
  int count = 32;           // bumps per tile, 1..4096
  double amplitude = 0.01;  // each bump's height, in tile units (the tile is 1 x 1), in (0, 1]
  double scale = 0.05;      // each bump's standard deviation, in tile units, in (0, 0.25]
};

struct FractalNoise {
  std::uint64_t seed = 1;
  int octaves = 5;          // 1..12
  double amplitude = 0.01;  // the first octave's noise amplitude, in tile units, in (0, 1]
  double scale = 0.125;     // the first octave's lattice spacing, in tile units, in [1/256, 1]
  double gain = 0.5;        // each octave's amplitude over the previous one's, in (0, 1]
};

// Decoded tangent-space normals, unit with z > 0, row-major, the top row first.
struct NormalImage {
  int width = 0, height = 0;
  std::vector<glm::vec3> normals;
};

// How an image's texels become normals: n = normalize(strength (2r - 1), +-strength (2g - 1), 2b -
// 1) (the green sign flipped by flip_green, for maps with +y down).
struct NormalImageOptions {
  double strength = 1.0;  // scales the tangential part, in (0, 100]
  bool flip_green = false;
};

// Decodes a texture's texels. Throws std::invalid_argument for a grey image, a strength out of
// range, or a texel whose normal does not point out of the surface ("pixel (x, y): ...").
NormalImage decode_normal_image(const TextureImage& texture, const NormalImageOptions& options);

class NormalMap {
 public:
  using Source = std::variant<GaussianBumps, FractalNoise, NormalImage>;

  // Throws std::invalid_argument for a parameter out of its range (above), an image with no
  // texels or a normal not unit with z > 0, or a repeat outside (0, 1e6].
  explicit NormalMap(Source source, glm::dvec2 repeat = {1.0, 1.0});

  // The map at texture coordinates (s, t), any finite values (the map is periodic).
  NormalSample sample(glm::dvec2 st) const;

  const Source& source() const { return source_; }
  glm::dvec2 repeat() const { return repeat_; }
  // For logs, e.g. "gaussian normal map (32 bumps, amplitude 0.01, scale 0.05, seed 1)".
  std::string describe() const;

 private:
  struct Height {  // a height field and its first and second derivatives in tile coordinates
    double h = 0.0, hs = 0.0, ht = 0.0, hss = 0.0, hst = 0.0, htt = 0.0;
  };
  Height gaussian_height(double s, double t) const;
  Height fractal_height(double s, double t) const;
  NormalSample image_sample(double s, double t) const;

  Source source_;
  glm::dvec2 repeat_;
  // gaussian: bump centres sorted by grid cell (grid_ x grid_ cells, CSR offsets in cell_start_)
  std::vector<glm::dvec2> centres_;
  std::vector<std::uint32_t> cell_start_;
  int grid_ = 0;
  double reach2_ = 0.0;  // squared radius beyond which a bump is below 2^-60 of its height
  // fractal: the first octave's lattice cells per tile
  int period_ = 0;
};

// A surface point's base frame and texture coordinates, each with its derivatives along two
// surface parameters (a, b): [0] the value, [1] d/da, [2] d/db.
struct TangentFrame {
  glm::dvec3 normal[3];     // the base shading normal N (any length)
  glm::dvec3 tangent[3];    // the direction of +s on the surface (any length; need not be
                            // orthogonal to N: its part along N is removed)
  double handedness = 1.0;  // +1 when +t lies on the cross(N, tangent) side, else -1
  glm::dvec2 st[3];         // texture coordinates
};

// The mapped unit normal n = normalize(m.x T + m.y B + m.z N) in the frame's orthonormal basis
// (N, T the tangent made orthogonal to N, B = handedness N x T, all unit), and dn/da, dn/db,
// into n[0..2]. Returns false (n untouched) where N or T vanishes.
bool map_normal(const NormalMap& map, const TangentFrame& frame, glm::dvec3 n[3]);

}  // namespace speclink
