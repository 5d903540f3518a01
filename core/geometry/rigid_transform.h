#pragma once
// Rigid transforms in monogram notation (X_AB: pose of frame B measured in frame A), SLERP
// between poses and the BIM-to-cell transform of the seed paper (eq. 3 to 5). SI units.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace rebarcell::geometry {

// A proper rigid transform (rotation + translation). Identity by default. Value type,
// thread-compatible. Composition chains: X_AC = X_AB * X_BC.
class RigidTransform {
 public:
  RigidTransform() : R_(Eigen::Matrix3d::Identity()), p_(Eigen::Vector3d::Zero()) {}
  // `R` must be a rotation matrix (orthonormal, det +1); it is used as given.
  RigidTransform(const Eigen::Matrix3d& R, const Eigen::Vector3d& p) : R_(R), p_(p) {}
  explicit RigidTransform(const Eigen::Vector3d& p) : R_(Eigen::Matrix3d::Identity()), p_(p) {}

  // R = Rx(alpha) * Ry(beta) * Rz(gamma), rotations about the fixed x, y, z axes as the seed
  // paper's BIM data gives them (seed paper eq. 4). Angles in radians.
  static RigidTransform FromFixedAxisAngles(double alpha, double beta, double gamma,
                                            const Eigen::Vector3d& p);
  // From a quaternion (w, x, y, z); throws std::invalid_argument unless |q| is 1 within 1e-6.
  static RigidTransform FromQuaternionWxyz(const Eigen::Vector4d& wxyz, const Eigen::Vector3d& p);

  const Eigen::Matrix3d& rotation() const { return R_; }
  const Eigen::Vector3d& translation() const { return p_; }
  void set_translation(const Eigen::Vector3d& p) { p_ = p; }
  void set_rotation(const Eigen::Matrix3d& R) { R_ = R; }

  // Unit quaternion (w, x, y, z) with w >= 0.
  Eigen::Vector4d quaternion_wxyz() const;
  // The (alpha, beta, gamma) with R = Rx(alpha) Ry(beta) Rz(gamma); beta in [-pi/2, pi/2].
  Eigen::Vector3d fixed_axis_angles() const;

  RigidTransform inverse() const { return RigidTransform(R_.transpose(), -(R_.transpose() * p_)); }
  // X_AC = X_AB * X_BC: the bits of Eigen's R_ * X_BC.R_ and R_ * X_BC.p_ + p_ (see RotateInto).
  RigidTransform operator*(const RigidTransform& X_BC) const {
    RigidTransform X_AC(NoInit{});
    const double* b = X_BC.R_.data();
    double* out = X_AC.R_.data();
    for (int j = 0; j < 3; ++j) RotateInto(b[3 * j], b[3 * j + 1], b[3 * j + 2], out + 3 * j);
    const Eigen::Vector3d& v = X_BC.p_;
    RotateInto(v.x(), v.y(), v.z(), X_AC.p_.data());
    X_AC.p_.x() += p_.x();
    X_AC.p_.y() += p_.y();
    X_AC.p_.z() += p_.z();
    return X_AC;
  }
  // Maps a point given in frame B to frame A: the bits of Eigen's R_ * p_BQ + p_.
  Eigen::Vector3d operator*(const Eigen::Vector3d& p_BQ) const {
    Eigen::Vector3d p_AQ;
    RotateInto(p_BQ.x(), p_BQ.y(), p_BQ.z(), p_AQ.data());
    p_AQ.x() += p_.x();
    p_AQ.y() += p_.y();
    p_AQ.z() += p_.z();
    return p_AQ;
  }

  Eigen::Isometry3d ToIsometry() const;

  // Translation distance in metres and rotation angle in radians to `other`.
  double TranslationDistanceTo(const RigidTransform& other) const { return (p_ - other.p_).norm(); }
  double RotationAngleTo(const RigidTransform& other) const;
  bool IsNearlyEqualTo(const RigidTransform& other, double tol_m, double tol_rad) const {
    return TranslationDistanceTo(other) <= tol_m && RotationAngleTo(other) <= tol_rad;
  }

 private:
  struct NoInit {};
  explicit RigidTransform(NoInit) {}
  // out = R_ * (x, y, z) rounded as Eigen 3.4 rounds a fixed-size 3x3 product (matrix times
  // matrix column or vector): rows 0 and 1 (its packet path) summed left to right, row 2 (its
  // scalar path) as a0 x + (a1 y + a2 z). Written out so that composition and point mapping
  // inline (Eigen's products were out-of-line calls, a fifth of the collision checker's
  // forward kinematics) with the same bits: tests/core/geometry/rigid_transform_test.cc
  // compares them with Eigen's products on random and signed-zero inputs.
  void RotateInto(double x, double y, double z, double* out) const {
    const double* a = R_.data();  // column-major: a[i + 3 k] = R_(i, k)
    out[0] = (a[0] * x + a[3] * y) + a[6] * z;
    out[1] = (a[1] * x + a[4] * y) + a[7] * z;
    out[2] = a[2] * x + (a[5] * y + a[8] * z);
  }

  Eigen::Matrix3d R_;
  Eigen::Vector3d p_;
};

// Rotation about a coordinate axis by `angle` radians.
Eigen::Matrix3d RotX(double angle);
Eigen::Matrix3d RotY(double angle);
Eigen::Matrix3d RotZ(double angle);

// Angle in radians of the relative rotation R_a^T R_b, in [0, pi].
double RotationAngle(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b);

// Pose at fraction t in [0, 1] from X_a to X_b: translation linear, rotation by SLERP along the
// shorter arc. t = 0 gives X_a, t = 1 gives X_b.
RigidTransform Slerp(const RigidTransform& X_a, const RigidTransform& X_b, double t);

// Seed paper eq. (3): given one frame P known both in the BIM frame (X_BimP) and in the cell
// (X_CellP), returns X_CellBim = X_CellP * X_BimP^-1. Any BIM pose then maps as
// X_CellQ = X_CellBim * X_BimQ (eq. 5).
RigidTransform CellFromBim(const RigidTransform& X_CellP, const RigidTransform& X_BimP);

}  // namespace rebarcell::geometry
