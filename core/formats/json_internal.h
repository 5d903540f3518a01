#pragma once
// Internal to core/formats (included only by its .cc files, never by a public header): the
// deterministic JSON writer and the checking reader helpers shared by the plan and program
// JSON formats, and the FNV-1a content hash they use.

#include <charconv>
#include <cinttypes>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/formats/problem.h"

namespace rebarcell::formats::internal {

using nlohmann::json;

// FNV-1a 64 (offset basis 0xcbf29ce484222325, prime 0x100000001b3) over `bytes`.
inline std::uint64_t Fnv1a64(std::string_view bytes) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

// "fnv1a64:" + 16 lowercase hex digits of Fnv1a64(bytes).
inline std::string HashText(std::string_view bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "fnv1a64:%016" PRIx64, Fnv1a64(bytes));
  return buf;
}

// A JSON pointer reference token (RFC 6901): "~" -> "~0", "/" -> "~1".
inline std::string PointerToken(std::string_view key) {
  std::string out;
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

// Appends compact JSON with fixed formatting: numbers by std::to_chars (shortest round trip,
// no "-0"), strings escaped minimally. Throws std::invalid_argument on a non-finite number.
class Writer {
 public:
  std::string out;

  void Raw(std::string_view s) { out += s; }
  void Key(std::string_view k, bool first = false) {
    if (!first) out += ',';
    String(k);
    out += ':';
  }
  void String(std::string_view s) {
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
  void Number(double v) {
    if (!std::isfinite(v)) throw std::invalid_argument("json writer: non-finite number");
    if (v == 0.0) v = 0.0;  // no "-0"
    char buf[40];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
  }
  void Int(std::int64_t v) { out += std::to_string(v); }
  void UInt(std::uint64_t v) { out += std::to_string(v); }
  void Bool(bool b) { out += b ? "true" : "false"; }
  void Null() { out += "null"; }
  template <typename Id>
  void OptId(const std::optional<Id>& id) {
    if (id) Int(id->value()); else Null();
  }
};

// Collects problems while reading a checked JSON document: every accessor reports what is
// missing or wrong at its JSON pointer and leaves the output untouched. Not thread-safe (one
// per read).
class Reader {
 public:
  std::vector<Problem> problems;

  void Error(const std::string& where, const std::string& message) {
    problems.push_back({Severity::kError, where, message});
  }

  // The member `key` of object `obj` at `ptr`, or nullptr (with a problem) when missing.
  const json* Member(const json& obj, const std::string& ptr, const char* key) {
    auto it = obj.find(key);
    if (it == obj.end()) {
      Error(ptr + "/" + key, "missing member \"" + std::string(key) + "\"");
      return nullptr;
    }
    return &*it;
  }
  bool Object(const json* j, const std::string& ptr) {
    if (!j) return false;
    if (!j->is_object()) Error(ptr, "expected an object");
    return j->is_object();
  }
  bool Array(const json* j, const std::string& ptr) {
    if (!j) return false;
    if (!j->is_array()) Error(ptr, "expected an array");
    return j->is_array();
  }
  void String(const json& obj, const std::string& ptr, const char* key, std::string& out) {
    const json* j = Member(obj, ptr, key);
    if (!j) return;
    if (!j->is_string()) return Error(ptr + "/" + key, "expected a string");
    out = j->get<std::string>();
  }
  void Bool(const json& obj, const std::string& ptr, const char* key, bool& out) {
    const json* j = Member(obj, ptr, key);
    if (!j) return;
    if (!j->is_boolean()) return Error(ptr + "/" + key, "expected true or false");
    out = j->get<bool>();
  }
  // A finite number >= lo.
  bool NumberAt(const json& j, const std::string& where, double& out, double lo = -INFINITY) {
    if (!j.is_number()) {
      Error(where, "expected a number");
      return false;
    }
    const double v = j.get<double>();
    if (!std::isfinite(v) || v < lo) {
      Error(where, "number " + j.dump() + " must be finite" +
                       (std::isfinite(lo) ? " and >= " + json(lo).dump() : std::string()));
      return false;
    }
    out = v;
    return true;
  }
  void Number(const json& obj, const std::string& ptr, const char* key, double& out,
              double lo = -INFINITY) {
    if (const json* j = Member(obj, ptr, key)) NumberAt(*j, ptr + "/" + key, out, lo);
  }
  bool IntAt(const json& j, const std::string& where, std::int64_t& out, std::int64_t lo,
             std::int64_t hi) {
    if (!j.is_number_integer() || (j.is_number_unsigned() && j.get<std::uint64_t>() >
                                                                 static_cast<std::uint64_t>(hi))) {
      Error(where, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                       "]");
      return false;
    }
    const std::int64_t v = j.get<std::int64_t>();
    if (v < lo || v > hi) {
      Error(where, "integer " + std::to_string(v) + " outside [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "]");
      return false;
    }
    out = v;
    return true;
  }
  void Int(const json& obj, const std::string& ptr, const char* key, std::int64_t& out,
           std::int64_t lo, std::int64_t hi) {
    if (const json* j = Member(obj, ptr, key)) IntAt(*j, ptr + "/" + key, out, lo, hi);
  }
  void UInt(const json& obj, const std::string& ptr, const char* key, std::uint64_t& out) {
    const json* j = Member(obj, ptr, key);
    if (!j) return;
    if (!j->is_number_unsigned()) return Error(ptr + "/" + key, "expected an integer >= 0");
    out = j->get<std::uint64_t>();
  }
  // null or an integer in [lo, hi].
  bool OptInt(const json& obj, const std::string& ptr, const char* key,
              std::optional<std::int64_t>& out, std::int64_t lo, std::int64_t hi) {
    const json* j = Member(obj, ptr, key);
    if (!j) return false;
    if (j->is_null()) {
      out.reset();
      return true;
    }
    std::int64_t v = 0;
    if (!IntAt(*j, ptr + "/" + key, v, lo, hi)) return false;
    out = v;
    return true;
  }
  // An array of exactly `n` finite numbers.
  template <typename Vec>
  void Numbers(const json& obj, const std::string& ptr, const char* key, int n, Vec& out) {
    const json* j = Member(obj, ptr, key);
    const std::string where = ptr + "/" + key;
    if (!Array(j, where)) return;
    if (static_cast<int>(j->size()) != n) {
      return Error(where, "expected " + std::to_string(n) + " numbers, got " +
                              std::to_string(j->size()));
    }
    for (int i = 0; i < n; ++i) NumberAt((*j)[i], where + "/" + std::to_string(i), out[i]);
  }
  template <typename Enum>
  void EnumValue(const json& obj, const std::string& ptr, const char* key, Enum last,
                 Enum& out) {
    std::string s;
    const std::size_t before = problems.size();
    String(obj, ptr, key, s);
    if (problems.size() != before) return;
    std::string allowed;
    for (int i = 0; i <= static_cast<int>(last); ++i) {
      const Enum e = static_cast<Enum>(i);
      if (ToString(e) == s) {
        out = e;
        return;
      }
      allowed += (i ? ", " : "") + std::string(ToString(e));
    }
    Error(ptr + "/" + key, "unknown value \"" + s + "\" (one of " + allowed + ")");
  }
};


}  // namespace rebarcell::formats::internal
