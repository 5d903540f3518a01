#include "core/formats/cell_json.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace rebarcell::formats {
namespace {

using json = nlohmann::json;
using kinematics::ArmDescription;
using kinematics::Box;
using kinematics::Capsule;
using kinematics::CellDescription;
using kinematics::Frame;
using kinematics::JointLimits;
using kinematics::ToolDescription;

constexpr double kDegToRad = std::numbers::pi / 180.0;

std::string Escape(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

std::string Child(const std::string& ptr, const std::string& key) {
  return ptr + "/" + Escape(key);
}
std::string Child(const std::string& ptr, std::size_t i) { return ptr + "/" + std::to_string(i); }

std::string Num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// Collects problems while walking the document.
class Reader {
 public:
  explicit Reader(std::vector<Problem>& problems) : problems_(problems) {}

  void Error(const std::string& where, const std::string& message) {
    problems_.push_back({Severity::kError, where, message});
  }

  bool IsObject(const json& v, const std::string& ptr) {
    if (v.is_object()) return true;
    Error(ptr, std::string("expected an object, got ") + v.type_name());
    return false;
  }

  // Reports keys not in `allowed` ("comment" is always allowed).
  void CheckKeys(const json& obj, const std::string& ptr, std::initializer_list<const char*> allowed) {
    if (!obj.is_object()) return;
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      if (it.key() == "comment") continue;
      bool ok = false;
      for (const char* a : allowed) ok = ok || it.key() == a;
      if (!ok) Error(Child(ptr, it.key()), "unknown field '" + it.key() + "'");
    }
  }

  const json* Member(const json& obj, const char* key, const std::string& ptr, bool required = true) {
    if (!obj.is_object()) return nullptr;
    auto it = obj.find(key);
    if (it == obj.end()) {
      if (required) Error(Child(ptr, key), std::string("missing required field '") + key + "'");
      return nullptr;
    }
    return &*it;
  }

  bool Number(const json& v, const std::string& ptr, double& out) {
    if (!v.is_number()) {
      Error(ptr, std::string("expected a number, got ") + v.type_name());
      return false;
    }
    out = v.get<double>();
    if (!std::isfinite(out)) {
      Error(ptr, "number is not finite");
      return false;
    }
    return true;
  }

  bool Number(const json& obj, const char* key, const std::string& ptr, double& out,
              bool required = true) {
    const json* v = Member(obj, key, ptr, required);
    return v && Number(*v, Child(ptr, key), out);
  }

  bool String(const json& obj, const char* key, const std::string& ptr, std::string& out,
              bool required = true) {
    const json* v = Member(obj, key, ptr, required);
    if (!v) return false;
    if (!v->is_string()) {
      Error(Child(ptr, key), std::string("expected a string, got ") + v->type_name());
      return false;
    }
    out = v->get<std::string>();
    return true;
  }

  // An array of exactly n numbers.
  bool Numbers(const json& v, const std::string& ptr, std::size_t n, double* out) {
    if (!v.is_array() || v.size() != n) {
      Error(ptr, "expected an array of " + std::to_string(n) + " numbers");
      return false;
    }
    bool ok = true;
    for (std::size_t i = 0; i < n; ++i) ok = Number(v[i], Child(ptr, i), out[i]) && ok;
    return ok;
  }

  bool Numbers(const json& obj, const char* key, const std::string& ptr, std::size_t n,
               double* out, bool required = true) {
    const json* v = Member(obj, key, ptr, required);
    return v && Numbers(*v, Child(ptr, key), n, out);
  }

  bool Vec3(const json& obj, const char* key, const std::string& ptr, Eigen::Vector3d& out,
            bool required = true) {
    double a[3];
    if (!Numbers(obj, key, ptr, 3, a, required)) return false;
    out = Eigen::Vector3d(a[0], a[1], a[2]);
    return true;
  }

  bool Positive(double v, const std::string& ptr, const char* what) {
    if (v > 0.0) return true;
    Error(ptr, std::string(what) + " must be > 0, got " + Num(v));
    return false;
  }

  // {"xyz_m": [..], "rpy_deg": [..]}; rpy as in URDF: R = Rz(yaw) Ry(pitch) Rx(roll).
  bool Pose(const json& v, const std::string& ptr, geometry::RigidTransform& out) {
    if (!IsObject(v, ptr)) return false;
    CheckKeys(v, ptr, {"xyz_m", "rpy_deg"});
    Eigen::Vector3d xyz, rpy;
    const bool a = Vec3(v, "xyz_m", ptr, xyz);
    const bool b = Vec3(v, "rpy_deg", ptr, rpy);
    if (!a || !b) return false;
    rpy *= kDegToRad;
    out = geometry::RigidTransform(
        geometry::RotZ(rpy.z()) * geometry::RotY(rpy.y()) * geometry::RotX(rpy.x()), xyz);
    return true;
  }

  bool Pose(const json& obj, const char* key, const std::string& ptr,
            geometry::RigidTransform& out) {
    const json* v = Member(obj, key, ptr);
    return v && Pose(*v, Child(ptr, key), out);
  }

  bool FrameName(const json& obj, const std::string& ptr, std::set<Frame> allowed, Frame& out) {
    std::string name;
    if (!String(obj, "frame", ptr, name)) return false;
    auto f = kinematics::FrameFromString(name);
    if (!f || !allowed.count(*f)) {
      std::string list;
      for (Frame a : allowed) list += std::string(list.empty() ? "" : ", ") + ToString(a);
      Error(Child(ptr, "frame"), "frame '" + name + "' is not one of: " + list);
      return false;
    }
    out = *f;
    return true;
  }

  void Capsules(const json& obj, const std::string& ptr, const std::set<Frame>& frames,
                std::vector<Capsule>& out, bool required) {
    const json* arr = Member(obj, "capsules", ptr, required);
    if (!arr) return;
    const std::string p = Child(ptr, "capsules");
    if (!arr->is_array()) {
      Error(p, "expected an array");
      return;
    }
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const json& c = (*arr)[i];
      const std::string pi = Child(p, i);
      if (!IsObject(c, pi)) continue;
      CheckKeys(c, pi, {"name", "frame", "p0_m", "p1_m", "radius_m"});
      Capsule cap;
      bool ok = String(c, "name", pi, cap.name);
      ok = FrameName(c, pi, frames, cap.frame) && ok;
      ok = Vec3(c, "p0_m", pi, cap.p0) && ok;
      ok = Vec3(c, "p1_m", pi, cap.p1) && ok;
      if (Number(c, "radius_m", pi, cap.radius_m)) {
        ok = Positive(cap.radius_m, Child(pi, "radius_m"), "radius") && ok;
      } else {
        ok = false;
      }
      if (ok) out.push_back(cap);
    }
  }

