#include "tools/rebarcell-cell/timeline.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "tools/rebarcell-cell/random.h"

namespace rebarcell::cell {

std::vector<std::string> CellEventWireNames(CellEventType type) {
  switch (type) {
    case CellEventType::kProgramAccepted: return {"program_accepted"};
    case CellEventType::kBarRequested: return {"bar_requested"};
    case CellEventType::kBarPicked: return {"bar_picked"};
    case CellEventType::kBarPlaced: return {"bar_placed"};
    case CellEventType::kTieMade: return {"tie_made", "tie_done"};
    case CellEventType::kTieFailed: return {"tie_failed"};
    case CellEventType::kBarDone: return {"bar_done"};
    case CellEventType::kFault: return {"fault"};
    case CellEventType::kEstop: return {"estop"};
    case CellEventType::kResumed: return {"resumed"};
    case CellEventType::kProgramComplete: return {"program_complete", "execution_succeeded"};
  }
  return {"unknown"};
}

namespace {

std::string Fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string BarName(const formats::ProgramBar& bar) {
  std::string s = "bar " + std::to_string(bar.bar.value());
  if (!bar.mark.empty()) s += " (" + bar.mark + ")";
  return s;
}

std::string StepName(const formats::ProgramStep& step, int index) {
  std::string s = "step " + std::to_string(index) + " " + std::string(formats::ToString(step.kind));
  if (step.kind == formats::ProgramStepKind::kMove) s += " " + std::string(planning::ToString(step.segment));
  if (step.robot) s += " robot " + std::to_string(*step.robot + 1);
  if (step.tie) s += " tie " + std::to_string(step.tie->value());
  return s;
}

std::string Robots(const std::vector<model::RobotIndex>& robots) {
  if (robots.empty()) return "nobody";
  std::string s;
  for (auto r : robots) s += (s.empty() ? "robot " : ", ") + std::to_string(r + 1);
  return s;
}

std::string Ties(const std::vector<model::TieId>& ties) {
  std::string s = "[";
  for (std::size_t i = 0; i < ties.size(); ++i) s += (i ? "," : "") + std::to_string(ties[i].value());
  return s + "]";
}

bool Contains(const std::vector<std::int64_t>& v, std::int64_t x) { return std::find(v.begin(), v.end(), x) != v.end(); }

}  // namespace

std::vector<TimelineItem> BuildTimeline(const formats::ProgramDocument& program, const FaultOptions& faults,
                                        const SimParams& params) {
  std::vector<TimelineItem> items;
  auto add = [&](double t, int bi, int si, std::optional<SimEvent> ev, std::string note) {
    items.push_back(TimelineItem{t, bi, si, std::move(ev), std::move(note)});
  };
  auto stop = [&](double t, int bi, int si, std::vector<SimEvent> events) {
    for (auto& e : events) add(t, bi, si, e, e.reason);
  };
  add(0.0, -1, -1, SimEvent{CellEventType::kProgramAccepted, {}, {}, {}},
      "program accepted: " + std::to_string(program.bars.size()) + " bars");
  double t = 0.0;
  bool stopped = false;
  for (std::size_t b = 0; b < program.bars.size() && !stopped; ++b) {
    const formats::ProgramBar& bar = program.bars[b];
    const int bi = static_cast<int>(b);
    const std::string name = BarName(bar);
    add(t, bi, -1, SimEvent{CellEventType::kBarRequested, bar.bar, {}, {}},
        name + " requested from the cut-and-bend machine");
    t += params.bar_delivery_s;
    const double bar_t0 = t;
    double extra = 0.0;  // gripper time the plan does not have
    std::vector<model::RobotIndex> held;
    std::vector<model::TieId> tied;
    Eigen::Vector3d xyz = bar.initial.xyz_m;
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    bool picked = false;
    bool placed = false;
    double end = bar_t0;
    for (std::size_t s = 0; s < bar.steps.size(); ++s) {
      const formats::ProgramStep& step = bar.steps[s];
      const int si = static_cast<int>(s);
      const double start = bar_t0 + extra + step.t_start_s;
      add(start, bi, si, std::nullopt, name + " " + StepName(step, si));
      std::vector<SimEvent> events;
      switch (step.kind) {
        case formats::ProgramStepKind::kMove:
          end = bar_t0 + extra + step.t_end_s;
          // The bar goes with the grippers that hold it; a bar nobody holds stays where it is.
          if (!held.empty()) xyz = step.after.xyz_m + offset;
          break;
        case formats::ProgramStepKind::kCloseGripper:
          // The end as the next step's start is computed (bar_t0 + extra + t): start + gripper
          // time rounds differently and could put this step's events after the next step's start.
          extra += params.gripper_action_s;
          end = bar_t0 + extra + step.t_start_s;
          if (step.robot && std::find(held.begin(), held.end(), *step.robot) == held.end()) held.push_back(*step.robot);
          std::sort(held.begin(), held.end());
          if (!picked) {
            picked = true;
            events.push_back(SimEvent{CellEventType::kBarPicked, bar.bar, {}, {}});
          }
          break;
        case formats::ProgramStepKind::kOpenGripper:
          extra += params.gripper_action_s;
          end = bar_t0 + extra + step.t_start_s;
          if (step.robot) held.erase(std::remove(held.begin(), held.end(), *step.robot), held.end());
          break;
        case formats::ProgramStepKind::kTie: {
          end = bar_t0 + extra + step.t_end_s;
          const model::TieId tie = step.tie.value_or(model::TieId());
          std::string injected;
          if (Contains(faults.fail_ties, tie.value())) {
            injected = "--fail-tie " + std::to_string(tie.value());
          } else if (faults.fail_tie_prob > 0.0 &&
                     HashUniform(faults.seed, static_cast<std::uint64_t>(bar.bar.value()),
                                 static_cast<std::uint64_t>(tie.value())) < faults.fail_tie_prob) {
            injected = "--fail-tie-prob " + Fmt("%g", faults.fail_tie_prob) + ", seed " + std::to_string(faults.seed);
          }
          if (!injected.empty()) {
            const std::string why = "tie " + std::to_string(tie.value()) + " on " + name +
                                    " failed: the tying tool reported no wire twist (injected: " + injected + ")";
            stop(end, bi, si, {SimEvent{CellEventType::kTieFailed, bar.bar, tie, why}});
            stopped = true;
            break;
          }
          tied.push_back(tie);
          events.push_back(SimEvent{CellEventType::kTieMade, bar.bar, tie, {}});
          break;
        }
      }
      if (stopped) break;
      if (!placed && step.after.phase == formats::BarPhase::kInPlace) {
        placed = true;
        if (Contains(faults.displace_bars, bar.bar.value())) {
          offset = Eigen::Vector3d(0.0, 0.0, params.displacement_m);
          xyz += offset;
        }
        events.push_back(SimEvent{CellEventType::kBarPlaced, bar.bar, {}, {}});
      }
      for (auto& e : events) add(end, bi, si, e, name + " " + CellEventWireNames(e.type).front());
      // The check the cell makes after every step: its own state against the program's.
      std::string mismatch;
      if (held != step.after.held_by) {
        mismatch = "held by " + Robots(held) + ", expected " + Robots(step.after.held_by);
      } else if (tied != step.after.tied) {
        mismatch = "ties made " + Ties(tied) + ", expected " + Ties(step.after.tied);
      } else if (const double d = (xyz - step.after.xyz_m).norm(); d > params.position_tolerance_m) {
        mismatch = "is " + Fmt("%.1f", d * 1e3) + " mm from its expected position" +
                   (Contains(faults.displace_bars, bar.bar.value())
                        ? " (injected: --displace-bar " + std::to_string(bar.bar.value()) + ")"
                        : std::string());
      }
      if (!mismatch.empty()) {
        const std::string why = name + " after " + StepName(step, si) + ": " + mismatch;
        stop(end, bi, si, {SimEvent{CellEventType::kFault, bar.bar, {}, why}});
        stopped = true;
        break;
      }
    }
    if (stopped) break;
    t = std::max(end, bar_t0 + extra);
    add(t, bi, -1, SimEvent{CellEventType::kBarDone, bar.bar, {}, {}},
        name + " done (" + std::to_string(tied.size()) + " ties)");
  }
  if (!stopped) add(t, -1, -1, SimEvent{CellEventType::kProgramComplete, {}, {}, {}}, "program complete");

  // The e-stop: everything from its time on happens estop_hold_s later.
  if (faults.estop_at_s && *faults.estop_at_s >= 0.0 && *faults.estop_at_s <= items.back().t_s) {
    const double at = *faults.estop_at_s;
    auto it = std::find_if(items.begin(), items.end(), [&](const TimelineItem& i) { return i.t_s > at; });
    const int bi = it == items.begin() ? -1 : std::prev(it)->bar_index;
    std::optional<model::RebarId> bar;
    if (bi >= 0) bar = program.bars[static_cast<std::size_t>(bi)].bar;
    for (auto j = it; j != items.end(); ++j) j->t_s += params.estop_hold_s;
    const std::string why = "e-stop pressed at t = " + Fmt("%.2f", at) + " s (injected: --estop-at-s)";
    TimelineItem pressed{at, bi, -1, SimEvent{CellEventType::kEstop, bar, {}, why}, why};
    // resumed names no bar (docs/api.md): it is about the execution.
    TimelineItem released{at + params.estop_hold_s, bi, -1, SimEvent{CellEventType::kResumed, {}, {}, {}},
                          "resumed: e-stop released after " + Fmt("%.1f", params.estop_hold_s) + " s"};
    it = items.insert(it, pressed);
    items.insert(std::next(it), released);
  }
  return items;
}

std::optional<planning::CellQ> JointsAt(const formats::ProgramStep& step, double t_s) {
  if (step.kind != formats::ProgramStepKind::kMove || step.t_s.empty()) return std::nullopt;
  if (t_s <= step.t_s.front()) return step.q.front();
  if (t_s >= step.t_s.back()) return step.q.back();
  const auto it = std::upper_bound(step.t_s.begin(), step.t_s.end(), t_s);
  const std::size_t i = static_cast<std::size_t>(it - step.t_s.begin());
  const double t0 = step.t_s[i - 1];
  const double t1 = step.t_s[i];
  const double a = t1 > t0 ? (t_s - t0) / (t1 - t0) : 1.0;
  return step.q[i - 1] + a * (step.q[i] - step.q[i - 1]);
}

}  // namespace rebarcell::cell
