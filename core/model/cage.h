#pragma once
// A rebar cage: its bars, the supports it rests on, its pose in the cell, and the optional
// supplementary data of the seed paper (installation order, grips, ties, tie instructions).

#include <optional>
#include <string>
#include <vector>

#include "core/geometry/rigid_transform.h"
#include "core/model/ids.h"
#include "core/model/rebar.h"

namespace rebarcell::model {

// Robots are 0-based in C++ (0, 1, 2 = robot 1, 2, 3 of the documents and file formats, where
// they are written 1-based). Robots 0 and 2 grip and place; robot 1 ties (default cell).
using RobotIndex = int;

// Where one placing robot grips a bar: the grip frame in the bar's frame. The gripper TCP
// coincides with this frame when it holds the bar; its z axis is the tool axis pointing from
// the tool into the bar, its x axis along the bar.
struct GripPoint {
  RebarId bar;
  RobotIndex robot = 0;
  geometry::RigidTransform X_RebarGrip;
};

// A tie joining two bars at their crossing. X_CageTie: origin at the crossing (where the tying
// tool's TCP must be), z axis = the tool's approach direction (pointing from the tool into the
// crossing), x axis along bar_a. `bar_b` is the bar placed later (the one being tied in).
struct TiePoint {
  TieId id;
  RebarId bar_a;
  RebarId bar_b;
  geometry::RigidTransform X_CageTie;
};

// A placing robot lets go of the bar being installed before the tie `before_tie` is made, and
// moves out of the way (seed paper: tie instructions).
struct Release {
  TieId before_tie;
  RobotIndex robot = 0;
};

// For one bar: the ties made while installing it, in order, and the releases among them.
struct TieInstruction {
  RebarId bar;
  std::vector<TieId> tie_order;
  std::vector<Release> releases;
};

struct SupplementaryData {
  std::vector<RebarId> installation_order;
  std::vector<GripPoint> grips;
  std::vector<TiePoint> ties;
  std::vector<TieInstruction> tie_instructions;
};

// A support the cage rests on or that holds a mat up (chair, stool, spacer): an axis-aligned box
// in its own frame, `size_m` full extents, centred on X_CageSupport's origin.
struct Support {
  std::string name;
  geometry::RigidTransform X_CageSupport;
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
};

// The cage. Value type; thread-compatible. Frames: everything in the Cage frame; X_CellCage
// places it in the cell when known.
struct Cage {
  std::string name;
  std::string source;  // where it came from: "generator rc6", "ifc:<file>", "json:<file>"
  std::vector<Rebar> bars;
  std::vector<Support> supports;
  std::optional<geometry::RigidTransform> X_CellCage;
  std::optional<SupplementaryData> supplementary;

  // nullptr when no bar has that id.
  const Rebar* FindBar(RebarId id) const;
  double total_length_m() const;
  double total_mass_kg() const;
};

// Default clear gap between crossing bars in generated cages (seed's model): 5 mm.
inline constexpr double kDefaultCrossingGapM = 0.005;
// Default overlap tolerated between bars of an imported cage at a contact: 1 mm.
inline constexpr double kDefaultContactToleranceM = 0.001;

}  // namespace rebarcell::model
