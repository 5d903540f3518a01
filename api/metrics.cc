#include "api/metrics.h"

#include <cstdio>

namespace rebarcell::api {

namespace {
std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

template <typename H, std::size_t N>
void Add(H& h, const std::array<double, N>& buckets, double value) {
  if (h.counts.empty()) h.counts.assign(N, 0);
  for (std::size_t i = 0; i < N; ++i) {
    if (value <= buckets[i]) {
      ++h.counts[i];
      break;
    }
  }
  ++h.count;
  h.sum += value;
}

template <typename H, std::size_t N>
void RenderHistogram(std::string& out, const std::string& name, const std::string& label_name,
                     const std::map<std::string, H>& hs, const std::array<double, N>& buckets) {
  for (const auto& [label, h] : hs) {
    std::uint64_t cumulative = 0;
    for (std::size_t i = 0; i < N; ++i) {
      cumulative += h.counts.empty() ? 0 : h.counts[i];
      out += name + "_bucket{" + label_name + "=\"" + label + "\",le=\"" + Num(buckets[i]) +
             "\"} " + std::to_string(cumulative) + "\n";
    }
    out += name + "_bucket{" + label_name + "=\"" + label + "\",le=\"+Inf\"} " +
           std::to_string(h.count) + "\n";
    out += name + "_sum{" + label_name + "=\"" + label + "\"} " + Num(h.sum) + "\n";
    out += name + "_count{" + label_name + "=\"" + label + "\"} " + std::to_string(h.count) + "\n";
  }
}
}  // namespace

void Metrics::RecordRequest(std::string_view route, int status, double seconds) {
  std::lock_guard lock(mutex_);
  ++requests_[{std::string(route), status}];
  Add(latency_[std::string(route)], kLatencyBuckets, seconds);
}

void Metrics::RecordPlanning(std::string_view outcome, double seconds) {
  std::lock_guard lock(mutex_);
  Add(planning_[std::string(outcome)], kPlanningBuckets, seconds);
}

void Metrics::RecordStreamEvent(std::uint64_t messages) {
  std::lock_guard lock(mutex_);
  stream_messages_ += messages;
}

void Metrics::RecordSlowClientClosed() {
  std::lock_guard lock(mutex_);
  ++slow_clients_closed_;
}

std::string Metrics::Render(const std::vector<std::pair<std::string, double>>& gauges) const {
  std::string out;
  std::lock_guard lock(mutex_);
  out += "# HELP rebarcell_http_requests_total HTTP requests by route and status.\n";
  out += "# TYPE rebarcell_http_requests_total counter\n";
  for (const auto& [key, n] : requests_) {
    out += "rebarcell_http_requests_total{route=\"" + key.first + "\",status=\"" +
           std::to_string(key.second) + "\"} " + std::to_string(n) + "\n";
  }
  out += "# HELP rebarcell_http_request_duration_seconds Time from a complete request to its response.\n";
  out += "# TYPE rebarcell_http_request_duration_seconds histogram\n";
  RenderHistogram(out, "rebarcell_http_request_duration_seconds", "route", latency_, kLatencyBuckets);
  out += "# HELP rebarcell_planning_duration_seconds Wall time of planning jobs by outcome.\n";
  out += "# TYPE rebarcell_planning_duration_seconds histogram\n";
  RenderHistogram(out, "rebarcell_planning_duration_seconds", "outcome", planning_, kPlanningBuckets);
  out += "# HELP rebarcell_stream_messages_total Events sent to WebSocket clients.\n";
  out += "# TYPE rebarcell_stream_messages_total counter\n";
  out += "rebarcell_stream_messages_total " + std::to_string(stream_messages_) + "\n";
  out += "# HELP rebarcell_stream_slow_clients_closed_total WebSocket clients closed for lagging.\n";
  out += "# TYPE rebarcell_stream_slow_clients_closed_total counter\n";
  out += "rebarcell_stream_slow_clients_closed_total " + std::to_string(slow_clients_closed_) + "\n";
  std::string last_family;
  for (const auto& [name, value] : gauges) {
    const std::string family = name.substr(0, name.find('{'));
    if (family != last_family) {
      out += "# TYPE " + family + " gauge\n";
      last_family = family;
    }
    out += name + " " + Num(value) + "\n";
  }
  return out;
}

}  // namespace rebarcell::api
