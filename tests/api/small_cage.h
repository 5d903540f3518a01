#pragma once
// A small REAL cage for the service tests that need a verified plan: rc6 cut down to a few bars
// (their ties among themselves kept), which the real planner plans and verifies in the default
// cell in seconds. Until rc1 plans completely (the lead's status board), the full-path tests run
// on this cage instead of a whole reference cage; nothing here is a fake plan: the plans are made
// by the planning job and checked by the verifier.

#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/formats/cage_json.h"
#include "core/model/reference_cages.h"

namespace rebarcell::api::testing {

// rc6 reduced to the bars with `marks`, in this installation order.
inline model::Cage PartOfRc6(const std::vector<std::string>& marks) {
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

// The marks of the small cage: B-66 then B-52 (both plan and verify in the default cell; see
// tests/core/planning/cage_planner_test.cc).
inline std::vector<std::string> SmallCageMarks() { return {"B-66", "B-52"}; }

// The small cage as cage JSON (what a client uploads).
inline std::string SmallCageJson() { return formats::WriteCageJson(PartOfRc6(SmallCageMarks())); }

// cells/default.json of the source tree (the cell the server plans in).
inline std::string DefaultCellJson() {
  std::ifstream in(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json", std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace rebarcell::api::testing
