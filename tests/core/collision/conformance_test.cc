// Conformance suite: hand-built cases with known answers, run against both checkers.

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/collision/collision_queries.h"
#include "tests/core/collision/hand_cell.h"

namespace rebarcell::collision {
namespace {

using testing::Box;
using testing::Capsule;
using testing::ExactOptions;
using testing::StraightBar;
using testing::TranslatingKinematics;

// A hand-built cell: frames that translate, bodies on them, a cage.
struct HandCell {
  CellCollisionGeometry cell;
  model::Cage cage;

  int Frame(const std::string& name, int robot) {
    cell.frames.push_back({name, robot});
    return static_cast<int>(cell.frames.size()) - 1;
  }
  void Body(const std::string& name, BodyKind kind, int robot, int frame, Shape shape) {
    cell.bodies.push_back({name, kind, robot, frame, shape});
  }
  CollisionWorld Build(const WorldOptions& options) const {
    return CollisionWorld(cell, std::make_shared<TranslatingKinematics>(static_cast<int>(cell.frames.size())), cage,
                          geometry::RigidTransform(), options);
  }
};

// q placing frame f at p_f (frames not listed stay far away, at z = 10 + 2 f).
Eigen::VectorXd Q(const CollisionWorld& world, const std::vector<std::pair<int, Eigen::Vector3d>>& at) {
  Eigen::VectorXd q(3 * world.num_frames());
  for (int f = 0; f < world.num_frames(); ++f) q.segment<3>(3 * f) = Eigen::Vector3d(0, 0, 10.0 + 2.0 * f);
  for (const auto& [f, p] : at) q.segment<3>(3 * f) = p;
  return q;
}

std::vector<std::string> Descriptions(const CollisionReport& r) {
  std::vector<std::string> out;
  for (const auto& c : r.collisions) out.push_back(c.description);
  return out;
}

class ConformanceTest : public ::testing::TestWithParam<CheckerKind> {
 protected:
  CollisionReport All(const CollisionWorld& w, const Eigen::VectorXd& q, const StateQuery& query) {
    QueryContext ctx(w, GetParam());
    CollisionReport all = CheckState(w, ctx, q, query, ReportMode::kAllCollisions);
    // The first-collision mode must agree on validity.
    EXPECT_EQ(CheckState(w, ctx, q, query, ReportMode::kFirstCollision).valid, all.valid);
    EXPECT_EQ(IsStateValid(w, ctx, q, query), all.valid);
    // And the clearance must be positive exactly for valid states.
    const Clearance c = StateClearance(w, ctx, q, query, 0.05);
    if (c.found) {
      EXPECT_EQ(c.clearance_m >= 0.0, all.valid) << c.pair.description << " " << c.clearance_m;
    }
    return all;
  }
};

// Table top at z = -0.25; a link capsule of radius 0.125 along x on robot 1's frame.
HandCell TableAndLink() {
  HandCell h;
  const int f0 = h.Frame("link", 0);
  h.Body("link_1", BodyKind::kRobotLink, 0, f0, Capsule({0, 0, 0}, {0.5, 0, 0}, 0.125));
  const int f1 = h.Frame("link", 1);
  h.Body("link_1", BodyKind::kRobotLink, 1, f1, Capsule({0, 0, 0}, {0.5, 0, 0}, 0.125));
  h.Body("table", BodyKind::kTable, -1, kCellFrame, Box({0, 0, -0.5}, {4, 4, 0.5}));
  return h;
}

TEST_P(ConformanceTest, TouchingIsACollisionAndOneMillimetreApartIsNot) {
  const CollisionWorld w = TableAndLink().Build(ExactOptions());
  const StateQuery query{w.AllBars(), {}, {}};
  // Capsule on the table top: exactly touching.
  const CollisionReport touching = All(w, Q(w, {{0, {0, 0, -0.125}}}), query);
  EXPECT_FALSE(touching.valid);
  EXPECT_EQ(Descriptions(touching), std::vector<std::string>{"robot 1 link_1 vs table"});
  EXPECT_NE(touching.Describe().find("q [0, 0, -0.125"), std::string::npos) << touching.Describe();
  EXPECT_TRUE(All(w, Q(w, {{0, {0, 0, -0.124}}}), query).valid);
  // Two links side by side: touching, then 1 mm apart.
  const CollisionReport links = All(w, Q(w, {{0, {0, 0, 1}}, {1, {0.25, 0.25, 1}}}), query);
  EXPECT_EQ(Descriptions(links), std::vector<std::string>{"robot 1 link_1 vs robot 2 link_1"});
  EXPECT_TRUE(All(w, Q(w, {{0, {0, 0, 1}}, {1, {0.25, 0.251, 1}}}), query).valid);
}

TEST_P(ConformanceTest, MarginsInflateBodies) {
  WorldOptions o = ExactOptions();
  o.robot_margin_m = 0.005;
  const CollisionWorld w = TableAndLink().Build(o);
  const StateQuery query{w.AllBars(), {}, {}};
  EXPECT_FALSE(All(w, Q(w, {{0, {0, 0, -0.124}}}), query).valid);  // 1 mm < 5 mm margin
  EXPECT_TRUE(All(w, Q(w, {{0, {0, 0, -0.1195}}}), query).valid);  // 5.5 mm
  // Two robot links: both margins count.
  EXPECT_FALSE(All(w, Q(w, {{0, {0, 0, 1}}, {1, {0, 0.259, 1}}}), query).valid);
  EXPECT_TRUE(All(w, Q(w, {{0, {0, 0, 1}}, {1, {0, 0.261, 1}}}), query).valid);
}

// Bar A along x at z = 0; bar B along y above it with a 5 mm clear gap; bar C along x at
// y = 0.3 (parallel to A, crosses B). All phi 10.
HandCell CrossingBars() {
  HandCell h;
  const int f0 = h.Frame("tcp", 0);
  h.Body("gripper jaws", BodyKind::kGripperJaw, 0, f0, Capsule({0, 0, -0.02}, {0, 0, 0.02}, 0.01));
  const int f1 = h.Frame("tcp", 1);
  h.Body("tool nose", BodyKind::kToolNose, 1, f1, Capsule({0, 0, 0}, {0, 0, 0}, 0.006));
  const int f2 = h.Frame("tool", 1);
  h.Body("tool body", BodyKind::kToolBody, 1, f2, Capsule({0, 0, 0}, {0, 0, 0}, 0.006));
  const int f3 = h.Frame("tcp", 2);
  h.Body("gripper jaws", BodyKind::kGripperJaw, 2, f3, Capsule({0, 0, -0.02}, {0, 0, 0.02}, 0.01));
  h.cell.tcp_frame = {f0, f1, f3};
  h.cage.bars.push_back(StraightBar(1, "A-1", 0.01, {-0.5, 0, 0}, {0.5, 0, 0}));
  h.cage.bars.push_back(StraightBar(2, "B-1", 0.01, {0, -0.5, 0.015}, {0, 0.5, 0.015}));
  h.cage.bars.push_back(StraightBar(3, "C-1", 0.01, {-0.5, 0.3, 0}, {0.5, 0.3, 0}));
  model::Support chair;
  chair.name = "chair 1";
  chair.X_CageSupport = geometry::RigidTransform(Eigen::Vector3d(0.3, 0, -0.055));
  chair.size_m = {0.05, 0.05, 0.1};  // top at z = -0.005: bar A rests on it
  h.cage.supports.push_back(chair);
  h.Body("table", BodyKind::kTable, -1, kCellFrame, Box({0, 0, -0.5}, {4, 4, 0.2}));  // top at -0.4
  return h;
}

geometry::RigidTransform Shifted(const CollisionWorld& w, int bar, const Eigen::Vector3d& d) {
  geometry::RigidTransform X = w.X_CellRebar(bar);
  X.set_translation(X.translation() + d);
  return X;
}

TEST_P(ConformanceTest, CrossingBarsAtTheGapAndWithinTheContactTolerance) {
  const CollisionWorld w = CrossingBars().Build(WorldOptions{});  // default margins
  const int A = w.bar_index(model::RebarId(1));
  const int B = w.bar_index(model::RebarId(2));
  const int C = w.bar_index(model::RebarId(3));
  EXPECT_EQ(w.crossing_partners(B), (std::vector<int>{A, C}));
  EXPECT_TRUE(w.crossing_partners(A) == std::vector<int>{B});
  const Eigen::VectorXd q = Q(w, {});
  auto held_b = [&](double dz) {
    return StateQuery{w.AllBars(), HeldBar::InCell(model::RebarId(2), Shifted(w, B, {0, 0, dz}), {}), {}};
  };
  EXPECT_TRUE(All(w, q, held_b(0.0)).valid);       // 5 mm gap (1 mm with both margins: partners)
  EXPECT_TRUE(All(w, q, held_b(-0.0059)).valid);   // 0.9 mm overlap: tolerated
  const CollisionReport deep = All(w, q, held_b(-0.0061));  // 1.1 mm overlap
  EXPECT_EQ(Descriptions(deep), (std::vector<std::string>{"held bar B-1 vs bar A-1", "held bar B-1 vs bar C-1"}));
  EXPECT_NEAR(deep.collisions[0].distance_m, -0.0011, 1e-12);
  // Non-partners get no tolerance and the margins count: A moved next to C (parallel).
  auto held_a = [&](double dy) {
    return StateQuery{w.AllBars(), HeldBar::InCell(model::RebarId(1), Shifted(w, A, {0, dy, 0}), {}), {}};
  };
  EXPECT_TRUE(All(w, q, held_a(0.3 - 0.0150)).valid);   // 5 mm nominal, 1 mm inflated
  EXPECT_EQ(Descriptions(All(w, q, held_a(0.3 - 0.0125))),  // 2.5 mm nominal: inside the margins
            std::vector<std::string>{"held bar A-1 vs bar C-1"});
  EXPECT_FALSE(All(w, q, held_a(0.3 - 0.0099)).valid);  // 0.1 mm overlap
  // A held bar is not checked against its own place in the cage, even when the mask has it.
  EXPECT_TRUE(All(w, q, held_a(0.001)).valid);
}

TEST_P(ConformanceTest, GripperOnItsBarIsAllowedOnAnotherBarNot) {
  const CollisionWorld w = CrossingBars().Build(WorldOptions{});
  const int A = w.bar_index(model::RebarId(1));
  const Eigen::VectorXd on_a = Q(w, {{0, {0.2, 0, 0}}});
  const StateQuery gripped{w.AllBars(), HeldBar::InCell(model::RebarId(1), w.X_CellRebar(A), {0}), {}};
  EXPECT_TRUE(All(w, on_a, gripped).valid);
  // Not listed as gripping: a collision.
  const StateQuery not_gripped{w.AllBars(), HeldBar::InCell(model::RebarId(1), w.X_CellRebar(A), {2}), {}};
  EXPECT_EQ(Descriptions(All(w, on_a, not_gripped)),
            std::vector<std::string>{"robot 1 gripper jaws vs held bar A-1"});
  // The same jaws on bar C, which is not held.
  EXPECT_EQ(Descriptions(All(w, Q(w, {{0, {0.2, 0.3, 0}}}), gripped)),
            std::vector<std::string>{"robot 1 gripper jaws vs bar C-1"});
  // A bar in the scene (not held) may not be touched by any gripper.
  EXPECT_FALSE(All(w, on_a, StateQuery{w.AllBars(), {}, {}}).valid);
  // Another robot's jaws on the held bar.
  EXPECT_EQ(Descriptions(All(w, Q(w, {{0, {0.2, 0, 0}}, {3, {-0.2, 0, 0}}}), gripped)),
            std::vector<std::string>{"robot 3 gripper jaws vs held bar A-1"});
  // The held bar carried at robot 1's TCP: same answers as in the cell.
  geometry::RigidTransform X_TcpRebar = geometry::RigidTransform(Eigen::Vector3d(-0.2, 0, 0)) * w.X_CellRebar(A);
  const StateQuery at_tcp{w.AllBars(), HeldBar::AtTcp(model::RebarId(1), 0, X_TcpRebar, {0}), {}};
  EXPECT_TRUE(All(w, on_a, at_tcp).valid);
  EXPECT_EQ(Descriptions(All(w, Q(w, {{0, {0.2, 0, -0.5}}}), at_tcp)),
            (std::vector<std::string>{"robot 1 gripper jaws vs table", "held bar A-1 vs table"}));
}

TEST_P(ConformanceTest, ToolNoseOnItsTiesBarsIsAllowed) {
  const CollisionWorld w = CrossingBars().Build(ExactOptions());
  // The nose (radius 6 mm) at the crossing of A (top at z = 5 mm) and B (bottom at 10 mm).
  const Eigen::VectorXd q = Q(w, {{1, {0, 0, 0.0075}}});
  const StateQuery no_tie{w.AllBars(), {}, {}};
  EXPECT_EQ(Descriptions(All(w, q, no_tie)),
            (std::vector<std::string>{"robot 2 tool nose vs bar A-1", "robot 2 tool nose vs bar B-1"}));
  const StateQuery tie_ab{w.AllBars(), {}, ActiveTie{model::RebarId(1), model::RebarId(2), 1}};
  EXPECT_TRUE(All(w, q, tie_ab).valid);
  // The tie of another crossing allows only its own bars.
  const StateQuery tie_cb{w.AllBars(), {}, ActiveTie{model::RebarId(3), model::RebarId(2), 1}};
  EXPECT_EQ(Descriptions(All(w, q, tie_cb)), std::vector<std::string>{"robot 2 tool nose vs bar A-1"});
  // Named for another robot: no allowance.
  const StateQuery tie_other{w.AllBars(), {}, ActiveTie{model::RebarId(1), model::RebarId(2), 0}};
  EXPECT_FALSE(All(w, q, tie_other).valid);
  // The tool body is not the nose.
  EXPECT_EQ(Descriptions(All(w, Q(w, {{2, {0, 0, 0.0075}}}), tie_ab)),
            (std::vector<std::string>{"robot 2 tool body vs bar A-1", "robot 2 tool body vs bar B-1"}));
  // The nose may touch the held bar when it is one of the tie's bars.
  const int B = w.bar_index(model::RebarId(2));
  const StateQuery held_tie{w.AllBars(), HeldBar::InCell(model::RebarId(2), w.X_CellRebar(B), {}),
                            ActiveTie{model::RebarId(1), model::RebarId(2), 1}};
  EXPECT_TRUE(All(w, q, held_tie).valid);
}

TEST_P(ConformanceTest, BarsOutOfTheSceneAreNotChecked) {
  const CollisionWorld w = CrossingBars().Build(ExactOptions());
  const Eigen::VectorXd q = Q(w, {{2, {0, 0, 0.0075}}});  // tool body on A and B
  BarMask mask = w.AllBars();
  mask.set(w.bar_index(model::RebarId(1)), false);
  EXPECT_EQ(Descriptions(All(w, q, StateQuery{mask, {}, {}})), std::vector<std::string>{"robot 2 tool body vs bar B-1"});
  mask.set(w.bar_index(model::RebarId(2)), false);
  EXPECT_TRUE(All(w, q, StateQuery{mask, {}, {}}).valid);
}

TEST_P(ConformanceTest, HeldBarRestsOnItsSupportButNotInIt) {
  const CollisionWorld w = CrossingBars().Build(WorldOptions{});
  const int A = w.bar_index(model::RebarId(1));
  const Eigen::VectorXd q = Q(w, {});
  auto held_a = [&](double dz) {
    return StateQuery{w.AllBars(), HeldBar::InCell(model::RebarId(1), Shifted(w, A, {0, 0, dz}), {}), {}};
  };
  EXPECT_TRUE(All(w, q, held_a(0.0)).valid);      // resting on the chair
  EXPECT_TRUE(All(w, q, held_a(-0.0009)).valid);  // 0.9 mm into it: tolerated
  EXPECT_EQ(Descriptions(All(w, q, held_a(-0.002))), std::vector<std::string>{"held bar A-1 vs support chair 1"});
  // The table is not a support: touching it is a collision.
  EXPECT_EQ(Descriptions(All(w, q, held_a(-0.395))), std::vector<std::string>{"held bar A-1 vs table"});
}

TEST_P(ConformanceTest, SelfCollisionSkipsListedFramePairsOnly) {
  HandCell h;
  const int a = h.Frame("link_2", 0);
  const int b = h.Frame("link_3", 0);
  const int c = h.Frame("link_4", 0);
  h.Body("link_2", BodyKind::kRobotLink, 0, a, Capsule({0, 0, 0}, {0.3, 0, 0}, 0.05));
  h.Body("link_2 housing", BodyKind::kRobotLink, 0, a, Box({0, 0, 0}, {0.2, 0.2, 0.2}));
  h.Body("link_3", BodyKind::kRobotLink, 0, b, Capsule({0, 0, 0}, {0.3, 0, 0}, 0.05));
  h.Body("link_4", BodyKind::kRobotLink, 0, c, Capsule({0, 0, 0}, {0.3, 0, 0}, 0.05));
  h.cell.skipped_frame_pairs = {{a, b}};
  const CollisionWorld w = h.Build(ExactOptions());
  const StateQuery query{w.AllBars(), {}, {}};
  // a and b overlap (skipped); bodies on one frame overlap (never checked).
  EXPECT_TRUE(All(w, Q(w, {{a, {0, 0, 0}}, {b, {0.05, 0, 0}}}), query).valid);
  EXPECT_EQ(Descriptions(All(w, Q(w, {{a, {0, 0, 0}}, {c, {0.05, 0, 0}}}), query)),
            (std::vector<std::string>{"robot 1 link_2 vs robot 1 link_4", "robot 1 link_2 housing vs robot 1 link_4"}));
}

TEST_P(ConformanceTest, MotionReportsTheFirstInvalidStepAtTheResolution) {
  const CollisionWorld w = TableAndLink().Build(ExactOptions());
  QueryContext ctx(w, GetParam());
  const StateQuery query{w.AllBars(), {}, {}};
  // Straight down from z = 0.5 to z = -0.5 (1 m): 200 steps of 5 mm. The capsule touches the
  // table top (-0.25) at z = -0.125, i.e. after 0.625 m: step 125 is the first invalid one.
  const Eigen::VectorXd q_from = Q(w, {{0, {0, 0, 0.5}}});
  const Eigen::VectorXd q_to = Q(w, {{0, {0, 0, -0.5}}});
  const MotionCheck m = CheckMotion(w, ctx, q_from, q_to, query);
  EXPECT_FALSE(m.valid);
  const int n = static_cast<int>(std::ceil(1.0 / 0.005));
  EXPECT_EQ(m.num_steps, n);
  int expected_first = 0;
  while (0.5 - static_cast<double>(expected_first) / n > -0.125) ++expected_first;
  EXPECT_EQ(m.first_invalid_step, expected_first);
  EXPECT_NEAR(m.q_first_invalid[2], -0.125, 1e-12);
  EXPECT_EQ(Descriptions(m.report), std::vector<std::string>{"robot 1 link_1 vs table"});
  // Stopping 1 mm above contact is valid; at a 2 mm resolution 0.624 m takes 312 steps.
  MotionOptions fine;
  fine.max_point_step_m = 0.002;
  const MotionCheck ok = CheckMotion(w, ctx, q_from, Q(w, {{0, {0, 0, -0.124}}}), query, fine);
  EXPECT_TRUE(ok.valid);
  const Eigen::VectorXd q_ok = Q(w, {{0, {0, 0, -0.124}}});
  EXPECT_EQ(ok.num_steps, static_cast<int>(std::ceil((q_ok - q_from).norm() / 0.002)));
  EXPECT_GE(ok.num_steps, 312);
}

TEST_P(ConformanceTest, BadInputGetsAClearError) {
  const CollisionWorld w = CrossingBars().Build(WorldOptions{});
  QueryContext ctx(w, GetParam());
  const Eigen::VectorXd q = Q(w, {});
  EXPECT_THROW(CheckState(w, ctx, Eigen::VectorXd::Zero(5), StateQuery{w.AllBars(), {}, {}}), std::logic_error);
  EXPECT_THROW(CheckState(w, ctx, q, StateQuery{BarMask(2, true), {}, {}}), std::logic_error);
  EXPECT_THROW(CheckState(w, ctx, q, StateQuery{w.AllBars(), HeldBar::InCell(model::RebarId(99), {}, {}), {}}),
               std::invalid_argument);
  Eigen::VectorXd nan_q = q;
  nan_q[4] = std::nan("");
  EXPECT_THROW(CheckState(w, ctx, nan_q, StateQuery{w.AllBars(), {}, {}}), std::logic_error);
  const CollisionWorld other = CrossingBars().Build(WorldOptions{});
  EXPECT_THROW(CheckState(other, ctx, q, StateQuery{other.AllBars(), {}, {}}), std::logic_error);
  HandCell bad = CrossingBars();
  bad.cage.bars.push_back(StraightBar(1, "dup", 0.01, {0, 0, 0}, {1, 0, 0}));
  EXPECT_THROW(bad.Build(WorldOptions{}), std::invalid_argument);
  HandCell zero = CrossingBars();
  zero.cage.bars.push_back(StraightBar(7, "Z", 0.0, {0, 0, 0}, {1, 0, 0}));
  EXPECT_THROW(zero.Build(WorldOptions{}), std::invalid_argument);
}

TEST_P(ConformanceTest, NeighbourDistancesAndDirections) {
  const CollisionWorld w = CrossingBars().Build(WorldOptions{});
  QueryContext ctx(w, GetParam());
  const int B = w.bar_index(model::RebarId(2));
  const auto d = BarNeighbourDistances(w, ctx, model::RebarId(2), w.X_CellRebar(B), w.AllBars(), 0.01);
  ASSERT_EQ(d.size(), 2u);
  for (const BarDistance& n : d) {
    EXPECT_NEAR(n.distance_m, 0.005, 1e-12);  // nominal surfaces, no margin
    EXPECT_NEAR((n.direction_Cell - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);  // B is above
    EXPECT_NEAR((n.p_bar_Cell - n.p_neighbour_Cell).norm(), 0.005, 1e-12);
  }
  EXPECT_EQ(d[0].neighbour_id, model::RebarId(1));
  EXPECT_EQ(d[1].neighbour_id, model::RebarId(3));
  // Only within the cut-off, only bars present.
  EXPECT_TRUE(BarNeighbourDistances(w, ctx, model::RebarId(2), w.X_CellRebar(B), w.AllBars(), 0.004).empty());
  BarMask mask = w.AllBars();
  mask.set(w.bar_index(model::RebarId(3)), false);
  EXPECT_EQ(BarNeighbourDistances(w, ctx, model::RebarId(2), w.X_CellRebar(B), mask, 0.01).size(), 1u);
}

INSTANTIATE_TEST_SUITE_P(BothCheckers, ConformanceTest,
                         ::testing::Values(CheckerKind::kBroadphase, CheckerKind::kBruteForce),
                         [](const ::testing::TestParamInfo<CheckerKind>& info) {
                           return info.param == CheckerKind::kBroadphase ? std::string("Broadphase")
                                                                         : std::string("BruteForce");
                         });

}  // namespace
}  // namespace rebarcell::collision