  // Boxes; with `frames` empty, boxes are static (Cell frame, no "frame" field).
  void Boxes(const json& obj, const char* key, const std::string& ptr,
             const std::set<Frame>& frames, std::vector<Box>& out, bool required) {
    const json* arr = Member(obj, key, ptr, required);
    if (!arr) return;
    const std::string p = Child(ptr, key);
    if (!arr->is_array()) {
      Error(p, "expected an array");
      return;
    }
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const json& b = (*arr)[i];
      const std::string pi = Child(p, i);
      if (!IsObject(b, pi)) continue;
      if (frames.empty()) {
        CheckKeys(b, pi, {"name", "center", "size_m"});
      } else {
        CheckKeys(b, pi, {"name", "frame", "center", "size_m"});
      }
      Box box;
      bool ok = String(b, "name", pi, box.name);
      if (!frames.empty()) ok = FrameName(b, pi, frames, box.frame) && ok;
      ok = Pose(b, "center", pi, box.X_FrameBox) && ok;
      if (Vec3(b, "size_m", pi, box.size_m)) {
        for (int k = 0; k < 3; ++k) {
          ok = Positive(box.size_m[k], Child(Child(pi, "size_m"), k), "box size") && ok;
        }
      } else {
        ok = false;
      }
      if (ok) out.push_back(box);
    }
  }

 private:
  std::vector<Problem>& problems_;
};

