// Where the tying robot's time goes (issue 6: ties per hour while tying >= 1 100). Plans `mini`
// (every bar, seed 1, one thread, as `rebarcell plan mini`) and prints the tying time split by
// what the tying robot does (planning::BreakDownTieTime), at the default timing (50 % speed
// override, 1.0 s dwell) and, labelled, the same plans re-timed at 100 % override.
// With --plan FILE [--cell FILE] it breaks down a plan file written by `rebarcell plan -o`
// instead (the cell's joint limits time the straight-move bound and the 100 % figure).
// The figures are deterministic: they depend on the plans, not on the machine.
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "core/formats/cage_plan_document.h"
#include "core/formats/cell_json.h"
#include "core/formats/plan_json.h"
#include "core/model/reference_cages.h"
#include "core/planning/cage_planner.h"
#include "core/planning/planning_scene.h"
#include "core/planning/time_parameterization.h"

namespace {

using namespace rebarcell;
using planning::TieTimeBreakdown;

void Print(const char* title, const TieTimeBreakdown& b) {
  const double per = b.ties > 0 ? 1.0 / b.ties : 0.0;
  std::printf("%s\n", title);
  std::printf("  ties %d, tying time %.1f s, %.0f ties per hour while tying (%.2f s per tie)\n", b.ties,
              b.tying_time_s, b.tying_time_s > 0 ? b.ties * 3600.0 / b.tying_time_s : 0.0,
              b.tying_time_s * per);
  std::printf("  per tie: to the first tie %.2f s, between ties %.2f s, linear in %.2f s, dwell %.2f s, linear out %.2f s\n",
              b.to_first_tie_s * per, b.between_ties_s * per, b.linear_in_s * per, b.dwell_s * per,
              b.linear_out_s * per);
  std::printf("  free moves %d (%d direct joint moves): %.1f s, %.1f s if each were one straight joint move\n",
              b.free_moves, b.direct_moves, b.to_first_tie_s + b.between_ties_s, b.free_straight_s);
  std::printf("  (not tying time) last tie to the waiting place: %.2f s per bar-tie\n", b.after_last_tie_s * per);
}

struct Totals {
  TieTimeBreakdown at_default, at_full;
};

void AddBar(const kinematics::CellModel& cell, const planning::BarPlan& plan,
            const planning::TimedBarPlan& timed, const planning::TimingParams& timing, Totals& t) {
  t.at_default.Add(planning::BreakDownTieTime(cell.joint_limits(), plan.segments, timed, timing));
  planning::TimingParams full = timing;
  full.speed_override = 1.0;
  const planning::TimedBarPlan re = planning::TimeParameterize(cell, plan, full);
  t.at_full.Add(planning::BreakDownTieTime(cell.joint_limits(), plan.segments, re, full));
}

int FromPlanFile(const std::string& plan_path, const std::string& cell_path) {
  const kinematics::CellModel cell = formats::LoadCellModel(cell_path);
  std::ifstream in(plan_path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in && !in.eof()) {
    std::fprintf(stderr, "bench_tie_time: cannot read %s\n", plan_path.c_str());
    return 1;
  }
  const formats::PlanReadResult read = formats::ReadPlanJson(text);
  if (!read.document) {
    std::fprintf(stderr, "bench_tie_time: %s is not a plan: %s\n", plan_path.c_str(),
                 read.problems.empty() ? "?" : read.problems.front().message.c_str());
    return 1;
  }
  Totals t;
  int bars = 0;
  for (const formats::PlanJsonBar& bar : read.document->bars) {
    if (bar.status != planning::PlanStatus::kSuccess || bar.segments.empty()) continue;
    ++bars;
    const planning::BarPlan plan = formats::BarPlanFromDocument(bar);
    planning::TimedBarPlan timed;
    for (const formats::PlanJsonSegment& js : bar.segments) {
      planning::TimedSegment ts;
      for (const formats::PlanJsonWaypoint& w : js.waypoints) ts.t_s.push_back(w.t_s);
      ts.dwell_waypoint = js.dwell_waypoint;
      ts.dwell_s = js.dwell_s;
      ts.start_s = ts.t_s.empty() ? 0.0 : ts.t_s.front();
      ts.end_s = ts.t_s.empty() ? 0.0 : ts.t_s.back();
      if (ts.dwell_waypoint && *ts.dwell_waypoint + 1 == static_cast<int>(ts.t_s.size())) ts.end_s += ts.dwell_s;
      timed.segments.push_back(std::move(ts));
    }
    AddBar(cell, plan, timed, read.document->timing, t);
  }
  std::printf("%s: %d planned bars\n", plan_path.c_str(), bars);
  Print("at the plan's timing (speed override as planned):", t.at_default);
  Print("re-timed at 100 % speed override (for comparison only; issue 6 is judged at 50 %):", t.at_full);
  return 0;
}

int PlanMini() {
  auto cell = std::make_shared<const kinematics::CellModel>(
      formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json"));
  const planning::PlanningScene scene =
      planning::MakePlanningScene(cell, model::GenerateReferenceCage("mini"));
  planning::CagePlanParams params;
  params.threads = 1;
  const planning::CagePlan plan = planning::PlanCage(scene, params);
  Totals t;
  for (const planning::BarResult& b : plan.bars) {
    if (!b.planned() || !b.timed) continue;
    AddBar(*cell, b.plan, *b.timed, params.timing, t);
  }
  std::printf("mini (seed 1, every bar): %lld of %lld bars planned and verified\n",
              static_cast<long long>(plan.report.bars_planned),
              static_cast<long long>(plan.report.bars_total));
  Print("at the default timing (50 % speed override, 1.0 s dwell):", t.at_default);
  Print("re-timed at 100 % speed override (for comparison only; issue 6 is judged at 50 %):", t.at_full);
  return plan.report.verified ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::string plan_path;
  std::string cell_path = std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--plan" || a == "--cell") && i + 1 < argc) {
      (a == "--plan" ? plan_path : cell_path) = argv[++i];
    } else if (a.rfind("--benchmark", 0) == 0) {
      continue;  // scripts/bench.sh may pass Google Benchmark flags
    } else {
      std::fprintf(stderr, "usage: bench_tie_time [--plan PLAN.json [--cell CELL.json]]\n");
      return 2;
    }
  }
  return plan_path.empty() ? PlanMini() : FromPlanFile(plan_path, cell_path);
}
