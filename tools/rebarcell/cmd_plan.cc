// rebarcell plan-bar: plan one bar with the seed's de-construction method and verify the plan
// independently. `plan` and `verify` (whole cages) belong to issue [P2] and say so.
#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/collision/query_context.h"
#include "core/formats/cell_json.h"
#include "core/model/reference_cages.h"
#include "core/planning/bar_planner.h"
#include "core/planning/bar_task.h"
#include "core/planning/planning_scene.h"
#include "core/planning/verifier.h"
#include "tools/rebarcell/commands.h"

namespace rebarcell::cli {

namespace {

using nlohmann::json;

constexpr const char* kPlanBarUsage =
    "usage: rebarcell plan-bar CAGE --bar ID [--seed N] [--cell FILE] [-o FILE] [--json]\n"
    "  CAGE   a reference cage name rc1..rc6 (generated); cage JSON files: not yet\n"
    "  --bar  the bar's id, its mark, or 'last' (the last of the installation order)\n"
    "  --seed the plan seed (default 1); the bar's generator is Fork(bar id) of it\n"
    "  --cell the cell description (default cells/default.json)\n"
    "  -o     write the bar plan as JSON (rebarcell.bar_plan, docs/formats/plan-json.md)\n"
    "  --json print one JSON object: status, verified, violations, stats\n";

json PoseJson(const geometry::RigidTransform& X) {
  const Eigen::Vector4d q = X.quaternion_wxyz();
  return {{"xyz_m", {X.translation().x(), X.translation().y(), X.translation().z()}},
          {"quat_wxyz", {q[0], q[1], q[2], q[3]}}};
}

json StatsJson(const planning::PlanStats& s) {
  return {{"samples", s.samples},
          {"ik_calls", s.ik_calls},
          {"collision_checks", s.collision_checks},
          {"rebar_waypoints", s.rebar_waypoints},
          {"dfs_backtracks", s.dfs_backtracks},
          {"rrt_calls", s.rrt_calls},
          {"rrt_iterations", s.rrt_iterations},
          {"wall_time_s", s.wall_time_s}};
}

json PlanJson(const planning::BarPlan& plan, const kinematics::CellModel& cell) {
  json segs = json::array();
  for (const planning::Segment& s : plan.segments) {
    json wps = json::array();
    for (const planning::Waypoint& w : s.waypoints) {
      json q = json::array();
      for (int i = 0; i < planning::kCellDof; ++i) q.push_back(w.q[i]);
      wps.push_back({{"q", q}, {"bar_pose", PoseJson(w.X_CellBar)}});
    }
    json seg = {{"kind", std::string(planning::ToString(s.kind))},
                {"motion", std::string(planning::ToString(s.motion))},
                {"gripping_robots", json::array()},
                {"bar_in_place", s.bar_in_place},
                {"tie_contact", s.tie_contact},
                {"waypoints", wps}};
    for (int r : s.gripping) seg["gripping_robots"].push_back(r + 1);
    if (s.tie) seg["tie_id"] = s.tie->value();
    if (s.robot) seg["robot"] = *s.robot + 1;
    segs.push_back(seg);
  }
  json joints = json::array();
  for (int i = 0; i < planning::kCellDof; ++i) joints.push_back(cell.joint_name(i));
  return {{"format", "rebarcell.bar_plan"},
          {"format_version", 1},
          {"bar_id", plan.bar.value()},
          {"seed", plan.seed},
          {"status", std::string(planning::ToString(plan.status))},
          {"message", plan.message},
          {"plan_hash", planning::PlanHash(plan)},
          {"joint_order", joints},
          {"units", {{"gantry", "m"}, {"arm", "rad"}}},
          {"segments", segs}};
}

std::optional<model::RebarId> FindBar(const model::Cage& cage, const std::string& text) {
  if (text == "last" && cage.supplementary && !cage.supplementary->installation_order.empty()) {
    return cage.supplementary->installation_order.back();
  }
  for (const model::Rebar& b : cage.bars) {
    if (!b.mark.empty() && b.mark == text) return b.id;
  }
  try {
    std::size_t used = 0;
    const long long v = std::stoll(text, &used);
    if (used == text.size()) {
      const model::RebarId id(v);
      if (cage.FindBar(id) != nullptr) return id;
    }
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

}  // namespace

int RunPlanBar(const Args& args) {
  std::string cage_arg, bar_arg, out_path;
  std::string cell_path = std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json";
  std::uint64_t seed = 1;
  bool as_json = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](const char* name) -> std::optional<std::string> {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "rebarcell plan-bar: %s needs a value\n%s", name, kPlanBarUsage);
        return std::nullopt;
      }
      return args[++i];
    };
    if (a == "--bar") {
      auto v = value("--bar");
      if (!v) return 2;
      bar_arg = *v;
    } else if (a == "--seed") {
      auto v = value("--seed");
      if (!v) return 2;
      try {
        std::size_t used = 0;
        seed = std::stoull(*v, &used);
        if (used != v->size()) throw std::invalid_argument("trailing characters");
      } catch (const std::exception&) {
        std::fprintf(stderr, "rebarcell plan-bar: --seed '%s' is not a non-negative integer\n",
                     v->c_str());
        return 2;
      }
    } else if (a == "--cell") {
      auto v = value("--cell");
      if (!v) return 2;
      cell_path = *v;
    } else if (a == "-o") {
      auto v = value("-o");
      if (!v) return 2;
      out_path = *v;
    } else if (a == "--json") {
      as_json = true;
    } else if (a == "--help" || a == "-h") {
      std::fputs(kPlanBarUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-' && a != "-") {
      std::fprintf(stderr, "rebarcell plan-bar: unknown option '%s'\n%s", a.c_str(), kPlanBarUsage);
      return 2;
    } else if (cage_arg.empty()) {
      cage_arg = a;
    } else {
      std::fprintf(stderr, "rebarcell plan-bar: unexpected argument '%s'\n%s", a.c_str(),
                   kPlanBarUsage);
      return 2;
    }
  }
  if (cage_arg.empty() || bar_arg.empty()) {
    std::fputs(kPlanBarUsage, stderr);
    return 2;
  }

