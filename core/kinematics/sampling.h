#pragma once
// Gantry + arm: IK of an arm for a TCP target at a given gantry position, and the seed's
// sampling of gantry positions around a target (ARCHITECTURE.md §5, seed paper §6.2) and of
// joint-space states, with the robots that are not sampled held still or sent to their safe
// position. Every returned state is within the joint limits and the gantry order.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry/random_generator.h"
#include "core/kinematics/cell_model.h"
#include "core/kinematics/opw_ik.h"

namespace rebarcell::kinematics {

using geometry::RandomGenerator;

// What a robot that is not being sampled does.
enum class OtherRobotMode {
  kStayStill,     // keeps its joints from the current state
  kSafePosition,  // goes to CellModel::WithSafePosition (the middle robot: between the outer two)
};

// IK of robot `r`'s arm for its TCP at `X_CellTcp` with its gantry at `gantry_xyz`: the target
// is mapped into the base frame (X_BaseTool0 = X_CellBase^-1 X_CellTcp X_TcpTool0) and solved
// with SolveOpwIk. Solutions sorted by distance to `q_seed`. Thread-safe.
IkResult SolveArmAtGantry(const CellModel& cell, RobotIndex r, const Eigen::Vector3d& gantry_xyz,
                          const geometry::RigidTransform& X_CellTcp, const ArmQ& q_seed,
                          const IkOptions& options = {});

// One draw of the seed's base offset (seed paper §6.2): r = reach * Beta(1.5, 2.5),
// phi ~ Triangular(phi0 - pi, phi0 + pi, phi0) or U(-pi, pi) without a preferred direction,
// dz ~ U(0, 1); offset = (r cos phi sqrt(1 - dz^2), r sin phi sqrt(1 - dz^2), r dz).
struct BaseOffsetDraw {
  double r_m = 0.0;
  double phi_rad = 0.0;
  double dz = 0.0;
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();
};
BaseOffsetDraw DrawBaseOffset(RandomGenerator& rng, double reach_m,
                              std::optional<double> preferred_direction_rad, double beta_alpha = 1.5,
                              double beta_beta = 2.5);

struct SamplingParams {
  // phi0: direction (in the cell's xy plane, from the x axis) in which the base is preferably
  // offset from the target; none gives uniform phi.
  std::optional<double> preferred_direction_rad;
  double beta_alpha = 1.5;
  double beta_beta = 2.5;
  // Fraction of the arm's reach used as the Beta scale (1 = the full 0.7035 m).
  double reach_scale = 1.0;
  // Tries before giving up (a count, never a time budget).
  int max_tries = 200;
  // What each robot that is not sampled does (entries of sampled robots are ignored).
  std::array<OtherRobotMode, kNumRobots> others{OtherRobotMode::kStayStill, OtherRobotMode::kStayStill,
                                                OtherRobotMode::kStayStill};
};

// A TCP target for one robot.
struct RobotTarget {
  RobotIndex robot = 0;
  geometry::RigidTransform X_CellTcp;
};

enum class SampleStatus { kSuccess, kExhausted, kInvalidInput };

struct CellSample {
  SampleStatus status = SampleStatus::kExhausted;
  // The sampled state: sampled robots at their targets (arm = the IK solution closest to their
  // arm in q_current), the others as their mode says. Valid only when status == kSuccess.
  CellQ q = CellQ::Zero();
  // Per sampled robot (same order as the targets): every IK solution within limits at the
  // sampled gantry position, sorted by distance to the robot's current arm joints.
  std::vector<std::vector<ArmQ>> arm_solutions;
  int tries = 0;
  // Why it failed (counts of the rejection reasons), for messages.
  std::string reason;
};

// The seed's workspace sampling for several robots at once (e.g. both placing robots gripping
// one bar): per try, a base offset for each target robot (DrawBaseOffset around its target's
// wrist centre; the base goes where the arm's J2 axis is at that offset, so the base is above
// the target), rejected when a gantry leaves its travel or the gantry order breaks, then IK of
// every arm. Not thread-safe with respect to `rng` only; reads `cell`.
CellSample SampleForTargets(const CellModel& cell, const CellQ& q_current,
                            const std::vector<RobotTarget>& targets, const SamplingParams& params,
                            RandomGenerator& rng);

// One robot at one target (SampleForTargets with a single target).
CellSample SampleForTarget(const CellModel& cell, const CellQ& q_current, RobotIndex robot,
                           const geometry::RigidTransform& X_CellTcp, const SamplingParams& params,
                           RandomGenerator& rng);

// Uniform joint-space sampling of the 9 joints of each robot in `robots` within their limits,
// the others as params.others says, rejected until the gantry order holds (arm_solutions stays
// empty).
CellSample SampleJointSpace(const CellModel& cell, const CellQ& q_current,
                            const std::vector<RobotIndex>& robots, const SamplingParams& params,
                            RandomGenerator& rng);

// Applies params.others to every robot not in `sampled` (outer robots first, so that the middle
// robot's safe x sees their final x).
CellQ ApplyOtherRobotModes(const CellModel& cell, const CellQ& q,
                           const std::vector<RobotIndex>& sampled,
                           const std::array<OtherRobotMode, kNumRobots>& modes);

}  // namespace rebarcell::kinematics
