#include "core/planning/planning_scene.h"

#include "core/collision/cell_geometry.h"

namespace rebarcell::planning {

PlanningScene MakePlanningScene(std::shared_ptr<const kinematics::CellModel> cell,
                                model::Cage cage, const collision::WorldOptions& options) {
  PlanningScene s;
  if (!cage.X_CellCage) cage.X_CellCage = kinematics::DefaultCagePlacement(*cell, cage);
  s.world = std::make_shared<const collision::CollisionWorld>(
      collision::BuildCollisionWorld(*cell, cage, options, cage.X_CellCage));
  s.cell = std::move(cell);
  s.cage = std::move(cage);
  return s;
}

}  // namespace rebarcell::planning
