#include "api/planning_job.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/formats/cage_json.h"
#include "core/formats/cell_json.h"
#include "core/formats/cage_plan_document.h"
#include "core/planning/cage_planner.h"
#include "core/planning/planning_scene.h"

namespace rebarcell::api {

namespace {

using nlohmann::json;

PlanningResult Failed(std::string error, bool retryable = false) {
  PlanningResult r;
  r.status = PlanningResult::Status::kFailed;
  r.error = std::move(error);
  r.retryable = retryable;
  return r;
}

std::string ProblemsText(const std::vector<formats::Problem>& problems) {
  std::string s;
  for (std::size_t i = 0; i < problems.size() && i < 5; ++i) {
    if (i) s += "; ";
    s += (problems[i].where.empty() ? "" : problems[i].where + ": ") + problems[i].message;
  }
  return s;
}

}  // namespace

PlanningResult RunPlanning(const PlanningRequest& request, const std::stop_token& stop,
                           const std::function<void(const PlanningProgress&)>& progress) {
  if (stop.stop_requested()) {
    PlanningResult r;
    r.status = PlanningResult::Status::kCancelled;
    return r;
  }
  if (request.cell_document.empty()) return Failed(kNoCellDescription);
  formats::CellReadResult cell_read = formats::ReadCellJson(request.cell_document);
  if (!cell_read.cell) return Failed("the server's cell description is invalid: " + ProblemsText(cell_read.problems));
  formats::CageReadResult cage_read = formats::ReadCageJson(request.cage_document);
  if (!cage_read.cage) return Failed("the cage version cannot be read: " + ProblemsText(cage_read.problems));

  planning::CagePlanParams params;
  const json p = json::parse(request.params_json, nullptr, false);
  if (p.is_object()) {
    if (p.contains("seed") && p["seed"].is_number_unsigned()) params.seed = p["seed"].get<std::uint64_t>();
    if (p.contains("threads") && p["threads"].is_number_unsigned()) params.threads = p["threads"].get<int>();
  }
  // A replan (POST /executions/{id}/replan): only the remaining bars, with every other bar of
  // the cage standing. The order becomes the others first (as they are), then the remaining bars
  // in their original relative order, so that each remaining bar is planned with every bar that
  // is done (and the remaining ones before it) in place.
  nlohmann::json replan_note = nullptr;
  if (p.is_object() && p.contains("replan")) {
    const json& rp = p["replan"];
    if (!rp.is_object() || !rp.contains("bars") || !rp["bars"].is_array() || rp["bars"].empty()) {
      return Failed("the replan job has no bars to plan (params.replan.bars)");
    }
    std::vector<model::RebarId> remaining;
    for (const json& b : rp["bars"]) {
      if (!b.is_number_integer()) return Failed("params.replan.bars must hold bar ids");
      remaining.push_back(model::RebarId(b.get<std::int64_t>()));
    }
    model::Cage& cage = *cage_read.cage;
    if (!cage.supplementary || cage.supplementary->installation_order.empty()) {
      return Failed("the cage has no installation order: it cannot be replanned");
    }
    std::vector<model::RebarId> order;
    auto is_remaining = [&](model::RebarId id) {
      return std::find(remaining.begin(), remaining.end(), id) != remaining.end();
    };
    for (model::RebarId id : cage.supplementary->installation_order) {
      if (!is_remaining(id)) order.push_back(id);
    }
    for (model::RebarId id : cage.supplementary->installation_order) {
      if (is_remaining(id)) order.push_back(id);
    }
    for (model::RebarId id : remaining) {
      if (std::find(order.begin(), order.end(), id) == order.end()) {
        return Failed("bar " + std::to_string(id.value()) + " to replan is not in the cage's installation order");
      }
    }
    cage.supplementary->installation_order = std::move(order);
    params.only_bars = std::move(remaining);
    replan_note = rp;
  }
  auto cell = std::make_shared<const kinematics::CellModel>(std::move(*cell_read.cell));
  const std::string cage_name = cage_read.cage->name;
  std::optional<planning::PlanningScene> scene;
  try {
    scene.emplace(planning::MakePlanningScene(cell, std::move(*cage_read.cage)));
  } catch (const std::exception& e) {
    return Failed(std::string("the cage cannot be placed in the cell: ") + e.what());
  }

  // The planner runs on its own threads; progress is reported from this (the calling) thread.
  // Finished bars queue up under `current_mu` and are handed out exactly once.
  std::atomic<std::int64_t> done{0}, total{0};
  std::mutex current_mu;
  std::string current;
  std::vector<FinishedBar> finished_bars;
  std::stop_source planner_stop;
  std::stop_callback forward(stop, [&] { planner_stop.request_stop(); });
  planning::CagePlan plan;
  std::atomic<bool> finished{false};
  std::thread worker([&] {
    plan = planning::PlanCage(*scene, params, planner_stop.get_token(),
                              [&](std::size_t d, std::size_t t, const planning::BarResult& b) {
                                FinishedBar f;
                                f.bar = b.bar.value();
                                f.mark = b.label;
                                // As formats::CagePlanReportJson writes the bar's status and reason.
                                f.status = b.planned() ? std::string("success") : std::string(planning::ToString(b.plan.status));
                                if (!b.planned()) f.message = b.FailureReason();
                                f.reused = b.reused_from.has_value();
                                std::lock_guard lock(current_mu);
                                done = static_cast<std::int64_t>(d);
                                total = static_cast<std::int64_t>(t);
                                current = b.label;
                                finished_bars.push_back(std::move(f));
                              });
    finished = true;
  });
  std::int64_t reported_done = -1;
  // Hands what changed since the previous call to `progress` (nothing when nothing changed).
  auto report_progress = [&] {
    if (!progress) return;
    PlanningProgress pr;
    {
      std::lock_guard lock(current_mu);
      pr.bars_done = done;
      pr.bars_total = total;
      pr.current_bar = current;
      pr.bars_finished.swap(finished_bars);
    }
    if (pr.bars_total <= 0 || (pr.bars_done == reported_done && pr.bars_finished.empty())) return;
    reported_done = pr.bars_done;
    progress(pr);
  };
  while (!finished) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    report_progress();
  }
  worker.join();
  report_progress();  // the bars finished in the last tick, before the job's outcome is written
  if (!plan.error.empty()) return Failed(plan.error);
  if (plan.cancelled || stop.stop_requested()) {
    PlanningResult r;
    r.status = PlanningResult::Status::kCancelled;
    return r;
  }

  PlanningResult result;
  const formats::PlanDocument doc =
      formats::MakePlanDocument(plan, params, cell->description().name, formats::FileContentHash(request.cell_document),
                                cage_name, formats::FileContentHash(request.cage_document));
  result.plan_document = formats::WritePlanJson(doc);
  result.report = formats::CagePlanReportJson(plan, cage_name);
  if (!replan_note.is_null()) {
    // The report says what the replan covers and which bars a person must see to first.
    json report = json::parse(result.report, nullptr, false);
    if (report.is_object()) {
      report["replan"] = replan_note;
      result.report = report.dump();
    }
  }
  for (const planning::BarResult& b : plan.bars) result.bars.push_back({b.bar, b.timed ? b.timed->ties : 0});
  result.status = PlanningResult::Status::kSucceeded;
  return result;
}

}  // namespace rebarcell::api
