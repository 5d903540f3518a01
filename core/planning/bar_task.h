#pragma once
// The planning task of one bar, taken from a cage and its supplementary data: the bars already
// installed (the cage as it stands before this bar), the grips of the placing robots, the ties
// in order and the releases of the tie instructions.

#include <string>
#include <vector>

#include "core/model/cage.h"

namespace rebarcell::planning {

// Value type; thread-compatible.
struct BarTask {
  model::RebarId bar;
  std::vector<model::RebarId> installed_before;  // in installation order
  std::vector<model::GripPoint> grips;           // one per placing robot (robots 0 and 2)
  std::vector<model::TiePoint> ties;             // in the order they are made (build order)
  std::vector<model::Release> releases;
  // Per model::Cage::supports: whether the support stands in the cell while this bar is
  // installed (SupportsStanding). Empty: every support stands (a task made by hand).
  std::vector<bool> supports_present;
};

// When each cage support enters the cell (docs/decisions.md, "Planning (one bar)"): entry[s] is
// the position in the installation order from which support s stands. A real cell places a
// support (a chair of a top mat) just before the first bar that rests on it (touches its top
// face); a support nothing rests on is placed after the last bar it stands on (touches its
// bottom face); one that touches no bar stands from the start (0). Touching: the bar's
// centreline passes over the face's footprint with its surface within 3 mm of the face. Pure
// function; one entry per support, in order.
std::vector<int> SupportEntryPositions(const model::Cage& cage);

// Whether each support stands while the bar at `position` of the installation order is
// installed: entry <= position. Pure function.
std::vector<bool> SupportsStanding(const model::Cage& cage, int position);

// How many ties must hold a bar before the first placing robot lets go of it, the rule the
// planner (DeriveTieInstructions) and the verifier share (docs/decisions.md, "U-bars
// (2026-12-14, morning)"): two, except for a short U-bar, every point of whose centreline lies
// within kShortUBarReachM of each of its grips (`grips_Rebar`, in the bar's frame): one. Held
// rigidly by the other gripper and tied once, such a U cannot swing about the remaining grip,
// and its own weight bends its longest overhang (at most 0.6 m) by about a millimetre; a
// long straight bar let go at one end after one tie would hang from one grip and one crossing.
// Both placing robots may have let go only after two ties (fewer only when the bar has fewer).
// Pure function.
inline constexpr double kShortUBarReachM = 0.6;
int TiesBeforeFirstRelease(const model::Rebar& bar, const std::vector<Eigen::Vector3d>& grips_Rebar);

// Every problem with making the task of `bar` from `cage`, each a sentence; empty when fine.
struct BarTaskResult {
  BarTask task;
  std::vector<std::string> problems;
  bool ok() const { return problems.empty(); }
};

// Builds the task of bar `bar` from the cage's supplementary data. Problems: no supplementary
// data, the bar not in the cage or not in the installation order, no grip for robot 0 or robot 2,
// a tie in the bar's tie order that the cage does not define or that does not involve the bar,
// a release of a robot that does not grip. Pure function.
BarTaskResult MakeBarTask(const model::Cage& cage, model::RebarId bar);

}  // namespace rebarcell::planning
