#include "core/formats/rapid.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>

namespace rebarcell::formats {

namespace {

using planning::kCellDof;
using planning::kNumRobots;
using planning::kRobotDof;

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kSameQ = 1e-9;  // m / rad: consecutive samples closer than this are one target
constexpr std::size_t kMaxProblems = 100;

std::string TaskName(int robot) { return "T_ROB" + std::to_string(robot + 1); }

// `v` with `decimals` (0..9) decimals, never outside [lo, hi] (rounded inwards when needed); no
// "-0". Appended to `out`. std::to_chars with a precision writes what printf("%.*f") writes.
void AppendFixedWithin(std::string& out, double v, int decimals, double lo, double hi) {
  static constexpr double kPow10[] = {1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9};
  const double scale = kPow10[decimals];  // exactly std::pow(10.0, decimals)
  double r = std::round(v * scale) / scale;
  if (r > hi) r = std::floor(hi * scale) / scale;
  if (r < lo) r = std::ceil(lo * scale) / scale;
  if (r == 0.0) r = 0.0;
  char buf[400];  // enough for any double in fixed notation
  const auto end = std::to_chars(buf, buf + sizeof buf, r, std::chars_format::fixed, decimals).ptr;
  const char* begin = buf;
  // A negative value that rounds to zero at this precision ("-0.000") loses its sign.
  if (buf[0] == '-' && std::all_of(buf + 1, end, [](char c) { return c == '0' || c == '.'; })) ++begin;
  out.append(begin, static_cast<std::size_t>(end - begin));
}

std::string FixedWithin(double v, int decimals, double lo, double hi) {
  std::string s;
  AppendFixedWithin(s, v, decimals, lo, hi);
  return s;
}

std::string Fixed(double v, int decimals) {
  return FixedWithin(v, decimals, -INFINITY, INFINITY);
}

// One move in the generated code: a sample of a move step.
struct RapidMove {
  std::size_t step = 0;
  std::size_t sample = 0;
  bool to_start = false;   // the first move of the bar: speed rcToStart, no \T
  double duration_s = 0.0; // \T
  bool fine = false;       // the last move of its step
};

// A piece of a bar in the order all tasks execute it.
struct Piece {
  enum class Kind { kSection, kTool } kind = Kind::kSection;
  std::vector<RapidMove> moves;  // kSection
  std::size_t step = 0;          // kTool: the program step
};

class RapidWriter {
 public:
  RapidWriter(const ProgramDocument& p, const kinematics::CellModel& cell, const RapidOptions& o)
      : p_(p), cell_(cell), o_(o), limits_(cell.joint_limits()) {}

  RapidExport Run() {
    RapidExport out;
    CheckJointNames();
    std::vector<std::vector<Piece>> bars;
    for (std::size_t b = 0; b < p_.bars.size(); ++b) bars.push_back(Pieces(b));
    if (problems_.size() > kMaxProblems) {
      const std::size_t more = problems_.size() - kMaxProblems;
      problems_.resize(kMaxProblems);
      problems_.push_back({Severity::kError, "", "... and " + std::to_string(more) +
                                                     " more problems of this kind"});
    }
    if (HasErrors(problems_)) {
      out.problems = std::move(problems_);
      return out;
    }
    program_hash_ = o_.program_hash.empty() ? ProgramContentHash(p_) : o_.program_hash;
    for (int r = 0; r < kNumRobots; ++r) {
      out.files.push_back({TaskName(r), TaskName(r) + ".mod", Module(r, bars)});
    }
    out.files.push_back({"", "README.md", Readme()});
    return out;
  }

 private:
  void Error(std::string where, std::string message) {
    problems_.push_back({Severity::kError, std::move(where), std::move(message)});
  }

  void CheckJointNames() {
    for (int j = 0; j < kCellDof; ++j) {
      if (p_.joint_names[static_cast<std::size_t>(j)] != cell_.joint_name(j)) {
        Error("/systems/" + std::to_string(j / kRobotDof) + "/joints/" +
                  std::to_string(j % kRobotDof) + "/name",
              "the program's joint " + std::to_string(j) + " is \"" +
                  p_.joint_names[static_cast<std::size_t>(j)] + "\" but the cell's is \"" +
                  cell_.joint_name(j) + "\": the program was made for another cell");
      }
    }
  }

