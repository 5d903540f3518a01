#include "core/kinematics/cell_model.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "core/geometry/random_generator.h"
#include "tests/core/kinematics/test_util.h"

namespace rebarcell::kinematics {
namespace {

using testing::DefaultCell;

TEST(CellModelTest, HasTwentySevenJointsInTheDocumentedOrder) {
  const CellModel& cell = DefaultCell();
  EXPECT_EQ(cell.joint_name(0), "robot_1.gantry_x");
  EXPECT_EQ(cell.joint_name(3), "robot_1.joint_1");
  EXPECT_EQ(cell.joint_name(9), "robot_2.gantry_x");
  EXPECT_EQ(cell.joint_name(26), "robot_3.joint_6");
  // Travel and arm limits from ARCHITECTURE §4.
  EXPECT_DOUBLE_EQ(cell.joint_limits()[0].lower, 0.0);
  EXPECT_DOUBLE_EQ(cell.joint_limits()[0].upper, 5.6);
  EXPECT_DOUBLE_EQ(cell.joint_limits()[CellJointIndex(1, 2)].lower, 1.25);
  EXPECT_DOUBLE_EQ(cell.joint_limits()[CellJointIndex(1, 2)].upper, 2.05);
  EXPECT_NEAR(cell.joint_limits()[CellJointIndex(2, 4)].upper, 135.0 * std::numbers::pi / 180, 1e-15);
  EXPECT_NEAR(cell.joint_limits()[CellJointIndex(2, 4)].max_speed, 240.0 * std::numbers::pi / 180,
              1e-15);
  EXPECT_EQ(cell.robot(0).role, RobotRole::kPlace);
  EXPECT_EQ(cell.robot(1).role, RobotRole::kTie);
  EXPECT_EQ(cell.robot(2).role, RobotRole::kPlace);
  EXPECT_NEAR(cell.robot(0).tool.X_Tool0Tcp.translation().z(), 0.16, 1e-15);
  EXPECT_NEAR(cell.robot(1).tool.X_Tool0Tcp.translation().z(), 0.30, 1e-15);
  EXPECT_NEAR(cell.robot(1).tool.capsules.at(0).radius_m, 0.045, 1e-15);
}

TEST(CellModelTest, ArmsHangUpsideDownFromTheirGantry) {
  const CellModel& cell = DefaultCell();
  RobotQ q = RobotQ::Zero();
  q.head<3>() = Eigen::Vector3d(1.0, 2.0, 2.0);
  const RobotFrames f = cell.ComputeRobotFrames(0, q);
  // Base z points down in the cell.
  EXPECT_NEAR((f[Frame::kBase].rotation().col(2) + Eigen::Vector3d::UnitZ()).norm(), 0, 1e-12);
  // tool0 at q = 0: base-frame (0.433, 0, 0.7911) turned 180 deg about x.
  EXPECT_NEAR((f[Frame::kTool0].translation() - Eigen::Vector3d(1.433, 2.0, 2.0 - 0.7911)).norm(), 0,
              1e-12);
  // Gripper TCP 0.16 further along tool0 z (= +x of the cell here).
  EXPECT_NEAR((f[Frame::kTcp].translation() - Eigen::Vector3d(1.593, 2.0, 2.0 - 0.7911)).norm(), 0,
              1e-12);
  EXPECT_TRUE(f[Frame::kTcp].IsNearlyEqualTo(cell.X_CellTcp(0, q), 1e-12, 1e-12));
  // Link frame origins at q = 0 (irb1200.md §3.2), in the base frame.
  const auto links = cell.ArmLinkFramesInBase(0, ArmQ::Zero());
  EXPECT_NEAR((links[3].translation() - Eigen::Vector3d(0, 0, 0.7491)).norm(), 0, 1e-12);
  EXPECT_NEAR((links[5].translation() - Eigen::Vector3d(0.351, 0, 0.7911)).norm(), 0, 1e-12);
  EXPECT_NEAR((links[6].translation() - Eigen::Vector3d(0.433, 0, 0.7911)).norm(), 0, 1e-12);
  // Bridge follows x only.
  EXPECT_NEAR((f[Frame::kBridge].translation() - Eigen::Vector3d(1.0, 0, 0)).norm(), 0, 1e-15);
}

TEST(CellModelTest, UrdfChainAndClosedFormAgreeOnRandomStates) {
  const CellModel& cell = DefaultCell();
  const std::uint64_t seed = 7;
  geometry::RandomGenerator rng(seed);
  for (int n = 0; n < 2000; ++n) {
    CellQ q;
    for (int i = 0; i < kCellDof; ++i) {
      q[i] = rng.Uniform(cell.joint_limits()[i].lower, cell.joint_limits()[i].upper);
    }
    const auto frames = cell.ComputeFrames(q);
    for (int r = 0; r < kNumRobots; ++r) {
      ASSERT_TRUE(frames[r][Frame::kTcp].IsNearlyEqualTo(cell.X_CellTcp(q, r), 1e-12, 1e-12))
          << "seed " << seed << " case " << n << " robot " << r + 1;
    }
  }
}

TEST(CellModelTest, CheckStateReportsLimitsAndGantryOrder) {
  const CellModel& cell = DefaultCell();
  CellQ q = cell.home();
  EXPECT_TRUE(cell.CheckState(q).empty());
  q[CellJointIndex(1, 7)] = 2.4;  // robot 2 J5 beyond 130 deg
  q[CellJointIndex(1, 0)] = q[CellJointIndex(0, 0)] + 0.3;  // robot 2 only 0.3 m from robot 1
  const auto v = cell.CheckState(q);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0].kind, StateViolation::Kind::kJointLimit);
  EXPECT_EQ(v[0].joint, CellJointIndex(1, 7));
  EXPECT_NE(v[0].message.find("robot 2 joint_5"), std::string::npos) << v[0].message;
  EXPECT_EQ(v[1].kind, StateViolation::Kind::kGantryOrder);
  EXPECT_EQ(v[1].robot, 1);
  EXPECT_FALSE(cell.GantryOrderOk(q));
  q = cell.home();
  q[CellJointIndex(2, 0)] = q[CellJointIndex(1, 0)] + 0.4000001;  // just above the separation
  EXPECT_TRUE(cell.GantryOrderOk(q));
  q[CellJointIndex(2, 0)] = q[CellJointIndex(1, 0)] + 0.3999999;  // just below: no tolerance
  EXPECT_FALSE(cell.GantryOrderOk(q));
  q[5] = std::nan("");
  EXPECT_EQ(cell.CheckState(q).at(0).kind, StateViolation::Kind::kNotFinite);
}

