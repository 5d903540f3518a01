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

// rc1 on its jig: generated_plan_test.cc (beam-jig cell); rc2 and rc3 on theirs: below. On the
// table rc1, rc2 and rc3 (hoops) have no order a cell with two rigid grippers can build (below).
INSTANTIATE_TEST_SUITE_P(ReferenceCages, GeneratedSequenceTest, ::testing::Values("rc4", "rc5", "rc6"));

// The closed bars round each straight bar (ClosedBarsAround): rc1's 21 stirrups round each of
// its 9 longitudinal bars; rc2's 25 squares round every vertical, its 25 diamonds round the 4
// mid-face ones only; rc3's 31 hoops round every vertical, its rings (inside them) round none;
// nothing in rc4 (U-bars are open).
TEST(SequencerTest, ClosedBarsAroundFindsTheLinksRoundEachStraightBar) {
  for (const auto& [name, variant] : std::vector<std::pair<std::string, std::string>>{
           {"rc1", ""}, {"rc2", ""}, {"rc3", ""}, {"rc4", ""}}) {
    const model::Cage cage = model::GenerateReferenceCage(name, variant);
    for (std::size_t i = 0; i < cage.bars.size(); ++i) {
      const model::Rebar& b = cage.bars[i];
      const std::vector<Enclosure> around = ClosedBarsAround(cage, static_cast<int>(i));
      if (b.shape != model::ShapeKind::kStraight) {
        EXPECT_TRUE(around.empty()) << name << " " << b.label();
        continue;
      }
      std::size_t expected = 0;
      if (name == "rc1") expected = 21;
      if (name == "rc2") expected = b.label() <= "A-4" ? 25 : 50;  // A-1..A-4 corners, A-5..A-8 mid-face
      if (name == "rc3") expected = 31;
      EXPECT_EQ(around.size(), expected) << name << " " << b.label();
      for (std::size_t k = 0; k < around.size(); ++k) {
        const model::Rebar& c = cage.bars[static_cast<std::size_t>(around[k].closed)];
        EXPECT_TRUE(c.shape == model::ShapeKind::kClosedLink || c.shape == model::ShapeKind::kHoop) << c.label();
        if (name == "rc3") {
          EXPECT_EQ(c.group, "B") << c.label();  // hoops, not the rings
        }
        EXPECT_GT(around[k].s_m, 0.0);
        EXPECT_LT(around[k].s_m, b.length_m());
        if (k > 0) {
          EXPECT_GE(around[k].s_m, around[k - 1].s_m);
        }
        // Where the loop meets the axis: the closed bar's own x (the bars run along x).
        EXPECT_NEAR(around[k].s_m + b.SampledCenterline_Cage().points.front().x(),
                    c.SampledCenterline_Cage().points[1].x(), 0.02)
            << name << " " << b.label() << " " << c.label();
      }
    }
  }
}

// On the table rc1, rc2 and rc3 (hoops) have no order: their closed links and hoops stand upright
// and would tip over (they rest on nothing), and their straight bars would have to be threaded
// through them by their grippers, so nothing can go in first. The answer comes before any
// search (no extraction check), names every straight bar and the closed bars round it, and
// suggests the cage's jig variant.
class NoOrderOnTheTableTest : public ::testing::TestWithParam<const char*> {};

TEST_P(NoOrderOnTheTableTest, IsReportedBeforeAnySearchNamingTheBarsAndTheJig) {
  const planning::PlanningScene& scene = Scene(GetParam());
  const SequenceResult r = GenerateSequence(scene, {});
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(r.sequence.installation_order.empty());
  EXPECT_EQ(r.stats.oracle_calls, 0);
  EXPECT_EQ(r.stats.backtracks, 0);
  const std::string jig = std::string("rebarcell cage generate ") + GetParam() + " --variant jig";
  std::set<std::int64_t> named;
  bool summary = false;
  for (const Infeasibility& f : r.infeasible) {
    EXPECT_EQ(f.kind, InfeasibilityKind::kEnclosedBar) << f.message;
    EXPECT_NE(f.message.find(jig), std::string::npos) << f.message;
    if (!f.bar) {
      summary = true;
      EXPECT_NE(f.message.find("no installation order"), std::string::npos) << f.message;
      EXPECT_NE(f.message.find("tip over"), std::string::npos) << f.message;
      continue;
    }
    const model::Rebar& bar = *scene.cage.FindBar(*f.bar);
    EXPECT_EQ(bar.shape, model::ShapeKind::kStraight) << bar.label();
    EXPECT_NE(f.message.find("bar " + bar.label() + " passes between its grips through"), std::string::npos) << f.message;
    named.insert(f.bar->value());
  }
  EXPECT_TRUE(summary);
  std::size_t straight = 0;
  for (const model::Rebar& b : scene.cage.bars) straight += b.shape == model::ShapeKind::kStraight ? 1 : 0;
  EXPECT_EQ(named.size(), straight);
}

