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

}  // namespace
}  // namespace rebarcell::planning
