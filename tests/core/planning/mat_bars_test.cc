// The straight mat bars of rc4 that did not plan (docs/decisions.md, "Mat bars (2026-12-13,
// evening)"): each test names a bar that failed for one root cause and now plans and verifies.
#include <algorithm>

#include <gtest/gtest.h>

#include "core/collision/query_context.h"
#include "core/planning/bar_planner.h"
#include "core/planning/verifier.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

using testing::BarLabelled;
using testing::ReferenceScene;

constexpr std::uint64_t kSeed = 1;

// Plans `mark` of `cage` with seed 1 and checks the plan with the independent verifier.
void ExpectPlansAndVerifies(const std::string& cage, const std::string& mark) {
  const PlanningScene& scene = ReferenceScene(cage);
  collision::QueryContext ctx(*scene.world);
  const model::Rebar& bar = BarLabelled(scene, mark);
  const BarTaskResult task = MakeBarTask(scene.cage, bar.id);
  ASSERT_TRUE(task.ok()) << (task.problems.empty() ? "" : task.problems.front());
  const BarPlan plan = PlanBarWithSeed(*scene.cell, *scene.world, ctx, scene.cage, task.task,
                                       PlannerParams{}, kSeed);
  ASSERT_TRUE(plan.ok()) << cage << " " << mark << ": " << plan.message;
  const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
  EXPECT_TRUE(v.ok) << cage << " " << mark << ": " << DescribeVerdict(v);
  EXPECT_EQ(plan.segments.back().waypoints.back().q, scene.cell->home());
}

// A-23, a bottom y-bar: both grips at the same x, so the outer robots must straddle it two
// gantry separations (0.8 m) apart. Phase 2 of the place sampling was bounded only by the
// other robot's extreme reach and every one of its 2208 pairs still broke the gantry order;
// now each robot samples at least one separation outside the middle of the two grips.
TEST(MatBarsTest, Rc4TransverseBottomBarA23FindsAPlacePairThatKeepsTheGantryOrder) {
  ExpectPlansAndVerifies("rc4", "A-23");
}

// B-8 rests on three chairs; gripped at 0.22 L the fingers came down on chair-3 ("robot 1
// finger_left vs support chair-3" in 874 of the samples; B-4 and B-6 alike). The top mat is now
// gripped at 0.18 L / 0.82 L.
TEST(MatBarsTest, Rc4TopBarB8GrippedClearOfItsChairs) { ExpectPlansAndVerifies("rc4", "B-8"); }

// B-13, a top x-bar with seven ties: at 0.22 L only one of them lay clear of both grippers
// (the next, 9 cm from robot 1's grip, could not be reached while both robots held the bar,
// and a robot may let go only after two ties). With the grips further out, three ties lie
// between them before the first release.
TEST(MatBarsTest, Rc4TopBarB13HasTwoTiesBetweenTheGripsAndPlans) {
  const PlanningScene& scene = ReferenceScene("rc4");
  const model::Rebar& bar = BarLabelled(scene, "B-13");
  const model::TieInstruction* instr = nullptr;
  for (const auto& ti : scene.cage.supplementary->tie_instructions) {
    if (ti.bar == bar.id) instr = &ti;
  }
  ASSERT_NE(instr, nullptr);
  ASSERT_FALSE(instr->releases.empty());
  const auto first_release =
      std::find(instr->tie_order.begin(), instr->tie_order.end(), instr->releases.front().before_tie);
  EXPECT_GE(first_release - instr->tie_order.begin(), 3);
  ExpectPlansAndVerifies("rc4", "B-13");
}

// A-32, a bottom y-bar: the transport search exhausted its budget lowering it into the fixture
// (robot 1 link_3 in the cage, robot 3 base vs link_2). Carried high above the cage and the
// fixture, the gantry's upper limit leaves each shoulder only 0.2-0.35 m above its wrist, and
// following the grips or a short random reach folds the arm into itself. The search now tries
// the arms at 0.75 of their reach after following the grips.
TEST(MatBarsTest, Rc4BottomBarA32ReachesTheFixtureWithTheArmsAtAComfortableReach) {
  ExpectPlansAndVerifies("rc4", "A-32");
}

// A-13 (bottom x-bar) and B-9 (top x-bar): the transport search exhausted its budget with
// "robot 3 base vs robot 3 link_2", A-13 lowering into the fixture. Robot 3 stands right of its
// grip, so it reaches towards -x; mounted like robot 1 (J1 = 0 along +x, J1 within ±170°) it
// could do that only with the arm thrown back over its own base (J2 near its -100° limit), which
// a bar carried high, the shoulder 0.2-0.35 m above the wrist, cannot keep off the base. The
// default cell now mounts robot 3 turned 180° about z, facing robot 1 (docs/decisions.md,
// "Mat bars (2026-12-14)").
TEST(MatBarsTest, Rc4BarsA13AndB9ReachTheFixtureWithRobot3FacingRobot1) {
  const PlanningScene& scene = ReferenceScene("rc4");
  EXPECT_NEAR(scene.cell->X_CellBase(2, Eigen::Vector3d::Zero()).rotation()(0, 0), -1.0, 1e-12);
  ExpectPlansAndVerifies("rc4", "A-13");
  ExpectPlansAndVerifies("rc4", "B-9");
}

}  // namespace
}  // namespace rebarcell::planning
