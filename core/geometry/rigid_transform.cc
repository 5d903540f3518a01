#include "core/geometry/rigid_transform.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace rebarcell::geometry {

Eigen::Matrix3d RotX(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
Eigen::Matrix3d RotY(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d RotZ(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

RigidTransform RigidTransform::FromFixedAxisAngles(double alpha, double beta, double gamma,
                                                   const Eigen::Vector3d& p) {
  return RigidTransform(RotX(alpha) * RotY(beta) * RotZ(gamma), p);
}

RigidTransform RigidTransform::FromQuaternionWxyz(const Eigen::Vector4d& wxyz,
                                                  const Eigen::Vector3d& p) {
  const double n = wxyz.norm();
  if (!(std::abs(n - 1.0) <= 1e-6)) {
    throw std::invalid_argument("quaternion is not unit: |q| = " + std::to_string(n));
  }
  const Eigen::Quaterniond q(wxyz[0] / n, wxyz[1] / n, wxyz[2] / n, wxyz[3] / n);
  return RigidTransform(q.toRotationMatrix(), p);
}

Eigen::Vector4d RigidTransform::quaternion_wxyz() const {
  Eigen::Quaterniond q(R_);
  q.normalize();
  Eigen::Vector4d v(q.w(), q.x(), q.y(), q.z());
  if (v[0] < 0) v = -v;
  return v;
}

Eigen::Vector3d RigidTransform::fixed_axis_angles() const {
  // R = Rx(a) Ry(b) Rz(g): R(0,2) = sin b, R(0,0) = cos b cos g, R(0,1) = -cos b sin g.
  // beta from atan2 (asin loses half the digits near +-pi/2); gamma from the first row; alpha
  // from what is left, Rx(a) = R (Ry(b) Rz(g))^T, which stays accurate near gimbal lock, where
  // only a + g (or a - g) is defined and gamma is set to 0.
  const double cb = std::hypot(R_(0, 0), R_(0, 1));
  const double b = std::atan2(R_(0, 2), cb);
  const double g = cb > 1e-12 ? std::atan2(-R_(0, 1), R_(0, 0)) : 0.0;
  const Eigen::Matrix3d Rx = R_ * (RotY(b) * RotZ(g)).transpose();
  const double a = std::atan2(Rx(2, 1), Rx(1, 1));
  return {a, b, g};
}

Eigen::Isometry3d RigidTransform::ToIsometry() const {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R_;
  X.translation() = p_;
  return X;
}

double RotationAngle(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b) {
  const Eigen::Matrix3d R = R_a.transpose() * R_b;
  // Robust near 0 and pi: angle from the quaternion of the relative rotation.
  Eigen::Quaterniond q(R);
  const double s = q.vec().norm();
  return 2.0 * std::atan2(s, std::abs(q.w()));
}

double RigidTransform::RotationAngleTo(const RigidTransform& other) const {
  return RotationAngle(R_, other.R_);
}

RigidTransform Slerp(const RigidTransform& X_a, const RigidTransform& X_b, double t) {
  const Eigen::Quaterniond qa(X_a.rotation());
  const Eigen::Quaterniond qb(X_b.rotation());
  const Eigen::Quaterniond q = qa.slerp(t, qb);  // Eigen picks the shorter arc.
  const Eigen::Vector3d p = (1.0 - t) * X_a.translation() + t * X_b.translation();
  return RigidTransform(q.normalized().toRotationMatrix(), p);
}

RigidTransform CellFromBim(const RigidTransform& X_CellP, const RigidTransform& X_BimP) {
  return X_CellP * X_BimP.inverse();
}

}  // namespace rebarcell::geometry
