// StateQuery::supports_present: cage supports absent from the mask are checked against nothing;
// an empty mask keeps every support (the behaviour before the mask existed). Both checkers.

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/collision/collision_queries.h"
#include "tests/core/collision/hand_cell.h"

namespace rebarcell::collision {
namespace {

using testing::Capsule;
using testing::ExactOptions;
using testing::StraightBar;
using testing::TranslatingKinematics;

// One robot link on frame 0 (a capsule along x, radius 0.02), bar A-1 resting on chair 1
// (top at z = -0.005), chair 2 far away at x = 2.
CollisionWorld TwoChairs() {
  CellCollisionGeometry cell;
  cell.frames.push_back({"link", 0});
  cell.bodies.push_back({"link_1", BodyKind::kRobotLink, 0, 0, Capsule({0, 0, 0}, {0.2, 0, 0}, 0.02)});
  model::Cage cage;
  cage.bars.push_back(StraightBar(1, "A-1", 0.01, {-0.5, 0, 0}, {0.5, 0, 0}));
  for (int i = 0; i < 2; ++i) {
    model::Support chair;
    chair.name = "chair " + std::to_string(i + 1);
    chair.X_CageSupport = geometry::RigidTransform(Eigen::Vector3d(i == 0 ? 0.3 : 2.0, 0, -0.055));
    chair.size_m = {0.05, 0.05, 0.1};
    cage.supports.push_back(chair);
  }
  return CollisionWorld(cell, std::make_shared<TranslatingKinematics>(1), cage, geometry::RigidTransform(),
                        ExactOptions());
}

class SupportMaskTest : public ::testing::TestWithParam<CheckerKind> {};

TEST_P(SupportMaskTest, SupportsAreIndexedInCageOrder) {
  const CollisionWorld w = TwoChairs();
  ASSERT_EQ(w.num_supports(), 2);
  EXPECT_EQ(w.body_name(w.support_body(0)), "support chair 1");
  EXPECT_EQ(w.body_name(w.support_body(1)), "support chair 2");
  EXPECT_EQ(w.support_body(2), -1);
  EXPECT_EQ(w.support_body(-1), -1);
}

TEST_P(SupportMaskTest, AnAbsentSupportCollidesWithNothing) {
  const CollisionWorld w = TwoChairs();
  QueryContext ctx(w, GetParam());
  // The link inside chair 1.
  const Eigen::VectorXd q = Eigen::Vector3d(0.2, 0, -0.05);
  StateQuery query{w.NoBars(), {}, {}};
  const CollisionReport all = CheckState(w, ctx, q, query, ReportMode::kAllCollisions);
  ASSERT_FALSE(all.valid);
  ASSERT_EQ(all.collisions.size(), 1u);
  EXPECT_EQ(all.collisions[0].description, "robot 1 link_1 vs support chair 1");

  query.supports_present = BarMask(2, true);  // explicit "all": the same answer
  EXPECT_FALSE(IsStateValid(w, ctx, q, query));
  query.supports_present.set(1, false);  // chair 2 absent: still chair 1
  EXPECT_FALSE(IsStateValid(w, ctx, q, query));
  query.supports_present.set(0, false);  // chair 1 absent: free
  EXPECT_TRUE(IsStateValid(w, ctx, q, query));
  EXPECT_TRUE(CheckState(w, ctx, q, query, ReportMode::kAllCollisions).valid);
  const Clearance c = StateClearance(w, ctx, q, query, 0.05);
  EXPECT_TRUE(!c.found || c.clearance_m >= 0.0);
  // A motion through chair 1 is blocked only when it stands.
  const Eigen::VectorXd from = Eigen::Vector3d(0.2, 0, 0.3), to = Eigen::Vector3d(0.2, 0, -0.3);
  EXPECT_TRUE(CheckMotion(w, ctx, from, to, query).valid);
  query.supports_present.set(0, true);
  const MotionCheck m = CheckMotion(w, ctx, from, to, query);
  EXPECT_FALSE(m.valid);
  EXPECT_NE(m.report.Describe().find("support chair 1"), std::string::npos);
}

TEST_P(SupportMaskTest, HeldBarIntoAnAbsentSupportIsFree) {
  const CollisionWorld w = TwoChairs();
  QueryContext ctx(w, GetParam());
  const int a = w.bar_index(model::RebarId(1));
  geometry::RigidTransform X = w.X_CellRebar(a);
  X.set_translation(X.translation() + Eigen::Vector3d(0, 0, -0.01));  // 10 mm into chair 1
  const CollisionReport in = CheckBarPose(w, ctx, model::RebarId(1), X, w.NoBars());
  ASSERT_FALSE(in.valid);
  EXPECT_EQ(in.collisions.front().description, "held bar A-1 vs support chair 1");
  EXPECT_FALSE(CheckBarPose(w, ctx, model::RebarId(1), X, w.NoBars(), BarMask()).valid);
  BarMask only_chair_2(2, false);
  only_chair_2.set(1, true);
  const CollisionReport out = CheckBarPose(w, ctx, model::RebarId(1), X, w.NoBars(), only_chair_2);
  EXPECT_TRUE(out.valid) << out.Describe();
  // The same held bar through a state query (robots far away).
  StateQuery query{w.NoBars(), HeldBar::InCell(model::RebarId(1), X, {}), {}};
  const Eigen::VectorXd q = Eigen::Vector3d(0, 0, 10);
  EXPECT_FALSE(IsStateValid(w, ctx, q, query));
  query.supports_present = only_chair_2;
  EXPECT_TRUE(IsStateValid(w, ctx, q, query));
}

TEST_P(SupportMaskTest, AMaskOfTheWrongSizeIsALogicError) {
  const CollisionWorld w = TwoChairs();
  QueryContext ctx(w, GetParam());
  StateQuery query{w.NoBars(), {}, {}};
  query.supports_present = BarMask(3, true);
  EXPECT_THROW(IsStateValid(w, ctx, Eigen::Vector3d(0, 0, 1), query), std::logic_error);
  EXPECT_THROW(CheckBarPose(w, ctx, model::RebarId(1), w.X_CellRebar(0), w.NoBars(), BarMask(1, true)),
               std::logic_error);
}

TEST_P(SupportMaskTest, TheStateTextNamesAbsentSupports) {
  const CollisionWorld w = TwoChairs();
  StateQuery query{w.NoBars(), {}, {}};
  query.supports_present = BarMask(2, true);
  query.supports_present.set(1, false);
  const std::string s = DescribeState(w, Eigen::Vector3d(0, 0, 1), query);
  EXPECT_NE(s.find("supports present 1/2, absent [1]"), std::string::npos) << s;
}

INSTANTIATE_TEST_SUITE_P(BothCheckers, SupportMaskTest,
                         ::testing::Values(CheckerKind::kBroadphase, CheckerKind::kBruteForce),
                         [](const ::testing::TestParamInfo<CheckerKind>& info) {
                           return info.param == CheckerKind::kBroadphase ? std::string("Broadphase")
                                                                         : std::string("BruteForce");
                         });

}  // namespace
}  // namespace rebarcell::collision
