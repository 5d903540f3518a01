#include "core/formats/program_json.h"

#include <algorithm>
#include <stdexcept>
#include <utility>

#include "core/formats/json_internal.h"

namespace rebarcell::formats {

namespace {

using internal::HashText;
using internal::json;
using internal::PointerToken;
using internal::Reader;
using internal::Writer;
using planning::kCellDof;
using planning::kNumRobots;
using planning::kRobotDof;

constexpr std::string_view kHashKey = ",\"content_hash\":\"";
constexpr std::int64_t kMaxId = (std::int64_t{1} << 53);

const char* JointUnit(int j) { return j % kRobotDof < 3 ? "m" : "rad"; }

// ---- plan -> program ----------------------------------------------------------------------

class Builder {
 public:
  explicit Builder(std::vector<Problem>& problems) : problems_(problems) {}

  ProgramBar Bar(const PlanJsonBar& b, const std::string& ptr) {
    ProgramBar out;
    out.bar = b.bar;
    out.mark = b.mark;
    out.cycle_time_s = b.cycle_time_s;
    state_ = {};
    placed_ = false;
    to_tie_.clear();
    const PlanJsonWaypoint& first = b.segments.front().waypoints.front();
    state_.xyz_m = first.bar_xyz_m;
    state_.quat_wxyz = first.bar_quat_wxyz;
    out.initial = state_;
    steps_ = &out.steps;
    for (std::size_t s = 0; s < b.segments.size(); ++s) {
      Segment(b.segments[s], ptr + "/segments/" + std::to_string(s));
    }
    for (model::TieId tie : to_tie_) {
      if (std::find(state_.tied.begin(), state_.tied.end(), tie) == state_.tied.end()) {
        Error(ptr + "/segments", "tie " + std::to_string(tie.value()) +
                                     " is never made: none of its tie segments has a dwell");
      }
    }
    if (!state_.held_by.empty()) {
      Error(ptr + "/segments", "bar " + std::to_string(b.bar.value()) + " ends with robot " +
                                   std::to_string(state_.held_by.front() + 1) +
                                   "'s gripper closed (no release segment for it)");
    }
    return out;
  }

 private:
  void Error(std::string where, std::string message) {
    problems_.push_back({Severity::kError, std::move(where), std::move(message)});
  }

  void UpdatePhase() {
    state_.phase = placed_ ? BarPhase::kInPlace
                           : (state_.held_by.empty() ? BarPhase::kInFixture : BarPhase::kHeld);
  }

  void Move(const PlanJsonSegment& seg, std::size_t from, std::size_t to, double t_shift_first) {
    ProgramStep st;
    st.kind = ProgramStepKind::kMove;
    st.segment = seg.kind;
    st.motion = seg.motion;
    for (std::size_t i = from; i < to; ++i) {
      const double t = seg.waypoints[i].t_s + (i == from ? t_shift_first : 0.0);
      st.t_s.push_back(t);
      st.q.push_back(seg.waypoints[i].q);
      // A dwell that is not a tie here: the cell stands still for it (the sample repeats).
      if (seg.dwell_waypoint && static_cast<std::size_t>(*seg.dwell_waypoint) == i &&
          !splitting_ && i + 1 < to && seg.dwell_s > 0.0) {
        st.t_s.push_back(t + seg.dwell_s);
        st.q.push_back(seg.waypoints[i].q);
      }
    }
    st.t_start_s = st.t_s.front();
    st.t_end_s = st.t_s.back();
    const PlanJsonWaypoint& last = seg.waypoints[to - 1];
    state_.xyz_m = last.bar_xyz_m;
    state_.quat_wxyz = last.bar_quat_wxyz;
    UpdatePhase();
    st.after = state_;
    steps_->push_back(std::move(st));
  }

  void Tool(ProgramStepKind kind, model::RobotIndex robot, std::optional<model::TieId> tie,
            double t_s, double duration_s) {
    ProgramStep st;
    st.kind = kind;
    st.robot = robot;
    st.tie = tie;
    st.t_start_s = t_s;
    st.t_end_s = t_s + duration_s;
    UpdatePhase();
    st.after = state_;
    steps_->push_back(std::move(st));
  }

