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

// Progress as the planner reports it: bars planned of total, and the current bar.
struct PlanningProgress {
  std::int64_t bars_done = 0;
  std::int64_t bars_total = 0;
  std::string current_bar;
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
// shuts down: return kCancelled promptly. `progress` may be called from the calling thread
// only, at most a few times per second. Thread-safe for concurrent calls on different requests.
PlanningResult RunPlanning(const PlanningRequest& request, const std::stop_token& stop,
                           const std::function<void(const PlanningProgress&)>& progress);

}  // namespace rebarcell::api
