// The tying robot's free paths between ties (docs/decisions.md, "Tie paths (2026-12-14)"):
// RRT-Connect with joint 6 sampled only between its start and goal values, an 8000-iteration
// budget, and a via state with the arm folded high when a move has no direct path.
#include <algorithm>

#include <gtest/gtest.h>

#include "core/collision/query_context.h"
#include "core/geometry/random_generator.h"
#include "core/planning/bar_planner.h"
#include "core/planning/rrt_connect.h"
#include "core/planning/time_parameterization.h"
#include "core/planning/verifier.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

using testing::PlanMarked;
using testing::ReferenceScene;

constexpr std::uint64_t kSeed = 1;

// rc4 B-20, a top-mat bar: on main before this change (seed 1) robot 2's path to the approach
// of tie #219, between the placing robots' arms, was not found in 4000 iterations. It plans and
// verifies now, and every RRT path of the tying robot keeps J6 between its end values. With
// the tie candidates of "Tie time (2026-12-14, morning)" every tie of B-20 is reached by a
// direct joint move; one candidate per tie (the first found) keeps its RRT paths, and the
// smoothing of them (on) must keep J6 between the ends too.
TEST(TiePathsTest, Rc4B20PlansAndItsTiePathsKeepJoint6BetweenTheirEnds) {
  const PlanningScene& scene = ReferenceScene("rc4");
  collision::QueryContext ctx(*scene.world);
  PlannerParams params;
  params.tie.candidates = 1;
  const BarPlan plan = PlanMarked(scene, "B-20", params, kSeed, ctx);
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

// Tie configurations near the last one and smoothed tie paths (docs/decisions.md, "Tie time
// (2026-12-14, morning)"): mini's A-3 (seed 1, three ties) plans and verifies with the defaults
// and with one candidate per tie and no smoothing; the defaults tie it in less time (a
// deterministic plan duration at the default timing, not a measured time).
TEST(TiePathsTest, MiniA3TiesFasterWithNearConfigurationsAndSmoothPaths) {
  const PlanningScene& scene = ReferenceScene("mini");
  collision::QueryContext ctx(*scene.world);
  PlannerParams first_found;
  first_found.tie.candidates = 1;
  first_found.tie.smooth_attempts = 0;
  double tying_s[2] = {0.0, 0.0};
  int i = 0;
  for (const PlannerParams& params : {PlannerParams{}, first_found}) {
    const BarPlan plan = PlanMarked(scene, "A-3", params, kSeed, ctx);
    ASSERT_TRUE(plan.ok()) << plan.message;
    const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
    EXPECT_TRUE(v.ok) << DescribeVerdict(v);
    const TimedBarPlan timed = TimeParameterize(*scene.cell, plan, TimingParams{});
    EXPECT_GT(timed.ties, 0);
    tying_s[i++] = timed.tying_time_s;
  }
  EXPECT_LT(tying_s[0], tying_s[1]);
}

// Partial shortcutting (docs/decisions.md, "Tie time (2026-12-14, morning)") in a plane with a
// square obstacle: the path up, across above it and down again is cut to a shorter one whose
// every edge passes the motion check; the ends are kept and the same draws give the same path.
TEST(TiePathsTest, PartialShortcutsCutCornersAndKeepEveryEdgeValid) {
  auto free_at = [](const Eigen::VectorXd& p) {
    return !(p.x() > 0.8 && p.x() < 1.2 && p.y() > -0.5 && p.y() < 0.5);
  };
  int checks = 0;
  const MotionValidFn valid = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    ++checks;
    const int n = 1 + static_cast<int>((b - a).norm() / 0.001);
    for (int i = 0; i <= n; ++i) {
      if (!free_at(a + (b - a) * (static_cast<double>(i) / n))) return false;
    }
    return true;
  };
  auto pt = [](double x, double y) {
    Eigen::VectorXd v(2);
    v << x, y;
    return v;
  };
  const std::vector<Eigen::VectorXd> path = {pt(0, 0), pt(0, 1), pt(2, 1), pt(2, 0)};
  const Eigen::VectorXd inv_speed = Eigen::VectorXd::Ones(2);
  auto length = [&](const std::vector<Eigen::VectorXd>& p) {
    double l = 0.0;
    for (std::size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).cwiseAbs().maxCoeff();
    return l;
  };
  auto run = [&](std::uint64_t seed) {
    geometry::RandomGenerator rng(seed);
    return ShortcutPathPartial(path, valid, [&rng] { return rng.Uniform01(); }, 100, inv_speed);
  };
  const std::vector<Eigen::VectorXd> cut = run(5);
  ASSERT_GE(cut.size(), 2u);
  EXPECT_EQ(cut.front(), path.front());
  EXPECT_EQ(cut.back(), path.back());
  for (std::size_t i = 1; i < cut.size(); ++i) EXPECT_TRUE(valid(cut[i - 1], cut[i])) << i;
  // Up 1, across 2, down 1 is 4 in the max-norm; over the corner of the obstacle at (0.8, 0.5)
  // and (1.2, 0.5) the best is about 0.8 + 0.4 + 0.8 = 2.0.
  EXPECT_LT(length(cut), 0.75 * length(path));
  // The vertex-only shortcutting cannot cut the corners of a four-state path (no pair of
  // states two apart sees the other past the obstacle).
  geometry::RandomGenerator rng0(5);
  const auto vertex_only = ShortcutPath(path, valid, [&rng0] { return rng0.Uniform01(); }, 100);
  EXPECT_DOUBLE_EQ(length(vertex_only), length(path));
  const std::vector<Eigen::VectorXd> again = run(5);
  ASSERT_EQ(again.size(), cut.size());
  for (std::size_t i = 0; i < cut.size(); ++i) EXPECT_EQ(again[i], cut[i]);
  EXPECT_GT(checks, 0);
}

}  // namespace
}  // namespace rebarcell::planning
