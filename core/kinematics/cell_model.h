#pragma once
// The robot cell: three gantry-robot systems (gantry x, y, z + six arm joints each, 27 DOF in
// all), their limits, forward kinematics of every link frame, the geometry the collision
// checker needs (link capsules, base and gantry boxes, tools, table, fixture) and checks of a
// whole cell state. ARCHITECTURE.md §3 and §4; defaults in cells/default.json.
//
// Joint order (everywhere, STYLE.md): robot 1: gantry x, y, z, J1..J6; then robot 2; then
// robot 3. Robots are 0-based in C++ (RobotIndex 0, 1, 2), 1-based in files and documents.
//
// Frames per robot (all measured in the Cell frame by the FK functions):
//   Bridge  the gantry bridge, X_CellBridge = Trans(x, 0, 0) (moves with the x axis only);
//   Gantry  the carriage point, X_CellGantry = Trans(x, y, z), axes parallel to the cell's;
//   Base    the arm's base_link, X_CellBase = X_CellGantry * X_GantryBase (rotated 180° about
//           x by default: the arm hangs and works downwards);
//   Link1..Link6  the URDF link frames of the arm (Link6 = the REP-199 flange, x = normal);
//   Tool0   the ROS tool0 frame (z = flange normal); OPW IK works in Tool0 ("Flange" in
//           ARCHITECTURE.md §3 means this frame);
//   Tcp     the tool centre point, X_Tool0Tcp from the tool description.

#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/geometry/rigid_transform.h"
#include "core/kinematics/opw_ik.h"
#include "core/model/cage.h"

