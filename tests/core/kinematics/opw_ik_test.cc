#include "core/kinematics/opw_ik.h"

#include <cmath>
#include <numbers>
#include <sstream>

#include <gtest/gtest.h>

#include "core/geometry/random_generator.h"
#include "tests/core/kinematics/opw_ik_reference.h"
#include "tests/core/kinematics/test_util.h"

namespace rebarcell::kinematics {
namespace {

using testing::Deg;
using testing::DefaultCell;

const OpwArm& Arm() { return DefaultCell().opw_arm(0); }

ArmQ RandomInLimits(geometry::RandomGenerator& rng, const OpwArm& arm) {
  ArmQ q;
  for (int j = 0; j < 6; ++j) q[j] = rng.Uniform(arm.lower_rad[j], arm.upper_rad[j]);
  return q;
}

std::string Str(const ArmQ& q) {
  std::ostringstream s;
  s.precision(17);
  s << "(" << q[0] << ", " << q[1] << ", " << q[2] << ", " << q[3] << ", " << q[4] << ", " << q[5]
    << ")";
  return s.str();
}

TEST(OpwIkTest, ForwardAtZeroPutsTool0WhereTheUrdfDoes) {
  const geometry::RigidTransform X = OpwForward(Arm().params, ArmQ::Zero());
  EXPECT_NEAR(X.translation().x(), 0.4330, 1e-12);
  EXPECT_NEAR(X.translation().y(), 0.0, 1e-12);
  EXPECT_NEAR(X.translation().z(), 0.7911, 1e-12);
  // tool0 z along +x of the base, x along -z (irb1200.md §4).
  EXPECT_NEAR((X.rotation().col(2) - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((X.rotation().col(0) + Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
}

TEST(OpwIkTest, ForwardMatchesTheWorkedExample) {
  // irb1200.md §5.3: q = (30, 20, -10, 45, 60, -90) deg.
  ArmQ q;
  q << Deg(30), Deg(20), Deg(-10), Deg(45), Deg(60), Deg(-90);
  const geometry::RigidTransform X = OpwForward(Arm().params, q);
  EXPECT_NEAR(X.translation().x(), 0.4117, 5e-5);
  EXPECT_NEAR(X.translation().y(), 0.2956, 5e-5);
  EXPECT_NEAR(X.translation().z(), 0.6518, 5e-5);
  const Eigen::Vector3d x_axis(0.247, -0.674, -0.696), z_axis(0.028, 0.723, -0.690);
  EXPECT_NEAR((X.rotation().col(0) - x_axis).norm(), 0.0, 1e-3);
  EXPECT_NEAR((X.rotation().col(2) - z_axis).norm(), 0.0, 1e-3);
}

TEST(OpwIkTest, RecoversEveryConfigurationOnRandomPoses) {
  const std::uint64_t seed = 20261213;
  geometry::RandomGenerator rng(seed);
  const OpwArm& arm = Arm();
  IkResult result;
  int total_solutions = 0;
  for (int n = 0; n < 100000; ++n) {
    const ArmQ q = RandomInLimits(rng, arm);
    const geometry::RigidTransform X = OpwForward(arm.params, q);
    SolveOpwIk(arm, X, q, IkOptions{}, result);
    ASSERT_EQ(result.status, IkStatus::kSuccess) << "seed " << seed << " case " << n << " q " << Str(q);
    // The closest solution to the seed q is q itself.
    ASSERT_LE((result.solutions.front() - q).cwiseAbs().maxCoeff(), 1e-9)
        << "seed " << seed << " case " << n << " q " << Str(q) << " got "
        << Str(result.solutions.front());
    for (const ArmQ& s : result.solutions) {
      ASSERT_TRUE(arm.WithinLimits(s)) << "seed " << seed << " case " << n << " " << Str(s);
      const geometry::RigidTransform Y = OpwForward(arm.params, s);
      ASSERT_LE(Y.TranslationDistanceTo(X), 1e-9) << "seed " << seed << " case " << n << " " << Str(s);
      ASSERT_LE(Y.RotationAngleTo(X), 1e-9) << "seed " << seed << " case " << n << " " << Str(s);
    }
    total_solutions += static_cast<int>(result.solutions.size());
  }
  // Not a pass condition on its own, but a sanity check that the 2 pi variants appear.
  EXPECT_GT(total_solutions, 100000 * 2);
}

// The speed-up of issue 3 must not change any result: the same status, flag and solutions, bit
// for bit and in the same order, as the implementation before it (opw_ik_reference.h), on
// random poses with their own configuration as seed and with unrelated random seeds, with and
// without the 2 pi variants, with the cell's limits and with wide ones (more variants than the
// stack buffer holds), and at the wrist and shoulder singularities.
TEST(OpwIkTest, SameResultsBitForBitAsTheReferenceImplementation) {
  const std::uint64_t seed = 20261214;
  geometry::RandomGenerator rng(seed);
  OpwArm wide = Arm();
  // J1 over two turns, J4 and J6 over three: up to 8 x 2 x 3 x 3 = 144 solutions.
  for (const int j : {0, 3, 5}) {
    wide.lower_rad[j] = (j == 0 ? -2.0 : -3.0) * std::numbers::pi;
    wide.upper_rad[j] = (j == 0 ? 2.0 : 3.0) * std::numbers::pi;
  }
  IkResult got, want;
  IkOptions no_variants;
  no_variants.include_2pi_variants = false;
  // A coarse duplicate tolerance makes branches "close" (exercising the path where branches
  // outside the limits are solved anyway); a negative one keeps coinciding branches twice.
  IkOptions coarse, no_dedupe;
  coarse.duplicate_tolerance_rad = 0.5;
  no_dedupe.duplicate_tolerance_rad = -1.0;
  OpwArm narrow = Arm();  // J2 and J3 ranges halved: more branches outside the limits
  for (const int j : {1, 2}) {
    const double mid = 0.5 * (Arm().lower_rad[j] + Arm().upper_rad[j]);
    narrow.lower_rad[j] = mid - 0.25 * (Arm().upper_rad[j] - Arm().lower_rad[j]);
    narrow.upper_rad[j] = mid + 0.25 * (Arm().upper_rad[j] - Arm().lower_rad[j]);
  }
  auto same = [&](const OpwArm& arm, const geometry::RigidTransform& X, const ArmQ& s, const IkOptions& opt,
                  int n) {
    SolveOpwIk(arm, X, s, opt, got);
    testing::ReferenceSolveOpwIk(arm, X, s, opt, want);
    ASSERT_EQ(got.status, want.status) << "seed " << seed << " case " << n;
    ASSERT_EQ(got.wrist_singular, want.wrist_singular) << "seed " << seed << " case " << n;
    ASSERT_EQ(got.solutions.size(), want.solutions.size()) << "seed " << seed << " case " << n;
    for (std::size_t i = 0; i < got.solutions.size(); ++i) {
      for (int j = 0; j < 6; ++j) {
        // Bit-for-bit: == on doubles (no NaN can appear in a solution).
        ASSERT_EQ(got.solutions[i][j], want.solutions[i][j])
            << "seed " << seed << " case " << n << " solution " << i << " joint " << j;
      }
    }
  };
  int wide_over_64 = 0;
  for (int n = 0; n < 20000; ++n) {
    const ArmQ q = RandomInLimits(rng, Arm());
    ArmQ other = RandomInLimits(rng, Arm());
    if (n % 7 == 0) other[4] = 0.0;  // seeds at the wrist singularity
    ArmQ qs = q;
    if (n % 11 == 0) qs[4] = 0.0;  // poses at the wrist singularity
    if (n % 13 == 0) qs[4] = 1e-12;
    const geometry::RigidTransform X = OpwForward(Arm().params, qs);
    same(Arm(), X, qs, IkOptions{}, n);
    same(Arm(), X, other, IkOptions{}, n);
    same(Arm(), X, other, no_variants, n);
    same(wide, X, other, IkOptions{}, n);
    if (got.solutions.size() > 64) ++wide_over_64;
    if (n % 4 == 0) {
      same(Arm(), X, other, coarse, n);
      same(narrow, X, other, coarse, n);
      same(narrow, X, other, IkOptions{}, n);
      same(Arm(), X, other, no_dedupe, n);
    }
  }
  EXPECT_GT(wide_over_64, 0);  // the heap path was exercised
  // Shoulder singularity (wrist centre on the J1 axis), unreachable and malformed poses.
  const geometry::RigidTransform on_axis(geometry::RotX(std::numbers::pi),
                                         Eigen::Vector3d(0, 0, Arm().params.c1 + 0.3 + Arm().params.c4));
  same(Arm(), on_axis, ArmQ::Zero(), IkOptions{}, -1);
  same(Arm(), geometry::RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(2, 0, 0.4)), ArmQ::Zero(),
       IkOptions{}, -2);
  same(Arm(), OpwForward(Arm().params, ArmQ::Zero()), ArmQ::Zero(), IkOptions{}, -3);
  // The arm stretched (elbow branches coincide), with and without deduplication.
  ArmQ stretched;
  stretched << 0.3, 0.2, -std::atan2(Arm().params.a2, Arm().params.c3) - std::numbers::pi / 2, 0.5, 0.7, -0.2;
  for (const IkOptions& o : {IkOptions{}, coarse, no_dedupe}) {
    same(Arm(), OpwForward(Arm().params, stretched), stretched, o, -4);
    same(narrow, OpwForward(Arm().params, stretched), stretched, o, -5);
  }
}

TEST(OpwIkTest, FindsAllEightBranchesForAGenericPose) {
  // A pose well inside the workspace, away from every singularity: with the limits removed
  // there are 8 distinct branches (plus 2 pi variants when enabled).
  OpwArm free = Arm();
  free.lower_rad.setConstant(-std::numbers::pi);
  free.upper_rad.setConstant(std::numbers::pi);
  ArmQ q;
  q << 0.3, 0.2, -0.4, 0.5, 0.7, -0.2;
  const geometry::RigidTransform X = OpwForward(free.params, q);
  IkOptions opt;
  opt.include_2pi_variants = false;
  const IkResult r = SolveOpwIk(free, X, q, opt);
  ASSERT_EQ(r.status, IkStatus::kSuccess);
  EXPECT_EQ(r.solutions.size(), 8u);
  for (const ArmQ& s : r.solutions) {
    const geometry::RigidTransform Y = OpwForward(free.params, s);
    EXPECT_LE(Y.TranslationDistanceTo(X), 1e-9);
    EXPECT_LE(Y.RotationAngleTo(X), 1e-9);
  }
}

TEST(OpwIkTest, UnreachablePosesReturnAStatusAndNoSolution) {
  const OpwArm& arm = Arm();
  // Far outside the reach.
  const geometry::RigidTransform far(Eigen::Matrix3d::Identity(), Eigen::Vector3d(2.0, 0, 0.4));
  IkResult r = SolveOpwIk(arm, far, ArmQ::Zero());
  EXPECT_EQ(r.status, IkStatus::kUnreachable);
  EXPECT_TRUE(r.solutions.empty());
  // Just beyond the maximum reach along the stretched arm.
  const double reach = arm.params.reach_m();
  geometry::RigidTransform just_out(Eigen::Matrix3d::Identity(),
                                    Eigen::Vector3d(0, 0, arm.params.c1 + reach + 1e-6 + arm.params.c4));
  r = SolveOpwIk(arm, just_out, ArmQ::Zero());
  EXPECT_EQ(r.status, IkStatus::kUnreachable);
  EXPECT_TRUE(r.solutions.empty());
  // Non-finite and non-rotation inputs.
  geometry::RigidTransform nan_pose(Eigen::Matrix3d::Identity(),
                                    Eigen::Vector3d(std::nan(""), 0, 0.5));
  r = SolveOpwIk(arm, nan_pose, ArmQ::Zero());
  EXPECT_EQ(r.status, IkStatus::kInvalidInput);
  EXPECT_TRUE(r.solutions.empty());
  geometry::RigidTransform skew(2.0 * Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.4, 0, 0.5));
  r = SolveOpwIk(arm, skew, ArmQ::Zero());
  EXPECT_EQ(r.status, IkStatus::kInvalidInput);
}

TEST(OpwIkTest, ReachablePositionOutsideTheLimitsSaysSo) {
  // J1 = 175 deg is outside +-170: the pose is reachable only by other branches; with a J1
  // range shrunk to [-10, 10] deg nothing is left.
  OpwArm narrow = Arm();
  narrow.lower_rad[0] = Deg(-10);
  narrow.upper_rad[0] = Deg(10);
  ArmQ q;
  q << Deg(90), 0.3, -0.5, 0.2, 0.6, 0.1;
  const geometry::RigidTransform X = OpwForward(narrow.params, q);
  const IkResult r = SolveOpwIk(narrow, X, q);
  EXPECT_EQ(r.status, IkStatus::kOutsideLimits);
  EXPECT_TRUE(r.solutions.empty());
}

TEST(OpwIkTest, WristSingularityGivesSolutionsThatKeepTheSeedJ4) {
  const OpwArm& arm = Arm();
  ArmQ q;
  q << 0.2, 0.1, -0.3, 0.0, 0.0, 0.0;  // q5 = 0: only q4 + q6 is defined
  const geometry::RigidTransform X = OpwForward(arm.params, q);
  ArmQ seed = q;
  seed[3] = 0.7;  // the seed's J4
  const IkResult r = SolveOpwIk(arm, X, seed);
  ASSERT_EQ(r.status, IkStatus::kSuccess);
  EXPECT_TRUE(r.wrist_singular);
  EXPECT_NEAR(r.solutions.front()[3], 0.7, 1e-9);
  EXPECT_NEAR(r.solutions.front()[5], -0.7, 1e-9);
  for (const ArmQ& s : r.solutions) {
    const geometry::RigidTransform Y = OpwForward(arm.params, s);
    EXPECT_LE(Y.TranslationDistanceTo(X), 1e-9);
    EXPECT_LE(Y.RotationAngleTo(X), 1e-9);
    EXPECT_TRUE(arm.WithinLimits(s));
  }
  // q = 0 itself (the all-zero home is wrist-singular).
  const IkResult z = SolveOpwIk(arm, OpwForward(arm.params, ArmQ::Zero()), ArmQ::Zero());
  ASSERT_EQ(z.status, IkStatus::kSuccess);
  EXPECT_LE(z.solutions.front().cwiseAbs().maxCoeff(), 1e-9);
}

TEST(OpwIkTest, IncludesTheTwoPiVariantsOfJ4AndJ6WithinLimits) {
  const OpwArm& arm = Arm();
  ArmQ q;
  q << 0.1, 0.2, -0.3, 2.0, 0.6, 0.4;  // J4 2 - 2 pi = -4.28 is within +-270 deg
  const IkResult r = SolveOpwIk(arm, OpwForward(arm.params, q), q);
  ASSERT_EQ(r.status, IkStatus::kSuccess);
  bool j4_variant = false, j6_plus = false, j6_minus = false;
  for (const ArmQ& s : r.solutions) {
    if ((s.head<3>() - q.head<3>()).norm() > 1e-9 || std::abs(s[4] - q[4]) > 1e-9) continue;
    if (std::abs(s[3] - (q[3] - 2 * std::numbers::pi)) < 1e-9) j4_variant = true;
    if (std::abs(s[5] - (q[5] + 2 * std::numbers::pi)) < 1e-9) j6_plus = true;
    if (std::abs(s[5] - (q[5] - 2 * std::numbers::pi)) < 1e-9) j6_minus = true;
  }
  EXPECT_TRUE(j4_variant);
  EXPECT_FALSE(j6_plus);  // 0.4 + 2 pi is beyond +360 deg
  EXPECT_TRUE(j6_minus);
}

TEST(OpwIkTest, ClosestBranchMovesContinuouslyAlongAStraightLine) {
  const OpwArm& arm = Arm();
  ArmQ q;
  q << 0.1, 0.3, -0.2, 0.4, 0.8, -0.3;
  const geometry::RigidTransform X0 = OpwForward(arm.params, q);
  const Eigen::Vector3d step(0.0, 0.25 / 500, -0.15 / 500);  // a 0.29 m line in 500 steps
  ArmQ seed = q;
  for (int i = 1; i <= 500; ++i) {
    geometry::RigidTransform X = X0;
    X.set_translation(X0.translation() + i * step);
    const IkResult r = SolveOpwIk(arm, X, seed);
    ASSERT_EQ(r.status, IkStatus::kSuccess) << "step " << i;
    const ArmQ& next = r.solutions.front();
    // 0.58 mm per step: no joint may jump by more than a few milliradians.
    ASSERT_LE((next - seed).cwiseAbs().maxCoeff(), 0.01) << "step " << i << " " << Str(seed)
                                                          << " -> " << Str(next);
    seed = next;
  }
}

}  // namespace
}  // namespace rebarcell::kinematics
