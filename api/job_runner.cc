#include "api/job_runner.h"

#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "api/planning_job.h"

namespace rebarcell::api {

JobRunner::JobRunner(storage::Store& store, Metrics& metrics, JobRunnerOptions options)
    : store_(store), metrics_(metrics), options_(options) {}

int JobRunner::RescueExpiredLeases() {
  auto r = store_.RequeueExpiredLeases();
  return r ? static_cast<int>(r->size()) : 0;
}

namespace {

// Loads what a "plan" job needs. The job's params carry the cage version it was started on.
std::optional<std::string> LoadPlanningRequest(storage::Store& store, const storage::Job& job,
                                               PlanningRequest& request) {
  request.job = job.id;
  request.params_json = job.params;
  const auto params = nlohmann::json::parse(job.params, nullptr, false);
  if (!params.is_object() || !params.contains("cage_version") ||
      !params["cage_version"].is_number_integer()) {
    return "job " + std::to_string(job.id.value()) + " has no cage_version in its params";
  }
  request.cage_version = storage::CageVersionId(params["cage_version"].get<std::int64_t>());
  auto content = store.GetCageContent(request.cage_version);
  if (!content) return "cannot load cage version " + std::to_string(request.cage_version.value()) +
                       ": " + content.error().message;
  request.cage_document = std::move(content->cage_document);
  return std::nullopt;
}

}  // namespace

RunOutcome JobRunner::RunNext(const std::string& worker_id, const std::stop_token& shutdown) {
  if (shutdown.stop_requested()) return RunOutcome::kIdle;
  auto claimed = store_.ClaimNextJob(worker_id, options_.lease, {"plan"});
  if (!claimed) return RunOutcome::kStoreError;
  if (!claimed->has_value()) return RunOutcome::kIdle;
  const storage::Job job = **claimed;
  const auto started = std::chrono::steady_clock::now();

  std::stop_source stop;
  std::atomic<bool> cancel_requested{job.cancel_requested};
  std::atomic<bool> lease_lost{false};
  if (job.cancel_requested) stop.request_stop();
  std::stop_callback on_shutdown(shutdown, [&] { stop.request_stop(); });

  // Heartbeat: renews the lease and learns about cancellation while the job runs.
  std::mutex mutex;
  std::condition_variable cv;
  bool finished = false;
  std::thread heartbeat([&] {
    std::unique_lock lock(mutex);
    while (!finished) {
      cv.wait_for(lock, options_.heartbeat, [&] { return finished; });
      if (finished) break;
      lock.unlock();
      auto renewal = store_.RenewLease(job.id, worker_id, options_.lease);
      if (!renewal) {
        if (renewal.error().code == storage::ErrorCode::kLeaseLost) {
          lease_lost = true;
          stop.request_stop();
        }
      } else if (renewal->cancel_requested) {
        cancel_requested = true;
        stop.request_stop();
      }
      lock.lock();
    }
  });

  PlanningResult result;
  try {
    PlanningRequest request;
    request.cell_document = options_.cell_document;
    if (auto error = LoadPlanningRequest(store_, job, request)) {
      result.status = PlanningResult::Status::kFailed;
      result.error = *error;
    } else {
      // Progress events at most every 200 ms (and always at the last bar). The bars finished
      // meanwhile accumulate in `progress`, so that each is in exactly one job.progress event;
      // what is still unwritten when the planner returns is written before the job's outcome.
      auto last_progress = std::chrono::steady_clock::time_point{};
      storage::JobProgress progress;
      bool unwritten = false;
      auto write_progress = [&] {
        auto r = store_.UpdateJobProgress(job.id, worker_id, progress);
        if (r) {
          progress.bars_finished.clear();
          unwritten = false;
        } else if (r.error().code == storage::ErrorCode::kLeaseLost) {
          lease_lost = true;
          stop.request_stop();
        }
      };
      result = RunPlanning(request, stop.get_token(), [&](const PlanningProgress& p) {
        progress.done = p.bars_done;
        progress.total = p.bars_total;
        progress.note = p.current_bar;
        for (const FinishedBar& b : p.bars_finished) {
          progress.bars_finished.push_back({model::RebarId(b.bar), b.mark, b.status, b.message, b.reused});
        }
        unwritten = true;
        const auto now = std::chrono::steady_clock::now();
        if (now - last_progress < std::chrono::milliseconds(200) && p.bars_done < p.bars_total) return;
        last_progress = now;
        write_progress();
      });
      if (unwritten && !lease_lost) write_progress();
    }
  } catch (const std::exception& e) {
    result = {};
    result.status = PlanningResult::Status::kFailed;
    result.error = std::string("internal error while planning: ") + e.what();
  }
  {
    std::lock_guard lock(mutex);
    finished = true;
  }
  cv.notify_all();
  heartbeat.join();

  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (lease_lost) {
    metrics_.RecordPlanning("lease_lost", seconds);
    return RunOutcome::kLeaseLost;
  }
  switch (result.status) {
    case PlanningResult::Status::kSucceeded: {
      storage::NewPlan plan;
      const auto params = nlohmann::json::parse(job.params, nullptr, false);
      plan.cage_version = storage::CageVersionId(params.value("cage_version", std::int64_t{-1}));
      plan.job = job.id;
      plan.document = std::move(result.plan_document);
      plan.report = std::move(result.report);
      plan.bars = std::move(result.bars);
      if (params.contains("replan") && params["replan"].is_object() &&
          params["replan"].contains("execution_id") && params["replan"]["execution_id"].is_number_integer()) {
        plan.replans_execution = storage::ExecutionId(params["replan"]["execution_id"].get<std::int64_t>());
      }
      auto inserted = store_.InsertPlan(plan);
      if (!inserted) {
        auto r = store_.FailJob(job.id, worker_id, "cannot store the plan: " + inserted.error().message, true);
        (void)r;
        metrics_.RecordPlanning("failed", seconds);
        return RunOutcome::kStoreError;
      }
      const std::string summary = nlohmann::json{{"plan_id", inserted->id.value()}}.dump();
      auto done = store_.CompleteJob(job.id, worker_id, summary, inserted->id);
      metrics_.RecordPlanning("succeeded", seconds);
      return done ? RunOutcome::kSucceeded : RunOutcome::kStoreError;
    }
    case PlanningResult::Status::kCancelled: {
      if (!cancel_requested) {
        // Stopped by shutdown: left running; the next start requeues it.
        metrics_.RecordPlanning("interrupted", seconds);
        return RunOutcome::kInterrupted;
      }
      auto r = store_.FinishCancelledJob(job.id, worker_id);
      metrics_.RecordPlanning("cancelled", seconds);
      return r ? RunOutcome::kCancelled : RunOutcome::kStoreError;
    }
    case PlanningResult::Status::kFailed:
    default: {
      auto r = store_.FailJob(job.id, worker_id, result.error, result.retryable);
      metrics_.RecordPlanning("failed", seconds);
      return r ? RunOutcome::kFailed : RunOutcome::kStoreError;
    }
  }
}

}  // namespace rebarcell::api
