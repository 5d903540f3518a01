#include "core/formats/cage_json.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <stdexcept>
#include <utility>

#include <nlohmann/json.hpp>

#include "core/geometry/polyline.h"
#include "core/model/crossings.h"

namespace rebarcell::formats {
namespace {

using Json = nlohmann::ordered_json;
using geometry::RigidTransform;

constexpr std::string_view kFormatName = "rebarcell-cage";
constexpr int kFormatVersion = 1;
// Tolerance on |q| for a quaternion to count as unit (same as geometry::FromQuaternionWxyz).
constexpr double kUnitQuaternionTolerance = 1e-6;
// Any length beyond this is a unit or export error (BIM site coordinates stay below 1e7 m).
constexpr double kMaxAbsLengthM = 1e8;
// Nominal diameters outside [kMinPlausible, kMaxPlausible] are almost surely a unit mix-up.
constexpr double kMaxDiameterM = 0.1;
constexpr double kMinPlausibleDiameterM = 0.004;
// Two points closer than this count as one (as in geometry::SampleCenterline).
constexpr double kSamePointM = 1e-9;

// ---------------------------------------------------------------------------------------------
// Small helpers

std::string EscapeToken(std::string_view key) {  // RFC 6901: ~ -> ~0, / -> ~1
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

std::string Ptr(const std::string& parent, std::string_view key) {
  return parent + "/" + EscapeToken(key);
}
std::string Ptr(const std::string& parent, std::size_t index) {
  return parent + "/" + std::to_string(index);
}

std::string FormatNumber(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

// A length in the file's unit, for messages ("12 mm").
std::string FormatLength(double metres, LengthUnit unit) {
  if (unit == LengthUnit::kMillimetre) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g mm", metres * 1000.0);
    return buf;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g m", metres);
  return buf;
}

std::string_view Suffix(LengthUnit u) { return u == LengthUnit::kMillimetre ? "_mm" : "_m"; }
std::string_view Suffix(AngleUnit u) { return u == AngleUnit::kDegree ? "_deg" : "_rad"; }
double ToSi(LengthUnit u, double v) { return u == LengthUnit::kMillimetre ? v / 1000.0 : v; }
double ToSi(AngleUnit u, double v) {
  return u == AngleUnit::kDegree ? v * (std::numbers::pi / 180.0) : v;
}

// ---------------------------------------------------------------------------------------------
// Parsing with positions: a SAX handler that builds the DOM through nlohmann's own DOM builder,
// tracks the JSON pointer of the current value (to report duplicate keys, which nlohmann would
// silently merge) and keeps the byte position of a syntax error.

class PositionSax {
 public:
  using number_integer_t = Json::number_integer_t;
  using number_unsigned_t = Json::number_unsigned_t;
  using number_float_t = Json::number_float_t;
  using string_t = Json::string_t;
  using binary_t = Json::binary_t;

  explicit PositionSax(Json& root) : dom_(root, false) {}

  bool null() { return Value() && dom_.null(); }
  bool boolean(bool v) { return Value() && dom_.boolean(v); }
  bool number_integer(number_integer_t v) { return Value() && dom_.number_integer(v); }
  bool number_unsigned(number_unsigned_t v) { return Value() && dom_.number_unsigned(v); }
  bool number_float(number_float_t v, const string_t& s) {
    return Value() && dom_.number_float(v, s);
  }
  bool string(string_t& v) { return Value() && dom_.string(v); }
  bool binary(binary_t& v) { return Value() && dom_.binary(v); }
  bool start_object(std::size_t n) {
    Value();
    stack_.push_back(Frame{true, {}, 0, {}});
    return dom_.start_object(n);
  }
  bool key(string_t& k) {
    Frame& f = stack_.back();
    f.key = k;
    if (!f.keys.insert(k).second) {
      duplicate_keys.push_back(CurrentPointer());
    }
    return dom_.key(k);
  }
  bool end_object() {
    stack_.pop_back();
    return dom_.end_object();
  }
  bool start_array(std::size_t n) {
    Value();
    stack_.push_back(Frame{false, {}, 0, {}});
    return dom_.start_array(n);
  }
  bool end_array() {
    stack_.pop_back();
    return dom_.end_array();
  }
  bool parse_error(std::size_t position, const std::string& last_token,
                   const nlohmann::detail::exception& ex) {
    failed = true;
    error_position = position;
    error_token = last_token;
    error_message = ex.what();
    return false;
  }

  bool failed = false;
  std::size_t error_position = 0;
  std::string error_token;
  std::string error_message;
  std::vector<std::string> duplicate_keys;

 private:
  struct Frame {
    bool object;
    std::string key;
    std::size_t next_index;
    std::set<std::string> keys;
  };
  // Called before each value: advances the array index of the enclosing array.
  bool Value() {
    if (!stack_.empty() && !stack_.back().object) ++stack_.back().next_index;
    return true;
  }
  std::string CurrentPointer() const {
    std::string p;
    for (const Frame& f : stack_) {
      if (f.object) {
        p = Ptr(p, f.key);
      } else if (f.next_index > 0) {
        p = Ptr(p, f.next_index - 1);
      }
    }
    return p;
  }

  nlohmann::detail::json_sax_dom_parser<Json> dom_;
  std::vector<Frame> stack_;
};

// "line L, column C" (1-based) of byte offset `pos` in `text`.
std::pair<std::size_t, std::size_t> LineColumn(std::string_view text, std::size_t pos) {
  pos = std::min(pos, text.size());
  std::size_t line = 1, col = 1;
  for (std::size_t i = 0; i < pos; ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return {line, col};
}

// The human part of an nlohmann message, without "[json.exception...] " and "parse error at
// line 1, column 2: ".
std::string CleanParseMessage(std::string m) {
  if (m.rfind("[json.exception.", 0) == 0) {
    const auto close = m.find("] ");
    if (close != std::string::npos) m = m.substr(close + 2);
  }
  if (m.rfind("parse error", 0) == 0) {
    const auto colon = m.find(": ");
    if (colon != std::string::npos) m = m.substr(colon + 2);
  }
  return m;
}

// ---------------------------------------------------------------------------------------------
// The reader

struct BarInfo {
  std::size_t index;       // in the file's "bars" array
  std::string label;       // mark, or "#id"
  bool geometry_ok = false;
};

class Reader {
 public:
  Reader(const CageReadOptions& options, std::vector<Problem>& problems)
      : options_(options), problems_(problems) {}

  std::optional<model::Cage> Read(const Json& root);

 private:
  void Error(std::string where, std::string message) {
    problems_.push_back({Severity::kError, std::move(where), std::move(message)});
  }
  void Warn(std::string where, std::string message) {
    problems_.push_back({Severity::kWarning, std::move(where), std::move(message)});
  }

  // Warns about every key of `obj` that is not in `known` (typos would otherwise go unseen).
  // Unit-suffixed names are listed by their base ("diameter") and accepted with any unit suffix.
  void CheckKnownKeys(const Json& obj, const std::string& ptr,
                      std::initializer_list<std::string_view> plain,
                      std::initializer_list<std::string_view> lengths = {},
                      std::initializer_list<std::string_view> angles = {});

  bool ExpectType(const Json& v, const std::string& ptr, bool ok, std::string_view expected) {
    if (ok) return true;
    Error(ptr, "expected " + std::string(expected) + ", got " + std::string(v.type_name()));
    return false;
  }
  const Json* Field(const Json& obj, std::string_view key) const {
    const auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  std::optional<double> Number(const Json& v, const std::string& ptr);
  std::optional<std::string> String(const Json& obj, const std::string& ptr, std::string_view key,
                                    bool required);
  std::optional<std::int64_t> Id(const Json& v, const std::string& ptr);
  std::optional<std::int64_t> IdField(const Json& obj, const std::string& ptr,
                                      std::string_view key);
  std::optional<model::RobotIndex> Robot(const Json& obj, const std::string& ptr,
                                         std::string_view key, std::string_view role);

  // Finds base + "_mm" or base + "_m" (or the angle suffixes). Reports both present, a suffix
  // that disagrees with the declared unit, and (when required) a missing field. Returns the key
  // found, its unit, and its value.
  struct LengthField {
    const Json* value;
    std::string ptr;
    LengthUnit unit;
  };
  std::optional<LengthField> FindLength(const Json& obj, const std::string& ptr,
                                        std::string_view base, bool required);
  struct AngleField {
    const Json* value;
    std::string ptr;
    AngleUnit unit;
  };
  std::optional<AngleField> FindAngle(const Json& obj, const std::string& ptr,
                                      std::string_view base, bool required);
  std::optional<double> LengthValue(const LengthField& f);
  std::optional<double> Length(const Json& obj, const std::string& ptr, std::string_view base,
                               bool required) {
    const auto f = FindLength(obj, ptr, base, required);
    return f ? LengthValue(*f) : std::nullopt;
  }
  std::optional<Eigen::Vector3d> LengthVec3(const Json& v, const std::string& ptr,
                                            LengthUnit unit);
  std::optional<Eigen::Vector3d> LengthVec3Field(const Json& obj, const std::string& ptr,
                                                 std::string_view base, bool required);

  std::optional<RigidTransform> Pose(const Json& v, const std::string& ptr);
  std::optional<RigidTransform> PoseField(const Json& obj, const std::string& ptr,
                                          std::string_view key, bool required);

  void ReadUnits(const Json& root);
  std::optional<model::Rebar> ReadBar(const Json& v, const std::string& ptr, BarInfo& info);
  bool ReadCenterline(const Json& obj, const std::string& ptr, double diameter_m,
                      bool diameter_ok, geometry::BentPolyline& line);
  std::optional<model::Support> ReadSupport(const Json& v, const std::string& ptr);
  std::optional<model::SupplementaryData> ReadSupplementary(const Json& v, const std::string& ptr);
  void CheckOverlaps(const model::Cage& cage);

  std::string BarName(model::RebarId id) const {
    const auto it = bars_.find(id.value());
    const std::string l = it == bars_.end() ? "" : it->second.label;
    const std::string hash = "#" + std::to_string(id.value());
    return l.empty() || l == hash ? "bar " + hash : "bar " + l + " (id " +
                                                        std::to_string(id.value()) + ")";
  }
  // Looks up a bar id referenced from supplementary data; reports it when unknown.
  bool KnownBar(std::int64_t id, const std::string& ptr, std::string_view what) {
    if (bars_.count(id)) return true;
    Error(ptr, std::string(what) + " names bar id " + std::to_string(id) +
                   ", but there is no bar with that id");
    return false;
  }

  const CageReadOptions& options_;
  std::vector<Problem>& problems_;
  std::optional<LengthUnit> length_unit_;
  std::optional<AngleUnit> angle_unit_;
  std::map<std::int64_t, BarInfo> bars_;  // by id, first occurrence
};

void Reader::CheckKnownKeys(const Json& obj, const std::string& ptr,
                            std::initializer_list<std::string_view> plain,
                            std::initializer_list<std::string_view> lengths,
                            std::initializer_list<std::string_view> angles) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    const std::string& k = it.key();
    bool known = std::find(plain.begin(), plain.end(), k) != plain.end();
    for (std::string_view base : lengths) {
      for (LengthUnit u : {LengthUnit::kMillimetre, LengthUnit::kMetre}) {
        if (k == std::string(base) + std::string(Suffix(u))) known = true;
      }
    }
    for (std::string_view base : angles) {
      for (AngleUnit u : {AngleUnit::kDegree, AngleUnit::kRadian}) {
        if (k == std::string(base) + std::string(Suffix(u))) known = true;
      }
    }
    if (!known) Warn(Ptr(ptr, k), "unknown field '" + k + "' is ignored");
  }
}

std::optional<double> Reader::Number(const Json& v, const std::string& ptr) {
  if (!ExpectType(v, ptr, v.is_number(), "a number")) return std::nullopt;
  const double d = v.get<double>();
  if (!std::isfinite(d)) {  // the parser rejects these; kept for documents built in memory
    Error(ptr, "number is not finite");
    return std::nullopt;
  }
  return d;
}

std::optional<std::string> Reader::String(const Json& obj, const std::string& ptr,
                                          std::string_view key, bool required) {
  const Json* v = Field(obj, key);
  const std::string p = Ptr(ptr, key);
  if (!v) {
    if (required) Error(p, "missing required field '" + std::string(key) + "'");
    return std::nullopt;
  }
  if (!ExpectType(*v, p, v->is_string(), "a string")) return std::nullopt;
  return v->get<std::string>();
}

std::optional<std::int64_t> Reader::Id(const Json& v, const std::string& ptr) {
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
      Error(ptr, "id " + std::to_string(u) + " is too large (at most 2^63 - 1)");
      return std::nullopt;
    }
    return static_cast<std::int64_t>(u);
  }
  if (v.is_number_integer()) {
    Error(ptr, "id must not be negative, got " + std::to_string(v.get<std::int64_t>()));
    return std::nullopt;
  }
  ExpectType(v, ptr, false, "a non-negative integer id");
  return std::nullopt;
}

std::optional<std::int64_t> Reader::IdField(const Json& obj, const std::string& ptr,
                                            std::string_view key) {
  const Json* v = Field(obj, key);
  const std::string p = Ptr(ptr, key);
  if (!v) {
    Error(p, "missing required field '" + std::string(key) + "'");
    return std::nullopt;
  }
  return Id(*v, p);
}

std::optional<model::RobotIndex> Reader::Robot(const Json& obj, const std::string& ptr,
                                               std::string_view key, std::string_view role) {
  const Json* v = Field(obj, key);
  const std::string p = Ptr(ptr, key);
  if (!v) {
    Error(p, "missing required field '" + std::string(key) + "'");
    return std::nullopt;
  }
  if (!ExpectType(*v, p, v->is_number_integer(), "a robot number 1, 2 or 3")) return std::nullopt;
  const auto r = v->get<std::int64_t>();
  if (r < 1 || r > 3) {
    Error(p, "robot " + std::to_string(r) + " does not exist: robots are numbered 1, 2, 3");
    return std::nullopt;
  }
  if (r == 2) {
    Warn(p, std::string(role) + " by robot 2, which carries the tying tool in the default cell " +
                "(robots 1 and 3 grip and place)");
  }
  return static_cast<model::RobotIndex>(r - 1);  // 1-based in files, 0-based in C++
}

std::optional<Reader::LengthField> Reader::FindLength(const Json& obj, const std::string& ptr,
                                                      std::string_view base, bool required) {
  std::optional<LengthField> found;
  for (LengthUnit u : {LengthUnit::kMillimetre, LengthUnit::kMetre}) {
    const std::string key = std::string(base) + std::string(Suffix(u));
    const Json* v = Field(obj, key);
    if (!v) continue;
    if (found) {
      Error(Ptr(ptr, key), "both '" + std::string(base) + "_mm' and '" + std::string(base) +
                               "_m' are given; give one, in the unit of \"units\".length");
      return std::nullopt;
    }
    found = LengthField{v, Ptr(ptr, key), u};
  }
  if (!found) {
    if (required) {
      const std::string want = std::string(base) +
                               std::string(Suffix(length_unit_.value_or(LengthUnit::kMillimetre)));
      Error(Ptr(ptr, want), "missing required field '" + want + "'");
    }
    return std::nullopt;
  }
  if (length_unit_ && found->unit != *length_unit_) {
    Error(found->ptr, "field is in " + std::string(ToString(found->unit)) +
                          " but the file declares \"units\": {\"length\": \"" +
                          std::string(ToString(*length_unit_)) + "\"}; name it '" +
                          std::string(base) + std::string(Suffix(*length_unit_)) + "'");
    return std::nullopt;
  }
  return found;
}

std::optional<Reader::AngleField> Reader::FindAngle(const Json& obj, const std::string& ptr,
                                                    std::string_view base, bool required) {
  std::optional<AngleField> found;
  for (AngleUnit u : {AngleUnit::kDegree, AngleUnit::kRadian}) {
    const std::string key = std::string(base) + std::string(Suffix(u));
    const Json* v = Field(obj, key);
    if (!v) continue;
    if (found) {
      Error(Ptr(ptr, key), "both '" + std::string(base) + "_deg' and '" + std::string(base) +
                               "_rad' are given; give one, in the unit of \"units\".angle");
      return std::nullopt;
    }
    found = AngleField{v, Ptr(ptr, key), u};
  }
  if (!found) {
    if (required) {
      const std::string want =
          std::string(base) + std::string(Suffix(angle_unit_.value_or(AngleUnit::kDegree)));
      Error(Ptr(ptr, want), "missing required field '" + want + "'");
    }
    return std::nullopt;
  }
  if (angle_unit_ && found->unit != *angle_unit_) {
    Error(found->ptr, "field is in " + std::string(ToString(found->unit)) +
                          " but the file declares \"units\": {\"angle\": \"" +
                          std::string(ToString(*angle_unit_)) + "\"}; name it '" +
                          std::string(base) + std::string(Suffix(*angle_unit_)) + "'");
    return std::nullopt;
  }
  return found;
}

std::optional<double> Reader::LengthValue(const LengthField& f) {
  const auto v = Number(*f.value, f.ptr);
  if (!v) return std::nullopt;
  const double si = ToSi(f.unit, *v);
  if (!(std::abs(si) <= kMaxAbsLengthM)) {
    Error(f.ptr, "length " + FormatNumber(*v) + " " + std::string(ToString(f.unit)) +
                     " is out of range (more than 1e8 m from zero)");
    return std::nullopt;
  }
  return si;
}

std::optional<Eigen::Vector3d> Reader::LengthVec3(const Json& v, const std::string& ptr,
                                                  LengthUnit unit) {
  if (!ExpectType(v, ptr, v.is_array() && v.size() == 3, "an array of 3 numbers [x, y, z]")) {
    return std::nullopt;
  }
  Eigen::Vector3d p;
  bool ok = true;
  for (std::size_t i = 0; i < 3; ++i) {
    const auto c = LengthValue(LengthField{&v[i], Ptr(ptr, i), unit});
    if (c) {
      p[static_cast<Eigen::Index>(i)] = *c;
    } else {
      ok = false;
    }
  }
  return ok ? std::optional<Eigen::Vector3d>(p) : std::nullopt;
}

std::optional<Eigen::Vector3d> Reader::LengthVec3Field(const Json& obj, const std::string& ptr,
                                                       std::string_view base, bool required) {
  const auto f = FindLength(obj, ptr, base, required);
  if (!f) return std::nullopt;
  return LengthVec3(*f->value, f->ptr, f->unit);
}

std::optional<RigidTransform> Reader::Pose(const Json& v, const std::string& ptr) {
  if (!ExpectType(v, ptr, v.is_object(), "a pose object {\"xyz_<unit>\": [...], \"quat_wxyz\": "
                                         "[...]} or with \"rxyz_<unit>\"")) {
    return std::nullopt;
  }
  CheckKnownKeys(v, ptr, {"quat_wxyz"}, {"xyz"}, {"rxyz"});
  const auto p = LengthVec3Field(v, ptr, "xyz", true);
  const Json* q = Field(v, "quat_wxyz");
  const auto angles = FindAngle(v, ptr, "rxyz", false);
  bool ok = p.has_value();
  std::optional<RigidTransform> X;
  if (q && angles) {
    Error(ptr, "give the rotation either as \"quat_wxyz\" or as \"rxyz_" +
                   std::string(ToString(angles->unit)) + "\", not both");
    return std::nullopt;
  }
  if (q) {
    const std::string qp = Ptr(ptr, "quat_wxyz");
    if (!ExpectType(*q, qp, q->is_array() && q->size() == 4,
                    "an array of 4 numbers [w, x, y, z]")) {
      return std::nullopt;
    }
    Eigen::Vector4d wxyz;
    for (std::size_t i = 0; i < 4; ++i) {
      const auto c = Number((*q)[i], Ptr(qp, i));
      if (!c) return std::nullopt;
      wxyz[static_cast<Eigen::Index>(i)] = *c;
    }
    const double n = wxyz.norm();
    if (!(std::abs(n - 1.0) <= kUnitQuaternionTolerance)) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "not a unit quaternion: |q| = %.9g (must be 1 within 1e-6)",
                    n);
      Error(qp, buf);
      return std::nullopt;
    }
    if (!ok) return std::nullopt;
    return RigidTransform::FromQuaternionWxyz(wxyz, *p);
  }
  if (angles) {
    if (!ExpectType(*angles->value, angles->ptr,
                    angles->value->is_array() && angles->value->size() == 3,
                    "an array of 3 angles [rx, ry, rz]")) {
      return std::nullopt;
    }
    Eigen::Vector3d a;
    for (std::size_t i = 0; i < 3; ++i) {
      const auto c = Number((*angles->value)[i], Ptr(angles->ptr, i));
      if (!c) return std::nullopt;
      a[static_cast<Eigen::Index>(i)] = ToSi(angles->unit, *c);
    }
    if (!ok) return std::nullopt;
    // Seed paper eq. (4): R = Rx(rx) Ry(ry) Rz(rz), about the fixed axes.
    return RigidTransform::FromFixedAxisAngles(a[0], a[1], a[2], *p);
  }
  if (!ok) return std::nullopt;
  return RigidTransform(*p);
}

