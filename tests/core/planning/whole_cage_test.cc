// Whole cages planned and verified end to end: `mini`, the small mat that the service's
// end-to-end tests and the demo use, and rc1 on its beam jig in the beam-jig cell (docs/
// decisions.md "rc1 on a beam jig"; rc1 on the table cannot be tied in this cell, "rc1 cannot be
// built in this cell").
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "core/formats/cell_json.h"
#include "core/model/reference_cages.h"
#include "core/planning/cage_planner.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

TEST(WholeCageTest, MiniMatPlansCompletelyAndVerifies) {
  const model::Cage cage = model::GenerateReferenceCage("mini");
  ASSERT_EQ(cage.bars.size(), 7u);
  ASSERT_TRUE(cage.supplementary.has_value());
  ASSERT_EQ(cage.supplementary->ties.size(), 11u);
  const PlanningScene scene = MakePlanningScene(testing::DefaultCell(), cage);
  CagePlanParams params;
  params.threads = 2;
  const CagePlan plan = PlanCage(scene, params);
  const CagePlanReport& report = plan.report;
  EXPECT_EQ(report.bars_total, 7);
  EXPECT_EQ(report.bars_planned, 7) << DescribeCagePlan(plan);
  EXPECT_EQ(report.bars_failed, 0);
  EXPECT_TRUE(report.verified);
  for (const BarResult& b : plan.bars) {
    EXPECT_TRUE(b.planned()) << b.label << ": " << b.FailureReason();
    EXPECT_TRUE(b.verdict.ok) << b.label;
  }
  // Every tie of the cage is made, once.
  EXPECT_EQ(report.ties, 11);
  EXPECT_GT(report.cycle_time_s, 0.0);
}

// rc1, the 30-bar beam (9 longitudinal bars, 21 closed stirrups slid on over the bar ends), on
// its jig: every bar plans and passes the verifier, every one of its 139 ties is made.
TEST(WholeCageTest, Rc1OnItsJigPlansCompletelyAndVerifies) {
  const auto cell = std::make_shared<const kinematics::CellModel>(
      formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/beam-jig.json"));
  const model::Cage cage = model::GenerateReferenceCage("rc1", "jig");
  ASSERT_EQ(cage.bars.size(), 30u);
  ASSERT_TRUE(cage.supplementary.has_value());
  ASSERT_EQ(cage.supplementary->ties.size(), 139u);
  const PlanningScene scene = MakePlanningScene(cell, cage);
  CagePlanParams params;
  params.threads = 2;
  const CagePlan plan = PlanCage(scene, params);
  const CagePlanReport& report = plan.report;
  EXPECT_EQ(report.bars_total, 30);
  EXPECT_EQ(report.bars_planned, 30) << DescribeCagePlan(plan);
  EXPECT_EQ(report.bars_failed, 0);
  EXPECT_TRUE(report.verified);
  for (const BarResult& b : plan.bars) {
    EXPECT_TRUE(b.planned()) << b.label << ": " << b.FailureReason();
    EXPECT_TRUE(b.verdict.ok) << b.label;
  }
  EXPECT_EQ(report.ties, 139);
  EXPECT_GT(report.cycle_time_s, 0.0);
}

}  // namespace
}  // namespace rebarcell::planning
