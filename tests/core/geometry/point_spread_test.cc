#include "core/geometry/point_spread.h"

#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace rebarcell::geometry {
namespace {

// A tilted rectangle of points (2 m along u, 0.5 m along v, in the plane normal to n): the mean
// is its centre, the largest axis u, the middle v, the smallest the plane's normal.
TEST(PointSpreadTest, AxesOfAFlatRectangleAreItsSidesAndItsNormal) {
  const Eigen::Vector3d u = Eigen::Vector3d(1, 1, 0).normalized();
  const Eigen::Vector3d v = Eigen::Vector3d(-1, 1, 1).normalized();
  const Eigen::Vector3d n = u.cross(v);
  const Eigen::Vector3d c(0.3, -2.0, 1.1);
  std::vector<Eigen::Vector3d> pts;
  for (int i = -10; i <= 10; ++i)
    for (int j = -2; j <= 2; ++j) pts.push_back(c + 0.1 * i * u + 0.125 * j * v);
  const PointSpread s = SpreadOf(pts);
  EXPECT_TRUE(s.mean.isApprox(c, 1e-12));
  EXPECT_NEAR(std::abs(s.Largest().dot(u)), 1.0, 1e-9);
  EXPECT_NEAR(std::abs(s.Middle().dot(v)), 1.0, 1e-9);
  EXPECT_NEAR(std::abs(s.Smallest().dot(n)), 1.0, 1e-9);
  EXPECT_NEAR(s.values(0), 0.0, 1e-12);
  EXPECT_LT(s.values(1), s.values(2));
}

TEST(PointSpreadTest, NoPointsGiveTheOriginAndNoSpread) {
  const PointSpread s = SpreadOf({});
  EXPECT_TRUE(s.mean.isZero());
  EXPECT_TRUE(s.values.isZero());
}

}  // namespace
}  // namespace rebarcell::geometry