std::optional<RigidTransform> Reader::PoseField(const Json& obj, const std::string& ptr,
                                                std::string_view key, bool required) {
  const Json* v = Field(obj, key);
  if (!v) {
    if (required) Error(Ptr(ptr, key), "missing required field '" + std::string(key) + "'");
    return std::nullopt;
  }
  return Pose(*v, Ptr(ptr, key));
}

void Reader::ReadUnits(const Json& root) {
  const Json* units = Field(root, "units");
  if (!units) {
    Error("/units", "missing required field 'units': declare {\"length\": \"mm\" or \"m\", "
                    "\"angle\": \"deg\" or \"rad\"}");
    return;
  }
  if (!ExpectType(*units, "/units", units->is_object(), "an object")) return;
  CheckKnownKeys(*units, "/units", {"length", "angle"});
  if (const auto l = String(*units, "/units", "length", true)) {
    if (*l == "mm") {
      length_unit_ = LengthUnit::kMillimetre;
    } else if (*l == "m") {
      length_unit_ = LengthUnit::kMetre;
    } else {
      Error("/units/length", "unknown length unit '" + *l + "': use \"mm\" or \"m\"");
    }
  }
  if (const auto a = String(*units, "/units", "angle", true)) {
    if (*a == "deg") {
      angle_unit_ = AngleUnit::kDegree;
    } else if (*a == "rad") {
      angle_unit_ = AngleUnit::kRadian;
    } else {
      Error("/units/angle", "unknown angle unit '" + *a + "': use \"deg\" or \"rad\"");
    }
  }
}