namespace rebarcell::kinematics {

using model::RobotIndex;

inline constexpr int kNumRobots = 3;
inline constexpr int kDofPerRobot = 9;  // gantry x, y, z + J1..J6
inline constexpr int kCellDof = kNumRobots * kDofPerRobot;  // 27

// A whole cell state in CellModel joint order (metres for gantry axes, radians for arm joints).
using CellQ = Eigen::Matrix<double, kCellDof, 1>;
// One robot's 9 joints: gantry x, y, z, then J1..J6.
using RobotQ = Eigen::Matrix<double, kDofPerRobot, 1>;

// Index of joint `j` (0..8) of robot `robot` in a CellQ.
constexpr int CellJointIndex(RobotIndex robot, int j) { return robot * kDofPerRobot + j; }

// The frames of one gantry-robot system, in kinematic order.
enum class Frame : int {
  kBridge = 0,
  kGantry,
  kBase,
  kLink1,
  kLink2,
  kLink3,
  kLink4,
  kLink5,
  kLink6,
  kTool0,
  kTcp,
};
inline constexpr int kNumFrames = 11;

// "bridge", "gantry", "base", "link_1" ... "link_6", "tool0", "tcp".
const char* ToString(Frame frame);
std::optional<Frame> FrameFromString(const std::string& name);

// Limits of one joint (SI: m or rad, m/s or rad/s, m/s^2 or rad/s^2).
struct JointLimits {
  double lower = 0.0;
  double upper = 0.0;
  double max_speed = 0.0;
  double max_acceleration = 0.0;
};

// A capsule (segment p0-p1 swept by a sphere of `radius_m`) fixed in a robot frame.
struct Capsule {
  std::string name;
  Frame frame = Frame::kBase;
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();  // in `frame`, metres
  Eigen::Vector3d p1 = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
};

// An oriented box, `size_m` full extents along its own axes, centred on X_FrameBox's origin.
struct Box {
  std::string name;
  Frame frame = Frame::kBase;  // ignored for static boxes (they are in the Cell frame)
  geometry::RigidTransform X_FrameBox;
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
};

// One arm joint in URDF form: X_ParentJoint from the parent link frame to the joint frame at
// q = 0, then a rotation by q about `axis` (unit vector in the joint frame).
struct UrdfJoint {
  std::string name;
  geometry::RigidTransform X_ParentJoint;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  JointLimits limits;
};

// The arm model: OPW parameters for IK, URDF joints for the link frames (checked against each
// other by the reader), collision geometry in link frames (frames kBase .. kLink6).
struct ArmDescription {
  std::string model;  // e.g. "ABB IRB 1200-7/0.7"
  OpwParameters opw;
  std::array<UrdfJoint, 6> joints;
  geometry::RigidTransform X_Link6Tool0;  // flange -> tool0: Ry(+pi/2) for ROS-Industrial arms
  std::vector<Capsule> capsules;
  std::vector<Box> boxes;
};

enum class ToolKind { kGripper, kTyingTool };

// A tool on the flange: its TCP and its collision bodies (frames kTool0 or kTcp).
struct ToolDescription {
  std::string name;
  ToolKind kind = ToolKind::kGripper;
  geometry::RigidTransform X_Tool0Tcp;
  std::vector<Capsule> capsules;
  std::vector<Box> boxes;
  // Length of the straight approach along the tool axis (tcp z) before the TCP reaches its
  // target (tying tool: 0.08 m). 0 when the tool has none.
  double linear_approach_m = 0.0;
};

enum class RobotRole { kPlace, kTie };

// The gantry of one system: axis limits (travel, speed, acceleration) of x, y, z, the base
// mounting, and the moving bodies (frames kBridge, kGantry).
struct GantryDescription {
  std::array<JointLimits, 3> axes;
  geometry::RigidTransform X_GantryBase;
  std::vector<Box> boxes;
};

// The build table: an axis-aligned box whose top face is centred at `top_center_m`.
struct TableDescription {
  Eigen::Vector3d top_center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
  // Default height of the lowest bar point above the table top (ARCHITECTURE §3): 0.030 m.
  double spacer_height_m = 0.030;
  // Where the reference cages put the cage frame (ARCHITECTURE §4): (1.0, 0.8, 0.45).
  Eigen::Vector3d reference_cage_origin_m = Eigen::Vector3d::Zero();
};

// The fixture (pick location): bars lie along the fixture's x axis with their centreline
// through its origin, on V-supports (boxes in the fixture frame).
struct FixtureDescription {
  geometry::RigidTransform X_CellFixture;
  std::vector<Box> supports;
};

// Where a robot goes when it must get out of the way (ARCHITECTURE §4 "Home", seed footnote 4).
// An outer robot keeps its gantry x (moving only in y and z); the middle robot goes to the
// midpoint of the outer two robots' x. All take `gantry_y_m`, `gantry_z_m` and `arm_q`.
struct SafePositionRule {
  double gantry_y_m = 0.0;
  double gantry_z_m = 0.0;
  ArmQ arm_q = ArmQ::Zero();
};

// One gantry-robot system.
struct RobotDescription {
  std::string name;  // "robot_1"
  RobotRole role = RobotRole::kPlace;
  ArmDescription arm;
  ToolDescription tool;
  GantryDescription gantry;
  RobotQ home = RobotQ::Zero();
};

// Everything the JSON reader (core/formats/cell_json.h) fills. Plain data; thread-compatible.
struct CellDescription {
  std::string name;
  std::array<RobotDescription, kNumRobots> robots;
  // Minimum distance between neighbouring gantries on the shared x rails: x2 - x1 >= this and
  // x3 - x2 >= this (0.55 m).
  double min_gantry_x_separation_m = 0.55;
  TableDescription table;
  FixtureDescription fixture;
  // Other static obstacles (rails, posts), in the Cell frame (Box::frame is ignored).
  std::vector<Box> static_boxes;
  SafePositionRule safe;
  // Pairs of frames of the same robot whose bodies are never checked against each other
  // (adjacent links, link_2-link_4 ..., ARCHITECTURE §4, and the gantry's own parts).
  std::vector<std::pair<Frame, Frame>> self_collision_skip;
};

// Poses of all frames of one robot in the Cell frame, indexed by Frame.
struct RobotFrames {
  std::array<geometry::RigidTransform, kNumFrames> X_Cell;
  const geometry::RigidTransform& operator[](Frame f) const { return X_Cell[static_cast<int>(f)]; }
};

// One violated condition of a cell state.
struct StateViolation {
  enum class Kind { kJointLimit, kGantryOrder, kNotFinite } kind = Kind::kJointLimit;
  int joint = -1;      // CellQ index for kJointLimit / kNotFinite, -1 otherwise
  RobotIndex robot = -1;  // for kGantryOrder: the robot whose x is too close to the one before
  std::string message;  // e.g. "robot 2 J5 = 2.300000 rad outside [-2.268928, 2.268928]"
};

// The immutable cell model built from a CellDescription. Thread-safe: every member function is
// const and has no hidden state, so one CellModel can be shared by all threads.
class CellModel {
 public:
  // Throws std::invalid_argument when `description` is inconsistent in a way the reader should
  // have caught (lower > upper, negative separation, ...). Readers validate first.
  explicit CellModel(CellDescription description);

  const CellDescription& description() const { return d_; }
  const RobotDescription& robot(RobotIndex r) const { return d_.robots.at(r); }

