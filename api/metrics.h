#pragma once
// Process metrics in the Prometheus text exposition format (version 0.0.4): requests by route
// and status, request latency histograms by route, planning time, plus gauges supplied at
// render time (jobs by state, connections). Thread-safe: every method may be called
// concurrently.

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace rebarcell::api {

class Metrics {
 public:
  // One finished request: `route` is the operation id ("getTwin") or "static" / "unmatched".
  void RecordRequest(std::string_view route, int status, double seconds);
  // One finished planning job (any outcome: "succeeded", "failed", "cancelled", "requeued").
  void RecordPlanning(std::string_view outcome, double seconds);
  // WebSocket stream counters.
  void RecordStreamEvent(std::uint64_t messages);
  void RecordSlowClientClosed();
  // Renders every metric; `gauges` are (name{labels}, value) pairs added as gauges, e.g.
  // {"rebarcell_jobs{state=\"queued\"}", 3}. A gauge name's family is the part before '{'.
  std::string Render(const std::vector<std::pair<std::string, double>>& gauges) const;

 private:
  static constexpr std::array<double, 14> kLatencyBuckets = {
      0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10};
  static constexpr std::array<double, 8> kPlanningBuckets = {1, 5, 15, 60, 300, 900, 3600, 14400};
  struct Histogram {
    std::vector<std::uint64_t> counts;  // per bucket, not cumulative
    std::uint64_t count = 0;
    double sum = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, int>, std::uint64_t> requests_;
  std::map<std::string, Histogram> latency_;
  std::map<std::string, Histogram> planning_;
  std::uint64_t stream_messages_ = 0;
  std::uint64_t slow_clients_closed_ = 0;
};

}  // namespace rebarcell::api
