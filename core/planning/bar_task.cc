#include "core/planning/bar_task.h"

#include <algorithm>

namespace rebarcell::planning {

BarTaskResult MakeBarTask(const model::Cage& cage, model::RebarId bar) {
  BarTaskResult out;
  out.task.bar = bar;
  const std::string who = "bar #" + std::to_string(bar.value());
  if (cage.FindBar(bar) == nullptr) {
    out.problems.push_back(who + " is not in cage '" + cage.name + "'");
    return out;
  }
  if (!cage.supplementary) {
    out.problems.push_back("cage '" + cage.name +
                           "' has no supplementary data (installation order, grips, ties); "
                           "generate it with `rebarcell sequence`");
    return out;
  }
  const model::SupplementaryData& s = *cage.supplementary;
  const auto it = std::find(s.installation_order.begin(), s.installation_order.end(), bar);
  if (it == s.installation_order.end()) {
    out.problems.push_back(who + " is not in the installation order");
    return out;
  }
  out.task.installed_before.assign(s.installation_order.begin(), it);
  for (const model::GripPoint& g : s.grips) {
    if (g.bar == bar) out.task.grips.push_back(g);
  }
  std::sort(out.task.grips.begin(), out.task.grips.end(),
            [](const auto& a, const auto& b) { return a.robot < b.robot; });
  for (int robot : {0, 2}) {
    const auto n = std::count_if(out.task.grips.begin(), out.task.grips.end(),
                                 [&](const auto& g) { return g.robot == robot; });
    if (n != 1) {
      out.problems.push_back(who + " has " + std::to_string(n) + " grips for robot " +
                             std::to_string(robot + 1) + " (expected 1)");
    }
  }
  for (const model::GripPoint& g : out.task.grips) {
    if (g.robot != 0 && g.robot != 2) {
      out.problems.push_back(who + " has a grip for robot " + std::to_string(g.robot + 1) +
                             ", which does not place bars");
    }
  }
  const model::TieInstruction* instr = nullptr;
  for (const auto& ti : s.tie_instructions) {
    if (ti.bar == bar) instr = &ti;
  }
  if (instr != nullptr) {
    for (model::TieId id : instr->tie_order) {
      const auto t = std::find_if(s.ties.begin(), s.ties.end(),
                                  [&](const model::TiePoint& p) { return p.id == id; });
      if (t == s.ties.end()) {
        out.problems.push_back(who + ": tie #" + std::to_string(id.value()) +
                               " of its tie order is not defined");
        continue;
      }
      if (t->bar_a != bar && t->bar_b != bar) {
        out.problems.push_back(who + ": tie #" + std::to_string(id.value()) +
                               " does not involve the bar");
        continue;
      }
      out.task.ties.push_back(*t);
    }
    for (const model::Release& r : instr->releases) {
      if (r.robot != 0 && r.robot != 2) {
        out.problems.push_back(who + ": release of robot " + std::to_string(r.robot + 1) +
                               ", which does not grip");
        continue;
      }
      if (std::find(instr->tie_order.begin(), instr->tie_order.end(), r.before_tie) ==
          instr->tie_order.end()) {
        out.problems.push_back(who + ": release before tie #" +
                               std::to_string(r.before_tie.value()) +
                               ", which is not in its tie order");
        continue;
      }
      out.task.releases.push_back(r);
    }
  }
  return out;
}

}  // namespace rebarcell::planning
