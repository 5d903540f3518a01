// Per-bar planning time of the one-bar planner (seed de-construction method + independent
// verification, verification timed separately) on reference cages rc1 (on its beam jig, in
// cells/beam-jig.json: the rc1 that plans) and rc6, one core.
// Prints, per cage: bars planned / failed (with reasons), median and worst planning time over
// the planned bars (wall and the thread's CPU time, which a shared machine inflates less), the
// median over every bar tried, and the median deterministic counts (samples, IK calls,
// collision checks) behind them.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "core/collision/query_context.h"
#include "core/formats/cell_json.h"
#include "core/model/reference_cages.h"
#include "core/planning/bar_planner.h"
#include "core/planning/cage_planner.h"
#include "core/planning/planning_scene.h"
#include "core/planning/verifier.h"

namespace {

using namespace rebarcell;

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void Run(const std::string& name, std::size_t stride) {
  const std::string cells = std::string(REBARCELL_SOURCE_DIR) + "/cells/";
  const bool jig = name == "rc1-jig";
  const auto cell = std::make_shared<const kinematics::CellModel>(
      formats::LoadCellModel(cells + (jig ? "beam-jig.json" : "default.json")));
  const planning::PlanningScene scene = planning::MakePlanningScene(
      cell, jig ? model::GenerateReferenceCage("rc1", "jig") : model::GenerateReferenceCage(name));
  collision::QueryContext ctx(*scene.world);
  const auto& order = scene.cage.supplementary->installation_order;
  std::vector<model::RebarId> bars;
  for (std::size_t i = 0; i < order.size(); i += stride) bars.push_back(order[i]);
  if (bars.back() != order.back()) bars.push_back(order.back());

  std::vector<double> t_tried, t_plan, cpu_plan, t_verify, samples, ik, checks, waypoints;
  std::map<std::string, int> failures;
  int planned = 0, verified = 0;
  for (model::RebarId bar : bars) {
    const planning::BarTaskResult task = planning::MakeBarTask(scene.cage, bar);
    if (!task.ok()) {
      ++failures["invalid task"];
      continue;
    }
    const double c0 = planning::ThreadCpuSeconds();
    const planning::BarPlan plan = planning::PlanBarWithSeed(
        *scene.cell, *scene.world, ctx, scene.cage, task.task, planning::PlannerParams{}, 1);
    const double cpu = planning::ThreadCpuSeconds() - c0;
    t_tried.push_back(plan.stats.wall_time_s);
    if (!plan.ok()) {
      ++failures[std::string(planning::ToString(plan.status))];
      continue;
    }
    ++planned;
    t_plan.push_back(plan.stats.wall_time_s);
    cpu_plan.push_back(cpu);
    const auto t0 = std::chrono::steady_clock::now();
    const planning::Verdict v =
        planning::VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, plan);
    t_verify.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (v.ok) ++verified;
    samples.push_back(static_cast<double>(plan.stats.samples));
    ik.push_back(static_cast<double>(plan.stats.ik_calls));
    checks.push_back(static_cast<double>(plan.stats.collision_checks));
    waypoints.push_back(static_cast<double>(planning::CountWaypoints(plan)));
  }
  const auto worst = [](const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); };
  std::printf("%-7s bars tried %3zu  planned %3d  verified %3d  | planned bars: plan time median %.3f s"
              " (CPU %.3f s)  worst %.3f s (CPU %.3f s)  | every bar tried: median %.3f s  worst %.3f s"
              "  | verify median %.3f s\n",
              name.c_str(), bars.size(), planned, verified, Median(t_plan), Median(cpu_plan), worst(t_plan),
              worst(cpu_plan), Median(t_tried), worst(t_tried), Median(t_verify));
  std::printf("        median per planned bar: samples %.0f, IK calls %.0f, collision checks %.0f,"
              " waypoints %.0f;  CPU time per 1000 collision checks %.4f s\n",
              Median(samples), Median(ik), Median(checks), Median(waypoints),
              Median(checks) > 0 ? 1000.0 * Median(cpu_plan) / Median(checks) : 0.0);
  for (const auto& [why, n] : failures) std::printf("        failed: %3d x %s\n", n, why.c_str());
}

}  // namespace

int main() {
  std::printf("one core, seed 1; rc1-jig (rc1 on its beam jig, cells/beam-jig.json): every bar; rc6: every 8th\n"
              "bar of the installation order + the last\n");
  Run("rc1-jig", 1);
  Run("rc6", 8);
  return 0;
}