TEST(CellModelTest, HomeHasTheRobotsHighApartAndFolded) {
  const CellModel& cell = DefaultCell();
  const CellQ q = cell.home();
  for (int r = 0; r < kNumRobots; ++r) {
    EXPECT_DOUBLE_EQ(q[CellJointIndex(r, 2)], 2.05) << "robot " << r + 1;
  }
  EXPECT_GE(q[CellJointIndex(1, 0)] - q[CellJointIndex(0, 0)], 1.0);
  EXPECT_GE(q[CellJointIndex(2, 0)] - q[CellJointIndex(1, 0)], 1.0);
}

TEST(CellModelTest, MiddleRobotSafePositionIsBetweenTheOuterTwo) {
  const CellModel& cell = DefaultCell();
  CellQ q = cell.home();
  q[CellJointIndex(0, 0)] = 0.4;
  q[CellJointIndex(2, 0)] = 3.0;
  q[CellJointIndex(1, 2)] = 1.3;
  const CellQ s = cell.WithSafePosition(q, 1);
  EXPECT_DOUBLE_EQ(s[CellJointIndex(1, 0)], 1.7);
  EXPECT_DOUBLE_EQ(s[CellJointIndex(1, 2)], 2.05);
  EXPECT_TRUE(cell.IsValidState(s));
  const CellQ s0 = cell.WithSafePosition(q, 0);  // an outer robot keeps its x
  EXPECT_DOUBLE_EQ(s0[CellJointIndex(0, 0)], 0.4);
  EXPECT_DOUBLE_EQ(s0[CellJointIndex(0, 2)], 2.05);
}

model::Rebar StraightBar(int id, Eigen::Vector3d a, Eigen::Vector3d b, double d) {
  model::Rebar bar;
  bar.id = model::RebarId(id);
  bar.diameter_m = d;
  bar.centerline_Rebar.vertices = {a, b};
  bar.centerline_Rebar.bend_radius_m = {0, 0};
  return bar;
}