const std::set<Frame> kArmFrames = {Frame::kBase,  Frame::kLink1, Frame::kLink2, Frame::kLink3,
                                    Frame::kLink4, Frame::kLink5, Frame::kLink6};
const std::set<Frame> kToolFrames = {Frame::kTool0, Frame::kTcp};
const std::set<Frame> kGantryFrames = {Frame::kBridge, Frame::kGantry};

std::optional<ArmDescription> ReadArm(Reader& rd, const json& a, const std::string& ptr) {
  if (!rd.IsObject(a, ptr)) return std::nullopt;
  rd.CheckKeys(a, ptr, {"model", "opw", "joints", "link_6_to_tool0", "collision"});
  ArmDescription arm;
  bool ok = rd.String(a, "model", ptr, arm.model);
  // OPW parameters.
  if (const json* o = rd.Member(a, "opw", ptr)) {
    const std::string po = Child(ptr, "opw");
    if (rd.IsObject(*o, po)) {
      rd.CheckKeys(*o, po, {"a1_m", "a2_m", "b_m", "c1_m", "c2_m", "c3_m", "c4_m", "offsets_deg", "signs"});
      auto& p = arm.opw;
      ok = rd.Number(*o, "a1_m", po, p.a1) && ok;
      ok = rd.Number(*o, "a2_m", po, p.a2) && ok;
      ok = rd.Number(*o, "b_m", po, p.b) && ok;
      ok = rd.Number(*o, "c1_m", po, p.c1) && ok;
      ok = rd.Number(*o, "c2_m", po, p.c2) && ok;
      ok = rd.Number(*o, "c3_m", po, p.c3) && ok;
      ok = rd.Number(*o, "c4_m", po, p.c4) && ok;
      if (ok && !(p.c2 > 0)) {
        rd.Error(Child(po, "c2_m"), "c2 (lower arm length) must be > 0");
        ok = false;
      }
      if (ok && !(p.a2 * p.a2 + p.c3 * p.c3 > 0)) {
        rd.Error(Child(po, "c3_m"), "a2 and c3 cannot both be 0");
        ok = false;
      }
      double offs[6], signs[6];
      if (rd.Numbers(*o, "offsets_deg", po, 6, offs)) {
        for (int j = 0; j < 6; ++j) arm.opw.offsets_rad[j] = offs[j] * kDegToRad;
      } else {
        ok = false;
      }
      if (rd.Numbers(*o, "signs", po, 6, signs)) {
        for (int j = 0; j < 6; ++j) {
          if (signs[j] != 1.0 && signs[j] != -1.0) {
            rd.Error(Child(Child(po, "signs"), j), "sign must be 1 or -1, got " + Num(signs[j]));
            ok = false;
          } else {
            arm.opw.signs[j] = static_cast<int>(signs[j]);
          }
        }
      } else {
        ok = false;
      }
    } else {
      ok = false;
    }
  } else {
    ok = false;
  }
  // URDF joints.
  if (const json* js = rd.Member(a, "joints", ptr)) {
    const std::string pj = Child(ptr, "joints");
    if (!js->is_array() || js->size() != 6) {
      rd.Error(pj, "expected an array of 6 joints");
      ok = false;
    } else {
      for (std::size_t j = 0; j < 6; ++j) {
        const json& jo = (*js)[j];
        const std::string p = Child(pj, j);
        if (!rd.IsObject(jo, p)) {
          ok = false;
          continue;
        }
        rd.CheckKeys(jo, p, {"name", "origin", "axis", "lower_deg", "upper_deg", "speed_deg_per_s",
                             "acceleration_deg_per_s2"});
        auto& joint = arm.joints[j];
        ok = rd.String(jo, "name", p, joint.name) && ok;
        ok = rd.Pose(jo, "origin", p, joint.X_ParentJoint) && ok;
        if (rd.Vec3(jo, "axis", p, joint.axis)) {
          if (std::abs(joint.axis.norm() - 1.0) > 1e-9) {
            rd.Error(Child(p, "axis"), "axis must be a unit vector, |axis| = " + Num(joint.axis.norm()));
            ok = false;
          }
        } else {
          ok = false;
        }
        double lo = 0, hi = 0, v = 0, acc = 0;
        const bool got = rd.Number(jo, "lower_deg", p, lo) & rd.Number(jo, "upper_deg", p, hi) &
                         rd.Number(jo, "speed_deg_per_s", p, v) &
                         rd.Number(jo, "acceleration_deg_per_s2", p, acc);
        if (!got) {
          ok = false;
          continue;
        }
        if (!(lo < hi)) {
          rd.Error(Child(p, "upper_deg"), "upper limit " + Num(hi) + " must be > lower " + Num(lo));
          ok = false;
        }
        ok = rd.Positive(v, Child(p, "speed_deg_per_s"), "speed") && ok;
        ok = rd.Positive(acc, Child(p, "acceleration_deg_per_s2"), "acceleration") && ok;
        joint.limits = JointLimits{lo * kDegToRad, hi * kDegToRad, v * kDegToRad, acc * kDegToRad};
      }
    }
  } else {
    ok = false;
  }
  ok = rd.Pose(a, "link_6_to_tool0", ptr, arm.X_Link6Tool0) && ok;
  if (const json* c = rd.Member(a, "collision", ptr)) {
    const std::string pc = Child(ptr, "collision");
    if (rd.IsObject(*c, pc)) {
      rd.CheckKeys(*c, pc, {"capsules", "boxes"});
      rd.Capsules(*c, pc, kArmFrames, arm.capsules, true);
      rd.Boxes(*c, "boxes", pc, kArmFrames, arm.boxes, true);
    }
  } else {
    ok = false;
  }
  if (ok) {
    const double mismatch = kinematics::UrdfOpwMismatch(arm);
    if (!(mismatch <= 1e-9)) {
      rd.Error(Child(ptr, "joints"),
               "URDF joints and OPW parameters disagree: tool0 differs by up to " + Num(mismatch) +
                   " (m or rotation-matrix entry); they must describe the same arm");
      ok = false;
    }
  }
  if (!ok) return std::nullopt;
  return arm;
}