  void Segment(const PlanJsonSegment& seg, const std::string& ptr) {
    const std::size_t n = seg.waypoints.size();
    if (seg.kind == planning::SegmentKind::kRelease) {
      if (!seg.robot) return Error(ptr + "/robot", "a release segment needs its robot");
      auto it = std::find(state_.held_by.begin(), state_.held_by.end(), *seg.robot);
      if (it == state_.held_by.end()) {
        return Error(ptr + "/robot", "robot " + std::to_string(*seg.robot + 1) +
                                         " releases the bar but its gripper is not closed");
      }
      state_.held_by.erase(it);
      Tool(ProgramStepKind::kOpenGripper, *seg.robot, std::nullopt, seg.waypoints.front().t_s,
           0.0);
    }
    if (seg.kind == planning::SegmentKind::kTie && seg.tie && seg.tie_contact) {
      if (std::find(to_tie_.begin(), to_tie_.end(), *seg.tie) == to_tie_.end()) {
        to_tie_.push_back(*seg.tie);
      }
    }
    // The tie is made once, at the first dwell of a segment in which the tool may touch it;
    // other dwells (a second segment at the same tie, a free move towards it) are waits.
    const bool tie_here =
        seg.kind == planning::SegmentKind::kTie && seg.dwell_waypoint && seg.tie &&
        seg.tie_contact &&
        std::find(state_.tied.begin(), state_.tied.end(), *seg.tie) == state_.tied.end();
    splitting_ = tie_here;
    if (tie_here) {
      if (!seg.robot) return Error(ptr + "/robot", "a tie segment needs its (tying) robot");
      const std::size_t d = static_cast<std::size_t>(*seg.dwell_waypoint);
      Move(seg, 0, d + 1, 0.0);
      state_.tied.push_back(*seg.tie);
      Tool(ProgramStepKind::kTie, *seg.robot, seg.tie, seg.waypoints[d].t_s, seg.dwell_s);
      if (d + 1 < n) Move(seg, d, n, seg.dwell_s);
    } else {
      Move(seg, 0, n, 0.0);
    }
    if (seg.kind == planning::SegmentKind::kPlace || seg.bar_in_place) {
      placed_ = true;
      UpdatePhase();
      steps_->back().after.phase = state_.phase;
    }
    if (seg.kind == planning::SegmentKind::kGrasp) {
      std::vector<model::RobotIndex> closing = seg.gripping;
      if (closing.empty() && seg.robot) closing.push_back(*seg.robot);
      if (closing.empty()) return Error(ptr + "/gripping", "a grasp segment names no robot");
      for (model::RobotIndex r : closing) {
        if (std::find(state_.held_by.begin(), state_.held_by.end(), r) != state_.held_by.end()) {
          Error(ptr + "/gripping", "robot " + std::to_string(r + 1) + " grasps a bar it holds");
          continue;
        }
        state_.held_by.push_back(r);
        std::sort(state_.held_by.begin(), state_.held_by.end());
        Tool(ProgramStepKind::kCloseGripper, r, std::nullopt, seg.waypoints.back().t_s, 0.0);
      }
    }
  }

