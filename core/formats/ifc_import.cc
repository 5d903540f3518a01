#include "core/formats/ifc_import.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include <Eigen/Geometry>

#include "core/formats/ifc_geometry.h"
#include "core/formats/step_reader.h"

namespace rebarcell::formats {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using internal::Affine;
using internal::CurvePath;
using internal::CurvePiece;

constexpr double kPi = std::numbers::pi;
// Largest coordinate accepted (metres): beyond it a number is garbage, not a site coordinate.
constexpr double kMaxCoordinateM = 1e7;
// Largest swept-disk radius accepted as a bar (metres).
constexpr double kMaxBarRadiusM = 0.1;
// Depth limits for chains in the file (placements, nested mapped items, nested curves).
constexpr int kMaxPlacementDepth = 256;
constexpr int kMaxMappingDepth = 8;
constexpr int kMaxCurveDepth = 8;
constexpr double kChordErrorM = 0.5e-3;

std::string Upper(std::string_view s) {
  std::string u(s);
  for (char& c : u) {
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  }
  return u;
}

std::string Lower(std::string_view s) {
  std::string u(s);
  for (char& c : u) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return u;
}

std::string Trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string Num(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

bool Contains(std::string_view hay, std::string_view needle) {
  return Lower(hay).find(Lower(needle)) != std::string::npos;
}

// Everything the importer learns about one IfcReinforcingBar before building its bars.
struct BarInfo {
  std::string name, tag, object_type, global_id;
  std::optional<double> nominal_diameter_raw, area_raw, bar_length_raw;
  std::string role, surface, steel_grade, shape_code, mark, grade, material, size_label;
  std::optional<double> pset_count;
  bool type_used = false;
};

class Importer {
 public:
  Importer(const StepFile& f, std::string_view source, const IfcImportOptions& options,
           IfcImportResult& result)
      : f_(f), source_(source), options_(options), result_(result), report_(result.report) {}

  void Run() {
    report_.entity_count = f_.entities().size();
    report_.file_bytes = f_.byte_size();
    ReadHeader();
    ReadUnits();
    IndexRelations();
    model::Cage cage;
    cage.name = std::string(source_);
    cage.source = "ifc:" + std::string(source_);
    const auto bars = f_.OfType("IFCREINFORCINGBAR");
    // Upper estimate of the bars: one per mapped item or swept disk.
    cage.bars.reserve(f_.OfType("IFCMAPPEDITEM").size() + f_.OfType("IFCSWEPTDISKSOLID").size());
    report_.bar_occurrences_found = static_cast<int>(bars.size());
    if (bars.empty()) Warn("no_bars", "", "the file contains no IfcReinforcingBar");
    if (units_ok_) {
      for (const StepEntity* e : bars) ImportBar(*e, cage);
    } else {
      for (const StepEntity* e : bars) {
        report_.skipped.push_back({e->id, e->line, "no usable length unit"});
      }
    }
    report_.bars_found = static_cast<int>(cage.bars.size());
    for (const auto& [k, n] : param_counts_) report_.param_treatment.emplace_back(k, n);
    for (const auto& [k, n] : warning_counts_) report_.warning_counts.emplace_back(k, n);
    for (const auto& [id, g] : groupings_) report_.groupings.push_back(g);
    if (!HasErrors(result_.problems) || options_.keep_partial) result_.cage = std::move(cage);
  }

 private:
  // ---- problems ---------------------------------------------------------------------------
  void Add(Severity sev, const std::string& where, const std::string& message) {
    // Past the cap nothing is stored (not even for de-duplication), so memory stays bounded.
    if (recorded_ >= options_.max_problems) {
      ++suppressed_;
      return;
    }
    if (!seen_.insert(where + "\n" + message).second) return;
    ++recorded_;
    result_.problems.push_back({sev, where, message});
  }
  void Error(const StepEntity& e, const std::string& message) {
    Add(Severity::kError, f_.Where(e), message);
    last_error_ = message;
  }
  void Warn(const std::string& code, const std::string& where, const std::string& message) {
    ++warning_counts_[code];
    Add(Severity::kWarning, where, message);
  }

 public:
  void Finish() {
    if (suppressed_ > 0) {
      result_.problems.push_back({Severity::kWarning, "",
                                  std::to_string(suppressed_) + " more problems not listed (limit " + std::to_string(options_.max_problems) + ")"});
    }
  }

 private:
  // ---- attribute access -------------------------------------------------------------------
  // Attributes of `e`, at least `min` of them; error otherwise.
  bool Attrs(const StepEntity& e, std::vector<StepValue>& a, std::size_t min) {
    std::string err;
    if (!f_.Attributes(e, a, &err)) {
      Error(e, "malformed attributes: " + err);
      return false;
    }
    if (a.size() < min) {
      Error(e, "expected at least " + std::to_string(min) + " attributes, found " +
                   std::to_string(a.size()));
      return false;
    }
    return true;
  }

  // The entity `v` refers to; error (on `from`) when `v` is not a reference or dangles.
  const StepEntity* Ref(const StepValue& v, const StepEntity& from, const char* what) {
    const auto id = v.AsRef();
    if (!id) {
      Error(from, std::string(what) + ": expected a reference, found '" +
                      std::string(v.text().substr(0, 40)) + "'");
      return nullptr;
    }
    const StepEntity* e = f_.Find(*id);
    if (!e) {
      Error(from, std::string(what) + " refers to #" + std::to_string(*id) +
                      ", which does not exist");
      return nullptr;
    }
    return e;
  }

  // A number, also inside a typed value (IFCLENGTHMEASURE(12.)).
  static std::optional<double> NumberOf(const StepValue& v) {
    if (v.kind() == StepKind::kTyped) {
      const auto in = v.TypedInner();
      return in ? in->AsNumber() : std::nullopt;
    }
    return v.AsNumber();
  }

  std::optional<double> Number(const StepValue& v, const StepEntity& e, const char* what) {
    const auto x = NumberOf(v);
    if (!x) {
      Error(e, std::string(what) + ": expected a finite number, found '" +
                   std::string(v.text().substr(0, 40)) + "'");
    }
    return x;
  }

  // Optional number: nullopt for $, error for anything else that is not a number.
  std::optional<double> OptNumber(const StepValue& v, const StepEntity& e, const char* what,
                                  bool* bad) {
    if (v.is_null()) return std::nullopt;
    const auto x = Number(v, e, what);
    if (!x) *bad = true;
    return x;
  }

  static std::string StringOf(const StepValue& v) {
    if (v.kind() == StepKind::kTyped) {
      const auto in = v.TypedInner();
      if (!in) return {};
      if (auto s = in->AsString()) return *s;
      if (auto x = in->AsNumber()) return Num(*x);
      if (auto en = in->AsEnum()) return std::string(*en);
      return {};
    }
    if (auto s = v.AsString()) return *s;
    if (auto en = v.AsEnum()) return std::string(*en);
    return {};
  }

  // ---- header, units, relations -----------------------------------------------------------
  void ReadHeader() {
    if (!f_.schemas().empty()) report_.schema = f_.schemas().front();
    const std::string s = Upper(report_.schema);
    if (s.rfind("IFC4X3", 0) == 0) {
      report_.schema_family = "IFC4X3";
    } else if (s.rfind("IFC4", 0) == 0 || s == "IFC2X4") {
      report_.schema_family = "IFC4";
    } else if (s.rfind("IFC2X3", 0) == 0 || s == "IFC2X2" || s == "IFC2X_FINAL") {
      report_.schema_family = "IFC2X3";
    } else if (s.rfind("IFC", 0) == 0) {
      Warn("unknown_schema", "header",
           "FILE_SCHEMA '" + report_.schema + "' is not a schema this reader knows; reading the "
           "entities it knows anyway");
    } else {
      Add(Severity::kError, "header",
          report_.schema.empty() ? "FILE_SCHEMA is missing: not an IFC file"
                                 : "FILE_SCHEMA '" + report_.schema + "' is not an IFC schema");
    }
    report_.originating_system = f_.originating_system();
    report_.preprocessor_version = f_.preprocessor_version();
    std::string all = f_.originating_system() + " " + f_.preprocessor_version();
    for (const StepEntity* e : f_.OfType("IFCAPPLICATION")) {
      std::vector<StepValue> a;
      std::string err;
      if (!f_.Attributes(*e, a, &err) || a.size() < 3) continue;
      const std::string full = a[2].AsString().value_or("");
      if (full.empty() || full == "Not Defined") continue;
      if (std::find(report_.applications.begin(), report_.applications.end(), full) ==
          report_.applications.end()) {
        report_.applications.push_back(full);
      }
      all += " " + full;
    }
    if (Contains(all, "allplan")) {
      report_.exporter = "Allplan";
    } else if (Contains(all, "tekla")) {
      report_.exporter = "Tekla";
    } else if (Contains(all, "revit") || Contains(all, "- Exporter ")) {
      report_.exporter = "Revit";
    } else if (Contains(all, "ggifc") || Contains(all, "geometry gym")) {
      report_.exporter = "Geometry Gym";
    } else if (Contains(all, "redacted")) {
      report_.exporter = "unknown (header redacted)";
    } else {
      report_.exporter = Trim(f_.originating_system());
      if (report_.exporter.empty()) report_.exporter = "unknown";
    }
  }

  // Scale of a unit entity to SI and its unit type ("LENGTHUNIT", ...), with its name.
  struct Unit {
    std::string type;
    double scale = 1.0;
    std::string name;
  };
  std::optional<Unit> ReadUnit(const StepEntity& e, int depth) {
    if (depth > 4) {
      Error(e, "unit conversion chain too deep");
      return std::nullopt;
    }
    std::vector<StepValue> a;
    if (f_.IsType(e, "IFCSIUNIT")) {
      if (!Attrs(e, a, 4)) return std::nullopt;
      Unit u;
      u.type = std::string(a[1].AsEnum().value_or(""));
      const std::string prefix(a[2].AsEnum().value_or(""));
      const std::string name(a[3].AsEnum().value_or(""));
      static const std::map<std::string, double> kPrefix = {
          {"EXA", 1e18},  {"PETA", 1e15}, {"TERA", 1e12}, {"GIGA", 1e9},   {"MEGA", 1e6},
          {"KILO", 1e3},  {"HECTO", 1e2}, {"DECA", 1e1},  {"DECI", 1e-1},  {"CENTI", 1e-2},
          {"MILLI", 1e-3}, {"MICRO", 1e-6}, {"NANO", 1e-9}, {"PICO", 1e-12}, {"FEMTO", 1e-15},
          {"ATTO", 1e-18}};
      double p = 1.0;
      if (!prefix.empty()) {
        const auto it = kPrefix.find(prefix);
        if (it == kPrefix.end()) {
          Error(e, "unknown SI prefix ." + prefix + ".");
          return std::nullopt;
        }
        p = it->second;
      }
      if (name == "SQUARE_METRE") {
        u.scale = p * p;
      } else if (name == "CUBIC_METRE") {
        u.scale = p * p * p;
      } else {
        u.scale = p;
      }
      static const std::map<std::string, std::string> kPrefixName = {
          {"", ""}, {"MILLI", "milli"}, {"CENTI", "centi"}, {"DECI", "deci"}, {"KILO", "kilo"}};
      const auto pn = kPrefixName.find(prefix);
      u.name = (pn != kPrefixName.end() ? pn->second : Lower(prefix)) +
               (name == "METRE" ? "metre" : Lower(name));
      return u;
    }
    if (f_.IsType(e, "IFCCONVERSIONBASEDUNIT") || f_.IsType(e, "IFCCONVERSIONBASEDUNITWITHOFFSET")) {
      if (!Attrs(e, a, 4)) return std::nullopt;
      Unit u;
      u.type = std::string(a[1].AsEnum().value_or(""));
      u.name = Lower(Trim(a[2].AsString().value_or("")));
      const StepEntity* m = Ref(a[3], e, "ConversionFactor");
      if (!m) return std::nullopt;
      std::vector<StepValue> b;
      if (!Attrs(*m, b, 2)) return std::nullopt;
      const auto value = Number(b[0], *m, "ValueComponent");
      const StepEntity* base = Ref(b[1], *m, "UnitComponent");
      if (!value || !base) return std::nullopt;
      const auto bu = ReadUnit(*base, depth + 1);
      if (!bu) return std::nullopt;
      u.scale = *value * bu->scale;
      return u;
    }
    return std::nullopt;  // derived and monetary units are not needed
  }

  void ReadUnits() {
    const auto projects = f_.OfType("IFCPROJECT");
    std::optional<Unit> length, angle, area;
    const StepEntity* where = nullptr;
    if (projects.empty()) {
      Add(Severity::kError, "", "the file has no IfcProject, so it declares no units");
    } else {
      if (projects.size() > 1) {
        Warn("several_projects", f_.Where(*projects[1]),
             "more than one IfcProject; the units of the first one are used");
      }
      const StepEntity& p = *projects.front();
      where = &p;
      std::vector<StepValue> a;
      if (Attrs(p, a, 9)) {
        if (a[8].is_null()) {
          Error(p, "UnitsInContext is not set: the file declares no units");
        } else if (const StepEntity* ua = Ref(a[8], p, "UnitsInContext")) {
          std::vector<StepValue> b, units;
          std::string err;
          if (Attrs(*ua, b, 1)) {
            if (!b[0].Items(units, &err)) {
              Error(*ua, "Units: " + err);
            }
            for (const auto& uv : units) {
              const StepEntity* ue = Ref(uv, *ua, "Units");
              if (!ue) continue;
              const auto u = ReadUnit(*ue, 0);
              if (!u) continue;
              if (u->type == "LENGTHUNIT" && !length) length = u;
              if (u->type == "PLANEANGLEUNIT" && !angle) angle = u;
              if (u->type == "AREAUNIT" && !area) area = u;
            }
          }
        }
      }
    }
    const std::string w = where ? f_.Where(*where) : "";
    if (length && length->scale > 1e-9 && length->scale < 1e6) {
      report_.length_unit_m = length->scale;
      report_.length_unit_name = length->name;
      units_ok_ = true;
    } else if (length) {
      Add(Severity::kError, w, "length unit scale " + Num(length->scale) + " m is not plausible");
    } else if (options_.assume_length_unit_m) {
      report_.length_unit_m = *options_.assume_length_unit_m;
      report_.length_unit_name = "assumed";
      units_ok_ = true;
      Warn("length_unit_assumed", w,
           "no length unit declared; assuming " + Num(report_.length_unit_m) + " m as asked");
    } else {
      Add(Severity::kError, w,
          "no length unit declared in IfcProject.UnitsInContext; cannot scale the geometry");
    }
    if (angle) {
      double s = angle->scale;
      if (angle->name.find("degree") != std::string::npos &&
          std::abs(s / (kPi / 180.0) - 1.0) > 0.01) {
        Warn("angle_unit_corrected", w,
             "plane-angle unit 'DEGREE' has conversion factor " + Num(s) + "; using pi/180");
        s = kPi / 180.0;
      }
      report_.plane_angle_unit_rad = s;
      report_.plane_angle_unit_name = angle->name;
    } else {
      report_.plane_angle_unit_rad = 1.0;
      report_.plane_angle_unit_name = "radian (assumed)";
      Warn("angle_unit_assumed", w, "no plane-angle unit declared; trimmed-circle parameters are "
                                    "read as radians");
    }
    if (area) {
      report_.area_unit_m2 = area->scale;
    } else {
      report_.area_unit_m2 = report_.length_unit_m * report_.length_unit_m;
    }
    lu_ = report_.length_unit_m;
    au_ = report_.plane_angle_unit_rad;
  }

  // Collects the refs of a list attribute (no error if it is not a list).
  std::vector<std::uint64_t> RefList(const StepValue& v) {
    std::vector<std::uint64_t> out;
    std::vector<StepValue> items;
    if (!v.Items(items)) {
      if (auto r = v.AsRef()) out.push_back(*r);
      return out;
    }
    for (const auto& it : items) {
      if (auto r = it.AsRef()) out.push_back(*r);
    }
    return out;
  }

  void IndexRelations() {
    std::vector<StepValue> a;
    std::string err;
    for (const StepEntity* e : f_.OfType("IFCRELDEFINESBYTYPE")) {
      if (!f_.Attributes(*e, a, &err) || a.size() < 6) continue;
      const auto t = a[5].AsRef();
      if (!t) continue;
      for (auto id : RefList(a[4])) type_of_.emplace(id, *t);
    }
    for (const StepEntity* e : f_.OfType("IFCRELDEFINESBYPROPERTIES")) {
      if (!f_.Attributes(*e, a, &err) || a.size() < 6) continue;
      const auto p = a[5].AsRef();
      if (!p) continue;
      for (auto id : RefList(a[4])) psets_of_[id].push_back(*p);
    }
    for (const StepEntity* e : f_.OfType("IFCRELASSOCIATESMATERIAL")) {
      if (!f_.Attributes(*e, a, &err) || a.size() < 6) continue;
      const auto m = a[5].AsRef();
      if (!m) continue;
      for (auto id : RefList(a[4])) material_of_.emplace(id, *m);
    }
    for (const StepEntity* e : f_.OfType("IFCRELAGGREGATES")) {
      if (!f_.Attributes(*e, a, &err) || a.size() < 6) continue;
      const auto whole = a[4].AsRef();
      if (!whole) continue;
      const StepEntity* we = f_.Find(*whole);
      if (!we || !f_.IsType(*we, "IFCELEMENTASSEMBLY")) continue;
      for (auto id : RefList(a[5])) assembly_of_.emplace(id, *whole);
    }
    for (const StepEntity* e : f_.OfType("IFCRELASSIGNSTOGROUP")) {
      if (!f_.Attributes(*e, a, &err) || a.size() < 7) continue;
      const auto g = a[6].AsRef();
      if (!g) continue;
      for (auto id : RefList(a[4])) group_of_.emplace(id, *g);
    }
  }

  std::string NameOf(std::uint64_t id, std::size_t index) {
    const StepEntity* e = f_.Find(id);
    std::vector<StepValue> a;
    std::string err;
    if (!e || !f_.Attributes(*e, a, &err) || a.size() <= index) return {};
    return Trim(a[index].AsString().value_or(""));
  }

  // Reads the properties of the property sets attached to `object` into `info`.
  void ReadPsets(std::uint64_t object, BarInfo& info) {
    const auto it = psets_of_.find(object);
    if (it == psets_of_.end()) return;
    for (auto pid : it->second) ReadPset(pid, info);
  }

  void ReadPset(std::uint64_t pid, BarInfo& info) {
    const StepEntity* ps = f_.Find(pid);
    if (!ps || !f_.IsType(*ps, "IFCPROPERTYSET")) return;
    std::vector<StepValue> a, p;
    std::string err;
    if (!f_.Attributes(*ps, a, &err) || a.size() < 5) return;
    const std::string pset = a[2].AsString().value_or("");
    for (auto prop : RefList(a[4])) {
      const StepEntity* pe = f_.Find(prop);
      if (!pe || !f_.IsType(*pe, "IFCPROPERTYSINGLEVALUE")) continue;
      if (!f_.Attributes(*pe, p, &err) || p.size() < 3) continue;
      const std::string name = Trim(p[0].AsString().value_or(""));
      const std::string lname = Lower(name);
      const std::string value = Trim(StringOf(p[2]));
      if (value.empty()) continue;
      const bool shape_key = (lname.size() > 9 && lname.substr(lname.size() - 9) == "shapecode") ||
                             lname == "shape code" || lname == "bar shape" ||
                             (lname == "shape" && Contains(pset, "tekla"));
      if (shape_key && info.shape_code.empty()) info.shape_code = value;
      if ((lname == "rebar mark" || lname == "mark" || lname == "pos-nr" ||
           lname == "position number" || lname == "posnr") &&
          info.mark.empty()) {
        info.mark = value;
      }
      if (lname == "count of bars/meshes" || lname == "number of bars") {
        if (auto x = NumberOf(p[2])) info.pset_count = *x;
      }
      if (lname == "size" && Contains(pset, "tekla")) info.size_label = value;
      if (lname == "grade" && info.grade.empty()) info.grade = value;
    }
  }

  // ---- placements and transforms ----------------------------------------------------------
  std::optional<Vector3d> Point(const StepEntity& e) {
    std::vector<StepValue> a, c;
    std::string err;
    if (!f_.IsType(e, "IFCCARTESIANPOINT")) {
      Error(e, "expected an IfcCartesianPoint");
      return std::nullopt;
    }
    if (!Attrs(e, a, 1)) return std::nullopt;
    if (!a[0].Items(c, &err)) {
      Error(e, "Coordinates: malformed list: " + err);
      return std::nullopt;
    }
    if (c.empty() || c.size() > 3) {
      Error(e, "Coordinates: expected a list of 1 to 3 numbers");
      return std::nullopt;
    }
    Vector3d p = Vector3d::Zero();
    for (std::size_t k = 0; k < c.size(); ++k) {
      const auto x = Number(c[k], e, "Coordinates");
      if (!x) return std::nullopt;
      p[static_cast<Eigen::Index>(k)] = *x * lu_;
    }
    if (!(p.cwiseAbs().maxCoeff() <= kMaxCoordinateM)) {
      Error(e, "coordinate beyond " + Num(kMaxCoordinateM) + " m: not a plausible position");
      return std::nullopt;
    }
    return p;
  }

  std::optional<Vector3d> PointRef(const StepValue& v, const StepEntity& from, const char* what) {
    const StepEntity* e = Ref(v, from, what);
    return e ? Point(*e) : std::nullopt;
  }

  // A unit direction; `fallback` when the value is $.
  std::optional<Vector3d> Direction(const StepValue& v, const StepEntity& from, const char* what,
                                    const Vector3d& fallback) {
    if (v.is_null()) return fallback;
    const StepEntity* e = Ref(v, from, what);
    if (!e) return std::nullopt;
    if (!f_.IsType(*e, "IFCDIRECTION")) {
      Error(*e, std::string(what) + ": expected an IfcDirection");
      return std::nullopt;
    }
    std::vector<StepValue> a, c;
    std::string err;
    if (!Attrs(*e, a, 1)) return std::nullopt;
    if (!a[0].Items(c, &err) || c.size() < 2 || c.size() > 3) {
      Error(*e, "DirectionRatios: expected 2 or 3 numbers");
      return std::nullopt;
    }
    Vector3d d = Vector3d::Zero();
    for (std::size_t k = 0; k < c.size(); ++k) {
      const auto x = Number(c[k], *e, "DirectionRatios");
      if (!x) return std::nullopt;
      d[static_cast<Eigen::Index>(k)] = *x;
    }
    const double n = d.norm();
    if (!(n > 1e-12) || !std::isfinite(n)) {
      Error(*e, "DirectionRatios: zero or non-finite direction");
      return std::nullopt;
    }
    return d / n;
  }

  // IfcAxis2Placement3D / 2D as a rigid map.
  std::optional<Affine> Axis2Placement(const StepEntity& e) {
    std::vector<StepValue> a;
    const bool is3d = f_.IsType(e, "IFCAXIS2PLACEMENT3D");
    const bool is2d = f_.IsType(e, "IFCAXIS2PLACEMENT2D");
    if (!is3d && !is2d) {
      Error(e, "expected an IfcAxis2Placement3D or 2D");
      return std::nullopt;
    }
    if (!Attrs(e, a, is3d ? 3 : 2)) return std::nullopt;
    const auto p = PointRef(a[0], e, "Location");
    if (!p) return std::nullopt;
    Vector3d z = Vector3d::UnitZ();
    Vector3d xr = Vector3d::UnitX();
    if (is3d) {
      const auto zz = Direction(a[1], e, "Axis", Vector3d::UnitZ());
      const auto xx = Direction(a[2], e, "RefDirection", Vector3d::UnitX());
      if (!zz || !xx) return std::nullopt;
      z = *zz;
      xr = *xx;
    } else {
      const auto xx = Direction(a[1], e, "RefDirection", Vector3d::UnitX());
      if (!xx) return std::nullopt;
      xr = Vector3d(xx->x(), xx->y(), 0.0);
    }
    Vector3d x = xr - xr.dot(z) * z;
    if (x.norm() < 1e-9) {
      if (!a[is3d ? 2 : 1].is_null()) {
        Error(e, "RefDirection is parallel to Axis");
        return std::nullopt;
      }
      x = std::abs(z.x()) < 0.9 ? Vector3d::UnitX() - z.x() * z : Vector3d::UnitY() - z.y() * z;
    }
    x.normalize();
    Affine X;
    X.A.col(0) = x;
    X.A.col(1) = z.cross(x);
    X.A.col(2) = z;
    X.t = *p;
    return X;
  }

  std::optional<Affine> ObjectPlacement(const StepEntity& e, int depth) {
    if (const auto it = placement_cache_.find(e.id); it != placement_cache_.end()) return it->second;
    if (depth > kMaxPlacementDepth) {
      Error(e, "placement chain deeper than " + std::to_string(kMaxPlacementDepth));
      return std::nullopt;
    }
    if (!placing_.insert(e.id).second) {
      Error(e, "placement chain has a cycle through #" + std::to_string(e.id));
      return std::nullopt;
    }
    std::optional<Affine> result;
    if (!f_.IsType(e, "IFCLOCALPLACEMENT")) {
      Error(e, "placement " + f_.TypeName(e) + " is not supported (only IfcLocalPlacement)");
    } else {
      std::vector<StepValue> a;
      if (Attrs(e, a, 2)) {
        Affine parent;
        bool ok = true;
        if (!a[0].is_null()) {
          const StepEntity* pe = Ref(a[0], e, "PlacementRelTo");
          const auto pp = pe ? ObjectPlacement(*pe, depth + 1) : std::nullopt;
          if (pp) {
            parent = *pp;
          } else {
            ok = false;
          }
        }
        const StepEntity* re = ok ? Ref(a[1], e, "RelativePlacement") : nullptr;
        const auto rel = re ? Axis2Placement(*re) : std::nullopt;
        if (rel) result = parent * *rel;
      }
    }
    placing_.erase(e.id);
    if (result) placement_cache_.emplace(e.id, *result);
    return result;
  }

  // IfcCartesianTransformationOperator3D (uniform or non-uniform), IFC's IfcBaseAxis.
  std::optional<Affine> TransformOperator(const StepEntity& e) {
    const bool nonuniform = f_.IsType(e, "IFCCARTESIANTRANSFORMATIONOPERATOR3DNONUNIFORM");
    if (!nonuniform && !f_.IsType(e, "IFCCARTESIANTRANSFORMATIONOPERATOR3D")) {
      Error(e, "MappingTarget " + f_.TypeName(e) + " is not supported");
      return std::nullopt;
    }
    std::vector<StepValue> a;
    if (!Attrs(e, a, nonuniform ? 7 : 4)) return std::nullopt;
    const auto o = PointRef(a[2], e, "LocalOrigin");
    if (!o) return std::nullopt;
    bool bad = false;
    const auto s1 = OptNumber(a[3], e, "Scale", &bad);
    std::optional<double> s2, s3;
    if (nonuniform) {
      s2 = OptNumber(a[5], e, "Scale2", &bad);
      s3 = OptNumber(a[6], e, "Scale3", &bad);
    }
    if (bad) return std::nullopt;
    const double sx = s1.value_or(1.0);
    const double sy = s2.value_or(sx), sz = s3.value_or(sx);
    if (!(sx > 0 && sy > 0 && sz > 0) || sx > 1e6 || sy > 1e6 || sz > 1e6) {
      Error(e, "Scale must be positive and finite");
      return std::nullopt;
    }
    Vector3d z = Vector3d::UnitZ();
    if (a.size() > 4 && !a[4].is_null()) {
      const auto zz = Direction(a[4], e, "Axis3", z);
      if (!zz) return std::nullopt;
      z = *zz;
    }
    Vector3d v = std::abs(z.x()) > 1.0 - 1e-9 ? Vector3d::UnitY() : Vector3d::UnitX();
    if (!a[0].is_null()) {
      const auto d = Direction(a[0], e, "Axis1", v);
      if (!d) return std::nullopt;
      v = *d;
    }
    Vector3d x = v - v.dot(z) * z;
    if (x.norm() < 1e-9) {
      Error(e, "Axis1 is parallel to Axis3");
      return std::nullopt;
    }
    x.normalize();
    Vector3d w = z.cross(x);
    if (!a[1].is_null()) {
      const auto d = Direction(a[1], e, "Axis2", w);
      if (!d) return std::nullopt;
      w = *d;
    }
    Vector3d y = w - w.dot(z) * z - w.dot(x) * x;
    if (y.norm() < 1e-9) {
      Error(e, "Axis2 is parallel to Axis1 or Axis3");
      return std::nullopt;
    }
    y.normalize();
    Affine X;
    X.A.col(0) = sx * x;
    X.A.col(1) = sy * y;
    X.A.col(2) = sz * z;
    X.t = *o;
    return X;
  }

  // ---- curves -----------------------------------------------------------------------------
  // Appends the pieces of curve `e` (parameters starting at 0) to `out`. False on error.
  bool Curve(const StepEntity& e, int depth, CurvePath& out) {
    if (depth > kMaxCurveDepth) {
      Error(e, "curves nested deeper than " + std::to_string(kMaxCurveDepth));
      return false;
    }
    if (!curving_.insert(e.id).second) {
      Error(e, "curve refers to itself (cycle through #" + std::to_string(e.id) + ")");
      return false;
    }
    bool ok = false;
    const std::string& t = f_.TypeName(e);
    if (t == "IFCPOLYLINE") {
      ok = Polyline(e, out);
    } else if (t == "IFCTRIMMEDCURVE") {
      ok = TrimmedCurve(e, depth, out);
    } else if (t == "IFCCOMPOSITECURVE") {
      ok = CompositeCurve(e, depth, out);
    } else if (t == "IFCINDEXEDPOLYCURVE") {
      ok = IndexedPolyCurve(e, out);
    } else if (t == "IFCCIRCLE") {
      // A bounded conic is allowed as a directrix without parameters: the full circle.
      Vector3d c, x, y, z;
      double r;
      if (CircleFrame(e, c, x, y, z, r)) {
        CurvePiece p;
        p.arc = true;
        p.centre = c;
        p.axis = z;
        p.radius = r;
        p.p0 = c + r * x;
        p.p1 = p.p0;
        p.angle = 2 * kPi;
        p.u0 = 0;
        p.u1 = 2 * kPi / au_;
        out.push_back(p);
        ok = true;
      }
    } else if (t.find("CURVE") != std::string::npos || t == "IFCLINE" || t == "IFCELLIPSE" ||
               t == "IFCCLOTHOID" || t == "IFCSINESPIRAL" || t == "IFCCOSINESPIRAL" ||
               t == "IFCSECONDORDERPOLYNOMIALSPIRAL" || t == "IFCTHIRDORDERPOLYNOMIALSPIRAL" ||
               t == "IFCSEVENTHORDERPOLYNOMIALSPIRAL") {
      unsupported_ = "directrix " + t + " is not supported";
    } else {
      Error(e, "expected a curve, found " + t);
    }
    curving_.erase(e.id);
    return ok;
  }

  bool Polyline(const StepEntity& e, CurvePath& out) {
    std::vector<StepValue> a, pts;
    std::string err;
    if (!Attrs(e, a, 1)) return false;
    if (!a[0].Items(pts, &err) || pts.size() < 2) {
      Error(e, "Points: expected a list of at least 2 points");
      return false;
    }
    std::optional<Vector3d> prev;
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const auto p = PointRef(pts[k], e, "Points");
      if (!p) return false;
      if (prev) {
        CurvePiece q;
        q.p0 = *prev;
        q.p1 = *p;
        q.u0 = static_cast<double>(k - 1);
        q.u1 = static_cast<double>(k);
        out.push_back(q);
      }
      prev = p;
    }
    return true;
  }

  bool CircleFrame(const StepEntity& e, Vector3d& c, Vector3d& x, Vector3d& y, Vector3d& z,
                   double& r) {
    std::vector<StepValue> a;
    if (!Attrs(e, a, 2)) return false;
    const StepEntity* pe = Ref(a[0], e, "Position");
    const auto P = pe ? Axis2Placement(*pe) : std::nullopt;
    const auto rr = Number(a[1], e, "Radius");
    if (!P || !rr) return false;
    if (!(*rr > 0) || *rr * lu_ > 1e3) {
      Error(e, "Radius must be positive and plausible, found " + Num(*rr));
      return false;
    }
    c = P->t;
    x = P->A.col(0);
    y = P->A.col(1);
    z = P->A.col(2);
    r = *rr * lu_;
    return true;
  }

  bool TrimmedCurve(const StepEntity& e, int /*depth*/, CurvePath& out) {
    std::vector<StepValue> a;
    if (!Attrs(e, a, 5)) return false;
    const StepEntity* basis = Ref(a[0], e, "BasisCurve");
    if (!basis) return false;
    const auto sense = a[3].AsBool();
    if (!sense) {
      Error(e, "SenseAgreement: expected .T. or .F.");
      return false;
    }
    const std::string master(a[4].AsEnum().value_or("UNSPECIFIED"));
    const std::string& bt = f_.TypeName(*basis);
    // Basis evaluation: point at parameter, parameter of a point, period.
    Vector3d lp, ld;  // line point and scaled direction
    double lmag = 1.0;
    Vector3d c, x, y, z;
    double r = 0.0;
    CurvePath poly;
    if (bt == "IFCLINE") {
      std::vector<StepValue> b, vb;
      if (!Attrs(*basis, b, 2)) return false;
      const auto p = PointRef(b[0], *basis, "Pnt");
      const StepEntity* ve = Ref(b[1], *basis, "Dir");
      if (!p || !ve) return false;
      if (!f_.IsType(*ve, "IFCVECTOR")) {
        Error(*ve, "expected an IfcVector");
        return false;
      }
      if (!Attrs(*ve, vb, 2)) return false;
      const auto d = Direction(vb[0], *ve, "Orientation", Vector3d::UnitX());
      const auto m = Number(vb[1], *ve, "Magnitude");
      if (!d || !m) return false;
      if (!(*m > 0) || *m > 1e12) {
        Error(*ve, "Magnitude must be positive, found " + Num(*m));
        return false;
      }
      lp = *p;
      lmag = *m * lu_;
      ld = *d * lmag;
    } else if (bt == "IFCCIRCLE") {
      if (!CircleFrame(*basis, c, x, y, z, r)) return false;
    } else if (bt == "IFCPOLYLINE") {
      if (!Polyline(*basis, poly)) return false;
    } else {
      unsupported_ = "trimmed curve over " + bt + " is not supported";
      return false;
    }
    auto param_of_point = [&](const Vector3d& p) -> double {
      if (bt == "IFCLINE") return (p - lp).dot(ld) / (lmag * lmag);
      if (bt == "IFCCIRCLE") {
        double th = std::atan2((p - c).dot(y), (p - c).dot(x));
        if (th < 0) th += 2 * kPi;
        return th / au_;
      }
      double best = 0, bd = 1e300;
      for (const auto& q : poly) {
        const Vector3d d = q.p1 - q.p0;
        const double f = d.squaredNorm() > 0 ? std::clamp((p - q.p0).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
        const double dist = (q.p0 + f * d - p).norm();
        if (dist < bd) {
          bd = dist;
          best = q.u0 + f;
        }
      }
      return best;
    };
    auto trim = [&](const StepValue& v, const char* what) -> std::optional<double> {
      std::vector<StepValue> items;
      std::string err;
      if (!v.Items(items, &err) || items.empty()) {
        Error(e, std::string(what) + ": expected a list of trimming values");
        return std::nullopt;
      }
      std::optional<double> param;
      std::optional<Vector3d> point;
      for (const auto& it : items) {
        if (it.kind() == StepKind::kTyped) {
          param = NumberOf(it);
          if (!param) {
            Error(e, std::string(what) + ": malformed parameter value");
            return std::nullopt;
          }
        } else if (it.kind() == StepKind::kRef) {
          point = PointRef(it, e, what);
          if (!point) return std::nullopt;
        } else if (const auto x2 = it.AsNumber()) {
          param = x2;
        }
      }
      if (point && (!param || master == "CARTESIAN")) return param_of_point(*point);
      if (param) return param;
      Error(e, std::string(what) + ": no parameter or point");
      return std::nullopt;
    };
    auto t1 = trim(a[1], "Trim1");
    auto t2 = trim(a[2], "Trim2");
    if (!t1 || !t2) return false;
    if (std::abs(*t1) > 1e12 || std::abs(*t2) > 1e12) {
      Error(e, "trimming parameter out of range");
      return false;
    }
    if (bt == "IFCLINE") {
      CurvePiece p;
      p.p0 = lp + *t1 * ld;
      p.p1 = lp + *t2 * ld;
      p.u0 = 0;
      p.u1 = std::abs(*t2 - *t1);
      out.push_back(p);
      return true;
    }
    if (bt == "IFCCIRCLE") {
      const double period = 2 * kPi / au_;
      double a1 = *t1, a2 = *t2;
      if (*sense) {
        while (a2 < a1) a2 += period;
      } else {
        while (a2 > a1) a2 -= period;
      }
      const double span = std::abs(a2 - a1);
      if (span > period * (1 + 1e-9)) {
        Error(e, "trimmed circle spans more than one turn");
        return false;
      }
      CurvePiece p;
      p.arc = true;
      p.centre = c;
      p.radius = r;
      p.axis = *sense ? z : Vector3d(-z);
      const double th1 = a1 * au_;
      p.p0 = c + r * (std::cos(th1) * x + std::sin(th1) * y);
      const double th2 = a2 * au_;
      p.p1 = c + r * (std::cos(th2) * x + std::sin(th2) * y);
      p.angle = span * au_;
      p.u0 = 0;
      p.u1 = span;
      out.push_back(p);
      return true;
    }
    // Polyline basis.
    const double lo = std::min(*t1, *t2), hi = std::max(*t1, *t2);
    CurvePath part = internal::TrimPath(poly, lo, hi);
    for (auto& q : part) {
      q.u0 -= lo;
      q.u1 -= lo;
    }
    const bool reverse = (*t2 < *t1) == *sense;
    if (reverse) {
      std::reverse(part.begin(), part.end());
      for (auto& q : part) q = internal::Reversed(q, hi - lo);
    }
    out.insert(out.end(), part.begin(), part.end());
    return true;
  }

  bool CompositeCurve(const StepEntity& e, int depth, CurvePath& out) {
    std::vector<StepValue> a, segs, s;
    std::string err;
    if (!Attrs(e, a, 1)) return false;
    if (!a[0].Items(segs, &err) || segs.empty()) {
      Error(e, "Segments: expected a non-empty list");
      return false;
    }
    double u = 0.0;
    for (const auto& sv : segs) {
      const StepEntity* se = Ref(sv, e, "Segments");
      if (!se) return false;
      if (!f_.IsType(*se, "IFCCOMPOSITECURVESEGMENT") &&
          !f_.IsType(*se, "IFCREPARAMETRISEDCOMPOSITECURVESEGMENT")) {
        unsupported_ = "composite curve segment " + f_.TypeName(*se) + " is not supported";
        return false;
      }
      if (!Attrs(*se, s, 3)) return false;
      const auto same = s[1].AsBool();
      if (!same) {
        Error(*se, "SameSense: expected .T. or .F.");
        return false;
      }
      const StepEntity* parent = Ref(s[2], *se, "ParentCurve");
      if (!parent) return false;
      CurvePath part;
      if (!Curve(*parent, depth + 1, part)) return false;
      const double end = internal::ParamEnd(part);
      if (!*same) {
        std::reverse(part.begin(), part.end());
        for (auto& q : part) q = internal::Reversed(q, end);
      }
      for (auto& q : part) {
        q.u0 += u;
        q.u1 += u;
        out.push_back(q);
      }
      u += end;
    }
    return true;
  }

  bool IndexedPolyCurve(const StepEntity& e, CurvePath& out) {
    std::vector<StepValue> a, pl, coords, c, segs, idx;
    std::string err;
    if (!Attrs(e, a, 1)) return false;
    const StepEntity* pe = Ref(a[0], e, "Points");
    if (!pe) return false;
    if (!f_.IsType(*pe, "IFCCARTESIANPOINTLIST3D") && !f_.IsType(*pe, "IFCCARTESIANPOINTLIST2D")) {
      Error(*pe, "expected an IfcCartesianPointList3D or 2D");
      return false;
    }
    if (!Attrs(*pe, pl, 1)) return false;  // IFC4: 1 attribute; IFC4X3: 2 (TagList)
    if (!pl[0].Items(coords, &err) || coords.size() < 2) {
      Error(*pe, "CoordList: expected a list of at least 2 points");
      return false;
    }
    std::vector<Vector3d> pts;
    pts.reserve(coords.size());
    for (const auto& cv : coords) {
      if (!cv.Items(c, &err) || c.size() < 2 || c.size() > 3) {
        Error(*pe, "CoordList: each point needs 2 or 3 numbers");
        return false;
      }
      Vector3d p = Vector3d::Zero();
      for (std::size_t k = 0; k < c.size(); ++k) {
        const auto x = Number(c[k], *pe, "CoordList");
        if (!x) return false;
        p[static_cast<Eigen::Index>(k)] = *x * lu_;
      }
      if (!(p.cwiseAbs().maxCoeff() <= kMaxCoordinateM)) {
        Error(*pe, "coordinate beyond " + Num(kMaxCoordinateM) + " m");
        return false;
      }
      pts.push_back(p);
    }
    double u = 0.0;
    auto line = [&](std::size_t i, std::size_t j) {
      CurvePiece q;
      q.p0 = pts[i];
      q.p1 = pts[j];
      q.u0 = u;
      q.u1 = u + 1.0;
      u += 1.0;
      out.push_back(q);
    };
    if (a.size() < 2 || a[1].is_null()) {
      for (std::size_t k = 0; k + 1 < pts.size(); ++k) line(k, k + 1);
      return true;
    }
    if (!a[1].Items(segs, &err)) {
      Error(e, "Segments: " + err);
      return false;
    }
    for (const auto& sv : segs) {
      const std::string kind = Upper(sv.type_name());
      const auto inner = sv.TypedInner();
      if ((kind != "IFCLINEINDEX" && kind != "IFCARCINDEX") || !inner || !inner->Items(idx, &err)) {
        Error(e, "Segments: expected IfcLineIndex or IfcArcIndex, found '" +
                     std::string(sv.text().substr(0, 40)) + "'");
        return false;
      }
      std::vector<std::size_t> ix;
      for (const auto& iv : idx) {
        const auto k = iv.AsInteger();
        if (!k || *k < 1 || static_cast<std::size_t>(*k) > pts.size()) {
          Error(e, kind + ": index '" + std::string(iv.text().substr(0, 20)) +
                       "' outside 1.." + std::to_string(pts.size()));
          return false;
        }
        ix.push_back(static_cast<std::size_t>(*k - 1));
      }
      if (kind == "IFCLINEINDEX") {
        if (ix.size() < 2) {
          Error(e, "IfcLineIndex needs at least 2 indices");
          return false;
        }
        for (std::size_t k = 0; k + 1 < ix.size(); ++k) line(ix[k], ix[k + 1]);
      } else {
        if (ix.size() != 3) {
          Error(e, "IfcArcIndex needs exactly 3 indices");
          return false;
        }
        auto arc = internal::ArcThroughPoints(pts[ix[0]], pts[ix[1]], pts[ix[2]]);
        if (!arc) {
          Warn("degenerate_arc", f_.Where(e),
               "IfcArcIndex with collinear points read as two straight segments");
          line(ix[0], ix[1]);
          line(ix[1], ix[2]);
          continue;
        }
        arc->u0 = u;
        arc->u1 = u + 1.0;
        u += 1.0;
        out.push_back(*arc);
      }
    }
    return true;
  }

  // ---- bodies -----------------------------------------------------------------------------
  struct Body {
    const StepEntity* solid = nullptr;
    Affine X_BimItem;
  };

  // Walks representation items; bodies go to `out`, other items are named in `others`.
  bool Items(const StepEntity& rep, const Affine& X, int depth, std::vector<Body>& out,
             std::set<std::string>& others) {
    std::vector<StepValue> a, items;
    std::string err;
    if (!Attrs(rep, a, 4)) return false;
    if (!a[3].Items(items, &err)) {
      Error(rep, "Items: " + err);
      return false;
    }
    for (const auto& iv : items) {
      const StepEntity* it = Ref(iv, rep, "Items");
      if (!it) return false;
      const std::string& t = f_.TypeName(*it);
      if (t == "IFCSWEPTDISKSOLID" || t == "IFCSWEPTDISKSOLIDPOLYGONAL") {
        out.push_back({it, X});
      } else if (t == "IFCMAPPEDITEM") {
        if (depth >= kMaxMappingDepth) {
          Error(*it, "mapped items nested deeper than " + std::to_string(kMaxMappingDepth));
          return false;
        }
        std::vector<StepValue> m, rm;
        if (!Attrs(*it, m, 2)) return false;
        const StepEntity* src = Ref(m[0], *it, "MappingSource");
        const StepEntity* tgt = src ? Ref(m[1], *it, "MappingTarget") : nullptr;
        if (!tgt) return false;
        if (!f_.IsType(*src, "IFCREPRESENTATIONMAP")) {
          Error(*src, "MappingSource: expected an IfcRepresentationMap");
          return false;
        }
        if (!mapping_.insert(src->id).second) {
          Error(*src, "representation map maps itself (cycle)");
          return false;
        }
        bool ok = false;
        if (Attrs(*src, rm, 2)) {
          const StepEntity* oe = Ref(rm[0], *src, "MappingOrigin");
          const StepEntity* mr = oe ? Ref(rm[1], *src, "MappedRepresentation") : nullptr;
          const auto origin = mr ? Axis2Placement(*oe) : std::nullopt;
          const auto target = origin ? TransformOperator(*tgt) : std::nullopt;
          if (target) ok = Items(*mr, X * *target * *origin, depth + 1, out, others);
        }
        mapping_.erase(src->id);
        if (!ok) return false;
      } else {
        others.insert(t);
      }
    }
    return true;
  }

  // ---- one bar ----------------------------------------------------------------------------
  void Skip(const StepEntity& e, const std::string& reason) {
    report_.skipped.push_back({e.id, e.line, reason});
  }

  void ReadBarAttributes(const StepEntity& e, const std::vector<StepValue>& a, BarInfo& info) {
    info.global_id = a[0].AsString().value_or("");
    info.name = Trim(a[2].AsString().value_or(""));
    info.object_type = Trim(a[4].AsString().value_or(""));
    info.tag = Trim(a[7].AsString().value_or(""));
    info.steel_grade = Trim(a[8].AsString().value_or(""));
    bool bad = false;
    info.nominal_diameter_raw = OptNumber(a[9], e, "NominalDiameter", &bad);
    info.area_raw = OptNumber(a[10], e, "CrossSectionArea", &bad);
    info.bar_length_raw = OptNumber(a[11], e, "BarLength", &bad);
    info.role = std::string(a[12].AsEnum().value_or(""));
    info.surface = a.size() > 13 ? std::string(a[13].AsEnum().value_or("")) : "";
    ReadPsets(e.id, info);
    if (const auto m = material_of_.find(e.id); m != material_of_.end()) {
      const StepEntity* me = f_.Find(m->second);
      if (me && f_.IsType(*me, "IFCMATERIAL")) info.material = NameOf(me->id, 0);
    }
    // IFC4: the type carries what the occurrence leaves out.
    if (const auto t = type_of_.find(e.id); t != type_of_.end()) {
      const StepEntity* te = f_.Find(t->second);
      std::vector<StepValue> b;
      std::string err;
      if (te && f_.IsType(*te, "IFCREINFORCINGBARTYPE") && f_.Attributes(*te, b, &err) &&
          b.size() >= 14) {
        info.type_used = true;
        bool tbad = false;
        if (!info.nominal_diameter_raw) info.nominal_diameter_raw = OptNumber(b[10], *te, "NominalDiameter", &tbad);
        if (!info.area_raw) info.area_raw = OptNumber(b[11], *te, "CrossSectionArea", &tbad);
        if (!info.bar_length_raw) info.bar_length_raw = OptNumber(b[12], *te, "BarLength", &tbad);
        const std::string trole(b[9].AsEnum().value_or(""));
        if ((info.role.empty() || info.role == "NOTDEFINED") && !trole.empty()) info.role = trole;
        if (info.surface.empty()) info.surface = std::string(b[13].AsEnum().value_or(""));
        if (b.size() > 14) {
          const std::string code = Trim(b[14].AsString().value_or(""));
          if (!code.empty()) info.shape_code = code;
        }
        if (b.size() > 5) {
          for (auto pid : RefList(b[5])) ReadPset(pid, info);
        }
        ReadPsets(te->id, info);
        if (info.material.empty()) {
          if (const auto m = material_of_.find(te->id); m != material_of_.end()) {
            info.material = NameOf(m->second, 0);
          }
        }
      }
    }
  }

  void ImportBar(const StepEntity& e, model::Cage& cage) {
    last_error_.clear();
    unsupported_.clear();
    std::vector<StepValue> a;
    if (!Attrs(e, a, 13)) {
      Skip(e, last_error_);
      return;
    }
    BarInfo info;
    ReadBarAttributes(e, a, info);
    // Placement of the object.
    Affine X_BimObject;
    if (!a[5].is_null()) {
      const StepEntity* pe = Ref(a[5], e, "ObjectPlacement");
      const auto P = pe ? ObjectPlacement(*pe, 0) : std::nullopt;
      if (!P) {
        Skip(e, last_error_.empty() ? "placement not usable" : last_error_);
        return;
      }
      X_BimObject = *P;
    }
    // Bodies: 'Body' representations, else every shape representation; else the type's maps.
    std::vector<Body> bodies;
    std::set<std::string> others;
    bool ok = true;
    std::vector<const StepEntity*> reps;
    if (!a[6].is_null()) {
      const StepEntity* pds = Ref(a[6], e, "Representation");
      std::vector<StepValue> b;
      if (!pds || !Attrs(*pds, b, 3)) {
        Skip(e, last_error_);
        return;
      }
      std::vector<const StepEntity*> all;
      for (auto rid : RefList(b[2])) {
        const StepEntity* r = f_.Find(rid);
        if (!r) {
          Error(*pds, "Representations refers to #" + std::to_string(rid) + ", which does not exist");
          Skip(e, last_error_);
          return;
        }
        if (!f_.IsType(*r, "IFCSHAPEREPRESENTATION")) continue;
        all.push_back(r);
        std::vector<StepValue> c;
        std::string err;
        if (f_.Attributes(*r, c, &err) && c.size() >= 2 &&
            Lower(c[1].AsString().value_or("")) == "body") {
          reps.push_back(r);
        }
      }
      if (reps.empty()) reps = all;
    }
    for (const StepEntity* r : reps) ok = ok && Items(*r, X_BimObject, 0, bodies, others);
    if (ok && bodies.empty() && info.type_used) {
      // IFC4 occurrence without its own shape: the type's representation maps.
      const StepEntity* te = f_.Find(type_of_.at(e.id));
      std::vector<StepValue> b, rm;
      std::string err;
      if (te && f_.Attributes(*te, b, &err) && b.size() > 6) {
        for (auto mid : RefList(b[6])) {
          const StepEntity* me = f_.Find(mid);
          if (!me || !Attrs(*me, rm, 2)) continue;
          const StepEntity* oe = Ref(rm[0], *me, "MappingOrigin");
          const StepEntity* mr = oe ? Ref(rm[1], *me, "MappedRepresentation") : nullptr;
          const auto origin = mr ? Axis2Placement(*oe) : std::nullopt;
          if (origin) ok = ok && Items(*mr, X_BimObject * *origin, 1, bodies, others);
        }
      }
    }
    if (!ok) {
      Skip(e, last_error_.empty() ? "representation not usable" : last_error_);
      return;
    }
    if (bodies.empty()) {
      std::string what;
      for (const auto& o : others) what += (what.empty() ? "" : ", ") + o;
      Skip(e, what.empty() ? "no body representation" : "no IfcSweptDiskSolid body (found " + what + ")");
      Warn("bar_skipped", f_.Where(e), "bar not imported: " + report_.skipped.back().reason);
      return;
    }
    // Build one Rebar per body.
    std::vector<model::Rebar> built;
    for (const Body& body : bodies) {
      auto bar = BuildBar(e, body, info);
      if (!bar) {
        Skip(e, last_error_.empty() ? unsupported_ : last_error_);
        if (last_error_.empty()) {
          Warn("bar_skipped", f_.Where(e), "bar not imported: " + report_.skipped.back().reason);
        }
        return;
      }
      built.push_back(std::move(*bar));
    }
    // Names, groups, checks.
    IfcBarOccurrence occ;
    occ.entity_id = e.id;
    occ.line = e.line;
    occ.global_id = info.global_id;
    occ.mark = !info.mark.empty() ? info.mark : !info.tag.empty() ? info.tag : info.name;
    occ.role = info.role;
    occ.shape_code = info.shape_code;
    std::string group;
    if (!info.mark.empty()) {
      group = info.mark;
    } else if (!info.role.empty() && info.role != "NOTDEFINED" && info.role != "USERDEFINED") {
      group = info.role;
    } else if (info.role == "USERDEFINED" && !info.object_type.empty()) {
      group = info.object_type;
    } else if (const auto g = group_of_.find(e.id); g != group_of_.end()) {
      group = NameOf(g->second, 2);
    }
    if (group.empty()) {
      if (const auto g = assembly_of_.find(e.id); g != assembly_of_.end()) group = NameOf(g->second, 2);
    }
    if (group.empty()) group = !occ.mark.empty() ? occ.mark : "#" + std::to_string(e.id);
    occ.group = group;
    Groupings(e);
    CheckQuality(e, info, built);
    const std::string base = occ.mark.empty() ? "#" + std::to_string(e.id) : occ.mark;
    occ.first_rebar_id = static_cast<std::int64_t>(cage.bars.size());
    occ.physical_bars = static_cast<int>(built.size());
    for (std::size_t k = 0; k < built.size(); ++k) {
      model::Rebar& r = built[k];
      r.id = model::RebarId(static_cast<std::int64_t>(cage.bars.size()));
      r.mark = built.size() > 1 ? base + "/" + std::to_string(k + 1) : base;
      r.group = group;
      r.grade = !info.steel_grade.empty() ? info.steel_grade
                : !info.grade.empty()     ? info.grade
                                          : info.material;
      cage.bars.push_back(std::move(r));
    }
    report_.occurrences.push_back(occ);
  }

  void Groupings(const StepEntity& e) {
    if (const auto g = assembly_of_.find(e.id); g != assembly_of_.end()) {
      auto& rec = groupings_[g->second];
      rec.kind = "assembly";
      rec.entity_id = g->second;
      if (rec.name.empty()) rec.name = NameOf(g->second, 2);
      ++rec.bar_occurrences;
    }
    if (const auto g = group_of_.find(e.id); g != group_of_.end()) {
      auto& rec = groupings_[g->second];
      rec.kind = "group";
      rec.entity_id = g->second;
      if (rec.name.empty()) rec.name = NameOf(g->second, 2);
      ++rec.bar_occurrences;
    }
  }

  std::optional<model::Rebar> BuildBar(const StepEntity& bar, const Body& body, const BarInfo& info) {
    const StepEntity& s = *body.solid;
    const bool polygonal = f_.IsType(s, "IFCSWEPTDISKSOLIDPOLYGONAL");
    std::vector<StepValue> a;
    if (!Attrs(s, a, 2)) return std::nullopt;
    const StepEntity* dir = Ref(a[0], s, "Directrix");
    const auto radius = Number(a[1], s, "Radius");
    if (!dir || !radius) return std::nullopt;
    bool bad = false;
    const auto inner = a.size() > 2 ? OptNumber(a[2], s, "InnerRadius", &bad) : std::nullopt;
    const auto sp = a.size() > 3 ? OptNumber(a[3], s, "StartParam", &bad) : std::nullopt;
    const auto ep = a.size() > 4 ? OptNumber(a[4], s, "EndParam", &bad) : std::nullopt;
    const auto fillet = polygonal && a.size() > 5 ? OptNumber(a[5], s, "FilletRadius", &bad) : std::nullopt;
    if (bad) return std::nullopt;
    if (!(*radius > 0.0)) {
      Error(s, "Radius must be positive, found " + Num(*radius));
      return std::nullopt;
    }
    const auto scale = body.X_BimItem.UniformScale();
    const double smax = body.X_BimItem.A.norm() / std::sqrt(3.0);
    const double r_m = *radius * lu_ * scale.value_or(smax);
    if (r_m > kMaxBarRadiusM) {
      Error(s, "Radius " + Num(r_m * 1000) + " mm is not a plausible bar radius (max " +
                   Num(kMaxBarRadiusM * 1000) + " mm)");
      return std::nullopt;
    }
    if (inner) {
      Warn("inner_radius_ignored", f_.Where(s), "InnerRadius given (a tube); the bar is read as solid");
    }
    if (!scale) {
      Warn("nonuniform_mapping", f_.Where(s),
           "mapped item scales non-uniformly: arcs sampled with chord error 0.5 mm, disk radius "
           "from the mean scale");
    }
    // Representation maps are shared by many mapped items: decode each directrix once.
    CurvePath path;
    if (const auto it = curve_cache_.find(dir->id); it != curve_cache_.end()) {
      path = it->second;
    } else {
      if (!Curve(*dir, 0, path)) return std::nullopt;
      curve_cache_.emplace(dir->id, path);
    }
    if (path.empty()) {
      Error(*dir, "directrix has no segments");
      return std::nullopt;
    }
    // StartParam / EndParam.
    const double U = internal::ParamEnd(path);
    const double L = internal::PathLength(path);
    const double tol = 1e-4 * std::max(1.0, std::abs(U));
    std::string treatment;
    if (!sp && !ep) {
      treatment = "absent: whole directrix";
    } else {
      const double S = sp.value_or(0.0);
      const double E = ep.value_or(U);
      if (std::abs(S) <= tol && std::abs(E - U) <= tol) {
        treatment = "the directrix's parameter range: whole directrix";
      } else if (std::abs(S) <= 1e-9 && std::abs(E - 1.0) <= 1e-9) {
        treatment = "0..1 over a longer parameter range (normalised, as Allplan writes): whole directrix";
      } else if (std::abs(S) <= 1e-9 && std::abs(E * lu_ - L) <= std::max(1e-3 * L, 1e-4)) {
        treatment = "0..developed length (length units): whole directrix";
      } else if (S >= -tol && E <= U + tol && E > S) {
        treatment = "inside the directrix's parameter range: trimmed";
        path = internal::TrimPath(path, S, E);
        Warn("trimmed", f_.Where(s),
             "StartParam/EndParam " + Num(S) + " / " + Num(E) + " trim the directrix (range 0 / " +
                 Num(U) + ")");
        if (path.empty()) {
          Error(s, "StartParam/EndParam leave nothing of the directrix");
          return std::nullopt;
        }
      } else {
        treatment = "outside the directrix's parameter range: ignored, whole directrix";
        Warn("params_ignored", f_.Where(s),
             "StartParam/EndParam " + Num(S) + " / " + Num(E) +
                 " do not fit the directrix (parameter range 0 / " + Num(U) +
                 "); the whole directrix is used");
      }
    }
    ++param_counts_[treatment];
    // Into the BIM frame, then into the bar's frame.
    const CurvePath bim = internal::Transform(path, body.X_BimItem, kChordErrorM);
    double gap = 0.0;
    geometry::BentPolyline line = internal::ToBentPolyline(bim, &gap);
    if (gap > 0.5e-3) {
      Warn("directrix_gap", f_.Where(*dir),
           "directrix segments do not join: gap of " + Num(gap * 1000) + " mm, bridged straight");
    }
    if (polygonal && fillet) {
      const double fr = *fillet * lu_ * scale.value_or(smax);
      for (std::size_t k = 1; k + 1 < line.bend_radius_m.size(); ++k) {
        if (line.bend_radius_m[k] == 0.0) line.bend_radius_m[k] = fr;
      }
    }
    if (line.vertices.size() < 2) {
      Error(*dir, "directrix has fewer than 2 distinct points");
      return std::nullopt;
    }
    model::Rebar r;
    r.diameter_m = 2.0 * r_m;
    r.X_CageRebar = BarFrame(line);
    const geometry::RigidTransform X_RebarBim = r.X_CageRebar.inverse();
    for (auto& v : line.vertices) v = X_RebarBim * v;
    r.centerline_Rebar = std::move(line);
    r.shape = internal::ClassifyShape(r.centerline_Rebar, r.diameter_m);
    if (const double misfit = BendMisfit(r.centerline_Rebar); misfit > 1e-6) {
      Warn("bend_radius_reduced", f_.Where(bar),
           "bends overlap on a leg by " + Num(misfit * 1000) + " mm; their radii are reduced");
    }
    (void)info;
    return r;
  }

  // By how much (metres) the tangent lengths of the bends exceed the legs they sit on; rounding
  // in the files leaves nanometres, which BentPolyline absorbs without visible change.
  static double BendMisfit(const geometry::BentPolyline& line) {
    const auto& v = line.vertices;
    const std::size_t n = v.size();
    std::vector<double> t(n, 0.0);
    for (std::size_t i = 1; i + 1 < n; ++i) {
      const double phi = geometry::TurnAngle(line, i);
      if (phi > 1e-9 && phi < kPi - 1e-6) t[i] = line.bend_radius_m[i] * std::tan(phi / 2);
    }
    double worst = 0.0;
    for (std::size_t i = 0; i + 1 < n; ++i) {
      worst = std::max(worst, t[i] + t[i + 1] - (v[i + 1] - v[i]).norm());
    }
    return worst;
  }

  // Frame of a bar: origin at its first point, x along its first leg, z normal to its plane
  // (towards +z of the BIM frame where that is defined).
  static geometry::RigidTransform BarFrame(const geometry::BentPolyline& line) {
    const Vector3d o = line.vertices.front();
    Vector3d x = (line.vertices[1] - o).normalized();
    Vector3d y = Vector3d::Zero();
    double best = 0.0;
    for (const auto& v : line.vertices) {
      const Vector3d d = (v - o) - (v - o).dot(x) * x;
      if (d.norm() > best + 1e-9) {
        best = d.norm();
        y = d;
      }
    }
    Vector3d z;
    if (best > 1e-6) {
      z = x.cross(y.normalized()).normalized();
      if (z.z() < -1e-9 || (std::abs(z.z()) <= 1e-9 && z.y() < 0)) z = -z;
    } else {
      const Vector3d up = std::abs(x.z()) < 0.99 ? Vector3d::UnitZ() : Vector3d::UnitY();
      z = (up - up.dot(x) * x).normalized();
    }
    y = z.cross(x);
    Matrix3d R;
    R.col(0) = x;
    R.col(1) = y;
    R.col(2) = z;
    return geometry::RigidTransform(R, o);
  }

  // Data-quality checks on one occurrence against its bars.
  void CheckQuality(const StepEntity& e, const BarInfo& info, const std::vector<model::Rebar>& bars) {
    const std::string w = f_.Where(e);
    const double d_disk = bars.front().diameter_m;
    const double L = bars.front().length_m();
    const int n = static_cast<int>(bars.size());
    std::optional<double> d_nom;
    if (info.nominal_diameter_raw) d_nom = *info.nominal_diameter_raw * lu_;
    // NominalDiameter vs the swept disk and the exporter's own size.
    if (d_nom) {
      double size_m = 0.0;
      if (!info.size_label.empty()) {
        try {
          size_m = std::stod(info.size_label) * 1e-3;
        } catch (...) {
          size_m = 0.0;
        }
      }
      if (size_m > 0 && size_m < 0.97 * *d_nom && std::abs(*d_nom - d_disk) <= 0.02 * d_disk) {
        Warn("nominal_diameter_outer", w,
             "NominalDiameter " + Num(*d_nom * 1000) + " mm equals the swept-disk diameter, but the "
             "exporter's size is '" + info.size_label + "': NominalDiameter holds the outer (rib) "
             "diameter, not the nominal size; bars are imported with diameter 2r = " +
                 Num(d_disk * 1000) + " mm");
      } else if (std::abs(*d_nom - d_disk) > 0.02 * d_disk) {
        Warn("nominal_diameter_mismatch", w,
             "NominalDiameter " + Num(*d_nom * 1000) + " mm differs from the swept-disk diameter " +
                 Num(d_disk * 1000) + " mm; the disk is used");
      }
    }
    // CrossSectionArea.
    if (info.area_raw) {
      const double d = d_nom.value_or(d_disk);
      const double expect = kPi * d * d / 4.0;
      const double got = *info.area_raw * report_.area_unit_m2;
      auto near = [](double x, double y) { return std::abs(x - y) <= 0.05 * y; };
      if (*info.area_raw == 0.0) {
        Warn("cross_section_area_zero", w, "CrossSectionArea is 0; pi d^2/4 = " +
                                               Num(expect * 1e6) + " mm^2 is what it should be");
      } else if (near(got, expect) || near(got, expect * n)) {
        // consistent (per bar or for the group of bars)
      } else if (near(*info.area_raw * 1e-4, expect)) {
        Warn("cross_section_area_cm2", w,
             "CrossSectionArea " + Num(*info.area_raw) + " is in cm^2, not in the declared area "
             "unit (pi d^2/4 = " + Num(expect * 1e4) + " cm^2)");
      } else if (near(*info.area_raw * 1e-6, expect)) {
        Warn("cross_section_area_mm2", w,
             "CrossSectionArea " + Num(*info.area_raw) + " is in mm^2, not in the declared area unit");
      } else {
        Warn("cross_section_area_mismatch", w,
             "CrossSectionArea " + Num(got * 1e6) + " mm^2 does not match pi d^2/4 = " +
                 Num(expect * 1e6) + " mm^2");
      }
    }
    // BarLength vs developed length.
    if (info.bar_length_raw) {
      const double bl = *info.bar_length_raw * lu_;
      const double rel = std::abs(bl - L) / L;
      if (rel > 0.01) {
        const double feet = *info.bar_length_raw * 0.3048;
        if (std::abs(feet - L) / L <= 0.01) {
          Warn("bar_length_feet", w,
               "BarLength " + Num(*info.bar_length_raw) + " is in feet (" + Num(feet) +
                   " m), not in the length unit; the developed centreline is " + Num(L) + " m");
        } else {
          Warn("bar_length_mismatch", w,
               "BarLength " + Num(bl) + " m differs from the developed centreline length " +
                   Num(L) + " m by " + Num(rel * 100) + " %");
        }
      }
    }
    if (info.pset_count && std::abs(*info.pset_count - n) > 0.5) {
      Warn("count_mismatch", w,
           "property 'Count of bars' says " + Num(*info.pset_count) + " but the geometry has " +
               std::to_string(n) + " bars");
    }
  }

  const StepFile& f_;
  std::string_view source_;
  const IfcImportOptions& options_;
  IfcImportResult& result_;
  IfcImportReport& report_;
  double lu_ = 1e-3;
  double au_ = 1.0;
  bool units_ok_ = false;
  std::string last_error_;
  std::string unsupported_;
  std::set<std::string> seen_;
  std::size_t recorded_ = 0, suppressed_ = 0;
  std::map<std::string, int> warning_counts_;
  std::map<std::string, int> param_counts_;
  std::unordered_map<std::uint64_t, Affine> placement_cache_;
  std::unordered_map<std::uint64_t, CurvePath> curve_cache_;
  std::unordered_set<std::uint64_t> placing_, curving_, mapping_;
  std::unordered_map<std::uint64_t, std::uint64_t> type_of_, material_of_, assembly_of_, group_of_;
  std::unordered_map<std::uint64_t, std::vector<std::uint64_t>> psets_of_;
  std::map<std::uint64_t, IfcGrouping> groupings_;
};

}  // namespace

int IfcImportReport::WarningCount(std::string_view code) const {
  for (const auto& [k, n] : warning_counts) {
    if (k == code) return n;
  }
  return 0;
}

IfcImportResult ImportIfc(std::string_view bytes, std::string_view source_name,
                          const IfcImportOptions& options) {
  IfcImportResult result;
  result.report.source_name = std::string(source_name);
  StepParseOptions po;
  po.max_problems = options.max_problems;
  const StepFile file = StepFile::Parse(bytes, result.problems, po);
  Importer imp(file, source_name, options, result);
  imp.Run();
  imp.Finish();
  return result;
}

IfcImportResult ImportIfcFile(const std::string& path, const IfcImportOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    IfcImportResult r;
    r.report.source_name = path;
    r.problems.push_back({Severity::kError, path, "cannot open the file"});
    return r;
  }
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  std::string bytes(static_cast<std::size_t>(std::max<std::streamoff>(size, 0)), '\0');
  if (size > 0 && !in.read(bytes.data(), size)) {
    IfcImportResult r;
    r.report.source_name = path;
    r.problems.push_back({Severity::kError, path, "cannot read the file"});
    return r;
  }
  const auto slash = path.find_last_of('/');
  return ImportIfc(bytes, slash == std::string::npos ? path : path.substr(slash + 1), options);
}

}  // namespace rebarcell::formats
