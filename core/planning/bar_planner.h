#pragma once
// The one-bar planner: the seed paper's de-construction method (§5.1-§5.5), then reversal into
// build order. Per bar: the rebar path out of the cage to the fixture, a place configuration of
// the two placing robots, the tie configurations of the tying robot, the pick-and-place path by
// depth-first search along the rebar path, the tying robot's paths by RRT-Connect, and the
// placing robots' releases and retreats; robots start and end at home.

#include "core/collision/collision_queries.h"
#include "core/collision/collision_world.h"
#include "core/collision/query_context.h"
#include "core/geometry/random_generator.h"
#include "core/kinematics/cell_model.h"
#include "core/model/cage.h"
#include "core/planning/bar_task.h"
#include "core/planning/plan_types.h"
#include "core/planning/planner_params.h"

namespace rebarcell::planning {

// Plans bar `task.bar` of `cage` with the bars of task.installed_before in the scene. `world`
// must have been built for `cell` and `cage` (collision::CollisionWorld over the cage placed in
// the cell). Thread-safe: reads `cell`, `world` and `cage`; writes only `context` (one per
// thread) and `rng`. The result is a function of (cell, cage, task, params, rng's state): the
// same inputs give a byte-identical plan (SerializePlan) on any thread. Never throws for a
// planning outcome: a failure is a status with a message that carries the seed key of `rng`,
// the bar id and the configuration at full precision.
BarPlan PlanBar(const kinematics::CellModel& cell, const collision::CollisionWorld& world,
                collision::QueryContext& context, const model::Cage& cage, const BarTask& task,
                const PlannerParams& params, geometry::RandomGenerator& rng,
                const StopToken& stop = {});

// Seed of a bar plan: `rng` is RandomGenerator(seed).Fork(bar id), so that every bar's plan is a
// function of (plan seed, bar id) only. Convenience for callers and tests.
BarPlan PlanBarWithSeed(const kinematics::CellModel& cell, const collision::CollisionWorld& world,
                        collision::QueryContext& context, const model::Cage& cage,
                        const BarTask& task, const PlannerParams& params, std::uint64_t seed,
                        const StopToken& stop = {});

}  // namespace rebarcell::planning
