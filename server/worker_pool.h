#pragma once
// The job worker pool: N threads claiming jobs from the store (api::JobRunner) and a periodic
// lease rescuer. Wakes on "job" events of the hub, else polls every second.

#include <condition_variable>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "api/event_hub.h"
#include "api/job_runner.h"

namespace rebarcell::server {

// Thread-safe. Stop() stops claiming; a running job is stopped through its stop token and left
// running in the store (requeued at the next start or by the rescuer once its lease expires).
class WorkerPool {
 public:
  // `workers` >= 0 threads; `rescue_period` between RequeueExpiredLeases calls.
  WorkerPool(api::JobRunner& runner, api::EventHub& hub, int workers, std::string worker_prefix,
             std::chrono::milliseconds rescue_period = std::chrono::milliseconds(5000));
  ~WorkerPool();
  void Stop();  // idempotent; joins the threads

 private:
  void WorkerLoop(std::stop_token stop, std::string id);
  void RescuerLoop(std::stop_token stop);

  api::JobRunner& runner_;
  api::EventHub& hub_;
  std::chrono::milliseconds rescue_period_;
  std::uint64_t subscription_ = 0;
  std::mutex mutex_;
  std::condition_variable_any cv_;
  std::uint64_t wake_generation_ = 0;
  std::vector<std::jthread> threads_;
};

}  // namespace rebarcell::server
