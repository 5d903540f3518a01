#pragma once
// Collision queries over a CollisionWorld and a per-thread QueryContext: state validity,
// clearance, bar-to-neighbour distances (the rebar path's potential field) and motion segments.
//
// Thread-safety of every function here: reads `world` (immutable, shareable), writes only
// `context`; call concurrently with one context per thread. The answers do not depend on the
// checker kind of the context (broadphase or brute force), only the time does.
//
// What is checked for a state (docs/decisions.md, "collision"):
//  - robot self-collision, except bodies on one frame and the skipped frame pairs of the cell
//    (adjacent links and the never-touching pairs of ARCHITECTURE.md §4);
//  - robot against robot, gantry against gantry;
//  - robots, tools and gantries against the fixed structure (table, fixture, cage supports);
//  - robots against every bar present in the query's mask;
//  - the held bar (if any) against the bars present, the robots, the gantries and the structure.
// Bars present are not checked against each other or against the structure (they are the cage
// as modelled). Allowed contacts, and nothing else:
//  - the jaws of a robot listed in HeldBar::gripping_robots with the held bar;
//  - the nose of the tying robot of the ActiveTie with the tie's two bars;
//  - the held bar with its crossing partners (CollisionWorld::crossing_partners), with cage
//    supports and with the fixture: an overlap of nominal surfaces up to
//    WorldOptions::contact_tolerance_m (no margins) is allowed.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/collision/collision_world.h"
#include "core/collision/query_context.h"
#include "core/geometry/rigid_transform.h"
#include "core/model/ids.h"

namespace rebarcell::collision {

// The bar being carried. Either fixed in the cell at X_CellRebar (carrier_robot < 0), or carried
// at robot carrier_robot's TCP at X_TcpRebar (its pose then follows the robot, also along a
// motion). Its place in the cage is ignored while it is held, whatever the present mask says.
struct HeldBar {
  model::RebarId bar;
  int carrier_robot = -1;
  geometry::RigidTransform X_CellRebar;
  geometry::RigidTransform X_TcpRebar;
  // Robots (0-based) whose gripper jaws hold the bar and may touch it.
  std::vector<int> gripping_robots;

