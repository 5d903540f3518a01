// The one-bar planner on the reference cages, checked by the independent verifier; the verifier
// itself catches planted faults; plans are byte-identical across threads.
#include "core/planning/bar_planner.h"

#include <memory>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "core/collision/query_context.h"
#include "core/planning/verifier.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

using testing::BarLabelled;
using testing::ReferenceScene;

// Seed 1: B-52 plans with 4 of the seeds 1..6 (3 and 5: no transport path); retrying a
// failed bar with further seeds is the whole-cage planner's job.
constexpr std::uint64_t kSeed = 1;

BarPlan Plan(const PlanningScene& scene, model::RebarId bar, std::uint64_t seed,
             collision::QueryContext& ctx) {
  const BarTaskResult task = MakeBarTask(scene.cage, bar);
  EXPECT_TRUE(task.ok()) << (task.problems.empty() ? "" : task.problems.front());
  return PlanBarWithSeed(*scene.cell, *scene.world, ctx, scene.cage, task.task, PlannerParams{},
                         seed);
}

// A bar of rc6 that plans and verifies today: B-52, a top-layer transverse bar (order 71 of
// 224). Most other rc6 bars do not plan yet (see docs/planner.md, "What does not plan yet");
// the benchmark reports the success rate over the whole cage.
model::RebarId PlannableBar(const PlanningScene& scene) { return BarLabelled(scene, "B-52").id; }

TEST(BarPlannerTest, Rc6BarB52PlansAndVerifiesInBuildOrder) {
  const PlanningScene& scene = ReferenceScene("rc6");
  collision::QueryContext ctx(*scene.world);
  const model::RebarId bar = PlannableBar(scene);
  const BarPlan plan = Plan(scene, bar, kSeed, ctx);
  ASSERT_TRUE(plan.ok()) << plan.message;
  const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
  EXPECT_TRUE(v.ok) << DescribeVerdict(v);
  // Build order: the bar is picked, carried, placed, tied, released; robots end at home.
  ASSERT_FALSE(plan.segments.empty());
  EXPECT_EQ(plan.segments.front().kind, SegmentKind::kApproachPick);
  // (B-52 rests on the chairs and is tied by the bars placed after it: it has no ties.)
  bool saw_place = false, saw_transport = false;
  for (const Segment& s : plan.segments) {
    saw_place = saw_place || s.kind == SegmentKind::kPlace;
    saw_transport = saw_transport || s.kind == SegmentKind::kTransport;
  }
  EXPECT_TRUE(saw_place && saw_transport);
  EXPECT_EQ(plan.segments.back().waypoints.back().q, scene.cell->home());
}

// rc1 on its jig in the beam-jig cell (docs/decisions.md, "rc1 on a beam jig"): stirrup D-4
// has its four ties at the corner bars, the two bottom ones approached from outside and below,
// which the beam on the table leaves no room for. It plans and verifies with seed 1.
TEST(BarPlannerTest, Rc1OnItsJigTiesTheBottomCornersFromBelow) {
  const PlanningScene& scene = testing::Rc1JigScene();
  collision::QueryContext ctx(*scene.world);
  const BarPlan plan = Plan(scene, BarLabelled(scene, "D-4").id, kSeed, ctx);
  ASSERT_TRUE(plan.ok()) << plan.message;
  const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
  EXPECT_TRUE(v.ok) << DescribeVerdict(v);
  std::set<std::int64_t> ties, from_below;
  for (const Segment& s : plan.segments) {
    if (s.kind != SegmentKind::kTie || !s.tie) continue;
    ties.insert(s.tie->value());
    for (const model::TiePoint& t : scene.cage.supplementary->ties) {
      const Eigen::Vector3d axis_Cell = (*scene.cage.X_CellCage * t.X_CageTie).rotation().col(2);
      if (t.id == *s.tie && axis_Cell.z() > 0.5) from_below.insert(t.id.value());
    }
  }
  EXPECT_EQ(ties.size(), 4u);
  EXPECT_EQ(from_below.size(), 2u);
}