bool Reader::ReadCenterline(const Json& obj, const std::string& ptr, double diameter_m,
                            bool diameter_ok, geometry::BentPolyline& line) {
  if (!ExpectType(obj, ptr, obj.is_object(),
                  "an object {\"points_<unit>\": [...], \"bend_radii_<unit>\": [...]}")) {
    return false;
  }
  CheckKnownKeys(obj, ptr, {}, {"points", "bend_radii"});
  const auto pf = FindLength(obj, ptr, "points", true);
  const auto rf = FindLength(obj, ptr, "bend_radii", false);
  bool ok = pf.has_value();
  if (pf) {
    if (!ExpectType(*pf->value, pf->ptr, pf->value->is_array(), "an array of points [x, y, z]")) {
      return false;
    }
    for (std::size_t i = 0; i < pf->value->size(); ++i) {
      const auto p = LengthVec3((*pf->value)[i], Ptr(pf->ptr, i), pf->unit);
      if (p) {
        line.vertices.push_back(*p);
      } else {
        ok = false;
      }
    }
    if (ok) {
      std::size_t distinct = line.vertices.empty() ? 0 : 1;
      for (std::size_t i = 1; i < line.vertices.size(); ++i) {
        if ((line.vertices[i] - line.vertices[i - 1]).norm() >= kSamePointM) ++distinct;
      }
      if (distinct < 2) {
        Error(pf->ptr, line.vertices.empty()
                           ? "empty centreline: a bar needs at least 2 distinct points"
                           : "degenerate centreline: " + std::to_string(line.vertices.size()) +
                                 " point(s) but fewer than 2 distinct ones (zero length)");
        ok = false;
      }
    }
  }
  const std::size_t n = pf && pf->value->is_array() ? pf->value->size() : 0;
  line.bend_radius_m.assign(line.vertices.size(), 0.0);
  if (rf) {
    if (!ExpectType(*rf->value, rf->ptr, rf->value->is_array(), "an array of radii")) return false;
    if (pf && rf->value->size() != n) {
      Error(rf->ptr, "has " + std::to_string(rf->value->size()) + " entries but there are " +
                         std::to_string(n) + " points: give one radius per point (0 at the ends)");
      return false;
    }
    for (std::size_t i = 0; i < rf->value->size(); ++i) {
      const std::string rp = Ptr(rf->ptr, i);
      const auto r = LengthValue(LengthField{&(*rf->value)[i], rp, rf->unit});
      if (!r) {
        ok = false;
        continue;
      }
      if (*r < 0.0) {
        Error(rp, "bend radius must not be negative");
        ok = false;
        continue;
      }
      if (i < line.bend_radius_m.size()) line.bend_radius_m[i] = *r;
    }
  }
  if (!ok) return false;
  // Bends: mandrel minimum (warning) per inner vertex with a real turn, then fit (error).
  const double r_min = diameter_ok ? model::MinCenterlineBendRadiusM(diameter_m) : 0.0;
  for (std::size_t i = 1; i + 1 < line.vertices.size(); ++i) {
    const double r = line.bend_radius_m[i];
    if (r <= 0.0 || !diameter_ok) continue;
    if ((line.vertices[i] - line.vertices[i - 1]).norm() < kSamePointM ||
        (line.vertices[i + 1] - line.vertices[i]).norm() < kSamePointM) {
      continue;
    }
    if (geometry::TurnAngle(line, i) < 1e-9) continue;
    if (r < r_min * (1.0 - 1e-9)) {
      const LengthUnit u = rf->unit;
      const bool small = diameter_m <= 0.016 + 1e-12;
      Warn(Ptr(rf->ptr, i), "bend radius " + FormatLength(r, u) + " is below the mandrel minimum " +
                                FormatLength(r_min, u) + " (centreline radius for a " +
                                (small ? "4" : "7") + "φ mandrel, φ = " +
                                FormatLength(diameter_m, u) + ", EN 1992-1-1 Table 8.1N)");
    }
  }
  if (!geometry::BendRadiusFits(line)) {
    Error(rf ? rf->ptr : pf->ptr,
          "the bends do not fit on their legs: a bend's tangent length r·tan(θ/2) is longer than "
          "the straight leg available to it (half a leg between two bends); use smaller radii or "
          "longer legs");
    return false;
  }
  return true;
}

