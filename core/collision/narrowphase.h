#pragma once
// Exact closest-point computations for the primitive pairs of the collision world: segment
// against segment (capsule pairs) and segment against box (capsule against box). SI units.
// These are the narrowphase that both checkers (broadphase and brute force) share; box against
// box goes to FCL in collision_world.cc. Free functions, pure, thread-safe.

#include <Eigen/Core>

namespace rebarcell::collision {

// Closest points of two segments.
struct SegmentClosest {
  double distance_m = 0.0;    // |c_a - c_b|, never negative
  double s = 0.0;             // parameter in [0, 1] of c_a on segment a
  double t = 0.0;             // parameter in [0, 1] of c_b on segment b
  Eigen::Vector3d c_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d c_b = Eigen::Vector3d::Zero();
};

// Closest points between segment a0-a1 and segment b0-b1 (either may be a point). Closed form
// (Ericson, Real-Time Collision Detection §5.1.9) with the parallel case handled by clamping;
// distance exact to rounding.
SegmentClosest ClosestSegmentSegment(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                     const Eigen::Vector3d& b0, const Eigen::Vector3d& b1);

// Closest points between segment p0-p1 and an axis-aligned box centred at the origin with
// half extents `half` (all in the box's own frame). distance_m is 0 when the segment touches or
// enters the box. c_a is on the segment, c_b on (or in) the box. The squared distance of a
// point moving along the segment to the box is a convex piecewise quadratic in the segment
// parameter; it is minimised exactly on each piece between the parameters where a coordinate
// crosses a face plane.
SegmentClosest ClosestSegmentBox(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                 const Eigen::Vector3d& half);

}  // namespace rebarcell::collision
