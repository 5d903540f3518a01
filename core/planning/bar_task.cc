#include "core/planning/bar_task.h"

#include <algorithm>
#include <cmath>

namespace rebarcell::planning {

std::vector<int> SupportEntryPositions(const model::Cage& cage) {
  std::vector<int> entry(cage.supports.size(), 0);
  if (!cage.supplementary) return entry;
  const std::vector<model::RebarId>& order = cage.supplementary->installation_order;
  constexpr double kTouchM = 0.003;
  constexpr double kStepM = 0.005;
  for (std::size_t si = 0; si < cage.supports.size(); ++si) {
    const model::Support& sup = cage.supports[si];
    const geometry::RigidTransform X_SupportCage = sup.X_CageSupport.inverse();
    const Eigen::Vector3d h = 0.5 * sup.size_m;
    int first_on_top = -1, last_below = -1;
    for (std::size_t k = 0; k < order.size(); ++k) {
      const model::Rebar* bar = cage.FindBar(order[k]);
      if (bar == nullptr) continue;
      const double r = 0.5 * bar->diameter_m;
      const geometry::RigidTransform X_SupportRebar = X_SupportCage * bar->X_CageRebar;
      const std::vector<Eigen::Vector3d> pts = bar->SampledCenterline_Rebar().points;
      bool top = false, bottom = false;
      for (std::size_t i = 0; i + 1 < pts.size() && !(top && bottom); ++i) {
        const Eigen::Vector3d a = X_SupportRebar * pts[i], b = X_SupportRebar * pts[i + 1];
        const int n = 1 + static_cast<int>(std::ceil((b - a).norm() / kStepM));
        for (int j = 0; j <= n; ++j) {
          const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(j) / n);
          if (std::abs(p.x()) > h.x() + r || std::abs(p.y()) > h.y() + r) continue;
          if (std::abs(p.z() - r - h.z()) <= kTouchM) top = true;
          if (std::abs(p.z() + r + h.z()) <= kTouchM) bottom = true;
        }
      }
      if (top && first_on_top < 0) first_on_top = static_cast<int>(k);
      if (bottom) last_below = static_cast<int>(k);
    }
    entry[si] = first_on_top >= 0 ? first_on_top : last_below >= 0 ? last_below + 1 : 0;
  }
  return entry;
}

std::vector<bool> SupportsStanding(const model::Cage& cage, int position) {
  const std::vector<int> entry = SupportEntryPositions(cage);
  std::vector<bool> out(entry.size());
  for (std::size_t i = 0; i < entry.size(); ++i) out[i] = entry[i] <= position;
  return out;
}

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
  out.task.supports_present =
      SupportsStanding(cage, static_cast<int>(it - s.installation_order.begin()));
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

int TiesBeforeFirstRelease(const model::Rebar& bar, const std::vector<Eigen::Vector3d>& grips_Rebar) {
  if (bar.shape != model::ShapeKind::kU || grips_Rebar.empty()) return 2;
  for (const Eigen::Vector3d& p : bar.SampledCenterline_Rebar().points) {
    for (const Eigen::Vector3d& g : grips_Rebar) {
      if ((p - g).norm() > kShortUBarReachM) return 2;
    }
  }
  return 1;
}

}  // namespace rebarcell::planning
