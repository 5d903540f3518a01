#include "core/model/crossings.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <tuple>

#include <gtest/gtest.h>

#include "core/model/rebar.h"

namespace rebarcell::model {
namespace {

using Eigen::Vector3d;

Rebar Bar(std::int64_t id, double d, std::vector<Vector3d> v, double r = 0.0) {
  Rebar b;
  b.id = RebarId(id);
  b.mark = "X-" + std::to_string(id);
  b.diameter_m = d;
  b.centerline_Rebar.vertices = std::move(v);
  b.centerline_Rebar.bend_radius_m.assign(b.centerline_Rebar.vertices.size(), r);
  return b;
}

TEST(CrossingsTest, TwoPerpendicularBarsAtTheGap) {
  Cage cage;
  cage.bars.push_back(Bar(0, 0.010, {{0, 0.5, 0.035}, {2, 0.5, 0.035}}));
  cage.bars.push_back(Bar(1, 0.008, {{0.7, 0, 0.049}, {0.7, 1, 0.049}}));
  const auto c = FindCrossings(cage);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].bar_a, RebarId(0));
  EXPECT_EQ(c[0].bar_b, RebarId(1));
  EXPECT_LE((c[0].p_Cage - Vector3d(0.7, 0.5, 0.042)).norm(), 1e-12);
  EXPECT_NEAR(c[0].s_a_m, 0.7, 1e-12);
  EXPECT_NEAR(c[0].s_b_m, 0.5, 1e-12);
  EXPECT_NEAR(c[0].distance_m, 0.014, 1e-12);
  EXPECT_NEAR(c[0].clearance_m, 0.005, 1e-12);
  EXPECT_LE((c[0].dir_a_Cage - Vector3d::UnitX()).norm(), 1e-12);
  EXPECT_LE((c[0].dir_b_Cage - Vector3d::UnitY()).norm(), 1e-12);
  // Beyond the tolerance: none. Overlapping: found, negative clearance.
  cage.bars[1].centerline_Rebar.vertices = {{0.7, 0, 0.0555}, {0.7, 1, 0.0555}};
  EXPECT_TRUE(FindCrossings(cage).empty());
  CrossingOptions wide;
  wide.gap_tolerance_m = 0.02;
  EXPECT_EQ(FindCrossings(cage, wide).size(), 1u);
  cage.bars[1].centerline_Rebar.vertices = {{0.7, 0, 0.040}, {0.7, 1, 0.040}};
  const auto o = FindCrossings(cage);
  ASSERT_EQ(o.size(), 1u);
  EXPECT_LT(o[0].clearance_m, 0.0);
}

TEST(CrossingsTest, UBarCrossingABarWithBothLegsGivesTwoCrossings) {
  Cage cage;
  cage.bars.push_back(Bar(0, 0.008, {{0.3, 0, 0}, {0, 0, 0}, {0, 0, 0.43}, {0.3, 0, 0.43}}, 0.02));
  // Straight bar along z... no: along y, crossing both legs beside the web plane.
  cage.bars.push_back(Bar(1, 0.008, {{0.2, -0.5, 0.013}, {0.2, 0.5, 0.013}}));
  cage.bars.push_back(Bar(2, 0.008, {{0.2, -0.5, 0.417}, {0.2, 0.5, 0.417}}));
  // A vertical bar passing both legs: one bar, two crossings with the U.
  cage.bars.push_back(Bar(3, 0.008, {{0.25, 0.013, -0.2}, {0.25, 0.013, 0.7}}));
  const auto c = FindCrossings(cage);
  int u_with_3 = 0;
  for (const auto& x : c) u_with_3 += x.bar_a == RebarId(0) && x.bar_b == RebarId(3);
  EXPECT_EQ(u_with_3, 2);
  EXPECT_EQ(c.size(), 4u);  // U x 1, U x 2, U x 3 twice
  // Sorted by (bar_a, bar_b, s_a).
  EXPECT_TRUE(std::is_sorted(c.begin(), c.end(), [](const Crossing& x, const Crossing& y) {
    return std::tie(x.bar_a, x.bar_b, x.s_a_m) < std::tie(y.bar_a, y.bar_b, y.s_a_m);
  }));
}

TEST(CrossingsTest, ParallelLapIsOneCrossingAtItsMiddle) {
  Cage cage;
  cage.bars.push_back(Bar(0, 0.010, {{0, 0, 0}, {2, 0, 0}}));
  cage.bars.push_back(Bar(1, 0.008, {{1.5, 0.014, 0}, {3, 0.014, 0}}));
  const auto c = FindCrossings(cage);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_NEAR(c[0].p_Cage.x(), 1.75, 1e-12);
  EXPECT_NEAR(c[0].clearance_m, 0.005, 1e-12);
}

