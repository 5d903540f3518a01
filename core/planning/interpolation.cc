#include "core/planning/interpolation.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace rebarcell::planning {

using geometry::RigidTransform;
using kinematics::ArmQ;
using kinematics::CellModel;

const char* ToString(InterpolationFailure failure) {
  switch (failure) {
    case InterpolationFailure::kNone: return "none";
    case InterpolationFailure::kNoIk: return "no_ik";
    case InterpolationFailure::kJointJump: return "joint_jump";
    case InterpolationFailure::kJointLimit: return "joint_limit";
    case InterpolationFailure::kCollision: return "collision";
    case InterpolationFailure::kCancelled: return "cancelled";
  }
  return "?";
}

std::vector<ArmQ> SolveArmIkAll(const CellModel& cell, model::RobotIndex robot,
                                const Eigen::Vector3d& gantry, const RigidTransform& X_CellTcp,
                                const ArmQ& arm_seed) {
  const RigidTransform X_CellTool0 = X_CellTcp * cell.robot(robot).tool.X_Tool0Tcp.inverse();
  const RigidTransform X_BaseTool0 = cell.X_CellBase(robot, gantry).inverse() * X_CellTool0;
  kinematics::IkResult r = kinematics::SolveOpwIk(cell.opw_arm(robot), X_BaseTool0, arm_seed);
  if (r.status != kinematics::IkStatus::kSuccess) return {};
  return std::move(r.solutions);
}

std::optional<ArmQ> SolveArmIk(const CellModel& cell, model::RobotIndex robot,
                               const Eigen::Vector3d& gantry, const RigidTransform& X_CellTcp,
                               const ArmQ& arm_seed) {
  std::vector<ArmQ> s = SolveArmIkAll(cell, robot, gantry, X_CellTcp, arm_seed);
  if (s.empty()) return std::nullopt;
  return s.front();
}

namespace {

// Limits and gantry order; empty when fine.
std::optional<std::string> LimitProblem(const CellModel& cell, const CellQ& q) {
  const auto v = cell.CheckState(q);
  if (v.empty()) return std::nullopt;
  return v.front().message;
}

int StepCount(double n) { return std::max(1, static_cast<int>(std::ceil(n - 1e-9))); }

// Appends waypoint `w` as step `step` after checking limits and the edge from the last one.
bool Accept(const CellModel& cell, const EdgeCheck& check, const Waypoint& w, int step,
            InterpolationResult& out) {
  if (auto p = LimitProblem(cell, w.q)) {
    out.failure = InterpolationFailure::kJointLimit;
    out.failed_step = step;
    out.detail = *p;
    return false;
  }
  if (auto c = check(out.waypoints.back(), w)) {
    out.failure = InterpolationFailure::kCollision;
    out.failed_step = step;
    out.detail = *c;
    return false;
  }
  out.waypoints.push_back(w);
  return true;
}

// Arm by IK nearest `prev`, rejecting branch jumps. Returns false and fills `out` on failure.
bool ArmStep(const CellModel& cell, model::RobotIndex robot, const Eigen::Vector3d& gantry,
             const RigidTransform& X_CellTcp, const ArmQ& prev, const InterpolationParams& params,
             int step, ArmQ& arm, InterpolationResult& out) {
  ++out.ik_calls;
  std::optional<ArmQ> s = SolveArmIk(cell, robot, gantry, X_CellTcp, prev);
  if (!s) {
    out.failure = InterpolationFailure::kNoIk;
    out.failed_step = step;
    out.detail = "robot " + std::to_string(robot + 1) + ": no IK solution within the limits";
    return false;
  }
  const double jump = (*s - prev).cwiseAbs().maxCoeff();
  if (jump > params.max_joint_jump_rad) {
    out.failure = InterpolationFailure::kJointJump;
    out.failed_step = step;
    std::ostringstream m;
    m << "robot " << robot + 1 << ": nearest IK solution jumps " << jump << " rad";
    out.detail = m.str();
    return false;
  }
  arm = *s;
  return true;
}

}  // namespace

InterpolationResult InterpolateJoint(const CellModel& cell, const Waypoint& start,
                                     const CellQ& q_goal, const InterpolationParams& params,
                                     const EdgeCheck& check, const StepAdjust& adjust) {
  InterpolationResult out;
  out.waypoints.push_back(start);
  double n = 0;
  for (int r = 0; r < kNumRobots; ++r) {
    const int o = RobotOffset(r);
    n = std::max(n, (q_goal.segment<3>(o) - start.q.segment<3>(o)).cwiseAbs().maxCoeff() /
                        params.max_step_m);
    n = std::max(n, (q_goal.segment<6>(o + 3) - start.q.segment<6>(o + 3)).cwiseAbs().maxCoeff() /
                        params.max_step_rad);
  }
  const int steps = StepCount(n);
  for (int i = 1; i <= steps; ++i) {
    Waypoint w;
    w.q = i == steps ? q_goal
                     : CellQ(start.q + (q_goal - start.q) * (static_cast<double>(i) / steps));
    w.X_CellBar = start.X_CellBar;
    if (adjust) adjust(w.q);
    if (!Accept(cell, check, w, i, out)) return out;
  }
  return out;
}