std::optional<model::Rebar> Reader::ReadBar(const Json& v, const std::string& ptr,
                                            BarInfo& info) {
  if (!ExpectType(v, ptr, v.is_object(), "a bar object")) return std::nullopt;
  CheckKnownKeys(v, ptr, {"id", "mark", "group", "shape", "grade", "centerline", "X_CageRebar"},
                 {"diameter"});
  model::Rebar bar;
  bool ok = true;
  const auto id = IdField(v, ptr, "id");
  if (id) {
    bar.id = model::RebarId(*id);
  } else {
    ok = false;
  }
  if (const auto m = String(v, ptr, "mark", false)) bar.mark = *m;
  if (const auto g = String(v, ptr, "group", false)) bar.group = *g;
  if (const auto g = String(v, ptr, "grade", false)) bar.grade = *g;
  info.label = bar.mark.empty() && id ? "#" + std::to_string(*id) : bar.mark;
  if (const auto s = String(v, ptr, "shape", true)) {
    if (const auto k = model::ShapeKindFromString(*s)) {
      bar.shape = *k;
    } else {
      Error(Ptr(ptr, "shape"), "unknown shape kind '" + *s +
                                   "': use straight, L, U, closed_link, hoop, helix or polyline");
      ok = false;
    }
  } else {
    ok = false;
  }
  bool diameter_ok = false;
  if (const auto f = FindLength(v, ptr, "diameter", true)) {
    if (const auto d = LengthValue(*f)) {
      if (*d <= 0.0) {
        Error(f->ptr, "diameter must be positive, got " + f->value->dump() + " " +
                          std::string(ToString(f->unit)));
      } else if (*d > kMaxDiameterM) {
        Error(f->ptr, "diameter " + FormatLength(*d, f->unit) +
                          " is more than 100 mm: no rebar is that thick; check \"units\"");
      } else {
        if (*d < kMinPlausibleDiameterM) {
          Warn(f->ptr, "diameter " + FormatLength(*d, f->unit) +
                           " is less than 4 mm, unusually thin for rebar; check \"units\"");
        }
        bar.diameter_m = *d;
        diameter_ok = true;
      }
    }
  }
  ok = ok && diameter_ok;
  const Json* cl = Field(v, "centerline");
  bool geometry_ok = false;
  if (!cl) {
    Error(Ptr(ptr, "centerline"), "missing required field 'centerline'");
  } else {
    geometry_ok =
        ReadCenterline(*cl, Ptr(ptr, "centerline"), bar.diameter_m, diameter_ok,
                       bar.centerline_Rebar);
  }
  ok = ok && geometry_ok;
  if (Field(v, "X_CageRebar")) {
    const auto X = PoseField(v, ptr, "X_CageRebar", false);
    if (X) {
      bar.X_CageRebar = *X;
    } else {
      ok = false;
    }
  }
  info.geometry_ok = ok;
  if (!ok) return std::nullopt;
  return bar;
}