  void CheckLimits(const planning::CellQ& q, const std::string& ptr) {
    for (int j = 0; j < kCellDof; ++j) {
      const kinematics::JointLimits& l = limits_[static_cast<std::size_t>(j)];
      if (q[j] >= l.lower && q[j] <= l.upper) continue;
      const int r = j / kRobotDof;
      const int k = j % kRobotDof;
      const bool gantry = k < 3;
      char msg[256];
      std::snprintf(msg, sizeof msg, "%s = %.17g %s is outside the cell's limits [%.6g, %.6g]%s",
                    cell_.joint_name(j).c_str(), q[j], gantry ? "m" : "rad", l.lower, l.upper,
                    gantry ? "" : " rad");
      Error(ptr + "/systems/" + std::to_string(r) + "/" + std::to_string(k), msg);
    }
  }

  std::vector<Piece> Pieces(std::size_t b) {
    const ProgramBar& bar = p_.bars[b];
    const std::string bptr = "/bars/" + std::to_string(b);
    std::vector<Piece> pieces;
    bool have_prev = false;
    planning::CellQ q_prev = planning::CellQ::Zero();
    double t_prev = 0.0;
    for (std::size_t s = 0; s < bar.steps.size(); ++s) {
      const ProgramStep& st = bar.steps[s];
      const std::string sptr = bptr + "/steps/" + std::to_string(s);
      if (st.kind != ProgramStepKind::kMove) {
        Piece tool;
        tool.kind = Piece::Kind::kTool;
        tool.step = s;
        pieces.push_back(tool);
        continue;
      }
      if (pieces.empty() || pieces.back().kind != Piece::Kind::kSection) pieces.emplace_back();
      std::vector<RapidMove>& moves = pieces.back().moves;
      const std::size_t first_of_step = moves.size();
      for (std::size_t i = 0; i < st.q.size(); ++i) {
        CheckLimits(st.q[i], sptr + "/trajectory");
        RapidMove m;
        m.step = s;
        m.sample = i;
        if (!have_prev) {
          m.to_start = true;
        } else {
          const double dq = (st.q[i] - q_prev).cwiseAbs().maxCoeff();
          const double dt = st.t_s[i] - t_prev;
          if (dq <= kSameQ) {  // the same target: the cell stands (e.g. during a tool action)
            t_prev = std::max(t_prev, st.t_s[i]);
            continue;
          }
          if (!(dt > 0.0)) {
            Error(sptr + "/trajectory/t_s/" + std::to_string(i),
                  "the cell moves (up to " + Fixed(dq, 9) + " m or rad) in " + Fixed(dt, 9) +
                      " s: no time for the move");
            continue;
          }
          m.duration_s = dt;
        }
        have_prev = true;
        q_prev = st.q[i];
        t_prev = st.t_s[i];
        moves.push_back(m);
      }
      if (moves.size() > first_of_step) {
        moves.back().fine = true;
      } else if (!moves.empty()) {
        moves.back().fine = true;  // the step repeated its start: the previous move stops there
      }
    }
    // A section without moves (every sample a repeat) is dropped.
    pieces.erase(std::remove_if(pieces.begin(), pieces.end(),
                                [](const Piece& p) {
                                  return p.kind == Piece::Kind::kSection && p.moves.empty();
                                }),
                 pieces.end());
    return pieces;
  }

  // The jointtarget of robot r at q, appended to `s`.
  void AppendJointTarget(std::string& s, int r, const planning::CellQ& q) const {
    s += "[[";
    for (int k = 3; k < kRobotDof; ++k) {
      const int j = planning::RobotOffset(r) + k;
      const kinematics::JointLimits& l = limits_[static_cast<std::size_t>(j)];
      if (k > 3) s += ",";
      AppendFixedWithin(s, q[j] * kRadToDeg, 4, l.lower * kRadToDeg, l.upper * kRadToDeg);
    }
    s += "],[";
    for (int k = 0; k < 3; ++k) {
      const int j = planning::RobotOffset(r) + k;
      const kinematics::JointLimits& l = limits_[static_cast<std::size_t>(j)];
      AppendFixedWithin(s, q[j] * 1000.0, 2, l.lower * 1000.0, l.upper * 1000.0);
      s += ",";
    }
    s += "9E9,9E9,9E9]]";
  }

