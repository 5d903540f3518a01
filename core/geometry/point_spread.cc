#include "core/geometry/point_spread.h"

#include <algorithm>

#include <Eigen/Eigenvalues>

namespace rebarcell::geometry {

PointSpread SpreadOf(const std::vector<Eigen::Vector3d>& points) {
  PointSpread s;
  for (const auto& p : points) s.mean += p;
  s.mean /= static_cast<double>(std::max<std::size_t>(1, points.size()));
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : points) C += (p - s.mean) * (p - s.mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);  // ascending eigenvalues
  s.values = eig.eigenvalues();
  s.vectors = eig.eigenvectors();
  return s;
}

}  // namespace rebarcell::geometry
