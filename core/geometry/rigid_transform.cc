#include "core/geometry/rigid_transform.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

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
  // R = Rx(a) Ry(b) Rz(g): R(0,2) = sin b, R(1,2) = -sin a cos b, R(2,2) = cos a cos b,
  // R(0,1) = -cos b sin g, R(0,0) = cos b cos g.
  const double sb = std::clamp(R_(0, 2), -1.0, 1.0);
  const double b = std::asin(sb);
  double a, g;
  if (std::abs(sb) < 1.0 - 1e-12) {
    a = std::atan2(-R_(1, 2), R_(2, 2));
    g = std::atan2(-R_(0, 1), R_(0, 0));
  } else {  // gimbal lock: only a +- g is defined; put it all in a.
    g = 0.0;
    a = std::atan2(R_(2, 1), R_(1, 1));
  }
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
