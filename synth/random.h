// Counter-based random numbers for the generator: every draw is a pure function of
// (seed, stream, index), so results do not depend on thread count or evaluation order.
// Mixing: SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number
// generators", OOPSLA 2014); normals by Box-Muller.
#pragma once

#include <cmath>
#include <cstdint>

namespace dvio::synth {

inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

inline uint64_t HashCounter(uint64_t seed, uint64_t stream, uint64_t index) {
  return SplitMix64(SplitMix64(SplitMix64(seed) ^ stream) ^ index);
}

// Uniform in (0, 1), never exactly 0 or 1.
inline double UniformFromBits(uint64_t bits) {
  return (static_cast<double>(bits >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

inline double Uniform(uint64_t seed, uint64_t stream, uint64_t index) {
  return UniformFromBits(HashCounter(seed, stream, index));
}

// Standard normal draw number `index` of `stream`.
inline double Gaussian(uint64_t seed, uint64_t stream, uint64_t index) {
  const uint64_t h = HashCounter(seed, stream, index);
  const double u1 = UniformFromBits(h);
  const double u2 = UniformFromBits(SplitMix64(h));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

}  // namespace dvio::synth
