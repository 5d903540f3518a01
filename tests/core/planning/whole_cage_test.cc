// Whole cages planned and verified end to end: `mini`, the small mat that the service's
// end-to-end tests and the demo use, and rc1 on its beam jig in the beam-jig cell (docs/
// decisions.md "rc1 on a beam jig"; rc1 on the table cannot be tied in this cell, "rc1 cannot be
// built in this cell").
#include <gtest/gtest.h>

#include "core/model/reference_cages.h"
#include "core/planning/cage_planner.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

// Plans every bar of `scene` (two threads) and expects each planned and verified, and every one
// of the cage's `ties` ties made.
void ExpectPlansCompletelyAndVerifies(const PlanningScene& scene, int bars, int ties) {
  ASSERT_EQ(static_cast<int>(scene.cage.bars.size()), bars);
  ASSERT_TRUE(scene.cage.supplementary.has_value());
  ASSERT_EQ(static_cast<int>(scene.cage.supplementary->ties.size()), ties);
  CagePlanParams params;
  params.threads = 2;
  const CagePlan plan = PlanCage(scene, params);
  const CagePlanReport& report = plan.report;
  EXPECT_EQ(report.bars_total, bars);
  EXPECT_EQ(report.bars_planned, bars) << DescribeCagePlan(plan);
  EXPECT_EQ(report.bars_failed, 0);
  EXPECT_TRUE(report.verified);
  for (const BarResult& b : plan.bars) {
    EXPECT_TRUE(b.planned()) << b.label << ": " << b.FailureReason();
    EXPECT_TRUE(b.verdict.ok) << b.label;
  }
  EXPECT_EQ(report.ties, ties);
  EXPECT_GT(report.cycle_time_s, 0.0);
}

TEST(WholeCageTest, MiniMatPlansCompletelyAndVerifies) {
  ExpectPlansCompletelyAndVerifies(MakePlanningScene(testing::DefaultCell(), model::GenerateReferenceCage("mini")), 7, 11);
}

// rc1, the 30-bar beam (9 longitudinal bars, 21 closed stirrups slid on over the bar ends), on
// its jig: every bar plans and passes the verifier, every one of its 139 ties is made.
TEST(WholeCageTest, Rc1OnItsJigPlansCompletelyAndVerifies) {
  ExpectPlansCompletelyAndVerifies(testing::Rc1JigScene(), 30, 139);
}

}  // namespace
}  // namespace rebarcell::planning
