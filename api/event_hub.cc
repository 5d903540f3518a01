#include "api/event_hub.h"

#include <algorithm>

namespace rebarcell::api {

std::uint64_t EventHub::Subscribe(Callback callback) {
  std::lock_guard lock(mutex_);
  const auto id = next_id_++;
  subscribers_[id] = std::make_shared<Callback>(std::move(callback));
  return id;
}

void EventHub::Unsubscribe(std::uint64_t id) {
  std::lock_guard lock(mutex_);
  subscribers_.erase(id);
}

void EventHub::Publish(std::vector<LiveEvent> events) {
  if (events.empty()) return;
  std::vector<std::shared_ptr<Callback>> targets;
  {
    std::lock_guard lock(mutex_);
    for (const auto& e : events) latest_seq_ = std::max(latest_seq_, e.seq);
    targets.reserve(subscribers_.size());
    for (const auto& [id, cb] : subscribers_) targets.push_back(cb);
  }
  auto batch = std::make_shared<const std::vector<LiveEvent>>(std::move(events));
  for (const auto& cb : targets) (*cb)(batch);
}

std::int64_t EventHub::latest_seq() const {
  std::lock_guard lock(mutex_);
  return latest_seq_;
}

void EventHub::NoteSeq(std::int64_t seq) {
  std::lock_guard lock(mutex_);
  latest_seq_ = std::max(latest_seq_, seq);
}

std::size_t EventHub::subscriber_count() const {
  std::lock_guard lock(mutex_);
  return subscribers_.size();
}

}  // namespace rebarcell::api
