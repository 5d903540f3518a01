// The three interpolation modes of seed §6.3 on the default cell (collision checks replaced by
// a counter, so that the kinematics alone is tested): mode 3 keeps both grips on the bar, mode 2
// keeps the TCP on its line, mode 1 is linear in joints; failures name the step and the reason.
#include "core/planning/interpolation.h"

#include <gtest/gtest.h>

#include "core/geometry/random_generator.h"
#include "core/planning/gantry_sampling.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

using geometry::RigidTransform;

struct Carry {
  Waypoint start;
  RigidTransform X_BarGrip[3];
};

// A 2 m bar above the table with both placing robots on their grips (found by workspace
// sampling with a fixed seed).
Carry MakeCarry(const kinematics::CellModel& cell) {
  Carry c;
  c.start.q = cell.home();
  c.start.X_CellBar = RigidTransform(Eigen::Vector3d(2.0, 1.7, 0.9));
  c.X_BarGrip[0] = RigidTransform(geometry::RotX(M_PI), Eigen::Vector3d(0.3, 0, 0));
  c.X_BarGrip[2] = RigidTransform(geometry::RotX(M_PI), Eigen::Vector3d(1.8, 0, 0));
  geometry::RandomGenerator rng(7);
  for (int r : {0, 2}) {
    const RigidTransform X_grip = c.start.X_CellBar * c.X_BarGrip[r];
    for (int s = 0; s < 1000; ++s) {
      const auto g = SampleGantry(cell, r, X_grip, r == 0 ? M_PI : 0.0, 1.5, 2.5, rng);
      if (!g) continue;
      const auto arm = SolveArmIk(cell, r, *g, X_grip, c.start.q.segment<6>(RobotOffset(r) + 3));
      if (!arm) continue;
      c.start.q.segment<3>(RobotOffset(r)) = *g;
      c.start.q.segment<6>(RobotOffset(r) + 3) = *arm;
      break;
    }
  }
  c.start.q = cell.WithSafePosition(c.start.q, 1);
  return c;
}

TEST(InterpolationTest, BarCarryKeepsBothGripsOnTheBar) {
  const auto cell = testing::DefaultCell();
  const Carry c = MakeCarry(*cell);
  for (int r : {0, 2}) {
    ASSERT_LT(cell->X_CellTcp(c.start.q, r).TranslationDistanceTo(c.start.X_CellBar * c.X_BarGrip[r]), 1e-9)
        << "no start configuration for robot " << r + 1;
  }
  const RigidTransform X_goal(geometry::RotZ(0.25), Eigen::Vector3d(2.2, 1.6, 0.85));
  std::vector<CarryGrip> grips;
  for (int r : {0, 2}) {
    const Eigen::Vector3d dg = (X_goal * c.X_BarGrip[r]).translation() -
                               (c.start.X_CellBar * c.X_BarGrip[r]).translation();
    grips.push_back({r, c.X_BarGrip[r], Eigen::Vector3d(c.start.q.segment<3>(RobotOffset(r)) + dg)});
  }
  int edges = 0;
  const EdgeCheck count = [&](const Waypoint&, const Waypoint&) -> std::optional<std::string> {
    ++edges;
    return std::nullopt;
  };
  const InterpolationParams params;
  const InterpolationResult res = InterpolateBarCarry(*cell, c.start, X_goal, grips, 2.0, params,
                                                      count, [&](CellQ& q) { q = cell->WithSafePosition(q, 1); });
  ASSERT_TRUE(res.ok()) << ToString(res.failure) << " at step " << res.failed_step << ": " << res.detail;
  EXPECT_EQ(edges + 1, static_cast<int>(res.waypoints.size()));
  EXPECT_TRUE(res.waypoints.back().X_CellBar.IsNearlyEqualTo(X_goal, 1e-12, 1e-12));
  for (std::size_t i = 0; i < res.waypoints.size(); ++i) {
    const Waypoint& w = res.waypoints[i];
    for (int r : {0, 2}) {
      const RigidTransform X_grip = w.X_CellBar * c.X_BarGrip[r];
      const RigidTransform X_tcp = cell->X_CellTcp(w.q, r);
      EXPECT_LE(X_tcp.TranslationDistanceTo(X_grip), 0.0005 * 1e-3) << "step " << i;
      EXPECT_LE(X_tcp.RotationAngleTo(X_grip), 1e-9) << "step " << i;
    }
    if (i > 0) {
      const Waypoint& p = res.waypoints[i - 1];
      // Resolution: bar points move at most 5 mm per step (lever 2 m), arms continuous.
      EXPECT_LE(p.X_CellBar.TranslationDistanceTo(w.X_CellBar), params.max_step_m + 1e-12);
      EXPECT_LE(p.X_CellBar.RotationAngleTo(w.X_CellBar) * 2.0, params.max_step_m + 1e-12);
      EXPECT_LE((w.q - p.q).cwiseAbs().maxCoeff(), params.max_joint_jump_rad);
      // The middle robot stays at its safe place between the outer two.
      EXPECT_NEAR(w.q[RobotOffset(1)], 0.5 * (w.q[RobotOffset(0)] + w.q[RobotOffset(2)]), 1e-12);
    }
  }
}