  static HeldBar InCell(model::RebarId bar, const geometry::RigidTransform& X_CellRebar,
                        std::vector<int> gripping_robots);
  static HeldBar AtTcp(model::RebarId bar, int carrier_robot, const geometry::RigidTransform& X_TcpRebar,
                       std::vector<int> gripping_robots);
};

// The tie being made: the tying robot's nose may touch these two bars.
struct ActiveTie {
  model::RebarId bar_a;
  model::RebarId bar_b;
  int robot = 1;  // 0-based tying robot (robot 2 of the default cell)
};

// What is in the scene besides the robots and the structure.
struct StateQuery {
  BarMask present;  // size must equal world.num_bars()
  std::optional<HeldBar> held;
  std::optional<ActiveTie> tie;
  // Which cage supports (bit i: model::Cage::supports[i]) stand in the scene. Size 0 (the
  // default): every support is present, as for a query without this field. Otherwise its size
  // must equal world.num_supports(); an absent support is checked against nothing. A real cell
  // places supports during the build (the chairs of a top mat after the bottom mat), so the
  // planner passes the supports standing when the bar is installed.
  BarMask supports_present = BarMask();
};

enum class ReportMode {
  kFirstCollision,  // stop at the first colliding pair (validity checks)
  kAllCollisions,   // every colliding pair, one entry per pair of named bodies, sorted
};

// A body in a report: a cell body (robot link, tool, gantry, structure, support), the held bar,
// or a bar at its place in the cage.
struct BodyRef {
  enum class Type { kCellBody = 0, kHeldBar = 1, kBar = 2 };
  Type type = Type::kCellBody;
  int index = -1;  // cell body index, or bar index for kHeldBar and kBar
  friend auto operator<=>(const BodyRef&, const BodyRef&) = default;
};

// Two bodies in collision. Order within a pair and of pairs in a report: moving cell bodies
// (robots, tools, gantries), the held bar, fixed cell bodies (structure, supports), bars; by
// index within each kind. distance_m is the signed distance of the shapes as judged
// (inflated, or nominal for the tolerated contacts): <= 0 for contacts; for a capsule whose
// axis enters a box and for box pairs it is not a penetration depth (the box pair reports 0).
// p_a/p_b: witness points in the cell.
struct CollisionPair {
  BodyRef a;
  BodyRef b;
  std::string description;  // "robot 2 link_3 vs bar A-17", "held bar B-3 vs table"
  double distance_m = 0.0;
  Eigen::Vector3d p_a_Cell = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_b_Cell = Eigen::Vector3d::Zero();
};

// The answer to a state check. `state` reproduces the query: q (or the frame poses) at full
// precision, the held bar, the tie and the bars absent from the mask.
struct CollisionReport {
  bool valid = true;
  std::vector<CollisionPair> collisions;
  std::string state;
  // "valid" or "collision: <first pair>; ... at <state>".
  std::string Describe() const;
};

// Checks the state given as frame poses (X_CellFrame per frame of the world's cell geometry).
// Throws std::logic_error on a wrong number of poses or a mask of the wrong size, and
// std::invalid_argument for a held or tie bar id the world does not know.
CollisionReport CheckPoses(const CollisionWorld& world, QueryContext& context,
                           const std::vector<geometry::RigidTransform>& X_CellFrame,
                           const StateQuery& query, ReportMode mode = ReportMode::kFirstCollision);

// Checks bar `bar` alone at pose X_CellRebar against the bars in `present` (not itself) and the
// fixed structure, with the held-bar rules (crossing partners, supports and fixture within the
// contact tolerance) and no robots: for the rebar path, before robots are planned.
CollisionReport CheckBarPose(const CollisionWorld& world, QueryContext& context, model::RebarId bar,
                             const geometry::RigidTransform& X_CellRebar, const BarMask& present,
                             ReportMode mode = ReportMode::kFirstCollision);
// The same with only the supports in `supports_present` standing (StateQuery::supports_present:
// size 0 = all, else world.num_supports()).
CollisionReport CheckBarPose(const CollisionWorld& world, QueryContext& context, model::RebarId bar,
                             const geometry::RigidTransform& X_CellRebar, const BarMask& present,
                             const BarMask& supports_present, ReportMode mode = ReportMode::kFirstCollision);

// Checks the cell state q (world.kinematics() joint order; 27 joints for the default cell).
// Throws std::logic_error when the world has no kinematics or q has the wrong size or a NaN.
CollisionReport CheckState(const CollisionWorld& world, QueryContext& context, const JointVector& q,
                           const StateQuery& query, ReportMode mode = ReportMode::kFirstCollision);

// CheckState(...).valid, stopping at the first collision.
bool IsStateValid(const CollisionWorld& world, QueryContext& context, const JointVector& q,
                  const StateQuery& query);

// The smallest clearance of a state over every checked pair: clearance_m = signed distance minus
// the pair's collision threshold, so the state is valid exactly when clearance_m >= 0 (the
// tolerated contacts count from -contact_tolerance_m). Pairs farther than cutoff_m are not
// examined: then found is false and clearance_m = cutoff_m. Box-box distances come from FCL's
// GJK (about 1e-6 m); the rest is exact.
struct Clearance {
  bool found = false;
  double clearance_m = 0.0;
  CollisionPair pair;  // the closest pair when found
};
Clearance StateClearance(const CollisionWorld& world, QueryContext& context, const JointVector& q,
                         const StateQuery& query, double cutoff_m);
Clearance PosesClearance(const CollisionWorld& world, QueryContext& context,
                         const std::vector<geometry::RigidTransform>& X_CellFrame, const StateQuery& query,
                         double cutoff_m);

// Distance from one bar to one neighbour bar: nominal surfaces (radius d/2, no margin), signed
// (negative when they overlap); witness points on the two nominal surfaces in the cell; the unit
// direction from the neighbour to the bar (along the closest points of the two centrelines).
struct BarDistance {
  int neighbour = -1;  // bar index
  model::RebarId neighbour_id;
  double distance_m = 0.0;
  Eigen::Vector3d p_bar_Cell = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_neighbour_Cell = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction_Cell = Eigen::Vector3d::Zero();
};

// For bar `bar` at pose X_CellRebar, every bar present in `present` (other than itself) whose
// nominal surface is within cutoff_m, with the minimum distance and direction; sorted by bar
// index. Throws std::invalid_argument for an unknown bar id, std::logic_error for a bad mask.
std::vector<BarDistance> BarNeighbourDistances(const CollisionWorld& world, QueryContext& context,
                                               model::RebarId bar, const geometry::RigidTransform& X_CellRebar,
                                               const BarMask& present, double cutoff_m);

// Resolution of motion checks: consecutive checked states differ by at most max_point_step_m of
// travel of any point of any body (link, tool, TCP, gantry, held bar), bounded by
// CellKinematics::PointTravelBound, and by at most max_joint_step_rad in every revolute joint.
struct MotionOptions {
  double max_point_step_m = 0.005;
  double max_joint_step_rad = 0.017453292519943295;  // 1 degree
};

// The answer to a motion check.
struct MotionCheck {
  bool valid = true;
  int num_steps = 0;             // the segment was split into num_steps steps (num_steps + 1 states)
  int first_invalid_step = -1;   // index i in [0, num_steps] of the first invalid state, or -1
  double t_first_invalid = 0.0;  // i / num_steps
  Eigen::VectorXd q_first_invalid;
  double travel_bound_m = 0.0;   // bound on any point's travel over the whole segment
  CollisionReport report;        // of the first invalid state
};

// Checks the straight joint-space segment q_from -> q_to (both ends included) at the resolution
// of `options`, in order from q_from, and stops at the first invalid state. A held bar carried
// at a TCP moves with its robot; one fixed in the cell stays where it is.
MotionCheck CheckMotion(const CollisionWorld& world, QueryContext& context, const JointVector& q_from,
                        const JointVector& q_to, const StateQuery& query, const MotionOptions& options = {});

// The query and state as text at full precision, for failure messages.
std::string DescribeState(const CollisionWorld& world, const JointVector& q, const StateQuery& query);

}  // namespace rebarcell::collision
