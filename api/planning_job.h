#pragma once
// What a planning job does: the ONE place where the service calls the planner. A job worker
// (api/job_runner.h) claims a "plan" job, loads its cage version and calls RunPlanning with a
// stop token and a progress callback; the result is stored as an immutable plan.
//
// RunPlanning reads the cage version and the cell, runs the whole-cage planner
// (core/planning/cage_planner.h) and writes the plan document (docs/formats/plan-json.md) and
// its report. A plan in which some bars failed is still stored — its report says which and why,
// and it cannot be approved (api/service_plans.cc refuses a plan whose report is not verified).

#include <cstdint>
#include <functional>
#include <stop_token>
#include <string>
#include <vector>

#include "storage/types.h"

namespace rebarcell::api {

struct PlanningRequest {
  storage::JobId job;
  storage::CageVersionId cage_version;
  std::string cage_document;  // cage JSON of the version to plan
  std::string params_json;    // the job's parameters as given to POST /cages/{id}/plans
  std::string cell_document;  // cell JSON (docs/formats/cell-json.md) the server runs with
};

// One bar the planner finished, as the plan's report will say it (docs/formats/plan-json.md,
// report.bars[]): `status` is "success" for a bar that planned and passed the verifier, else the
// failure status of the report ("no_place_configuration", "no_transport_path", "cancelled", ...);
// `message` is the report's `reason` for a failed bar (empty for a planned one); `reused` says the
// plan is a translated twin's plan offset through the gantry axes (report: reused_from).
struct FinishedBar {
  std::int64_t bar = 0;  // the bar id (cage JSON / plan report `bar`)
  std::string mark;      // the bar's mark, or "#id"
  std::string status;
  std::string message;
  bool reused = false;
};

// Progress as the planner reports it: bars finished of total, the bar finished last, and every
// bar finished since the previous call (each bar of the job is in exactly one call's
// `bars_finished`, in the order the planner finished them).
struct PlanningProgress {
  std::int64_t bars_done = 0;
  std::int64_t bars_total = 0;
  std::string current_bar;
  std::vector<FinishedBar> bars_finished;
};

struct PlanningResult {
  enum class Status { kSucceeded, kFailed, kCancelled };
  Status status = Status::kFailed;
  // kFailed: what went wrong, with what reproduces it (seed, bar id, configuration).
  std::string error;
  // kFailed: whether another attempt could succeed (environment trouble, not the input).
  bool retryable = false;
  // kSucceeded: the plan document (JSON), the planning report (JSON) and the bars it installs.
  std::string plan_document;
  std::string report;
  std::vector<storage::PlannedBar> bars;
};

// The failure of a job when the server has no cell description (rebarcell-server --cell).
inline constexpr const char* kNoCellDescription =
    "the server has no cell description to plan in: start rebarcell-server with --cell FILE";

// Runs the planner on one request. `stop` is requested when the job is cancelled or the server
// shuts down: return kCancelled promptly. `progress` is called from the calling thread only, at
// most every 100 ms and only when something changed, and once more before RunPlanning returns
// if any bar finished since the previous call (so every finished bar is reported before the
// result, also when the job is cancelled). Thread-safe for concurrent calls on different
// requests.
PlanningResult RunPlanning(const PlanningRequest& request, const std::stop_token& stop,
                           const std::function<void(const PlanningProgress&)>& progress);

}  // namespace rebarcell::api
