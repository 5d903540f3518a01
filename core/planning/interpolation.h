#pragma once
// Dense interpolation, the three modes of seed paper §6.3: (1) joint space; (2) one TCP on a
// straight line with SLERP orientation (gantry linear, arm by IK); (3) the bar moving with the
// placing robots, which keep their grips fixed on it (gantry linear, arm by IK holding
// X_CellTcp = X_CellBar * X_BarGrip). Branch continuity in modes 2 and 3: at every step the IK
// solution nearest the previous arm joints is taken, and a step whose joints jump more than
// max_joint_jump_rad is rejected. Each returns the dense path, or the step where it fails and
// why. Every edge between consecutive waypoints is checked by the caller's EdgeCheck.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry/rigid_transform.h"
#include "core/kinematics/cell_model.h"
#include "core/planning/plan_types.h"
#include "core/planning/planner_params.h"

namespace rebarcell::planning {

enum class InterpolationFailure {
  kNone,
  kNoIk,        // no IK solution within the joint limits at that step
  kJointJump,   // the nearest IK solution is more than max_joint_jump_rad away (branch switch)
  kJointLimit,  // a gantry axis or joint leaves its limits, or the gantries' x order breaks
  kCollision,   // the edge into that step is in collision (detail names the bodies)
  kCancelled,
};
const char* ToString(InterpolationFailure failure);

// Checks the motion from waypoint a (already accepted) to waypoint b at the collision
// resolution, with the bar (if it moves) interpolated between its two poses. Empty when valid,
// else a description of the first invalid step (bodies involved).
using EdgeCheck = std::function<std::optional<std::string>(const Waypoint& a, const Waypoint& b)>;

// Applied to every interpolated configuration before it is checked, e.g. to keep an idle robot at
// the safe position that depends on the others (the middle robot between the outer two).
// Must be affine in q (so that straight edges map to straight edges). May be empty.
using StepAdjust = std::function<void(CellQ& q)>;

struct InterpolationResult {
  InterpolationFailure failure = InterpolationFailure::kNone;
  // Dense waypoints from the start (inclusive) up to the goal (inclusive) on success, up to the
  // last valid step on failure.
  std::vector<Waypoint> waypoints;
  int failed_step = -1;  // index of the step that failed (1 = the first step after the start)
  std::string detail;
  std::int64_t ik_calls = 0;

  bool ok() const { return failure == InterpolationFailure::kNone; }
};

// One robot's target in mode 2: its gantry position at the end and its TCP goal.
struct LinearTcpTarget {
  model::RobotIndex robot = 0;
  Eigen::Vector3d gantry_goal = Eigen::Vector3d::Zero();
  geometry::RigidTransform X_CellTcp_goal;
};

// One robot's grip in mode 3: the grip in the bar frame and the gantry position at the end.
struct CarryGrip {
  model::RobotIndex robot = 0;
  geometry::RigidTransform X_BarGrip;
  Eigen::Vector3d gantry_goal = Eigen::Vector3d::Zero();
};

// Mode 1: linear in joint space from `start` to `q_goal` (the bar keeps start's pose), in
// steps of at most max_step_m of any gantry axis and max_step_rad of any arm joint.
// Thread-safe (pure apart from `check`).
InterpolationResult InterpolateJoint(const kinematics::CellModel& cell, const Waypoint& start,
                                     const CellQ& q_goal, const InterpolationParams& params,
                                     const EdgeCheck& check, const StepAdjust& adjust = {});

// Mode 2: every robot in `targets` moves its TCP on a straight line (SLERP orientation) from
// its pose at `start` to its goal while its gantry moves linearly; all robots share one step
// count; other robots keep their joints; the bar keeps start's pose.
InterpolationResult InterpolateLinearTcp(const kinematics::CellModel& cell, const Waypoint& start,
                                         const std::vector<LinearTcpTarget>& targets,
                                         const InterpolationParams& params,
                                         const EdgeCheck& check, const StepAdjust& adjust = {});

// Mode 3: the bar moves from start.X_CellBar to X_CellBar_goal (translation linear, SLERP);
// each gripping robot's gantry moves linearly to its goal and its arm follows by IK with the TCP
// on its grip. Steps bound the bar's point travel by max_step_m using `bar_lever_m` (largest
// distance of a bar point from the bar frame origin).
InterpolationResult InterpolateBarCarry(const kinematics::CellModel& cell, const Waypoint& start,
                                        const geometry::RigidTransform& X_CellBar_goal,
                                        const std::vector<CarryGrip>& grips, double bar_lever_m,
                                        const InterpolationParams& params, const EdgeCheck& check,
                                        const StepAdjust& adjust = {});

// Solves robot `robot`'s arm for its TCP at X_CellTcp with the gantry at `gantry`, choosing the
// solution nearest `arm_seed`. Empty when there is none within the limits.
std::optional<kinematics::ArmQ> SolveArmIk(const kinematics::CellModel& cell,
                                           model::RobotIndex robot, const Eigen::Vector3d& gantry,
                                           const geometry::RigidTransform& X_CellTcp,
                                           const kinematics::ArmQ& arm_seed);

// All IK solutions (within limits) for the TCP at X_CellTcp with the gantry at `gantry`, sorted
// by distance to `arm_seed`.
std::vector<kinematics::ArmQ> SolveArmIkAll(const kinematics::CellModel& cell,
                                            model::RobotIndex robot, const Eigen::Vector3d& gantry,
                                            const geometry::RigidTransform& X_CellTcp,
                                            const kinematics::ArmQ& arm_seed);

}  // namespace rebarcell::planning
