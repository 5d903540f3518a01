// Per-bar planning time of the one-bar planner (seed de-construction method + independent
// verification, verification timed separately) on reference cages rc1 and rc6, one core.
// Prints, per cage: bars planned / failed (with reasons), median and worst planning time, and
// the median deterministic counts (samples, IK calls, collision checks) behind them.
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

void Run(const std::shared_ptr<const kinematics::CellModel>& cell, const std::string& name,
         std::size_t stride) {
  const planning::PlanningScene scene =
      planning::MakePlanningScene(cell, model::GenerateReferenceCage(name));
  collision::QueryContext ctx(*scene.world);
  const auto& order = scene.cage.supplementary->installation_order;
  std::vector<model::RebarId> bars;
  for (std::size_t i = 0; i < order.size(); i += stride) bars.push_back(order[i]);
  if (bars.back() != order.back()) bars.push_back(order.back());

  std::vector<double> t_plan, t_verify, samples, ik, checks, waypoints;
  std::map<std::string, int> failures;
  int planned = 0, verified = 0;
  for (model::RebarId bar : bars) {
    const planning::BarTaskResult task = planning::MakeBarTask(scene.cage, bar);
    if (!task.ok()) {
      ++failures["invalid task"];
      continue;
    }
    const planning::BarPlan plan = planning::PlanBarWithSeed(
        *scene.cell, *scene.world, ctx, scene.cage, task.task, planning::PlannerParams{}, 1);
    t_plan.push_back(plan.stats.wall_time_s);
    if (!plan.ok()) {
      ++failures[std::string(planning::ToString(plan.status))];
      continue;
    }
    ++planned;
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
  const double worst = t_plan.empty() ? 0 : *std::max_element(t_plan.begin(), t_plan.end());
  std::printf("%-4s bars tried %3zu  planned %3d  verified %3d  | plan time median %.3f s  worst %.3f s"
              "  | verify median %.3f s\n",
              name.c_str(), bars.size(), planned, verified, Median(t_plan), worst, Median(t_verify));
  std::printf("     median per planned bar: samples %.0f, IK calls %.0f, collision checks %.0f,"
              " waypoints %.0f;  time per 1000 collision checks %.4f s\n",
              Median(samples), Median(ik), Median(checks), Median(waypoints),
              Median(checks) > 0 ? 1000.0 * Median(t_plan) / Median(checks) : 0.0);
  for (const auto& [why, n] : failures) std::printf("     failed: %3d x %s\n", n, why.c_str());
}

}  // namespace

int main() {
  const auto cell = std::make_shared<const kinematics::CellModel>(
      formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json"));
  std::printf("one core, seed 1; rc1: every bar; rc6: every 8th bar of the installation order + the last\n");
  Run(cell, "rc1", 1);
  Run(cell, "rc6", 8);
  return 0;
}
