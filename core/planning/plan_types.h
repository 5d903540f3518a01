#pragma once
// Result types of the one-bar planner: segments of dense 27-DOF waypoints with the bar's pose at
// each, the plan status with a reason a person can act on, and statistics. SI units, cell frame.

#include <cstdint>
#include <optional>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/geometry/rigid_transform.h"
#include "core/model/cage.h"
#include "core/model/ids.h"

namespace rebarcell::planning {

// Cancellation: the caller requests a stop; planners poll it between samples and iterations.
using StopToken = std::stop_token;

// Number of joints of the cell: three robots of 9 DOF (gantry x, y, z, then arm J1..J6).
inline constexpr int kCellDof = 27;
inline constexpr int kRobotDof = 9;
inline constexpr int kNumRobots = 3;

// A configuration of the whole cell in CellModel's joint order (robot 0: gantry x, y, z in
// metres, J1..J6 in radians; then robot 1; then robot 2).
using CellQ = Eigen::Matrix<double, kCellDof, 1>;
// One robot's 9 joints (gantry x, y, z, J1..J6).
using RobotQ = Eigen::Matrix<double, kRobotDof, 1>;

// First index of robot `robot`'s 9 joints in a CellQ.
constexpr int RobotOffset(model::RobotIndex robot) { return robot * kRobotDof; }
RobotQ GetRobotQ(const CellQ& q, model::RobotIndex robot);
void SetRobotQ(CellQ& q, model::RobotIndex robot, const RobotQ& q_robot);

// What a segment does, in build order (the order the cell executes).
enum class SegmentKind {
  kApproachPick,  // placing robots from home to just above their grips on the bar in the fixture
  kGrasp,         // placing robots move linearly onto their grips
  kTransport,     // the bar, held by both placing robots, from the fixture to above its place
  kPlace,         // the bar into its place in the cage (lowering, threading, final push)
  kTie,           // the tying robot: to a tie's approach, in to the tie, back out (tie id set)
  kRelease,       // one placing robot lets go: linear retreat along -tool z (robot set)
  kRetreat,       // one placing robot moves out of the way / away from the bar (robot set)
  kHome,          // robots back to their home configurations
};
std::string_view ToString(SegmentKind kind);

// How a segment's waypoints were made (seed paper §6.3 modes, plus sampling-based planning).
enum class MotionKind {
  kJoint,      // mode 1: linear in joint space
  kLinearTcp,  // mode 2: one TCP on a straight line, SLERP orientation
  kBarCarry,   // mode 3: the bar moves, placing robots keep their grips fixed on it
  kFreeSpace,  // RRT-Connect path, shortcut, densified
};
std::string_view ToString(MotionKind kind);

// A dense waypoint: the cell configuration and the pose of the bar being installed. The bar is
// always somewhere (fixture, carried, or in its place), so its pose is always given.
struct Waypoint {
  CellQ q = CellQ::Zero();
  geometry::RigidTransform X_CellBar;
};

// A segment: consecutive waypoints at most the collision resolution apart (in joint and TCP
// space), with what the verifier needs to know about the scene during it.
struct Segment {
  SegmentKind kind = SegmentKind::kHome;
  MotionKind motion = MotionKind::kJoint;
  std::optional<model::TieId> tie;        // kTie
  std::optional<model::RobotIndex> robot; // kRelease, kRetreat; the moving robot otherwise
  // Placing robots whose gripper holds the bar during the whole segment (their TCP must stay on
  // their grip frames; gripper-bar contact allowed).
  std::vector<model::RobotIndex> gripping;
  // True when the bar is in its place (part of the cage) for the whole segment, false when it is
  // in the fixture or being carried.
  bool bar_in_place = false;
  // True when the tying robot's nose may touch the two bars of `tie` (the tool at the tie).
  bool tie_contact = false;
  std::vector<Waypoint> waypoints;
};

// Why a bar plan failed; kSuccess otherwise.
enum class PlanStatus {
  kSuccess,
  kInvalidTask,           // the task itself is unusable (no grips for a robot, unknown tie, ...)
  kNoPlaceConfiguration,  // no valid pair of placing-robot configurations at the grips
  kNoTieConfiguration,    // the tying robot cannot reach tie `failed_tie` with its approach
  kExtractionBlocked,     // the bar cannot leave its place (lift nor threading); `blocking_bar`
  kNoTransportPath,       // the depth-first search found no path past rebar waypoint `failed_waypoint`
  kNoFreePath,            // RRT-Connect found no path for a free-space move within its budget
  kBudgetExhausted,       // a count budget ran out
  kCancelled,             // the stop token was triggered
};
std::string_view ToString(PlanStatus status);

// Planner statistics. Everything except `wall_time_s` is a deterministic count.
struct PlanStats {
  std::int64_t samples = 0;           // gantry / configuration samples drawn
  std::int64_t ik_calls = 0;          // analytic IK solves
  std::int64_t collision_checks = 0;  // state validity checks
  std::int64_t rebar_waypoints = 0;   // waypoints of the bar's path
  std::int64_t dfs_backtracks = 0;    // depth-first search steps undone
  std::int64_t rrt_iterations = 0;    // RRT-Connect iterations (all calls)
  std::int64_t rrt_calls = 0;         // RRT-Connect solves
  double wall_time_s = 0.0;           // NOT deterministic: excluded from SerializePlan
};

// The plan of one bar in build order: robots start and end at home.
struct BarPlan {
  model::RebarId bar;
  std::uint64_t seed = 0;
  PlanStatus status = PlanStatus::kInvalidTask;
  // A sentence for people: what failed, seed, bar id and the configuration at full precision.
  std::string message;
  std::optional<model::TieId> failed_tie;
  std::optional<int> failed_waypoint;
  std::optional<model::RebarId> blocking_bar;
  std::vector<Segment> segments;
  PlanStats stats;

  bool ok() const { return status == PlanStatus::kSuccess; }
};

// A byte-exact serialization of everything deterministic in `plan` (doubles as their IEEE bit
// patterns in hex; wall time left out). Two plans are the same plan iff these strings are equal.
std::string SerializePlan(const BarPlan& plan);
// FNV-1a 64-bit hash of SerializePlan(plan), as 16 hex digits.
std::string PlanHash(const BarPlan& plan);

// Total number of waypoints over all segments.
std::size_t CountWaypoints(const BarPlan& plan);

// Full-precision text of a configuration ("[x, y, ...]" with 17 significant digits), for
// failure messages that reproduce the case.
std::string FormatQ(const CellQ& q);

}  // namespace rebarcell::planning
