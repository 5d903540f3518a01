#include "api/json_codec.h"

#include <ctime>

#include <nlohmann/json.hpp>

namespace rebarcell::api {

std::string FormatTime(storage::Timestamp t) {
  const auto ms = t.time_since_epoch().count();
  std::time_t secs = static_cast<std::time_t>(ms / 1000);
  int millis = static_cast<int>(ms % 1000);
  if (millis < 0) {
    millis += 1000;
    --secs;
  }
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, millis);
  return buf;
}

std::string EncodeEvent(const storage::Event& event) {
  std::string out = "{\"seq\":" + std::to_string(event.seq.value()) +
                    ",\"topic\":" + nlohmann::json(event.topic).dump() +
                    ",\"entity\":" + nlohmann::json(event.entity).dump() +
                    ",\"time\":\"" + FormatTime(event.created_at) + "\",\"data\":";
  if (!event.payload.empty() && nlohmann::json::accept(event.payload)) {
    out += event.payload;
  } else {
    out += nlohmann::json(event.payload).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  }
  out += "}";
  return out;
}

std::string PlanEtag(const storage::Plan& plan) {
  std::string tag = "\"" + plan.content_hash;
  if (plan.approval) tag += ".approved-" + std::to_string(plan.approval->id.value());
  return tag + "\"";
}

}  // namespace rebarcell::api
