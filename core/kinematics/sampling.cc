#include "core/kinematics/sampling.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace rebarcell::kinematics {
namespace {

bool Contains(const std::vector<RobotIndex>& v, RobotIndex r) {
  return std::find(v.begin(), v.end(), r) != v.end();
}

bool GantryInTravel(const CellModel& cell, RobotIndex r, const Eigen::Vector3d& g) {
  const auto& axes = cell.robot(r).gantry.axes;
  for (int k = 0; k < 3; ++k) {
    if (!(g[k] >= axes[k].lower && g[k] <= axes[k].upper)) return false;
  }
  return true;
}

std::string Reasons(int travel, int order, int ik) {
  return "rejected: " + std::to_string(travel) + " outside gantry travel, " +
         std::to_string(order) + " gantry order, " + std::to_string(ik) + " no IK solution";
}

}  // namespace

IkResult SolveArmAtGantry(const CellModel& cell, RobotIndex r, const Eigen::Vector3d& gantry_xyz,
                          const geometry::RigidTransform& X_CellTcp, const ArmQ& q_seed,
                          const IkOptions& options) {
  const geometry::RigidTransform X_BaseTool0 = cell.X_CellBase(r, gantry_xyz).inverse() *
                                               X_CellTcp * cell.robot(r).tool.X_Tool0Tcp.inverse();
  return SolveOpwIk(cell.opw_arm(r), X_BaseTool0, q_seed, options);
}

BaseOffsetDraw DrawBaseOffset(RandomGenerator& rng, double reach_m,
                              std::optional<double> preferred_direction_rad, double beta_alpha,
                              double beta_beta) {
  BaseOffsetDraw d;
  d.r_m = reach_m * rng.Beta(beta_alpha, beta_beta);
  if (preferred_direction_rad) {
    const double phi0 = *preferred_direction_rad;
    d.phi_rad = rng.Triangular(phi0 - std::numbers::pi, phi0 + std::numbers::pi, phi0);
  } else {
    d.phi_rad = rng.Uniform(-std::numbers::pi, std::numbers::pi);
  }
  d.dz = rng.Uniform01();
  const double h = std::sqrt(1.0 - d.dz * d.dz);
  d.offset_m = Eigen::Vector3d(d.r_m * std::cos(d.phi_rad) * h, d.r_m * std::sin(d.phi_rad) * h,
                               d.r_m * d.dz);
  return d;
}

CellQ ApplyOtherRobotModes(const CellModel& cell, const CellQ& q,
                           const std::vector<RobotIndex>& sampled,
                           const std::array<OtherRobotMode, kNumRobots>& modes) {
  CellQ out = q;
  for (RobotIndex r : {0, 2, 1}) {  // outer robots first: the middle one's safe x needs them
    if (Contains(sampled, r)) continue;
    if (modes[r] == OtherRobotMode::kSafePosition) out = cell.WithSafePosition(out, r);
  }
  return out;
}

