// rebarcell plan-bar: plan one bar with the seed's de-construction method and verify the plan
// independently. rebarcell plan: every bar of a cage on a worker pool (core/planning/
// cage_planner.h), with the report.
#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/collision/query_context.h"
#include "core/formats/cell_json.h"
#include "core/model/reference_cages.h"
#include "core/planning/bar_planner.h"
#include "core/planning/bar_task.h"
#include "core/planning/cage_planner.h"
#include "core/sequencing/sequencer.h"
#include "core/formats/cage_json.h"
#include "core/formats/cage_plan_document.h"
#include "core/planning/planning_scene.h"
#include "core/planning/verifier.h"
#include "tools/rebarcell/cage_files.h"
#include "tools/rebarcell/commands.h"

namespace rebarcell::cli {

namespace {

using nlohmann::json;

constexpr const char* kPlanBarUsage =
    "usage: rebarcell plan-bar CAGE --bar ID [--seed N] [--cell FILE] [-o FILE] [--json]\n"
    "  CAGE   a reference cage name rc1..rc6 or mini (generated), or a cage JSON / IFC file\n"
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


// The cage a planning command names: a reference cage (generated) or a file. Prints the
// problems and returns nullopt when it cannot be loaded.
std::optional<model::Cage> LoadCageArg(const char* command, const std::string& arg) {
  if (model::IsGeneratedCageName(arg)) return model::GenerateReferenceCage(arg);
  LoadedCage loaded = LoadCageFile(arg);
  for (const auto& p : loaded.problems) {
    std::fprintf(stderr, "rebarcell %s: %s: %s%s%s\n", command, arg.c_str(),
                 p.where.empty() ? "" : p.where.c_str(), p.where.empty() ? "" : ": ", p.message.c_str());
  }
  if (!loaded.cage) {
    std::fprintf(stderr, "rebarcell %s: '%s' is neither a reference cage (rc1..rc6, mini) nor a readable cage file\n",
                 command, arg.c_str());
    return std::nullopt;
  }
  return std::move(loaded.cage);
}

// The cell file, or nullptr after printing its problems.
std::shared_ptr<const kinematics::CellModel> LoadCellArg(const char* command, const std::string& path) {
  formats::CellReadResult cell_read = formats::ReadCellJsonFile(path);
  if (!cell_read.cell) {
    std::fprintf(stderr, "rebarcell %s: the cell file %s is invalid:\n", command, path.c_str());
    for (const auto& p : cell_read.problems) {
      std::fprintf(stderr, "  %s: %s\n", p.where.c_str(), p.message.c_str());
    }
    return nullptr;
  }
  return std::make_shared<const kinematics::CellModel>(std::move(*cell_read.cell));
}

bool ParseCount(const std::string& text, std::uint64_t& out) {
  try {
    std::size_t used = 0;
    out = std::stoull(text, &used);
    return used == text.size() && !text.empty() && text[0] != '-';
  } catch (const std::exception&) {
    return false;
  }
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

  auto cell = LoadCellArg("plan-bar", cell_path);
  if (!cell) return 1;
  std::optional<model::Cage> loaded = LoadCageArg("plan-bar", cage_arg);
  if (!loaded) return 1;
  model::Cage cage = std::move(*loaded);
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

constexpr const char* kPlanUsage =
    "usage: rebarcell plan CAGE [--cell FILE] [--threads N] [--seed S] [--attempts N]\n"
    "                      [-o plan.json] [--report report.json] [--json]\n"
    "  CAGE       a reference cage name rc1..rc6 or mini, or a cage JSON / IFC file; without an\n"
    "             installation order, grips and ties one is generated (rebarcell sequence)\n"
    "  --threads  worker threads (default: every hardware thread); the plan does not depend on it\n"
    "  --seed     the plan seed (default 1); bar b, attempt a uses AttemptSeed(S, a) forked by b\n"
    "  --attempts seeds tried per bar before it is reported failed (default 3)\n"
    "  --report   write the report as JSON (bars_total, bars_planned, bars_failed, bars_reused,\n"
    "             verified, planning_wall_s, cycle_time_s, ties_per_hour, per-bar status)\n"
    "  -o         write the plan (docs/formats/plan-json.md): every bar, failed ones with why\n"
    "  --json     print the report JSON instead of the per-bar lines\n"
    "  Exit 0 when every bar planned and verified, 1 when some did not (the report says which\n"
    "  and why), 2 on wrong usage.\n"
    "";

// FNV-1a of the bytes the plan was made from (docs/formats/plan-json.md): the file as read, or
// for a reference cage given by name the cage JSON of the generated cage.
std::string SourceHash(const std::string& arg, const model::Cage* generated) {
  if (generated != nullptr) return formats::FileContentHash(formats::WriteCageJson(*generated));
  std::ifstream in(arg, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return formats::FileContentHash(bytes);
}

int RunPlan(const Args& args) {
  std::string cage_arg, report_path, plan_path;
  std::string cell_path = std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json";
  planning::CagePlanParams params;
  bool as_json = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> std::optional<std::string> {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "rebarcell plan: %s needs a value\n%s", a.c_str(), kPlanUsage);
        return std::nullopt;
      }
      return args[++i];
    };
    std::uint64_t n = 0;
    if (a == "--threads" || a == "--seed" || a == "--attempts") {
      auto v = value();
      if (!v) return 2;
      if (!ParseCount(*v, n) || (a != "--seed" && (n == 0 || n > 1024))) {
        std::fprintf(stderr, "rebarcell plan: %s '%s' is not a valid count\n", a.c_str(), v->c_str());
        return 2;
      }
      if (a == "--threads") params.threads = static_cast<int>(n);
      if (a == "--seed") params.seed = n;
      if (a == "--attempts") params.attempts_per_bar = static_cast<int>(n);
    } else if (a == "--cell" || a == "--report" || a == "-o") {
      auto v = value();
      if (!v) return 2;
      (a == "--cell" ? cell_path : a == "-o" ? plan_path : report_path) = *v;
    } else if (a == "--json") {
      as_json = true;
    } else if (a == "--help" || a == "-h") {
      std::fputs(kPlanUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-' && a != "-") {
      std::fprintf(stderr, "rebarcell plan: unknown option '%s'\n%s", a.c_str(), kPlanUsage);
      return 2;
    } else if (cage_arg.empty()) {
      cage_arg = a;
    } else {
      std::fprintf(stderr, "rebarcell plan: unexpected argument '%s'\n%s", a.c_str(), kPlanUsage);
      return 2;
    }
  }
  if (cage_arg.empty()) {
    std::fputs(kPlanUsage, stderr);
    return 2;
  }
  auto cell = LoadCellArg("plan", cell_path);
  if (!cell) return 1;
  std::optional<model::Cage> cage = LoadCageArg("plan", cage_arg);
  if (!cage) return 1;
  const std::string cage_name = cage->name;
  const std::string cage_hash = SourceHash(cage_arg, model::IsGeneratedCageName(cage_arg) ? &*cage : nullptr);
  const std::string cell_hash = formats::FileContentHash(formats::ReadCellFileText(cell_path).text.value_or(""));
  planning::PlanningScene scene = planning::MakePlanningScene(cell, std::move(*cage));
  if (!scene.cage.supplementary || scene.cage.supplementary->installation_order.empty()) {
    // No sequence in the file (a BIM export): generate one (core/sequencing), as `rebarcell
    // sequence` does.
    std::fprintf(stderr, "rebarcell plan: %s has no installation order; generating a sequence\n", cage_arg.c_str());
    const sequencing::SequenceResult seq = sequencing::GenerateSequence(scene, sequencing::SequencerParams{});
    if (!seq.ok()) {
      std::fprintf(stderr, "rebarcell plan: no sequence can be generated for %s:\n", cage_arg.c_str());
      for (const auto& f : seq.infeasible) std::fprintf(stderr, "  %s\n", f.message.c_str());
      return 1;
    }
    scene.cage.supplementary = seq.sequence;
  }
  const planning::CagePlan plan = planning::PlanCage(
      scene, params, {}, [&](std::size_t done, std::size_t total, const planning::BarResult& b) {
        if (!as_json) {
          std::fprintf(stderr, "[%zu/%zu] %s %s\n", done, total, b.label.c_str(),
                       b.planned() ? "planned" : "failed");
        }
      });
  if (!plan.error.empty()) {
    std::fprintf(stderr, "rebarcell plan: %s\n", plan.error.c_str());
    return 1;
  }
  const json report = json::parse(formats::CagePlanReportJson(plan, cage_name));
  if (!plan_path.empty()) {
    const formats::PlanDocument doc =
        formats::MakePlanDocument(plan, params, cell->description().name, cell_hash, cage_name, cage_hash);
    std::ofstream f(plan_path, std::ios::binary);
    f << formats::WritePlanJson(doc);
    if (!f) {
      std::fprintf(stderr, "rebarcell plan: cannot write %s\n", plan_path.c_str());
      return 1;
    }
  }
  if (!report_path.empty()) {
    std::ofstream f(report_path);
    f << report.dump(1) << "\n";
    if (!f) {
      std::fprintf(stderr, "rebarcell plan: cannot write %s\n", report_path.c_str());
      return 1;
    }
  }
  if (as_json) std::cout << report.dump(2) << "\n";
  else std::fputs(planning::DescribeCagePlan(plan).c_str(), stdout);
  return plan.report.verified ? 0 : 1;
}

constexpr const char* kVerifyUsage =
    "usage: rebarcell verify CAGE PLAN [--cell FILE]\n"
    "  Re-checks every bar of the plan file PLAN (docs/formats/plan-json.md) against CAGE in the\n"
    "  cell with the independent verifier: collisions along every motion at 5 mm / 1 deg, joint\n"
    "  and gantry limits and order, grips held, the bar at its place, every tie reached.\n"
    "  Exit 0 only when every bar of the cage's order is in the plan, planned, and passes; 1 with\n"
    "  the violations otherwise; 2 on wrong usage.\n";

int RunVerify(const Args& args) {
  std::vector<std::string> positional;
  std::string cell_path = std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json";
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--cell" && i + 1 < args.size()) {
      cell_path = args[++i];
    } else if (args[i] == "--help" || args[i] == "-h") {
      std::fputs(kVerifyUsage, stdout);
      return 0;
    } else if (!args[i].empty() && args[i][0] == '-') {
      std::fprintf(stderr, "rebarcell verify: unknown option '%s'\n%s", args[i].c_str(), kVerifyUsage);
      return 2;
    } else {
      positional.push_back(args[i]);
    }
  }
  if (positional.size() != 2) {
    std::fputs(kVerifyUsage, stderr);
    return 2;
  }
  auto cell = LoadCellArg("verify", cell_path);
  if (!cell) return 1;
  std::optional<model::Cage> cage = LoadCageArg("verify", positional[0]);
  if (!cage) return 1;
  std::ifstream in(positional[1], std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "rebarcell verify: cannot read %s\n", positional[1].c_str());
    return 1;
  }
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  formats::PlanReadResult read = formats::ReadPlanJson(text);
  if (!read.document) {
    std::fprintf(stderr, "rebarcell verify: %s is not a valid plan file:\n", positional[1].c_str());
    for (const auto& p : read.problems) std::fprintf(stderr, "  %s: %s\n", p.where.c_str(), p.message.c_str());
    return 1;
  }
  const formats::PlanDocument& doc = *read.document;
  const std::string cage_hash = SourceHash(positional[0], model::IsGeneratedCageName(positional[0]) ? &*cage : nullptr);
  int problems = 0;
  if (!doc.cage_hash.empty() && doc.cage_hash != cage_hash) {
    std::printf("cage: the plan was made for cage '%s' with hash %s, this cage has %s\n", doc.cage_name.c_str(),
                doc.cage_hash.c_str(), cage_hash.c_str());
    ++problems;
  }
  const planning::PlanningScene scene = planning::MakePlanningScene(cell, std::move(*cage));
  collision::QueryContext context(*scene.world);
  std::map<std::int64_t, const formats::PlanJsonBar*> by_id;
  for (const formats::PlanJsonBar& b : doc.bars) by_id[b.bar.value()] = &b;
  std::size_t passed = 0, total = 0;
  const auto& order = scene.cage.supplementary ? scene.cage.supplementary->installation_order
                                               : std::vector<model::RebarId>{};
  for (model::RebarId id : order) {
    ++total;
    const model::Rebar* rebar = scene.cage.FindBar(id);
    const std::string label = rebar != nullptr ? rebar->label() : "#" + std::to_string(id.value());
    auto it = by_id.find(id.value());
    if (it == by_id.end()) {
      std::printf("%s: not in the plan\n", label.c_str());
      ++problems;
      continue;
    }
    const planning::BarPlan bar_plan = formats::BarPlanFromDocument(*it->second);
    if (!bar_plan.ok()) {
      std::printf("%s: not planned (%s): %s\n", label.c_str(), std::string(planning::ToString(bar_plan.status)).c_str(),
                  bar_plan.message.c_str());
      ++problems;
      continue;
    }
    const planning::Verdict v = planning::VerifyBarPlan(*scene.cell, *scene.world, context, scene.cage, bar_plan);
    if (v.ok) {
      ++passed;
      std::printf("%s: ok (%lld states, %lld motions checked)\n", label.c_str(),
                  static_cast<long long>(v.states_checked), static_cast<long long>(v.edges_checked));
    } else {
      ++problems;
      std::printf("%s: FAILED\n%s", label.c_str(), planning::DescribeVerdict(v).c_str());
    }
  }
  std::printf("%zu of %zu bars pass the verifier%s\n", passed, total, problems ? "" : "; the plan is verified");
  return problems == 0 && total > 0 ? 0 : 1;
}

}  // namespace rebarcell::cli
