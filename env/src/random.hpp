// Draws from std::mt19937_64 with conversions of our own: the standard distributions are
// implementation-defined, and maps must be the same with every standard library.
#pragma once

#include <cstdint>
#include <limits>
#include <random>

namespace fmea::env::internal {

inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Uniform in [0, 1).
inline double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// Uniform in [0, n), n >= 1, without modulo bias.
inline int uniform_int(std::mt19937_64& rng, int n) {
  const auto un = static_cast<std::uint64_t>(n);
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() -
                              std::numeric_limits<std::uint64_t>::max() % un;
  std::uint64_t x = rng();
  while (x >= limit) x = rng();
  return static_cast<int>(x % un);
}

}  // namespace fmea::env::internal
