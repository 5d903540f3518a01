// rc4's edge U-bars (docs/decisions.md, "U-bars (2026-12-14, morning)"): the grips of the
// x-face U-bars, the tie-release rule of short U-bars (planner and verifier share it) and the
// verifier's check of that rule on a tampered plan.
#include <algorithm>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/collision/query_context.h"
#include "core/model/reference_cages.h"
#include "core/planning/bar_planner.h"
#include "core/planning/bar_task.h"
#include "core/planning/verifier.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

using testing::BarLabelled;
using testing::ReferenceScene;

std::vector<Eigen::Vector3d> GripPointsOf(const model::Cage& cage, model::RebarId bar) {
  std::vector<Eigen::Vector3d> out;
  for (const model::GripPoint& g : cage.supplementary->grips) {
    if (g.bar == bar) out.push_back(g.X_RebarGrip.translation());
  }
  return out;
}

// Every rc4 U-bar is short (each point within 0.6 m of both grips): one tie before the first
// release. Straight bars need two; so does a U-bar with 0.8 m legs.
TEST(Rc4UBarsTest, ShortUBarsNeedOneTieBeforeTheFirstRelease) {
  const model::Cage cage = model::GenerateRc4();
  int u = 0;
  for (const model::Rebar& b : cage.bars) {
    const int n = TiesBeforeFirstRelease(b, GripPointsOf(cage, b.id));
    if (b.shape == model::ShapeKind::kU) {
      ++u;
      EXPECT_EQ(n, 1) << b.label();
    } else {
      EXPECT_EQ(n, 2) << b.label();
    }
  }
  EXPECT_EQ(u, 44);
  model::Rc4Params long_legs;
  long_legs.u_leg_m = 0.8;
  const model::Cage cage2 = model::GenerateRc4(long_legs);
  for (const model::Rebar& b : cage2.bars) {
    if (b.shape == model::ShapeKind::kU) {
      EXPECT_EQ(TiesBeforeFirstRelease(b, GripPointsOf(cage2, b.id)), 2) << b.label();
    }
  }
}

// The x-face U-bars but the last of each face are gripped from outside the face (tool axis
// along the leg, pointing into the cage): the wrists stand outside the cage, and the robot over
// the cage takes the upper grip (robot 3 on x = 0, robot 1 on x = L), so that its arm comes down
// outside the face above the top mat. C-11 and C-22 keep the grip along the face from +y.
TEST(Rc4UBarsTest, XFaceUBarsAreGrippedFromOutsideTheFace) {
  const PlanningScene& scene = ReferenceScene("rc4");
  const model::Cage& cage = scene.cage;
  for (int k = 1; k <= 22; ++k) {
    const model::Rebar& bar = BarLabelled(scene, "C-" + std::to_string(k));
    ASSERT_EQ(bar.shape, model::ShapeKind::kU);
    const bool face0 = k <= 11;
    std::map<int, geometry::RigidTransform> X_CageGrip;
    for (const model::GripPoint& g : cage.supplementary->grips) {
      if (g.bar == bar.id) X_CageGrip[g.robot] = bar.X_CageRebar * g.X_RebarGrip;
    }
    ASSERT_EQ(X_CageGrip.size(), 2u) << bar.label();
    const Eigen::Vector3d z1 = X_CageGrip[0].rotation().col(2), z3 = X_CageGrip[2].rotation().col(2);
    if (k == 11 || k == 22) {
      EXPECT_NEAR(z1.y(), -1.0, 1e-9) << bar.label();
      EXPECT_NEAR(z3.y(), -1.0, 1e-9) << bar.label();
      continue;
    }
    const double sx = face0 ? 1.0 : -1.0;
    EXPECT_NEAR(z1.x(), sx, 1e-9) << bar.label();
    EXPECT_NEAR(z3.x(), sx, 1e-9) << bar.label();
    // The robot on the cage side of the face holds the upper grip.
    const double z_r1 = X_CageGrip[0].translation().z(), z_r3 = X_CageGrip[2].translation().z();
    if (face0) {
      EXPECT_GT(z_r3, z_r1 + 0.2) << bar.label();
    } else {
      EXPECT_GT(z_r1, z_r3 + 0.2) << bar.label();
    }
  }
}

// The verifier checks the short-U rule: C-24 (y = 0 face) plans and verifies with both of its
// ties made while both placing robots hold it. Made to look as if robot 3 had let go before the
// second tie, the plan breaks no tie-count rule (one tie holds a short U before the first
// release); as if both had let go, it does ("held by only 1 ties (2 needed)").
TEST(Rc4UBarsTest, VerifierHoldsAShortUBarOnOneTieWhileOneRobotStillGripsIt) {
  const PlanningScene& scene = ReferenceScene("rc4");
  collision::QueryContext ctx(*scene.world);
  const BarPlan plan = testing::PlanMarked(scene, "C-24", PlannerParams{}, 1, ctx);
  ASSERT_TRUE(plan.ok()) << plan.message;
  const Verdict ok = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
  ASSERT_TRUE(ok.ok) << DescribeVerdict(ok);
  // The ties in the order they are made.
  std::vector<std::int64_t> order;
  for (const Segment& s : plan.segments) {
    if (s.kind == SegmentKind::kTie && s.tie_contact && s.tie &&
        std::find(order.begin(), order.end(), s.tie->value()) == order.end()) {
      order.push_back(s.tie->value());
    }
  }
  ASSERT_EQ(order.size(), 2u);
  auto tampered = [&](const std::vector<int>& gripping) {
    BarPlan p = plan;
    for (Segment& s : p.segments) {
      if (s.kind == SegmentKind::kTie && s.tie_contact && s.tie && s.tie->value() == order[1]) {
        s.gripping = gripping;
      }
    }
    return VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, p);
  };
  auto has_tie_count_violation = [](const Verdict& v, const std::string& what) {
    for (const Violation& x : v.violations) {
      if (x.message.find(what) != std::string::npos) return true;
    }
    return false;
  };
  const Verdict one = tampered({0});
  EXPECT_FALSE(has_tie_count_violation(one, "held by only")) << DescribeVerdict(one);
  const Verdict both = tampered({});
  EXPECT_TRUE(has_tie_count_violation(
      both, "made after both placing robots let go of the bar held by only 1 ties (2 needed)"))
      << DescribeVerdict(both);
}

}  // namespace
}  // namespace rebarcell::planning
