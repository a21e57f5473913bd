// A small, fast, seedable generator (SplitMix64 stepping, Steele et al. 2014) for seeding
// connections and Monte Carlo estimates: deterministic for a seed on every platform, one state
// word, so each task or thread can own one cheaply (seed it with mix(seed, index)).
#pragma once

#include <cstdint>

namespace speclink {

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0x853c49e6748fea9bULL) : state_(seed) {}

  std::uint64_t next_u64() {
    std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return double(next_u64() >> 11) * 0x1.0p-53; }
  // Uniform integer in [0, n), n > 0 (Lemire's multiply-shift; bias below 2^-32 for n < 2^32).
  std::uint32_t below(std::uint32_t n) {
    return std::uint32_t((std::uint64_t(std::uint32_t(next_u64() >> 32)) * n) >> 32);
  }

  // A seed for stream `index` derived from `seed`, decorrelated from neighbouring indices.
  static std::uint64_t mix(std::uint64_t seed, std::uint64_t index) {
    Rng r(seed ^ (index * 0xd1b54a32d192ed03ULL));
    return r.next_u64();
  }

 private:
  std::uint64_t state_;
};

}  // namespace speclink
