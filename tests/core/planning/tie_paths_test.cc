// The tying robot's free paths between ties (docs/decisions.md, "Tie paths (2026-12-14)"):
// RRT-Connect with joint 6 sampled only between its start and goal values, an 8000-iteration
// budget, and a via state with the arm folded high when a move has no direct path.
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

BarPlan PlanBar(const PlanningScene& scene, const std::string& mark, const PlannerParams& params,
                std::uint64_t seed, collision::QueryContext& ctx) {
  const BarTaskResult task = MakeBarTask(scene.cage, BarLabelled(scene, mark).id);
  EXPECT_TRUE(task.ok()) << (task.problems.empty() ? "" : task.problems.front());
  return PlanBarWithSeed(*scene.cell, *scene.world, ctx, scene.cage, task.task, params, seed);
}

// rc4 B-20, a top-mat bar: on main before this change (seed 1) robot 2's path to the approach
// of tie #219, between the placing robots' arms, was not found in 4000 iterations. It plans and
// verifies now, and every RRT path of the tying robot keeps J6 between its end values.
TEST(TiePathsTest, Rc4B20PlansAndItsTiePathsKeepJoint6BetweenTheirEnds) {
  const PlanningScene& scene = ReferenceScene("rc4");
  collision::QueryContext ctx(*scene.world);
  const BarPlan plan = PlanBar(scene, "B-20", PlannerParams{}, kSeed, ctx);
  ASSERT_TRUE(plan.ok()) << plan.message;
  const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
  EXPECT_TRUE(v.ok) << DescribeVerdict(v);
  // Every RRT path of the tying robot keeps J6 between the values at its ends (a free-space
  // tie segment without a via state is one RRT path).
  const int j6 = RobotOffset(1) + 8;
  int rrt_paths = 0;
  for (const Segment& s : plan.segments) {
    if (s.kind != SegmentKind::kTie || s.motion != MotionKind::kFreeSpace) continue;
    ++rrt_paths;
    const double a = s.waypoints.front().q[j6], b = s.waypoints.back().q[j6];
    for (const Waypoint& w : s.waypoints) {
      EXPECT_GE(w.q[j6], std::min(a, b) - 1e-12);
      EXPECT_LE(w.q[j6], std::max(a, b) + 1e-12);
    }
  }
  EXPECT_GT(rrt_paths, 0);
}

}  // namespace
}  // namespace rebarcell::planning
