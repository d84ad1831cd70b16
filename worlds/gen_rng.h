#pragma once
/// \file
/// The generated worlds' random numbers: xoshiro256** seeded by SplitMix64
/// (Blackman and Vigna, https://prng.di.unimi.it/), integer arithmetic only, so
/// a seed gives the same sequence on every platform and compiler. Reals are
/// built from the top 53 bits; ranges by multiplication (no standard
/// distributions, whose output is implementation-defined).

#include <cstdint>

namespace wallflow::worlds {

class GenRng {
 public:
  explicit GenRng(std::uint64_t seed) {
    std::uint64_t x = seed;
    for (auto& s : s_) s = SplitMix64(x);
  }

  std::uint64_t Next() {
    const std::uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }

  /// Uniform in [0, 1), a multiple of 2^-53.
  double Uniform01() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  /// Uniform in [a, b).
  double Uniform(double a, double b) { return a + (b - a) * Uniform01(); }
  /// Uniform integer in [lo, hi] (hi >= lo, hi - lo < 2^31): the high 32 bits
  /// of a draw times the span, shifted down (Lemire's multiply, no modulo).
  int Int(int lo, int hi) {
    const auto span = static_cast<std::uint64_t>(static_cast<std::int64_t>(hi) - lo + 1);
    return lo + static_cast<int>(((Next() >> 32) * span) >> 32);
  }
  /// True with probability p.
  bool Chance(double p) { return Uniform01() < p; }

  /// SplitMix64 step (also a good integer hash: Hash(x) = SplitMix64 of a copy).
  static std::uint64_t SplitMix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  static std::uint64_t Hash(std::uint64_t x) { return SplitMix64(x); }

 private:
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

}  // namespace wallflow::worlds
