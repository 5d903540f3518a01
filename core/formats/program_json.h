#pragma once
// Program JSON (docs/formats/program-json.md): what the cell PC executes, made from a verified
// plan. Per bar, in installation order, a list of steps: synchronized moves of the three
// gantry-robot systems (time-stamped joint trajectories), and tool actions (close gripper, open
// gripper, tie). After every step the program states the bar's expected state, so that the cell
// (and the cell simulator) can check it. Deterministic bytes and a content hash, like plan JSON.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/formats/plan_json.h"
#include "core/formats/problem.h"
#include "core/model/ids.h"
#include "core/planning/plan_types.h"

namespace rebarcell::formats {

inline constexpr std::string_view kProgramFormatId = "rebarcell.program";
inline constexpr int kProgramFormatVersion = 1;

// What a step does.
enum class ProgramStepKind {
  kMove,          // the three systems follow `t_s` / `q` together (one time base)
  kCloseGripper,  // `robot`'s gripper closes on the bar (robots 1 and 3)
  kOpenGripper,   // `robot`'s gripper opens
  kTie,           // `robot` (the tying robot) ties tie `tie`; the plan allowed `duration_s`
};
std::string_view ToString(ProgramStepKind kind);

// Where the bar is.
enum class BarPhase {
  kInFixture,  // in the fixture, not held
  kHeld,       // held by the robots in `held_by`, not yet in its place
  kInPlace,    // in its place in the cage (possibly still held)
};
std::string_view ToString(BarPhase phase);

// The bar's expected state after a step (cell frame, SI).
struct ProgramBarState {
  BarPhase phase = BarPhase::kInFixture;
  std::vector<model::RobotIndex> held_by;  // robots whose gripper is closed on the bar, sorted
  std::vector<model::TieId> tied;          // ties made on this bar so far, in order
  Eigen::Vector3d xyz_m = Eigen::Vector3d::Zero();
  Eigen::Vector4d quat_wxyz = Eigen::Vector4d(1.0, 0.0, 0.0, 0.0);
};

// One step. Times are seconds from the start of the bar (the plan's time base).
struct ProgramStep {
  ProgramStepKind kind = ProgramStepKind::kMove;
  // kMove: the plan segment it comes from and how it was made.
  planning::SegmentKind segment = planning::SegmentKind::kHome;
  planning::MotionKind motion = planning::MotionKind::kJoint;
  std::optional<model::RobotIndex> robot;  // tool actions: whose tool (0-based here)
  std::optional<model::TieId> tie;         // kTie
  double t_start_s = 0.0;
  double t_end_s = 0.0;
  // kMove: sample times (non-decreasing) and the 27 joints at each (CellModel order, m / rad).
  // The file splits each sample into the three systems' 9 joints.
  std::vector<double> t_s;
  std::vector<planning::CellQ> q;
  ProgramBarState after;
};

// One bar's program.
struct ProgramBar {
  model::RebarId bar;
  std::string mark;
  double cycle_time_s = 0.0;
  ProgramBarState initial;  // before the first step: in the fixture, at the plan's first pose
  std::vector<ProgramStep> steps;
};

// A whole program. Plain data; thread-compatible.
struct ProgramDocument {
  std::string plan_hash;  // PlanContentHash of the plan it was made from
  std::string cell_name;
  std::string cell_hash;
  std::string cage_name;
  std::string cage_hash;
  std::array<std::string, planning::kCellDof> joint_names = DefaultJointNames();
  planning::TimingParams timing;
  std::vector<ProgramBar> bars;
};

// The result of MakeProgram: the program when there is no error, and every problem (JSON
// pointers into the plan document).
struct ProgramBuildResult {
  std::optional<ProgramDocument> program;
  std::vector<Problem> problems;
};

// Turns a plan into a program. Refuses (problems, no program) what CheckPlanExportable refuses,
// and a plan whose tool actions do not add up: a release by a robot whose gripper is not closed,
// a bar that ends with a gripper still closed. Derivation (docs/formats/program-json.md): each
// plan segment becomes a move step; a `grasp` segment is followed by close_gripper for each of
// its gripping robots (else its robot); a `release` segment is preceded by open_gripper for its
// robot; the first `tie` segment of a tie with tie contact and a dwell waypoint is split there by
// a tie step lasting the dwell (later dwells at the same tie are waits). A tie whose segments
// have no dwell is refused.
// Thread-safe (pure function).
ProgramBuildResult MakeProgram(const PlanDocument& plan);

// The program as bytes: one line per bar, members in the documented order, numbers in shortest
// round-trip form, "content_hash" last; `content_hash`, when given, gets that hash
// (ProgramContentHash(program), without serializing the program again). Throws
// std::invalid_argument on a non-finite number. Thread-safe.
std::string WriteProgramJson(const ProgramDocument& program, std::string* content_hash = nullptr);

// "fnv1a64:" + 16 hex digits over the bytes of WriteProgramJson(program) before
// `,"content_hash"`.
std::string ProgramContentHash(const ProgramDocument& program);

// The result of reading a program.
struct ProgramReadResult {
  std::optional<ProgramDocument> document;
  std::vector<Problem> problems;
  std::string content_hash;
};

// Reads a program; checks the format id and version, every member's type and range, sizes (9
// joints per system, 3 systems, 3 / 4 pose numbers), unit quaternions, times non-decreasing
// within a bar, step times consistent with their samples, and the content hash. Never throws on
// bad input. Thread-safe.
ProgramReadResult ReadProgramJson(std::string_view text);

}  // namespace rebarcell::formats