CellSample SampleForTargets(const CellModel& cell, const CellQ& q_current,
                            const std::vector<RobotTarget>& targets, const SamplingParams& params,
                            RandomGenerator& rng) {
  CellSample out;
  std::vector<RobotIndex> sampled;
  for (const RobotTarget& t : targets) {
    if (t.robot < 0 || t.robot >= kNumRobots || Contains(sampled, t.robot)) {
      out.status = SampleStatus::kInvalidInput;
      out.reason = "robot index out of range or repeated";
      return out;
    }
    sampled.push_back(t.robot);
  }
  if (!q_current.allFinite()) {
    out.status = SampleStatus::kInvalidInput;
    out.reason = "current state is not finite";
    return out;
  }
  int rej_travel = 0, rej_order = 0, rej_ik = 0;
  std::vector<Eigen::Vector3d> gantry(targets.size());
  for (out.tries = 1; out.tries <= params.max_tries; ++out.tries) {
    // Gantry positions for every target robot.
    bool in_travel = true;
    for (std::size_t i = 0; i < targets.size(); ++i) {
      const RobotIndex r = targets[i].robot;
      const RobotDescription& rd = cell.robot(r);
      const OpwParameters& opw = rd.arm.opw;
      const geometry::RigidTransform X_CellTool0 = targets[i].X_CellTcp * rd.tool.X_Tool0Tcp.inverse();
      const Eigen::Vector3d p_wrist = X_CellTool0 * Eigen::Vector3d(0, 0, -opw.c4);
      const BaseOffsetDraw d = DrawBaseOffset(rng, params.reach_scale * opw.reach_m(),
                                              params.preferred_direction_rad, params.beta_alpha,
                                              params.beta_beta);
      // The J2 axis (the centre of the reach sphere) sits c1 along the base z axis; place the
      // base so that the J2 point lands at wrist + offset.
      const Eigen::Vector3d p_BaseShoulder(0, 0, opw.c1);
      const Eigen::Vector3d p_shoulder = p_wrist + d.offset_m;
      const Eigen::Vector3d p_base = p_shoulder - rd.gantry.X_GantryBase.rotation() * p_BaseShoulder;
      gantry[i] = cell.GantryForBaseOrigin(r, p_base);
      if (!GantryInTravel(cell, r, gantry[i])) in_travel = false;
    }
    if (!in_travel) {
      ++rej_travel;
      continue;
    }
    CellQ q = q_current;
    for (std::size_t i = 0; i < targets.size(); ++i) {
      q.segment<3>(CellJointIndex(targets[i].robot, 0)) = gantry[i];
    }
    q = ApplyOtherRobotModes(cell, q, sampled, params.others);
    if (!cell.GantryOrderOk(q)) {
      ++rej_order;
      continue;
    }
    bool all_ik = true;
    out.arm_solutions.assign(targets.size(), {});
    for (std::size_t i = 0; i < targets.size() && all_ik; ++i) {
      const RobotIndex r = targets[i].robot;
      const ArmQ seed = q.segment<6>(CellJointIndex(r, 3));
      IkResult ik = SolveArmAtGantry(cell, r, gantry[i], targets[i].X_CellTcp, seed);
      if (ik.status != IkStatus::kSuccess) {
        all_ik = false;
        break;
      }
      q.segment<6>(CellJointIndex(r, 3)) = ik.solutions.front();
      out.arm_solutions[i] = std::move(ik.solutions);
    }
    if (!all_ik) {
      ++rej_ik;
      continue;
    }
    if (!cell.IsValidState(q)) {  // cannot happen by construction; keep the guarantee explicit
      ++rej_order;
      continue;
    }
    out.status = SampleStatus::kSuccess;
    out.q = q;
    out.reason.clear();
    return out;
  }
  out.tries = params.max_tries;
  out.status = SampleStatus::kExhausted;
  out.arm_solutions.clear();
  out.reason = "no sample in " + std::to_string(params.max_tries) + " tries; " +
               Reasons(rej_travel, rej_order, rej_ik);
  return out;
}

CellSample SampleForTarget(const CellModel& cell, const CellQ& q_current, RobotIndex robot,
                           const geometry::RigidTransform& X_CellTcp, const SamplingParams& params,
                           RandomGenerator& rng) {
  return SampleForTargets(cell, q_current, {RobotTarget{robot, X_CellTcp}}, params, rng);
}

CellSample SampleJointSpace(const CellModel& cell, const CellQ& q_current,
                            const std::vector<RobotIndex>& robots, const SamplingParams& params,
                            RandomGenerator& rng) {
  CellSample out;
  for (RobotIndex r : robots) {
    if (r < 0 || r >= kNumRobots) {
      out.status = SampleStatus::kInvalidInput;
      out.reason = "robot index out of range";
      return out;
    }
  }
  const auto& limits = cell.joint_limits();
  int rej_order = 0;
  for (out.tries = 1; out.tries <= params.max_tries; ++out.tries) {
    CellQ q = q_current;
    for (RobotIndex r : robots) {
      for (int j = 0; j < kDofPerRobot; ++j) {
        const int i = CellJointIndex(r, j);
        q[i] = rng.Uniform(limits[i].lower, limits[i].upper);
      }
    }
    q = ApplyOtherRobotModes(cell, q, robots, params.others);
    if (!cell.IsValidState(q)) {
      ++rej_order;
      continue;
    }
    out.status = SampleStatus::kSuccess;
    out.q = q;
    return out;
  }
  out.tries = params.max_tries;
  out.status = SampleStatus::kExhausted;
  out.reason = "no sample in " + std::to_string(params.max_tries) + " tries; " +
               std::to_string(rej_order) + " rejected by the gantry order or limits";
  return out;
}

}  // namespace rebarcell::kinematics