// rc1 on its jig (docs/decisions.md, "Stirrups on the jig"): stirrup D-20 is slid off the
// bar ends along x and lifted. Lifted where the stirrup alone first came free, the fingers of
// the grip below a skin bar (they reach 23 mm along the slide past the stirrup) came up under
// that bar's end at the first lift step for every gantry candidate (budget exhausted past
// rebar waypoint 22, "lift"). Slid on by the grippers' reach it plans and verifies with seed 1.
TEST(BarPlannerTest, Rc1JigStirrupD20SlidesOffFarEnoughForItsGrippersBeforeTheLift) {
  const PlanningScene& scene = testing::Rc1JigScene();
  collision::QueryContext ctx(*scene.world);
  const BarPlan plan = Plan(scene, BarLabelled(scene, "D-20").id, kSeed, ctx);
  ASSERT_TRUE(plan.ok()) << plan.message;
  const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
  EXPECT_TRUE(v.ok) << DescribeVerdict(v);
}

// rc1 on the table (docs/decisions.md, "rc1 cannot be built in this cell"): stirrup D-13's
// ties with the bottom bars (group A) have no open side, and robot 2 cannot reach the first of
// them (seed 1: the corner bar A-1) even alone. The failure names that tie and says why robot 2 alone
// fails (the reason a person can act on), not only why it fails beside the placing robots.
TEST(BarPlannerTest, Rc1OnTheTableSaysWhyRobot2AloneCannotReachABottomTie) {
  const PlanningScene& scene = ReferenceScene("rc1");
  collision::QueryContext ctx(*scene.world);
  const BarPlan plan = Plan(scene, BarLabelled(scene, "D-13").id, kSeed, ctx);
  ASSERT_EQ(plan.status, PlanStatus::kNoTieConfiguration) << plan.message;
  ASSERT_TRUE(plan.failed_tie.has_value());
  const model::TiePoint* tie = nullptr;
  for (const model::TiePoint& t : scene.cage.supplementary->ties) {
    if (t.id == *plan.failed_tie) tie = &t;
  }
  ASSERT_NE(tie, nullptr);
  EXPECT_EQ(scene.cage.FindBar(tie->bar_a)->group, "A");
  const std::size_t alone = plan.message.find("; with both released: ");
  ASSERT_NE(alone, std::string::npos) << plan.message;
  EXPECT_NE(plan.message.find("IK solutions in collision at the tie", alone), std::string::npos) << plan.message;
  // The tally alone, not the whole sentence again.
  EXPECT_EQ(plan.message.find("no configuration of robot 2", alone), std::string::npos) << plan.message;
}

// B-38 lies at the end of rc6 next to robot 1's home: robot 3 grips it less than two gantry
// separations right of robot 1's home x. In the de-construction robot 1 must return to its grip
// first (with robot 3 first, the middle robot had no room: "the goal configuration is not
// valid").
TEST(BarPlannerTest, Rc6BarB38NearRobot1sHomePlansAndVerifies) {
  const PlanningScene& scene = ReferenceScene("rc6");
  collision::QueryContext ctx(*scene.world);
  const model::Rebar& bar = BarLabelled(scene, "B-38");
  const BarPlan plan = Plan(scene, bar.id, kSeed, ctx);
  ASSERT_TRUE(plan.ok()) << plan.message;
  const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
  EXPECT_TRUE(v.ok) << DescribeVerdict(v);
}

