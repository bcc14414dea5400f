// A small, portable pseudo-random generator (xoshiro256**, seeded through splitmix64), so that a
// seed gives the same runs with any compiler or standard library. Not for cryptography.
#ifndef ASTROCONV_CORE_BASE_RANDOM_H_
#define ASTROCONV_CORE_BASE_RANDOM_H_

#include <cstdint>

namespace astroconv {

inline std::uint64_t SplitMix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed) {
    for (auto& s : s_) s = SplitMix64(seed);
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

  // Uniform in [0, 1), 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n), n > 0 (Lemire's multiply-shift; bias below 2^-64 * n).
  std::uint64_t Below(std::uint64_t n) {
    return static_cast<std::uint64_t>((static_cast<unsigned __int128>(Next()) * n) >> 64);
  }

 private:
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

// The seed of run `run_index` of a job seeded with `seed`: runs are independent of each other
// and of the order and thread they are computed in.
inline std::uint64_t RunSeed(std::uint64_t seed, std::uint64_t run_index) {
  std::uint64_t s = seed * 0xD1B54A32D192ED03ULL + run_index;
  SplitMix64(s);
  return SplitMix64(s);
}

}  // namespace astroconv

#endif  // ASTROCONV_CORE_BASE_RANDOM_H_
