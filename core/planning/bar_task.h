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
};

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