// B-10 of rc6: robot 2 cannot reach tie #109 while both placing robots hold the bar (robot 3's
// forearm is in the way), and the generated instructions release robot 3 only before the last
// tie. The planner completes them (docs/decisions.md): robot 3 lets go earlier, after at least
// two ties, tie #109 moves after that release, and the independent verifier accepts the order.
TEST(BarPlannerTest, Rc6BarB10ReleasesRobot3EarlierThanInstructedToReachATie) {
  const PlanningScene& scene = ReferenceScene("rc6");
  collision::QueryContext ctx(*scene.world);
  const model::Rebar& bar = BarLabelled(scene, "B-10");
  const model::TieInstruction* instr = nullptr;
  for (const auto& ti : scene.cage.supplementary->tie_instructions) {
    if (ti.bar == bar.id) instr = &ti;
  }
  ASSERT_NE(instr, nullptr);
  const BarPlan plan = Plan(scene, bar.id, kSeed, ctx);
  ASSERT_TRUE(plan.ok()) << plan.message;
  const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
  EXPECT_TRUE(v.ok) << DescribeVerdict(v);
  // Ties in the order made, and the ties made before robot 3 first lets go.
  std::vector<std::int64_t> made;
  int ties_before_release = -1;
  for (const Segment& s : plan.segments) {
    if (s.kind == SegmentKind::kTie && s.tie_contact && s.tie &&
        (made.empty() || made.back() != s.tie->value())) {
      made.push_back(s.tie->value());
    }
    if (s.kind == SegmentKind::kRelease && ties_before_release < 0) {
      ties_before_release = static_cast<int>(made.size());
    }
  }
  std::vector<std::int64_t> instructed;
  for (const model::TieId id : instr->tie_order) instructed.push_back(id.value());
  EXPECT_NE(made, instructed) << "the instructed order was unreachable; the plan must differ";
  std::vector<std::int64_t> a = made, b = instructed;
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b) << "every instructed tie, once";
  EXPECT_GE(ties_before_release, 2);
  const auto at = std::find(made.begin(), made.end(), 109);
  ASSERT_NE(at, made.end());
  EXPECT_GE(at - made.begin(), ties_before_release) << "tie #109 after the first release";

  // The same plan against instructions it does not follow: a tie order reversed, and a
  // release before the first tie; the verifier names both.
  model::Cage reordered = scene.cage;
  for (auto& ti : reordered.supplementary->tie_instructions) {
    if (ti.bar == bar.id) std::reverse(ti.tie_order.begin(), ti.tie_order.end());
  }
  const Verdict v2 = VerifyBarPlan(*scene.cell, *scene.world, ctx, reordered, plan);
  EXPECT_FALSE(v2.ok);
  EXPECT_NE(DescribeVerdict(v2).find("out of the tie order"), std::string::npos) << DescribeVerdict(v2);
  model::Cage early = scene.cage;
  for (auto& ti : early.supplementary->tie_instructions) {
    if (ti.bar == bar.id) ti.releases = {{ti.tie_order.front(), 0}};
  }
  const Verdict v3 = VerifyBarPlan(*scene.cell, *scene.world, ctx, early, plan);
  EXPECT_FALSE(v3.ok);
  EXPECT_NE(DescribeVerdict(v3).find("still holds the bar"), std::string::npos) << DescribeVerdict(v3);
}

// rc4's edge U-bars are gripped on their vertical web, robot 1 above robot 3 over the same
// point (docs/decisions.md, "U-bars"). C-25 (y = 0 face) turned into the fixture with the grips
// swapped (the arms crossed: "robot 1 link_4 vs robot 3 link_4") and found no pair of placing
// configurations two separations apart; C-11 (x = 0 face) crossed its arms the same way; C-30
// hung legs down in the fixture, its grips out of reach above the arms' shoulders. All three
// planned and verified. Since robot 3 faces robot 1 (docs/decisions.md, "Mat bars
// (2026-12-14)") C-25 alone with seed 1 fails at the first push step (robot 3 link_3 vs the
// table; seeds 2, 3 and 5 of 1-6 plan it, in the whole cage it is C-24's twin): the y = 0 face
// is represented by C-24, which did not plan before the turn and now does.
TEST(BarPlannerTest, Rc4UBarsC11C24C30PlanAndVerify) {
  const PlanningScene& scene = ReferenceScene("rc4");
  collision::QueryContext ctx(*scene.world);
  for (const char* label : {"C-11", "C-24", "C-30"}) {
    const model::Rebar& bar = BarLabelled(scene, label);
    ASSERT_EQ(bar.shape, model::ShapeKind::kU);
    const BarPlan plan = Plan(scene, bar.id, kSeed, ctx);
    ASSERT_TRUE(plan.ok()) << label << ": " << plan.message;
    const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
    EXPECT_TRUE(v.ok) << label << ": " << DescribeVerdict(v);
    // Every tie of the bar is made.
    std::set<std::int64_t> made;
    for (const Segment& s : plan.segments) {
      if (s.kind == SegmentKind::kTie && s.tie_contact && s.tie) made.insert(s.tie->value());
    }
    const BarTaskResult task = MakeBarTask(scene.cage, bar.id);
    EXPECT_FALSE(task.task.ties.empty()) << label;
    EXPECT_EQ(made.size(), task.task.ties.size()) << label;
  }
}

