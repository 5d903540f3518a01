#include "core/formats/plan_json.h"

#include <algorithm>
#include <charconv>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <utility>

#include "core/formats/json_internal.h"

namespace rebarcell::formats {

namespace {

using internal::json;
using internal::HashText;
using internal::PointerToken;
using internal::Reader;
using internal::Writer;
using planning::kCellDof;
using planning::kRobotDof;

constexpr std::string_view kHashKey = ",\"content_hash\":\"";

const char* JointUnit(int j) { return j % kRobotDof < 3 ? "m" : "rad"; }

void WriteSegment(Writer& w, const PlanJsonSegment& s) {
  w.Raw("{");
  w.Key("kind", true);
  w.String(planning::ToString(s.kind));
  w.Key("motion");
  w.String(planning::ToString(s.motion));
  w.Key("tie_id");
  w.OptId(s.tie);
  w.Key("robot");
  if (s.robot) w.Int(*s.robot + 1); else w.Null();
  w.Key("gripping");
  w.Raw("[");
  for (std::size_t i = 0; i < s.gripping.size(); ++i) {
    if (i) w.Raw(",");
    w.Int(s.gripping[i] + 1);
  }
  w.Raw("]");
  w.Key("bar_in_place");
  w.Bool(s.bar_in_place);
  w.Key("tie_contact");
  w.Bool(s.tie_contact);
  w.Key("dwell_waypoint");
  if (s.dwell_waypoint) w.Int(*s.dwell_waypoint); else w.Null();
  w.Key("dwell_s");
  w.Number(s.dwell_s);
  // The waypoints as columns: times, the configuration at the first waypoint, the joints that
  // leave it somewhere in the segment and their values at every waypoint, and the bar's pose
  // (once when it stays put, which it does while it lies in the fixture or in its place).
  const std::vector<PlanJsonWaypoint>& wps = s.waypoints;
  w.Key("t_s");
  w.Raw("[");
  for (std::size_t i = 0; i < wps.size(); ++i) {
    if (i) w.Raw(",");
    w.Number(wps[i].t_s);
  }
  w.Raw("]");
  std::vector<int> moving;
  for (int j = 0; j < kCellDof && !wps.empty(); ++j) {
    for (const PlanJsonWaypoint& p : wps) {
      if (p.q[j] != wps.front().q[j]) {
        moving.push_back(j);
        break;
      }
    }
  }
  w.Key("q_first");
  if (wps.empty()) {
    w.Null();
  } else {
    w.Raw("[");
    for (int j = 0; j < kCellDof; ++j) {
      if (j) w.Raw(",");
      w.Number(wps.front().q[j]);
    }
    w.Raw("]");
  }
  w.Key("moving");
  w.Raw("[");
  for (std::size_t k = 0; k < moving.size(); ++k) {
    if (k) w.Raw(",");
    w.Int(moving[k]);
  }
  w.Raw("]");
  w.Key("q_moving");
  w.Raw("[");
  for (std::size_t i = 0; i < wps.size(); ++i) {
    if (i) w.Raw(",");
    w.Raw("[");
    for (std::size_t k = 0; k < moving.size(); ++k) {
      if (k) w.Raw(",");
      w.Number(wps[i].q[moving[k]]);
    }
    w.Raw("]");
  }
  w.Raw("]");
  auto pose = [&w](const PlanJsonWaypoint& p) {
    w.Raw("{");
    w.Key("xyz_m", true);
    w.Raw("[");
    for (int j = 0; j < 3; ++j) {
      if (j) w.Raw(",");
      w.Number(p.bar_xyz_m[j]);
    }
    w.Raw("]");
    w.Key("quat_wxyz");
    w.Raw("[");
    for (int j = 0; j < 4; ++j) {
      if (j) w.Raw(",");
      w.Number(p.bar_quat_wxyz[j]);
    }
    w.Raw("]}");
  };
  const bool bar_still =
      !wps.empty() && std::all_of(wps.begin(), wps.end(), [&](const PlanJsonWaypoint& p) {
        return p.bar_xyz_m == wps.front().bar_xyz_m && p.bar_quat_wxyz == wps.front().bar_quat_wxyz;
      });
  w.Key("bar");
  if (bar_still) {
    pose(wps.front());
  } else {
    w.Raw("[");
    for (std::size_t i = 0; i < wps.size(); ++i) {
      if (i) w.Raw(",");
      pose(wps[i]);
    }
    w.Raw("]");
  }
  w.Raw("}");
}

void WriteBar(Writer& w, const PlanJsonBar& b) {
  w.Raw("{");
  w.Key("bar_id", true);
  w.Int(b.bar.value());
  w.Key("mark");
  w.String(b.mark);
  w.Key("status");
  w.String(planning::ToString(b.status));
  w.Key("message");
  w.String(b.message);
  w.Key("seed");
  w.UInt(b.seed);
  w.Key("failed_tie");
  w.OptId(b.failed_tie);
  w.Key("failed_waypoint");
  if (b.failed_waypoint) w.Int(*b.failed_waypoint); else w.Null();
  w.Key("blocking_bar");
  w.OptId(b.blocking_bar);
  w.Key("reused");
  w.Bool(b.reused);
  w.Key("cycle_time_s");
  w.Number(b.cycle_time_s);
  w.Key("tying_time_s");
  w.Number(b.tying_time_s);
  w.Key("segments");
  w.Raw("[");
  for (std::size_t i = 0; i < b.segments.size(); ++i) {
    if (i) w.Raw(",");
    WriteSegment(w, b.segments[i]);
  }
  w.Raw("]");
  w.Key("tie_events");
  w.Raw("[");
  for (std::size_t i = 0; i < b.tie_events.size(); ++i) {
    if (i) w.Raw(",");
    w.Raw("{");
    w.Key("tie_id", true);
    w.Int(b.tie_events[i].tie.value());
    w.Key("t_s");
    w.Number(b.tie_events[i].t_s);
    w.Key("dwell_s");
    w.Number(b.tie_events[i].dwell_s);
    w.Raw("}");
  }
  w.Raw("]}");
}

// Everything before `"content_hash"` (the hashed prefix), ending with the comma.
std::string HashedPrefix(const PlanDocument& doc) {
  Writer w;
  w.Raw("{");
  w.Key("format", true);
  w.String(kPlanFormatId);
  w.Key("version");
  w.Int(kPlanFormatVersion);
  w.Key("cell");
  w.Raw("{");
  w.Key("name", true);
  w.String(doc.cell_name);
  w.Key("hash");
  w.String(doc.cell_hash);
  w.Raw("}");
  w.Key("cage");
  w.Raw("{");
  w.Key("name", true);
  w.String(doc.cage_name);
  w.Key("hash");
  w.String(doc.cage_hash);
  w.Raw("}");
  w.Key("seed");
  w.UInt(doc.seed);
  w.Key("joints");
  w.Raw("[");
  for (int j = 0; j < kCellDof; ++j) {
    if (j) w.Raw(",");
    w.Raw("{");
    w.Key("name", true);
    w.String(doc.joint_names[j]);
    w.Key("unit");
    w.String(JointUnit(j));
    w.Raw("}");
  }
  w.Raw("]");
  w.Key("timing");
  w.Raw("{");
  w.Key("speed_override", true);
  w.Number(doc.timing.speed_override);
  w.Key("tie_dwell_s");
  w.Number(doc.timing.tie_dwell_s);
  w.Raw("}");
  w.Key("bars");
  w.Raw("[");
  for (std::size_t i = 0; i < doc.bars.size(); ++i) {
    if (i) w.Raw(",\n");
    WriteBar(w, doc.bars[i]);
  }
  w.Raw("],");
  return std::move(w.out);
}

constexpr std::int64_t kMaxId = (std::int64_t{1} << 53);

// Sets s.dwell_waypoint from `dwell` when it indexes one of the segment's `n` waypoints.
void SetDwell(Reader& r, const std::string& ptr, const std::optional<std::int64_t>& dwell,
              std::size_t n, PlanJsonSegment& s) {
  if (!dwell) return;
  if (*dwell >= static_cast<std::int64_t>(n)) {
    r.Error(ptr + "/dwell_waypoint", "index " + std::to_string(*dwell) + " but the segment has " +
                                         std::to_string(n) + " waypoints");
  } else {
    s.dwell_waypoint = static_cast<int>(*dwell);
  }
}

// A bar pose object {"xyz_m": [3], "quat_wxyz": [4], unit}.
void ReadPose(Reader& r, const json* bar, const std::string& p, PlanJsonWaypoint& w) {
  if (!r.Object(bar, p)) return;
  r.Numbers(*bar, p, "xyz_m", 3, w.bar_xyz_m);
  const std::size_t before_q = r.problems.size();
  r.Numbers(*bar, p, "quat_wxyz", 4, w.bar_quat_wxyz);
  if (r.problems.size() == before_q && std::abs(w.bar_quat_wxyz.norm() - 1.0) > 1e-6) {
    r.Error(p + "/quat_wxyz", "quaternion norm " + json(w.bar_quat_wxyz.norm()).dump() +
                                  " is not 1 within 1e-6");
  }
}

// Version 1: "waypoints": [{"t_s", "q": [27], "bar": pose}, ...].
void ReadWaypointsV1(Reader& r, const json& js, const std::string& ptr, PlanJsonSegment& s,
                     const std::optional<std::int64_t>& dwell) {
  const json* wps = r.Member(js, ptr, "waypoints");
  const std::string wptr = ptr + "/waypoints";
  if (!r.Array(wps, wptr)) return;
  SetDwell(r, ptr, dwell, wps->size(), s);
  s.waypoints.resize(wps->size());
  for (std::size_t i = 0; i < wps->size(); ++i) {
    const json& jw = (*wps)[i];
    const std::string p = wptr + "/" + std::to_string(i);
    if (!r.Object(&jw, p)) continue;
    PlanJsonWaypoint& w = s.waypoints[i];
    r.Number(jw, p, "t_s", w.t_s, 0.0);
    r.Numbers(jw, p, "q", kCellDof, w.q);
    ReadPose(r, r.Member(jw, p, "bar"), p + "/bar", w);
  }
}

// Version 2: "t_s": [n], "q_first": [27] (null when n = 0), "moving": [joint indices,
// ascending], "q_moving": [n rows of |moving| numbers], "bar": pose or [n poses].
void ReadWaypointsV2(Reader& r, const json& js, const std::string& ptr, PlanJsonSegment& s,
                     const std::optional<std::int64_t>& dwell) {
  const json* times = r.Member(js, ptr, "t_s");
  if (!r.Array(times, ptr + "/t_s")) return;
  const std::size_t n = times->size();
  SetDwell(r, ptr, dwell, n, s);
  s.waypoints.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    r.NumberAt((*times)[i], ptr + "/t_s/" + std::to_string(i), s.waypoints[i].t_s, 0.0);
  }
  planning::CellQ first = planning::CellQ::Zero();
  const json* jf = r.Member(js, ptr, "q_first");
  if (jf && !(n == 0 && jf->is_null())) r.Numbers(js, ptr, "q_first", kCellDof, first);
  std::vector<int> moving;
  const json* jm = r.Member(js, ptr, "moving");
  if (r.Array(jm, ptr + "/moving")) {
    for (std::size_t k = 0; k < jm->size(); ++k) {
      std::int64_t j = 0;
      const std::string p = ptr + "/moving/" + std::to_string(k);
      if (!r.IntAt((*jm)[k], p, j, 0, kCellDof - 1)) continue;
      if (!moving.empty() && j <= moving.back()) {
        r.Error(p, "joint indices must be strictly ascending");
        continue;
      }
      moving.push_back(static_cast<int>(j));
    }
  }
  for (PlanJsonWaypoint& w : s.waypoints) w.q = first;
  const json* rows = r.Member(js, ptr, "q_moving");
  const std::string rptr = ptr + "/q_moving";
  if (r.Array(rows, rptr)) {
    if (rows->size() != n) {
      r.Error(rptr, "expected " + std::to_string(n) + " rows (one per time in t_s), got " +
                        std::to_string(rows->size()));
    } else {
      for (std::size_t i = 0; i < n; ++i) {
        const json& row = (*rows)[i];
        const std::string p = rptr + "/" + std::to_string(i);
        if (!r.Array(&row, p)) continue;
        if (row.size() != moving.size()) {
          r.Error(p, "expected " + std::to_string(moving.size()) + " numbers (one per moving joint), got " +
                         std::to_string(row.size()));
          continue;
        }
        for (std::size_t k = 0; k < moving.size(); ++k) {
          r.NumberAt(row[k], p + "/" + std::to_string(k), s.waypoints[i].q[moving[k]]);
        }
      }
    }
  }
  const json* bar = r.Member(js, ptr, "bar");
  if (!bar) return;
  if (bar->is_object()) {
    if (n == 0) return r.Error(ptr + "/bar", "expected [] for a segment without waypoints");
    PlanJsonWaypoint pose;
    ReadPose(r, bar, ptr + "/bar", pose);
    for (PlanJsonWaypoint& w : s.waypoints) {
      w.bar_xyz_m = pose.bar_xyz_m;
      w.bar_quat_wxyz = pose.bar_quat_wxyz;
    }
  } else if (bar->is_array()) {
    if (bar->size() != n) {
      return r.Error(ptr + "/bar", "expected " + std::to_string(n) + " poses (one per time in t_s), got " +
                                       std::to_string(bar->size()));
    }
    for (std::size_t i = 0; i < n; ++i) ReadPose(r, &(*bar)[i], ptr + "/bar/" + std::to_string(i), s.waypoints[i]);
  } else {
    r.Error(ptr + "/bar", "expected a pose object or an array of poses");
  }
}

// Within a bar the times never decrease (plus the dwell after the dwell waypoint).
void CheckTimes(Reader& r, const std::string& ptr, int version, const PlanJsonSegment& s,
                double& t_prev) {
  for (std::size_t i = 0; i < s.waypoints.size(); ++i) {
    const double t = s.waypoints[i].t_s;
    if (t < t_prev) {
      const std::string at = version == 1 ? ptr + "/waypoints/" + std::to_string(i) + "/t_s"
                                          : ptr + "/t_s/" + std::to_string(i);
      r.Error(at, "time " + json(t).dump() + " s is before the previous " +
                                                    "waypoint's end " + json(t_prev).dump() + " s");
    }
    t_prev = t + (s.dwell_waypoint && *s.dwell_waypoint == static_cast<int>(i) ? s.dwell_s : 0.0);
  }
}

void ReadSegment(Reader& r, const json& js, const std::string& ptr, int version,
                 PlanJsonSegment& s, double& t_prev) {
  if (!r.Object(&js, ptr)) return;
  r.EnumValue(js, ptr, "kind", planning::SegmentKind::kHome, s.kind);
  r.EnumValue(js, ptr, "motion", planning::MotionKind::kFreeSpace, s.motion);
  std::optional<std::int64_t> v;
  if (r.OptInt(js, ptr, "tie_id", v, 0, kMaxId)) {
    if (v) s.tie = model::TieId(*v);
  }
  if (r.OptInt(js, ptr, "robot", v, 1, planning::kNumRobots)) {
    if (v) s.robot = static_cast<model::RobotIndex>(*v - 1);
  }
  const json* g = r.Member(js, ptr, "gripping");
  if (r.Array(g, ptr + "/gripping")) {
    for (std::size_t i = 0; i < g->size(); ++i) {
      std::int64_t robot = 0;
      if (r.IntAt((*g)[i], ptr + "/gripping/" + std::to_string(i), robot, 1, planning::kNumRobots)) {
        s.gripping.push_back(static_cast<model::RobotIndex>(robot - 1));
      }
    }
  }
  r.Bool(js, ptr, "bar_in_place", s.bar_in_place);
  r.Bool(js, ptr, "tie_contact", s.tie_contact);
  std::optional<std::int64_t> dwell;
  r.OptInt(js, ptr, "dwell_waypoint", dwell, 0, kMaxId);
  r.Number(js, ptr, "dwell_s", s.dwell_s, 0.0);
  if (version == 1) {
    ReadWaypointsV1(r, js, ptr, s, dwell);
  } else {
    ReadWaypointsV2(r, js, ptr, s, dwell);
  }
  CheckTimes(r, ptr, version, s, t_prev);
}

void ReadBar(Reader& r, const json& jb, const std::string& ptr, int version, PlanJsonBar& b) {
  if (!r.Object(&jb, ptr)) return;
  std::int64_t id = 0;
  r.Int(jb, ptr, "bar_id", id, 0, kMaxId);
  b.bar = model::RebarId(id);
  r.String(jb, ptr, "mark", b.mark);
  r.EnumValue(jb, ptr, "status", planning::PlanStatus::kCancelled, b.status);
  r.String(jb, ptr, "message", b.message);
  r.UInt(jb, ptr, "seed", b.seed);
  std::optional<std::int64_t> v;
  if (r.OptInt(jb, ptr, "failed_tie", v, 0, kMaxId) && v) b.failed_tie = model::TieId(*v);
  if (r.OptInt(jb, ptr, "failed_waypoint", v, 0, kMaxId) && v) {
    b.failed_waypoint = static_cast<int>(*v);
  }
  if (r.OptInt(jb, ptr, "blocking_bar", v, 0, kMaxId) && v) b.blocking_bar = model::RebarId(*v);
  r.Bool(jb, ptr, "reused", b.reused);
  r.Number(jb, ptr, "cycle_time_s", b.cycle_time_s, 0.0);
  r.Number(jb, ptr, "tying_time_s", b.tying_time_s, 0.0);
  const json* segs = r.Member(jb, ptr, "segments");
  if (r.Array(segs, ptr + "/segments")) {
    b.segments.resize(segs->size());
    double t_prev = 0.0;
    for (std::size_t i = 0; i < segs->size(); ++i) {
      ReadSegment(r, (*segs)[i], ptr + "/segments/" + std::to_string(i), version, b.segments[i],
                  t_prev);
    }
  }
  const json* ties = r.Member(jb, ptr, "tie_events");
  if (r.Array(ties, ptr + "/tie_events")) {
    for (std::size_t i = 0; i < ties->size(); ++i) {
      const json& je = (*ties)[i];
      const std::string p = ptr + "/tie_events/" + std::to_string(i);
      if (!r.Object(&je, p)) continue;
      PlanJsonTieEvent e;
      std::int64_t tie = 0;
      r.Int(je, p, "tie_id", tie, 0, kMaxId);
      e.tie = model::TieId(tie);
      r.Number(je, p, "t_s", e.t_s, 0.0);
      r.Number(je, p, "dwell_s", e.dwell_s, 0.0);
      b.tie_events.push_back(e);
    }
  }
}

}  // namespace

