#pragma once
// A small, fast, fully serialisable random generator: xoshiro256** (Blackman &
// Vigna, https://prng.di.unimi.it/) seeded by splitmix64. std::mt19937 with
// std::normal_distribution is neither portable across standard libraries nor
// cheap to save, and every env and the trainer need both properties.
#include <array>
#include <cmath>
#include <cstdint>

namespace exac {

class Rng {
 public:
  struct State {
    std::array<uint64_t, 4> s{};
    bool has_spare = false;  // Marsaglia polar method yields normals in pairs
    double spare = 0.0;
  };

  explicit Rng(uint64_t seed = 0) { seed_with(seed); }

  void seed_with(uint64_t seed) {
    uint64_t z = seed;
    for (auto& word : state_.s) word = splitmix64(z);
    state_.has_spare = false;
    state_.spare = 0.0;
  }

  uint64_t next_u64() {
    auto& s = state_.s;
    const uint64_t result = rotl(s[1] * 5, 7) * 9;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
  }

  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  // Uniform integer in [0, n), n > 0, unbiased: draws below 2^64 mod n,
  // the incomplete last block of n values, are rejected.
  uint64_t below(uint64_t n) {
    const uint64_t threshold = (0 - n) % n;
    for (;;)
      if (const uint64_t r = next_u64(); r >= threshold) return r % n;
  }

  // Standard normal by the Marsaglia polar method.
  double normal() {
    if (state_.has_spare) {
      state_.has_spare = false;
      return state_.spare;
    }
    double u, v, s;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double m = std::sqrt(-2.0 * std::log(s) / s);
    state_.spare = v * m;
    state_.has_spare = true;
    return u * m;
  }

  const State& state() const { return state_; }
  void set_state(const State& st) { state_ = st; }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static uint64_t splitmix64(uint64_t& z) {
    uint64_t r = (z += 0x9e3779b97f4a7c15ULL);
    r = (r ^ (r >> 30)) * 0xbf58476d1ce4e5b9ULL;
    r = (r ^ (r >> 27)) * 0x94d049bb133111ebULL;
    return r ^ (r >> 31);
  }
  State state_;
};

}  // namespace exac