  // The 27 joint limits in joint order.
  const std::array<JointLimits, kCellDof>& joint_limits() const { return limits_; }
  // "robot_1.gantry_x", "robot_1.joint_1", ...
  const std::string& joint_name(int index) const { return joint_names_.at(index); }
  // The OPW arm (parameters + position limits) of robot `r`, for SolveOpwIk.
  const OpwArm& opw_arm(RobotIndex r) const { return opw_arms_.at(r); }

  // The home state (every robot at its home).
  CellQ home() const;

  // The 9 joints of robot `r` from a cell state, and back.
  static RobotQ RobotJoints(const CellQ& q, RobotIndex r) {
    return q.segment<kDofPerRobot>(r * kDofPerRobot);
  }
  static void SetRobotJoints(CellQ& q, RobotIndex r, const RobotQ& q_robot) {
    q.segment<kDofPerRobot>(r * kDofPerRobot) = q_robot;
  }
  static Eigen::Vector3d GantryPosition(const RobotQ& q_robot) { return q_robot.head<3>(); }
  static ArmQ ArmJoints(const RobotQ& q_robot) { return q_robot.tail<6>(); }

  // Base pose for a gantry position (x, y, z): X_CellBase = Trans(x, y, z) * X_GantryBase.
  geometry::RigidTransform X_CellBase(RobotIndex r, const Eigen::Vector3d& gantry_xyz) const;
  // Gantry position that puts robot `r`'s base origin at `p_CellBase` (inverse of the above).
  Eigen::Vector3d GantryForBaseOrigin(RobotIndex r, const Eigen::Vector3d& p_CellBase) const;

  // Every frame of robot `r` in the Cell frame, from its 9 joints (URDF chain for the links).
  RobotFrames ComputeRobotFrames(RobotIndex r, const RobotQ& q_robot) const;
  // The same poses written to X_Cell[0 .. kNumFrames - 1] (indexed by Frame), with no copy.
  void ComputeRobotFrames(RobotIndex r, const RobotQ& q_robot, geometry::RigidTransform* X_Cell) const;
  // Every frame of every robot.
  std::array<RobotFrames, kNumRobots> ComputeFrames(const CellQ& q) const;
  // Link frames of the arm alone in its base frame (index 0 = base (identity), 1..6 = link_1
  // ..link_6, 7 = tool0), from the URDF chain.
  std::array<geometry::RigidTransform, 8> ArmLinkFramesInBase(RobotIndex r, const ArmQ& q) const;

  // The TCP of robot `r` in the Cell frame (closed form: OPW forward + gantry + tool).
  geometry::RigidTransform X_CellTcp(const CellQ& q, RobotIndex r) const;
  geometry::RigidTransform X_CellTcp(RobotIndex r, const RobotQ& q_robot) const;
  // tool0 of robot `r` in its base frame.
  geometry::RigidTransform X_BaseTool0(RobotIndex r, const ArmQ& q_arm) const;

  // Every violated condition of `q`: joint position limits (no tolerance), gantry order on the
  // shared x rails, non-finite values. Empty when `q` is a valid state.
  std::vector<StateViolation> CheckState(const CellQ& q) const;
  bool IsValidState(const CellQ& q) const { return CheckState(q).empty(); }
  // True when the gantry x values satisfy x2 - x1 >= sep and x3 - x2 >= sep.
  bool GantryOrderOk(const CellQ& q) const;

  // A state in which robot `r` has gone to its safe position (SafePositionRule) and the others
  // keep their joints from `q`. For the middle robot (r = 1) the x is the midpoint of the outer
  // two robots' x in `q`.
  CellQ WithSafePosition(const CellQ& q, RobotIndex r) const;

 private:
  CellDescription d_;
  std::array<JointLimits, kCellDof> limits_;
  std::array<std::string, kCellDof> joint_names_;
  std::array<OpwArm, kNumRobots> opw_arms_;
};

// Largest difference (metres / radians, whichever is larger) between tool0 from the URDF chain
// and from the OPW closed form of `arm`, over a fixed set of configurations within its limits.
// A consistent description gives ~1e-15; the cell reader rejects more than 1e-9.
double UrdfOpwMismatch(const ArmDescription& arm);

// ARCHITECTURE §3: the default placement X_CellCage of `cage` on the table: rotated about z only
// so that its longest horizontal extent runs along the cell x axis (of the two rotations that do
// so, the one with the smaller turn; ties keep the cage's own x), centred on the table top in x
// and y, the lowest bar surface point `spacer_height_m` above the table top, or higher when the
// cage's own supports reach lower (a jig): then the lowest support corner is on the table top.
// Throws std::invalid_argument when the cage has no bar.
geometry::RigidTransform DefaultCagePlacement(const CellModel& cell, const model::Cage& cage);

}  // namespace rebarcell::kinematics