INSTANTIATE_TEST_SUITE_P(ReferenceCages, NoOrderOnTheTableTest, ::testing::Values("rc1", "rc2", "rc3"));

// rc2 and rc3 (hoops) on their jigs (issue 7): the straight bars held at their ends go in first,
// with no ties; then every closed link, hoop and ring slid on over them (or, rings, in along x
// inside them), each tied to at least 2 of them; the whole sequence as every generated one.
class JigSequenceTest : public ::testing::TestWithParam<const char*> {};

TEST_P(JigSequenceTest, StraightBarsHeldByTheJigFirstThenTheClosedBarsSlidOn) {
  const planning::PlanningScene& scene = testing::JigScene(GetParam());
  SequencerParams params;
  const SequenceResult r = GenerateSequence(scene, params);
  ExpectCompleteSequence(scene.cage, r, params.min_ties_per_bar);
  EXPECT_EQ(r.stats.backtracks, 0);
  bool closed_started = false;
  for (const BarSequenceReport& b : r.bars) {
    const model::Rebar& bar = *scene.cage.FindBar(b.bar);
    if (bar.shape == model::ShapeKind::kStraight) {
      EXPECT_FALSE(closed_started) << b.label << " after a closed bar: it would be threaded through it";
      EXPECT_TRUE(b.rests) << b.label;
      EXPECT_NE(b.rests_on.find("jig holders"), std::string::npos) << b.label << ": " << b.rests_on;
      EXPECT_EQ(b.ties, 0) << b.label;
    } else {
      closed_started = true;
      EXPECT_FALSE(b.rests) << b.label << " rests on " << b.rests_on;
      EXPECT_GE(b.ties, 2) << b.label;
    }
  }
  // The supplied (hand-made) data of the jig variant pass the check too.
  const model::Cage full = model::GenerateReferenceCage(GetParam(), "jig");
  params.check_reachability = false;
  const SequenceResult check = CheckSequence(scene, *full.supplementary, params);
  EXPECT_TRUE(check.ok()) << (check.infeasible.empty() ? "" : check.infeasible.front().message);
}

INSTANTIATE_TEST_SUITE_P(ReferenceCages, JigSequenceTest, ::testing::Values("rc2", "rc3"));

// A wrong supplied order on a jig: a closed link put before the straight bars it is slid on
// over is rejected naming it (it crosses nothing placed before it).
TEST(SequencerTest, LinkBeforeTheBarsOnAJigIsRejectedWithTheBarNamed) {
  const planning::PlanningScene& scene = testing::JigScene("rc2");
  model::SupplementaryData wrong = *model::GenerateReferenceCage("rc2", "jig").supplementary;
  const auto first_closed = std::find_if(wrong.installation_order.begin(), wrong.installation_order.end(),
                                         [&](model::RebarId id) { return scene.cage.FindBar(id)->shape != model::ShapeKind::kStraight; });
  ASSERT_NE(first_closed, wrong.installation_order.end());
  const model::RebarId link = *first_closed;
  wrong.installation_order.erase(first_closed);
  wrong.installation_order.insert(wrong.installation_order.begin(), link);
  SequencerParams params;
  params.check_reachability = false;
  const SequenceResult r = CheckSequence(scene, wrong, params);
  EXPECT_FALSE(r.ok());
  bool named = false;
  for (const Infeasibility& f : r.infeasible) {
    if (f.bar == link && f.kind == InfeasibilityKind::kUnsupported) {
      named = true;
      EXPECT_NE(f.message.find("bar " + scene.cage.FindBar(link)->label() + " "), std::string::npos) << f.message;
    }
  }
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
