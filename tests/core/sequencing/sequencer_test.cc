// Sequence generation and checking on the reference cages (supplementary data stripped).
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "core/formats/cage_json.h"
#include "core/geometry/segment_distance.h"
#include "core/model/crossings.h"
#include "core/sequencing/sequencer.h"
#include "tests/core/sequencing/sequencing_test_util.h"

namespace rebarcell::sequencing {
namespace {

using testing::Scene;

double DistanceToBar(const model::Rebar& bar, const Eigen::Vector3d& p_Cage) {
  const auto c = bar.SampledCenterline_Cage();
  double best = 1e9;
  for (std::size_t i = 0; i + 1 < c.points.size(); ++i) {
    best = std::min(best, geometry::SegmentSegmentDistance(p_Cage, p_Cage, c.points[i], c.points[i + 1]));
  }
  return best;
}

bool Orthonormal(const Eigen::Matrix3d& R) {
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-9 && std::abs(R.determinant() - 1) < 1e-9;
}

// Everything a generated sequence must satisfy, whatever the cage.
void ExpectCompleteSequence(const model::Cage& cage, const SequenceResult& r, int min_ties) {
  ASSERT_TRUE(r.ok()) << cage.name << ": " << (r.infeasible.empty() ? "" : r.infeasible.front().message);
  for (const Infeasibility& f : r.infeasible) {
    EXPECT_TRUE(IsCellReachProblem(f.kind)) << f.message;
    EXPECT_TRUE(f.bar.has_value()) << f.message;
  }
  const model::SupplementaryData& s = r.sequence;
  // The order: every bar exactly once.
  ASSERT_EQ(s.installation_order.size(), cage.bars.size());
  std::map<std::int64_t, int> pos;
  for (std::size_t k = 0; k < s.installation_order.size(); ++k) {
    ASSERT_NE(cage.FindBar(s.installation_order[k]), nullptr);
    EXPECT_TRUE(pos.emplace(s.installation_order[k].value(), static_cast<int>(k)).second);
  }
  // Two grips per bar, robots 0 and 2, on the bar, orthonormal, z perpendicular to the bar.
  std::map<std::int64_t, std::set<int>> grip_robots;
  for (const model::GripPoint& g : s.grips) {
    const model::Rebar& bar = *cage.FindBar(g.bar);
    const geometry::RigidTransform X_CageGrip = bar.X_CageRebar * g.X_RebarGrip;
    EXPECT_LT(DistanceToBar(bar, X_CageGrip.translation()), 1e-3) << bar.label();
    EXPECT_TRUE(Orthonormal(X_CageGrip.rotation())) << bar.label();
    EXPECT_TRUE(grip_robots[g.bar.value()].insert(g.robot).second) << bar.label();
  }
  for (const model::Rebar& bar : cage.bars) {
    EXPECT_EQ(grip_robots[bar.id.value()], (std::set<int>{0, 2})) << bar.label();
  }
  // Ties: the crossing's two bars, bar_a placed earlier, frame at the crossing.
  std::map<std::int64_t, int> ties_in;
  std::map<std::int64_t, const model::TiePoint*> by_id;
  for (const model::TiePoint& t : s.ties) {
    const model::Rebar& a = *cage.FindBar(t.bar_a);
    const model::Rebar& b = *cage.FindBar(t.bar_b);
    EXPECT_LT(pos.at(t.bar_a.value()), pos.at(t.bar_b.value())) << "tie #" << t.id.value();
    const double reach = 0.5 * (a.diameter_m + b.diameter_m) + 0.007;
    EXPECT_LT(DistanceToBar(a, t.X_CageTie.translation()), reach) << "tie #" << t.id.value();
    EXPECT_LT(DistanceToBar(b, t.X_CageTie.translation()), reach) << "tie #" << t.id.value();
    EXPECT_TRUE(Orthonormal(t.X_CageTie.rotation())) << "tie #" << t.id.value();
    EXPECT_TRUE(by_id.emplace(t.id.value(), &t).second);
    ++ties_in[t.bar_b.value()];
  }
  // Every bar that does not rest on the table or a chair has min_ties ties to earlier bars.
  ASSERT_EQ(r.bars.size(), cage.bars.size());
  for (const BarSequenceReport& b : r.bars) {
    EXPECT_EQ(b.ties, ties_in[b.bar.value()]) << b.label;
    if (!b.rests) {
      EXPECT_GE(b.ties, min_ties) << b.label << " at " << b.position;
    }
  }
  // Tie instructions: one per bar in order; each tie once, in its bar's instruction; releases
  // only of placing robots, at a tie of that bar, after min_ties ties unless the bar rests.
  ASSERT_EQ(s.tie_instructions.size(), cage.bars.size());
  std::set<std::int64_t> seen;
  for (std::size_t k = 0; k < s.tie_instructions.size(); ++k) {
    const model::TieInstruction& ti = s.tie_instructions[k];
    EXPECT_EQ(ti.bar, s.installation_order[k]);
    for (model::TieId id : ti.tie_order) {
      ASSERT_TRUE(by_id.count(id.value()));
      EXPECT_EQ(by_id.at(id.value())->bar_b, ti.bar);
      EXPECT_TRUE(seen.insert(id.value()).second);
    }
    for (const model::Release& rel : ti.releases) {
      EXPECT_TRUE(rel.robot == 0 || rel.robot == 2);
      const auto it = std::find(ti.tie_order.begin(), ti.tie_order.end(), rel.before_tie);
      ASSERT_NE(it, ti.tie_order.end());
      if (!r.bars[k].rests) {
        EXPECT_GE(it - ti.tie_order.begin(), min_ties) << r.bars[k].label;
      }
    }
  }
  EXPECT_EQ(seen.size(), s.ties.size());
}

class GeneratedSequenceTest : public ::testing::TestWithParam<const char*> {};

TEST_P(GeneratedSequenceTest, EveryBarIsOrderedGrippedAndTied) {
  const planning::PlanningScene& scene = Scene(GetParam());
  ASSERT_FALSE(scene.cage.supplementary.has_value());
  SequencerParams params;
  const SequenceResult r = GenerateSequence(scene, params);
  ExpectCompleteSequence(scene.cage, r, params.min_ties_per_bar);
  EXPECT_EQ(r.stats.oracle_calls - r.stats.extraction_failures, static_cast<int>(scene.cage.bars.size()) + r.stats.backtracks);
}

// rc1 on its jig: generated_plan_test.cc (beam-jig cell). rc1 on the table, rc2 and rc3 (hoops)
// have no order a cell with two rigid grippers can build: their straight bars would have to be
// threaded through closed links or hoops (below).
INSTANTIATE_TEST_SUITE_P(ReferenceCages, GeneratedSequenceTest, ::testing::Values("rc4", "rc5", "rc6"));

// rc1 lying on the table: the stirrups rest on it, the longitudinal bars rest on nothing (no
// jig holds them), so they go in after the stirrups, threaded through them, which their grippers
// cannot do. The search says so and names a bar that cannot leave (small budgets: the answer
// does not change with more).
TEST(SequencerTest, Rc1OnTheTableHasNoOrderItsGrippersCanBuild) {
  const planning::PlanningScene& scene = Scene("rc1");
  SequencerParams params;
  params.check_reachability = false;
  params.max_backtracks = 20;
  params.max_oracle_calls_per_bar = 5;
  const SequenceResult r = GenerateSequence(scene, params);
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(r.sequence.installation_order.empty());
  bool budget = false, named = false;
  for (const Infeasibility& f : r.infeasible) {
    budget = budget || f.kind == InfeasibilityKind::kBudgetExhausted;
    if (f.kind == InfeasibilityKind::kExtractionBlocked && f.bar) named = true;
  }
  EXPECT_TRUE(budget);
  EXPECT_TRUE(named);
}

TEST(SequencerTest, SameSeedGivesTheSameSequenceAndAnotherPatternOtherTies) {
  const planning::PlanningScene& scene = Scene("rc4");
  SequencerParams params;
  const SequenceResult a = GenerateSequence(scene, params);
  const SequenceResult b = GenerateSequence(scene, params);
  model::Cage ca = scene.cage, cb = scene.cage;
  ca.supplementary = a.sequence;
  cb.supplementary = b.sequence;
  EXPECT_EQ(formats::WriteCageJson(ca), formats::WriteCageJson(cb));
  params.tie_pattern = {TiePatternKind::kAll, 1};
  params.check_reachability = false;
  const SequenceResult all = GenerateSequence(scene, params);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all.stats.ties, all.stats.crossings);
  EXPECT_GT(all.stats.ties, a.stats.ties);
  EXPECT_EQ(all.sequence.installation_order, a.sequence.installation_order);
}

// rc6: the precedence of the seed's slab (rebar-domain.md §6.3): bottom A -> bottom B ->
// U-bars -> top B -> top A.
TEST(SequencerTest, Rc6GoesBottomMatThenUBarsThenTopMat) {
  const planning::PlanningScene& scene = Scene("rc6");
  SequencerParams params;
  params.check_reachability = false;
  const SequenceResult r = GenerateSequence(scene, params);
  ASSERT_TRUE(r.ok());
  auto stage = [&](model::RebarId id) {
    const model::Rebar& b = *scene.cage.FindBar(id);
    const double z = b.SampledCenterline_Cage().points.front().z();
    if (b.group == "C") return 2;
    if (b.group == "A") return z < 0.25 ? 0 : 4;
    return z < 0.25 ? 1 : 3;
  };
  int last = 0;
  for (model::RebarId id : r.sequence.installation_order) {
    EXPECT_GE(stage(id), last) << scene.cage.FindBar(id)->label();
    last = std::max(last, stage(id));
  }
  EXPECT_EQ(last, 4);
}

TEST(SequencerTest, Rc3HelixIsReportedInfeasibleNamingTheHelix) {
  const planning::PlanningScene& scene = Scene("rc3", "helix");
  const SequenceResult r = GenerateSequence(scene, {});
  EXPECT_FALSE(r.ok());
  ASSERT_FALSE(r.infeasible.empty());
  const Infeasibility& f = r.infeasible.front();
  EXPECT_EQ(f.kind, InfeasibilityKind::kNotBarByBar);
  ASSERT_TRUE(f.bar.has_value());
  const model::Rebar* helix = scene.cage.FindBar(*f.bar);
  ASSERT_NE(helix, nullptr);
  EXPECT_EQ(helix->shape, model::ShapeKind::kHelix);
  EXPECT_NE(f.message.find(helix->label()), std::string::npos) << f.message;
  EXPECT_NE(f.message.find("hoop variant"), std::string::npos) << f.message;
  EXPECT_NE(f.message.find("pre-formed fixture"), std::string::npos) << f.message;
  EXPECT_TRUE(r.sequence.installation_order.empty());
  for (const model::Rebar& b : scene.cage.bars) {
    EXPECT_EQ(IsNotInstallableBarByBar(b), b.shape == model::ShapeKind::kHelix) << b.label();
  }
  for (const model::Rebar& b : Scene("rc1").cage.bars) EXPECT_FALSE(IsNotInstallableBarByBar(b)) << b.label();
}

TEST(SequencerTest, GeneratedSequencePassesItsOwnCheck) {
  const planning::PlanningScene& scene = Scene("rc4");
  SequencerParams params;
  params.check_reachability = false;
  const SequenceResult gen = GenerateSequence(scene, params);
  ASSERT_TRUE(gen.ok());
  const SequenceResult check = CheckSequence(scene, gen.sequence, params);
  EXPECT_TRUE(check.reachable()) << (check.infeasible.empty() ? "" : check.infeasible.front().message);
  EXPECT_EQ(check.stats.oracle_calls, static_cast<int>(scene.cage.bars.size()));
}

TEST(SequencerTest, TopBarFirstIsRejectedWithTheBarNamed) {
  const planning::PlanningScene& scene = Scene("rc4");
  SequencerParams params;
  params.check_reachability = false;
  const SequenceResult gen = GenerateSequence(scene, params);
  ASSERT_TRUE(gen.ok());
  model::SupplementaryData wrong = gen.sequence;
  const model::RebarId top = wrong.installation_order.back();
  wrong.installation_order.pop_back();
  wrong.installation_order.insert(wrong.installation_order.begin(), top);
  const SequenceResult r = CheckSequence(scene, wrong, params);
  EXPECT_FALSE(r.ok());
  const std::string label = scene.cage.FindBar(top)->label();
  bool named = false;
  for (const Infeasibility& f : r.infeasible) {
    if (f.bar == top && f.kind == InfeasibilityKind::kUnsupported) {
      named = true;
      EXPECT_NE(f.message.find("bar " + label + " "), std::string::npos) << f.message;
      EXPECT_NE(f.message.find("position 0"), std::string::npos) << f.message;
    }
  }
  EXPECT_TRUE(named) << "no unsupported-bar report for " << label;
}

TEST(SequencerTest, BottomBarAfterTheTopMatCannotReachItsPlace) {
  const planning::PlanningScene& scene = Scene("rc6");
  SequencerParams params;
  params.check_reachability = false;
  const SequenceResult gen = GenerateSequence(scene, params);
  ASSERT_TRUE(gen.ok());
  model::SupplementaryData wrong = gen.sequence;
  // The first (bottom) bar moved to the end: it would have to go in under the finished cage.
  const model::RebarId bottom = wrong.installation_order.front();
  wrong.installation_order.erase(wrong.installation_order.begin());
  wrong.installation_order.push_back(bottom);
  const SequenceResult r = CheckSequence(scene, wrong, params);
  EXPECT_FALSE(r.ok());
  bool named = false;
  for (const Infeasibility& f : r.infeasible) {
    if (f.bar == bottom && f.kind == InfeasibilityKind::kExtractionBlocked) named = true;
  }
  EXPECT_TRUE(named);
}

TEST(SequencerTest, InconsistentSuppliedDataIsReportedItemByItem) {
  const planning::PlanningScene& scene = Scene("rc1");
  SequencerParams params;
  params.check_reachability = false;
  model::SupplementaryData bad;
  for (const model::Rebar& b : scene.cage.bars) bad.installation_order.push_back(b.id);
  bad.installation_order.push_back(bad.installation_order.front());  // twice
  bad.installation_order.erase(bad.installation_order.begin() + 3);   // one missing
  bad.installation_order.push_back(model::RebarId(999));              // unknown
  const SequenceResult r = CheckSequence(scene, bad, params);
  EXPECT_FALSE(r.ok());
  int invalid = 0;
  for (const Infeasibility& f : r.infeasible) invalid += f.kind == InfeasibilityKind::kInvalidSequence ? 1 : 0;
  EXPECT_EQ(invalid, 3);
}

}  // namespace
}  // namespace rebarcell::sequencing