std::optional<model::Support> Reader::ReadSupport(const Json& v, const std::string& ptr) {
  if (!ExpectType(v, ptr, v.is_object(), "a support object")) return std::nullopt;
  CheckKnownKeys(v, ptr, {"name", "X_CageSupport"}, {"size"});
  model::Support s;
  bool ok = true;
  if (const auto n = String(v, ptr, "name", false)) s.name = *n;
  if (const auto X = PoseField(v, ptr, "X_CageSupport", true)) {
    s.X_CageSupport = *X;
  } else {
    ok = false;
  }
  if (const auto f = FindLength(v, ptr, "size", true)) {
    if (const auto size = LengthVec3(*f->value, f->ptr, f->unit)) {
      if ((size->array() < 0.0).any()) {
        Error(f->ptr, "a support's size must not be negative");
        ok = false;
      }
      s.size_m = *size;
    } else {
      ok = false;
    }
  } else {
    ok = false;
  }
  if (!ok) return std::nullopt;
  return s;
}

std::optional<model::SupplementaryData> Reader::ReadSupplementary(const Json& v,
                                                                  const std::string& ptr) {
  if (!ExpectType(v, ptr, v.is_object(), "an object")) return std::nullopt;
  CheckKnownKeys(v, ptr, {"installation_order", "grips", "ties", "tie_instructions"});
  model::SupplementaryData sup;
  bool ok = true;
  auto array_field = [&](std::string_view key) -> const Json* {
    const Json* a = Field(v, key);
    if (!a) return nullptr;
    if (!ExpectType(*a, Ptr(ptr, key), a->is_array(), "an array")) {
      ok = false;
      return nullptr;
    }
    return a;
  };

  // Installation order: every bar exactly once (an empty or absent order means none is given).
  if (const Json* order = array_field("installation_order"); order && !order->empty()) {
    const std::string op = Ptr(ptr, "installation_order");
    std::map<std::int64_t, std::size_t> seen;
    for (std::size_t i = 0; i < order->size(); ++i) {
      const std::string p = Ptr(op, i);
      const auto id = Id((*order)[i], p);
      if (!id) {
        ok = false;
        continue;
      }
      if (!KnownBar(*id, p, "the installation order")) {
        ok = false;
        continue;
      }
      const auto [it, inserted] = seen.emplace(*id, i);
      if (!inserted) {
        Error(p, BarName(model::RebarId(*id)) +
                     " appears twice in the installation order (also at " + Ptr(op, it->second) +
                     ")");
        ok = false;
        continue;
      }
      sup.installation_order.push_back(model::RebarId(*id));
    }
    std::vector<std::string> missing;
    for (const auto& [id, info] : bars_) {
      if (!seen.count(id)) missing.push_back(BarName(model::RebarId(id)));
    }
    if (!missing.empty()) {
      std::string list;
      for (std::size_t i = 0; i < missing.size() && i < 10; ++i) {
        list += (i ? ", " : "") + missing[i];
      }
      if (missing.size() > 10) list += ", and " + std::to_string(missing.size() - 10) + " more";
      Error(op, "the installation order misses " + std::to_string(missing.size()) + " bar(s): " +
                    list);
      ok = false;
    }
  }

  // Grips: one per (bar, robot).
  if (const Json* grips = array_field("grips")) {
    const std::string gp = Ptr(ptr, "grips");
    std::map<std::pair<std::int64_t, int>, std::size_t> seen;
    for (std::size_t i = 0; i < grips->size(); ++i) {
      const std::string p = Ptr(gp, i);
      const Json& g = (*grips)[i];
      if (!ExpectType(g, p, g.is_object(), "a grip object")) {
        ok = false;
        continue;
      }
      CheckKnownKeys(g, p, {"bar", "robot", "X_RebarGrip"});
      const auto bar = IdField(g, p, "bar");
      const auto robot = Robot(g, p, "robot", "a grip");
      const auto X = PoseField(g, p, "X_RebarGrip", true);
      if (!bar || !robot || !X) {
        ok = false;
        continue;
      }
      if (!KnownBar(*bar, Ptr(p, "bar"), "this grip")) {
        ok = false;
        continue;
      }
      const auto [it, inserted] = seen.emplace(std::make_pair(*bar, *robot), i);
      if (!inserted) {
        Error(p, "robot " + std::to_string(*robot + 1) + " grips " + BarName(model::RebarId(*bar)) +
                     " twice (also at " + Ptr(gp, it->second) + ")");
        ok = false;
        continue;
      }
      sup.grips.push_back({model::RebarId(*bar), *robot, *X});
    }
  }

  // Ties: unique ids, two different existing bars.
  std::map<std::int64_t, std::size_t> tie_index;  // tie id -> index in sup.ties
  std::set<std::int64_t> tie_ids_in_file;         // including ties with other problems
  if (const Json* ties = array_field("ties")) {
    const std::string tp = Ptr(ptr, "ties");
    std::map<std::int64_t, std::size_t> seen;
    for (std::size_t i = 0; i < ties->size(); ++i) {
      const std::string p = Ptr(tp, i);
      const Json& t = (*ties)[i];
      if (!ExpectType(t, p, t.is_object(), "a tie object")) {
        ok = false;
        continue;
      }
      CheckKnownKeys(t, p, {"id", "bar_a", "bar_b", "X_CageTie"});
      const auto id = IdField(t, p, "id");
      const auto a = IdField(t, p, "bar_a");
      const auto b = IdField(t, p, "bar_b");
      const auto X = PoseField(t, p, "X_CageTie", true);
      bool tie_ok = id && a && b && X;
      if (id) {
        tie_ids_in_file.insert(*id);
        const auto [it, inserted] = seen.emplace(*id, i);
        if (!inserted) {
          Error(Ptr(p, "id"), "duplicate tie id " + std::to_string(*id) + " (also at " +
                                  Ptr(tp, it->second) + ")");
          tie_ok = false;
        }
      }
      if (a && !KnownBar(*a, Ptr(p, "bar_a"), "this tie")) tie_ok = false;
      if (b && !KnownBar(*b, Ptr(p, "bar_b"), "this tie")) tie_ok = false;
      if (a && b && *a == *b) {
        Error(Ptr(p, "bar_b"), "a tie joins two different bars; both are " +
                                   BarName(model::RebarId(*a)));
        tie_ok = false;
      }
      if (!tie_ok) {
        ok = false;
        continue;
      }
      tie_index[*id] = sup.ties.size();
      sup.ties.push_back({model::TieId(*id), model::RebarId(*a), model::RebarId(*b), *X});
    }
  }

  // Tie instructions: per bar, an order of existing ties, each tie in one instruction only;
  // releases name a tie of that order and a robot.
  if (const Json* instr = array_field("tie_instructions")) {
    const std::string ip = Ptr(ptr, "tie_instructions");
    std::map<std::int64_t, std::size_t> bar_seen;
    std::map<std::int64_t, std::string> tie_used;  // tie id -> pointer where it is ordered
    for (std::size_t i = 0; i < instr->size(); ++i) {
      const std::string p = Ptr(ip, i);
      const Json& in = (*instr)[i];
      if (!ExpectType(in, p, in.is_object(), "a tie instruction object")) {
        ok = false;
        continue;
      }
      CheckKnownKeys(in, p, {"bar", "tie_order", "releases"});
      model::TieInstruction ti;
      bool in_ok = true;
      const auto bar = IdField(in, p, "bar");
      if (!bar) {
        in_ok = false;
      } else if (!KnownBar(*bar, Ptr(p, "bar"), "this tie instruction")) {
        in_ok = false;
      } else {
        ti.bar = model::RebarId(*bar);
        const auto [it, inserted] = bar_seen.emplace(*bar, i);
        if (!inserted) {
          Error(Ptr(p, "bar"), BarName(ti.bar) + " has two tie instructions (also at " +
                                   Ptr(ip, it->second) + ")");
          in_ok = false;
        }
      }
      std::set<std::int64_t> in_order;
      const Json* order = Field(in, "tie_order");
      const std::string op = Ptr(p, "tie_order");
      if (!order) {
        Error(op, "missing required field 'tie_order'");
        in_ok = false;
      } else if (!ExpectType(*order, op, order->is_array(), "an array of tie ids")) {
        in_ok = false;
      } else {
        for (std::size_t k = 0; k < order->size(); ++k) {
          const std::string kp = Ptr(op, k);
          const auto t = Id((*order)[k], kp);
          if (!t) {
            in_ok = false;
            continue;
          }
          if (!tie_ids_in_file.count(*t)) {
            Error(kp, "names tie id " + std::to_string(*t) + ", but there is no tie with that id");
            in_ok = false;
            continue;
          }
          if (!in_order.insert(*t).second) {
            Error(kp, "tie " + std::to_string(*t) + " appears twice in this tie order");
            in_ok = false;
            continue;
          }
          const auto [it, inserted] = tie_used.emplace(*t, kp);
          if (!inserted) {
            Error(kp, "tie " + std::to_string(*t) + " is already made in another instruction (" +
                          it->second + ")");
            in_ok = false;
            continue;
          }
          if (bar && tie_index.count(*t)) {
            const model::TiePoint& tp = sup.ties[tie_index.at(*t)];
            if (tp.bar_a.value() != *bar && tp.bar_b.value() != *bar) {
              Warn(kp, "tie " + std::to_string(*t) + " joins " + BarName(tp.bar_a) + " and " +
                           BarName(tp.bar_b) + ", not " + BarName(model::RebarId(*bar)) +
                           " whose instruction lists it");
            }
          }
          ti.tie_order.push_back(model::TieId(*t));
        }
      }
      if (const Json* rel = Field(in, "releases")) {
        const std::string rp = Ptr(p, "releases");
        if (!ExpectType(*rel, rp, rel->is_array(), "an array of releases")) {
          in_ok = false;
        } else {
          for (std::size_t k = 0; k < rel->size(); ++k) {
            const std::string kp = Ptr(rp, k);
            const Json& r = (*rel)[k];
            if (!ExpectType(r, kp, r.is_object(), "a release object")) {
              in_ok = false;
              continue;
            }
            CheckKnownKeys(r, kp, {"before_tie", "robot"});
            const auto t = IdField(r, kp, "before_tie");
            const auto robot = Robot(r, kp, "robot", "a release");
            if (!t || !robot) {
              in_ok = false;
              continue;
            }
            if (!in_order.count(*t)) {
              Error(Ptr(kp, "before_tie"),
                    "names tie id " + std::to_string(*t) + ", which is not in this instruction's "
                    "tie_order");
              in_ok = false;
              continue;
            }
            ti.releases.push_back({model::TieId(*t), *robot});
          }
        }
      }
      if (!in_ok) {
        ok = false;
        continue;
      }
      sup.tie_instructions.push_back(std::move(ti));
    }
  }
  if (!ok) return std::nullopt;
  return sup;
}

