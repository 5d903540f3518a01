#include "core/kinematics/sampling.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "tests/core/kinematics/test_util.h"

namespace rebarcell::kinematics {
namespace {

using testing::DefaultCell;

// TCP pointing straight down (tool z = -z of the cell) at `p`.
geometry::RigidTransform Down(const Eigen::Vector3d& p) {
  return geometry::RigidTransform(geometry::RotX(std::numbers::pi), p);
}

TEST(SamplingTest, DrawsMatchBetaAndTriangularWithinSamplingError) {
  const std::uint64_t seed = 1234;
  RandomGenerator rng(seed);
  const double reach = 0.7035;
  const int n = 100000;
  double sr = 0, sdz = 0;
  const double phi0 = 0.7;
  const double xs[] = {phi0 - 2.0, phi0 - 0.5, phi0, phi0 + 1.0};
  int below[4] = {0, 0, 0, 0};
  for (int i = 0; i < n; ++i) {
    const BaseOffsetDraw d = DrawBaseOffset(rng, reach, phi0);
    sr += d.r_m / reach;
    sdz += d.dz;
    ASSERT_GE(d.offset_m.z(), 0.0);
    ASSERT_NEAR(d.offset_m.norm(), d.r_m, 1e-12);
    for (int k = 0; k < 4; ++k) below[k] += d.phi_rad <= xs[k];
  }
  // Beta(1.5, 2.5): mean 0.375, sd sqrt(0.046875).
  EXPECT_NEAR(sr / n, 0.375, 5 * std::sqrt(0.046875 / n)) << "seed " << seed;
  EXPECT_NEAR(sdz / n, 0.5, 5 * std::sqrt(1.0 / 12 / n)) << "seed " << seed;
  const double pi = std::numbers::pi;
  for (int k = 0; k < 4; ++k) {
    const double t = xs[k] - phi0;  // triangular(-pi, pi, 0)
    const double F = t <= 0 ? (t + pi) * (t + pi) / (2 * pi * pi) : 1 - (pi - t) * (pi - t) / (2 * pi * pi);
    EXPECT_NEAR(static_cast<double>(below[k]) / n, F, 5 * std::sqrt(F * (1 - F) / n) + 1e-12)
        << "seed " << seed << " phi " << xs[k];
  }
  // Without a preferred direction phi is uniform on [-pi, pi).
  int positive = 0;
  for (int i = 0; i < n; ++i) positive += DrawBaseOffset(rng, reach, std::nullopt).phi_rad > 0;
  EXPECT_NEAR(static_cast<double>(positive) / n, 0.5, 5 * 0.5 / std::sqrt(n)) << "seed " << seed;
}

TEST(SamplingTest, SampledBaseIsAboveItsTargetInsideTravelAndReachesIt) {
  const CellModel& cell = DefaultCell();
  const CellQ home = cell.home();
  const geometry::RigidTransform target = Down({1.4, 1.5, 0.62});
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    RandomGenerator rng(seed);
    const CellSample s = SampleForTarget(cell, home, 0, target, SamplingParams{}, rng);
    ASSERT_EQ(s.status, SampleStatus::kSuccess) << "seed " << seed << ": " << s.reason;
    EXPECT_TRUE(cell.IsValidState(s.q)) << "seed " << seed;
    const geometry::RigidTransform X = cell.X_CellTcp(s.q, 0);
    EXPECT_LE(X.TranslationDistanceTo(target), 1e-9) << "seed " << seed;
    EXPECT_LE(X.RotationAngleTo(target), 1e-9) << "seed " << seed;
    const auto frames = cell.ComputeRobotFrames(0, CellModel::RobotJoints(s.q, 0));
    EXPECT_GT(frames[Frame::kBase].translation().z(), target.translation().z()) << "seed " << seed;
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(s.q[k], cell.joint_limits()[k].lower) << "seed " << seed;
      EXPECT_LE(s.q[k], cell.joint_limits()[k].upper) << "seed " << seed;
    }
    // The others stay still.
    EXPECT_EQ(s.q.tail<18>(), home.tail<18>()) << "seed " << seed;
    ASSERT_EQ(s.arm_solutions.size(), 1u);
    EXPECT_EQ(s.arm_solutions[0].front(), s.q.segment<6>(3));
  }
}

TEST(SamplingTest, SameSeedGivesTheSameSample) {
  const CellModel& cell = DefaultCell();
  const geometry::RigidTransform target = Down({1.4, 1.5, 0.62});
  RandomGenerator a(77), b(77);
  const CellSample sa = SampleForTarget(cell, cell.home(), 0, target, SamplingParams{}, a);
  const CellSample sb = SampleForTarget(cell, cell.home(), 0, target, SamplingParams{}, b);
  ASSERT_EQ(sa.status, SampleStatus::kSuccess);
  EXPECT_EQ(sa.q, sb.q);
  EXPECT_EQ(sa.tries, sb.tries);
}

