#pragma once
// The cell simulator's random numbers: SplitMix64 from a seed, uniforms made from its raw bits
// (no std:: distributions, so that the same seed gives the same faults and the same backoff
// sequence with any standard library).

#include <cstdint>

namespace rebarcell::cell {

// SplitMix64. Not thread-safe: one generator per user, passed down.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1) from the top 53 bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

 private:
  std::uint64_t state_;
};

// A uniform in [0, 1) that depends only on (seed, a, b): the same tie fails (or not) on every
// run and after every restart, however many other draws happened in between. Thread-safe.
inline double HashUniform(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  SplitMix64 g(seed ^ (a * 0xD1B54A32D192ED03ull) ^ (b * 0x8CB92BA72F3D8DD7ull));
  g.Next();
  return g.Uniform();
}

}  // namespace rebarcell::cell
