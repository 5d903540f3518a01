#pragma once
// Live fan-out of committed events to WebSocket streams and long-polls in this process.
// Events are published after their transaction commits, tagged with their global sequence
// number. Subscribers must not rely on publish order: a stream keeps its own cursor, fills any
// gap from the database and drops anything at or below its cursor (see server/ws_session.cc).

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace rebarcell::api {

// One committed event as sent on the stream: its global seq, its topic ("jobs", "plans",
// "cages", "executions", "twin") and the full JSON message text.
struct LiveEvent {
  std::int64_t seq = 0;
  std::string topic;
  std::string json;
};

using LiveBatch = std::shared_ptr<const std::vector<LiveEvent>>;

// Thread-safe. Callbacks run on the publishing thread, outside the hub's lock; they must be
// quick (post to an executor) and must not call Subscribe/Unsubscribe of this hub inline.
class EventHub {
 public:
  using Callback = std::function<void(const LiveBatch&)>;

  // Returns a subscription id for Unsubscribe.
  std::uint64_t Subscribe(Callback callback);
  void Unsubscribe(std::uint64_t id);
  // Publishes committed events (sorted by seq) to every subscriber.
  void Publish(std::vector<LiveEvent> events);
  // Highest seq published so far (0 before any).
  std::int64_t latest_seq() const;
  // Raises latest_seq to at least `seq` without publishing (start-up: the database's last seq).
  void NoteSeq(std::int64_t seq);
  std::size_t subscriber_count() const;

 private:
  mutable std::mutex mutex_;
  std::uint64_t next_id_ = 1;
  std::int64_t latest_seq_ = 0;
  std::map<std::uint64_t, std::shared_ptr<Callback>> subscribers_;
};

}  // namespace rebarcell::api