  // The cell.
  formats::CellReadResult cell_read = formats::ReadCellJsonFile(cell_path);
  if (!cell_read.cell) {
    std::fprintf(stderr, "rebarcell plan-bar: the cell file %s is invalid:\n", cell_path.c_str());
    for (const auto& p : cell_read.problems) {
      std::fprintf(stderr, "  %s: %s\n", p.where.c_str(), p.message.c_str());
    }
    return 1;
  }
  auto cell = std::make_shared<const kinematics::CellModel>(std::move(*cell_read.cell));

  // The cage.
  model::Cage cage;
  bool is_reference = false;
  for (const std::string& n : model::ReferenceCageNames()) is_reference = is_reference || n == cage_arg;
  if (is_reference) {
    cage = model::GenerateReferenceCage(cage_arg);
  } else {
    // Cage files need the cage JSON reader (core/formats/cage_json.h), not on main when this
    // was written: say so rather than guess.
    std::fprintf(stderr,
                 "rebarcell plan-bar: '%s' is not a reference cage name (rc1..rc6); reading cage "
                 "files is not wired in yet\n",
                 cage_arg.c_str());
    return 1;
  }
  const std::optional<model::RebarId> bar = FindBar(cage, bar_arg);
  if (!bar) {
    std::fprintf(stderr, "rebarcell plan-bar: cage '%s' has no bar '%s' (give an id, a mark or 'last')\n",
                 cage.name.c_str(), bar_arg.c_str());
    return 1;
  }
  const planning::BarTaskResult task = planning::MakeBarTask(cage, *bar);
  if (!task.ok()) {
    std::fprintf(stderr, "rebarcell plan-bar: cannot plan bar %s:\n", bar_arg.c_str());
    for (const auto& p : task.problems) std::fprintf(stderr, "  %s\n", p.c_str());
    return 1;
  }

  const planning::PlanningScene scene = planning::MakePlanningScene(cell, std::move(cage));
  collision::QueryContext context(*scene.world);
  const planning::PlannerParams params;
  const planning::BarPlan plan = planning::PlanBarWithSeed(*scene.cell, *scene.world, context,
                                                           scene.cage, task.task, params, seed);
  const planning::Verdict verdict =
      planning::VerifyBarPlan(*scene.cell, *scene.world, context, scene.cage, plan);

  if (!out_path.empty()) {
    std::ofstream f(out_path);
    f << PlanJson(plan, *scene.cell).dump(1) << "\n";
    if (!f) {
      std::fprintf(stderr, "rebarcell plan-bar: cannot write %s\n", out_path.c_str());
      return 1;
    }
  }
  if (as_json) {
    json violations = json::array();
    for (const planning::Violation& v : verdict.violations) {
      violations.push_back({{"kind", std::string(planning::ToString(v.kind))},
                            {"segment", v.segment},
                            {"step", v.step},
                            {"bodies", v.bodies},
                            {"message", v.message}});
    }
    json out = {{"bar_id", plan.bar.value()},
                {"seed", seed},
                {"status", std::string(planning::ToString(plan.status))},
                {"message", plan.message},
                {"verified", verdict.ok},
                {"violations", violations},
                {"segments", plan.segments.size()},
                {"waypoints", planning::CountWaypoints(plan)},
                {"plan_hash", planning::PlanHash(plan)},
                {"stats", StatsJson(plan.stats)}};
    std::cout << out.dump(2) << "\n";
  } else {
    std::printf("bar #%" PRId64 ": %s\n", plan.bar.value(), std::string(planning::ToString(plan.status)).c_str());
    if (!plan.ok()) std::printf("  %s\n", plan.message.c_str());
    std::printf("  segments %zu, waypoints %zu, plan hash %s\n", plan.segments.size(),
                planning::CountWaypoints(plan), planning::PlanHash(plan).c_str());
    const planning::PlanStats& s = plan.stats;
    std::printf("  samples %" PRId64 ", IK calls %" PRId64 ", collision checks %" PRId64
                ", rebar waypoints %" PRId64 ", backtracks %" PRId64 ", RRT %" PRId64
                " calls / %" PRId64 " iterations, %.3f s\n",
                s.samples, s.ik_calls, s.collision_checks, s.rebar_waypoints, s.dfs_backtracks,
                s.rrt_calls, s.rrt_iterations, s.wall_time_s);
    std::printf("  verifier: %s\n", verdict.ok ? "ok" : "FAILED");
    if (!verdict.ok) std::fputs(planning::DescribeVerdict(verdict).c_str(), stdout);
  }
  return plan.ok() && verdict.ok ? 0 : 1;
}

int RunPlan(const Args&) {
  std::fprintf(stderr,
               "rebarcell plan: not implemented yet (issue [P2]: whole cages; use plan-bar for one bar)\n");
  return 2;
}

int RunVerify(const Args&) {
  std::fprintf(stderr,
               "rebarcell verify: not implemented yet (issue [P2]: plan files of whole cages; "
               "plan-bar verifies its own plan)\n");
  return 2;
}

}  // namespace rebarcell::cli
