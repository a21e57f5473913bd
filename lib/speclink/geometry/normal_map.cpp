#include "speclink/geometry/normal_map.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include <glm/geometric.hpp>

#include "speclink/core/format.h"
#include "speclink/core/rng.h"
#include "speclink/io/texture.h"

namespace speclink {
namespace {

constexpr double kTwoPi = 6.283185307179586;
// exp(-r^2 / 2 sigma^2) = 2^-60 at r^2 = 120 ln 2 sigma^2.
constexpr double kReach2PerSigma2 = 120.0 * 0.6931471805599453;

// x - floor(x), in [0, 1).
double fract(double x) {
  const double f = x - std::floor(x);
  return f < 1.0 ? f : 0.0;
}

// Perlin's quintic fade 6u^5 - 15u^4 + 10u^3 and its first two derivatives (zero at 0 and 1).
struct Fade {
  double f, d1, d2;
};
Fade fade(double u) {
  const double u2 = u * u, u3 = u2 * u;
  return {u3 * (u * (6.0 * u - 15.0) + 10.0), 30.0 * u2 * (u * (u - 2.0) + 1.0),
          60.0 * u * (u * (2.0 * u - 3.0) + 1.0)};
}

// The lattice gradient of octave k at cell corner (i, j): a unit vector at a random angle.
glm::dvec2 lattice_gradient(std::uint64_t seed, int octave, int i, int j) {
  const std::uint64_t key =
      (std::uint64_t(std::uint32_t(i)) << 32) | std::uint64_t(std::uint32_t(j));
  const std::uint64_t h = Rng::mix(Rng::mix(seed, std::uint64_t(octave)), key);
  const double a = kTwoPi * double(h >> 11) * 0x1.0p-53;
  return {std::cos(a), std::sin(a)};
}

// Cubic B-spline weights (w[0..3] for texels i0 - 1 .. i0 + 2) and their derivatives at
// fraction f in [0, 1).
void bspline(double f, double w[4], double d[4]) {
  const double g = 1.0 - f, f2 = f * f, f3 = f2 * f;
  w[0] = g * g * g / 6.0;
  w[1] = (3.0 * f3 - 6.0 * f2 + 4.0) / 6.0;
  w[2] = (-3.0 * f3 + 3.0 * f2 + 3.0 * f + 1.0) / 6.0;
  w[3] = f3 / 6.0;
  d[0] = -0.5 * g * g;
  d[1] = 1.5 * f2 - 2.0 * f;
  d[2] = -1.5 * f2 + f + 0.5;
  d[3] = 0.5 * f2;
}

int wrap(long long i, int n) {
  const long long r = i % n;
  return int(r < 0 ? r + n : r);
}

void check_range(double v, double lo, double hi, bool open_lo, const char* what) {
  if (!(std::isfinite(v) && (open_lo ? v > lo : v >= lo) && v <= hi))
    throw std::invalid_argument(
        strf("%s must be in %s%g, %g], got %g", what, open_lo ? "(" : "[", lo, hi, v));
}

// A vector with its derivatives along the surface parameters (a, b).
struct D3 {
  glm::dvec3 v, da, db;
};
D3 operator+(const D3& x, const D3& y) { return {x.v + y.v, x.da + y.da, x.db + y.db}; }
D3 operator-(const D3& x, const D3& y) { return {x.v - y.v, x.da - y.da, x.db - y.db}; }
// Scalar (value c, derivatives ca, cb) times a vector.
D3 scaled(double c, double ca, double cb, const D3& x) {
  return {c * x.v, c * x.da + ca * x.v, c * x.db + cb * x.v};
}
D3 cross(const D3& x, const D3& y) {
  return {glm::cross(x.v, y.v), glm::cross(x.da, y.v) + glm::cross(x.v, y.da),
          glm::cross(x.db, y.v) + glm::cross(x.v, y.db)};
}
// x / |x| and its derivatives (I - u u^T) dx / |x|; false for a zero vector.
bool normalized(const D3& x, D3& out) {
  const double len = glm::length(x.v);
  if (!(len > 0.0) || !std::isfinite(len)) return false;
  const glm::dvec3 u = x.v / len;
  out = {u, (x.da - glm::dot(u, x.da) * u) / len, (x.db - glm::dot(u, x.db) * u) / len};
  return true;
}

}  // namespace

NormalImage decode_normal_image(const TextureImage& texture, const NormalImageOptions& options) {
  check_range(options.strength, 0.0, 100.0, true, "the strength");
  if (texture.channels != 3)
    throw std::invalid_argument(strf("expected an RGB normal map, got a %s with %d channel%s",
                                     texture.format.c_str(), texture.channels,
                                     texture.channels == 1 ? "" : "s"));
  NormalImage out;
  out.width = texture.width;
  out.height = texture.height;
  out.normals.resize(texture.texels.size());
  for (std::size_t i = 0; i < texture.texels.size(); ++i) {
    const glm::vec3 c = texture.texels[i];
    const glm::dvec3 raw(2.0 * c.x - 1.0, 2.0 * c.y - 1.0, 2.0 * c.z - 1.0);
    const glm::dvec3 n(options.strength * raw.x,
                       (options.flip_green ? -1.0 : 1.0) * options.strength * raw.y, raw.z);
    const std::size_t x = i % std::size_t(texture.width), y = i / std::size_t(texture.width);
    if (!(n.z > 0.0))
      throw std::invalid_argument(
          strf("pixel (%zu, %zu): colour (%.4g, %.4g, %.4g) decodes to the normal (%.3g, %.3g, "
               "%.3g), which does not point out of the surface (blue must exceed 0.5)",
               x, y, c.x, c.y, c.z, raw.x, raw.y, raw.z));
    out.normals[i] = glm::vec3(glm::normalize(n));
  }
  return out;
}

NormalMap::NormalMap(Source source, glm::dvec2 repeat)
    : source_(std::move(source)), repeat_(repeat) {
  check_range(repeat.x, 0.0, 1e6, true, "repeat");
  check_range(repeat.y, 0.0, 1e6, true, "repeat");
  if (const auto* g = std::get_if<GaussianBumps>(&source_)) {
    if (g->count < 1 || g->count > 4096)
      throw std::invalid_argument(strf("count must be in 1..4096, got %d", g->count));
    check_range(g->amplitude, 0.0, 1.0, true, "amplitude");
    check_range(g->scale, 0.0, 0.25, true, "scale");
    reach2_ = kReach2PerSigma2 * g->scale * g->scale;
    // Cells no smaller than the reach, so that the 3 x 3 cells around a point hold every bump
    // that reaches it (with 3 or more cells per side, each through one periodic copy).
    grid_ = int(std::clamp(std::floor(1.0 / std::sqrt(reach2_)), 1.0, 64.0));
    if (grid_ < 3) grid_ = 1;
    Rng rng(Rng::mix(g->seed, 0x6761757373ULL));
    std::vector<std::pair<int, glm::dvec2>> cells;
    for (int i = 0; i < g->count; ++i) {
      const glm::dvec2 c(rng.uniform(), rng.uniform());
      const int cell =
          std::min(grid_ - 1, int(c.y * grid_)) * grid_ + std::min(grid_ - 1, int(c.x * grid_));
      cells.push_back({cell, c});
    }
    std::stable_sort(cells.begin(), cells.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    cell_start_.assign(std::size_t(grid_) * std::size_t(grid_) + 1, 0);
    for (const auto& [cell, c] : cells) {
      ++cell_start_[std::size_t(cell) + 1];
      centres_.push_back(c);
    }
    for (std::size_t i = 1; i < cell_start_.size(); ++i) cell_start_[i] += cell_start_[i - 1];
  } else if (const auto* f = std::get_if<FractalNoise>(&source_)) {
    if (f->octaves < 1 || f->octaves > 12)
      throw std::invalid_argument(strf("octaves must be in 1..12, got %d", f->octaves));
    check_range(f->amplitude, 0.0, 1.0, true, "amplitude");
    check_range(f->scale, 1.0 / 256.0, 1.0, false, "scale");
    check_range(f->gain, 0.0, 1.0, true, "gain");
    period_ = std::max(1, int(std::lround(1.0 / f->scale)));
  } else {
    const NormalImage& image = std::get<NormalImage>(source_);
    if (image.width < 1 || image.height < 1 ||
        image.normals.size() != std::size_t(image.width) * std::size_t(image.height))
      throw std::invalid_argument("the normal image has no texels or a wrong texel count");
    for (const glm::vec3& n : image.normals)
      if (!(n.z > 0.0f) || !(std::abs(glm::length(n) - 1.0f) < 1e-4f))
        throw std::invalid_argument("the normal image holds a normal not unit with z > 0");
  }
}

NormalMap::Height NormalMap::gaussian_height(double s, double t) const {
  const GaussianBumps& g = std::get<GaussianBumps>(source_);
  const double inv_var = 1.0 / (g.scale * g.scale);
  Height out;
  const auto add = [&](double dx, double dy) {
    const double r2 = dx * dx + dy * dy;
    if (r2 >= reach2_) return;
    const double h = g.amplitude * std::exp(-0.5 * r2 * inv_var);
    out.h += h;
    out.hs -= h * dx * inv_var;
    out.ht -= h * dy * inv_var;
    out.hss += h * (dx * dx * inv_var - 1.0) * inv_var;
    out.hst += h * dx * dy * inv_var * inv_var;
    out.htt += h * (dy * dy * inv_var - 1.0) * inv_var;
  };
  if (grid_ >= 3) {  // the reach is below 1/3: one periodic copy of each bump can reach
    const int cx = std::min(grid_ - 1, int(s * grid_)), cy = std::min(grid_ - 1, int(t * grid_));
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int cell = wrap(cy + dy, grid_) * grid_ + wrap(cx + dx, grid_);
        for (std::uint32_t i = cell_start_[cell]; i < cell_start_[cell + 1]; ++i) {
          double ex = s - centres_[i].x, ey = t - centres_[i].y;
          ex -= std::round(ex);  // the nearest copy
          ey -= std::round(ey);
          add(ex, ey);
        }
      }
    return out;
  }
  const double reach = std::sqrt(reach2_);
  for (const glm::dvec2& c : centres_) {
    const double ex = s - c.x, ey = t - c.y;  // in (-1, 1)
    for (double kx = std::ceil(-reach - ex); kx <= std::floor(reach - ex); ++kx)
      for (double ky = std::ceil(-reach - ey); ky <= std::floor(reach - ey); ++ky)
        add(ex + kx, ey + ky);
  }
  return out;
}

NormalMap::Height NormalMap::fractal_height(double s, double t) const {
  const FractalNoise& f = std::get<FractalNoise>(source_);
  Height out;
  double amplitude = f.amplitude;
  int period = period_;
  for (int k = 0; k < f.octaves; ++k, amplitude *= f.gain, period *= 2) {
    const double x = s * period, y = t * period;
    const int i = std::min(period - 1, int(x)), j = std::min(period - 1, int(y));
    const double u = x - i, v = y - j;
    const Fade fu = fade(u), fv = fade(v);
    double n = 0.0, nu = 0.0, nv = 0.0, nuu = 0.0, nuv = 0.0, nvv = 0.0;
    for (int cy = 0; cy <= 1; ++cy)
      for (int cx = 0; cx <= 1; ++cx) {
        const glm::dvec2 g = lattice_gradient(f.seed, k, (i + cx) % period, (j + cy) % period);
        const double l = g.x * (u - cx) + g.y * (v - cy);
        // Corner weight A(u) B(v): A = fade(u) for the right corners, 1 - fade(u) for the left.
        const double sa = cx ? 1.0 : -1.0, sb = cy ? 1.0 : -1.0;
        const double a = cx ? fu.f : 1.0 - fu.f, a1 = sa * fu.d1, a2 = sa * fu.d2;
        const double b = cy ? fv.f : 1.0 - fv.f, b1 = sb * fv.d1, b2 = sb * fv.d2;
        const double w = a * b, wu = a1 * b, wv = a * b1;
        n += w * l;
        nu += wu * l + w * g.x;
        nv += wv * l + w * g.y;
        nuu += a2 * b * l + 2.0 * wu * g.x;
        nuv += a1 * b1 * l + wu * g.y + wv * g.x;
        nvv += a * b2 * l + 2.0 * wv * g.y;
      }
    const double p = period, c1 = amplitude * p, c2 = amplitude * p * p;
    out.h += amplitude * n;
    out.hs += c1 * nu;
    out.ht += c1 * nv;
    out.hss += c2 * nuu;
    out.hst += c2 * nuv;
    out.htt += c2 * nvv;
  }
  return out;
}

NormalSample NormalMap::image_sample(double s, double t) const {
  const NormalImage& image = std::get<NormalImage>(source_);
  const int w = image.width, h = image.height;
  const double x = s * w - 0.5, y = (1.0 - t) * h - 0.5;
  const double x0 = std::floor(x), y0 = std::floor(y);
  double wx[4], dx[4], wy[4], dy[4];
  bspline(x - x0, wx, dx);
  bspline(y - y0, wy, dy);
  glm::dvec3 m(0.0), mx(0.0), my(0.0);
  for (int b = 0; b < 4; ++b) {
    const int row = wrap((long long)y0 - 1 + b, h);
    glm::dvec3 r(0.0), rx(0.0);
    for (int a = 0; a < 4; ++a) {
      const glm::dvec3 n(image.normals[std::size_t(row) * std::size_t(w) +
                                       std::size_t(wrap((long long)x0 - 1 + a, w))]);
      r += wx[a] * n;
      rx += dx[a] * n;
    }
    m += wy[b] * r;
    mx += wy[b] * rx;
    my += dy[b] * r;
  }
  // x = s w - 1/2, y = (1 - t) h - 1/2.
  return {m, double(w) * mx, -double(h) * my};
}

NormalSample NormalMap::sample(glm::dvec2 st) const {
  const double s = fract(st.x * repeat_.x), t = fract(st.y * repeat_.y);
  NormalSample out;
  if (std::holds_alternative<NormalImage>(source_)) {
    out = image_sample(s, t);
  } else {
    const Height h = std::holds_alternative<GaussianBumps>(source_) ? gaussian_height(s, t)
                                                                    : fractal_height(s, t);
    out.m = {-h.hs, -h.ht, 1.0};
    out.dm_ds = {-h.hss, -h.hst, 0.0};
    out.dm_dt = {-h.hst, -h.htt, 0.0};
  }
  out.dm_ds *= repeat_.x;
  out.dm_dt *= repeat_.y;
  return out;
}

std::string NormalMap::describe() const {
  std::string text;
  if (const auto* g = std::get_if<GaussianBumps>(&source_)) {
    text = strf("gaussian normal map (%d bumps, amplitude %g, scale %g, seed %llu", g->count,
                g->amplitude, g->scale, (unsigned long long)g->seed);
  } else if (const auto* f = std::get_if<FractalNoise>(&source_)) {
    text = strf(
        "fractal normal map (%d octaves, amplitude %g, %d cells per tile, gain %g, seed "
        "%llu",
        f->octaves, f->amplitude, period_, f->gain, (unsigned long long)f->seed);
  } else {
    const NormalImage& image = std::get<NormalImage>(source_);
    text = strf("image normal map (%d x %d", image.width, image.height);
  }
  if (repeat_ != glm::dvec2(1.0)) text += strf(", repeat %g x %g", repeat_.x, repeat_.y);
  return text + ")";
}

bool map_normal(const NormalMap& map, const TangentFrame& frame, glm::dvec3 n[3]) {
  D3 nn;
  if (!normalized({frame.normal[0], frame.normal[1], frame.normal[2]}, nn)) return false;
  const D3 t{frame.tangent[0], frame.tangent[1], frame.tangent[2]};
  // T - (T . N) N, then unit.
  const double c = glm::dot(t.v, nn.v);
  const double ca = glm::dot(t.da, nn.v) + glm::dot(t.v, nn.da);
  const double cb = glm::dot(t.db, nn.v) + glm::dot(t.v, nn.db);
  D3 tt;
  if (!normalized(t - scaled(c, ca, cb, nn), tt)) return false;
  D3 bb = cross(nn, tt);
  if (frame.handedness < 0.0) bb = {-bb.v, -bb.da, -bb.db};
  const NormalSample m = map.sample(frame.st[0]);
  // dm/da = dm/ds ds/da + dm/dt dt/da (and b).
  const glm::dvec3 ma = m.dm_ds * frame.st[1].x + m.dm_dt * frame.st[1].y;
  const glm::dvec3 mb = m.dm_ds * frame.st[2].x + m.dm_dt * frame.st[2].y;
  const D3 big =
      scaled(m.m.x, ma.x, mb.x, tt) + scaled(m.m.y, ma.y, mb.y, bb) + scaled(m.m.z, ma.z, mb.z, nn);
  D3 out;
  if (!normalized(big, out)) return false;
  n[0] = out.v;
  n[1] = out.da;
  n[2] = out.db;
  return true;
}

}  // namespace speclink
