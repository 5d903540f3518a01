#pragma once
// A cell, a cage placed in it, and the collision world of the two: what the planner, the
// verifier, the CLI, the tests and the benchmarks all start from.

#include <memory>

#include "core/collision/collision_world.h"
#include "core/kinematics/cell_model.h"
#include "core/model/cage.h"

namespace rebarcell::planning {

// Immutable once made; thread-safe to share (each thread makes its own
// collision::QueryContext over `world`).
struct PlanningScene {
  std::shared_ptr<const kinematics::CellModel> cell;
  model::Cage cage;  // with X_CellCage set
  std::shared_ptr<const collision::CollisionWorld> world;
};

// Places `cage` in the cell (its own X_CellCage when it has one, else
// kinematics::DefaultCagePlacement) and builds the collision world. Throws
// std::invalid_argument when the cage cannot be modelled (collision::CollisionWorld's errors).
PlanningScene MakePlanningScene(std::shared_ptr<const kinematics::CellModel> cell,
                                model::Cage cage, const collision::WorldOptions& options = {});

}  // namespace rebarcell::planning