std::optional<ToolDescription> ReadTool(Reader& rd, const json& t, const std::string& ptr,
                                        const std::string& name) {
  if (!rd.IsObject(t, ptr)) return std::nullopt;
  rd.CheckKeys(t, ptr, {"kind", "tcp", "linear_approach_m", "capsules", "boxes"});
  ToolDescription tool;
  tool.name = name;
  std::string kind;
  bool ok = rd.String(t, "kind", ptr, kind);
  if (ok) {
    if (kind == "gripper") tool.kind = kinematics::ToolKind::kGripper;
    else if (kind == "tying_tool") tool.kind = kinematics::ToolKind::kTyingTool;
    else {
      rd.Error(Child(ptr, "kind"), "kind '" + kind + "' is not 'gripper' or 'tying_tool'");
      ok = false;
    }
  }
  ok = rd.Pose(t, "tcp", ptr, tool.X_Tool0Tcp) && ok;
  if (rd.Number(t, "linear_approach_m", ptr, tool.linear_approach_m)) {
    if (tool.linear_approach_m < 0) {
      rd.Error(Child(ptr, "linear_approach_m"), "must be >= 0");
      ok = false;
    }
  } else {
    ok = false;
  }
  rd.Capsules(t, ptr, kToolFrames, tool.capsules, true);
  rd.Boxes(t, "boxes", ptr, kToolFrames, tool.boxes, false);
  if (!ok) return std::nullopt;
  return tool;
}

bool InRange(Reader& rd, double v, double lo, double hi, const std::string& ptr, const char* what,
             const char* unit) {
  if (v >= lo && v <= hi) return true;
  rd.Error(ptr, std::string(what) + " " + Num(v) + " " + unit + " is outside [" + Num(lo) + ", " +
                    Num(hi) + "]");
  return false;
}

}  // namespace

