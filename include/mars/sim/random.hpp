#pragma once
/// @file
/// Deterministic random numbers for the simulator: xoshiro256** seeded by splitmix64,
/// with its own uniform and Gaussian draws, so a seed gives bit-identical runs on every
/// compiler and standard library (std::normal_distribution is implementation-defined).

#include <cmath>
#include <cstdint>

namespace mars::sim {

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1) { reseed(seed); }

  void reseed(std::uint64_t seed) {
    for (auto& s : s_) {
      seed += 0x9E3779B97F4A7C15ull;  // splitmix64
      std::uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      s = z ^ (z >> 31);
    }
    hasSpare_ = false;
  }

  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  /// Uniform in [0, 1).
  double uniform() { return double(next() >> 11) * 0x1.0p-53; }
  /// Standard normal (Box-Muller, polar-free form).
  double gauss() {
    if (hasSpare_) {
      hasSpare_ = false;
      return spare_;
    }
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(6.283185307179586 * u2);
    hasSpare_ = true;
    return r * std::cos(6.283185307179586 * u2);
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4]{};
  double spare_{0};
  bool hasSpare_{false};
};

/// A child seed for stream `stream` of a trial seeded `seed` (independent sensor streams).
inline std::uint64_t substream(std::uint64_t seed, std::uint64_t stream) {
  return seed * 0x100000001B3ull + stream * 0x9E3779B97F4A7C15ull + 1;
}

}  // namespace mars::sim