std::array<std::string, planning::kCellDof> DefaultJointNames() {
  static constexpr const char* kAxes[kRobotDof] = {"gantry_x", "gantry_y", "gantry_z",
                                                   "joint_1",  "joint_2",  "joint_3",
                                                   "joint_4",  "joint_5",  "joint_6"};
  std::array<std::string, kCellDof> names;
  for (int j = 0; j < kCellDof; ++j) {
    names[j] = "robot_" + std::to_string(j / kRobotDof + 1) + "." + kAxes[j % kRobotDof];
  }
  return names;
}

PlanJsonBar MakePlanJsonBar(const planning::BarPlan& plan, std::string mark,
                            const planning::TimedBarPlan& timed, bool reused) {
  if (timed.segments.size() != plan.segments.size()) {
    throw std::invalid_argument("MakePlanJsonBar: expected " +
                                std::to_string(plan.segments.size()) + " timed segments, got " +
                                std::to_string(timed.segments.size()));
  }
  PlanJsonBar b;
  b.bar = plan.bar;
  b.mark = std::move(mark);
  b.status = plan.status;
  b.message = plan.message;
  b.seed = plan.seed;
  b.failed_tie = plan.failed_tie;
  b.failed_waypoint = plan.failed_waypoint;
  b.blocking_bar = plan.blocking_bar;
  b.reused = reused;
  b.cycle_time_s = timed.cycle_time_s;
  b.tying_time_s = timed.tying_time_s;
  for (std::size_t s = 0; s < plan.segments.size(); ++s) {
    const planning::Segment& seg = plan.segments[s];
    const planning::TimedSegment& ts = timed.segments[s];
    if (ts.t_s.size() != seg.waypoints.size()) {
      throw std::invalid_argument("MakePlanJsonBar: segment " + std::to_string(s) + " has " +
                                  std::to_string(seg.waypoints.size()) + " waypoints but " +
                                  std::to_string(ts.t_s.size()) + " times");
    }
    PlanJsonSegment out;
    out.kind = seg.kind;
    out.motion = seg.motion;
    out.tie = seg.tie;
    out.robot = seg.robot;
    out.gripping = seg.gripping;
    out.bar_in_place = seg.bar_in_place;
    out.tie_contact = seg.tie_contact;
    out.dwell_waypoint = ts.dwell_waypoint;
    out.dwell_s = ts.dwell_s;
    out.waypoints.reserve(seg.waypoints.size());
    for (std::size_t i = 0; i < seg.waypoints.size(); ++i) {
      PlanJsonWaypoint w;
      w.t_s = ts.t_s[i];
      w.q = seg.waypoints[i].q;
      w.bar_xyz_m = seg.waypoints[i].X_CellBar.translation();
      w.bar_quat_wxyz = seg.waypoints[i].X_CellBar.quaternion_wxyz();
      out.waypoints.push_back(w);
    }
    b.segments.push_back(std::move(out));
  }
  for (const planning::TieEvent& e : timed.tie_events) b.tie_events.push_back({e.tie, e.t_s, e.dwell_s});
  return b;
}

