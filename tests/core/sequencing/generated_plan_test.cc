// A generated sequence planned and verified (issue 7, "with their supplementary data stripped:
// a sequence is generated, every bar has its ties, and the whole cage then plans and verifies").
// rc1 on its beam jig in the beam-jig cell (docs/decisions.md "rc1 on a beam jig"; rc1 on the
// table cannot be tied in this cell): the generator's hand-made order, grips and ties are
// stripped, the sequencer makes its own, and the planner plans and verifies every bar with them.
#include <gtest/gtest.h>

#include <map>
#include <memory>
#include <string>

#include "core/formats/cell_json.h"
#include "core/model/reference_cages.h"
#include "core/planning/planning_scene.h"
#include "core/sequencing/sequencer.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::sequencing {
namespace {

TEST(GeneratedSequencePlanTest, Rc1OnItsJigIsSequencedThenPlansCompletelyAndVerifies) {
  const auto cell = std::make_shared<const kinematics::CellModel>(
      formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/beam-jig.json"));
  model::Cage cage = model::GenerateReferenceCage("rc1", "jig");
  cage.supplementary.reset();
  const planning::PlanningScene bare = planning::MakePlanningScene(cell, cage);
  const SequenceResult seq = GenerateSequence(bare, {});
  // ok(): a complete sequence. Its own reach checks may still report stirrups (their place
  // configuration samples only the seed's phase 1, the planner also phases 2 and 3); the plan
  // below is what decides.
  ASSERT_TRUE(seq.ok()) << (seq.infeasible.empty() ? "" : seq.infeasible.front().message);
  ASSERT_EQ(seq.sequence.installation_order.size(), 30u);

  // Every bar has its ties: the longitudinal bars are held by the jig (they go in first, with
  // no ties), each stirrup is tied to at least two of them (its four corners at least).
  std::map<std::int64_t, int> ties_of;
  for (const model::TiePoint& t : seq.sequence.ties) ++ties_of[t.bar_b.value()];
  bool stirrups_started = false;
  for (const BarSequenceReport& b : seq.bars) {
    const model::Rebar& bar = *bare.cage.FindBar(b.bar);
    if (bar.shape == model::ShapeKind::kStraight) {
      EXPECT_FALSE(stirrups_started) << b.label << " after a stirrup: it would be threaded through it";
      EXPECT_TRUE(b.rests) << b.label;
      EXPECT_NE(b.rests_on.find("jig holders"), std::string::npos) << b.label << ": " << b.rests_on;
      EXPECT_EQ(ties_of[b.bar.value()], 0) << b.label;
    } else {
      stirrups_started = true;
      EXPECT_FALSE(b.rests) << b.label << " rests on " << b.rests_on;
      EXPECT_GE(ties_of[b.bar.value()], 4) << b.label;
    }
  }

  cage.supplementary = seq.sequence;
  planning::testing::ExpectPlansCompletelyAndVerifies(planning::MakePlanningScene(cell, cage), 30,
                                                      static_cast<int>(seq.sequence.ties.size()));
}

}  // namespace
}  // namespace rebarcell::sequencing
