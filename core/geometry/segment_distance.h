#pragma once
// Closest points between two line segments in 3D, exact up to floating-point rounding. Used by
// crossing detection and as the reference distance for collision tests. SI units.

#include <Eigen/Core>

namespace rebarcell::geometry {

// Closest points p = p0 + s (p1 - p0) and q = q0 + t (q1 - q0), s, t in [0, 1], and their
// distance. For parallel segments whose projections overlap, the closest pair is not unique:
// s is the middle of the overlap, so that a lap of two parallel bars reports its middle.
struct SegmentClosestPoints {
  double s = 0.0;
  double t = 0.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d q = Eigen::Vector3d::Zero();
  double distance = 0.0;
};

// Segments [p0, p1] and [q0, q1]; either may be degenerate (a point). Pure function,
// thread-safe. The minimum is taken over the interior critical point and the four edges of the
// parameter square, so it is the true minimum (no iteration, no tolerance on the answer).
SegmentClosestPoints ClosestPointsSegmentSegment(const Eigen::Vector3d& p0,
                                                 const Eigen::Vector3d& p1,
                                                 const Eigen::Vector3d& q0,
                                                 const Eigen::Vector3d& q1);

// Distance only.
double SegmentSegmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                              const Eigen::Vector3d& q0, const Eigen::Vector3d& q1);

// Closest point on segment [a, b] to point x: parameter in [0, 1].
double ClosestParameterOnSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                 const Eigen::Vector3d& x);

}  // namespace rebarcell::geometry
