#pragma once
// The one random generator of rebarcell: a seeded xoshiro256** engine (Blackman & Vigna 2018),
// seeded through SplitMix64, with our own uniform, integer, normal, gamma, beta and triangular
// draws computed from the raw 64-bit output. Nothing here uses std:: distributions, so a seed
// gives the same numbers with every standard library (the transcendental functions used are
// std::log and std::sqrt only; sqrt is exact in IEEE 754).

#include <cstdint>

namespace rebarcell::geometry {

// A deterministic pseudo-random generator. Value type: copying it copies its state, so a copy
// replays the same sequence. Not thread-safe: give each thread (each bar) its own generator,
// made with Fork(). Build one from the request's seed and pass it down by reference.
class RandomGenerator {
 public:
  // Seeds the engine from `seed` through SplitMix64 (any seed, including 0, is fine).
  explicit RandomGenerator(std::uint64_t seed);

  // A generator for sub-stream `stream` (e.g. a bar's index). It depends only on the seed this
  // generator was built from (and the forks that led to it), not on how many numbers were drawn
  // from it: Fork(k) is the same generator whenever and on whichever thread it is called.
  // Different streams give statistically independent sequences.
  RandomGenerator Fork(std::uint64_t stream) const;

  // The raw next 64 bits of xoshiro256**.
  std::uint64_t NextU64();
  // Uniform in [0, 1) with 53 random bits.
  double Uniform01();
  // Uniform in [a, b) (a + (b - a) * Uniform01()); a == b gives a.
  double Uniform(double a, double b);
  // Uniform integer in [lo, hi], both inclusive, without modulo bias. Requires lo <= hi
  // (otherwise throws std::invalid_argument).
  std::int64_t UniformInt(std::int64_t lo, std::int64_t hi);
  // Standard normal N(0, 1) by the Marsaglia polar method (the spare value is kept).
  double Normal();
  // Gamma(shape, 1) by Marsaglia & Tsang (2000); shape < 1 via Gamma(shape + 1) * U^(1/shape).
  // Requires shape > 0 (otherwise throws std::invalid_argument).
  double Gamma(double shape);
  // Beta(alpha, beta) as X / (X + Y) with X ~ Gamma(alpha), Y ~ Gamma(beta); in [0, 1].
  double Beta(double alpha, double beta);
  // Triangular distribution on [lo, hi] with mode `mode` (lo <= mode <= hi), by inverting its
  // CDF. lo == hi gives lo. Throws std::invalid_argument when the order is wrong.
  double Triangular(double lo, double hi, double mode);

  // The seed key this generator was built from (for failure messages: with Fork paths, the
  // key reproduces the generator through RandomGenerator::FromKey).
  std::uint64_t key() const { return key_; }
  // Rebuilds the generator with key `key` in its initial state (a fork's key, as key() reports).
  static RandomGenerator FromKey(std::uint64_t key);

 private:
  struct FromKeyTag {};
  RandomGenerator(std::uint64_t key, FromKeyTag);

  std::uint64_t key_;
  std::uint64_t s_[4];
  bool has_spare_normal_ = false;
  double spare_normal_ = 0.0;
};

}  // namespace rebarcell::geometry
