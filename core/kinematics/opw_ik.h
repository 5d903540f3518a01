#pragma once
// Closed-form kinematics of six-axis arms with an ortho-parallel basis and a spherical wrist
// (OPW), after M. Brandstötter, A. Angerer, M. Hofbaur, "An Analytical Solution of the Inverse
// Kinematics Problem of Industrial Serial Manipulators with an Ortho-parallel Basis and a
// Spherical Wrist", Austrian Robotics Workshop 2014. The sign/offset convention is the one of
// opw_kinematics: theta_i = sign_i * q_i - offset_i (shared/notes/irb1200.md §1.1).
// Frames: Base = the arm's base_link, Tool0 = the ROS tool0 frame (z along the flange normal).

#include <array>
#include <vector>

#include <Eigen/Core>

#include "core/geometry/rigid_transform.h"

namespace rebarcell::kinematics {

// Joint positions of one arm, J1..J6, radians.
using ArmQ = Eigen::Matrix<double, 6, 1>;

// OPW parameters in metres (paper notation). For the ABB IRB 1200-7/0.7: a1 = 0, a2 = -0.042,
// b = 0, c1 = 0.3991, c2 = 0.350, c3 = 0.351, c4 = 0.082, offsets [0, 0, -pi/2, 0, 0, 0],
// signs all +1.
struct OpwParameters {
  double a1 = 0.0;
  double a2 = 0.0;
  double b = 0.0;
  double c1 = 0.0;
  double c2 = 0.0;
  double c3 = 0.0;
  double c4 = 0.0;
  std::array<double, 6> offsets_rad{0, 0, 0, 0, 0, 0};
  std::array<int, 6> signs{1, 1, 1, 1, 1, 1};  // each +1 or -1

  // Maximum distance from the J2 axis to the wrist centre: c2 + sqrt(a2^2 + c3^2).
  double reach_m() const;
};

// The parameters and joint position limits of one arm. Value type; thread-compatible.
struct OpwArm {
  OpwParameters params;
  ArmQ lower_rad = ArmQ::Constant(-1e9);
  ArmQ upper_rad = ArmQ::Constant(1e9);

  bool WithinLimits(const ArmQ& q) const;
};

// tool0 in the base frame for joint positions `q` (OPW closed form, paper eqs. for the forward
// problem). Thread-safe (pure function).
geometry::RigidTransform OpwForward(const OpwParameters& params, const ArmQ& q);

// Wrist centre in the base frame for joint positions `q`.
Eigen::Vector3d OpwWristCenter(const OpwParameters& params, const ArmQ& q);

enum class IkStatus {
  kSuccess,          // at least one solution within the joint limits
  kUnreachable,      // the wrist centre is out of (or inside the inner hole of) the workspace
  kOutsideLimits,    // the position is reachable, but every solution violates a joint limit
  kInvalidInput,     // the pose contains NaN/Inf or its rotation is not orthonormal
};

const char* ToString(IkStatus status);

struct IkOptions {
  // Joint configurations closer than this (max abs difference, rad) count as one.
  double duplicate_tolerance_rad = 1e-9;
  // |sin q5| below this is treated as the wrist singularity: q4 keeps the seed's value and
  // q6 takes the rest of the rotation about the common axis.
  double wrist_singularity_tolerance = 1e-10;
  // Also return the q +- 2 pi variants of every joint that stay within the limits (for the
  // IRB 1200 this affects J4 and J6).
  bool include_2pi_variants = true;
};

// Solutions of the inverse problem, sorted by (squared Euclidean) joint distance to the seed,
// closest first. Every solution is within the arm's joint limits.
struct IkResult {
  IkStatus status = IkStatus::kUnreachable;
  std::vector<ArmQ> solutions;
  // True when the pose puts the wrist at (or within tolerance of) the singularity q5 = 0.
  bool wrist_singular = false;
};

// Every solution (up to 8 branches, plus their +-2 pi variants within limits) for tool0 at
// `X_BaseTool0`, sorted by distance to `q_seed`. Never throws for any input pose: an unreachable
// or malformed pose gives a status. Thread-safe (pure function).
IkResult SolveOpwIk(const OpwArm& arm, const geometry::RigidTransform& X_BaseTool0,
                    const ArmQ& q_seed, const IkOptions& options = {});

// Same, writing into `result` (reusing its storage; no allocation once it has capacity).
void SolveOpwIk(const OpwArm& arm, const geometry::RigidTransform& X_BaseTool0,
                const ArmQ& q_seed, const IkOptions& options, IkResult& result);

}  // namespace rebarcell::kinematics
