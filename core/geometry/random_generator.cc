#include "core/geometry/random_generator.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace rebarcell::geometry {
namespace {

std::uint64_t SplitMix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

RandomGenerator::RandomGenerator(std::uint64_t seed) : RandomGenerator(seed, FromKeyTag{}) {}

RandomGenerator::RandomGenerator(std::uint64_t key, FromKeyTag) : key_(key) {
  std::uint64_t x = key;
  for (auto& s : s_) s = SplitMix64(x);
  // xoshiro's state must not be all zero; SplitMix64 outputs of consecutive counters never are
  // all zero together, but keep the guard explicit.
  if ((s_[0] | s_[1] | s_[2] | s_[3]) == 0) s_[0] = 1;
}

RandomGenerator RandomGenerator::FromKey(std::uint64_t key) {
  return RandomGenerator(key, FromKeyTag{});
}

RandomGenerator RandomGenerator::Fork(std::uint64_t stream) const {
  // Child key = a hash of (parent key, stream): two rounds of SplitMix64 mixing so that nearby
  // streams and nearby keys give unrelated children.
  std::uint64_t x = key_ ^ 0xD1B54A32D192ED03ULL;
  const std::uint64_t a = SplitMix64(x);
  std::uint64_t y = a ^ (stream * 0xA24BAED4963EE407ULL + 0x9FB21C651E98DF25ULL);
  const std::uint64_t child = SplitMix64(y);
  return RandomGenerator(child, FromKeyTag{});
}

std::uint64_t RandomGenerator::NextU64() {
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

double RandomGenerator::Uniform01() {
  return static_cast<double>(NextU64() >> 11) * 0x1.0p-53;
}

double RandomGenerator::Uniform(double a, double b) { return a + (b - a) * Uniform01(); }

std::int64_t RandomGenerator::UniformInt(std::int64_t lo, std::int64_t hi) {
  if (lo > hi) {
    throw std::invalid_argument("UniformInt: lo " + std::to_string(lo) + " > hi " +
                                std::to_string(hi));
  }
  const std::uint64_t range = static_cast<std::uint64_t>(hi) - static_cast<std::uint64_t>(lo);
  if (range == std::numeric_limits<std::uint64_t>::max()) {
    return static_cast<std::int64_t>(NextU64());
  }
  const std::uint64_t n = range + 1;
  // Reject the top partial block so that every residue is equally likely.
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() -
                              (std::numeric_limits<std::uint64_t>::max() % n + 1) % n;
  std::uint64_t x;
  do {
    x = NextU64();
  } while (x > limit);
  return static_cast<std::int64_t>(static_cast<std::uint64_t>(lo) + x % n);
}

double RandomGenerator::Normal() {
  if (has_spare_normal_) {
    has_spare_normal_ = false;
    return spare_normal_;
  }
  double u, v, s;
  do {
    u = 2.0 * Uniform01() - 1.0;
    v = 2.0 * Uniform01() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double f = std::sqrt(-2.0 * std::log(s) / s);
  spare_normal_ = v * f;
  has_spare_normal_ = true;
  return u * f;
}

double RandomGenerator::Gamma(double shape) {
  if (!(shape > 0.0) || !std::isfinite(shape)) {
    throw std::invalid_argument("Gamma: shape must be > 0, got " + std::to_string(shape));
  }
  if (shape < 1.0) {
    // Gamma(a) = Gamma(a + 1) * U^(1/a), written with exp/log only.
    const double g = Gamma(shape + 1.0);
    double u;
    do {
      u = Uniform01();
    } while (u == 0.0);
    return g * std::exp(std::log(u) / shape);
  }
  // Marsaglia & Tsang, "A simple method for generating gamma variables", ACM TOMS 26(3), 2000.
  const double d = shape - 1.0 / 3.0;
  const double c = 1.0 / std::sqrt(9.0 * d);
  for (;;) {
    double x, v;
    do {
      x = Normal();
      v = 1.0 + c * x;
    } while (v <= 0.0);
    v = v * v * v;
    const double u = Uniform01();
    const double x2 = x * x;
    if (u < 1.0 - 0.0331 * x2 * x2) return d * v;
    if (u > 0.0 && std::log(u) < 0.5 * x2 + d * (1.0 - v + std::log(v))) return d * v;
  }
}

double RandomGenerator::Beta(double alpha, double beta) {
  const double x = Gamma(alpha);
  const double y = Gamma(beta);
  const double s = x + y;
  if (s == 0.0) return 0.5;  // both underflowed (only for tiny shapes)
  return x / s;
}

double RandomGenerator::Triangular(double lo, double hi, double mode) {
  if (!(lo <= mode && mode <= hi)) {
    throw std::invalid_argument("Triangular: need lo <= mode <= hi, got " + std::to_string(lo) +
                                ", " + std::to_string(mode) + ", " + std::to_string(hi));
  }
  const double width = hi - lo;
  if (width == 0.0) return lo;
  const double u = Uniform01();
  const double f_mode = (mode - lo) / width;
  if (u < f_mode) return lo + std::sqrt(u * width * (mode - lo));
  return hi - std::sqrt((1.0 - u) * width * (hi - mode));
}

}  // namespace rebarcell::geometry