TEST(CellModelTest, DefaultCagePlacementTurnsTheLongSideAlongXAndSitsOnSpacers) {
  const CellModel& cell = DefaultCell();
  model::Cage cage;
  cage.name = "test";
  // Two long bars along the cage's y axis, 2 m long, 0.3 m apart, at z = 0.5 and 0.6 (cage
  // frame), and a short cross bar: the longest extent is along cage y.
  cage.bars.push_back(StraightBar(1, {0, 0, 0.5}, {0, 2, 0.5}, 0.012));
  cage.bars.push_back(StraightBar(2, {0.3, 0, 0.6}, {0.3, 2, 0.6}, 0.012));
  cage.bars.push_back(StraightBar(3, {0, 1, 0.512}, {0.3, 1, 0.512}, 0.010));
  const geometry::RigidTransform X = DefaultCagePlacement(cell, cage);
  // Rotated by +-90 deg about z only.
  EXPECT_NEAR(std::abs(X.rotation()(2, 2)), 1.0, 1e-12);
  EXPECT_NEAR(std::abs((X.rotation() * Eigen::Vector3d::UnitY()).x()), 1.0, 1e-12);
  // Lowest bar surface 30 mm above the table top (0.45).
  EXPECT_NEAR((X * Eigen::Vector3d(0, 0, 0.5)).z() - 0.006, 0.45 + 0.03, 1e-12);
  // Centred on the table top (2.8, 1.7).
  const Eigen::Vector3d c = X * Eigen::Vector3d(0.15, 1.0, 0.5);
  EXPECT_NEAR(c.x(), 2.8, 1e-9);
  EXPECT_NEAR(c.y(), 1.7, 1e-9);
  // A cage already long along x keeps its orientation.
  model::Cage along_x;
  along_x.bars.push_back(StraightBar(1, {0, 0, 0}, {3, 0, 0}, 0.012));
  along_x.bars.push_back(StraightBar(2, {0, 0.25, 0}, {3, 0.25, 0}, 0.012));
  const geometry::RigidTransform Y = DefaultCagePlacement(cell, along_x);
  EXPECT_NEAR((Y.rotation() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  EXPECT_THROW(DefaultCagePlacement(cell, model::Cage{}), std::invalid_argument);
}

// A cage on supports of its own that reach lower than the bars' spacers (a jig) stands on them;
// supports inside the cage (chairs between two mats) leave the placement alone.
TEST(CellModelTest, DefaultCagePlacementStandsACageOnItsOwnLowSupports) {
  const CellModel& cell = DefaultCell();
  model::Cage cage;
  cage.bars.push_back(StraightBar(1, {0, 0, 0.5}, {3, 0, 0.5}, 0.012));
  cage.bars.push_back(StraightBar(2, {0, 0.25, 0.5}, {3, 0.25, 0.5}, 0.012));
  model::Support chair;
  chair.X_CageSupport = geometry::RigidTransform(Eigen::Vector3d(1.5, 0.125, 0.55));
  chair.size_m = Eigen::Vector3d(0.04, 0.04, 0.08);
  cage.supports.push_back(chair);
  EXPECT_NEAR((DefaultCagePlacement(cell, cage) * Eigen::Vector3d(0, 0, 0.5)).z() - 0.006, 0.45 + 0.03, 1e-12);
  model::Support post;  // from z = 0 to 0.4 in the cage frame, under the bar ends
  post.X_CageSupport = geometry::RigidTransform(Eigen::Vector3d(-0.1, 0.125, 0.2));
  post.size_m = Eigen::Vector3d(0.04, 0.25, 0.4);
  cage.supports.push_back(post);
  const geometry::RigidTransform X = DefaultCagePlacement(cell, cage);
  EXPECT_NEAR((X * Eigen::Vector3d(0, 0, 0)).z(), 0.45, 1e-12);  // the post's foot on the table
  EXPECT_NEAR((X * Eigen::Vector3d(0, 0, 0.5)).z() - 0.006, 0.45 + 0.494, 1e-12);
}

}  // namespace
}  // namespace rebarcell::kinematics
