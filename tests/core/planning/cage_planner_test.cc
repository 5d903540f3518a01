// The whole-cage planner: every bar of the order planned and verified on a worker pool, the
// result independent of the thread count, failures named with their reason, the report's totals
// consistent with the bars.
#include "core/planning/cage_planner.h"

#include <algorithm>
#include <set>

#include <gtest/gtest.h>

#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

using testing::DefaultCell;

// rc6 cut down to the bars with the given marks, in this order (their ties among themselves
// kept): a small cage that plans in seconds.
model::Cage PartOfRc6(const std::vector<std::string>& marks) {
  model::Cage rc6 = model::GenerateReferenceCage("rc6");
  model::Cage part = rc6;
  part.name = "rc6-part";
  part.bars.clear();
  std::set<std::int64_t> ids;
  model::SupplementaryData sup;
  for (const std::string& m : marks) {
    for (const model::Rebar& b : rc6.bars) {
      if (b.label() != m) continue;
      part.bars.push_back(b);
      ids.insert(b.id.value());
      sup.installation_order.push_back(b.id);
    }
  }
  std::set<std::int64_t> ties;
  for (const model::GripPoint& g : rc6.supplementary->grips) {
    if (ids.count(g.bar.value())) sup.grips.push_back(g);
  }
  for (const model::TiePoint& t : rc6.supplementary->ties) {
    if (ids.count(t.bar_a.value()) && ids.count(t.bar_b.value())) {
      sup.ties.push_back(t);
      ties.insert(t.id.value());
    }
  }
  for (model::TieInstruction in : rc6.supplementary->tie_instructions) {
    if (!ids.count(in.bar.value())) continue;
    std::erase_if(in.tie_order, [&](model::TieId t) { return !ties.count(t.value()); });
    std::erase_if(in.releases, [&](const model::Release& r) { return !ties.count(r.before_tie.value()); });
    sup.tie_instructions.push_back(in);
  }
  part.supplementary = sup;
  return part;
}

std::string Fingerprint(const CagePlan& p) {
  std::string s;
  for (const BarResult& b : p.bars) {
    s += b.label + " " + std::to_string(b.attempts) + " " + std::string(ToString(b.plan.status)) + " " +
         (b.planned() ? PlanHash(b.plan) : b.plan.message) + "\n";
  }
  return s;
}

TEST(CagePlannerTest, SamePlanOnOneAndTwoThreadsWithConsistentReport) {
  const PlanningScene scene = MakePlanningScene(DefaultCell(), PartOfRc6({"B-66", "B-52", "A-1"}));
  CagePlanParams params;
  params.attempts_per_bar = 2;
  params.threads = 1;
  std::size_t calls = 0;
  const CagePlan one = PlanCage(scene, params, {}, [&](std::size_t done, std::size_t total, const BarResult&) {
    ++calls;
    EXPECT_EQ(done, calls);
    EXPECT_EQ(total, 3u);
  });
  EXPECT_EQ(calls, 3u);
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
    EXPECT_GE(b.attempts, 1);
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