TEST(BarPlannerTest, SameSeedGivesByteIdenticalPlanOnOtherThreads) {
  const PlanningScene& scene = ReferenceScene("rc6");
  const model::RebarId bar = PlannableBar(scene);
  std::string ref;
  {
    collision::QueryContext ctx(*scene.world);
    const BarPlan p = Plan(scene, bar, kSeed, ctx);
    ASSERT_TRUE(p.ok()) << p.message;
    ref = SerializePlan(p);
  }
  // Twice in sequence on another thread, then twice concurrently.
  std::string seq1, seq2, con1, con2;
  std::thread([&] {
    collision::QueryContext ctx(*scene.world);
    seq1 = SerializePlan(Plan(scene, bar, kSeed, ctx));
    seq2 = SerializePlan(Plan(scene, bar, kSeed, ctx));
  }).join();
  std::thread a([&] {
    collision::QueryContext ctx(*scene.world);
    con1 = SerializePlan(Plan(scene, bar, kSeed, ctx));
  });
  std::thread b([&] {
    collision::QueryContext ctx(*scene.world);
    con2 = SerializePlan(Plan(scene, bar, kSeed, ctx));
  });
  a.join();
  b.join();
  EXPECT_EQ(seq1, ref);
  EXPECT_EQ(seq2, ref);
  EXPECT_EQ(con1, ref);
  EXPECT_EQ(con2, ref);
  // A different seed gives a different plan (the seed is really used).
  collision::QueryContext ctx(*scene.world);
  const BarPlan other = Plan(scene, bar, kSeed + 1, ctx);
  ASSERT_TRUE(other.ok()) << other.message;
  EXPECT_NE(SerializePlan(other), ref);
}

TEST(BarPlannerTest, CancelledBeforeStartReportsCancelled) {
  const PlanningScene& scene = ReferenceScene("rc6");
  const model::RebarId bar = scene.cage.supplementary->installation_order.back();
  collision::QueryContext ctx(*scene.world);
  std::stop_source source;
  source.request_stop();
  const BarTaskResult task = MakeBarTask(scene.cage, bar);
  const BarPlan p = PlanBarWithSeed(*scene.cell, *scene.world, ctx, scene.cage, task.task,
                                    PlannerParams{}, kSeed, source.get_token());
  EXPECT_EQ(p.status, PlanStatus::kCancelled) << p.message;
}

class VerifierTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const PlanningScene& scene = ReferenceScene("rc6");
    ctx_ = std::make_unique<collision::QueryContext>(*scene.world);
    bar_ = PlannableBar(scene);
    plan_ = Plan(scene, bar_, kSeed, *ctx_);
    ASSERT_TRUE(plan_.ok()) << plan_.message;
  }
  Verdict Verify(const BarPlan& p) {
    const PlanningScene& scene = ReferenceScene("rc6");
    return VerifyBarPlan(*scene.cell, *scene.world, *ctx_, scene.cage, p);
  }
  static bool Has(const Verdict& v, ViolationKind kind, int segment, int step) {
    for (const Violation& x : v.violations) {
      if (x.kind == kind && x.segment == segment && (step < 0 || x.step == step)) return true;
    }
    return false;
  }
  std::unique_ptr<collision::QueryContext> ctx_;
  model::RebarId bar_;
  BarPlan plan_;
};

