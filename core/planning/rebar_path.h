#pragma once
// The rebar path of seed paper §5.1: the bar's own path out of the cage and to the fixture, in
// de-construction order (from its place to the fixture), checked for the bar alone at every
// waypoint. Robots are not considered here; the pick-and-place search (§5.4) follows this path.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/geometry/rigid_transform.h"
#include "core/model/ids.h"
#include "core/planning/plan_types.h"
#include "core/planning/planner_params.h"

namespace rebarcell::planning {

// One neighbour of the bar within the query's cut-off: its minimum surface distance Δ (metres,
// negative when they overlap) and the unit direction from the neighbour's closest point to the
// bar's closest point (the direction the potential pushes the bar).
struct NeighbourDistance {
  std::optional<model::RebarId> bar;  // empty for a static obstacle (table, support, ...)
  std::string name;                   // the body, for messages
  double distance_m = 0.0;
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
};

// What the rebar path needs from the scene, for the bar at pose X_CellBar (the bar's frame in
// the cell) against the cage as it stands (bars installed before it, supports, table, fixture).
struct RebarPathScene {
  // Neighbours whose distance to the bar is at most `cutoff_m`.
  std::function<std::vector<NeighbourDistance>(const geometry::RigidTransform& X_CellBar,
                                               double cutoff_m)>
      neighbours;
  // Empty when the bar is collision-free at that pose; else the body it hits (first found).
  std::function<std::optional<NeighbourDistance>(const geometry::RigidTransform& X_CellBar)>
      collides;
};

// Seed paper eq. (1)-(2): offset magnitude for a neighbour at distance Δ (metres):
// d(Δ) = gain·Δ·(1/Δ − 1/range) for 0 < Δ <= influence, 0 beyond; Δ <= 0 (touching or
// overlapping) gives the value at Δ -> 0+, i.e. gain.
double PotentialOffset(double distance_m, const RebarPathParams& params);

// The summed push of one potential-field step (before clamping): Σ d(Δ_i)·dir_i.
Eigen::Vector3d PotentialPush(const std::vector<NeighbourDistance>& neighbours,
                              const RebarPathParams& params);

// Clamps the step length to [min_step_m, max_step_m]; a zero push (neighbours that cancel) gives
// a step of min_step_m straight up.
Eigen::Vector3d ClampStep(const Eigen::Vector3d& push, const RebarPathParams& params);

enum class RebarPhase { kPush, kThread, kLift, kTransport, kLower };
const char* ToString(RebarPhase phase);

// What the rebar path needs to know about the bar and the cell.
struct RebarPathTask {
  geometry::RigidTransform X_CellBar_placed;   // the bar in its place
  geometry::RigidTransform X_CellBar_fixture;  // the bar lying in the fixture
  std::vector<Eigen::Vector3d> points_Bar;     // sampled centreline in the bar frame
  double radius_m = 0.0;                       // bar radius
  double cage_top_z_m = 0.0;                   // highest point of the cage as it stands
  Eigen::Vector2d cage_center_xy_m = Eigen::Vector2d::Zero();
  // Direction (bar frame) along which the bar can be threaded out when it cannot be lifted:
  // the axis of a straight bar, the normal of a closed link's plane. Zero: no threading.
  Eigen::Vector3d thread_axis_Bar = Eigen::Vector3d::Zero();
  // How far the grippers, rigid with the bar, reach along the thread axis from the bar
  // (metres). Once the bar alone can be lifted after threading, it is threaded at least this
  // much further before the lift, so that the grippers have come off the bars too. 0: the
  // bar alone decides (docs/decisions.md, "Stirrups on the jig").
  double thread_extra_m = 0.0;
};

struct RebarPath {
  PlanStatus status = PlanStatus::kExtractionBlocked;
  std::vector<geometry::RigidTransform> X_CellBar;  // waypoints, [0] = placed, back = fixture
  std::vector<RebarPhase> phase;                    // per waypoint (phase[0] = kPush)
  // Index of the waypoint where the bar is clear above the cage (end of extraction).
  int extraction_end = 0;
  std::optional<NeighbourDistance> blocking;  // for kExtractionBlocked
  std::string message;
  std::int64_t checks = 0;                    // bar collision / distance queries made
};

// Plans the rebar path: potential-field push until every neighbour is at least
// influence_distance_m away (or the push budget is spent), lift straight up until the bar's
// lowest point is clearance_above_cage_m above cage_top_z_m; when the lift is blocked, thread
// along ±thread_axis (alternating, shortest first) and retry the lift after every
// thread_step_m; then up to the transport height, above the cage centre, SLERP to above the
// fixture, and down into it. Every waypoint (at most lift_step_m apart in extraction,
// transport_step_m / transport_step_rad apart in transport) is collision-checked for the bar.
// Thread-safety: calls `scene` from the calling thread only.
RebarPath PlanRebarPath(const RebarPathScene& scene, const RebarPathTask& task,
                        const RebarPathParams& params, const StopToken& stop);

// The fixture pose of a bar (seed: bars delivered horizontally along the fixture's x axis):
// the bar's principal axis (largest extent of `points_Bar`) along the fixture x, its plane (if
// any) horizontal or vertical, whichever of the 8 axis-aligned candidates points the mean grip
// z axis (`grip_z_Bar`) most nearly down and, among equals, turns least from X_CellBar_placed;
// the centre of its bounding box over the fixture origin in x and y, its lowest centreline point
// at the fixture origin's height. With `grip_p_Bar` (robot 1's grip, then robot 3's, bar frame)
// only candidates that keep robot 1's grip left of robot 3's (cell x, within 1 mm) compete, if
// any does: the placing robots cannot pass each other on the rails (a U-bar gripped on its
// vertical web otherwise turned into the fixture with the grips swapped and the arms crossing).
// `grips_low_first` (U-bars): among those, the candidates whose highest grip lies lowest above
// the fixture (whole centimetres) come before the grip direction: a U gripped on its web with
// the tool in its plane would otherwise hang legs down, its grips 0.3 m above the fixture,
// above the shoulders of the hanging arms; it lies flat instead, gripped from the side.
geometry::RigidTransform FixturePose(const geometry::RigidTransform& X_CellFixture,
                                     const geometry::RigidTransform& X_CellBar_placed,
                                     const std::vector<Eigen::Vector3d>& points_Bar,
                                     const std::vector<Eigen::Vector3d>& grip_z_Bar,
                                     const std::vector<Eigen::Vector3d>& grip_p_Bar = {},
                                     bool grips_low_first = false);

// The fixture pose of a U-bar hung by its web (docs/decisions.md, "Guided transport"): the web
// along the fixture x axis with its centreline at the fixture origin's height, the legs
// straight down, the bounding box centred over the fixture origin in x and y. Of the two such
// poses (legs down, turned about z by 0 or 180 degrees), the one that keeps robot 1's grip
// (grip_p_Bar[0]) left of robot 3's (grip_p_Bar[1]) in cell x, else the one that turns least
// from X_CellBar_placed. `points_Bar` must sample a U (web between two parallel legs).
geometry::RigidTransform HangingFixturePose(const geometry::RigidTransform& X_CellFixture,
                                            const geometry::RigidTransform& X_CellBar_placed,
                                            const std::vector<Eigen::Vector3d>& points_Bar,
                                            const std::vector<Eigen::Vector3d>& grip_p_Bar);

}  // namespace rebarcell::planning
