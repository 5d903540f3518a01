#pragma once
// Grip points for the two placing robots (model::GripPoint: X_RebarGrip with z = the gripper's
// tool axis pointing from the tool into the bar, x along the bar). Straight bars are gripped at
// 0.22 L and 0.78 L of their developed length (least sag, rebar-domain.md §4.1); bent bars on
// their longest straight legs; bars with no straight leg (hoops, rings) on either side of their
// highest point. Every grip is moved along the bar, within its leg, to keep the gripper clear of
// the bar's crossings. Pure functions; thread-safe. Reachability in the cell is checked by the
// sequencer (sequencer.h), which samples place configurations for the grips.

#include <string>
#include <vector>

#include "core/geometry/rigid_transform.h"
#include "core/model/cage.h"

namespace rebarcell::sequencing {

struct GripOptions {
  double first_fraction = 0.22;   // straight bars: grip of the first robot, fraction of L
  double second_fraction = 0.78;  // and of the second
  // Free length the gripper jaws need on each side of the grip point, from a crossing's
  // centre along the bar (jaw half-width 15 mm + the crossing bar's radius + margin).
  double clearance_m = 0.03;
  double max_shift_m = 0.15;  // a grip may move at most this far along the bar
  double shift_step_m = 0.002;
  double min_leg_m = 0.08;   // straight runs shorter than this are not legs (hooks, tails)
  // Length of the gripper + wrist along its axis, checked free of the bar's own other parts
  // when choosing the approach direction of a leg.
  double approach_check_m = 0.45;
  // Grips closer than this along the cell's x count as at the same x: robot 0 then gets the
  // one with the smaller y. (A closed link's two legs are a hook offset, 3.5 mm on rc1, apart
  // along x; by x alone, links with mirrored hooks gave robot 0 the other leg.)
  double same_x_m = 0.05;
  // Bars without straight legs (hoops, rings): each grip this fraction of the developed length
  // either side of the highest point.
  double loop_grip_fraction = 0.25;
};

// What ChooseGrips returns: two grips (in order robot 0, robot 2: robot 0 gets the grip with the
// smaller x in the cell, ties (GripOptions::same_x_m) broken by smaller y) and notes for the report (a grip that could
// not be cleared from a crossing within max_shift_m keeps its nominal place and says so).
struct GripChoice {
  std::vector<model::GripPoint> grips;
  std::vector<std::string> notes;
};

// Chooses the grips of `bar`. `crossing_s_m`: arc lengths along the bar's centreline of its
// crossings (model::Crossing::s_a_m / s_b_m). X_CellCage: the cage's pose in the cell (robot
// assignment by cell x; the arms hang, so "from above" is -z of the cell). The grip z axis is the
// cell's -z made perpendicular to the bar where the bar is not vertical; on vertical legs it is
// horizontal, towards the bar's own centroid (the tool comes from outside).
GripChoice ChooseGrips(const model::Rebar& bar, const std::vector<double>& crossing_s_m,
                       const geometry::RigidTransform& X_CellCage, const GripOptions& options = {});

}  // namespace rebarcell::sequencing
