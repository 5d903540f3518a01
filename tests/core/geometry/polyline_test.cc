#include "core/geometry/polyline.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include <gtest/gtest.h>

#include "tests/core/geometry/test_random.h"

namespace rebarcell::geometry {
namespace {

using testing::TestRandom;
constexpr double kPi = std::numbers::pi;

// A single bend of turn angle `phi` and radius r in the xy plane at the origin: first leg along
// +x ending at the vertex, second leg leaving at angle phi. Returns the line and the true arc
// centre.
struct OneBend {
  BentPolyline line;
  Eigen::Vector3d centre;
  Eigen::Vector3d t0, t1;  // tangent points
};
OneBend MakeBend(double phi, double r, double leg) {
  OneBend b;
  const Eigen::Vector3d v0(-leg, 0, 0), v1(0, 0, 0), v2(leg * std::cos(phi), leg * std::sin(phi), 0);
  b.line.vertices = {v0, v1, v2};
  b.line.bend_radius_m = {0, r, 0};
  const double t = r * std::tan(phi / 2);
  b.t0 = Eigen::Vector3d(-t, 0, 0);
  b.t1 = t * Eigen::Vector3d(std::cos(phi), std::sin(phi), 0);
  b.centre = Eigen::Vector3d(-t, r, 0);
  return b;
}

// Largest distance from the sampled curve to the true arc, over every chord inside the arc, and
// largest distance of a sample point from the arc.
TEST(PolylineTest, ArcChordErrorIsAtMostHalfAMillimetreAgainstTheTrueArc) {
  TestRandom rng(7);
  for (int i = 0; i < 300; ++i) {
    const double phi = rng.Uniform(0.05, kPi - 0.05);
    const double r = std::exp(rng.Uniform(std::log(0.005), std::log(3.0)));
    const OneBend b = MakeBend(phi, r, r * std::tan(phi / 2) + 0.1);
    const SampledCurve c = SampleCenterline(b.line);
    double worst_chord = 0.0, worst_point = 0.0;
    int arc_chords = 0;
    for (std::size_t k = 0; k + 1 < c.points.size(); ++k) {
      const Eigen::Vector3d& p = c.points[k];
      const Eigen::Vector3d& q = c.points[k + 1];
      const bool p_on_arc = std::abs((p - b.centre).norm() - r) < 1e-9;
      const bool q_on_arc = std::abs((q - b.centre).norm() - r) < 1e-9;
      if (!(p_on_arc && q_on_arc)) continue;  // a straight leg
      ++arc_chords;
      worst_point = std::max({worst_point, std::abs((p - b.centre).norm() - r)});
      // The chord is farthest from the arc at its middle: the sagitta.
      const double sagitta = r - (0.5 * (p + q) - b.centre).norm();
      worst_chord = std::max(worst_chord, sagitta);
    }
    const std::string what = "phi " + std::to_string(phi) + " r " + std::to_string(r);
    EXPECT_GE(arc_chords, 1) << what;
    EXPECT_LE(worst_chord, kDefaultChordErrorM + 1e-12) << what;
    EXPECT_LE(worst_point, 1e-9) << what;
    // The arc starts and ends at the tangent points.
    bool has_t0 = false, has_t1 = false;
    for (const auto& p : c.points) {
      has_t0 = has_t0 || (p - b.t0).norm() < 1e-9;
      has_t1 = has_t1 || (p - b.t1).norm() < 1e-9;
    }
    EXPECT_TRUE(has_t0 && has_t1) << what;
  }
}

TEST(PolylineTest, TighterChordErrorGivesMoreSamples) {
  const OneBend b = MakeBend(kPi / 2, 0.2, 0.5);
  const SampledCurve coarse = SampleCenterline(b.line, 1e-3);
  const SampledCurve fine = SampleCenterline(b.line, 1e-5);
  EXPECT_GT(fine.points.size(), coarse.points.size());
  for (std::size_t k = 0; k + 1 < fine.points.size(); ++k) {
    const Eigen::Vector3d m = 0.5 * (fine.points[k] + fine.points[k + 1]);
    EXPECT_LE(0.2 - (m - b.centre).norm(), 1e-5 + 1e-12);
  }
}

// A U-bar, φ8 with the mandrel minimum (centreline radius 20 mm): web 430 mm between leg
// centrelines, legs 300 mm from the web centreline. By hand: straight 0.3 + 0.43 + 0.3 = 1.03,
// minus two tangent lengths per bend (2 x 2 x 0.02 = 0.08), plus two quarter arcs
// (2 x pi/2 x 0.02 = 0.0628319) = 1.0128319 m.
TEST(PolylineTest, DevelopedLengthOfAUBarMatchesHandComputation) {
  BentPolyline u;
  u.vertices = {{0.3, 0, 0}, {0, 0, 0}, {0, 0, 0.43}, {0.3, 0, 0.43}};
  u.bend_radius_m = {0, 0.02, 0.02, 0};
  const double hand = 1.03 - 0.08 + kPi * 0.02;
  EXPECT_NEAR(DevelopedLength(u), hand, 1e-12);
  EXPECT_NEAR(hand, 1.0128319, 1e-7);
  EXPECT_TRUE(BendRadiusFits(u));
  // The sampled chain is a little shorter (chords), never longer, and by less than 1 mm.
  const SampledCurve c = SampleCenterline(u);
  EXPECT_LE(c.length(), hand + 1e-12);
  EXPECT_GT(c.length(), hand - 1e-3);
  EXPECT_LE((c.points.front() - u.vertices.front()).norm(), 1e-15);
  EXPECT_LE((c.points.back() - u.vertices.back()).norm(), 1e-15);
}

TEST(PolylineTest, StraightLineAndSharpCorners) {
  BentPolyline s;
  s.vertices = {{0, 0, 0}, {3.524, 0, 0}};
  s.bend_radius_m = {0, 0};
  EXPECT_NEAR(DevelopedLength(s), 3.524, 1e-15);
  const SampledCurve c = SampleCenterline(s);
  ASSERT_EQ(c.points.size(), 2u);
  EXPECT_NEAR(c.length(), 3.524, 1e-15);
  // Zero radius: a sharp corner, length is the sum of legs.
  BentPolyline l;
  l.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 2, 0}};
  l.bend_radius_m = {0, 0, 0};
  EXPECT_NEAR(DevelopedLength(l), 3.0, 1e-15);
  EXPECT_EQ(SampleCenterline(l).points.size(), 3u);
}

