#include "core/geometry/rigid_transform.h"

#include <cmath>
#include <cstring>
#include <numbers>
#include <stdexcept>

#include <gtest/gtest.h>

#include "tests/core/geometry/test_random.h"

namespace rebarcell::geometry {
namespace {

using testing::TestRandom;
constexpr double kPi = std::numbers::pi;
constexpr std::uint64_t kSeed = 20261213;

RigidTransform RandomPose(TestRandom& rng, double span_m) {
  return RigidTransform(rng.Rotation().toRotationMatrix(), rng.Vector(-span_m, span_m));
}

void ExpectNear(const RigidTransform& a, const RigidTransform& b, double tol, const std::string& what) {
  EXPECT_LE((a.rotation() - b.rotation()).cwiseAbs().maxCoeff(), tol) << what;
  EXPECT_LE((a.translation() - b.translation()).norm(), tol * (1.0 + a.translation().norm())) << what;
}

TEST(RigidTransformTest, IdentityByDefault) {
  const RigidTransform X;
  EXPECT_EQ(X.rotation(), Eigen::Matrix3d::Identity());
  EXPECT_EQ(X.translation(), Eigen::Vector3d::Zero());
  const Eigen::Vector3d p(1.5, -2.0, 0.25);
  EXPECT_EQ(X * p, p);
}

TEST(RigidTransformTest, ComposeInverseAndApplyOnRandomFrames) {
  TestRandom rng(kSeed);
  for (int i = 0; i < 500; ++i) {
    const RigidTransform X_AB = RandomPose(rng, 10.0);
    const RigidTransform X_BC = RandomPose(rng, 10.0);
    const Eigen::Vector3d p_CQ = rng.Vector(-3, 3);
    const std::string what = "seed " + std::to_string(kSeed) + " case " + std::to_string(i);
    // Chaining maps points the same way as applying one after the other.
    EXPECT_LE(((X_AB * X_BC) * p_CQ - X_AB * (X_BC * p_CQ)).norm(), 1e-12) << what;
    ExpectNear(X_AB * X_AB.inverse(), RigidTransform(), 1e-12, what);
    ExpectNear(X_AB.inverse() * X_AB, RigidTransform(), 1e-12, what);
    EXPECT_LE((X_AB.inverse() * (X_AB * p_CQ) - p_CQ).norm(), 1e-12) << what;
    EXPECT_TRUE((X_AB * X_BC).IsNearlyEqualTo(X_AB * X_BC, 0, 0)) << what;
  }
}

// Seed paper eq. (3) and (5): one frame P known in the BIM and in the cell gives X_CellBim, which
// maps every other BIM pose into the cell.
TEST(RigidTransformTest, BimToCellRoundTripsOnRandomFrames) {
  TestRandom rng(kSeed + 1);
  for (int i = 0; i < 500; ++i) {
    const std::string what = "seed " + std::to_string(kSeed + 1) + " case " + std::to_string(i);
    // A true BIM-to-cell transform (site coordinates: kilometres away), and poses in the BIM.
    const RigidTransform X_CellBim_true(rng.Rotation().toRotationMatrix(), rng.Vector(-5000, 5000));
    const RigidTransform X_BimP = RandomPose(rng, 5000.0);
    const RigidTransform X_BimQ = RandomPose(rng, 5000.0);
    const RigidTransform X_CellP = X_CellBim_true * X_BimP;  // what the cell measures
    const RigidTransform X_CellBim = CellFromBim(X_CellP, X_BimP);  // eq. (3)
    ExpectNear(X_CellBim, X_CellBim_true, 1e-9, what);
    ExpectNear(X_CellBim * X_BimP, X_CellP, 1e-9, what);
    const RigidTransform X_CellQ = X_CellBim * X_BimQ;  // eq. (5)
    ExpectNear(X_CellQ, X_CellBim_true * X_BimQ, 1e-9, what);
    // Back: the BIM pose is recovered from the cell pose.
    ExpectNear(X_CellBim.inverse() * X_CellQ, X_BimQ, 1e-9, what);
    // The relative pose of Q seen from P is the same in both frames.
    ExpectNear(X_CellP.inverse() * X_CellQ, X_BimP.inverse() * X_BimQ, 1e-9, what);
  }
}

TEST(RigidTransformTest, FixedAxisAnglesComposeAsRxRyRz) {
  // Rx(90°) maps y to z; Ry(90°) maps z to x; Rz(90°) maps x to y (right-handed).
  EXPECT_LE((RotX(kPi / 2) * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
  EXPECT_LE((RotY(kPi / 2) * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 1e-15);
  EXPECT_LE((RotZ(kPi / 2) * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
  const double a = 0.3, b = -0.7, g = 2.1;
  const RigidTransform X = RigidTransform::FromFixedAxisAngles(a, b, g, {1, 2, 3});
  EXPECT_LE((X.rotation() - RotX(a) * RotY(b) * RotZ(g)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(X.translation(), Eigen::Vector3d(1, 2, 3));
  // Order matters: Rz first applied to the vector, Rx last.
  const Eigen::Vector3d v(0.2, -0.4, 0.9);
  EXPECT_LE((X.rotation() * v - RotX(a) * (RotY(b) * (RotZ(g) * v))).norm(), 1e-15);
}

TEST(RigidTransformTest, FixedAxisAnglesRoundTripOnRandomAngles) {
  TestRandom rng(kSeed + 2);
  for (int i = 0; i < 1000; ++i) {
    const double a = rng.Uniform(-kPi, kPi);
    const double b = rng.Uniform(-kPi / 2 + 1e-6, kPi / 2 - 1e-6);
    const double g = rng.Uniform(-kPi, kPi);
    const RigidTransform X = RigidTransform::FromFixedAxisAngles(a, b, g, {});
    const Eigen::Vector3d abg = X.fixed_axis_angles();
    const std::string what = "seed " + std::to_string(kSeed + 2) + " case " + std::to_string(i);
    EXPECT_NEAR(abg[0], a, 1e-8) << what;
    EXPECT_NEAR(abg[1], b, 1e-8) << what;
    EXPECT_NEAR(abg[2], g, 1e-8) << what;
    const RigidTransform Y = RigidTransform::FromFixedAxisAngles(abg[0], abg[1], abg[2], {});
    EXPECT_LE((X.rotation() - Y.rotation()).cwiseAbs().maxCoeff(), 1e-12) << what;
  }
  // Any rotation, including gimbal lock (beta = +-90°), gives angles that rebuild it.
  for (double b : {kPi / 2, -kPi / 2}) {
    for (int i = 0; i < 50; ++i) {
      const RigidTransform X = RigidTransform::FromFixedAxisAngles(rng.Uniform(-kPi, kPi), b,
                                                                   rng.Uniform(-kPi, kPi), {});
      const Eigen::Vector3d abg = X.fixed_axis_angles();
      const RigidTransform Y = RigidTransform::FromFixedAxisAngles(abg[0], abg[1], abg[2], {});
      EXPECT_LE((X.rotation() - Y.rotation()).cwiseAbs().maxCoeff(), 1e-9) << "beta " << b;
    }
  }
}

TEST(RigidTransformTest, QuaternionRoundTripOnRandomRotations) {
  TestRandom rng(kSeed + 3);
  for (int i = 0; i < 1000; ++i) {
    Eigen::Quaterniond q = rng.Rotation();
    const Eigen::Vector4d wxyz(q.w(), q.x(), q.y(), q.z());
    const RigidTransform X = RigidTransform::FromQuaternionWxyz(wxyz, {0.1, 0.2, 0.3});
    EXPECT_LE((X.rotation() - q.toRotationMatrix()).cwiseAbs().maxCoeff(), 1e-12);
    const Eigen::Vector4d back = X.quaternion_wxyz();
    EXPECT_GE(back[0], 0.0);
    const Eigen::Vector4d expect = wxyz[0] < 0 ? Eigen::Vector4d(-wxyz) : wxyz;
    EXPECT_LE((back - expect).norm(), 1e-12) << "seed " << kSeed + 3 << " case " << i;
    EXPECT_NEAR(back.norm(), 1.0, 1e-14);
  }
}

TEST(RigidTransformTest, NonUnitQuaternionIsRejected) {
  EXPECT_THROW(RigidTransform::FromQuaternionWxyz({1, 1, 0, 0}, {}), std::invalid_argument);
  EXPECT_THROW(RigidTransform::FromQuaternionWxyz({0, 0, 0, 0}, {}), std::invalid_argument);
  EXPECT_THROW(RigidTransform::FromQuaternionWxyz({std::nan(""), 0, 0, 0}, {}), std::invalid_argument);
  EXPECT_NO_THROW(RigidTransform::FromQuaternionWxyz({1 + 1e-7, 0, 0, 0}, {}));
}

TEST(RigidTransformTest, RotationAngleKnownValues) {
  EXPECT_NEAR(RotationAngle(Eigen::Matrix3d::Identity(), RotZ(0.4)), 0.4, 1e-14);
  EXPECT_NEAR(RotationAngle(RotX(0.1), RotX(-0.2)), 0.3, 1e-14);
  EXPECT_NEAR(RotationAngle(Eigen::Matrix3d::Identity(), RotY(kPi)), kPi, 1e-12);
  EXPECT_NEAR(RotationAngle(RotZ(3.0), RotZ(-3.0)), 2 * kPi - 6.0, 1e-12);
}

// operator* is written out (rigid_transform.h, RotateInto) to be inlined; it must give exactly
// the bits of Eigen's products, which the planner's results were computed with: random
// matrices (not only rotations, so that every product term matters), and entries set to
// +-0, +-1 and tiny values, where a different summation order or a skipped term would show
// in the last bit or the sign of a zero.
TEST(RigidTransformTest, CompositionAndPointMappingHaveTheBitsOfEigensProducts) {
  TestRandom rng(kSeed + 7);
  const double special[] = {0.0, -0.0, 1.0, -1.0, 0.5, 1e-300, -1e-300, 3e300};
  auto same = [](const double* a, const double* b, int n) { return std::memcmp(a, b, n * sizeof(double)) == 0; };
  int mismatches = 0;
  for (int i = 0; i < 200000; ++i) {
    Eigen::Matrix3d Ra, Rb;
    Eigen::Vector3d pa, pb, v;
    for (int k = 0; k < 9; ++k) {
      Ra.data()[k] = rng.Uniform(-2, 2);
      Rb.data()[k] = rng.Uniform(-2, 2);
    }
    pa = rng.Vector(-2, 2);
    pb = rng.Vector(-2, 2);
    v = rng.Vector(-2, 2);
    if (i % 3 == 0) {
      for (int n = 0; n < 12; ++n) {
        const int k = static_cast<int>(rng.Uniform() * 24);
        const double x = special[static_cast<int>(rng.Uniform() * 8)];
        if (k < 9) {
          Ra.data()[k] = x;
        } else if (k < 18) {
          Rb.data()[k - 9] = x;
        } else if (k < 21) {
          pb[k - 18] = x;
        } else {
          v[k - 21] = x;
        }
      }
      pa[static_cast<int>(rng.Uniform() * 3)] = special[static_cast<int>(rng.Uniform() * 2)];
    }
    const RigidTransform A(Ra, pa), B(Rb, pb);
    const Eigen::Matrix3d R_eigen = Ra * Rb;
    const Eigen::Vector3d p_eigen = Ra * pb + pa;
    const Eigen::Vector3d v_eigen = Ra * v + pa;
    const RigidTransform AB = A * B;
    const Eigen::Vector3d Av = A * v;
    if (!same(AB.rotation().data(), R_eigen.data(), 9) || !same(AB.translation().data(), p_eigen.data(), 3) ||
        !same(Av.data(), v_eigen.data(), 3)) {
      ++mismatches;
    }
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(SlerpTest, EndPointsAndMidpointOnRandomPoses) {
  TestRandom rng(kSeed + 4);
  for (int i = 0; i < 500; ++i) {
    const RigidTransform X_a = RandomPose(rng, 2.0);
    const RigidTransform X_b = RandomPose(rng, 2.0);
    const std::string what = "seed " + std::to_string(kSeed + 4) + " case " + std::to_string(i);
    ExpectNear(Slerp(X_a, X_b, 0.0), X_a, 1e-12, what);
    ExpectNear(Slerp(X_a, X_b, 1.0), X_b, 1e-12, what);
    const RigidTransform X_m = Slerp(X_a, X_b, 0.5);
    const double total = X_a.RotationAngleTo(X_b);
    EXPECT_NEAR(X_a.RotationAngleTo(X_m), total / 2, 1e-9) << what;
    EXPECT_NEAR(X_m.RotationAngleTo(X_b), total / 2, 1e-9) << what;
    EXPECT_LE((X_m.translation() - 0.5 * (X_a.translation() + X_b.translation())).norm(), 1e-12) << what;
    // Constant angular speed: a quarter of the way is a quarter of the angle.
    EXPECT_NEAR(X_a.RotationAngleTo(Slerp(X_a, X_b, 0.25)), total / 4, 1e-9) << what;
    // The result is a rotation.
    const Eigen::Matrix3d R = X_m.rotation();
    EXPECT_LE((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  }
}

TEST(SlerpTest, TakesTheShorterArc) {
  const RigidTransform X_a(RotZ(kPi - 0.1), Eigen::Vector3d::Zero());
  const RigidTransform X_b(RotZ(-kPi + 0.1), Eigen::Vector3d::Zero());  // 0.2 rad away through pi
  const RigidTransform X_m = Slerp(X_a, X_b, 0.5);
  EXPECT_NEAR(X_m.RotationAngleTo(RigidTransform(RotZ(kPi), Eigen::Vector3d::Zero())), 0.0, 1e-12);
}

}  // namespace
}  // namespace rebarcell::geometry
