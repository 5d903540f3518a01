// The exact narrowphase against independent references: a golden-section minimisation of the
// (convex) distance from a point moving along one segment to the other shape.

#include <cmath>
#include <cstdint>
#include <random>

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include "core/collision/narrowphase.h"
#include "core/geometry/segment_distance.h"

namespace rebarcell::collision {
namespace {

// Uniform in [lo, hi) from raw engine bits (no std:: distributions).
double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

Eigen::Vector3d RandomPoint(std::mt19937_64& rng, double scale) {
  return {Uniform(rng, -scale, scale), Uniform(rng, -scale, scale), Uniform(rng, -scale, scale)};
}

double PointSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  double t = l2 > 0.0 ? (p - a).dot(ab) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (a + t * ab - p).norm();
}

double PointBox(const Eigen::Vector3d& p, const Eigen::Vector3d& half) {
  return (p.cwiseAbs() - half).cwiseMax(0.0).norm();
}

// Minimises the convex function f over [0, 1] by golden-section search.
template <typename F>
double MinimiseConvex(F f) {
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double lo = 0.0;
  double hi = 1.0;
  double x1 = hi - g * (hi - lo);
  double x2 = lo + g * (hi - lo);
  double f1 = f(x1);
  double f2 = f(x2);
  for (int i = 0; i < 200; ++i) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = f(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = f(x2);
    }
  }
  return std::min({f(0.0), f(1.0), f1, f2});
}

TEST(NarrowphaseTest, SegmentSegmentMatchesReferenceWithin1e9) {
  std::mt19937_64 rng(20261213);
  for (int i = 0; i < 20000; ++i) {
    Eigen::Vector3d a0 = RandomPoint(rng, 1.0);
    Eigen::Vector3d a1 = RandomPoint(rng, 1.0);
    Eigen::Vector3d b0 = RandomPoint(rng, 1.0);
    Eigen::Vector3d b1 = RandomPoint(rng, 1.0);
    switch (i % 5) {
      case 1: b1 = b0 + 0.7 * (a1 - a0); break;  // parallel
      case 2: a1 = a0; break;                    // a point
      case 3: b0 = a0 + Eigen::Vector3d(0, 0, 0.01); b1 = a1 + Eigen::Vector3d(0, 0, 0.01); break;  // stacked
      case 4: b1 = b0 + (a1 - a0).cross(Eigen::Vector3d::UnitZ()); break;  // perpendicular
      default: break;
    }
    const SegmentClosest c = ClosestSegmentSegment(a0, a1, b0, b1);
    const double ref = MinimiseConvex([&](double s) { return PointSegment(a0 + s * (a1 - a0), b0, b1); });
    ASSERT_NEAR(c.distance_m, ref, 1e-9) << "case " << i;
    ASSERT_NEAR(c.distance_m, geometry::SegmentSegmentDistance(a0, a1, b0, b1), 1e-9) << "case " << i;
    ASSERT_NEAR((c.c_a - (a0 + c.s * (a1 - a0))).norm(), 0.0, 1e-12);
    ASSERT_NEAR((c.c_b - (b0 + c.t * (b1 - b0))).norm(), 0.0, 1e-12);
    ASSERT_NEAR((c.c_a - c.c_b).norm(), c.distance_m, 1e-15);
  }
}

TEST(NarrowphaseTest, SegmentBoxMatchesReferenceWithin1e9) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d half(Uniform(rng, 0.01, 0.5), Uniform(rng, 0.01, 0.5), Uniform(rng, 0.0, 0.5));
    Eigen::Vector3d p0 = RandomPoint(rng, 1.0);
    Eigen::Vector3d p1 = RandomPoint(rng, 1.0);
    if (i % 4 == 1) p1 = p0 + Eigen::Vector3d(0, 0, Uniform(rng, -1, 1));  // axis-parallel
    if (i % 4 == 2) p1 = p0;                                                // a point
    const SegmentClosest c = ClosestSegmentBox(p0, p1, half);
    const double ref = MinimiseConvex([&](double s) { return PointBox(p0 + s * (p1 - p0), half); });
    ASSERT_NEAR(c.distance_m, ref, 1e-9) << "case " << i;
    ASSERT_NEAR(PointBox(c.c_a, half), c.distance_m, 1e-12);
    ASSERT_NEAR((c.c_a - c.c_b).norm(), c.distance_m, 1e-12);
    ASSERT_TRUE((c.c_b.cwiseAbs().array() <= half.array() + 1e-15).all());
  }
}

TEST(NarrowphaseTest, TouchingAndPiercing) {
  const Eigen::Vector3d half(0.5, 0.5, 0.5);
  EXPECT_EQ(ClosestSegmentBox({-1, 0, 0.5}, {1, 0, 0.5}, half).distance_m, 0.0);  // along a face
  EXPECT_EQ(ClosestSegmentBox({-1, 0, 0}, {1, 0, 0}, half).distance_m, 0.0);     // through
  EXPECT_DOUBLE_EQ(ClosestSegmentBox({1.5, 1.5, 0}, {1.5, 2, 0}, half).distance_m, std::sqrt(2.0));
  EXPECT_EQ(ClosestSegmentSegment({0, 0, 0}, {1, 0, 0}, {0.5, -1, 0}, {0.5, 1, 0}).distance_m, 0.0);
  EXPECT_DOUBLE_EQ(ClosestSegmentSegment({0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}).distance_m, 1.0);
}

}  // namespace
}  // namespace rebarcell::collision