InterpolationResult InterpolateLinearTcp(const CellModel& cell, const Waypoint& start,
                                         const std::vector<LinearTcpTarget>& targets,
                                         const InterpolationParams& params,
                                         const EdgeCheck& check, const StepAdjust& adjust) {
  InterpolationResult out;
  out.waypoints.push_back(start);
  std::vector<RigidTransform> X_start(targets.size());
  double n = 0;
  for (std::size_t k = 0; k < targets.size(); ++k) {
    const LinearTcpTarget& t = targets[k];
    X_start[k] = cell.X_CellTcp(start.q, t.robot);
    const Eigen::Vector3d g0 = start.q.segment<3>(RobotOffset(t.robot));
    n = std::max({n, X_start[k].TranslationDistanceTo(t.X_CellTcp_goal) / params.max_step_m,
                  X_start[k].RotationAngleTo(t.X_CellTcp_goal) / params.max_step_rad,
                  (t.gantry_goal - g0).cwiseAbs().maxCoeff() / params.max_step_m});
  }
  const int steps = StepCount(n);
  Waypoint w = start;
  for (int i = 1; i <= steps; ++i) {
    const double s = static_cast<double>(i) / steps;
    for (std::size_t k = 0; k < targets.size(); ++k) {
      const LinearTcpTarget& t = targets[k];
      const int o = RobotOffset(t.robot);
      const Eigen::Vector3d g0 = start.q.segment<3>(o);
      const Eigen::Vector3d g = i == steps ? t.gantry_goal : Eigen::Vector3d(g0 + (t.gantry_goal - g0) * s);
      const RigidTransform X = i == steps ? t.X_CellTcp_goal : geometry::Slerp(X_start[k], t.X_CellTcp_goal, s);
      ArmQ arm;
      if (!ArmStep(cell, t.robot, g, X, w.q.segment<6>(o + 3), params, i, arm, out)) return out;
      w.q.segment<3>(o) = g;
      w.q.segment<6>(o + 3) = arm;
    }
    if (adjust) adjust(w.q);
    if (!Accept(cell, check, w, i, out)) return out;
  }
  return out;
}

InterpolationResult InterpolateBarCarry(const CellModel& cell, const Waypoint& start,
                                        const RigidTransform& X_CellBar_goal,
                                        const std::vector<CarryGrip>& grips, double bar_lever_m,
                                        const InterpolationParams& params, const EdgeCheck& check,
                                        const StepAdjust& adjust) {
  InterpolationResult out;
  out.waypoints.push_back(start);
  const RigidTransform& X0 = start.X_CellBar;
  const double angle = X0.RotationAngleTo(X_CellBar_goal);
  double n = std::max({X0.TranslationDistanceTo(X_CellBar_goal) / params.max_step_m,
                       angle / params.max_step_rad, angle * bar_lever_m / params.max_step_m});
  for (const CarryGrip& g : grips) {
    const Eigen::Vector3d g0 = start.q.segment<3>(RobotOffset(g.robot));
    n = std::max(n, (g.gantry_goal - g0).cwiseAbs().maxCoeff() / params.max_step_m);
  }
  const int steps = StepCount(n);
  Waypoint w = start;
  for (int i = 1; i <= steps; ++i) {
    const double s = static_cast<double>(i) / steps;
    w.X_CellBar = i == steps ? X_CellBar_goal : geometry::Slerp(X0, X_CellBar_goal, s);
    for (const CarryGrip& g : grips) {
      const int o = RobotOffset(g.robot);
      const Eigen::Vector3d g0 = start.q.segment<3>(o);
      const Eigen::Vector3d gp = i == steps ? g.gantry_goal : Eigen::Vector3d(g0 + (g.gantry_goal - g0) * s);
      ArmQ arm;
      if (!ArmStep(cell, g.robot, gp, w.X_CellBar * g.X_BarGrip, w.q.segment<6>(o + 3), params, i,
                   arm, out)) {
        return out;
      }
      w.q.segment<3>(o) = gp;
      w.q.segment<6>(o + 3) = arm;
    }
    if (adjust) adjust(w.q);
    if (!Accept(cell, check, w, i, out)) return out;
  }
  return out;
}

}  // namespace rebarcell::planning
