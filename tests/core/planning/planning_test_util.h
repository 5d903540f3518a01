#pragma once
// Shared set-up of the planning tests: the default cell and the reference cages placed in it,
// built once per test binary.
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include <gtest/gtest.h>

#include "core/collision/query_context.h"
#include "core/formats/cell_json.h"
#include "core/model/reference_cages.h"
#include "core/planning/bar_planner.h"
#include "core/planning/bar_task.h"
#include "core/planning/cage_planner.h"
#include "core/planning/planning_scene.h"

namespace rebarcell::planning::testing {

inline std::shared_ptr<const kinematics::CellModel> DefaultCell() {
  static const std::shared_ptr<const kinematics::CellModel> cell =
      std::make_shared<const kinematics::CellModel>(
          formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json"));
  return cell;
}

// The reference cage `name` ("rc1" ... "rc6") in the default cell, made once.
inline const PlanningScene& ReferenceScene(const std::string& name) {
  static std::mutex mu;
  static std::map<std::string, std::unique_ptr<PlanningScene>> scenes;
  std::lock_guard<std::mutex> lock(mu);
  auto& s = scenes[name];
  if (!s) {
    s = std::make_unique<PlanningScene>(
        MakePlanningScene(DefaultCell(), model::GenerateReferenceCage(name)));
  }
  return *s;
}

// rc1 on its beam jig ("rc1", variant "jig") in cells/beam-jig.json, the cell it is planned in
// (docs/decisions.md "rc1 on a beam jig"), made once.
inline const PlanningScene& Rc1JigScene() {
  static const PlanningScene scene = MakePlanningScene(
      std::make_shared<const kinematics::CellModel>(
          formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/beam-jig.json")),
      model::GenerateReferenceCage("rc1", "jig"));
  return scene;
}

// The bar of `scene` labelled `label` (its mark, e.g. "B-52"); a test failure and the first
// bar when there is none.
inline const model::Rebar& BarLabelled(const PlanningScene& scene, const std::string& label) {
  for (const model::Rebar& b : scene.cage.bars) {
    if (b.label() == label) return b;
  }
  ADD_FAILURE() << scene.cage.name << " has no bar " << label;
  return scene.cage.bars.front();
}

// Bar `mark` of `scene` planned with `params` and `seed` in the cage as it stands before it
// (its task made from the cage's supplementary data; a test failure when that fails).
inline BarPlan PlanMarked(const PlanningScene& scene, const std::string& mark, const PlannerParams& params,
                          std::uint64_t seed, collision::QueryContext& ctx) {
  const BarTaskResult task = MakeBarTask(scene.cage, BarLabelled(scene, mark).id);
  EXPECT_TRUE(task.ok()) << mark << ": " << (task.problems.empty() ? "" : task.problems.front());
  return PlanBarWithSeed(*scene.cell, *scene.world, ctx, scene.cage, task.task, params, seed);
}

// Plans every bar of `scene` (two threads) and expects each planned and verified, and every one
// of the cage's `ties` ties made.
inline void ExpectPlansCompletelyAndVerifies(const PlanningScene& scene, int bars, int ties) {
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

}  // namespace rebarcell::planning::testing
