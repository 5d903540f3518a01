#pragma once
// A cage cut down to some of its bars, for tests that need a small real cage (it plans in
// seconds): the bars with the given marks, in the given installation order, their grips, the
// ties among them and their tie instructions without the ties and releases of bars left out.

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "core/model/cage.h"
#include "core/model/reference_cages.h"

namespace rebarcell::model::testing {

inline Cage PartOfCage(const Cage& whole, const std::vector<std::string>& marks, const std::string& name) {
  Cage part = whole;
  part.name = name;
  part.bars.clear();
  std::set<std::int64_t> ids;
  SupplementaryData sup;
  for (const std::string& m : marks) {
    for (const Rebar& b : whole.bars) {
      if (b.label() != m) continue;
      part.bars.push_back(b);
      ids.insert(b.id.value());
      sup.installation_order.push_back(b.id);
    }
  }
  std::set<std::int64_t> ties;
  for (const GripPoint& g : whole.supplementary->grips) {
    if (ids.count(g.bar.value())) sup.grips.push_back(g);
  }
  for (const TiePoint& t : whole.supplementary->ties) {
    if (ids.count(t.bar_a.value()) && ids.count(t.bar_b.value())) {
      sup.ties.push_back(t);
      ties.insert(t.id.value());
    }
  }
  for (TieInstruction in : whole.supplementary->tie_instructions) {
    if (!ids.count(in.bar.value())) continue;
    std::erase_if(in.tie_order, [&](TieId t) { return !ties.count(t.value()); });
    std::erase_if(in.releases, [&](const Release& r) { return !ties.count(r.before_tie.value()); });
    sup.tie_instructions.push_back(in);
  }
  part.supplementary = sup;
  return part;
}

// rc6 cut down to the bars with `marks`, in this installation order.
inline Cage PartOfRc6(const std::vector<std::string>& marks) {
  return PartOfCage(GenerateReferenceCage("rc6"), marks, "rc6-part");
}

}  // namespace rebarcell::model::testing