CellReadResult ReadCellJson(std::string_view text) {
  CellReadResult result;
  Reader rd(result.problems);
  json doc;
  try {
    doc = json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number like 1e400
    rd.Error("", std::string("not valid JSON: ") + e.what());
    return result;
  }
  if (!rd.IsObject(doc, "")) return result;
  rd.CheckKeys(doc, "", {"format", "format_version", "name", "arms", "tools", "gantry", "robots",
                         "safe_position", "self_collision_skip", "table", "fixture",
                         "static_boxes", "extends"});
  if (doc.contains("extends")) {
    rd.Error("/extends", "'extends' names a base cell file; it is resolved only when the cell is "
                         "read from a file (ReadCellJsonFile, rebarcell --cell FILE)");
    return result;
  }
  CellDescription cell;
  std::string format;
  if (rd.String(doc, "format", "", format) && format != "rebarcell.cell") {
    rd.Error("/format", "format must be 'rebarcell.cell', got '" + format + "'");
  }
  double version = 0;
  if (rd.Number(doc, "format_version", "", version) && version != 1) {
    rd.Error("/format_version", "unsupported format_version " + Num(version) + " (this reader: 1)");
  }
  rd.String(doc, "name", "", cell.name);

  // Arms and tools by name.
  std::map<std::string, std::optional<ArmDescription>> arms;
  if (const json* a = rd.Member(doc, "arms", "")) {
    if (rd.IsObject(*a, "/arms")) {
      for (auto it = a->begin(); it != a->end(); ++it) {
        arms[it.key()] = ReadArm(rd, it.value(), Child("/arms", it.key()));
      }
    }
  }
  std::map<std::string, std::optional<ToolDescription>> tools;
  if (const json* t = rd.Member(doc, "tools", "")) {
    if (rd.IsObject(*t, "/tools")) {
      for (auto it = t->begin(); it != t->end(); ++it) {
        tools[it.key()] = ReadTool(rd, it.value(), Child("/tools", it.key()), it.key());
      }
    }
  }

  // Gantry (shared by the three systems).
  kinematics::GantryDescription gantry;
  if (const json* g = rd.Member(doc, "gantry", "")) {
    const std::string pg = "/gantry";
    if (rd.IsObject(*g, pg)) {
      rd.CheckKeys(*g, pg, {"travel", "speed_m_per_s", "acceleration_m_per_s2",
                            "min_x_separation_m", "gantry_to_base", "boxes"});
      if (const json* tr = rd.Member(*g, "travel", pg)) {
        const std::string pt = Child(pg, "travel");
        if (rd.IsObject(*tr, pt)) {
          rd.CheckKeys(*tr, pt, {"x_m", "y_m", "z_m"});
          const char* keys[3] = {"x_m", "y_m", "z_m"};
          for (int k = 0; k < 3; ++k) {
            double lim[2];
            if (rd.Numbers(*tr, keys[k], pt, 2, lim)) {
              if (!(lim[0] < lim[1])) {
                rd.Error(Child(pt, keys[k]), "travel [" + Num(lim[0]) + ", " + Num(lim[1]) +
                                                 "] must have min < max");
              }
              gantry.axes[k].lower = lim[0];
              gantry.axes[k].upper = lim[1];
            }
          }
        }
      }
      double v[3], acc[3];
      if (rd.Numbers(*g, "speed_m_per_s", pg, 3, v)) {
        for (int k = 0; k < 3; ++k) {
          rd.Positive(v[k], Child(Child(pg, "speed_m_per_s"), k), "speed");
          gantry.axes[k].max_speed = v[k];
        }
      }
      if (rd.Numbers(*g, "acceleration_m_per_s2", pg, 3, acc)) {
        for (int k = 0; k < 3; ++k) {
          rd.Positive(acc[k], Child(Child(pg, "acceleration_m_per_s2"), k), "acceleration");
          gantry.axes[k].max_acceleration = acc[k];
        }
      }
      if (rd.Number(*g, "min_x_separation_m", pg, cell.min_gantry_x_separation_m) &&
          cell.min_gantry_x_separation_m < 0) {
        rd.Error(Child(pg, "min_x_separation_m"), "must be >= 0");
      }
      rd.Pose(*g, "gantry_to_base", pg, gantry.X_GantryBase);
      rd.Boxes(*g, "boxes", pg, kGantryFrames, gantry.boxes, true);
    }
  }

  // Robots.
  if (const json* rs = rd.Member(doc, "robots", "")) {
    if (!rs->is_array() || rs->size() != kinematics::kNumRobots) {
      rd.Error("/robots", "expected an array of exactly 3 robots");
    } else {
      for (std::size_t r = 0; r < rs->size(); ++r) {
        const json& ro = (*rs)[r];
        const std::string pr = Child("/robots", r);
        if (!rd.IsObject(ro, pr)) continue;
        rd.CheckKeys(ro, pr, {"name", "role", "arm", "tool", "home", "gantry_to_base"});
        auto& robot = cell.robots[r];
        robot.gantry = gantry;
        // A robot may be mounted turned on its gantry (robot 3 faces robot 1): its own
        // gantry_to_base replaces the gantry's.
        if (ro.contains("gantry_to_base")) rd.Pose(ro, "gantry_to_base", pr, robot.gantry.X_GantryBase);
        rd.String(ro, "name", pr, robot.name);
        std::string role, arm_name, tool_name;
        if (rd.String(ro, "role", pr, role)) {
          if (role == "place") robot.role = kinematics::RobotRole::kPlace;
          else if (role == "tie") robot.role = kinematics::RobotRole::kTie;
          else rd.Error(Child(pr, "role"), "role '" + role + "' is not 'place' or 'tie'");
        }
        if (rd.String(ro, "arm", pr, arm_name)) {
          auto it = arms.find(arm_name);
          if (it == arms.end()) rd.Error(Child(pr, "arm"), "no arm '" + arm_name + "' in /arms");
          else if (it->second) robot.arm = *it->second;
        }
        if (rd.String(ro, "tool", pr, tool_name)) {
          auto it = tools.find(tool_name);
          if (it == tools.end()) rd.Error(Child(pr, "tool"), "no tool '" + tool_name + "' in /tools");
          else if (it->second) robot.tool = *it->second;
        }
        if (const json* h = rd.Member(ro, "home", pr)) {
          const std::string ph = Child(pr, "home");
          if (rd.IsObject(*h, ph)) {
            rd.CheckKeys(*h, ph, {"gantry_xyz_m", "arm_deg"});
            double g[3], q[6];
            if (rd.Numbers(*h, "gantry_xyz_m", ph, 3, g)) {
              for (int k = 0; k < 3; ++k) robot.home[k] = g[k];
            }
            if (rd.Numbers(*h, "arm_deg", ph, 6, q)) {
              for (int k = 0; k < 6; ++k) robot.home[3 + k] = q[k] * kDegToRad;
            }
          }
        }
      }
    }
  }

  // Safe-position rule.
  if (const json* s = rd.Member(doc, "safe_position", "")) {
    const std::string ps = "/safe_position";
    if (rd.IsObject(*s, ps)) {
      rd.CheckKeys(*s, ps, {"outer_robots_x", "middle_robot_x", "gantry_y_m", "gantry_z_m", "arm_deg"});
      std::string outer, middle;
      if (rd.String(*s, "outer_robots_x", ps, outer) && outer != "keep") {
        rd.Error(Child(ps, "outer_robots_x"), "only 'keep' is supported, got '" + outer + "'");
      }
      if (rd.String(*s, "middle_robot_x", ps, middle) && middle != "midpoint_of_outer") {
        rd.Error(Child(ps, "middle_robot_x"),
                 "only 'midpoint_of_outer' is supported, got '" + middle + "'");
      }
      rd.Number(*s, "gantry_y_m", ps, cell.safe.gantry_y_m);
      rd.Number(*s, "gantry_z_m", ps, cell.safe.gantry_z_m);
      double q[6];
      if (rd.Numbers(*s, "arm_deg", ps, 6, q)) {
        for (int k = 0; k < 6; ++k) cell.safe.arm_q[k] = q[k] * kDegToRad;
      }
    }
  }

  // Self-collision skip pairs.
  if (const json* sk = rd.Member(doc, "self_collision_skip", "")) {
    const std::string pk = "/self_collision_skip";
    if (!sk->is_array()) {
      rd.Error(pk, "expected an array of [frame, frame] pairs");
    } else {
      for (std::size_t i = 0; i < sk->size(); ++i) {
        const json& pair = (*sk)[i];
        const std::string pi = Child(pk, i);
        if (!pair.is_array() || pair.size() != 2 || !pair[0].is_string() || !pair[1].is_string()) {
          rd.Error(pi, "expected a pair of frame names");
          continue;
        }
        auto a = kinematics::FrameFromString(pair[0].get<std::string>());
        auto b = kinematics::FrameFromString(pair[1].get<std::string>());
        if (!a) rd.Error(Child(pi, 0), "unknown frame '" + pair[0].get<std::string>() + "'");
        if (!b) rd.Error(Child(pi, 1), "unknown frame '" + pair[1].get<std::string>() + "'");
        if (a && b) cell.self_collision_skip.emplace_back(*a, *b);
      }
    }
  }

  // Table.
  if (const json* t = rd.Member(doc, "table", "")) {
    const std::string pt = "/table";
    if (rd.IsObject(*t, pt)) {
      rd.CheckKeys(*t, pt, {"top_center_xyz_m", "size_m", "spacer_height_m",
                            "reference_cage_origin_xyz_m"});
      rd.Vec3(*t, "top_center_xyz_m", pt, cell.table.top_center_m);
      if (rd.Vec3(*t, "size_m", pt, cell.table.size_m)) {
        for (int k = 0; k < 3; ++k) {
          rd.Positive(cell.table.size_m[k], Child(Child(pt, "size_m"), k), "table size");
        }
      }
      if (rd.Number(*t, "spacer_height_m", pt, cell.table.spacer_height_m) &&
          cell.table.spacer_height_m < 0) {
        rd.Error(Child(pt, "spacer_height_m"), "must be >= 0");
      }
      rd.Vec3(*t, "reference_cage_origin_xyz_m", pt, cell.table.reference_cage_origin_m);
    }
  }

  // Fixture.
  if (const json* f = rd.Member(doc, "fixture", "")) {
    const std::string pf = "/fixture";
    if (rd.IsObject(*f, pf)) {
      rd.CheckKeys(*f, pf, {"pose", "supports"});
      rd.Pose(*f, "pose", pf, cell.fixture.X_CellFixture);
      rd.Boxes(*f, "supports", pf, {}, cell.fixture.supports, true);
    }
  }
  rd.Boxes(doc, "static_boxes", "", {}, cell.static_boxes, false);

  if (HasErrors(result.problems)) return result;

  // Whole-cell checks that need everything above: home and safe position.
  const kinematics::CellModel model(cell);
  const kinematics::CellQ home = model.home();
  for (const auto& v : model.CheckState(home)) {
    const int r = v.kind == kinematics::StateViolation::Kind::kGantryOrder ? v.robot
                                                                            : v.joint / kinematics::kDofPerRobot;
    std::string where = Child(Child("/robots", static_cast<std::size_t>(r)), "home");
    if (v.kind != kinematics::StateViolation::Kind::kGantryOrder) {
      const int j = v.joint % kinematics::kDofPerRobot;
      where = j < 3 ? Child(Child(where, "gantry_xyz_m"), static_cast<std::size_t>(j))
                    : Child(Child(where, "arm_deg"), static_cast<std::size_t>(j - 3));
    } else {
      where = Child(where, "gantry_xyz_m") + "/0";
    }
    rd.Error(where, "home: " + v.message);
  }
  for (int r = 0; r < kinematics::kNumRobots; ++r) {
    const auto& axes = cell.robots[r].gantry.axes;
    InRange(rd, cell.safe.gantry_y_m, axes[1].lower, axes[1].upper, "/safe_position/gantry_y_m",
            "safe gantry y", "m");
    InRange(rd, cell.safe.gantry_z_m, axes[2].lower, axes[2].upper, "/safe_position/gantry_z_m",
            "safe gantry z", "m");
    const auto& arm = model.opw_arm(r);
    for (int j = 0; j < 6; ++j) {
      InRange(rd, cell.safe.arm_q[j], arm.lower_rad[j], arm.upper_rad[j],
              "/safe_position/arm_deg/" + std::to_string(j), "safe arm joint", "rad");
    }
    if (HasErrors(result.problems)) break;  // same limits for every robot: say it once
  }
  if (HasErrors(result.problems)) return result;
  result.cell = std::move(cell);
  return result;
}

