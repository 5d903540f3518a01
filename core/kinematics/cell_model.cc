#include "core/kinematics/cell_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace rebarcell::kinematics {
namespace {

constexpr const char* kFrameNames[kNumFrames] = {
    "bridge", "gantry", "base", "link_1", "link_2", "link_3",
    "link_4", "link_5", "link_6", "tool0",  "tcp"};
constexpr const char* kAxisNames[kDofPerRobot] = {"gantry_x", "gantry_y", "gantry_z",
                                                  "joint_1",  "joint_2",  "joint_3",
                                                  "joint_4",  "joint_5",  "joint_6"};

Eigen::Matrix3d AxisRotation(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

}  // namespace

const char* ToString(Frame frame) {
  const int i = static_cast<int>(frame);
  return (i >= 0 && i < kNumFrames) ? kFrameNames[i] : "unknown";
}

std::optional<Frame> FrameFromString(const std::string& name) {
  for (int i = 0; i < kNumFrames; ++i) {
    if (name == kFrameNames[i]) return static_cast<Frame>(i);
  }
  return std::nullopt;
}

CellModel::CellModel(CellDescription description) : d_(std::move(description)) {
  if (!(d_.min_gantry_x_separation_m >= 0.0)) {
    throw std::invalid_argument("CellModel: negative gantry separation");
  }
  for (int r = 0; r < kNumRobots; ++r) {
    const RobotDescription& rd = d_.robots[r];
    for (int j = 0; j < kDofPerRobot; ++j) {
      const JointLimits& l = j < 3 ? rd.gantry.axes[j] : rd.arm.joints[j - 3].limits;
      if (!(l.lower <= l.upper)) {
        throw std::invalid_argument("CellModel: robot " + std::to_string(r + 1) + " " +
                                    kAxisNames[j] + " has lower > upper");
      }
      limits_[CellJointIndex(r, j)] = l;
      joint_names_[CellJointIndex(r, j)] = rd.name + "." + kAxisNames[j];
    }
    OpwArm& arm = opw_arms_[r];
    arm.params = rd.arm.opw;
    for (int j = 0; j < 6; ++j) {
      arm.lower_rad[j] = rd.arm.joints[j].limits.lower;
      arm.upper_rad[j] = rd.arm.joints[j].limits.upper;
    }
  }
}

CellQ CellModel::home() const {
  CellQ q;
  for (int r = 0; r < kNumRobots; ++r) SetRobotJoints(q, r, d_.robots[r].home);
  return q;
}

geometry::RigidTransform CellModel::X_CellBase(RobotIndex r,
                                               const Eigen::Vector3d& gantry_xyz) const {
  return geometry::RigidTransform(gantry_xyz) * d_.robots.at(r).gantry.X_GantryBase;
}

Eigen::Vector3d CellModel::GantryForBaseOrigin(RobotIndex r,
                                               const Eigen::Vector3d& p_CellBase) const {
  return p_CellBase - d_.robots.at(r).gantry.X_GantryBase.translation();
}

std::array<geometry::RigidTransform, 8> CellModel::ArmLinkFramesInBase(RobotIndex r,
                                                                       const ArmQ& q) const {
  const ArmDescription& arm = d_.robots.at(r).arm;
  std::array<geometry::RigidTransform, 8> X;
  X[0] = geometry::RigidTransform();
  for (int j = 0; j < 6; ++j) {
    const UrdfJoint& joint = arm.joints[j];
    X[j + 1] = X[j] * joint.X_ParentJoint *
               geometry::RigidTransform(AxisRotation(joint.axis, q[j]), Eigen::Vector3d::Zero());
  }
  X[7] = X[6] * arm.X_Link6Tool0;
  return X;
}

RobotFrames CellModel::ComputeRobotFrames(RobotIndex r, const RobotQ& q_robot) const {
  RobotFrames f;
  ComputeRobotFrames(r, q_robot, f.X_Cell.data());
  return f;
}

void CellModel::ComputeRobotFrames(RobotIndex r, const RobotQ& q_robot, geometry::RigidTransform* X) const {
  const RobotDescription& rd = d_.robots.at(r);
  const Eigen::Vector3d g = GantryPosition(q_robot);
  X[static_cast<int>(Frame::kBridge)] = geometry::RigidTransform(Eigen::Vector3d(g.x(), 0, 0));
  X[static_cast<int>(Frame::kGantry)] = geometry::RigidTransform(g);
  const geometry::RigidTransform X_CellBase = geometry::RigidTransform(g) * rd.gantry.X_GantryBase;
  const auto links = ArmLinkFramesInBase(r, ArmJoints(q_robot));
  for (int i = 0; i < 8; ++i) X[static_cast<int>(Frame::kBase) + i] = X_CellBase * links[i];
  X[static_cast<int>(Frame::kTcp)] = X[static_cast<int>(Frame::kTool0)] * rd.tool.X_Tool0Tcp;
}

std::array<RobotFrames, kNumRobots> CellModel::ComputeFrames(const CellQ& q) const {
  std::array<RobotFrames, kNumRobots> out;
  for (int r = 0; r < kNumRobots; ++r) out[r] = ComputeRobotFrames(r, RobotJoints(q, r));
  return out;
}

geometry::RigidTransform CellModel::X_BaseTool0(RobotIndex r, const ArmQ& q_arm) const {
  return OpwForward(d_.robots.at(r).arm.opw, q_arm);
}

geometry::RigidTransform CellModel::X_CellTcp(RobotIndex r, const RobotQ& q_robot) const {
  const RobotDescription& rd = d_.robots.at(r);
  return X_CellBase(r, GantryPosition(q_robot)) * OpwForward(rd.arm.opw, ArmJoints(q_robot)) *
         rd.tool.X_Tool0Tcp;
}

geometry::RigidTransform CellModel::X_CellTcp(const CellQ& q, RobotIndex r) const {
  return X_CellTcp(r, RobotJoints(q, r));
}

bool CellModel::GantryOrderOk(const CellQ& q) const {
  const double sep = d_.min_gantry_x_separation_m;
  for (int r = 1; r < kNumRobots; ++r) {
    const double dx = q[CellJointIndex(r, 0)] - q[CellJointIndex(r - 1, 0)];
    if (!(dx >= sep)) return false;
  }
  return true;
}

std::vector<StateViolation> CellModel::CheckState(const CellQ& q) const {
  std::vector<StateViolation> out;
  bool finite = true;
  for (int i = 0; i < kCellDof; ++i) {
    const int r = i / kDofPerRobot, j = i % kDofPerRobot;
    const char* unit = j < 3 ? "m" : "rad";
    if (!std::isfinite(q[i])) {
      finite = false;
      out.push_back({StateViolation::Kind::kNotFinite, i, r,
                     "robot " + std::to_string(r + 1) + " " + kAxisNames[j] + " is not finite"});
      continue;
    }
    const JointLimits& l = limits_[i];
    if (q[i] < l.lower || q[i] > l.upper) {
      char buf[256];
      std::snprintf(buf, sizeof buf, "robot %d %s = %.17g %s outside [%.17g, %.17g]", r + 1,
                    kAxisNames[j], q[i], unit, l.lower, l.upper);
      out.push_back({StateViolation::Kind::kJointLimit, i, r, buf});
    }
  }
  if (finite) {
    const double sep = d_.min_gantry_x_separation_m;
    for (int r = 1; r < kNumRobots; ++r) {
      const double xa = q[CellJointIndex(r - 1, 0)], xb = q[CellJointIndex(r, 0)];
      if (!(xb - xa >= sep)) {
        char buf[256];
        std::snprintf(buf, sizeof buf,
                      "gantry order: robot %d x = %.17g m and robot %d x = %.17g m are %.17g m "
                      "apart, need >= %.17g m",
                      r, xa, r + 1, xb, xb - xa, sep);
        out.push_back({StateViolation::Kind::kGantryOrder, -1, r, buf});
      }
    }
  }
  return out;
}

CellQ CellModel::WithSafePosition(const CellQ& q, RobotIndex r) const {
  CellQ out = q;
  RobotQ qr = RobotJoints(q, r);
  if (r == 1) {
    qr[0] = 0.5 * (q[CellJointIndex(0, 0)] + q[CellJointIndex(2, 0)]);
  }
  const auto& axes = d_.robots.at(r).gantry.axes;
  qr[1] = std::clamp(d_.safe.gantry_y_m, axes[1].lower, axes[1].upper);
  qr[2] = std::clamp(d_.safe.gantry_z_m, axes[2].lower, axes[2].upper);
  qr.tail<6>() = d_.safe.arm_q;
  SetRobotJoints(out, r, qr);
  return out;
}

double UrdfOpwMismatch(const ArmDescription& arm) {
  // Deterministic configurations spread over the limits (a fixed low-discrepancy pattern).
  double worst = 0.0;
  const double golden[6] = {0.6180339887498949, 0.7548776662466927, 0.5698402909980532,
                            0.8566748838545029, 0.4142135623730950, 0.7320508075688772};
  for (int n = 0; n < 64; ++n) {
    ArmQ q;
    for (int j = 0; j < 6; ++j) {
      const double lo = std::isfinite(arm.joints[j].limits.lower) ? arm.joints[j].limits.lower
                                                                   : -std::numbers::pi;
      const double hi = std::isfinite(arm.joints[j].limits.upper) ? arm.joints[j].limits.upper
                                                                   : std::numbers::pi;
      const double u = std::fmod(0.5 + n * golden[j], 1.0);
      q[j] = lo + u * (hi - lo);
    }
    if (n == 0) q.setZero();
    geometry::RigidTransform X;
    for (int j = 0; j < 6; ++j) {
      X = X * arm.joints[j].X_ParentJoint *
          geometry::RigidTransform(AxisRotation(arm.joints[j].axis, q[j]),
                                   Eigen::Vector3d::Zero());
    }
    X = X * arm.X_Link6Tool0;
    const geometry::RigidTransform Y = OpwForward(arm.opw, q);
    worst = std::max({worst, X.TranslationDistanceTo(Y),
                      (X.rotation() - Y.rotation()).cwiseAbs().maxCoeff()});
  }
  return worst;
}

}  // namespace rebarcell::kinematics
