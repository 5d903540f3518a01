#pragma once
// The principal axes of a set of points: their mean and the eigen decomposition of their scatter
// matrix. Used for a bar's main direction, a bent bar's plane and its normal.
#include <vector>

#include <Eigen/Core>

namespace rebarcell::geometry {

struct PointSpread {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  // Eigenvalues of sum (p - mean)(p - mean)^T, ascending, and their unit eigenvectors (columns).
  Eigen::Vector3d values = Eigen::Vector3d::Zero();
  Eigen::Matrix3d vectors = Eigen::Matrix3d::Identity();

  Eigen::Vector3d Smallest() const { return vectors.col(0); }  // a planar set's normal
  Eigen::Vector3d Middle() const { return vectors.col(1); }
  Eigen::Vector3d Largest() const { return vectors.col(2); }   // the main direction
};

// The spread of `points` (the mean of none is the origin).
PointSpread SpreadOf(const std::vector<Eigen::Vector3d>& points);

}  // namespace rebarcell::geometry