TEST(InterpolationTest, LinearTcpStaysOnItsLineAndStopsWhereIkFails) {
  const auto cell = testing::DefaultCell();
  const Carry c = MakeCarry(*cell);
  const RigidTransform X0 = cell->X_CellTcp(c.start.q, 0);
  const RigidTransform X1 = X0 * RigidTransform(geometry::RotZ(0.3), Eigen::Vector3d(0, 0, -0.08));
  const EdgeCheck ok = [](const Waypoint&, const Waypoint&) { return std::optional<std::string>(); };
  const InterpolationResult res = InterpolateLinearTcp(
      *cell, c.start, {{0, c.start.q.segment<3>(RobotOffset(0)), X1}}, InterpolationParams{}, ok);
  ASSERT_TRUE(res.ok()) << res.detail;
  const Eigen::Vector3d dir = (X1.translation() - X0.translation()).normalized();
  for (const Waypoint& w : res.waypoints) {
    const Eigen::Vector3d p = cell->X_CellTcp(w.q, 0).translation() - X0.translation();
    EXPECT_LE((p - p.dot(dir) * dir).norm(), 1e-9);
  }
  EXPECT_LE(cell->X_CellTcp(res.waypoints.back().q, 0).TranslationDistanceTo(X1), 1e-9);
  // A goal 3 m away with the gantry fixed: IK fails part-way, at a reported step.
  const RigidTransform X_far(X0.rotation(), X0.translation() + Eigen::Vector3d(0, 0, -3.0));
  const InterpolationResult far = InterpolateLinearTcp(
      *cell, c.start, {{0, c.start.q.segment<3>(RobotOffset(0)), X_far}}, InterpolationParams{}, ok);
  EXPECT_EQ(far.failure, InterpolationFailure::kNoIk);
  EXPECT_GT(far.failed_step, 1);
  EXPECT_EQ(static_cast<int>(far.waypoints.size()), far.failed_step);
}

TEST(InterpolationTest, JointModeIsLinearAndReportsTheCollidingStep) {
  const auto cell = testing::DefaultCell();
  const Carry c = MakeCarry(*cell);
  const CellQ goal = cell->home();
  int calls = 0;
  const EdgeCheck blocked_at_5 = [&](const Waypoint&, const Waypoint&) -> std::optional<std::string> {
    if (++calls == 5) return std::string("robot 1 link_3 vs table");
    return std::nullopt;
  };
  const InterpolationResult res = InterpolateJoint(*cell, c.start, goal, InterpolationParams{}, blocked_at_5);
  EXPECT_EQ(res.failure, InterpolationFailure::kCollision);
  EXPECT_EQ(res.failed_step, 5);
  EXPECT_EQ(res.detail, "robot 1 link_3 vs table");
  const EdgeCheck ok = [](const Waypoint&, const Waypoint&) { return std::optional<std::string>(); };
  const InterpolationResult full = InterpolateJoint(*cell, c.start, goal, InterpolationParams{}, ok);
  ASSERT_TRUE(full.ok());
  EXPECT_EQ(full.waypoints.back().q, goal);
  for (std::size_t i = 1; i < full.waypoints.size(); ++i) {
    const CellQ d = full.waypoints[i].q - full.waypoints[i - 1].q;
    for (int r = 0; r < 3; ++r) {
      EXPECT_LE(d.segment<3>(RobotOffset(r)).cwiseAbs().maxCoeff(), 0.005 + 1e-12);
      EXPECT_LE(d.segment<6>(RobotOffset(r) + 3).cwiseAbs().maxCoeff(), M_PI / 180 + 1e-12);
    }
  }
}

}  // namespace
}  // namespace rebarcell::planning