  std::vector<Problem>& problems_;
  ProgramBarState state_;
  bool placed_ = false;
  bool splitting_ = false;  // the current segment is split at its dwell by a tie step
  std::vector<model::TieId> to_tie_;  // ties of the bar's tie segments with tie contact
  std::vector<ProgramStep>* steps_ = nullptr;
};

// ---- writer -------------------------------------------------------------------------------

void WriteNumbers(Writer& w, const double* v, int n) {
  w.Raw("[");
  for (int i = 0; i < n; ++i) {
    if (i) w.Raw(",");
    w.Number(v[i]);
  }
  w.Raw("]");
}

void WriteState(Writer& w, const ProgramBarState& s) {
  w.Raw("{");
  w.Key("phase", true);
  w.String(ToString(s.phase));
  w.Key("held_by");
  w.Raw("[");
  for (std::size_t i = 0; i < s.held_by.size(); ++i) {
    if (i) w.Raw(",");
    w.Int(s.held_by[i] + 1);
  }
  w.Raw("]");
  w.Key("tied");
  w.Raw("[");
  for (std::size_t i = 0; i < s.tied.size(); ++i) {
    if (i) w.Raw(",");
    w.Int(s.tied[i].value());
  }
  w.Raw("]");
  w.Key("xyz_m");
  WriteNumbers(w, s.xyz_m.data(), 3);
  w.Key("quat_wxyz");
  WriteNumbers(w, s.quat_wxyz.data(), 4);
  w.Raw("}");
}

void WriteStep(Writer& w, const ProgramStep& st) {
  if (st.kind == ProgramStepKind::kMove && (st.t_s.empty() || st.t_s.size() != st.q.size())) {
    throw std::invalid_argument("WriteProgramJson: a move step needs as many times as samples");
  }
  w.Raw("{");
  w.Key("kind", true);
  w.String(ToString(st.kind));
  w.Key("segment");
  if (st.kind == ProgramStepKind::kMove) w.String(planning::ToString(st.segment)); else w.Null();
  w.Key("motion");
  if (st.kind == ProgramStepKind::kMove) w.String(planning::ToString(st.motion)); else w.Null();
  w.Key("robot");
  if (st.robot) w.Int(*st.robot + 1); else w.Null();
  w.Key("tie_id");
  w.OptId(st.tie);
  w.Key("t_start_s");
  w.Number(st.t_start_s);
  w.Key("t_end_s");
  w.Number(st.t_end_s);
  w.Key("trajectory");
  if (st.kind != ProgramStepKind::kMove) {
    w.Null();
  } else {
    w.Raw("{");
    w.Key("t_s", true);
    WriteNumbers(w, st.t_s.data(), static_cast<int>(st.t_s.size()));
    w.Key("systems");
    w.Raw("[");
    for (int r = 0; r < kNumRobots; ++r) {
      if (r) w.Raw(",");
      w.Raw("[");
      for (std::size_t i = 0; i < st.q.size(); ++i) {
        if (i) w.Raw(",");
        WriteNumbers(w, st.q[i].data() + planning::RobotOffset(r), kRobotDof);
      }
      w.Raw("]");
    }
    w.Raw("]}");
  }
  w.Key("after");
  WriteState(w, st.after);
  w.Raw("}");
}

// About the size of the program's bytes (a little more, usually): the writer reserves it once
// instead of growing a string of tens of MB by doubling (each growth copies it).
std::size_t SizeEstimate(const ProgramDocument& p) {
  constexpr std::size_t kPerNumber = 24;  // a shortest round-trip double is at most 24 characters
  constexpr std::size_t kPerStep = 400;   // members, names and the state after the step
  std::size_t n = 4096;
  for (const ProgramBar& b : p.bars) {
    n += 400;
    for (const ProgramStep& st : b.steps) n += kPerStep + st.t_s.size() * (kCellDof + 1) * kPerNumber;
  }
  return n;
}

std::string HashedPrefix(const ProgramDocument& p) {
  Writer w;
  w.out.reserve(SizeEstimate(p));
  w.Raw("{");
  w.Key("format", true);
  w.String(kProgramFormatId);
  w.Key("version");
  w.Int(kProgramFormatVersion);
  w.Key("plan_hash");
  w.String(p.plan_hash);
  w.Key("cell");
  w.Raw("{");
  w.Key("name", true);
  w.String(p.cell_name);
  w.Key("hash");
  w.String(p.cell_hash);
  w.Raw("}");
  w.Key("cage");
  w.Raw("{");
  w.Key("name", true);
  w.String(p.cage_name);
  w.Key("hash");
  w.String(p.cage_hash);
  w.Raw("}");
  w.Key("systems");
  w.Raw("[");
  for (int r = 0; r < kNumRobots; ++r) {
    if (r) w.Raw(",");
    w.Raw("{");
    w.Key("robot", true);
    w.Int(r + 1);
    w.Key("joints");
    w.Raw("[");
    for (int j = 0; j < kRobotDof; ++j) {
      if (j) w.Raw(",");
      w.Raw("{");
      w.Key("name", true);
      w.String(p.joint_names[static_cast<std::size_t>(planning::RobotOffset(r) + j)]);
      w.Key("unit");
      w.String(JointUnit(j));
      w.Raw("}");
    }
    w.Raw("]}");
  }
  w.Raw("]");
  w.Key("timing");
  w.Raw("{");
  w.Key("speed_override", true);
  w.Number(p.timing.speed_override);
  w.Key("tie_dwell_s");
  w.Number(p.timing.tie_dwell_s);
  w.Raw("}");
  w.Key("bars");
  w.Raw("[");
  for (std::size_t i = 0; i < p.bars.size(); ++i) {
    const ProgramBar& b = p.bars[i];
    w.Raw(i ? ",\n" : "\n");
    w.Raw("{");
    w.Key("bar_id", true);
    w.Int(b.bar.value());
    w.Key("mark");
    w.String(b.mark);
    w.Key("cycle_time_s");
    w.Number(b.cycle_time_s);
    w.Key("initial");
    WriteState(w, b.initial);
    w.Key("steps");
    w.Raw("[");
    for (std::size_t s = 0; s < b.steps.size(); ++s) {
      if (s) w.Raw(",");
      WriteStep(w, b.steps[s]);
    }
    w.Raw("]}");
  }
  w.Raw("],");
  return std::move(w.out);
}

// ---- reader -------------------------------------------------------------------------------

template <typename E>
bool EnumFromString(std::string_view s, E last, E& out) {
  for (int i = 0; i <= static_cast<int>(last); ++i) {
    if (ToString(static_cast<E>(i)) == s) {
      out = static_cast<E>(i);
      return true;
    }
  }
  return false;
}

void ReadRobotList(Reader& r, const json& obj, const std::string& ptr, const char* key,
                   std::vector<model::RobotIndex>& out) {
  const json* a = r.Member(obj, ptr, key);
  const std::string p = ptr + "/" + key;
  if (!r.Array(a, p)) return;
  for (std::size_t i = 0; i < a->size(); ++i) {
    std::int64_t v = 0;
    if (r.IntAt((*a)[i], p + "/" + std::to_string(i), v, 1, kNumRobots)) {
      out.push_back(static_cast<model::RobotIndex>(v - 1));
    }
  }
}

void ReadState(Reader& r, const json* j, const std::string& ptr, ProgramBarState& s) {
  if (!r.Object(j, ptr)) return;
  r.EnumValue(*j, ptr, "phase", BarPhase::kInPlace, s.phase);
  ReadRobotList(r, *j, ptr, "held_by", s.held_by);
  const json* tied = r.Member(*j, ptr, "tied");
  if (r.Array(tied, ptr + "/tied")) {
    for (std::size_t i = 0; i < tied->size(); ++i) {
      std::int64_t v = 0;
      if (r.IntAt((*tied)[i], ptr + "/tied/" + std::to_string(i), v, 0, kMaxId)) {
        s.tied.push_back(model::TieId(v));
      }
    }
  }
  r.Numbers(*j, ptr, "xyz_m", 3, s.xyz_m);
  const std::size_t before = r.problems.size();
  r.Numbers(*j, ptr, "quat_wxyz", 4, s.quat_wxyz);
  if (r.problems.size() == before && std::abs(s.quat_wxyz.norm() - 1.0) > 1e-6) {
    r.Error(ptr + "/quat_wxyz", "quaternion norm " + json(s.quat_wxyz.norm()).dump() +
                                    " is not 1 within 1e-6");
  }
}

void ReadStep(Reader& r, const json& js, const std::string& ptr, ProgramStep& st,
              double& t_prev) {
  if (!r.Object(&js, ptr)) return;
  r.EnumValue(js, ptr, "kind", ProgramStepKind::kTie, st.kind);
  const bool move = st.kind == ProgramStepKind::kMove;
  for (const char* key : {"segment", "motion"}) {
    const json* j = r.Member(js, ptr, key);
    if (!j) continue;
    if (!move) {
      if (!j->is_null()) r.Error(ptr + "/" + key, "must be null for a tool action");
      continue;
    }
    if (key[0] == 's') {
      r.EnumValue(js, ptr, key, planning::SegmentKind::kHome, st.segment);
    } else {
      r.EnumValue(js, ptr, key, planning::MotionKind::kFreeSpace, st.motion);
    }
  }
  std::optional<std::int64_t> v;
  if (r.OptInt(js, ptr, "robot", v, 1, kNumRobots) && v) {
    st.robot = static_cast<model::RobotIndex>(*v - 1);
  }
  if (!move && !st.robot) r.Error(ptr + "/robot", "a tool action needs its robot (1-3)");
  if (r.OptInt(js, ptr, "tie_id", v, 0, kMaxId) && v) st.tie = model::TieId(*v);
  if (st.kind == ProgramStepKind::kTie && !st.tie) r.Error(ptr + "/tie_id", "a tie needs its tie id");
  const std::size_t before_t = r.problems.size();
  r.Number(js, ptr, "t_start_s", st.t_start_s, 0.0);
  r.Number(js, ptr, "t_end_s", st.t_end_s, 0.0);
  const bool times_ok = r.problems.size() == before_t;
  if (times_ok) {
    if (st.t_start_s < t_prev) {
      r.Error(ptr + "/t_start_s", "step starts at " + json(st.t_start_s).dump() +
                                      " s, before the previous step ends (" +
                                      json(t_prev).dump() + " s)");
    }
    if (st.t_end_s < st.t_start_s) r.Error(ptr + "/t_end_s", "step ends before it starts");
    t_prev = st.t_end_s;
  }
  const json* traj = r.Member(js, ptr, "trajectory");
  const std::string tp = ptr + "/trajectory";
  if (traj && !move && !traj->is_null()) r.Error(tp, "must be null for a tool action");
  if (traj && move && r.Object(traj, tp)) {
    const json* t = r.Member(*traj, tp, "t_s");
    if (r.Array(t, tp + "/t_s")) {
      if (t->empty()) r.Error(tp + "/t_s", "a move needs at least one sample");
      st.t_s.resize(t->size());
      bool samples_ok = true;
      for (std::size_t i = 0; i < t->size(); ++i) {
        const std::string p = tp + "/t_s/" + std::to_string(i);
        if (!r.NumberAt((*t)[i], p, st.t_s[i], 0.0)) {
          samples_ok = false;
          continue;
        }
        if (i > 0 && st.t_s[i] < st.t_s[i - 1]) r.Error(p, "time goes backwards");
      }
      if (!t->empty() && times_ok && samples_ok) {
        if (st.t_s.front() != st.t_start_s) {
          r.Error(tp + "/t_s/0", "first sample time differs from t_start_s");
        }
        if (st.t_s.back() != st.t_end_s) {
          r.Error(tp + "/t_s/" + std::to_string(t->size() - 1),
                  "last sample time differs from t_end_s");
        }
      }
    }
    const json* systems = r.Member(*traj, tp, "systems");
    const std::string sp = tp + "/systems";
    if (r.Array(systems, sp)) {
      if (systems->size() != static_cast<std::size_t>(kNumRobots)) {
        r.Error(sp, "expected 3 systems, got " + std::to_string(systems->size()));
      } else {
        st.q.assign(st.t_s.size(), planning::CellQ::Zero());
        for (int rb = 0; rb < kNumRobots; ++rb) {
          const json& sys = (*systems)[static_cast<std::size_t>(rb)];
          const std::string p = sp + "/" + std::to_string(rb);
          if (!r.Array(&sys, p)) continue;
          if (sys.size() != st.t_s.size()) {
            r.Error(p, "expected " + std::to_string(st.t_s.size()) + " samples (as t_s), got " +
                           std::to_string(sys.size()));
            continue;
          }
          for (std::size_t i = 0; i < sys.size(); ++i) {
            const std::string pi = p + "/" + std::to_string(i);
            const json& row = sys[i];
            if (!r.Array(&row, pi)) continue;
            if (row.size() != static_cast<std::size_t>(kRobotDof)) {
              r.Error(pi, "expected 9 joints, got " + std::to_string(row.size()));
              continue;
            }
            for (int j = 0; j < kRobotDof; ++j) {
              r.NumberAt(row[static_cast<std::size_t>(j)], pi + "/" + std::to_string(j),
                         st.q[i][planning::RobotOffset(rb) + j]);
            }
          }
        }
      }
    }
  }
  ReadState(r, r.Member(js, ptr, "after"), ptr + "/after", st.after);
}

void ReadBar(Reader& r, const json& jb, const std::string& ptr, ProgramBar& b) {
  if (!r.Object(&jb, ptr)) return;
  std::int64_t id = 0;
  r.Int(jb, ptr, "bar_id", id, 0, kMaxId);
  b.bar = model::RebarId(id);
  r.String(jb, ptr, "mark", b.mark);
  r.Number(jb, ptr, "cycle_time_s", b.cycle_time_s, 0.0);
  ReadState(r, r.Member(jb, ptr, "initial"), ptr + "/initial", b.initial);
  const json* steps = r.Member(jb, ptr, "steps");
  if (!r.Array(steps, ptr + "/steps")) return;
  b.steps.resize(steps->size());
  double t_prev = 0.0;
  for (std::size_t i = 0; i < steps->size(); ++i) {
    ReadStep(r, (*steps)[i], ptr + "/steps/" + std::to_string(i), b.steps[i], t_prev);
  }
}

}  // namespace

std::string_view ToString(ProgramStepKind kind) {
  switch (kind) {
    case ProgramStepKind::kMove: return "move";
    case ProgramStepKind::kCloseGripper: return "close_gripper";
    case ProgramStepKind::kOpenGripper: return "open_gripper";
    case ProgramStepKind::kTie: return "tie";
  }
  return "?";
}

std::string_view ToString(BarPhase phase) {
  switch (phase) {
    case BarPhase::kInFixture: return "in_fixture";
    case BarPhase::kHeld: return "held";
    case BarPhase::kInPlace: return "in_place";
  }
  return "?";
}

ProgramBuildResult MakeProgram(const PlanDocument& plan) {
  ProgramBuildResult result;
  result.problems = CheckPlanExportable(plan);
  if (HasErrors(result.problems)) return result;
  ProgramDocument p;
  p.plan_hash = PlanContentHash(plan);
  p.cell_name = plan.cell_name;
  p.cell_hash = plan.cell_hash;
  p.cage_name = plan.cage_name;
  p.cage_hash = plan.cage_hash;
  p.joint_names = plan.joint_names;
  p.timing = plan.timing;
  Builder builder(result.problems);
  for (std::size_t i = 0; i < plan.bars.size(); ++i) {
    p.bars.push_back(builder.Bar(plan.bars[i], "/bars/" + std::to_string(i)));
  }
  if (!HasErrors(result.problems)) result.program = std::move(p);
  return result;
}

std::string ProgramContentHash(const ProgramDocument& program) {
  return HashText(HashedPrefix(program));
}

std::string WriteProgramJson(const ProgramDocument& program, std::string* content_hash) {
  Writer w;
  w.out = HashedPrefix(program);
  const std::string hash = HashText(w.out);
  if (content_hash) *content_hash = hash;
  w.String("content_hash");
  w.Raw(":");
  w.String(hash);
  w.Raw("}\n");
  return std::move(w.out);
}

ProgramReadResult ReadProgramJson(std::string_view text) {
  ProgramReadResult result;
  json root;
  try {
    root = json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {  // parse_error, and out_of_range for 1e400
    result.problems.push_back({Severity::kError, "", std::string("not valid JSON: ") + e.what()});
    return result;
  }
  Reader r;
  if (!r.Object(&root, "")) {
    result.problems = std::move(r.problems);
    return result;
  }
  ProgramDocument doc;
  std::string format;
  const std::size_t before_format = r.problems.size();
  r.String(root, "", "format", format);
  if (r.problems.size() == before_format && format != kProgramFormatId) {
    r.Error("/format", "expected \"" + std::string(kProgramFormatId) + "\", got \"" + format + "\"");
  }
  std::int64_t version = 0;
  const std::size_t before_version = r.problems.size();
  r.Int(root, "", "version", version, 0, kMaxId);
  if (r.problems.size() == before_version && version != kProgramFormatVersion) {
    r.Error("/version", "version " + std::to_string(version) + " is not supported (expected " +
                            std::to_string(kProgramFormatVersion) + ")");
  }
  r.String(root, "", "plan_hash", doc.plan_hash);
  for (const char* which : {"cell", "cage"}) {
    const json* j = r.Member(root, "", which);
    const std::string p = std::string("/") + which;
    if (!r.Object(j, p)) continue;
    const bool cell = which[1] == 'e';
    r.String(*j, p, "name", cell ? doc.cell_name : doc.cage_name);
    r.String(*j, p, "hash", cell ? doc.cell_hash : doc.cage_hash);
  }
  const json* systems = r.Member(root, "", "systems");
  if (r.Array(systems, "/systems")) {
    if (systems->size() != static_cast<std::size_t>(kNumRobots)) {
      r.Error("/systems", "expected 3 systems, got " + std::to_string(systems->size()));
    } else {
      for (int rb = 0; rb < kNumRobots; ++rb) {
        const json& sys = (*systems)[static_cast<std::size_t>(rb)];
        const std::string p = "/systems/" + std::to_string(rb);
        if (!r.Object(&sys, p)) continue;
        std::int64_t robot = 0;
        r.Int(sys, p, "robot", robot, 1, kNumRobots);
        if (robot != 0 && robot != rb + 1) {
          r.Error(p + "/robot", "expected robot " + std::to_string(rb + 1) + " at this place");
        }
        const json* joints = r.Member(sys, p, "joints");
        if (!r.Array(joints, p + "/joints")) continue;
        if (joints->size() != static_cast<std::size_t>(kRobotDof)) {
          r.Error(p + "/joints", "expected 9 joints, got " + std::to_string(joints->size()));
          continue;
        }
        for (int j = 0; j < kRobotDof; ++j) {
          const json& jj = (*joints)[static_cast<std::size_t>(j)];
          const std::string pj = p + "/joints/" + std::to_string(j);
          if (!r.Object(&jj, pj)) continue;
          r.String(jj, pj, "name",
                   doc.joint_names[static_cast<std::size_t>(planning::RobotOffset(rb) + j)]);
          std::string unit;
          const std::size_t before = r.problems.size();
          r.String(jj, pj, "unit", unit);
          if (r.problems.size() == before && unit != JointUnit(j)) {
            r.Error(pj + "/unit", "expected \"" + std::string(JointUnit(j)) + "\", got \"" +
                                      unit + "\"");
          }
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
      ReadBar(r, (*bars)[i], "/bars/" + std::to_string(i), doc.bars[i]);
    }
  }
  const std::size_t before_hash = r.problems.size();
  r.String(root, "", "content_hash", result.content_hash);
  if (r.problems.size() == before_hash) {
    const std::size_t at = text.find(kHashKey);
    if (result.content_hash.empty()) {
      r.Error("/content_hash", "must not be empty");
    } else if (at == std::string_view::npos) {
      r.Error("/content_hash", "must follow \"bars\" as ,\"content_hash\":\"... (compact form)");
    } else {
      const std::string computed = HashText(text.substr(0, at + 1));
      if (computed != result.content_hash) {
        r.Error("/content_hash", "the file says " + result.content_hash +
                                     " but its hashed bytes give " + computed);
      }
    }
  }
  for (const auto& [key, value] : root.items()) {
    static constexpr const char* kKnown[] = {"format", "version", "plan_hash", "cell",
                                             "cage",   "systems", "timing",    "bars",
                                             "content_hash"};
    bool known = false;
    for (const char* k : kKnown) known = known || key == k;
    if (!known) r.Error("/" + PointerToken(key), "unknown member");
  }
  result.problems = std::move(r.problems);
  if (!HasErrors(result.problems)) result.document = std::move(doc);
  return result;
}

}  // namespace rebarcell::formats
