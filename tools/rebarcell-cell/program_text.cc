#include "tools/rebarcell-cell/program_text.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "storage/sha256.h"

namespace rebarcell::cell {

namespace {

using json = nlohmann::json;

// Every member of program JSON, in an order that agrees with the order of each of its objects
// (top level, cell/cage, system, joint, timing, bar, step, trajectory, state).
constexpr std::string_view kOrder[] = {
    "format", "version", "plan_hash", "cell",      "cage",    "systems", "timing",    "bars",
    "bar_id", "mark",    "cycle_time_s", "initial", "steps",  "kind",    "segment",   "motion",
    "robot",  "joints",  "tie_id",    "t_start_s", "t_end_s", "trajectory", "t_s",    "after",
    "phase",  "held_by", "tied",      "xyz_m",     "quat_wxyz", "name",  "hash",      "unit",
    "speed_override", "tie_dwell_s", "content_hash"};

int Rank(const std::string& key) {
  for (std::size_t i = 0; i < std::size(kOrder); ++i)
    if (kOrder[i] == key) return static_cast<int>(i);
  return -1;
}

void String(std::string& out, const std::string& s) {
  out += '"';
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\b': out += "\\b"; break;
      case '\f': out += "\\f"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  out += '"';
}

void Emit(std::string& out, const json& v, const std::string& ptr, bool bars_array) {
  switch (v.type()) {
    case json::value_t::object: {
      std::vector<std::pair<int, std::string>> keys;
      for (auto it = v.begin(); it != v.end(); ++it) {
        const int r = Rank(it.key());
        if (r < 0) throw std::runtime_error("the program has an unknown member " + ptr + "/" + it.key());
        keys.emplace_back(r, it.key());
      }
      std::sort(keys.begin(), keys.end());
      // The only object where kOrder does not give the order: a trajectory is {"t_s", "systems"}.
      if (v.contains("t_s") && v.contains("systems") && v.size() == 2) keys = {{0, "t_s"}, {1, "systems"}};
      out += '{';
      bool first = true;
      for (const auto& [rank, key] : keys) {
        if (!first) out += ',';
        first = false;
        String(out, key);
        out += ':';
        Emit(out, v.at(key), ptr + "/" + key, ptr.empty() && key == "bars");
      }
      out += '}';
      return;
    }
    case json::value_t::array:
      out += '[';
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (bars_array) out += i ? ",\n" : "\n";
        else if (i) out += ',';
        Emit(out, v[i], ptr + "/" + std::to_string(i), false);
      }
      out += ']';
      return;
    case json::value_t::string: String(out, v.get_ref<const std::string&>()); return;
    case json::value_t::boolean: out += v.get<bool>() ? "true" : "false"; return;
    case json::value_t::null: out += "null"; return;
    case json::value_t::number_integer: out += std::to_string(v.get<std::int64_t>()); return;
    case json::value_t::number_unsigned: out += std::to_string(v.get<std::uint64_t>()); return;
    case json::value_t::number_float: {
      double d = v.get<double>();
      if (!std::isfinite(d)) throw std::runtime_error("the program has a non-finite number at " + ptr);
      if (d == 0.0) d = 0.0;
      char buf[40];
      const auto r = std::to_chars(buf, buf + sizeof buf, d);
      out.append(buf, r.ptr);
      return;
    }
    default: throw std::runtime_error("the program has an unexpected value at " + ptr);
  }
}

}  // namespace

std::string CanonicalProgramText(const std::string& json_text) {
  const json v = json::parse(json_text, nullptr, false);
  if (v.is_discarded()) throw std::runtime_error("the program is not JSON");
  if (!v.is_object()) throw std::runtime_error("the program is not a JSON object");
  std::string out;
  Emit(out, v, "", false);
  out += '\n';
  return out;
}

std::string Sha256Hex(const std::string& bytes) { return storage::Sha256Hex(bytes); }

}  // namespace rebarcell::cell