void Reader::CheckOverlaps(const model::Cage& cage) {
  if (cage.bars.size() < 2) return;
  model::CrossingOptions co;
  co.gap_tolerance_m = 0.0;  // only contacts and overlaps matter here
  const std::vector<model::Crossing> crossings = model::FindCrossings(cage, co);
  // Worst overlap per pair of bars.
  std::map<std::pair<std::int64_t, std::int64_t>, const model::Crossing*> worst;
  for (const auto& c : crossings) {
    if (!(c.clearance_m < -options_.contact_tolerance_m)) continue;
    const auto key = std::make_pair(c.bar_a.value(), c.bar_b.value());
    auto [it, inserted] = worst.emplace(key, &c);
    if (!inserted && c.clearance_m < it->second->clearance_m) it->second = &c;
  }
  for (const auto& [key, c] : worst) {
    const std::size_t index = bars_.at(key.second).index;
    const LengthUnit u = length_unit_.value_or(LengthUnit::kMillimetre);
    const double f = u == LengthUnit::kMillimetre ? 1000.0 : 1.0;
    char where[160];
    std::snprintf(where, sizeof where, "(%.6g, %.6g, %.6g) %s", c->p_Cage.x() * f,
                  c->p_Cage.y() * f, c->p_Cage.z() * f, std::string(ToString(u)).c_str());
    Error(Ptr("/bars", index),
          BarName(c->bar_a) + " and " + BarName(c->bar_b) + " overlap by " +
              FormatLength(-c->clearance_m, u) + " at " + where + " in the cage frame (contact "
              "tolerance " + FormatLength(options_.contact_tolerance_m, u) + ")");
  }
}

