// The whole-cage planner: every bar of the order planned and verified on a worker pool, the
// result independent of the thread count, failures named with their reason, the report's totals
// consistent with the bars.
#include "core/planning/cage_planner.h"

#include <algorithm>
#include <set>

#include <gtest/gtest.h>

#include "tests/core/model/part_of_cage.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

using testing::DefaultCell;

using model::testing::PartOfRc6;

std::string Fingerprint(const CagePlan& p) {
  std::string s;
  for (const BarResult& b : p.bars) {
    s += b.label + " " + std::to_string(b.attempts) + " " + std::string(ToString(b.plan.status)) + " " +
         (b.planned() ? PlanHash(b.plan) : b.plan.message) + "\n";
  }
  return s;
}

// The three bars B-66, B-52, A-1 of rc6, and their plan on one thread (two attempts per bar),
// made once for the tests below.
const PlanningScene& ThreeBars() {
  static const PlanningScene scene = MakePlanningScene(DefaultCell(), PartOfRc6({"B-66", "B-52", "A-1"}));
  return scene;
}
std::size_t three_bar_progress_calls = 0;
const CagePlan& ThreeBarPlan() {
  static const CagePlan plan = [] {
    CagePlanParams params;
    params.attempts_per_bar = 2;
    params.threads = 1;
    return PlanCage(ThreeBars(), params, {}, [&](std::size_t done, std::size_t total, const BarResult&) {
      ++three_bar_progress_calls;
      EXPECT_EQ(done, three_bar_progress_calls);
      EXPECT_EQ(total, 3u);
    });
  }();
  return plan;
}

TEST(CagePlannerTest, SamePlanOnOneAndTwoThreadsWithConsistentReport) {
  const PlanningScene& scene = ThreeBars();
  CagePlanParams params;
  params.attempts_per_bar = 2;
  const CagePlan& one = ThreeBarPlan();
  EXPECT_EQ(three_bar_progress_calls, 3u);
  params.threads = 2;
  const CagePlan two = PlanCage(scene, params);
  EXPECT_EQ(Fingerprint(one), Fingerprint(two));
  for (std::size_t i = 0; i < one.bars.size(); ++i) {
    EXPECT_EQ(SerializePlan(one.bars[i].plan), SerializePlan(two.bars[i].plan)) << one.bars[i].label;
  }
  // The report adds up; planned bars passed the verifier and are timed.
  const CagePlanReport& r = one.report;
  EXPECT_EQ(r.bars_total, 3);
  EXPECT_EQ(r.bars_planned + r.bars_failed, r.bars_total);
  EXPECT_EQ(r.verified, r.bars_failed == 0);
  EXPECT_EQ(two.report.threads, 2);
  double cycle = 0.0;
  for (const BarResult& b : one.bars) {
    EXPECT_GE(b.attempts, b.reused_from ? 0 : 1);  // a reused plan tries no seed
    EXPECT_LE(b.attempts, 2);
    if (b.planned()) {
      EXPECT_TRUE(b.verdict.ok);
      ASSERT_TRUE(b.timed.has_value());
      cycle += b.timed->cycle_time_s;
      EXPECT_TRUE(b.FailureReason().empty());
    } else {
      EXPECT_FALSE(b.FailureReason().empty()) << b.label;
    }
  }
  EXPECT_DOUBLE_EQ(r.cycle_time_s, cycle);
  // B-66 plans (see bar_planner_test.cc for B-52).
  EXPECT_TRUE(one.bars[0].planned()) << one.bars[0].FailureReason();
}

model::RebarId IdOf(const model::Cage& cage, const std::string& mark) {
  for (const model::Rebar& b : cage.bars) {
    if (b.label() == mark) return b.id;
  }
  ADD_FAILURE() << "no bar " << mark;
  return model::RebarId{};
}