TEST(SamplingTest, BothPlacersOnOneBarWithTheTyingRobotSafeBetweenThem) {
  const CellModel& cell = DefaultCell();
  SamplingParams params;
  params.others[1] = OtherRobotMode::kSafePosition;
  const std::vector<RobotTarget> targets = {{0, Down({2.0, 1.4, 0.62})}, {2, Down({3.3, 1.4, 0.62})}};
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    RandomGenerator rng(seed);
    const CellSample s = SampleForTargets(cell, cell.home(), targets, params, rng);
    ASSERT_EQ(s.status, SampleStatus::kSuccess) << "seed " << seed << ": " << s.reason;
    EXPECT_TRUE(cell.IsValidState(s.q)) << "seed " << seed;
    EXPECT_DOUBLE_EQ(s.q[CellJointIndex(1, 0)], 0.5 * (s.q[CellJointIndex(0, 0)] + s.q[CellJointIndex(2, 0)]));
    EXPECT_DOUBLE_EQ(s.q[CellJointIndex(1, 2)], cell.description().safe.gantry_z_m);
    for (const RobotTarget& t : targets) {
      EXPECT_LE(cell.X_CellTcp(s.q, t.robot).TranslationDistanceTo(t.X_CellTcp), 1e-9) << "seed " << seed;
    }
  }
}

TEST(SamplingTest, OrderBlockedAndUnreachableTargetsExhaustWithAReason) {
  const CellModel& cell = DefaultCell();
  RandomGenerator rng(5);
  SamplingParams params;
  params.max_tries = 50;
  // Far below the floor: nothing can reach it.
  CellSample s = SampleForTarget(cell, cell.home(), 0, Down({1.4, 1.5, -1.0}), params, rng);
  EXPECT_EQ(s.status, SampleStatus::kExhausted);
  EXPECT_NE(s.reason.find("50 tries"), std::string::npos) << s.reason;
  // Robot 1 at the far end of the cell, behind robot 2 which stays still at x = 2.8.
  s = SampleForTarget(cell, cell.home(), 0, Down({4.5, 1.5, 0.62}), params, rng);
  EXPECT_EQ(s.status, SampleStatus::kExhausted);
  EXPECT_NE(s.reason.find("gantry order"), std::string::npos) << s.reason;
  // Bad robot index.
  s = SampleForTargets(cell, cell.home(), {{0, Down({1, 1, 1})}, {0, Down({1, 1, 1})}}, params, rng);
  EXPECT_EQ(s.status, SampleStatus::kInvalidInput);
}

TEST(SamplingTest, JointSpaceSamplesRespectLimitsAndOrder) {
  const CellModel& cell = DefaultCell();
  const std::uint64_t seed = 3;
  RandomGenerator rng(seed);
  for (int n = 0; n < 2000; ++n) {
    const CellSample s = SampleJointSpace(cell, cell.home(), {0, 1, 2}, SamplingParams{}, rng);
    ASSERT_EQ(s.status, SampleStatus::kSuccess) << "seed " << seed << " case " << n << ": " << s.reason;
    ASSERT_TRUE(cell.IsValidState(s.q)) << "seed " << seed << " case " << n;
  }
  // Sampling only robot 2 (index 1) keeps the others.
  const CellSample s = SampleJointSpace(cell, cell.home(), {1}, SamplingParams{}, rng);
  ASSERT_EQ(s.status, SampleStatus::kSuccess) << s.reason;
  EXPECT_EQ(s.q.head<9>(), cell.home().head<9>());
  EXPECT_EQ(s.q.tail<9>(), cell.home().tail<9>());
}

TEST(SamplingTest, SolveArmAtGantryMatchesTheCellForwardKinematics) {
  const CellModel& cell = DefaultCell();
  RobotQ q;
  q << 2.0, 1.2, 1.8, 0.3, 0.4, -0.2, 0.5, -0.9, 0.1;
  const geometry::RigidTransform X = cell.X_CellTcp(1, q);
  const IkResult r = SolveArmAtGantry(cell, 1, q.head<3>(), X, q.tail<6>());
  ASSERT_EQ(r.status, IkStatus::kSuccess);
  EXPECT_LE((r.solutions.front() - q.tail<6>()).cwiseAbs().maxCoeff(), 1e-9);
}

}  // namespace
}  // namespace rebarcell::kinematics
