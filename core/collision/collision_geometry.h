#pragma once
// The description a CollisionWorld is built from: the moving frames of the cell (robot links,
// tools, gantry carriages), the bodies attached to them or fixed in the cell, and which frame
// pairs are never checked. Built from a kinematics::CellModel by CellCollisionGeometryFrom
// (cell_geometry.h), or by hand in tests. Value types; thread-compatible. SI units.

#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <Eigen/Core>

#include "core/geometry/rigid_transform.h"

namespace rebarcell::collision {

// What a body is; decides the allowed contacts (allowed_contacts in docs/decisions.md).
enum class BodyKind {
  kRobotBase,     // the arm's base (a box)
  kRobotLink,     // an arm link capsule (link_1 ... link_5)
  kGripperBody,   // the gripper's housing
  kGripperJaw,    // the gripper's jaws: may touch the bar its robot holds
  kToolBody,      // the tying tool's body
  kToolNose,      // the tying tool's nose: may touch the two bars of the active tie
  kGantryBridge,  // a gantry bridge (moves along x)
  kGantryRam,     // a gantry ram (moves in x, y, z; carries the arm base)
  kTable,         // the build table
  kFixture,       // the pick fixture (V-supports): a held bar may rest on it
  kSupport,       // a support of the cage (chair, spacer): a held bar may rest on it
  kStructure,     // any other fixed body of the cell
  kBar,           // a bar of the cage at its place in the cage
  kHeldBar,       // the bar being carried
};

// "robot_base", "robot_link", ... for messages.
const char* ToString(BodyKind kind);

// A capsule: the points within `radius_m` of the segment p0-p1 (frame of the owning body).
struct CapsuleShape {
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1 = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
};

// A box of full extents `size_m`, centred on X_FrameBox's origin, axes along X_FrameBox.
struct BoxShape {
  geometry::RigidTransform X_FrameBox;
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
};

using Shape = std::variant<CapsuleShape, BoxShape>;

// Index of a moving frame in CellCollisionGeometry::frames; kCellFrame for bodies fixed in the
// cell (their shape is then given in the cell frame).
using FrameIndex = int;
inline constexpr FrameIndex kCellFrame = -1;

// A frame that moves with the cell state. `robot` is the 0-based robot it belongs to.
struct FrameSpec {
  std::string name;  // "link_3", "tool", "ram"
  int robot = -1;
};

// A body of the cell (robots, tools, gantries, table, fixture). `name` is the short name used
// in reports ("link_3", "gripper jaws", "table"); reports prefix "robot N" for robot bodies.
// `margin_m` is added to the shape (capsule radius, box half extents) by the world, on top of
// the world options' margins for the body's category.
struct BodySpec {
  std::string name;
  BodyKind kind = BodyKind::kStructure;
  int robot = -1;                 // 0-based robot, or -1 for the cell's structure
  FrameIndex frame = kCellFrame;  // the frame the shape is given in
  Shape shape;
};

// Everything the world needs about the cell besides the cage.
struct CellCollisionGeometry {
  std::vector<FrameSpec> frames;
  std::vector<BodySpec> bodies;
  // Pairs of frames of one robot whose bodies are never checked against each other (adjacent
  // links, never-touching links of ARCHITECTURE.md §4, a tool and its flange link, a base and
  // its ram). Bodies on the same frame are never checked against each other either.
  std::vector<std::pair<FrameIndex, FrameIndex>> skipped_frame_pairs;
  // Pairs of bodies (indices into `bodies`) of one robot that are never checked against each
  // other: pairs that collide in every configuration (MoveIt's "always" pairs; see
  // CellCollisionGeometryFrom), which would otherwise make every state invalid.
  std::vector<std::pair<int, int>> skipped_body_pairs;
  // Per robot (0-based): the frame of its TCP, used for bars held at the grip (kCellFrame when
  // the robot has no TCP frame in this description).
  std::vector<FrameIndex> tcp_frame;
};

}  // namespace rebarcell::collision