// Replanning after a fault: a subset of the bars, the others before them in the order standing
// in their scenes. Each bar of the subset gets the plan it gets in the whole cage (with path
// reuse, a bar planned on its own in both: B-66 and A-1 are the first of their kind in both).
TEST(CagePlannerTest, ASubsetPlansExactlyThoseBarsWithTheSamePlansAsTheWholeCage) {
  const PlanningScene& scene = ThreeBars();
  CagePlanParams params;
  params.attempts_per_bar = 2;
  params.threads = 2;
  const CagePlan& whole = ThreeBarPlan();
  ASSERT_EQ(whole.bars.size(), 3u);
  // Listed out of order: the plan is still in installation order.
  params.only_bars = std::vector<model::RebarId>{IdOf(scene.cage, "A-1"), IdOf(scene.cage, "B-66")};
  std::size_t calls = 0;
  const CagePlan part = PlanCage(scene, params, {}, [&](std::size_t, std::size_t total, const BarResult&) {
    ++calls;
    EXPECT_EQ(total, 2u);
  });
  ASSERT_TRUE(part.error.empty()) << part.error;
  EXPECT_EQ(calls, 2u);
  ASSERT_EQ(part.bars.size(), 2u);
  EXPECT_EQ(part.bars[0].label, "B-66");
  EXPECT_EQ(part.bars[1].label, "A-1");
  EXPECT_EQ(part.report.bars_total, 2);
  EXPECT_EQ(part.report.bars_planned + part.report.bars_failed, 2);
  for (std::size_t i = 0; i < 2; ++i) {
    const BarResult& w = whole.bars[2 * i];
    const BarResult& p = part.bars[i];
    EXPECT_FALSE(p.reused_from.has_value());
    EXPECT_EQ(p.bar, w.bar);
    EXPECT_EQ(p.planned(), w.planned()) << p.label;
    EXPECT_EQ(SerializePlan(p.plan), SerializePlan(w.plan)) << p.label;
  }
}

TEST(CagePlannerTest, ASubsetWithAnUnknownOrRepeatedBarIsAClearError) {
  const PlanningScene scene = MakePlanningScene(DefaultCell(), PartOfRc6({"B-66", "B-52"}));
  CagePlanParams params;
  params.only_bars = std::vector<model::RebarId>{IdOf(scene.cage, "B-66"), model::RebarId{987654}};
  CagePlan p = PlanCage(scene, params);
  EXPECT_NE(p.error.find("bar #987654 is not in the installation order"), std::string::npos) << p.error;
  EXPECT_TRUE(p.bars.empty());
  params.only_bars = std::vector<model::RebarId>{IdOf(scene.cage, "B-66"), IdOf(scene.cage, "B-66")};
  p = PlanCage(scene, params);
  EXPECT_NE(p.error.find("listed twice"), std::string::npos) << p.error;
  EXPECT_TRUE(p.bars.empty());
  // An empty subset plans nothing (and so is not a verified cage).
  params.only_bars = std::vector<model::RebarId>{};
  p = PlanCage(scene, params);
  EXPECT_TRUE(p.error.empty()) << p.error;
  EXPECT_TRUE(p.bars.empty());
  EXPECT_EQ(p.report.bars_total, 0);
  EXPECT_FALSE(p.report.verified);
}

TEST(CagePlannerTest, ACageWithoutAnOrderIsAClearError) {
  model::Cage cage = PartOfRc6({"B-66"});
  cage.supplementary.reset();
  const PlanningScene scene = MakePlanningScene(DefaultCell(), cage);
  const CagePlan p = PlanCage(scene, CagePlanParams{});
  EXPECT_NE(p.error.find("installation order"), std::string::npos) << p.error;
  EXPECT_TRUE(p.bars.empty());
}

TEST(CagePlannerTest, CancelledBeforeStartPlansNothing) {
  const PlanningScene scene = MakePlanningScene(DefaultCell(), PartOfRc6({"B-66", "B-52"}));
  std::stop_source source;
  source.request_stop();
  const CagePlan p = PlanCage(scene, CagePlanParams{}, source.get_token());
  EXPECT_TRUE(p.cancelled);
  EXPECT_FALSE(p.report.verified);
  ASSERT_EQ(p.bars.size(), 2u);
  for (const BarResult& b : p.bars) EXPECT_EQ(b.plan.status, PlanStatus::kCancelled) << b.label;
}

TEST(CagePlannerTest, AttemptSeedsAreDistinctAndTheFirstIsThePlanSeed) {
  EXPECT_EQ(AttemptSeed(7, 0), 7u);
  std::set<std::uint64_t> seen;
  for (int a = 0; a < 50; ++a) EXPECT_TRUE(seen.insert(AttemptSeed(7, a)).second);
  EXPECT_NE(AttemptSeed(7, 1), AttemptSeed(8, 1));
}

}  // namespace
}  // namespace rebarcell::planning
