#include "api/planning_job.h"

namespace rebarcell::api {

PlanningResult RunPlanning(const PlanningRequest& /*request*/, const std::stop_token& stop,
                           const std::function<void(const PlanningProgress&)>& /*progress*/) {
  PlanningResult result;
  if (stop.stop_requested()) {
    result.status = PlanningResult::Status::kCancelled;
    return result;
  }
  // No planner in this build (ARCHITECTURE.md §5; issues [P1]/[P2]). Never fake a plan.
  result.status = PlanningResult::Status::kFailed;
  result.error = kPlannerUnavailable;
  result.retryable = false;
  return result;
}

}  // namespace rebarcell::api