  std::string Module(int r, const std::vector<std::vector<Piece>>& bars) const {
    const std::string task = TaskName(r);
    const std::string tool(r == 1 ? kRapidTyingTool : kRapidGripperTool);
    std::string m;
    m += "MODULE Rebarcell_" + task + "\n";
    m += "  ! Generated by rebarcell (docs/formats/rapid.md). Do not edit: export again.\n";
    m += "  ! Task " + task + ": robot " + std::to_string(r + 1) + " (" +
         cell_.robot(r).name + "), gantry x/y/z = eax_a/eax_b/eax_c in mm, arm in degrees.\n";
    m += "  ! Program " + program_hash_ + " from plan " + p_.plan_hash + ".\n";
    m += "  ! Cell \"" + Comment(p_.cell_name) + "\" " + Comment(p_.cell_hash) + ", cage \"" +
         Comment(p_.cage_name) + "\" " + Comment(p_.cage_hash) + ".\n";
    m += "  ! Speed override of the plan " + Fixed(p_.timing.speed_override, 3) +
         "; move times (\\T) come from the plan.\n";
    m += "  ! Needs from the integrator's module: PERS tooldata " + tool + "; PROC ";
    if (r == 1) {
      m += std::string(kRapidTie) + "(num tie_id)";
    } else {
      m += std::string(kRapidCloseGripper) + ", PROC " + std::string(kRapidOpenGripper);
    }
    if (r == 0) m += ", PROC " + std::string(kRapidBarStart) + ", PROC " + std::string(kRapidBarDone);
    m += ".\n";
    m += "  PERS tasks rcAllTasks{3} := [[\"T_ROB1\"],[\"T_ROB2\"],[\"T_ROB3\"]];\n";
    m += "  CONST speeddata rcToStart := [" + Fixed(o_.to_start_tcp_mm_per_s, 1) + "," +
         Fixed(o_.to_start_orient_deg_per_s, 1) + "," + Fixed(o_.to_start_linear_eax_mm_per_s, 1) +
         ",15];\n";
    m += "  CONST speeddata rcTimed := [1000,500,1000,100];  ! replaced by \\T on every timed move\n";
    for (std::size_t b = 0; b < bars.size(); ++b) {
      const std::string k = std::to_string(b + 1);
      m += "  VAR syncident rcBar" + k + ";\n";
      int section = 0;
      for (const Piece& piece : bars[b]) {
        if (piece.kind != Piece::Kind::kSection) continue;
        const std::string n = k + "_" + std::to_string(++section);
        m += "  VAR syncident rcOn" + n + ";\n";
        m += "  VAR syncident rcOff" + n + ";\n";
      }
    }
    m += "  VAR syncident rcEnd;\n\n";
    m += "  PROC main()\n";
    for (std::size_t b = 0; b < bars.size(); ++b) m += "    RcBar" + std::to_string(b + 1) + ";\n";
    m += "    WaitSyncTask rcEnd, rcAllTasks;\n";
    m += "  ENDPROC\n";
    for (std::size_t b = 0; b < bars.size(); ++b) {
      const ProgramBar& bar = p_.bars[b];
      const std::string k = std::to_string(b + 1);
      const std::string id = std::to_string(bar.bar.value());
      m += "\n  PROC RcBar" + k + "()\n";
      m += "    ! Bar " + id + (bar.mark.empty() ? "" : " \"" + Comment(bar.mark) + "\"") +
           ", number " + k + " of " + std::to_string(bars.size()) + "; planned cycle " +
           Fixed(bar.cycle_time_s, 3) + " s.\n";
      m += "    WaitSyncTask rcBar" + k + ", rcAllTasks;\n";
      if (r == 0) m += "    " + std::string(kRapidBarStart) + " " + id + ";\n";
      int section = 0;
      for (const Piece& piece : bars[b]) {
        if (piece.kind == Piece::Kind::kTool) {
          const ProgramStep& st = bar.steps[piece.step];
          if (!st.robot || *st.robot != r) continue;
          switch (st.kind) {
            case ProgramStepKind::kCloseGripper:
              m += "    " + std::string(kRapidCloseGripper) + ";\n";
              break;
            case ProgramStepKind::kOpenGripper:
              m += "    " + std::string(kRapidOpenGripper) + ";\n";
              break;
            case ProgramStepKind::kTie:
              m += "    " + std::string(kRapidTie) + " " + std::to_string(st.tie->value()) +
                   ";  ! planned dwell " + Fixed(st.t_end_s - st.t_start_s, 3) + " s\n";
              break;
            case ProgramStepKind::kMove: break;
          }
          continue;
        }
        const std::string n = k + "_" + std::to_string(++section);
        m += "    SyncMoveOn rcOn" + n + ", rcAllTasks;\n";
        int ident = 0;
        for (const RapidMove& mv : piece.moves) {
          const ProgramStep& st = bar.steps[mv.step];
          ident += 10;
          m += "    MoveAbsJ ";
          AppendJointTarget(m, r, st.q[mv.sample]);
          m += " \\ID:=";
          m += std::to_string(ident);
          m += ", ";
          if (mv.to_start) {
            m += "rcToStart, fine, ";
          } else {
            m += "rcTimed \\T:=";
            AppendFixedWithin(m, std::max(mv.duration_s, 0.001), 4, -INFINITY, INFINITY);
            m += ", ";
            m += mv.fine ? std::string_view("fine") : std::string_view(o_.inner_zone);
            m += ", ";
          }
          m += tool;
          m += ";\n";
        }
        m += "    SyncMoveOff rcOff" + n + ";\n";
      }
      if (r == 0) m += "    " + std::string(kRapidBarDone) + " " + id + ";\n";
      m += "  ENDPROC\n";
    }
    m += "ENDMODULE\n";
    return m;
  }

