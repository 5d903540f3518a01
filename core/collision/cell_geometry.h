#pragma once
// The cell adapter: turns a kinematics::CellModel (three gantry-robot systems, their link
// capsules, base and gantry boxes, tools, table, fixture, static boxes) into the collision
// world's geometry and kinematics, and builds the world for a cage.

#include <memory>
#include <optional>

#include "core/collision/collision_geometry.h"
#include "core/collision/collision_world.h"
#include "core/geometry/rigid_transform.h"
#include "core/kinematics/cell_model.h"
#include "core/model/cage.h"

namespace rebarcell::collision {

// Frame index in the world's geometry of robot r's kinematics frame f: r * 11 + f.
constexpr FrameIndex CellFrameIndex(int robot, kinematics::Frame f) {
  return robot * kinematics::kNumFrames + static_cast<int>(f);
}

// The geometry of `cell`: 11 frames per robot (kinematics::Frame order); the arm's capsules
// and boxes (the base box is kRobotBase, the rest kRobotLink); tool bodies (a gripper body named
// with "finger" or "jaw" is kGripperJaw, the rest kGripperBody; a tying tool body named with
// "nose" is kToolNose, the rest kToolBody); the gantry boxes (on the bridge frame kGantryBridge,
// else kGantryRam); the table (kTable), the fixture supports (kFixture), static boxes
// (kStructure). Skipped frame pairs: the cell's self_collision_skip, for every robot.
// Skipped body pairs: pairs of one robot's moving bodies that still collide (with the margins
// of `options`) in every one of 2000 arm configurations drawn uniformly within the joint limits
// (seeded, deterministic); MoveIt's setup assistant disables such "always" pairs the same way.
// Checking them would make every state invalid. In the default cell these are the link_4
// capsule against the first tool capsule of each robot: link_4's end cap reaches past the wrist
// centre and contains the flange region at every q5 (docs/decisions.md, collision).
CellCollisionGeometry CellCollisionGeometryFrom(const kinematics::CellModel& cell, const WorldOptions& options = {});

// CellKinematics over a CellModel: frame poses from CellModel::ComputeRobotFrames; the travel
// bound per robot is |Δ gantry xyz| + Σ_j R_j |Δq_j|, where R_j bounds the distance of any point
// of the (inflated) bodies outboard of arm joint j, of the TCP and of a payload at the TCP,
// from joint j's origin: the sum of the fixed link offsets from joint j to the body's link plus
// the body's farthest point from that link's origin. A point at distance ρ from a joint axis
// moves at most ρ |Δq| when that joint turns by Δq, and the motions add up along the path, so
// this bounds the path length of every point over a joint-space straight line; the bound is
// the largest over the three robots. Immutable; thread-safe.
std::shared_ptr<const CellKinematics> MakeCellKinematics(const kinematics::CellModel& cell,
                                                         const WorldOptions& options = {});

// The collision world of `cage` in `cell`. The cage is placed by `X_CellCage` when given, else
// by cage.X_CellCage, else by kinematics::DefaultCagePlacement. Throws std::invalid_argument
// on bad input (see CollisionWorld).
CollisionWorld BuildCollisionWorld(const kinematics::CellModel& cell, const model::Cage& cage,
                                   const WorldOptions& options = {},
                                   const std::optional<geometry::RigidTransform>& X_CellCage = std::nullopt);

}  // namespace rebarcell::collision
