#include "speclink/render/sampler.h"

#include <cmath>

#include "speclink/core/rng.h"

namespace speclink {
namespace {

// A hash of (i, p) to [0, 1) (Kensler's randfloat, with 32 bits in a double).
double rand_unit(std::uint32_t i, std::uint32_t p) {
  i ^= p;
  i ^= i >> 17;
  i ^= i >> 10;
  i *= 0xb36534e5u;
  i ^= i >> 12;
  i ^= i >> 21;
  i *= 0x93fc4795u;
  i ^= 0xdf6e307fu;
  i ^= i >> 17;
  i *= 1u | p >> 18;
  return double(i) * 0x1p-32;
}

}  // namespace

std::uint32_t permute(std::uint32_t i, std::uint32_t l, std::uint32_t p) {
  if (l <= 1) return 0;
  std::uint32_t w = l - 1;
  w |= w >> 1;
  w |= w >> 2;
  w |= w >> 4;
  w |= w >> 8;
  w |= w >> 16;
  // A bijection of [0, w] (w + 1 a power of two), walked until it lands in [0, l): at most
  // about 2 steps on average, since l > (w + 1) / 2.
  do {
    i ^= p;
    i *= 0xe170893du;
    i ^= p >> 16;
    i ^= (i & w) >> 4;
    i ^= p >> 8;
    i *= 0x0929eb3fu;
    i ^= p >> 23;
    i ^= (i & w) >> 1;
    i *= 1u | p >> 27;
    i *= 0x6935fa69u;
    i ^= (i & w) >> 11;
    i *= 0x74dcb303u;
    i ^= (i & w) >> 2;
    i *= 0x9e501cc3u;
    i ^= (i & w) >> 2;
    i *= 0xc860a3dfu;
    i &= w;
    i ^= i >> 5;
  } while (i >= l);
  return (i + p) % l;
}

glm::dvec2 cmj(std::uint32_t s, std::uint32_t n, std::uint32_t p) {
  if (n <= 1) return {rand_unit(0, p * 0x967a889bu), rand_unit(0, p * 0x368cc8b7u)};
  const auto m = std::uint32_t(std::sqrt(double(n)));
  const std::uint32_t rows = (n + m - 1) / m;
  s = permute(s, n, p * 0x51633e2du);
  const std::uint32_t sx = permute(s % m, m, p * 0x68bc21ebu);
  const std::uint32_t sy = permute(s / m, rows, p * 0x02e5be93u);
  const double jx = rand_unit(s, p * 0x967a889bu), jy = rand_unit(s, p * 0x368cc8b7u);
  return {(double(sx) + (double(sy) + jx) / double(rows)) / double(m),
          (double(s) + jy) / double(n)};
}

glm::dvec2 PixelSample::point(std::uint32_t dim) const {
  const auto pattern = std::uint32_t(Rng::mix(pixel_seed, dim) >> 32);
  return cmj(index, count, pattern);
}

}  // namespace speclink