// Two bends 0.05 m apart, each wanting a 0.05 m tangent (r = 0.05, 90°): the leg between them
// holds only half of that, so both radii drop to 0.025 and the tangent points meet.
TEST(PolylineTest, RadiusIsReducedWhenBendsDoNotFit) {
  BentPolyline z;
  z.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 0.05, 0}, {0, 0.05, 0}};
  z.bend_radius_m = {0, 0.05, 0.05, 0};
  EXPECT_FALSE(BendRadiusFits(z));
  const double hand = 2.05 - 2 * 2 * 0.025 + 2 * (kPi / 2) * 0.025;
  EXPECT_NEAR(DevelopedLength(z), hand, 1e-12);
  const SampledCurve c = SampleCenterline(z);
  // Both arcs have the reduced radius: every point of the rounded part lies 0.025 from a centre.
  const Eigen::Vector3d c1(0.975, 0.025, 0), c2(0.975, 0.025, 0);
  for (const auto& p : c.points) {
    if (p.x() > 0.975 + 1e-12) {
      EXPECT_NEAR((p - c1).norm(), 0.025, 1e-9);
    }
  }
  (void)c2;
  // Still continuous and G1: consecutive chords turn by little.
  for (std::size_t k = 1; k + 1 < c.points.size(); ++k) {
    const Eigen::Vector3d a = (c.points[k] - c.points[k - 1]).normalized();
    const Eigen::Vector3d b = (c.points[k + 1] - c.points[k]).normalized();
    EXPECT_GT(a.dot(b), std::cos(0.5)) << "at sample " << k;
  }
  // An end leg gives a bend its whole length.
  BentPolyline e;
  e.vertices = {{0, 0, 0}, {0.01, 0, 0}, {0.01, 1, 0}};
  e.bend_radius_m = {0, 0.05, 0};
  EXPECT_FALSE(BendRadiusFits(e));
  EXPECT_NEAR(DevelopedLength(e), 1.01 - 0.02 + (kPi / 2) * 0.01, 1e-12);
}

