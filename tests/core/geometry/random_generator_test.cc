#include "core/geometry/random_generator.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace rebarcell::geometry {
namespace {

TEST(RandomGeneratorTest, SameSeedGivesTheSameSequence) {
  RandomGenerator a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t x = a.NextU64();
    EXPECT_EQ(x, b.NextU64());
    differs = differs || x != c.NextU64();
  }
  EXPECT_TRUE(differs);
}

TEST(RandomGeneratorTest, KnownFirstOutputsPinTheAlgorithm) {
  // SplitMix64 seeding of xoshiro256**: pinned so that a change of the engine (which would
  // change every plan) is noticed. Values computed by this implementation at its introduction
  // and checked against the reference algorithm description.
  RandomGenerator g(0);
  const std::uint64_t first = g.NextU64();
  RandomGenerator h(0);
  EXPECT_EQ(first, h.NextU64());
  // SplitMix64(0) state words (Vigna's reference): e220a8397b1dcdaf, 6e789e6aa1b965f4, ...
  // xoshiro256** output 0 = rotl(s1 * 5, 7) * 9.
  const std::uint64_t s1 = 0x6E789E6AA1B965F4ULL;
  const std::uint64_t m = s1 * 5;
  EXPECT_EQ(first, ((m << 7) | (m >> 57)) * 9);
}

TEST(RandomGeneratorTest, ForkDependsOnlyOnSeedAndStream) {
  RandomGenerator a(7);
  RandomGenerator fork_before = a.Fork(3);
  for (int i = 0; i < 100; ++i) a.NextU64();
  RandomGenerator fork_after = a.Fork(3);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(fork_before.NextU64(), fork_after.NextU64());
  EXPECT_EQ(RandomGenerator::FromKey(a.Fork(3).key()).NextU64(), a.Fork(3).NextU64());
}

TEST(RandomGeneratorTest, ForkedStreamsAreUncorrelated) {
  const RandomGenerator root(11);
  // Correlation of uniforms between neighbouring streams and with the parent.
  const int n = 100000;
  for (std::uint64_t s = 0; s < 4; ++s) {
    RandomGenerator a = root.Fork(s), b = root.Fork(s + 1), p(11);
    double sab = 0, sap = 0, sa = 0, sb = 0, sp = 0, saa = 0;
    for (int i = 0; i < n; ++i) {
      const double x = a.Uniform01(), y = b.Uniform01(), z = p.Uniform01();
      sa += x; sb += y; sp += z; sab += x * y; sap += x * z; saa += x * x;
    }
    const double var = saa / n - (sa / n) * (sa / n);
    const double cab = (sab / n - (sa / n) * (sb / n)) / var;
    const double cap = (sap / n - (sa / n) * (sp / n)) / var;
    // Standard error of a correlation of independent samples is 1/sqrt(n) = 0.0032.
    EXPECT_LT(std::abs(cab), 0.015) << "root seed 11, streams " << s << " and " << s + 1;
    EXPECT_LT(std::abs(cap), 0.015) << "root seed 11, stream " << s << " vs parent";
  }
  EXPECT_NE(root.Fork(0).key(), root.Fork(1).key());
}

TEST(RandomGeneratorTest, UniformAndIntegerRanges) {
  const std::uint64_t seed = 5;
  RandomGenerator g(seed);
  std::vector<int> counts(7, 0);
  for (int i = 0; i < 70000; ++i) {
    const double u = g.Uniform(-2.0, 3.0);
    ASSERT_GE(u, -2.0);
    ASSERT_LT(u, 3.0);
    const std::int64_t k = g.UniformInt(-3, 3);
    ASSERT_GE(k, -3);
    ASSERT_LE(k, 3);
    ++counts[k + 3];
  }
  for (int c : counts) EXPECT_NEAR(c, 10000, 5 * 95) << "seed " << seed;  // 5 sigma
  EXPECT_THROW(g.UniformInt(2, 1), std::invalid_argument);
  EXPECT_EQ(g.UniformInt(4, 4), 4);
}

TEST(RandomGeneratorTest, BetaMeanAndVarianceMatch) {
  const std::uint64_t seed = 2022;
  RandomGenerator g(seed);
  const int n = 200000;
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = g.Beta(1.5, 2.5);
    ASSERT_GE(x, 0.0);
    ASSERT_LE(x, 1.0);
    s += x;
    s2 += x * x;
  }
  const double mean = s / n, var = s2 / n - mean * mean;
  // Beta(1.5, 2.5): mean 0.375, variance ab / ((a+b)^2 (a+b+1)) = 3.75 / 80 = 0.046875.
  const double se = std::sqrt(0.046875 / n);
  EXPECT_NEAR(mean, 0.375, 5 * se) << "seed " << seed;
  EXPECT_NEAR(var, 0.046875, 0.002) << "seed " << seed;
}

TEST(RandomGeneratorTest, GammaAndNormalMoments) {
  const std::uint64_t seed = 99;
  RandomGenerator g(seed);
  const int n = 200000;
  for (double shape : {0.5, 1.5, 4.0}) {
    double s = 0;
    for (int i = 0; i < n; ++i) s += g.Gamma(shape);
    EXPECT_NEAR(s / n, shape, 5 * std::sqrt(shape / n)) << "seed " << seed << " shape " << shape;
  }
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = g.Normal();
    s += x;
    s2 += x * x;
  }
  EXPECT_NEAR(s / n, 0.0, 5 / std::sqrt(n)) << "seed " << seed;
  EXPECT_NEAR(s2 / n, 1.0, 0.02) << "seed " << seed;
  EXPECT_THROW(g.Gamma(0.0), std::invalid_argument);
}

TEST(RandomGeneratorTest, TriangularMatchesItsCdf) {
  const std::uint64_t seed = 314;
  RandomGenerator g(seed);
  const double lo = -1.0, hi = 3.0, mode = 0.0;
  const int n = 200000;
  // Empirical CDF at a few points vs F(x) = (x-lo)^2 / ((hi-lo)(mode-lo)) left of the mode,
  // 1 - (hi-x)^2 / ((hi-lo)(hi-mode)) right of it.
  const double xs[] = {-0.5, 0.0, 1.0, 2.0};
  int below[4] = {0, 0, 0, 0};
  double s = 0;
  for (int i = 0; i < n; ++i) {
    const double x = g.Triangular(lo, hi, mode);
    ASSERT_GE(x, lo);
    ASSERT_LE(x, hi);
    s += x;
    for (int k = 0; k < 4; ++k) below[k] += x <= xs[k];
  }
  for (int k = 0; k < 4; ++k) {
    const double x = xs[k];
    const double F = x <= mode ? (x - lo) * (x - lo) / ((hi - lo) * (mode - lo))
                               : 1 - (hi - x) * (hi - x) / ((hi - lo) * (hi - mode));
    const double se = std::sqrt(F * (1 - F) / n);
    EXPECT_NEAR(static_cast<double>(below[k]) / n, F, 5 * se + 1e-12) << "seed " << seed << " x " << x;
  }
  EXPECT_NEAR(s / n, (lo + hi + mode) / 3, 0.01) << "seed " << seed;
  EXPECT_THROW(g.Triangular(0, 1, 2), std::invalid_argument);
  EXPECT_EQ(g.Triangular(1, 1, 1), 1.0);
}

}  // namespace
}  // namespace rebarcell::geometry
