#pragma once
// The verifier: an independent re-check of a bar plan. It shares only the kinematics
// (CellModel) and the collision world with the planner, and reads the bar's grips, ties and
// installation order from the cage itself, not from the planner's task. It reports every
// violation, not just the first.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/collision/collision_queries.h"
#include "core/collision/collision_world.h"
#include "core/collision/query_context.h"
#include "core/kinematics/cell_model.h"
#include "core/model/cage.h"
#include "core/planning/plan_types.h"

namespace rebarcell::planning {

// Tolerances of the verifier (issue [P1] item 9). These are safety limits: never loosen them to
// make a plan pass.
struct VerifierParams {
  double max_joint_jump_rad = 0.17453292519943295;  // 10° between consecutive waypoints
  double max_gantry_jump_m = 0.05;                  // 50 mm between consecutive waypoints
  double grip_tolerance_m = 0.0005;                 // TCP on its grip frame while holding
  double grip_tolerance_rad = 0.0017453292519943296;  // 0.1°
  double bar_target_tolerance_m = 0.0005;           // the bar ends at its place
  double bar_target_tolerance_rad = 0.0017453292519943296;
  double tie_tolerance_m = 0.001;                   // tying TCP at the tie frame
  double tie_axis_tolerance_rad = 0.017453292519943295;  // tool axis along the tie's z (1°)
  double max_tool_backoff_m = 0.1;  // a gripper moving on/off its grip stays on the grip's axis
                                    // within this distance (release / regrasp)
  double home_tolerance = 1e-6;     // m / rad: robots start and end at home
  collision::MotionOptions motion;  // collision resolution between waypoints (5 mm, 1°)
};

enum class ViolationKind {
  kMalformed,      // the plan is not a success, or has no waypoints, or a bad segment
  kCollision,      // a waypoint or the motion to it collides (bodies listed)
  kJointLimit,     // a joint or gantry axis outside its limits, or the gantry x order broken
  kJointJump,      // consecutive waypoints too far apart
  kDiscontinuity,  // a segment does not start where the previous one ended
  kGripOffset,     // a gripping robot's TCP is off its grip frame
  kBarTarget,      // the bar does not end at its place in the cage
  kTieMissed,      // a tie of the bar's tie order is not reached (or out of order)
  kTieOffset,      // the tying tool in contact mode is off the tie's axis
  kNotHome,        // the robots do not start or end at home
};
std::string_view ToString(ViolationKind kind);

struct Violation {
  ViolationKind kind = ViolationKind::kMalformed;
  int segment = -1;  // index in plan.segments, -1 for the plan as a whole
  int step = -1;     // waypoint index in the segment, -1 for the segment as a whole
  std::string bodies;   // the colliding bodies ("robot 2 link_3 vs bar A-17"), if any
  std::string message;  // what is wrong, with numbers
};

struct Verdict {
  bool ok = false;
  std::vector<Violation> violations;
  std::int64_t states_checked = 0;  // collision states examined
  std::int64_t edges_checked = 0;
};

// Verifies `plan` of bar plan.bar of `cage` against the cage as it stands at each moment (the
// bars before plan.bar in the installation order, plus the bar itself at the pose each waypoint
// gives). `world` must be the collision world of (cell, cage). Thread-safe: reads `cell`,
// `world`, `cage` and `plan`; writes only `context`.
Verdict VerifyBarPlan(const kinematics::CellModel& cell, const collision::CollisionWorld& world,
                      collision::QueryContext& context, const model::Cage& cage,
                      const BarPlan& plan, const VerifierParams& params = {});

// "ok" or one line per violation.
std::string DescribeVerdict(const Verdict& verdict);

}  // namespace rebarcell::planning