namespace {

// The text of the cell file at `path` with its "extends" chain resolved: the base file (a path
// relative to this file) with this file laid over it as a JSON merge patch (RFC 7386: objects
// merge, everything else, arrays too, replaces). A file without "extends", or that is not a JSON
// object, comes back unchanged for ReadCellJson to judge. nullopt and a problem when a file
// cannot be read or a base is not valid JSON.
std::optional<std::string> ResolvedCellText(const std::string& path, int depth,
                                            std::vector<Problem>& problems) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    problems.push_back({Severity::kError, depth == 0 ? "" : "/extends", "cannot open cell file '" + path + "'"});
    return std::nullopt;
  }
  std::ostringstream s;
  s << in.rdbuf();
  const json doc = json::parse(s.str(), nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("extends")) {
    if (depth > 0 && (doc.is_discarded() || !doc.is_object())) {
      problems.push_back({Severity::kError, "/extends", "base cell file '" + path + "' is not a JSON object"});
      return std::nullopt;
    }
    return s.str();
  }
  const json& base_name = doc["extends"];
  if (!base_name.is_string()) {
    problems.push_back({Severity::kError, "/extends", "extends must be the path of a base cell file"});
    return std::nullopt;
  }
  constexpr int kMaxDepth = 8;
  if (depth >= kMaxDepth) {
    problems.push_back({Severity::kError, "/extends", "more than " + std::to_string(kMaxDepth) +
                                                          " bases in a row at '" + path + "' (a cycle?)"});
    return std::nullopt;
  }
  const std::string base_path =
      (std::filesystem::path(path).parent_path() / base_name.get<std::string>()).string();
  const std::optional<std::string> base_text = ResolvedCellText(base_path, depth + 1, problems);
  if (!base_text) return std::nullopt;
  json merged = json::parse(*base_text, nullptr, /*allow_exceptions=*/false);
  if (merged.is_discarded()) {
    problems.push_back({Severity::kError, "/extends", "base cell file '" + base_path + "' is not valid JSON"});
    return std::nullopt;
  }
  json patch = doc;
  patch.erase("extends");
  merged.merge_patch(patch);
  return merged.dump();
}

}  // namespace

CellFileText ReadCellFileText(const std::string& path) {
  CellFileText out;
  out.text = ResolvedCellText(path, 0, out.problems);
  return out;
}

CellReadResult ReadCellJsonFile(const std::string& path) {
  CellFileText text = ReadCellFileText(path);
  if (!text.text) return CellReadResult{std::nullopt, std::move(text.problems)};
  return ReadCellJson(*text.text);
}

kinematics::CellModel LoadCellModel(const std::string& path) {
  CellReadResult r = ReadCellJsonFile(path);
  if (!r.cell) {
    std::string msg = "invalid cell file '" + path + "':";
    for (const Problem& p : r.problems) {
      if (p.severity == Severity::kError) msg += "\n  " + (p.where.empty() ? "(file)" : p.where) + ": " + p.message;
    }
    throw std::runtime_error(msg);
  }
  return kinematics::CellModel(std::move(*r.cell));
}

}  // namespace rebarcell::formats
