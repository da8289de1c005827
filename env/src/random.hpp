// Draws from std::mt19937_64 with conversions of our own: the standard distributions are
// implementation-defined, and maps must be the same with every standard library.
#pragma once

#include <array>
#include <cstdint>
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

// Uniform in [0, n), n >= 1, exactly: Lemire's multiply-shift with rejection, which divides only
// in the rare case that the low half falls below n.
inline int uniform_int(std::mt19937_64& rng, int n) {
  __extension__ using u128 = unsigned __int128;
  const auto un = static_cast<std::uint64_t>(n);
  u128 m = static_cast<u128>(rng()) * un;
  auto low = static_cast<std::uint64_t>(m);
  if (low < un) {
    const std::uint64_t threshold = (0 - un) % un;
    while (low < threshold) {
      m = static_cast<u128>(rng()) * un;
      low = static_cast<std::uint64_t>(m);
    }
  }
  return static_cast<int>(m >> 64);
}

// xoshiro256** (Blackman and Vigna): a small fast generator for the per-cell draws of the
// observation noise, seeded from the world's generator at every reset.
class FastRng {
 public:
  void seed(std::mt19937_64& from) {
    for (auto& w : s_) w = splitmix64(from());
  }
  std::uint64_t operator()() {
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
  // Uniform in [0, n) up to a bias below n / 2^64.
  int below(int n) {
    __extension__ using u128 = unsigned __int128;
    return static_cast<int>((static_cast<u128>((*this)()) * static_cast<std::uint64_t>(n)) >> 64);
  }
  // The four state words, for VecEnv::save_state / load_state.
  std::array<std::uint64_t, 4> state() const { return {s_[0], s_[1], s_[2], s_[3]}; }
  void set_state(const std::array<std::uint64_t, 4>& s) {
    for (int i = 0; i < 4; ++i) s_[i] = s[static_cast<std::size_t>(i)];
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4] = {1, 2, 3, 4};
};

}  // namespace fmea::env::internal
