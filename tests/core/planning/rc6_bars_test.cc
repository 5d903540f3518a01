// rc6's bars, planned in the cage as it stands before each and checked by the independent
// verifier (docs/decisions.md, "rc6 bars (2026-12-14, morning)").
#include <gtest/gtest.h>

#include "core/collision/query_context.h"
#include "core/planning/bar_planner.h"
#include "core/planning/verifier.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

using testing::PlanMarked;
using testing::ReferenceScene;

constexpr std::uint64_t kSeed = 1;


// rc6 A-23, a top-mat bar along x: robot 1 lets go after a tie (build order) and must leave past
// the tying robot, which stands at that tie's approach right beside robot 1's grip. Robot 1's
// forearm above its grip hit the tying tool ("robot 1 cannot move between home and its grip: the
// goal configuration is not valid (in collision: robot 1 link_4 vs robot 2 tying_tool_body)").
// Now the tying robot steps aside to its waiting place while robot 1 leaves, and then goes on to
// the next tie; the plan verifies.
TEST(Rc6BarsTest, TopBarA23LetsRobot1LeaveWhileTheTyingRobotWaitsAside) {
  const PlanningScene& scene = ReferenceScene("rc6");
  collision::QueryContext ctx(*scene.world);
  PlannerParams direct_only;
  direct_only.tie.wait_aside_for_returns = false;
  const BarPlan before = PlanMarked(scene, "A-23", direct_only, kSeed, ctx);
  ASSERT_FALSE(before.ok());
  EXPECT_NE(before.message.find("robot 1 cannot move between home and its grip"), std::string::npos)
      << before.message;

  const PlannerParams params;
  const BarPlan plan = PlanMarked(scene, "A-23", params, kSeed, ctx);
  ASSERT_TRUE(plan.ok()) << plan.message;
  const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
  EXPECT_TRUE(v.ok) << DescribeVerdict(v);
  // Between two ties robot 1 retreats from the bar while robot 2 waits at its waiting y.
  const int y2 = RobotOffset(1) + 1;
  bool tied_before = false, waited = false;
  for (const Segment& s : plan.segments) {
    if (s.kind == SegmentKind::kTie && s.tie_contact) tied_before = true;
    if (!tied_before || s.kind != SegmentKind::kRetreat || s.robot != 0) continue;
    bool all_aside = true;
    for (const Waypoint& w : s.waypoints) all_aside = all_aside && w.q[y2] == params.idle_tying_gantry_y_m;
    waited = waited || all_aside;
  }
  EXPECT_TRUE(waited);
}

// rc6 B-3 and B-37, bottom bars along y next to the two ends of the cage: a placing robot let go
// before a tie (build order) and is at home, and the tie before it lies less than a gantry
// separation from that robot's home x, so the tying robot's approach broke the gantry order
// ("robot 2 cannot reach the approach of tie #37: the goal configuration is not valid (it breaks
// a cell limit)"). With the tying robot aside while the robot comes back, both plan and verify.
TEST(Rc6BarsTest, EndBarsB3AndB37ReachTheirTieOnceTheReleasedRobotIsBack) {
  const PlanningScene& scene = ReferenceScene("rc6");
  collision::QueryContext ctx(*scene.world);
  PlannerParams direct_only;
  direct_only.tie.wait_aside_for_returns = false;
  for (const char* mark : {"B-3", "B-37"}) {
    const BarPlan before = PlanMarked(scene, mark, direct_only, kSeed, ctx);
    ASSERT_FALSE(before.ok()) << mark;
    EXPECT_NE(before.message.find("it breaks a cell limit"), std::string::npos) << before.message;
    const BarPlan plan = PlanMarked(scene, mark, PlannerParams{}, kSeed, ctx);
    ASSERT_TRUE(plan.ok()) << mark << ": " << plan.message;
    EXPECT_FALSE(plan.failed_tie.has_value()) << mark;
    const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
    EXPECT_TRUE(v.ok) << mark << ": " << DescribeVerdict(v);
  }
}

// rc6 B-49, a top transverse bar, and C-68, a U-bar of the y = 0 face: the transport search
// (following the grips) runs out of budget near the fixture (B-49: "robot 3 link_2 vs held bar";
// C-68: the waiting tying robot in the way of a gripper). The guided search steers the gantries
// to a pair of arms found holding the bar above the fixture (C-68 hung there by its web, legs
// down, gripped from above); both then plan and verify.
TEST(Rc6BarsTest, TransportsThatRunOutNearTheFixtureGetThereWhenGuided) {
  const PlanningScene& scene = ReferenceScene("rc6");
  collision::QueryContext ctx(*scene.world);
  PlannerParams unguided;
  unguided.transport.guide_samples = 0;
  for (const char* mark : {"B-49", "C-68"}) {
    const BarPlan before = PlanMarked(scene, mark, unguided, kSeed, ctx);
    ASSERT_FALSE(before.ok()) << mark;
    EXPECT_EQ(before.status, PlanStatus::kBudgetExhausted) << mark << ": " << before.message;
    const BarPlan plan = PlanMarked(scene, mark, PlannerParams{}, kSeed, ctx);
    ASSERT_TRUE(plan.ok()) << mark << ": " << plan.message;
    const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
    EXPECT_TRUE(v.ok) << mark << ": " << DescribeVerdict(v);
    if (std::string(mark) != "C-68") continue;
    // C-68 is picked hanging: at the first waypoint of the build its highest point is at the
    // fixture's height and its lowest the leg length below.
    const model::Rebar& bar = testing::BarLabelled(scene, mark);
    const geometry::RigidTransform& X_pick = plan.segments.front().waypoints.front().X_CellBar;
    double lo = 1e9, hi = -1e9;
    for (const auto& p : bar.SampledCenterline_Rebar().points) {
      lo = std::min(lo, (X_pick * p).z());
      hi = std::max(hi, (X_pick * p).z());
    }
    EXPECT_NEAR(hi, scene.cell->description().fixture.X_CellFixture.translation().z(), 1e-6);
    EXPECT_GT(hi - lo, 0.2) << "legs down";
  }
}

}  // namespace
}  // namespace rebarcell::planning
