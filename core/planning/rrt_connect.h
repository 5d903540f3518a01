#pragma once
// Deterministic RRT-Connect (OMPL 1.5.2 inside the .cc) in a box-bounded joint space, with the
// caller's own state and motion validity and a caller-driven random source, followed by
// deterministic shortcutting. Nothing here touches OMPL's global random seed: OMPL's samplers are
// replaced by one that draws only from `uniform01`, nearest neighbours are the exhaustive
// (deterministic) structure, and shortcutting is our own (OMPL's PathSimplifier draws from its
// own ompl::RNG, seeded globally).

#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "core/planning/plan_types.h"

namespace rebarcell::planning {

// Parameters of one RRT-Connect solve. Budgets are counts, never time.
struct RrtParams {
  int max_iterations = 4000;     // RRT-Connect loop iterations (each: sample, grow, connect)
  double range = 0.5;            // maximum extension per step in the (weighted) joint metric
  int shortcut_attempts = 60;    // random shortcut attempts after solving
};

// A uniform random number in [0, 1), drawn from the caller's seeded generator.
using Uniform01 = std::function<double()>;
// True when a state (size dim) is valid.
using StateValidFn = std::function<bool(const Eigen::VectorXd&)>;
// True when the straight joint-space motion from a to b is valid at the caller's resolution
// (a is known valid).
using MotionValidFn = std::function<bool(const Eigen::VectorXd&, const Eigen::VectorXd&)>;

struct RrtResult {
  bool solved = false;
  bool cancelled = false;
  std::int64_t iterations = 0;
  // Sparse path from start to goal (inclusive), every edge accepted by `motion_valid`.
  std::vector<Eigen::VectorXd> path;
};

// Plans from `start` to `goal` inside [lower, upper] (all of size dim). Both ends must be valid
// (the caller checks). Thread-safe: every OMPL object is local to the call; `uniform01`,
// `state_valid` and `motion_valid` are called only from the calling thread. Returns solved =
// false when the iteration budget is spent or `stop` is requested (cancelled = true then).
RrtResult PlanRrtConnect(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                         const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                         const StateValidFn& state_valid, const MotionValidFn& motion_valid,
                         const Uniform01& uniform01, const RrtParams& params,
                         const StopToken& stop);

// Deterministic shortcutting of `path` (first and last states kept): `attempts` random pairs
// (i, j) drawn from `uniform01`, replaced by the direct edge when `motion_valid` accepts it; then
// one greedy pass from the start that jumps to the farthest directly reachable state.
std::vector<Eigen::VectorXd> ShortcutPath(std::vector<Eigen::VectorXd> path,
                                          const MotionValidFn& motion_valid,
                                          const Uniform01& uniform01, int attempts);

// Deterministic partial shortcutting (docs/decisions.md, "Tie time (2026-12-14, morning)"):
// `attempts` times, two points drawn uniformly along the path by its length in the metric
// max_j |dq_j| * inv_speed_j (the time of an edge at full speed), anywhere on its edges, are
// joined directly when they lie on different edges and `motion_valid` accepts the straight
// motion between them; the path between them is replaced by that edge. Then the greedy pass of
// ShortcutPath. First and last states are kept; every edge of the result was accepted by
// `motion_valid` or is a piece of an edge of `path`. `inv_speed` has the states' size.
std::vector<Eigen::VectorXd> ShortcutPathPartial(std::vector<Eigen::VectorXd> path,
                                                 const MotionValidFn& motion_valid,
                                                 const Uniform01& uniform01, int attempts,
                                                 const Eigen::VectorXd& inv_speed);

}  // namespace rebarcell::planning