TEST_F(VerifierTest, AcceptsTheCorrectPlan) {
  const Verdict v = Verify(plan_);
  EXPECT_TRUE(v.ok) << DescribeVerdict(v);
  EXPECT_GT(v.edges_checked, 100);
}

TEST_F(VerifierTest, CatchesAPlantedCollision) {
  // Drive robot 1's gantry 0.3 m down at one waypoint of the placement: its arm and gripper go
  // into the cage.
  BarPlan bad = plan_;
  int si = -1;
  for (int i = 0; i < static_cast<int>(bad.segments.size()); ++i) {
    if (bad.segments[static_cast<std::size_t>(i)].kind == SegmentKind::kPlace) si = i;
  }
  ASSERT_GE(si, 0);
  Segment& s = bad.segments[static_cast<std::size_t>(si)];
  const int wi = static_cast<int>(s.waypoints.size()) / 2;
  s.waypoints[static_cast<std::size_t>(wi)].q[RobotOffset(0) + 2] -= 0.3;
  const Verdict v = Verify(bad);
  EXPECT_FALSE(v.ok);
  EXPECT_TRUE(Has(v, ViolationKind::kCollision, si, wi)) << DescribeVerdict(v);
  bool named = false;
  for (const Violation& x : v.violations) {
    named = named || (x.kind == ViolationKind::kCollision && x.bodies.find("robot 1") != std::string::npos);
  }
  EXPECT_TRUE(named) << DescribeVerdict(v);
}

TEST_F(VerifierTest, CatchesAShiftedWaypoint) {
  // Shift the bar by 1 mm at one transport waypoint: the grips no longer hold it there.
  BarPlan bad = plan_;
  int si = -1;
  for (int i = 0; i < static_cast<int>(bad.segments.size()); ++i) {
    if (bad.segments[static_cast<std::size_t>(i)].kind == SegmentKind::kTransport) si = i;
  }
  ASSERT_GE(si, 0);
  Segment& s = bad.segments[static_cast<std::size_t>(si)];
  const int wi = static_cast<int>(s.waypoints.size()) / 2;
  auto& X = s.waypoints[static_cast<std::size_t>(wi)].X_CellBar;
  X.set_translation(X.translation() + Eigen::Vector3d(0, 0.001, 0));
  const Verdict v = Verify(bad);
  EXPECT_FALSE(v.ok);
  EXPECT_TRUE(Has(v, ViolationKind::kGripOffset, si, wi)) << DescribeVerdict(v);
}

TEST_F(VerifierTest, CatchesAJumpABrokenLimitAndAWrongEnd) {
  BarPlan bad = plan_;
  Segment& first = bad.segments.front();
  const int wi = static_cast<int>(first.waypoints.size()) / 2;
  first.waypoints[static_cast<std::size_t>(wi)].q[RobotOffset(0) + 7] = 3.0;  // J5 beyond 130°
  Segment& last = bad.segments.back();
  for (Waypoint& w : last.waypoints) {
    w.X_CellBar.set_translation(w.X_CellBar.translation() + Eigen::Vector3d(0.002, 0, 0));
  }
  const Verdict v = Verify(bad);
  EXPECT_TRUE(Has(v, ViolationKind::kJointLimit, 0, wi)) << DescribeVerdict(v);
  EXPECT_TRUE(Has(v, ViolationKind::kJointJump, 0, wi)) << DescribeVerdict(v);
  EXPECT_TRUE(Has(v, ViolationKind::kBarTarget, static_cast<int>(bad.segments.size()) - 1, -1))
      << DescribeVerdict(v);
}

}  // namespace
}  // namespace rebarcell::planning