std::optional<model::Cage> Reader::Read(const Json& root) {
  if (!ExpectType(root, "", root.is_object(), "a JSON object at the top level")) {
    return std::nullopt;
  }
  CheckKnownKeys(root, "", {"format", "version", "units", "name", "source", "bars", "supports",
                            "X_CellCage", "supplementary"});
  if (const auto f = String(root, "", "format", true); f && *f != kFormatName) {
    Error("/format", "not a cage file: \"format\" is '" + *f + "', expected '" +
                         std::string(kFormatName) + "'");
  }
  if (const Json* v = Field(root, "version"); !v) {
    Error("/version", "missing required field 'version' (this reader reads version 1)");
  } else if (!v->is_number_integer() || v->get<std::int64_t>() != kFormatVersion) {
    // Numbers are quoted as written; anything else only by its type (never dump a value that
    // could be arbitrarily large or deep).
    const std::string shown = v->is_number() ? v->dump() : std::string(v->type_name());
    Error("/version", "unsupported version " + shown + ": this reader reads version 1");
  }
  ReadUnits(root);

  model::Cage cage;
  if (const auto n = String(root, "", "name", false)) cage.name = *n;
  if (const auto s = String(root, "", "source", false)) cage.source = *s;

  const Json* bars = Field(root, "bars");
  if (!bars) {
    Error("/bars", "missing required field 'bars'");
  } else if (ExpectType(*bars, "/bars", bars->is_array(), "an array of bars")) {
    if (bars->empty()) Error("/bars", "a cage needs at least one bar");
    for (std::size_t i = 0; i < bars->size(); ++i) {
      const std::string p = Ptr("/bars", i);
      BarInfo info{i, {}, false};
      auto bar = ReadBar((*bars)[i], p, info);
      // Duplicate ids: look at the id even when the bar has other problems.
      const Json& bv = (*bars)[i];
      std::optional<std::int64_t> id;
      if (bv.is_object() && bv.contains("id") && bv["id"].is_number_unsigned() &&
          bv["id"].get<std::uint64_t>() <=
              static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
        id = bv["id"].get<std::int64_t>();
      }
      if (id) {
        const auto it = bars_.find(*id);
        if (it != bars_.end()) {
          Error(Ptr(p, "id"), "duplicate bar id " + std::to_string(*id) + " (also at " +
                                  Ptr("/bars", it->second.index) + ")");
          bar.reset();
        } else {
          bars_.emplace(*id, info);
        }
      }
      if (bar) cage.bars.push_back(std::move(*bar));
    }
    // Marks name bars in every message downstream: duplicates confuse people, not the code.
    std::map<std::string, std::size_t> marks;
    for (std::size_t i = 0; i < bars->size(); ++i) {
      const Json& bv = (*bars)[i];
      if (!bv.is_object() || !bv.contains("mark") || !bv["mark"].is_string()) continue;
      const std::string m = bv["mark"].get<std::string>();
      if (m.empty()) continue;
      const auto [it, inserted] = marks.emplace(m, i);
      if (!inserted) {
        Warn(Ptr(Ptr("/bars", i), "mark"), "mark '" + m + "' is also used by " +
                                              Ptr("/bars", it->second));
      }
    }
  }

  if (const Json* sup = Field(root, "supports")) {
    if (ExpectType(*sup, "/supports", sup->is_array(), "an array of supports")) {
      for (std::size_t i = 0; i < sup->size(); ++i) {
        if (auto s = ReadSupport((*sup)[i], Ptr("/supports", i))) {
          cage.supports.push_back(std::move(*s));
        }
      }
    }
  }
  if (Field(root, "X_CellCage")) {
    cage.X_CellCage = PoseField(root, "", "X_CellCage", false);
  }
  if (const Json* sup = Field(root, "supplementary")) {
    cage.supplementary = ReadSupplementary(*sup, "/supplementary");
  }

  if (options_.check_overlaps) {
    // Only bars whose own data are valid take part; the others are already reported.
    model::Cage valid;
    for (const auto& b : cage.bars) {
      if (bars_.count(b.id.value()) && bars_.at(b.id.value()).geometry_ok) valid.bars.push_back(b);
    }
    CheckOverlaps(valid);
  }
  if (HasErrors(problems_)) return std::nullopt;
  return cage;
}

// ---------------------------------------------------------------------------------------------
// The writer

// The value w* that the writer puts in the file for `start`, such that decoding w* and encoding
// it again gives w* back: iterate w -> step(w) until a value repeats; on a cycle take its
// smallest element. Reading then re-writing starts inside the same cycle, so it gives the same
// w* (and therefore the same bytes).
template <typename T, typename Step, typename Less>
T StableEncoding(T start, Step step, Less less) {
  std::vector<T> seen{start};
  for (int k = 0; k < 1000; ++k) {
    T next = step(seen.back());
    const auto it = std::find(seen.begin(), seen.end(), next);
    if (it != seen.end()) return *std::min_element(it, seen.end(), less);
    seen.push_back(next);
  }
  return seen.back();
}

double PlusZero(double v) { return v + 0.0; }  // -0 -> +0

// A length for the file, in its unit.
double EncodeLength(double metres, LengthUnit unit) {
  if (!std::isfinite(metres)) throw std::invalid_argument("cage has a non-finite length");
  if (unit == LengthUnit::kMetre) return PlusZero(metres);
  return StableEncoding(
      PlusZero(metres * 1000.0), [](double w) { return PlusZero((w / 1000.0) * 1000.0); },
      std::less<double>());
}

// Decimals kept in a written quaternion component (rotation exact to about 1e-12 rad, i.e.
// 1e-11 m at 10 m from the frame origin). Rounding to a grid makes the byte-stable encoding
// below converge in a step or two instead of wandering in the last bits.
constexpr int kQuaternionDecimals = 12;

double RoundDecimals(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return PlusZero(std::strtod(buf, nullptr));
}

// Rounded, with the sign fixed: q and -q are the same rotation, so the first non-zero component
// is made positive (w >= 0 alone is ambiguous for half turns, where w rounds to 0).
Eigen::Vector4d RoundedCanonical(Eigen::Vector4d q) {
  for (Eigen::Index i = 0; i < 4; ++i) q[i] = RoundDecimals(q[i], kQuaternionDecimals);
  for (Eigen::Index i = 0; i < 4; ++i) {
    if (q[i] == 0.0) continue;
    if (q[i] < 0.0) {
      for (Eigen::Index k = 0; k < 4; ++k) q[k] = PlusZero(-q[k]);
    }
    break;
  }
  return q;
}

// What the writer would put in the file after the reader turned `q` into a rotation (the
// reader normalizes q, so a rounded q does not come back unchanged by itself).
Eigen::Vector4d RewrittenQuaternion(const Eigen::Vector4d& q) {
  return RoundedCanonical(
      RigidTransform::FromQuaternionWxyz(q, Eigen::Vector3d::Zero()).quaternion_wxyz());
}

Eigen::Vector4d EncodeRotation(const Eigen::Matrix3d& R) {
  if (!R.allFinite()) throw std::invalid_argument("cage has a non-finite rotation");
  const Eigen::Vector4d q =
      RoundedCanonical(RigidTransform(R, Eigen::Vector3d::Zero()).quaternion_wxyz());
  return StableEncoding(q, RewrittenQuaternion,
                        [](const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
                          return std::lexicographical_compare(a.data(), a.data() + 4, b.data(),
                                                              b.data() + 4);
                        });
}

class Writer {
 public:
  explicit Writer(const CageWriteOptions& o) : o_(o) {}

  Json Length(double m) const { return EncodeLength(m, o_.length); }
  Json Vec3(const Eigen::Vector3d& p) const {
    return Json::array({Length(p.x()), Length(p.y()), Length(p.z())});
  }
  std::string L(std::string_view base) const {
    return std::string(base) + std::string(Suffix(o_.length));
  }
  Json Pose(const RigidTransform& X) const {
    Json j = Json::object();
    j[L("xyz")] = Vec3(X.translation());
    const Eigen::Vector4d q = EncodeRotation(X.rotation());
    j["quat_wxyz"] = Json::array({q[0], q[1], q[2], q[3]});
    return j;
  }