TEST(PolylineTest, DuplicatesDroppedAndDegenerateRejected) {
  BentPolyline d;
  d.vertices = {{0, 0, 0}, {0, 0, 0}, {1, 0, 0}, {1, 0, 0}};
  d.bend_radius_m = {0, 0, 0, 0};
  EXPECT_NEAR(DevelopedLength(d), 1.0, 1e-15);
  EXPECT_EQ(SampleCenterline(d).points.size(), 2u);
  BentPolyline one;
  one.vertices = {{0, 0, 0}, {0, 0, 0}};
  EXPECT_THROW(SampleCenterline(one), std::invalid_argument);
  EXPECT_THROW(DevelopedLength(BentPolyline{}), std::invalid_argument);
  // Missing radii count as zero.
  BentPolyline short_r;
  short_r.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}};
  EXPECT_NEAR(DevelopedLength(short_r), 2.0, 1e-15);
  // Turn angle of a degenerate leg is 0, not NaN.
  EXPECT_EQ(TurnAngle(d, 1), 0.0);
}

TEST(PolylineTest, ClosedCircleFromCircumscribedPolygonHasCircumference) {
  const double R = 0.1875;
  BentPolyline h;
  constexpr int kN = 8;
  h.vertices.push_back({R, 0, 0});
  for (int k = 0; k < kN; ++k) {
    const double th = (k + 0.5) * 2 * kPi / kN;
    h.vertices.push_back(R / std::cos(kPi / kN) * Eigen::Vector3d(std::cos(th), std::sin(th), 0));
  }
  h.vertices.push_back({R, 0, 0});
  h.bend_radius_m.assign(h.vertices.size(), R);
  EXPECT_NEAR(DevelopedLength(h), 2 * kPi * R, 1e-9);
  const SampledCurve c = SampleCenterline(h);
  for (const auto& p : c.points) EXPECT_NEAR(p.norm(), R, 1e-9);
}

TEST(PolylineTest, PointAndTangentAtArcLength) {
  BentPolyline l;
  l.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}};
  l.bend_radius_m = {0, 0, 0};
  const SampledCurve c = SampleCenterline(l);
  EXPECT_LE((c.PointAt(0.5) - Eigen::Vector3d(0.5, 0, 0)).norm(), 1e-15);
  EXPECT_LE((c.PointAt(1.5) - Eigen::Vector3d(1, 0.5, 0)).norm(), 1e-15);
  EXPECT_LE((c.PointAt(-1) - Eigen::Vector3d(0, 0, 0)).norm(), 1e-15);
  EXPECT_LE((c.PointAt(9) - Eigen::Vector3d(1, 1, 0)).norm(), 1e-15);
  EXPECT_LE((c.TangentAt(0.5) - Eigen::Vector3d::UnitX()).norm(), 1e-15);
  EXPECT_LE((c.TangentAt(1.5) - Eigen::Vector3d::UnitY()).norm(), 1e-15);
  EXPECT_LE((c.TangentAt(2.0) - Eigen::Vector3d::UnitY()).norm(), 1e-15);
}

}  // namespace
}  // namespace rebarcell::geometry