std::string PlanContentHash(const PlanDocument& doc) { return HashText(HashedPrefix(doc)); }

std::string FileContentHash(std::string_view bytes) { return HashText(bytes); }

std::vector<Problem> CheckPlanExportable(const PlanDocument& doc) {
  std::vector<Problem> problems;
  auto error = [&](std::string where, std::string message) {
    problems.push_back({Severity::kError, std::move(where), std::move(message)});
  };
  if (!doc.report.verified) {
    error("/report/verified",
          "the plan is not verified (the report says \"verified\": false); run the verifier and "
          "export only a plan it accepts");
  }
  if (doc.bars.empty()) error("/bars", "the plan has no bars");
  std::vector<std::int64_t> seen;
  for (std::size_t i = 0; i < doc.bars.size(); ++i) {
    const PlanJsonBar& b = doc.bars[i];
    const std::string ptr = "/bars/" + std::to_string(i);
    if (b.status != planning::PlanStatus::kSuccess) {
      error(ptr + "/status", "bar " + std::to_string(b.bar.value()) + " did not plan (" +
                                 std::string(planning::ToString(b.status)) + "): " + b.message);
    } else if (b.segments.empty()) {
      error(ptr + "/segments", "bar " + std::to_string(b.bar.value()) + " has no segments");
    }
    for (std::size_t s = 0; s < b.segments.size(); ++s) {
      if (b.segments[s].waypoints.empty()) {
        error(ptr + "/segments/" + std::to_string(s) + "/waypoints", "segment has no waypoints");
      }
    }
    if (std::find(seen.begin(), seen.end(), b.bar.value()) != seen.end()) {
      error(ptr + "/bar_id", "bar " + std::to_string(b.bar.value()) + " appears twice");
    }
    seen.push_back(b.bar.value());
  }
  return problems;
}

