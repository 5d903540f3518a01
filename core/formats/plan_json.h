#pragma once
// Plan JSON (docs/formats/plan-json.md): a whole cage's plan as the cell and independent
// checkers read it. Deterministic bytes (fixed member order, shortest round-trip numbers) and a
// content hash over everything but the report. The types here mirror the file one to one, so
// that write -> read -> write gives the same bytes.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/formats/problem.h"
#include "core/model/ids.h"
#include "core/planning/plan_types.h"
#include "core/planning/time_parameterization.h"

namespace rebarcell::formats {

inline constexpr std::string_view kPlanFormatId = "rebarcell.plan";
// Version 2 writes each segment's joints that stay at their first value once (docs/formats/
// plan-json.md); the reader also reads version 1 (every waypoint with all 27 joints).
inline constexpr int kPlanFormatVersion = 2;
inline constexpr int kPlanFormatOldestVersion = 1;

// A time-stamped waypoint: the 27 joints (CellModel order, m / rad) and the held bar's pose.
struct PlanJsonWaypoint {
  double t_s = 0.0;
  planning::CellQ q = planning::CellQ::Zero();
  Eigen::Vector3d bar_xyz_m = Eigen::Vector3d::Zero();
  Eigen::Vector4d bar_quat_wxyz = Eigen::Vector4d(1.0, 0.0, 0.0, 0.0);
};

// A segment as in planning::Segment, with times; robots 0-based here, 1-based in the file.
struct PlanJsonSegment {
  planning::SegmentKind kind = planning::SegmentKind::kHome;
  planning::MotionKind motion = planning::MotionKind::kJoint;
  std::optional<model::TieId> tie;
  std::optional<model::RobotIndex> robot;
  std::vector<model::RobotIndex> gripping;
  bool bar_in_place = false;
  bool tie_contact = false;
  std::optional<int> dwell_waypoint;  // index into `waypoints` where the cell stays dwell_s
  double dwell_s = 0.0;
  std::vector<PlanJsonWaypoint> waypoints;
};

// A tie event: the tying tool at tie `tie` from t_s for dwell_s seconds.
struct PlanJsonTieEvent {
  model::TieId tie;
  double t_s = 0.0;
  double dwell_s = 0.0;
};

// One bar, in installation order.
struct PlanJsonBar {
  model::RebarId bar;
  std::string mark;
  planning::PlanStatus status = planning::PlanStatus::kInvalidTask;
  std::string message;
  std::uint64_t seed = 0;
  std::optional<model::TieId> failed_tie;
  std::optional<int> failed_waypoint;
  std::optional<model::RebarId> blocking_bar;
  bool reused = false;  // planned by offsetting a translated twin's plan (re-verified)
  double cycle_time_s = 0.0;
  double tying_time_s = 0.0;
  std::vector<PlanJsonSegment> segments;
  std::vector<PlanJsonTieEvent> tie_events;
};

// The report (not covered by the content hash: it holds wall-clock values). The caller fills it.
struct PlanJsonReport {
  std::int64_t bars_total = 0;
  std::int64_t bars_planned = 0;
  std::int64_t bars_failed = 0;
  std::int64_t bars_reused = 0;
  bool verified = false;
  double planning_wall_s = 0.0;
  double planning_cpu_s = 0.0;
  double cycle_time_s = 0.0;
  double ties_per_hour = 0.0;
};

// "robot_1.gantry_x", ..., "robot_3.joint_6": the joint names of a cell whose robots are named
// robot_1..robot_3 (the default cell's).
std::array<std::string, planning::kCellDof> DefaultJointNames();

// A whole plan document. Plain data; thread-compatible.
struct PlanDocument {
  std::string cell_name;
  std::string cell_hash;  // content hash of the cell file, as the caller computed it
  std::string cage_name;
  std::string cage_hash;
  // The 27 joint names in CellModel order (CellModel::joint_name); units are fixed: m for the
  // gantry axes, rad for the arm joints.
  std::array<std::string, planning::kCellDof> joint_names = DefaultJointNames();
  std::uint64_t seed = 0;
  planning::TimingParams timing;
  std::vector<PlanJsonBar> bars;
  PlanJsonReport report;
};

// The file entry of one bar from its plan and its timing (TimeParameterize of the same plan).
// Throws std::invalid_argument when `timed` does not match `plan` (segment or waypoint counts).
PlanJsonBar MakePlanJsonBar(const planning::BarPlan& plan, std::string mark,
                            const planning::TimedBarPlan& timed, bool reused = false);

// The document as bytes: one line of compact JSON plus "\n", members in the documented order,
// numbers in shortest round-trip form, "content_hash" before "report". Throws
// std::invalid_argument on a non-finite number (a caller's bug). Thread-safe.
std::string WritePlanJson(const PlanDocument& doc);

// "fnv1a64:" + 16 hex digits: FNV-1a 64 over the hashed prefix of WritePlanJson(doc) (every
// byte before `"content_hash"`; see docs/formats/plan-json.md).
std::string PlanContentHash(const PlanDocument& doc);

// The result of reading a plan: the document when there is no error, every problem found (JSON
// pointers), and the hash the file states.
struct PlanReadResult {
  std::optional<PlanDocument> document;
  std::vector<Problem> problems;
  std::string content_hash;
};

// "fnv1a64:" + 16 hex digits: FNV-1a 64 over the bytes of a file as read (the convention for
// PlanDocument::cell_hash and cage_hash: docs/formats/plan-json.md). Thread-safe.
std::string FileContentHash(std::string_view bytes);

// Why `doc` must not be turned into a program for the cell: the report does not say verified,
// a bar did not plan (status other than success, or no segments), there are no bars, a bar id
// repeats. Empty when it may be exported. Each problem has the JSON pointer of the offending
// member. Thread-safe.
std::vector<Problem> CheckPlanExportable(const PlanDocument& doc);

// Reads a plan document; checks the format id and version, every member's type and range, the
// sizes (27 joints, 3 / 4 pose numbers), unit quaternions (|q| within 1e-6 of 1), timestamps
// non-decreasing, and that "content_hash" matches the bytes. Never throws on bad input.
PlanReadResult ReadPlanJson(std::string_view text);

}  // namespace rebarcell::formats