  // Text safe inside a RAPID comment line (printable ASCII, no line breaks).
  static std::string Comment(const std::string& s) {
    std::string out;
    for (unsigned char c : s) out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
    return out;
  }

  std::string Readme() const {
    std::string t;
    t += "# RAPID MultiMove export\n\n";
    t += "Generated by rebarcell from plan `" + p_.plan_hash + "` (program `" +
         program_hash_ + "`), cage \"" + Comment(p_.cage_name) + "\", cell \"" +
         Comment(p_.cell_name) + "\", " + std::to_string(p_.bars.size()) + " bars.\n\n";
    t += "Files: `T_ROB1.mod`, `T_ROB2.mod`, `T_ROB3.mod`, one module per motion task of a\n"
         "MultiMove system (robot 1, 2, 3; the gantry of each robot is its task's external\n"
         "axes eax_a, eax_b, eax_c in mm).\n\n";
    t += "To load:\n\n"
         "1. The controller must run a MultiMove system with the tasks T_ROB1, T_ROB2, T_ROB3,\n"
         "   each with its arm and its gantry (3 linear external axes, calibrated so that the\n"
         "   axis values equal the cell description's gantry coordinates in mm).\n"
         "2. Each task needs the integrator's module (e.g. `RebarcellCell.sys`, loaded in all\n"
         "   three tasks) declaring: `PERS tooldata rcGripper` (T_ROB1, T_ROB3) and\n"
         "   `PERS tooldata rcTyingTool` (T_ROB2) with the TCP and load of the cell description;\n"
         "   `PROC RcCloseGripper()` and `PROC RcOpenGripper()` (T_ROB1, T_ROB3), which return\n"
         "   once the gripper is closed / open; `PROC RcTie(num tie_id)` (T_ROB2), which makes\n"
         "   the tie and returns; `PROC RcBarStart(num bar_id)` and `PROC RcBarDone(num bar_id)`\n"
         "   (T_ROB1), for progress reporting. None of them may move the robot.\n"
         "3. Copy the three files to the controller (e.g. `HOME:/rebarcell/`) and load each into\n"
         "   its task (RobotStudio, or `Load \\Dynamic, \"HOME:/rebarcell/T_ROB1.mod\";`).\n"
         "4. Bring the robots to their home configurations, then start `main` in all three\n"
         "   tasks. The first move of every bar goes to the bar's first configuration (home) at\n"
         "   `rcToStart` speed; it is a no-op when the robots are already there.\n\n";
    t += "Every move after that takes the time the plan gives it (`\\T`), at the plan's speed\n"
         "override; the moves are the plan's verified waypoints, one MoveAbsJ each.\n";
    return t;
  }

  const ProgramDocument& p_;
  const kinematics::CellModel& cell_;
  const RapidOptions& o_;
  const std::array<kinematics::JointLimits, kCellDof>& limits_;
  std::vector<Problem> problems_;
  std::string program_hash_;  // ProgramContentHash(p_)
};

}  // namespace

RapidExport WriteRapid(const ProgramDocument& program, const kinematics::CellModel& cell,
                       const RapidOptions& options) {
  return RapidWriter(program, cell, options).Run();
}

}  // namespace rebarcell::formats
