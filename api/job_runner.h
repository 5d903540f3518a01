#pragma once
// The job worker's unit of work: claim one queued job from the store under a lease, run it
// with a heartbeat that renews the lease (and learns about cancellation), write its outcome.
// server/worker_pool.cc runs this on N threads; tests call it directly.

#include <chrono>
#include <stop_token>
#include <string>

#include "api/metrics.h"
#include "storage/store.h"

namespace rebarcell::api {

struct JobRunnerOptions {
  std::chrono::milliseconds lease{30000};      // lease duration per claim / renewal
  std::chrono::milliseconds heartbeat{10000};  // renewal period (< lease)
  std::string cell_document;                   // the cell JSON planning jobs plan in
};

// What RunNext did.
enum class RunOutcome {
  kIdle,         // no job was queued
  kSucceeded,
  kFailed,
  kCancelled,
  kInterrupted,  // shutdown stopped it; left running so that the next start (or the lease
                 // rescuer) requeues it
  kLeaseLost,    // another worker owns it now (our lease expired)
  kStoreError,   // the store refused the claim or an update; retried later
};

// Thread-safe: one JobRunner may serve many worker threads.
class JobRunner {
 public:
  JobRunner(storage::Store& store, Metrics& metrics, JobRunnerOptions options = {});
  // Claims and runs one job as `worker_id`. `shutdown` stops the job without an outcome.
  RunOutcome RunNext(const std::string& worker_id, const std::stop_token& shutdown);
  // Requeues jobs whose lease expired; returns how many changed (0 on a store error).
  int RescueExpiredLeases();
  const JobRunnerOptions& options() const { return options_; }

 private:
  storage::Store& store_;
  Metrics& metrics_;
  JobRunnerOptions options_;
};

}  // namespace rebarcell::api