TEST(CrossingsTest, ClosedHoopSeamIsNotASecondCrossing) {
  // A square hoop whose start and end meet right at a bar.
  Cage cage;
  cage.bars.push_back(Bar(0, 0.006, {{0, 0.1, 0}, {0, 0.2, 0}, {0, 0.2, 0.2}, {0, 0, 0.2}, {0, 0, 0}, {0, 0.1, 0}}, 0.015));
  cage.bars.push_back(Bar(1, 0.010, {{-1, 0.1, 0.0135}, {1, 0.1, 0.0135}}));
  const auto c = FindCrossings(cage);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(FindCrossingsBruteForce(cage).size(), 1u);
}

TEST(CrossingsTest, IdsNeedNotBeIndicesAndResultIsSortedById) {
  Cage cage;
  cage.bars.push_back(Bar(7, 0.010, {{0, 0.5, 0}, {2, 0.5, 0}}));
  cage.bars.push_back(Bar(3, 0.008, {{0.7, 0, 0.014}, {0.7, 1, 0.014}}));
  cage.bars.push_back(Bar(5, 0.008, {{1.2, 0, 0.014}, {1.2, 1, 0.014}}));
  const auto c = FindCrossings(cage);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].bar_a, RebarId(3));
  EXPECT_EQ(c[0].bar_b, RebarId(7));
  EXPECT_NEAR(c[0].s_a_m, 0.5, 1e-12);
  EXPECT_EQ(c[1].bar_a, RebarId(5));
  EXPECT_EQ(c[1].bar_b, RebarId(7));
}

TEST(CrossingsTest, BadToleranceIsRejectedAndEmptyCagesAreFine) {
  Cage cage;
  EXPECT_TRUE(FindCrossings(cage).empty());
  cage.bars.push_back(Bar(0, 0.010, {{0, 0, 0}, {1, 0, 0}}));
  EXPECT_TRUE(FindCrossings(cage).empty());
  CrossingOptions bad;
  bad.gap_tolerance_m = -1;
  EXPECT_THROW(FindCrossings(cage, bad), std::invalid_argument);
  bad.gap_tolerance_m = std::nan("");
  EXPECT_THROW(FindCrossingsBruteForce(cage, bad), std::invalid_argument);
}

// Random bent bars in a small box, many of them near each other: the grid finds exactly what
// the all-pairs search finds.
TEST(CrossingsTest, MatchesBruteForceOnRandomCages) {
  const std::uint64_t seed = 4242;
  std::mt19937_64 engine(seed);
  auto u = [&](double lo, double hi) {
    return lo + (hi - lo) * (static_cast<double>(engine() >> 11) * 0x1.0p-53);
  };
  for (int trial = 0; trial < 40; ++trial) {
    Cage cage;
    const int n = 5 + trial;
    for (int i = 0; i < n; ++i) {
      std::vector<Vector3d> v;
      const int m = 2 + static_cast<int>(u(0, 4));
      for (int k = 0; k < m; ++k) v.push_back({u(0, 0.6), u(0, 0.6), u(0, 0.3)});
      Rebar b = Bar(i, u(0.006, 0.016), v, u(0, 0.05));
      b.X_CageRebar = geometry::RigidTransform::FromFixedAxisAngles(u(-1, 1), u(-1, 1), u(-1, 1),
                                                                    {u(-0.1, 0.1), u(-0.1, 0.1), 0});
      cage.bars.push_back(b);
    }
    CrossingOptions o;
    o.gap_tolerance_m = u(0.0, 0.03);
    const auto fast = FindCrossings(cage, o);
    const auto slow = FindCrossingsBruteForce(cage, o);
    ASSERT_EQ(fast.size(), slow.size()) << "seed " << seed << " trial " << trial;
    for (std::size_t k = 0; k < fast.size(); ++k) {
      EXPECT_EQ(fast[k].bar_a, slow[k].bar_a);
      EXPECT_EQ(fast[k].bar_b, slow[k].bar_b);
      EXPECT_EQ(fast[k].p_Cage, slow[k].p_Cage);
      EXPECT_EQ(fast[k].distance_m, slow[k].distance_m);
      EXPECT_LE(fast[k].clearance_m, o.gap_tolerance_m + 1e-12);
    }
  }
}

}  // namespace
}  // namespace rebarcell::model
