#include "server/worker_pool.h"

namespace rebarcell::server {

WorkerPool::WorkerPool(api::JobRunner& runner, api::EventHub& hub, int workers,
                       std::string worker_prefix, std::chrono::milliseconds rescue_period)
    : runner_(runner), hub_(hub), rescue_period_(rescue_period) {
  subscription_ = hub_.Subscribe([this](const api::LiveBatch& batch) {
    for (const auto& e : *batch) {
      if (e.topic == "job") {
        {
          std::lock_guard lock(mutex_);
          ++wake_generation_;
        }
        cv_.notify_all();
        return;
      }
    }
  });
  for (int i = 0; i < workers; ++i) {
    threads_.emplace_back([this, id = worker_prefix + ":w" + std::to_string(i + 1)](std::stop_token stop) {
      WorkerLoop(stop, id);
    });
  }
  if (workers > 0) threads_.emplace_back([this](std::stop_token stop) { RescuerLoop(stop); });
}

WorkerPool::~WorkerPool() { Stop(); }

void WorkerPool::Stop() {
  if (subscription_) hub_.Unsubscribe(subscription_);
  subscription_ = 0;
  for (auto& t : threads_) t.request_stop();
  cv_.notify_all();
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

void WorkerPool::WorkerLoop(std::stop_token stop, std::string id) {
  while (!stop.stop_requested()) {
    std::uint64_t generation;
    {
      std::lock_guard lock(mutex_);
      generation = wake_generation_;
    }
    const auto outcome = runner_.RunNext(id, stop);
    if (outcome != api::RunOutcome::kIdle && outcome != api::RunOutcome::kStoreError) continue;
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, stop, std::chrono::seconds(1), [&] { return wake_generation_ != generation; });
  }
}

void WorkerPool::RescuerLoop(std::stop_token stop) {
  while (!stop.stop_requested()) {
    {
      std::unique_lock lock(mutex_);
      cv_.wait_for(lock, stop, rescue_period_, [] { return false; });
    }
    if (stop.stop_requested()) break;
    if (runner_.RescueExpiredLeases() > 0) {
      {
        std::lock_guard lock(mutex_);
        ++wake_generation_;
      }
      cv_.notify_all();
    }
  }
}

}  // namespace rebarcell::server