  Json Cage(const model::Cage& c) const {
    Json j = Json::object();
    j["format"] = kFormatName;
    j["version"] = kFormatVersion;
    j["units"] = {{"length", ToString(o_.length)}, {"angle", ToString(o_.angle)}};
    j["name"] = c.name;
    j["source"] = c.source;
    if (c.X_CellCage) j["X_CellCage"] = Pose(*c.X_CellCage);
    Json bars = Json::array();
    for (const auto& b : c.bars) {
      Json jb = Json::object();
      jb["id"] = b.id.value();
      jb["mark"] = b.mark;
      jb["group"] = b.group;
      jb["shape"] = ToString(b.shape);
      jb[L("diameter")] = Length(b.diameter_m);
      jb["grade"] = b.grade;
      Json points = Json::array();
      Json radii = Json::array();
      for (std::size_t i = 0; i < b.centerline_Rebar.vertices.size(); ++i) {
        points.push_back(Vec3(b.centerline_Rebar.vertices[i]));
        radii.push_back(Length(i < b.centerline_Rebar.bend_radius_m.size()
                                   ? b.centerline_Rebar.bend_radius_m[i]
                                   : 0.0));
      }
      jb["centerline"] = {{L("points"), points}, {L("bend_radii"), radii}};
      jb["X_CageRebar"] = Pose(b.X_CageRebar);
      bars.push_back(std::move(jb));
    }
    j["bars"] = std::move(bars);
    Json supports = Json::array();
    for (const auto& s : c.supports) {
      Json js = Json::object();
      js["name"] = s.name;
      js["X_CageSupport"] = Pose(s.X_CageSupport);
      js[L("size")] = Vec3(s.size_m);
      supports.push_back(std::move(js));
    }
    j["supports"] = std::move(supports);
    if (c.supplementary) j["supplementary"] = Supplementary(*c.supplementary);
    return j;
  }

  Json Supplementary(const model::SupplementaryData& s) const {
    Json j = Json::object();
    Json order = Json::array();
    for (const auto id : s.installation_order) order.push_back(id.value());
    j["installation_order"] = std::move(order);
    Json grips = Json::array();
    for (const auto& g : s.grips) {
      grips.push_back({{"bar", g.bar.value()}, {"robot", g.robot + 1}, {"X_RebarGrip",
                                                                          Pose(g.X_RebarGrip)}});
    }
    j["grips"] = std::move(grips);
    Json ties = Json::array();
    for (const auto& t : s.ties) {
      ties.push_back({{"id", t.id.value()},
                      {"bar_a", t.bar_a.value()},
                      {"bar_b", t.bar_b.value()},
                      {"X_CageTie", Pose(t.X_CageTie)}});
    }
    j["ties"] = std::move(ties);
    Json instr = Json::array();
    for (const auto& ti : s.tie_instructions) {
      Json order_ids = Json::array();
      for (const auto t : ti.tie_order) order_ids.push_back(t.value());
      Json rel = Json::array();
      for (const auto& r : ti.releases) {
        rel.push_back({{"before_tie", r.before_tie.value()}, {"robot", r.robot + 1}});
      }
      instr.push_back({{"bar", ti.bar.value()}, {"tie_order", order_ids}, {"releases", rel}});
    }
    j["tie_instructions"] = std::move(instr);
    return j;
  }

 private:
  const CageWriteOptions& o_;
};

bool IsScalar(const Json& j) { return !j.is_array() && !j.is_object(); }

void Emit(const Json& j, int indent, std::string& out) {
  switch (j.type()) {
    case Json::value_t::object: {
      if (j.empty()) {
        out += "{}";
        return;
      }
      out += "{\n";
      bool first = true;
      for (auto it = j.begin(); it != j.end(); ++it) {
        if (!first) out += ",\n";
        first = false;
        out.append(static_cast<std::size_t>(indent + 2), ' ');
        out += Json(it.key()).dump();
        out += ": ";
        Emit(it.value(), indent + 2, out);
      }
      out += "\n";
      out.append(static_cast<std::size_t>(indent), ' ');
      out += "}";
      return;
    }
    case Json::value_t::array: {
      if (std::all_of(j.begin(), j.end(), IsScalar)) {  // short rows stay on one line
        out += "[";
        bool first = true;
        for (const auto& e : j) {
          if (!first) out += ", ";
          first = false;
          Emit(e, indent, out);
        }
        out += "]";
        return;
      }
      out += "[\n";
      bool first = true;
      for (const auto& e : j) {
        if (!first) out += ",\n";
        first = false;
        out.append(static_cast<std::size_t>(indent + 2), ' ');
        Emit(e, indent + 2, out);
      }
      out += "\n";
      out.append(static_cast<std::size_t>(indent), ' ');
      out += "]";
      return;
    }
    case Json::value_t::number_float: {
      const double v = j.get<double>();
      if (!std::isfinite(v)) throw std::invalid_argument("cage has a non-finite number");
      out += FormatNumber(PlusZero(v));
      return;
    }
    case Json::value_t::string:
      out += j.dump(-1, ' ', false, Json::error_handler_t::replace);
      return;
    default:
      out += j.dump();
      return;
  }
}

}  // namespace

std::string_view ToString(LengthUnit unit) { return unit == LengthUnit::kMillimetre ? "mm" : "m"; }
std::string_view ToString(AngleUnit unit) { return unit == AngleUnit::kDegree ? "deg" : "rad"; }

CageReadResult ReadCageJson(std::string_view text, const CageReadOptions& options) {
  CageReadResult result;
  Json root;
  PositionSax sax(root);
  const bool parsed = Json::sax_parse(text.begin(), text.end(), &sax);
  if (!parsed || sax.failed) {
    // nlohmann's position is one past the offending character; step back to the start of the
    // word it belongs to ("NaN", "Infinity", "1e999", "trailing"), so the column points at it.
    std::size_t p = std::min(text.size(), sax.error_position > 0 ? sax.error_position - 1 : 0);
    auto word_char = [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '+' || c == '-';
    };
    if (p < text.size() && !word_char(text[p]) && p > 0 && word_char(text[p - 1])) --p;
    std::size_t start = p;
    if (p < text.size() && word_char(text[p])) {
      while (start > 0 && word_char(text[start - 1])) --start;
    }
    std::size_t end = p;
    while (end < text.size() && word_char(text[end])) ++end;
    std::string word(text.substr(start, end > start ? end - start : 0));
    std::string lower;
    for (char c : word) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (!lower.empty() && (lower[0] == '-' || lower[0] == '+')) lower.erase(0, 1);
    const auto [line, col] = LineColumn(text, start);
    std::string detail = CleanParseMessage(sax.error_message);
    if (lower.rfind("nan", 0) == 0 || lower.rfind("inf", 0) == 0) {
      detail = "NaN and Infinity are not allowed (JSON numbers must be finite), got '" + word +
               "'";
    } else if (detail.find("number overflow") != std::string::npos) {
      detail = "number out of range of a double (it would be infinite): " + detail;
    }
    result.problems.push_back({Severity::kError, "",
                               "line " + std::to_string(line) + ", column " + std::to_string(col) +
                                   ": not valid JSON: " + detail});
    return result;
  }
  for (const auto& p : sax.duplicate_keys) {
    result.problems.push_back(
        {Severity::kError, p, "duplicate key: the same field is given twice in one object"});
  }
  Reader reader(options, result.problems);
  auto cage = reader.Read(root);
  if (!HasErrors(result.problems)) result.cage = std::move(cage);
  return result;
}

std::string WriteCageJson(const model::Cage& cage, const CageWriteOptions& options) {
  Writer w(options);
  std::string out;
  Emit(w.Cage(cage), 0, out);
  out += "\n";
  return out;
}

}  // namespace rebarcell::formats