std::string WritePlanJson(const PlanDocument& doc) {
  Writer w;
  w.out = HashedPrefix(doc);
  const std::string hash = HashText(w.out);
  w.String("content_hash");
  w.Raw(":");
  w.String(hash);
  w.Raw(",\n");
  w.String("report");
  w.Raw(":{");
  const PlanJsonReport& r = doc.report;
  w.Key("bars_total", true);
  w.Int(r.bars_total);
  w.Key("bars_planned");
  w.Int(r.bars_planned);
  w.Key("bars_failed");
  w.Int(r.bars_failed);
  w.Key("bars_reused");
  w.Int(r.bars_reused);
  w.Key("verified");
  w.Bool(r.verified);
  w.Key("planning_wall_s");
  w.Number(r.planning_wall_s);
  w.Key("planning_cpu_s");
  w.Number(r.planning_cpu_s);
  w.Key("cycle_time_s");
  w.Number(r.cycle_time_s);
  w.Key("ties_per_hour");
  w.Number(r.ties_per_hour);
  w.Raw("}}\n");
  return std::move(w.out);
}

PlanReadResult ReadPlanJson(std::string_view text) {
  PlanReadResult result;
  Reader r;
  json root;
  try {
    root = json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {  // parse_error, and out_of_range for 1e400
    result.problems.push_back({Severity::kError, "", std::string("not valid JSON: ") + e.what()});
    return result;
  }
  if (!r.Object(&root, "")) {
    result.problems = std::move(r.problems);
    return result;
  }
  PlanDocument doc;
  std::string format;
  const std::size_t before_format = r.problems.size();
  r.String(root, "", "format", format);
  if (r.problems.size() == before_format && format != kPlanFormatId) {
    r.Error("/format", "expected \"" + std::string(kPlanFormatId) + "\", got \"" + format + "\"");
  }
  std::int64_t version = 0;
  const std::size_t before_version = r.problems.size();
  r.Int(root, "", "version", version, 0, kMaxId);
  if (r.problems.size() == before_version &&
      (version < kPlanFormatOldestVersion || version > kPlanFormatVersion)) {
    r.Error("/version", "version " + std::to_string(version) + " is not supported (expected " +
                            std::to_string(kPlanFormatOldestVersion) + " to " +
                            std::to_string(kPlanFormatVersion) + ")");
    version = kPlanFormatVersion;  // read the rest as the current version
  }
  for (const char* which : {"cell", "cage"}) {
    const json* j = r.Member(root, "", which);
    const std::string p = std::string("/") + which;
    if (!r.Object(j, p)) continue;
    std::string& name = which[1] == 'e' ? doc.cell_name : doc.cage_name;
    std::string& hash = which[1] == 'e' ? doc.cell_hash : doc.cage_hash;
    r.String(*j, p, "name", name);
    r.String(*j, p, "hash", hash);
  }
  r.UInt(root, "", "seed", doc.seed);
  const json* joints = r.Member(root, "", "joints");
  if (r.Array(joints, "/joints")) {
    if (joints->size() != static_cast<std::size_t>(kCellDof)) {
      r.Error("/joints", "expected " + std::to_string(kCellDof) + " joints, got " +
                             std::to_string(joints->size()));
    } else {
      for (int j = 0; j < kCellDof; ++j) {
        const std::string p = "/joints/" + std::to_string(j);
        if (!r.Object(&(*joints)[j], p)) continue;
        r.String((*joints)[j], p, "name", doc.joint_names[j]);
        std::string unit;
        r.String((*joints)[j], p, "unit", unit);
        if (!unit.empty() && unit != JointUnit(j)) {
          r.Error(p + "/unit", "expected \"" + std::string(JointUnit(j)) + "\", got \"" + unit +
                                   "\"");
        }
      }
    }
  }
  const json* timing = r.Member(root, "", "timing");
  if (r.Object(timing, "/timing")) {
    r.Number(*timing, "/timing", "speed_override", doc.timing.speed_override, 0.0);
    if (doc.timing.speed_override <= 0.0 || doc.timing.speed_override > 1.0) {
      r.Error("/timing/speed_override", "must be in (0, 1]");
    }
    r.Number(*timing, "/timing", "tie_dwell_s", doc.timing.tie_dwell_s, 0.0);
  }
  const json* bars = r.Member(root, "", "bars");
  if (r.Array(bars, "/bars")) {
    doc.bars.resize(bars->size());
    for (std::size_t i = 0; i < bars->size(); ++i) {
      ReadBar(r, (*bars)[i], "/bars/" + std::to_string(i), static_cast<int>(version), doc.bars[i]);
    }
  }
  r.String(root, "", "content_hash", result.content_hash);
  const json* report = r.Member(root, "", "report");
  if (r.Object(report, "/report")) {
    PlanJsonReport& rep = doc.report;
    r.Int(*report, "/report", "bars_total", rep.bars_total, 0, kMaxId);
    r.Int(*report, "/report", "bars_planned", rep.bars_planned, 0, kMaxId);
    r.Int(*report, "/report", "bars_failed", rep.bars_failed, 0, kMaxId);
    r.Int(*report, "/report", "bars_reused", rep.bars_reused, 0, kMaxId);
    r.Bool(*report, "/report", "verified", rep.verified);
    r.Number(*report, "/report", "planning_wall_s", rep.planning_wall_s, 0.0);
    r.Number(*report, "/report", "planning_cpu_s", rep.planning_cpu_s, 0.0);
    r.Number(*report, "/report", "cycle_time_s", rep.cycle_time_s, 0.0);
    r.Number(*report, "/report", "ties_per_hour", rep.ties_per_hour, 0.0);
  }
  for (const auto& [key, value] : root.items()) {
    static constexpr const char* kKnown[] = {"format", "version", "cell",  "cage",
                                             "seed",   "joints",  "timing", "bars",
                                             "content_hash", "report"};
    bool known = false;
    for (const char* k : kKnown) known = known || key == k;
    if (!known) r.Error("/" + PointerToken(key), "unknown member");
  }
  if (root.contains("content_hash") && root["content_hash"].is_string() &&
      result.content_hash.empty()) {
    r.Error("/content_hash", "must not be empty");
  } else if (!result.content_hash.empty()) {
    const std::size_t at = text.find(kHashKey);
    if (at == std::string_view::npos) {
      r.Error("/content_hash", "must follow \"bars\" as ,\"content_hash\":\"... (compact form)");
    } else {
      const std::string computed = HashText(text.substr(0, at + 1));
      if (computed != result.content_hash) {
        r.Error("/content_hash", "the file says " + result.content_hash +
                                     " but its hashed bytes give " + computed);
      }
    }
  }
  result.problems = std::move(r.problems);
  if (!HasErrors(result.problems)) result.document = std::move(doc);
  return result;
}

}  // namespace rebarcell::formats
