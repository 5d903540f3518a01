#include "core/geometry/segment_distance.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/core/geometry/test_random.h"

namespace rebarcell::geometry {
namespace {

using Eigen::Vector3d;
using testing::TestRandom;

// Independent reference: f(s) = min over t of |p(s) - q(t)| is convex in s, and for a fixed s
// the best t is the clamped projection. Ternary search in s, to machine precision.
double ReferenceDistance(const Vector3d& p0, const Vector3d& p1, const Vector3d& q0, const Vector3d& q1) {
  auto f = [&](double s) {
    const Vector3d p = p0 + s * (p1 - p0);
    const Vector3d d = q1 - q0;
    const double dd = d.squaredNorm();
    const double t = dd > 0 ? std::clamp((p - q0).dot(d) / dd, 0.0, 1.0) : 0.0;
    return (p - (q0 + t * d)).norm();
  };
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 200; ++i) {
    const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
    if (f(m1) <= f(m2)) hi = m2; else lo = m1;
  }
  return std::min({f(0.5 * (lo + hi)), f(0.0), f(1.0)});
}

void CheckConsistent(const SegmentClosestPoints& r, const Vector3d& p0, const Vector3d& p1,
                     const Vector3d& q0, const Vector3d& q1) {
  EXPECT_GE(r.s, 0.0);
  EXPECT_LE(r.s, 1.0);
  EXPECT_GE(r.t, 0.0);
  EXPECT_LE(r.t, 1.0);
  EXPECT_LE((r.p - (p0 + r.s * (p1 - p0))).norm(), 1e-12);
  EXPECT_LE((r.q - (q0 + r.t * (q1 - q0))).norm(), 1e-12);
  EXPECT_NEAR(r.distance, (r.p - r.q).norm(), 1e-15);
}

TEST(SegmentDistanceTest, KnownCases) {
  // Perpendicular skew segments one apart, closest at their middles.
  auto r = ClosestPointsSegmentSegment({-1, 0, 0}, {1, 0, 0}, {0, -1, 1}, {0, 1, 1});
  EXPECT_NEAR(r.distance, 1.0, 1e-15);
  EXPECT_NEAR(r.s, 0.5, 1e-15);
  EXPECT_NEAR(r.t, 0.5, 1e-15);
  // Intersecting.
  EXPECT_NEAR(SegmentSegmentDistance({0, 0, 0}, {2, 2, 0}, {0, 2, 0}, {2, 0, 0}), 0.0, 1e-15);
  // Skew lines whose closest points lie outside: an end point to the other segment.
  EXPECT_NEAR(SegmentSegmentDistance({0, 0, 0}, {1, 0, 0}, {2, -1, 1}, {2, 1, 1}), std::sqrt(2.0), 1e-15);
  // End point to end point.
  EXPECT_NEAR(SegmentSegmentDistance({0, 0, 0}, {1, 0, 0}, {2, 1, 0}, {3, 2, 0}), std::sqrt(2.0), 1e-15);
  // Parallel, overlapping over [0.5, 1] of the first: the middle of the overlap.
  r = ClosestPointsSegmentSegment({0, 0, 0}, {1, 0, 0}, {0.5, 0.013, 0}, {2, 0.013, 0});
  EXPECT_NEAR(r.distance, 0.013, 1e-15);
  EXPECT_NEAR(r.s, 0.75, 1e-15);
  EXPECT_NEAR(r.p.x(), r.q.x(), 1e-15);
  // Parallel and opposite, overlapping completely.
  r = ClosestPointsSegmentSegment({0, 0, 0}, {1, 0, 0}, {1.5, 0, 0.01}, {-0.5, 0, 0.01});
  EXPECT_NEAR(r.distance, 0.01, 1e-15);
  EXPECT_NEAR(r.s, 0.5, 1e-15);
  // Parallel, disjoint: gap between end points.
  EXPECT_NEAR(SegmentSegmentDistance({0, 0, 0}, {1, 0, 0}, {1.3, 0.4, 0}, {2, 0.4, 0}), 0.5, 1e-15);
  // Collinear, disjoint.
  EXPECT_NEAR(SegmentSegmentDistance({0, 0, 0}, {1, 0, 0}, {3, 0, 0}, {2, 0, 0}), 1.0, 1e-15);
  // Point and segment, point and point.
  EXPECT_NEAR(SegmentSegmentDistance({0.5, 2, 0}, {0.5, 2, 0}, {0, 0, 0}, {1, 0, 0}), 2.0, 1e-15);
  EXPECT_NEAR(SegmentSegmentDistance({0, 0, 0}, {1, 0, 0}, {3, 4, 0}, {3, 4, 0}), std::sqrt(4.0 + 16.0), 1e-15);
  EXPECT_NEAR(SegmentSegmentDistance({1, 1, 1}, {1, 1, 1}, {1, 1, 2}, {1, 1, 2}), 1.0, 1e-15);
  EXPECT_NEAR(ClosestParameterOnSegment({0, 0, 0}, {2, 0, 0}, {0.5, 3, 0}), 0.25, 1e-15);
  EXPECT_EQ(ClosestParameterOnSegment({0, 0, 0}, {2, 0, 0}, {-5, 3, 0}), 0.0);
  EXPECT_EQ(ClosestParameterOnSegment({1, 0, 0}, {1, 0, 0}, {-5, 3, 0}), 0.0);
}

TEST(SegmentDistanceTest, MatchesReferenceOnRandomSegments) {
  const std::uint64_t seed = 99;
  TestRandom rng(seed);
  for (int i = 0; i < 20000; ++i) {
    Vector3d p0 = rng.Vector(-1, 1), p1 = rng.Vector(-1, 1);
    Vector3d q0 = rng.Vector(-1, 1), q1 = rng.Vector(-1, 1);
    switch (i % 6) {
      case 1:  // nearly parallel
        q0 = p0 + rng.Vector(-0.05, 0.05);
        q1 = p1 + rng.Vector(-0.05, 0.05) * 1e-4 + (q0 - p0);
        break;
      case 2:  // exactly parallel, shifted along and across
        q0 = p0 + rng.Uniform(-1, 1) * (p1 - p0) + rng.Vector(-0.01, 0.01);
        q1 = q0 + rng.Uniform(-2, 2) * (p1 - p0);
        break;
      case 3:  // a degenerate segment
        p1 = p0;
        break;
      case 4:  // long and short: bar against a hoop chord
        p0 *= 3.0;
        p1 = -p0;
        q1 = q0 + rng.Vector(-0.01, 0.01);
        break;
      default:
        break;
    }
    const SegmentClosestPoints r = ClosestPointsSegmentSegment(p0, p1, q0, q1);
    const double ref = ReferenceDistance(p0, p1, q0, q1);
    ASSERT_NEAR(r.distance, ref, 1e-9 * (1.0 + ref)) << "seed " << seed << " case " << i;
    // Never above the reference by more than rounding; the reference is an upper bound.
    ASSERT_LE(r.distance, ref + 1e-12) << "seed " << seed << " case " << i;
    CheckConsistent(r, p0, p1, q0, q1);
    // Symmetric.
    ASSERT_NEAR(SegmentSegmentDistance(q0, q1, p0, p1), r.distance, 1e-12) << "case " << i;
    ASSERT_NEAR(SegmentSegmentDistance(p1, p0, q1, q0), r.distance, 1e-12) << "case " << i;
  }
}

}  // namespace
}  // namespace rebarcell::geometry
