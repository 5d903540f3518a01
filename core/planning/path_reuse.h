#pragma once
// Path reuse (seed paper, Algorithm 2): a bar that is a translated twin of a bar already planned
// gets that bar's plan offset through the gantry axes, instead of being planned from scratch.
// The offset plan is only a candidate: the caller keeps it only when the independent verifier
// accepts it in the twin's own scene (the cage as it stands before the twin), and plans the twin
// normally otherwise. Nothing here checks collisions.
//
// How a plan is offset by the translation t (cell frame) of the twin (docs/decisions.md, "Path
// reuse"): the bar is picked in the fixture exactly as the original is (same fixture pose, same
// grips), so the plan is kept as it is up to the end of the carry over the cage (the last
// transport waypoint where the bar's centroid is within 1 mm of its highest, before the descent
// into place); there both
// placing robots' gantries (and the waiting tying robot's) move by t in a straight line with the
// arms fixed, carrying the bar rigidly (mode 3 with the arms still); from there on every waypoint
// is the original's with each robot's gantry x, y, z shifted by t and the arm joints unchanged,
// the bar's pose shifted by t, the tie ids mapped to the twin's ties. The robots get back from
// their shifted homes in one of three ways (one candidate each, in this order): all three
// gantries move by −t together at the very end (the gantry order kept; needs home + t within
// the gantry travel); or each robot that goes home (with the robots moving along with it) moves
// its gantry by −t right after its shifted move home, where that stays within the limits; or
// each such move home is replaced by a linear move in joint space from where the shifted path
// leaves it. Robots start and end at home.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/kinematics/cell_model.h"
#include "core/model/cage.h"
#include "core/planning/plan_types.h"
#include "core/planning/planner_params.h"

namespace rebarcell::planning {

// How a twin relates to its original. Value type.
struct TwinOffset {
  model::RebarId original;
  model::RebarId twin;
  Eigen::Vector3d t_Cage = Eigen::Vector3d::Zero();  // twin's bar frame = original's + t_Cage
  // The twin's tie for each tie of the original's tie order (same positions in the order).
  std::vector<std::pair<model::TieId, model::TieId>> ties;
};

// Whether bar `twin` of `cage` is a translated twin of bar `original`: same shape kind and
// diameter, the same centreline in its own frame and the same bar-frame orientation in the cage
// (within 1 µm / 1 µrad), grips of both placing robots at the same place on the bar, the same
// number of ties in its tie order with each tie frame translated by the same vector as the bar
// (same orientation, the bar in the same role of the tie), and the same releases (robot, place in
// the tie order). nullopt when not, or when either bar lacks supplementary data. Pure function.
std::optional<TwinOffset> FindTwinOffset(const model::Cage& cage, model::RebarId original,
                                         model::RebarId twin);

// Twin classes of the bars `order` (installation order, or part of it): for each bar the index
// in `order` of its class's representative, the first bar of the order it is a twin of (itself
// when none is). Pure function; O(bars × classes).
std::vector<std::size_t> TwinRepresentatives(const model::Cage& cage,
                                             const std::vector<model::RebarId>& order);

// One candidate plan for the twin, and how it was made (for logs).
struct ReuseCandidate {
  BarPlan plan;
  std::string how;
};

// The candidate plans of `offset.twin` made from `original` (a successful plan of
// offset.original), in the order above (at most three; fewer when a construction is impossible,
// e.g. the original has no transport segment, or names a tie the twin has no counterpart of). `X_CellCage` places the cage in the cell (the
// collision world's). Each candidate's status is kSuccess, seed the original's, stats zero, and
// its message says which bar it was reused from and the offset. Thread-safe (pure; reads `cell`).
std::vector<ReuseCandidate> OffsetPlanCandidates(const kinematics::CellModel& cell,
                                                 const geometry::RigidTransform& X_CellCage,
                                                 const model::Cage& cage, const BarPlan& original,
                                                 const TwinOffset& offset,
                                                 const InterpolationParams& params);

}  // namespace rebarcell::planning
