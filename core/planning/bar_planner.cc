#include "core/planning/bar_planner.h"

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <sstream>

#include "core/geometry/point_spread.h"
#include "core/planning/gantry_sampling.h"
#include "core/planning/interpolation.h"
#include "core/planning/rebar_path.h"
#include "core/planning/reversal.h"
#include "core/planning/rrt_connect.h"

namespace rebarcell::planning {

namespace {

namespace col = rebarcell::collision;
using geometry::RigidTransform;
using kinematics::ArmQ;
using kinematics::CellModel;

constexpr model::RobotIndex kTyingRobot = 1;
constexpr model::RobotIndex kPlacingRobots[2] = {0, 2};

RigidTransform TransZ(double z) { return RigidTransform(Eigen::Vector3d(0, 0, z)); }

// Why samples were rejected, for a failure message a person can act on: counts per reason and
// the body pair most often in collision.
class RejectTally {
 public:
  void Count(const std::string& reason) { ++reasons_[reason]; }
  void Collision(const std::string& reason, const std::string& pair) {
    Count(reason);
    ++pairs_[pair];
  }
  std::string Describe() const {
    std::vector<std::pair<int, std::string>> r;
    for (const auto& [k, v] : reasons_) r.push_back({-v, k});
    std::sort(r.begin(), r.end());
    std::ostringstream m;
    for (std::size_t i = 0; i < r.size(); ++i) m << (i ? ", " : "") << -r[i].first << " " << r[i].second;
    if (!pairs_.empty()) {
      auto best = std::max_element(pairs_.begin(), pairs_.end(),
                                   [](const auto& a, const auto& b) { return a.second < b.second; });
      m << "; most frequent collision: " << best->first << " (" << best->second << "×)";
    }
    return m.str();
  }

 private:
  std::map<std::string, int> reasons_;
  std::map<std::string, int> pairs_;
};

// The first colliding pair of a state, without the state dump (for tallies).
std::string FirstPair(const col::CollisionReport& rep) {
  return rep.collisions.empty() ? std::string("?") : rep.collisions.front().description;
}

// What the collision query needs to know about the bar during a motion.
struct BarScene {
  std::vector<int> gripping;  // robots whose jaws may touch the bar
  bool carried = false;       // the bar follows gripping.front()'s TCP
  const model::TiePoint* tie = nullptr;  // the tying nose may touch this tie's two bars
};

class Planner {
 public:
  Planner(const CellModel& cell, const col::CollisionWorld& world, col::QueryContext& context,
          const model::Cage& cage, const BarTask& task, const PlannerParams& params,
          geometry::RandomGenerator& rng, const StopToken& stop, BarPlan& plan)
      : cell_(cell), world_(world), ctx_(context), cage_(cage), task_(task), p_(params),
        rng_(rng), stop_(stop), plan_(plan), stats_(plan.stats) {}

  void Run();

 private:
  bool Setup();
  bool PlanPlaceConfiguration();
  bool PlanTiePhase();
  bool PlanTransport();
  bool PlanFixtureAndHome();
  bool TyingRobotHome();

  // The rebar path (§5.1) of rebar_task_ with the bar ending at X_CellBar_fixture; its
  // collision checks counted.
  RebarPath PlanRebarPathTo(const RigidTransform& X_CellBar_fixture);
  // Fails the plan (returns false so callers can `return Fail(...)`).
  bool Fail(PlanStatus status, const std::string& what, const CellQ* q = nullptr);
  bool Cancelled() {
    if (!stop_.stop_requested()) return false;
    Fail(PlanStatus::kCancelled, "cancelled");
    return true;
  }

  col::StateQuery Query(const BarScene& s, const RigidTransform& X_CellBar) const;
  EdgeCheck MakeCheck(BarScene s);
  bool StateValid(const CellQ& q, const BarScene& s, const RigidTransform& X_CellBar);
  // The first colliding pair of a state whose cell limits were already checked; empty when
  // the state is free. One collision query, for callers that tally why samples fail.
  std::optional<std::string> CollidingPair(const CellQ& q, const BarScene& s, const RigidTransform& X_CellBar);
  // The tying robot waiting between the outer two (affine in q).
  CellQ Idle(const CellQ& q) const {
    CellQ out = cell_.WithSafePosition(q, kTyingRobot);
    out[RobotOffset(kTyingRobot) + 1] = p_.idle_tying_gantry_y_m;
    out[RobotOffset(kTyingRobot) + 3] = p_.idle_tying_arm_j1_rad;
    return out;
  }
  StepAdjust MiddleFollows() const {
    return [this](CellQ& q) { q = Idle(q); };
  }

  // `from` joined to each of `targets` in turn by joint interpolation (its steps through
  // `adjust` when given, every step checked by `check`); nullopt, with the failed leg's detail
  // in `why` (when not null), when a leg fails.
  std::optional<std::vector<Waypoint>> JointPath(const Waypoint& from, const std::vector<CellQ>& targets,
                                                 const EdgeCheck& check, const StepAdjust& adjust,
                                                 std::string* why = nullptr);
  // The motion check of a search in one robot's joint space: `lift` makes a cell state of the
  // robot's joints; an edge is valid when its lifted end keeps the cell's limits and the motion
  // between its lifted ends is collision-free against `query` (steps counted). `query` must
  // outlive the function.
  MotionValidFn RobotMotionValid(const col::StateQuery& query,
                                 std::function<CellQ(const Eigen::VectorXd&)> lift);

  // A free-space move of robot `robot` (others fixed, or the middle robot following) from `from`
  // to q_goal: joint interpolation when it is valid, else RRT-Connect + shortcut, densified.
  std::optional<std::vector<Waypoint>> FreeMove(const Waypoint& from, const CellQ& q_goal,
                                                model::RobotIndex robot, bool middle_follows,
                                                const BarScene& scene, MotionKind* motion,
                                                std::string* why);
  // A free move of the tying robot (the placing robots fixed) from `from` to q_goal: FreeMove,
  // and when it finds no path, the same through a via state with the tying arm folded high
  // (each leg its own FreeMove).
  std::optional<std::vector<Waypoint>> TyingMove(const Waypoint& from, const CellQ& q_goal,
                                                 const BarScene& scene, MotionKind* motion,
                                                 std::string* why);
  // The tying robot's free path `dense` (from FreeMove or TyingMove) with its corners cut:
  // reduced to the states where its direction changes, partially shortcut in the time metric
  // (ShortcutPathPartial, TieParams::smooth_attempts) and densified again with every step
  // re-checked at the collision resolution. `dense` itself when nothing shorter passes.
  std::vector<Waypoint> SmoothTyingPath(std::vector<Waypoint> dense, const BarScene& scene);
  // Rest-to-rest time of a straight joint move of the tying robot from a to b (its 9 joints, at
  // TieParams::rank_speed_override): how the tie candidates are ranked.
  double TyingMoveEstimate(const CellQ& a, const CellQ& b) const;
  // The generator of the tie phase when it runs (one draw of the bar's), else the bar's.
  geometry::RandomGenerator& Rng() { return tie_rng_ != nullptr ? *tie_rng_ : rng_; }
  // Robot r from wherever it is back above its grip (free move) and onto it (linear).
  bool ReturnAndRegrasp(model::RobotIndex r, bool middle_follows);
  // One tie configuration: robot 1 at the tie's approach, and the dense linear path in.
  // `q_scene` and `gripping` are the other robots as they stand during the tie.
  bool SampleTieConfiguration(const model::TiePoint& tie, const CellQ& q_scene,
                              const std::vector<int>& gripping, CellQ& q_approach,
                              std::vector<Waypoint>& in_path);
  // The same search without failing the plan: false and the whole message in `why` when none
  // is found, the tally of rejected samples alone in `reasons` (when not null).
  bool FindTieConfiguration(const model::TiePoint& tie, const CellQ& q_scene,
                            const std::vector<int>& gripping, CellQ& q_approach,
                            std::vector<Waypoint>& in_path, std::string* why,
                            std::string* reasons = nullptr);
  // A tie configuration: robot 2 at the tie's approach and the dense linear path in.
  struct TieCandidate {
    CellQ q_approach;
    std::vector<Waypoint> in_path;
  };
  // Up to `want` tie configurations (the search of FindTieConfiguration, which stops at the
  // first). With `near` (the tying robot's configuration it moves from): the gantry position of
  // `near` is tried first (no random draw), every candidate keeps near's joint 6 when the tool
  // is symmetric about it (the tool's roll about the tie axis is free), and after the first
  // valid configuration at most TieParams::extra_samples more samples are drawn. False, with
  // `why` / `reasons` as FindTieConfiguration, when none is found.
  bool FindTieCandidates(const model::TiePoint& tie, const CellQ& q_scene,
                         const std::vector<int>& gripping, const CellQ* near, int want,
                         std::vector<TieCandidate>& out, std::string* why,
                         std::string* reasons = nullptr);
  // Completes the tie instructions (issue 7.4): each tie is tried with the robots the
  // instructions leave holding the bar; one robot 2 cannot reach so waits for one more release
  // (robot 3 first, then robot 1, then both), and the ties are reordered into the chain none ->
  // one -> both released, keeping their order within each stage. Releases only ever come
  // earlier than instructed, and after at least two ties. Reorders ties_ and rewrites
  // releases_ when something changed; fails the plan when a tie is unreachable in every stage.
  bool DeriveTieInstructions();

  void Add(DeconstructionKind kind, MotionKind motion, std::vector<Waypoint> waypoints,
           const BarScene& scene, std::optional<model::RobotIndex> robot,
           std::optional<model::TieId> tie, bool tie_contact, bool in_place);
  // Carry samples (robot 0, robot 2) that break the gantry order (the outer robots two
  // separations apart, the middle one between them): robot 3's x is redrawn in the part of its
  // reach around its next grip that keeps the order, else robot 1's. False when neither has room.
  bool KeepGantryOrder(std::vector<CarryGrip>& grips, const RigidTransform& X_next);
  // The transport search's second candidate for robot r (no random draw): the shoulder on the
  // side it reaches from now, at the height `g_follow` (the gantry following the grip) gives
  // it, and TransportParams::comfortable_reach of the arm's reach from the next grip's wrist
  // centre. A carried bar is high above the cage and the fixture, where the gantry's upper
  // limit leaves the shoulder only 0.2-0.35 m above the wrist: following the grip or a short
  // random reach folds the arm into itself (link_1 vs link_4, base vs link_2).
  Eigen::Vector3d ComfortableGantry(int r, const Eigen::Vector3d& g_now,
                                    const RigidTransform& X_grip_now,
                                    const RigidTransform& X_grip_next,
                                    const Eigen::Vector3d& g_follow) const;
  // The guided transport pass's goal: gantry positions of the placing robots (in g, by robot)
  // with their arms on the grips of the bar at X_above (above the fixture) valid, and the same
  // arms lowered with the bar to X_fixture valid. From TransportParams::guide_samples gantry
  // draws per robot; false when none is valid.
  bool FindTransportGuide(const RigidTransform& X_above, const RigidTransform& X_fixture,
                          const Waypoint& from, Eigen::Vector3d* g);
  // Both grippers back from the bar in the fixture along -tool z, from `at`; the dense path in
  // let_go_ (true) or why not.
  bool LetGo(const Waypoint& at, std::string* why);
  // The grip points of the placing robots in the bar's frame.
  std::vector<Eigen::Vector3d> GripPoints_Bar() const {
    return {X_BarGrip_[0].translation(), X_BarGrip_[2].translation()};
  }

  const CellModel& cell_;
  const col::CollisionWorld& world_;
  col::QueryContext& ctx_;
  const model::Cage& cage_;
  const BarTask& task_;
  const PlannerParams& p_;
  geometry::RandomGenerator& rng_;
  const StopToken& stop_;
  BarPlan& plan_;
  PlanStats& stats_;

  const model::Rebar* rebar_ = nullptr;
  int bar_index_ = -1;
  col::BarMask present_;
  col::BarMask supports_;  // the supports standing (size 0: all)
  RigidTransform X_BarGrip_[kNumRobots];
  RigidTransform X_placed_;
  RigidTransform X_fixture_;
  std::vector<Eigen::Vector3d> points_Bar_;
  double lever_ = 0.0;
  RebarPathTask rebar_task_;  // the rebar path's task (Setup), for PlanRebarPathTo
  RebarPath rebar_path_;
  CellQ q_place_ = CellQ::Zero();
  // The valid place pairs found, by decreasing spread (q_place_ is the first): U-bars try the
  // next when the tie phase fails with the first.
  std::vector<CellQ> place_pairs_;
  bool avoid_ties_ = false;  // place samples keep the gantries away from the ties (U-bars)
  std::vector<DeconstructionSegment> decon_;
  Waypoint cur_;
  std::vector<int> gripping_now_;
  std::vector<Waypoint> let_go_;  // the last successful LetGo
  // The bar's ties in the order they are made and the releases among them: the task's, or
  // derived by DeriveTieInstructions when the task has no releases.
  std::vector<model::TiePoint> ties_;
  std::vector<model::Release> releases_;
  // Tie configurations DeriveTieInstructions found, by tie and holding robots, with the scene
  // they were checked in; the tie phase takes them when its scene is the same.
  struct FoundTie {
    std::vector<int> holding;
    CellQ q_scene;
    CellQ q_approach;
    std::vector<Waypoint> in_path;
  };
  std::map<std::int64_t, std::vector<FoundTie>> found_ties_;
  geometry::RandomGenerator* tie_rng_ = nullptr;  // see Rng()
};

bool Planner::Fail(PlanStatus status, const std::string& what, const CellQ* q) {
  plan_.status = status;
  std::ostringstream m;
  m << ToString(status) << ": " << what << " [bar #" << task_.bar.value();
  if (rebar_ != nullptr) m << " '" << rebar_->label() << "'";
  char key[32];
  std::snprintf(key, sizeof key, "0x%016" PRIx64, rng_.key());
  m << ", rng key " << key << ", seed " << plan_.seed << "]";
  if (q != nullptr) m << " at q = " << FormatQ(*q);
  plan_.message = m.str();
  return false;
}

col::StateQuery Planner::Query(const BarScene& s, const RigidTransform& X_CellBar) const {
  col::StateQuery query;
  query.present = present_;
  query.supports_present = supports_;
  if (s.carried) {
    const int carrier = s.gripping.front();
    query.held = col::HeldBar::AtTcp(task_.bar, carrier, X_BarGrip_[carrier].inverse(),
                                     s.gripping);
  } else {
    query.held = col::HeldBar::InCell(task_.bar, X_CellBar, s.gripping);
  }
  if (s.tie != nullptr) {
    query.tie = col::ActiveTie{s.tie->bar_a, s.tie->bar_b, kTyingRobot};
  }
  return query;
}

EdgeCheck Planner::MakeCheck(BarScene s) {
  return [this, s = std::move(s)](const Waypoint& a, const Waypoint& b) -> std::optional<std::string> {
    const col::StateQuery query = Query(s, a.X_CellBar);
    const col::MotionCheck mc = col::CheckMotion(world_, ctx_, Eigen::VectorXd(a.q),
                                                 Eigen::VectorXd(b.q), query);
    stats_.collision_checks += mc.num_steps + 1;
    if (mc.valid) return std::nullopt;
    return mc.report.Describe();
  };
}

bool Planner::StateValid(const CellQ& q, const BarScene& s, const RigidTransform& X_CellBar) {
  if (!cell_.IsValidState(q)) return false;
  ++stats_.collision_checks;
  return col::IsStateValid(world_, ctx_, Eigen::VectorXd(q), Query(s, X_CellBar));
}

std::optional<std::string> Planner::CollidingPair(const CellQ& q, const BarScene& s,
                                                  const RigidTransform& X_CellBar) {
  ++stats_.collision_checks;
  const col::CollisionReport rep = col::CheckState(world_, ctx_, Eigen::VectorXd(q), Query(s, X_CellBar));
  if (rep.valid) return std::nullopt;
  return FirstPair(rep);
}

void Planner::Add(DeconstructionKind kind, MotionKind motion, std::vector<Waypoint> waypoints,
                  const BarScene& scene, std::optional<model::RobotIndex> robot,
                  std::optional<model::TieId> tie, bool tie_contact, bool in_place) {
  if (waypoints.size() < 2) return;  // no motion
  DeconstructionSegment d;
  d.kind = kind;
  d.segment.motion = motion;
  d.segment.robot = robot;
  d.segment.tie = tie;
  d.segment.tie_contact = tie_contact;
  d.segment.gripping = scene.gripping;
  d.segment.bar_in_place = in_place;
  cur_ = waypoints.back();
  d.segment.waypoints = std::move(waypoints);
  decon_.push_back(std::move(d));
}

bool Planner::Setup() {
  ties_ = task_.ties;
  releases_ = task_.releases;
  rebar_ = cage_.FindBar(task_.bar);
  bar_index_ = world_.bar_index(task_.bar);
  if (rebar_ == nullptr || bar_index_ < 0) {
    return Fail(PlanStatus::kInvalidTask, "the bar is not in the cage or its collision world");
  }
  present_ = world_.NoBars();
  for (model::RebarId id : task_.installed_before) {
    const int i = world_.bar_index(id);
    if (i < 0) return Fail(PlanStatus::kInvalidTask, "installed bar #" + std::to_string(id.value()) +
                                                         " is not in the collision world");
    present_.set(i, true);
  }
  if (!task_.supports_present.empty()) {
    if (static_cast<int>(task_.supports_present.size()) != world_.num_supports()) {
      return Fail(PlanStatus::kInvalidTask, "the task lists " + std::to_string(task_.supports_present.size()) +
                                                " supports, the collision world has " +
                                                std::to_string(world_.num_supports()));
    }
    supports_ = col::BarMask(world_.num_supports(), false);
    for (int i = 0; i < world_.num_supports(); ++i) supports_.set(i, task_.supports_present[static_cast<std::size_t>(i)]);
  }
  bool have[kNumRobots] = {false, false, false};
  for (const model::GripPoint& g : task_.grips) {
    if (g.robot < 0 || g.robot >= kNumRobots) continue;
    X_BarGrip_[g.robot] = g.X_RebarGrip;
    have[g.robot] = true;
  }
  if (!have[0] || !have[2]) {
    return Fail(PlanStatus::kInvalidTask, "the bar needs one grip for robot 1 and one for robot 3");
  }
  X_placed_ = world_.X_CellRebar(bar_index_);
  points_Bar_ = rebar_->SampledCenterline_Rebar().points;
  for (const auto& pt : points_Bar_) lever_ = std::max(lever_, pt.norm());
  lever_ += 0.5 * rebar_->diameter_m;

  std::vector<Eigen::Vector3d> grip_z, grip_p;
  for (int r : kPlacingRobots) {
    grip_z.push_back(X_BarGrip_[r].rotation().col(2));
    grip_p.push_back(X_BarGrip_[r].translation());
  }
  // U-bars only (docs/decisions.md, "U-bars"): the grip order and the low grips. The order
  // would also turn rc1's odd stirrups and rc5's D bars differently in the fixture; that is
  // left to whoever plans those.
  const bool u_bar = rebar_->shape == model::ShapeKind::kU;
  X_fixture_ = FixturePose(cell_.description().fixture.X_CellFixture, X_placed_, points_Bar_, grip_z,
                           u_bar ? grip_p : std::vector<Eigen::Vector3d>{}, /*grips_low_first=*/u_bar);

  // The rebar path (§5.1) against the cage as it stands.
  RebarPathTask rt;
  rt.X_CellBar_placed = X_placed_;
  rt.X_CellBar_fixture = X_fixture_;
  rt.points_Bar = points_Bar_;
  rt.radius_m = 0.5 * rebar_->diameter_m;
  double top = cell_.description().table.top_center_m.z();
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const model::Rebar& b : cage_.bars) {
    const int i = world_.bar_index(b.id);
    if (i < 0) continue;
    const RigidTransform X = world_.X_CellRebar(i);
    for (const auto& pt : b.SampledCenterline_Rebar().points) {
      const Eigen::Vector3d q = X * pt;
      lo = lo.cwiseMin(q.head<2>());
      hi = hi.cwiseMax(q.head<2>());
      if (present_.test(i)) top = std::max(top, q.z() + 0.5 * b.diameter_m);
    }
  }
  for (std::size_t si = 0; si < cage_.supports.size(); ++si) {
    if (supports_.size() != 0 && !supports_.test(static_cast<int>(si))) continue;
    const model::Support& s = cage_.supports[si];
    const RigidTransform X = world_.X_CellCage() * s.X_CageSupport;
    top = std::max(top, X.translation().z() + 0.5 * s.size_m.z());
  }
  rt.cage_top_z_m = top;
  rt.cage_center_xy_m = 0.5 * (lo + hi);
  if (rebar_->shape == model::ShapeKind::kStraight) {
    const auto& v = rebar_->centerline_Rebar.vertices;
    if (v.size() >= 2) rt.thread_axis_Bar = (v.back() - v.front()).normalized();
  } else if (rebar_->shape == model::ShapeKind::kU) {
    // A U-bar slides out along its legs (parallel): web first, away from the bars it closes.
    const auto& v = rebar_->centerline_Rebar.vertices;
    if (v.size() >= 2 && (v[0] - v[1]).norm() > 1e-9) rt.thread_axis_Bar = (v[0] - v[1]).normalized();
  } else if (rebar_->shape == model::ShapeKind::kClosedLink || rebar_->shape == model::ShapeKind::kHoop) {
    rt.thread_axis_Bar = geometry::SpreadOf(points_Bar_).Smallest();  // the link's normal
    // A closed link slid off the bar ends is held at its legs; the fingers reach along the
    // slide past the link's plane and, lifted at the first pose where the link alone is free,
    // came up under the end of the skin bar beside the grip (rc1-jig: "robot 1 finger_right vs
    // bar C-1" at the first lift step for every candidate; docs/decisions.md, "Stirrups on the
    // jig"). The link is slid on by the farthest reach of any placing tool body along the axis.
    double extra = 0.0;
    for (int r : kPlacingRobots) {
      const kinematics::ToolDescription& tool = cell_.robot(r).tool;
      const Eigen::Vector3d a = (X_BarGrip_[r].rotation().transpose() * rt.thread_axis_Bar).normalized();
      const RigidTransform X_TcpTool0 = tool.X_Tool0Tcp.inverse();
      auto in_tcp = [&](kinematics::Frame f, const Eigen::Vector3d& p) -> Eigen::Vector3d {
        return f == kinematics::Frame::kTcp ? p : Eigen::Vector3d(X_TcpTool0 * p);
      };
      for (const kinematics::Capsule& c : tool.capsules) {
        for (const Eigen::Vector3d& p : {c.p0, c.p1}) {
          extra = std::max(extra, std::abs(in_tcp(c.frame, p).dot(a)) + c.radius_m);
        }
      }
      for (const kinematics::Box& b : tool.boxes) {
        const RigidTransform X_TcpBox =
            b.frame == kinematics::Frame::kTcp ? b.X_FrameBox : X_TcpTool0 * b.X_FrameBox;
        double half = 0.0;
        for (int i = 0; i < 3; ++i) half += 0.5 * b.size_m[i] * std::abs(X_TcpBox.rotation().col(i).dot(a));
        extra = std::max(extra, std::abs(X_TcpBox.translation().dot(a)) + half);
      }
    }
    rt.thread_extra_m = extra;
  }

  rebar_task_ = rt;
  rebar_path_ = PlanRebarPathTo(X_fixture_);
  stats_.rebar_waypoints = static_cast<std::int64_t>(rebar_path_.X_CellBar.size());
  if (rebar_path_.status != PlanStatus::kSuccess) {
    plan_.blocking_bar = rebar_path_.blocking ? rebar_path_.blocking->bar : std::nullopt;
    return Fail(rebar_path_.status, rebar_path_.message);
  }
  return true;
}

RebarPath Planner::PlanRebarPathTo(const RigidTransform& X_CellBar_fixture) {
  RebarPathTask rt = rebar_task_;
  rt.X_CellBar_fixture = X_CellBar_fixture;
  RebarPathScene scene;
  scene.neighbours = [&](const RigidTransform& X, double cutoff) {
    std::vector<NeighbourDistance> out;
    for (const col::BarDistance& d :
         col::BarNeighbourDistances(world_, ctx_, task_.bar, X, present_, cutoff)) {
      NeighbourDistance n;
      n.bar = d.neighbour_id;
      n.name = world_.bar_label(d.neighbour);
      n.distance_m = d.distance_m;
      n.direction = d.direction_Cell;
      out.push_back(n);
    }
    return out;
  };
  scene.collides = [&](const RigidTransform& X) -> std::optional<NeighbourDistance> {
    const col::CollisionReport rep = col::CheckBarPose(world_, ctx_, task_.bar, X, present_, supports_);
    if (rep.valid) return std::nullopt;
    NeighbourDistance n;
    const col::CollisionPair& c = rep.collisions.front();
    const col::BodyRef& other = c.a.type == col::BodyRef::Type::kHeldBar ? c.b : c.a;
    if (other.type == col::BodyRef::Type::kBar) n.bar = world_.bar_id(other.index);
    n.name = c.description;
    n.distance_m = c.distance_m;
    return n;
  };
  RebarPath path = PlanRebarPath(scene, rt, p_.rebar_path, stop_);
  stats_.collision_checks += path.checks;
  return path;
}

bool Planner::PlanPlaceConfiguration() {
  struct Cand {
    Eigen::Vector3d g;
    ArmQ arm;
  };
  std::vector<Cand> cands[kNumRobots];
  const CellQ home = cell_.home();
  const int wanted = 3 * std::max(1, p_.place.valid_wanted);
  RejectTally tally[kNumRobots];
  // The gantry order leaves robot 1 at least two separations left of robot 3: with each arm
  // reaching at most `reach` sideways from its grip's wrist centre, a sample of one robot beyond
  // these bounds leaves no room for the other (nor the tying robot between them).
  const double sep = cell_.description().min_gantry_x_separation_m;
  double x_bound[kNumRobots] = {0, 0, 0};
  {
    const double wc0 = WristCenterFor(cell_, 0, X_placed_ * X_BarGrip_[0]).x();
    const double wc2 = WristCenterFor(cell_, 2, X_placed_ * X_BarGrip_[2]).x();
    x_bound[0] = wc2 + cell_.opw_arm(2).params.reach_m() - 2.0 * sep;  // robot 1: x at most
    x_bound[2] = wc0 - cell_.opw_arm(0).params.reach_m() + 2.0 * sep;  // robot 3: x at least
  }
  // One gantry position of robot r: IK at the grip, the retreat, the robot alone free.
  auto try_gantry = [&](int r, const Eigen::Vector3d& g) {
    const RigidTransform X_grip = X_placed_ * X_BarGrip_[r];
    const RigidTransform X_pre = X_grip * TransZ(-p_.place.retreat_m);
    const ArmQ arm_home = home.segment<6>(RobotOffset(r) + 3);
    if (r == 0 ? g.x() > x_bound[0] : g.x() < x_bound[2]) {
      tally[r].Count("gantry samples leaving no room for the other placing robot");
      return;
    }
    if (avoid_ties_) {
      for (const model::TiePoint& t : ties_) {
        const Eigen::Vector3d p = world_.X_CellCage() * t.X_CageTie.translation();
        if ((p.head<2>() - g.head<2>()).norm() < p_.place.u_bar_tie_clearance_m) {
          tally[r].Count("gantry samples over a tie");
          return;
        }
      }
    }
    ++stats_.ik_calls;
    const std::vector<ArmQ> sols = SolveArmIkAll(cell_, r, g, X_grip, arm_home);
    if (sols.empty()) tally[r].Count("gantry samples without an arm IK solution");
    for (std::size_t k = 0; k < sols.size() && k < static_cast<std::size_t>(p_.place.ik_per_sample); ++k) {
      ++stats_.ik_calls;
      if (!SolveArmIk(cell_, r, g, X_pre, sols[k])) {  // the retreat must exist
        tally[r].Count("IK solutions without IK at the retreat");
        continue;
      }
      // The robot alone must be free: the other placing robot at home but pushed to the far
      // end of its rails (so that the gantry order does not reject a candidate near an end of
      // the cage), the middle one between the outer two; pairs are checked together below.
      CellQ q1 = home;
      q1.segment<3>(RobotOffset(r)) = g;
      q1.segment<6>(RobotOffset(r) + 3) = sols[k];
      const int other = r == 0 ? 2 : 0;
      const auto& x_limit = cell_.joint_limits()[static_cast<std::size_t>(RobotOffset(other))];
      q1[RobotOffset(other)] = other == 0 ? x_limit.lower : x_limit.upper;
      q1 = Idle(q1);
      if (!cell_.IsValidState(q1)) {
        tally[r].Count("candidates too close to the end of the rails for the gantry order");
        continue;
      }
      if (auto pair = CollidingPair(q1, BarScene{{r}, false, nullptr}, X_placed_)) {
        tally[r].Collision("candidates in collision", *pair);
        continue;
      }
      cands[r].push_back({g, sols[k]});
    }
  };
  // Phase 1, the seed's workspace sampling (§6.2).
  for (int r : kPlacingRobots) {
    const RigidTransform X_grip = X_placed_ * X_BarGrip_[r];
    const double phi0 = r == 0 ? M_PI : 0.0;  // outer robots keep to their side of the bar
    for (int s = 0; s < p_.place.max_samples && static_cast<int>(cands[r].size()) < wanted; ++s) {
      if (Cancelled()) return false;
      ++stats_.samples;
      const auto g = SampleGantry(cell_, r, X_grip, phi0, p_.beta_alpha, p_.beta_beta, rng_);
      if (!g) {
        tally[r].Count("gantry samples outside the gantry travel");
        continue;
      }
      try_gantry(r, *g);
    }
  }
  // Phases 2 and 3 (ours) sample the gantry uniformly: x within [x_lo, x_hi] and the travel,
  // y within the arm's reach of its grip's wrist centre, z in the travel, until `wanted` new
  // candidates. Both split the rails at the middle of the two grips' wrist centres.
  double wc_x[kNumRobots] = {0, 0, 0};
  for (int r : kPlacingRobots) wc_x[r] = WristCenterFor(cell_, r, X_placed_ * X_BarGrip_[r]).x();
  const double wc_mid = 0.5 * (wc_x[0] + wc_x[2]);
  auto sample_uniform = [&](int r, double x_lo, double x_hi) -> bool {
    const Eigen::Vector3d wc = WristCenterFor(cell_, r, X_placed_ * X_BarGrip_[r]);
    const double reach = cell_.opw_arm(r).params.reach_m();
    const auto& lx = cell_.joint_limits()[static_cast<std::size_t>(RobotOffset(r))];
    const auto& ly = cell_.joint_limits()[static_cast<std::size_t>(RobotOffset(r) + 1)];
    const auto& lz = cell_.joint_limits()[static_cast<std::size_t>(RobotOffset(r) + 2)];
    x_lo = std::max(x_lo, lx.lower);
    x_hi = std::min(x_hi, lx.upper);
    const double y_lo = std::max(ly.lower, wc.y() - reach), y_hi = std::min(ly.upper, wc.y() + reach);
    if (x_lo > x_hi || y_lo > y_hi) return true;
    const std::size_t had = cands[r].size();
    for (int s = 0; s < p_.place.max_samples && static_cast<int>(cands[r].size() - had) < wanted; ++s) {
      if (Cancelled()) return false;
      ++stats_.samples;
      const Eigen::Vector3d g(rng_.Uniform(x_lo, x_hi), rng_.Uniform(y_lo, y_hi),
                              rng_.Uniform(lz.lower, lz.upper));
      try_gantry(r, g);
    }
    return true;
  };
  // Phase 2: when no pair of phase 1 leaves the two separations of the gantry order between
  // the outer robots (grips at nearly the same x: a link or U across the cage), or no pair of
  // phase 1 is valid. Straight bars keep the order with any sample of the other robot: robot 1
  // at least one separation left of wc_mid, robot 3 one right of it. (Bounded only by the other
  // robot's extreme reach, nearly every phase-2 pair of a transverse bar broke the order: rc4
  // A-23, 2208 of 2208 pairs.) Other shapes keep those looser bounds: U-bars have phase 3
  // (docs/decisions.md, "U-bars"; confined, rc4's C-11 lost its transport).
  const bool confine = rebar_->shape == model::ShapeKind::kStraight;
  const double kOpen = std::numeric_limits<double>::infinity();
  const double reach0 = cell_.opw_arm(0).params.reach_m(), reach2 = cell_.opw_arm(2).params.reach_m();
  auto phase2 = [&]() -> bool {
    return sample_uniform(0, wc_x[0] - reach0, std::min(x_bound[0], confine ? wc_mid - sep : kOpen)) &&
           sample_uniform(2, std::max(x_bound[2], confine ? wc_mid + sep : -kOpen), wc_x[2] + reach2);
  };
  auto widest = [&] {
    double lo = 1e9, hi = -1e9;
    for (const Cand& c : cands[0]) lo = std::min(lo, c.g.x());
    for (const Cand& c : cands[2]) hi = std::max(hi, c.g.x());
    return hi - lo;
  };
  bool phase2_done = false;
  if (widest() < 2.0 * sep) {
    if (!phase2()) return false;
    phase2_done = true;
  }
  // Phase 3: grips at the same x (a U-bar's vertical web) can leave phases 1 and 2 with
  // candidates of both robots but not one pair two separations apart (each arm takes the easy
  // reach close above its wrist centre): each robot only on its side of wc_mid, one separation
  // from it.
  if (!cands[0].empty() && !cands[2].empty() && widest() < 2.0 * sep) {
    if (!sample_uniform(0, wc_x[0] - reach0, wc_mid - sep)) return false;
    if (!sample_uniform(2, wc_mid + sep, wc_x[2] + reach2)) return false;
  }
  if (cands[0].empty() || cands[2].empty()) {
    return Fail(PlanStatus::kNoPlaceConfiguration,
                std::string("no valid configuration at the grip of robot ") + (cands[0].empty() ? "1" : "3") +
                    " within " + std::to_string(p_.place.max_samples) + " gantry samples: " +
                    tally[cands[0].empty() ? 0 : 2].Describe());
  }
  // Pairs by decreasing spread along the gantry x axis (room for the tying robot, §5.2).
  struct Pair {
    double spread;
    std::size_t i, j;
  };
  const BarScene both{{0, 2}, false, nullptr};
  const EdgeCheck check = MakeCheck(both);
  int valid = 0;
  std::size_t num_pairs = 0;
  RejectTally pair_tally;
  std::string last_why = "every pair breaks the gantry order or collides";
  // Evaluates the pairs of candidates i >= from[0] or j >= from[1] (the ones not evaluated yet).
  auto evaluate = [&](std::size_t from0, std::size_t from2) -> bool {
    std::vector<Pair> pairs;
    for (std::size_t i = 0; i < cands[0].size(); ++i) {
      for (std::size_t j = 0; j < cands[2].size(); ++j) {
        if (i < from0 && j < from2) continue;
        pairs.push_back({cands[2][j].g.x() - cands[0][i].g.x(), i, j});
      }
    }
    num_pairs += pairs.size();
    std::stable_sort(pairs.begin(), pairs.end(),
                     [](const Pair& a, const Pair& b) { return a.spread > b.spread; });
    double best_spread = -1e9;
    for (const Pair& pr : pairs) {
      if (Cancelled()) return false;
      CellQ q = home;
      q.segment<3>(RobotOffset(0)) = cands[0][pr.i].g;
      q.segment<6>(RobotOffset(0) + 3) = cands[0][pr.i].arm;
      q.segment<3>(RobotOffset(2)) = cands[2][pr.j].g;
      q.segment<6>(RobotOffset(2) + 3) = cands[2][pr.j].arm;
      q = Idle(q);
      if (!cell_.IsValidState(q)) {
        pair_tally.Count("pairs breaking the gantry order");
        continue;
      }
      if (auto pair = CollidingPair(q, both, X_placed_)) {
        pair_tally.Collision("pairs in collision", *pair);
        continue;
      }
      bool ok = true;
      for (int r : kPlacingRobots) {
        const RigidTransform X_pre = X_placed_ * X_BarGrip_[r] * TransZ(-p_.place.retreat_m);
        InterpolationResult res = InterpolateLinearTcp(
            cell_, Waypoint{q, X_placed_}, {{r, q.segment<3>(RobotOffset(r)), X_pre}},
            p_.interpolation, check);
        stats_.ik_calls += res.ik_calls;
        if (!res.ok()) {
          ok = false;
          last_why = std::string("retreat of robot ") + std::to_string(r + 1) + ": " +
                     ToString(res.failure) + " (" + res.detail + ")";
          pair_tally.Count(std::string("pairs whose retreat of robot ") + std::to_string(r + 1) + " fails (" + ToString(res.failure) + ")");
          break;
        }
      }
      if (!ok) continue;
      // Sorted by spread: the first valid pair has the largest spread of all candidates.
      if (pr.spread > best_spread) {
        best_spread = pr.spread;
        q_place_ = q;
      }
      place_pairs_.push_back(q);
      if (++valid >= p_.place.valid_wanted) break;
    }
    return true;
  };
  if (!evaluate(0, 0)) return false;
  if (valid == 0 && !phase2_done) {
    // No valid pair in phase 1 (x-bars whose grips lie two separations apart: most pairs broke
    // the order, the rest collided on the retreat): phase 2, and the new pairs.
    const std::size_t had0 = cands[0].size(), had2 = cands[2].size();
    if (!phase2()) return false;
    if (!evaluate(had0, had2)) return false;
  }
  if (valid == 0) {
    return Fail(PlanStatus::kNoPlaceConfiguration,
                "no valid pair of placing configurations among " + std::to_string(num_pairs) +
                    ": " + pair_tally.Describe() + " (last: " + last_why + ")");
  }
  return true;
}

std::optional<std::vector<Waypoint>> Planner::FreeMove(const Waypoint& from, const CellQ& q_goal,
                                                       model::RobotIndex robot, bool middle_follows,
                                                       const BarScene& scene, MotionKind* motion,
                                                       std::string* why) {
  const EdgeCheck check = MakeCheck(scene);
  const StepAdjust adjust = middle_follows ? MiddleFollows() : StepAdjust{};
  InterpolationResult direct = InterpolateJoint(cell_, from, q_goal, p_.interpolation, check, adjust);
  if (direct.ok()) {
    *motion = MotionKind::kJoint;
    return std::move(direct.waypoints);
  }
  if (!StateValid(q_goal, scene, from.X_CellBar)) {
    // Say why, for a person: a cell limit (gantry order, travel, joint) or the colliding pair.
    const std::optional<std::string> pair =
        cell_.IsValidState(q_goal) ? CollidingPair(q_goal, scene, from.X_CellBar) : std::nullopt;
    *why = "the goal configuration is not valid (" +
           (pair ? "in collision: " + *pair : std::string("it breaks a cell limit")) + ")";
    return std::nullopt;
  }
  // Gantry moves first (ours, before the RRT): through one or two via states built from the
  // start and the goal (gantry up, across, down; arm folded up high, then across), each leg a
  // checked joint interpolation. Most moves of a gantry robot are of this kind.
  {
    const int o = RobotOffset(robot);
    const double z_top = cell_.joint_limits()[static_cast<std::size_t>(o + 2)].upper;
    std::vector<std::vector<CellQ>> vias;
    CellQ up = from.q;
    up[o + 2] = z_top;
    CellQ across = up;
    across.segment<2>(o) = q_goal.segment<2>(o);
    CellQ goal_high = q_goal;
    goal_high[o + 2] = z_top;
    CellQ across_arm = across;
    across_arm.segment<6>(o + 3) = q_goal.segment<6>(o + 3);
    CellQ xy_first = from.q;
    xy_first.segment<2>(o) = q_goal.segment<2>(o);
    vias.push_back({xy_first});
    vias.push_back({up, across});
    vias.push_back({up, goal_high});
    vias.push_back({up, across, across_arm});
    for (std::vector<CellQ> targets : vias) {
      targets.push_back(q_goal);
      if (adjust) {
        for (CellQ& t : targets) adjust(t);
      }
      if (auto dense = JointPath(from, targets, check, adjust)) {
        *motion = MotionKind::kFreeSpace;
        return dense;
      }
    }
  }
  // RRT-Connect in the robot's 9-DOF space; the other joints fixed (or the middle robot at its
  // safe place between the outer two, an affine function of the state).
  const int o = RobotOffset(robot);
  Eigen::VectorXd lower(kRobotDof), upper(kRobotDof);
  for (int i = 0; i < kRobotDof; ++i) {
    lower[i] = cell_.joint_limits()[o + i].lower;
    upper[i] = cell_.joint_limits()[o + i].upper;
  }
  // The gantry order bounds the moving robot's x by the robots that stand still: sample only
  // there (every state outside is invalid anyway; between two gripping robots the window is a
  // few centimetres of a 5.6 m rail).
  {
    const double sep = cell_.description().min_gantry_x_separation_m;
    const double x0 = from.q[RobotOffset(0)], x1 = from.q[RobotOffset(1)], x2 = from.q[RobotOffset(2)];
    if (robot == kTyingRobot) {
      lower[0] = std::max(lower[0], x0 + sep);
      upper[0] = std::min(upper[0], x2 - sep);
    } else if (robot == 0) {
      upper[0] = std::min(upper[0], middle_follows ? x2 - 2.0 * sep : x1 - sep);
    } else {
      lower[0] = std::max(lower[0], middle_follows ? x0 + 2.0 * sep : x1 + sep);
    }
    lower[0] = std::min(lower[0], std::min(from.q[o], q_goal[o]));
    upper[0] = std::max(upper[0], std::max(from.q[o], q_goal[o]));
  }
  if (robot == kTyingRobot && p_.tying_rrt_free_j6) {
    // Joint 6 turns the tying tool about its own axis, which changes no collision (see
    // PlannerParams::tying_rrt_free_j6): sample it only between its start and goal values.
    const double a = from.q[o + 8], b = q_goal[o + 8];
    lower[8] = std::min(a, b);
    upper[8] = std::max(a, b);
  }
  const CellQ base = from.q;
  const std::function<CellQ(const Eigen::VectorXd&)> lift = [&base, &adjust, o](const Eigen::VectorXd& x) {
    CellQ q = base;
    q.segment<kRobotDof>(o) = x;
    if (adjust) adjust(q);
    return q;
  };
  const RigidTransform X_bar = from.X_CellBar;
  const col::StateQuery query = Query(scene, X_bar);
  const StateValidFn state_valid = [&](const Eigen::VectorXd& x) {
    const CellQ q = lift(x);
    if (!cell_.IsValidState(q)) return false;
    ++stats_.collision_checks;
    return col::IsStateValid(world_, ctx_, Eigen::VectorXd(q), query);
  };
  const MotionValidFn motion_valid = RobotMotionValid(query, lift);
  // The RRT and its shortcutting draw from a generator of their own, keyed by one draw of the
  // bar's: however many samples a solve takes, the phases after it see the same random stream
  // (tuning the RRT does not reshuffle the transport search's samples).
  geometry::RandomGenerator rrt_rng = geometry::RandomGenerator::FromKey(Rng().NextU64());
  const Uniform01 uniform = [&rrt_rng] { return rrt_rng.Uniform01(); };
  ++stats_.rrt_calls;
  const RrtParams& rrt_params = robot == kTyingRobot ? p_.tying_rrt : p_.rrt;
  RrtResult rrt = PlanRrtConnect(lower, upper, Eigen::VectorXd(from.q.segment<kRobotDof>(o)),
                                 Eigen::VectorXd(q_goal.segment<kRobotDof>(o)), state_valid,
                                 motion_valid, uniform, rrt_params, stop_);
  stats_.rrt_iterations += rrt.iterations;
  if (!rrt.solved) {
    *why = rrt.cancelled ? "cancelled" : "RRT-Connect found no path in " +
                                             std::to_string(rrt_params.max_iterations) + " iterations";
    return std::nullopt;
  }
  const std::vector<Eigen::VectorXd> sparse =
      ShortcutPath(rrt.path, motion_valid, uniform, rrt_params.shortcut_attempts);
  std::vector<CellQ> targets;
  for (std::size_t i = 1; i < sparse.size(); ++i) targets.push_back(i + 1 == sparse.size() ? q_goal : lift(sparse[i]));
  std::string detail;
  auto dense = JointPath(from, targets, check, adjust, &detail);
  if (!dense) {
    *why = "densified RRT edge failed its re-check: " + detail;
    return std::nullopt;
  }
  *motion = MotionKind::kFreeSpace;
  return dense;
}

std::optional<std::vector<Waypoint>> Planner::TyingMove(const Waypoint& from, const CellQ& q_goal,
                                                        const BarScene& scene, MotionKind* motion,
                                                        std::string* why) {
  auto direct = FreeMove(from, q_goal, kTyingRobot, false, scene, motion, why);
  if (direct) {
    if (*motion != MotionKind::kJoint) direct = SmoothTyingPath(std::move(*direct), scene);
    return direct;
  }
  if (*why == "cancelled" || !p_.tie.via_folded) return direct;
  const std::string why_direct = *why;
  const int o = RobotOffset(kTyingRobot);
  const double z_top = cell_.joint_limits()[static_cast<std::size_t>(o + 2)].upper;
  const CellQ folded = Idle(from.q);
  std::vector<CellQ> vias;
  for (const CellQ* at : {&from.q, &q_goal}) {
    CellQ v = *at;
    v[o + 2] = z_top;
    v.segment<6>(o + 3) = folded.segment<6>(o + 3);
    vias.push_back(v);
  }
  for (const CellQ& v : vias) {
    if (!StateValid(v, scene, from.X_CellBar)) continue;
    MotionKind m1 = MotionKind::kJoint, m2 = MotionKind::kJoint;
    std::string w;
    auto leg1 = FreeMove(from, v, kTyingRobot, false, scene, &m1, &w);
    if (!leg1) {
      if (w == "cancelled") { *why = w; return std::nullopt; }
      continue;
    }
    auto leg2 = FreeMove(leg1->back(), q_goal, kTyingRobot, false, scene, &m2, &w);
    if (!leg2) {
      if (w == "cancelled") { *why = w; return std::nullopt; }
      continue;
    }
    leg1->insert(leg1->end(), leg2->begin() + 1, leg2->end());
    *motion = MotionKind::kFreeSpace;
    return SmoothTyingPath(std::move(*leg1), scene);
  }
  *why = why_direct + ", nor through its arm folded at the top of the gantry travel above the start or the goal";
  return std::nullopt;
}

std::vector<Waypoint> Planner::SmoothTyingPath(std::vector<Waypoint> dense, const BarScene& scene) {
  if (p_.tie.smooth_attempts <= 0 || dense.size() < 3) return dense;
  const int o = RobotOffset(kTyingRobot);
  // The states where the path turns (the dense steps of one joint interpolation are collinear).
  std::vector<Eigen::VectorXd> sparse;
  sparse.push_back(dense.front().q.segment<kRobotDof>(o));
  Eigen::VectorXd dir_in = Eigen::VectorXd::Zero(kRobotDof);
  for (std::size_t i = 1; i < dense.size(); ++i) {
    const Eigen::VectorXd d = dense[i].q.segment<kRobotDof>(o) - dense[i - 1].q.segment<kRobotDof>(o);
    const double n = d.norm();
    if (n == 0.0) continue;
    const Eigen::VectorXd dir = d / n;
    if (sparse.size() > 1 && (dir - dir_in).norm() < 1e-9) {
      sparse.back() = dense[i].q.segment<kRobotDof>(o);  // the same straight edge goes on
    } else {
      sparse.push_back(dense[i].q.segment<kRobotDof>(o));
    }
    dir_in = dir;
  }
  if (sparse.size() < 3) return dense;
  const CellQ base = dense.front().q;
  const std::function<CellQ(const Eigen::VectorXd&)> lift = [&base, o](const Eigen::VectorXd& x) {
    CellQ q = base;
    q.segment<kRobotDof>(o) = x;
    return q;
  };
  const col::StateQuery query = Query(scene, dense.front().X_CellBar);
  const MotionValidFn motion_valid = RobotMotionValid(query, lift);
  Eigen::VectorXd inv_speed(kRobotDof);
  for (int j = 0; j < kRobotDof; ++j) inv_speed[j] = 1.0 / cell_.joint_limits()[static_cast<std::size_t>(o + j)].max_speed;
  geometry::RandomGenerator srng = geometry::RandomGenerator::FromKey(Rng().NextU64());
  const Uniform01 uniform = [&srng] { return srng.Uniform01(); };
  const std::vector<Eigen::VectorXd> cut =
      ShortcutPathPartial(sparse, motion_valid, uniform, p_.tie.smooth_attempts, inv_speed);
  // Densified again, every step checked at the collision resolution.
  std::vector<CellQ> targets;
  for (std::size_t i = 1; i < cut.size(); ++i) targets.push_back(i + 1 == cut.size() ? dense.back().q : lift(cut[i]));
  auto out = JointPath(dense.front(), targets, MakeCheck(scene), StepAdjust{});
  return out ? std::move(*out) : dense;
}

std::optional<std::vector<Waypoint>> Planner::JointPath(const Waypoint& from, const std::vector<CellQ>& targets,
                                                        const EdgeCheck& check, const StepAdjust& adjust,
                                                        std::string* why) {
  std::vector<Waypoint> dense{from};
  for (const CellQ& target : targets) {
    InterpolationResult leg = InterpolateJoint(cell_, dense.back(), target, p_.interpolation, check, adjust);
    if (!leg.ok()) {
      if (why != nullptr) *why = leg.detail;
      return std::nullopt;
    }
    dense.insert(dense.end(), leg.waypoints.begin() + 1, leg.waypoints.end());
  }
  return dense;
}

MotionValidFn Planner::RobotMotionValid(const col::StateQuery& query,
                                        std::function<CellQ(const Eigen::VectorXd&)> lift) {
  return [this, &query, lift = std::move(lift)](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const CellQ qb = lift(b);
    if (!cell_.IsValidState(qb)) return false;
    const col::MotionCheck mc =
        col::CheckMotion(world_, ctx_, Eigen::VectorXd(lift(a)), Eigen::VectorXd(qb), query);
    stats_.collision_checks += mc.num_steps + 1;
    return mc.valid;
  };
}

double Planner::TyingMoveEstimate(const CellQ& a, const CellQ& b) const {
  const int o = RobotOffset(kTyingRobot);
  double t = 0.0;
  for (int j = 0; j < kRobotDof; ++j) {
    const auto& l = cell_.joint_limits()[static_cast<std::size_t>(o + j)];
    const double d = std::abs(b[o + j] - a[o + j]);
    const double v = l.max_speed * p_.tie.rank_speed_override;
    const double acc = l.max_acceleration;
    t = std::max(t, d < v * v / acc ? 2.0 * std::sqrt(d / acc) : d / v + v / acc);
  }
  return t;
}

bool Planner::ReturnAndRegrasp(model::RobotIndex r, bool middle_follows) {
  const RigidTransform X_grip = X_placed_ * X_BarGrip_[r];
  const RigidTransform X_pre = X_grip * TransZ(-p_.place.retreat_m);
  const int o = RobotOffset(r);
  const Eigen::Vector3d g = q_place_.segment<3>(o);
  ++stats_.ik_calls;
  const auto arm_pre = SolveArmIk(cell_, r, g, X_pre, q_place_.segment<6>(o + 3));
  if (!arm_pre) {
    return Fail(PlanStatus::kNoPlaceConfiguration,
                "no IK solution above the grip of robot " + std::to_string(r + 1), &q_place_);
  }
  CellQ q_pre = cur_.q;
  q_pre.segment<3>(o) = g;
  q_pre.segment<6>(o + 3) = *arm_pre;
  if (middle_follows) q_pre = Idle(q_pre);
  BarScene away{gripping_now_, false, nullptr};
  MotionKind motion = MotionKind::kJoint;
  std::string why;
  auto path = FreeMove(cur_, q_pre, r, middle_follows, away, &motion, &why);
  if (!path) {
    PlanStatus st = why == "cancelled" ? PlanStatus::kCancelled : PlanStatus::kNoFreePath;
    return Fail(st, "robot " + std::to_string(r + 1) + " cannot move between home and its grip: " + why,
                &q_pre);
  }
  Add(DeconstructionKind::kReturnToBar, motion, std::move(*path), away, r, std::nullopt, false, true);
  BarScene onto{gripping_now_, false, nullptr};
  onto.gripping.push_back(r);
  std::sort(onto.gripping.begin(), onto.gripping.end());
  InterpolationResult lin = InterpolateLinearTcp(cell_, cur_, {{r, g, X_grip}}, p_.interpolation,
                                                 MakeCheck(onto),
                                                 middle_follows ? MiddleFollows() : StepAdjust{});
  stats_.ik_calls += lin.ik_calls;
  if (!lin.ok()) {
    return Fail(PlanStatus::kNoPlaceConfiguration,
                "robot " + std::to_string(r + 1) + " cannot move onto its grip: " +
                    ToString(lin.failure) + " (" + lin.detail + ")",
                &cur_.q);
  }
  Add(DeconstructionKind::kRegrasp, MotionKind::kLinearTcp, std::move(lin.waypoints), onto, r,
      std::nullopt, false, true);
  gripping_now_ = onto.gripping;
  return true;
}

bool Planner::SampleTieConfiguration(const model::TiePoint& tie, const CellQ& q_scene,
                                     const std::vector<int>& gripping, CellQ& q_approach,
                                     std::vector<Waypoint>& in_path) {
  std::string why;
  if (FindTieConfiguration(tie, q_scene, gripping, q_approach, in_path, &why)) return true;
  if (why == "cancelled") return false;
  plan_.failed_tie = tie.id;
  return Fail(PlanStatus::kNoTieConfiguration, why, &q_scene);
}

bool Planner::FindTieConfiguration(const model::TiePoint& tie, const CellQ& q_scene,
                                   const std::vector<int>& gripping, CellQ& q_approach,
                                   std::vector<Waypoint>& in_path, std::string* why,
                                   std::string* reasons) {
  std::vector<TieCandidate> found;
  if (!FindTieCandidates(tie, q_scene, gripping, nullptr, 1, found, why, reasons)) return false;
  q_approach = found.front().q_approach;
  in_path = std::move(found.front().in_path);
  return true;
}

bool Planner::FindTieCandidates(const model::TiePoint& tie, const CellQ& q_scene,
                                const std::vector<int>& gripping, const CellQ* near, int want,
                                std::vector<TieCandidate>& out, std::string* why,
                                std::string* reasons) {
  const RigidTransform X_CellTie = world_.X_CellCage() * tie.X_CageTie;
  const double sep = cell_.description().min_gantry_x_separation_m;
  const double x_lo = q_scene[RobotOffset(0)] + sep;
  const double x_hi = q_scene[RobotOffset(2)] - sep;
  const BarScene scene{gripping, false, &tie};
  const EdgeCheck check = MakeCheck(scene);
  const ArmQ arm_home = cell_.home().segment<6>(RobotOffset(kTyingRobot) + 3);
  const int o = RobotOffset(kTyingRobot);
  const std::size_t first_size = out.size();
  RejectTally tally;
  // Every arm solution at gantry g for the tool at X_tcp: checked, and kept in `out`.
  auto try_gantry = [&](const Eigen::Vector3d& g, const RigidTransform& X_tcp) {
    ++stats_.ik_calls;
    const std::vector<ArmQ> sols = SolveArmIkAll(cell_, kTyingRobot, g, X_tcp, arm_home);
    if (sols.empty()) tally.Count("without an arm IK solution at the tie");
    for (std::size_t k = 0; k < sols.size() && k < static_cast<std::size_t>(p_.place.ik_per_sample); ++k) {
      if (static_cast<int>(out.size() - first_size) >= want) return;
      CellQ q = q_scene;
      q.segment<3>(o) = g;
      q.segment<6>(o + 3) = sols[k];
      RigidTransform X_tool = X_tcp;
      if (near != nullptr && (*near)[o + 8] != q[o + 8]) {
        // The tool's roll about the tie axis is free (it is sampled uniformly): keep joint 6 of
        // `near` when that leaves the TCP on the tie and its axis on the tie's z (a tool
        // symmetric about joint 6), so that the move to the tie does not turn the tool.
        CellQ q6 = q;
        q6[o + 8] = (*near)[o + 8];
        const RigidTransform X6 = cell_.X_CellTcp(q6, kTyingRobot);
        if ((X6.translation() - X_tcp.translation()).norm() < 1e-9 &&
            (X6.rotation().col(2) - X_tcp.rotation().col(2)).norm() < 1e-9) {
          q = q6;
          X_tool = X6;
        }
      }
      if (!cell_.IsValidState(q)) {
        tally.Count("IK solutions breaking a cell limit");
        continue;
      }
      if (auto pair = CollidingPair(q, scene, X_placed_)) {
        tally.Collision("IK solutions in collision at the tie", *pair);
        continue;
      }
      const RigidTransform X_app = X_tool * TransZ(-p_.tie.approach_m);
      ++stats_.ik_calls;
      const auto arm_app = SolveArmIk(cell_, kTyingRobot, g, X_app, q.segment<6>(o + 3));
      if (!arm_app) {
        tally.Count("without IK at the approach");
        continue;
      }
      CellQ qa = q;
      qa.segment<6>(o + 3) = *arm_app;
      if (!cell_.IsValidState(qa)) {
        tally.Count("approach configurations breaking a cell limit");
        continue;
      }
      if (auto pair = CollidingPair(qa, scene, X_placed_)) {
        tally.Collision("approach configurations in collision", *pair);
        continue;
      }
      InterpolationResult lin = InterpolateLinearTcp(cell_, Waypoint{qa, X_placed_},
                                                     {{kTyingRobot, g, X_tool}}, p_.interpolation, check);
      stats_.ik_calls += lin.ik_calls;
      if (!lin.ok()) {
        tally.Count(std::string("linear approaches failing (") + ToString(lin.failure) + ")");
        continue;
      }
      out.push_back({qa, std::move(lin.waypoints)});
    }
  };
  auto enough = [&] { return static_cast<int>(out.size() - first_size) >= want; };
  if (near != nullptr && x_lo <= x_hi) {
    // The gantry where the tying robot stands now: a tie near the last one may need no gantry
    // move at all (no random draw).
    Eigen::Vector3d g = near->segment<3>(o);
    g.x() = std::clamp(g.x(), x_lo, x_hi);
    try_gantry(g, X_CellTie);  // a state outside a limit is rejected with its reason
  }
  int extra = -1;  // samples left once one configuration is found (-1: none found yet)
  for (int s = 0; s < p_.tie.max_samples && !enough(); ++s) {
    if (Cancelled()) {
      *why = "cancelled";
      return false;
    }
    if (extra < 0 && out.size() > first_size) extra = p_.tie.extra_samples;
    if (extra >= 0 && extra-- == 0) break;
    ++stats_.samples;
    geometry::RandomGenerator& rng = Rng();
    const double roll = rng.Uniform(-M_PI, M_PI);
    const RigidTransform X_tcp = X_CellTie * RigidTransform(geometry::RotZ(roll), Eigen::Vector3d::Zero());
    auto g = SampleGantry(cell_, kTyingRobot, X_tcp, std::nullopt, p_.beta_alpha,
                          p_.beta_beta, rng);
    if (!g) {
      tally.Count("gantry samples outside the gantry travel");
      continue;
    }
    if (x_lo > x_hi) {
      tally.Count("gantry samples with no room at all between robots 1 and 3");
      continue;
    }
    if (g->x() < x_lo || g->x() > x_hi) {
      // The gantry order leaves the tying robot a window between the placing robots (often a
      // few centimetres): keep the sampled y, z and take x uniformly in the window.
      g->x() = rng.Uniform(x_lo, x_hi);
    }
    try_gantry(*g, X_tcp);
  }
  if (out.size() > first_size) return true;
  std::string holders;
  for (int r : gripping) holders += (holders.empty() ? "" : " and ") + std::to_string(r + 1);
  *why = "no configuration of robot 2 reaches tie #" + std::to_string(tie.id.value()) +
         " (bars #" + std::to_string(tie.bar_a.value()) + " and #" + std::to_string(tie.bar_b.value()) +
         ") with its " + std::to_string(p_.tie.approach_m) + " m approach in " +
         std::to_string(p_.tie.max_samples) + " samples while " +
         (holders.empty() ? std::string("no robot holds")
                          : gripping.size() == 1 ? "robot " + holders + " holds" : "robots " + holders + " hold") +
         " the bar: " +
         tally.Describe();
  if (reasons) *reasons = tally.Describe();
  return false;
}

bool Planner::DeriveTieInstructions() {
  if (!p_.tie.derive_releases || ties_.empty()) return true;
  found_ties_.clear();
  // Release sets as bit masks: 1 = robot 1 has let go, 2 = robot 3 has, 3 = both.
  auto bit = [](int robot) { return robot == 0 ? 1 : 2; };
  auto holding_of = [](int released) {
    std::vector<int> h;
    if (!(released & 1)) h.push_back(0);
    if (!(released & 2)) h.push_back(2);
    return h;
  };
  // The scene of a tie: the holding robots on their grips, the others at home.
  auto reachable = [&](const model::TiePoint& tie, int released, std::string* why,
                       std::string* reasons = nullptr) {
    const std::vector<int> holding = holding_of(released);
    CellQ q = cell_.home();
    for (int r : holding) q.segment<kRobotDof>(RobotOffset(r)) = q_place_.segment<kRobotDof>(RobotOffset(r));
    CellQ q_app;
    std::vector<Waypoint> in_path;
    if (!FindTieConfiguration(tie, q, holding, q_app, in_path, why, reasons)) return false;
    found_ties_[tie.id.value()].push_back({holding, q, q_app, std::move(in_path)});
    return true;
  };
  const std::size_t n = ties_.size();
  std::vector<int> given(n), final_set(n);
  {
    int m = 0;
    for (std::size_t i = 0; i < n; ++i) {
      for (const model::Release& r : releases_) {
        if (r.before_tie == ties_[i].id) m |= bit(r.robot);
      }
      given[i] = m;
    }
  }
  // Each tie in the release set the instructions give it, else with one more robot released
  // (robot 3 first), else with both.
  bool changed = false;
  for (std::size_t i = 0; i < n; ++i) {
    std::string why;
    if (reachable(ties_[i], given[i], &why)) {
      final_set[i] = given[i];
      continue;
    }
    if (why == "cancelled") return false;
    changed = true;
    int found = -1;
    for (int extra : {2, 1}) {
      const int cand = given[i] | extra;
      if (cand == given[i] || cand == 3) continue;
      std::string w;
      if (reachable(ties_[i], cand, &w)) {
        found = cand;
        break;
      }
      if (w == "cancelled") return false;
    }
    std::string why_alone, alone_reasons;  // with both placing robots released: robot 2 alone
    if (found < 0 && given[i] != 3) {
      if (reachable(ties_[i], 3, &why_alone, &alone_reasons)) found = 3;
      if (why_alone == "cancelled") return false;
    }
    if (found < 0) {
      plan_.failed_tie = ties_[i].id;
      const std::string alone = alone_reasons.empty() ? "" : "; with both released: " + alone_reasons;
      return Fail(PlanStatus::kNoTieConfiguration,
                  why + " (nor with robot 1, robot 3 or both of them released" + alone + ")");
    }
    final_set[i] = found;
  }
  if (!changed) return true;  // the instructions stand as given
  // Releases are for good: the sets must form a chain none -> one robot -> both. Ties that want
  // the other single robot released wait until both have let go.
  const auto c1 = std::count(final_set.begin(), final_set.end(), 1);
  const auto c2 = std::count(final_set.begin(), final_set.end(), 2);
  int given_single = 0;
  for (int g : given) {
    if (g == 1 || g == 2) given_single = g;
  }
  const int single = c1 > c2 ? 1 : c2 > c1 ? 2 : (given_single != 0 ? given_single : 2);
  for (std::size_t i = 0; i < n; ++i) {
    if (final_set[i] == 0 || final_set[i] == single || final_set[i] == 3) continue;
    std::string why;
    if (!reachable(ties_[i], 3, &why)) {
      if (why == "cancelled") return false;
      plan_.failed_tie = ties_[i].id;
      return Fail(PlanStatus::kNoTieConfiguration,
                  why + " (it needs robot " + std::to_string(final_set[i] == 1 ? 1 : 3) +
                      " released, other ties robot " + std::to_string(single == 1 ? 1 : 3) + ")");
    }
    final_set[i] = 3;
  }
  auto stage = [&](int set) { return set == 0 ? 0 : set == 3 ? 2 : 1; };
  std::vector<std::size_t> idx(n);
  for (std::size_t i = 0; i < n; ++i) idx[i] = i;
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
    return stage(final_set[a]) < stage(final_set[b]);
  });
  // The bar stays in place on two ties before a placing robot lets go (fewer only when the
  // instructions themselves release earlier); a short U-bar on one, and on two before both
  // have let go (TiesBeforeFirstRelease, the rule the verifier checks).
  const auto before_given = std::count(given.begin(), given.end(), 0);
  const auto before_now = std::count(final_set.begin(), final_set.end(), 0);
  const int rule = TiesBeforeFirstRelease(*rebar_, GripPoints_Bar());
  const auto needed = std::min<std::ptrdiff_t>(rule, before_given);
  if (rule < 2) {
    const auto both_given = std::count_if(given.begin(), given.end(), [](int g) { return g != 3; });
    const auto both_now = std::count_if(final_set.begin(), final_set.end(), [](int f) { return f != 3; });
    const auto needed_both = std::min<std::ptrdiff_t>(2, both_given);
    if (both_now < needed_both) {
      const std::size_t first = idx[static_cast<std::size_t>(both_now)];
      plan_.failed_tie = ties_[first].id;
      return Fail(PlanStatus::kNoTieConfiguration,
                  "robot 2 reaches only " + std::to_string(both_now) + " of the ties of the bar while a placing robot holds it, and both may let go only after " +
                      std::to_string(needed_both) + " ties hold the bar; tie #" + std::to_string(ties_[first].id.value()) +
                      " needs both released");
    }
  }
  if (before_now < needed) {
    const std::size_t first = idx[static_cast<std::size_t>(before_now)];
    plan_.failed_tie = ties_[first].id;
    return Fail(PlanStatus::kNoTieConfiguration,
                "robot 2 reaches only " + std::to_string(before_now) + " of the ties of the bar while both placing robots hold it, and a placing robot may let go only after " +
                    std::to_string(needed) + " ties hold the bar; tie #" + std::to_string(ties_[first].id.value()) +
                    " needs a robot released");
  }
  std::vector<model::TiePoint> ordered;
  releases_.clear();
  int prev = 0;
  for (std::size_t i : idx) {
    const int now = final_set[i];
    for (int robot : {0, 2}) {
      if ((now & bit(robot)) && !(prev & bit(robot))) releases_.push_back({ties_[i].id, robot});
    }
    prev = now;
    ordered.push_back(ties_[i]);
  }
  ties_ = std::move(ordered);
  return true;
}

bool Planner::PlanTiePhase() {
  // De-construction order: all robots home; the robots that still grip at the end of the build
  // come back and grip; then the ties are undone from the last to the first, and after each the
  // robots that the build released before it come back.
  if (!DeriveTieInstructions()) return false;
  // After the derivation (which draws from the bar's generator as before), the tie phase draws
  // from a generator of its own, keyed by one draw of the bar's: how many samples its searches
  // take does not reshuffle the transport search's samples.
  geometry::RandomGenerator tie_rng = geometry::RandomGenerator::FromKey(rng_.NextU64());
  tie_rng_ = &tie_rng;
  struct ResetTieRng {
    geometry::RandomGenerator*& p;
    ~ResetTieRng() { p = nullptr; }
  } reset_tie_rng{tie_rng_};
  const std::vector<model::TiePoint>& ties = ties_;
  std::vector<int> released;
  for (const model::Release& r : releases_) {
    if (std::find(released.begin(), released.end(), r.robot) == released.end()) {
      released.push_back(r.robot);
    }
  }
  cur_ = Waypoint{cell_.home(), X_placed_};
  gripping_now_.clear();
  {
    // The tying robot from its home to where it waits while the others work.
    const BarScene scene{{}, false, nullptr};
    MotionKind motion = MotionKind::kJoint;
    std::string why;
    auto path = FreeMove(cur_, Idle(cur_.q), kTyingRobot, false, scene, &motion, &why);
    if (!path) return Fail(PlanStatus::kNoFreePath, "robot 2 cannot move from home to its waiting place: " + why, &cur_.q);
    Add(DeconstructionKind::kLeaveHome, motion, std::move(*path), scene, kTyingRobot,
        std::nullopt, false, true);
  }
  // Robot 3 goes back first, unless its grip, with robot 1 still at home, leaves the middle
  // robot less than two gantry separations (a bar near robot 1's home end: robot 3 grips it
  // from the left of robot 1's home x + 0.8 m); then robot 1 goes first.
  const double sep = cell_.description().min_gantry_x_separation_m;
  auto squeezes = [&](int first) {
    const int other = 2 - first;
    const double x_first = q_place_[RobotOffset(first)];
    const double x_other = cur_.q[RobotOffset(other)];
    return first == 2 ? x_first - x_other < 2.0 * sep : x_other - x_first < 2.0 * sep;
  };
  std::vector<int> regrasp_order = {2, 0};
  if (squeezes(2) && !squeezes(0)) regrasp_order = {0, 2};
  for (int r : regrasp_order) {
    if (std::find(released.begin(), released.end(), r) != released.end()) continue;
    if (!ReturnAndRegrasp(r, /*middle_follows=*/true)) return false;
  }
  std::vector<int> pending;  // robots to bring back once the tying robot has moved on
  for (int k = static_cast<int>(ties.size()) - 1; k >= 0; --k) {
    const model::TiePoint& tie = ties[static_cast<std::size_t>(k)];
    // The scene of this tie (build order): the robots released before a later tie still grip.
    CellQ q_scene = cur_.q;
    std::vector<int> gripping_at_tie = gripping_now_;
    for (int r : pending) {
      q_scene.segment<kRobotDof>(RobotOffset(r)) = q_place_.segment<kRobotDof>(RobotOffset(r));
      gripping_at_tie.push_back(r);
    }
    std::sort(gripping_at_tie.begin(), gripping_at_tie.end());
    // Candidates: the configuration the derivation found in this scene, and up to
    // TieParams::candidates found here from where the tying robot stands now.
    std::vector<TieCandidate> cands;
    if (auto it = found_ties_.find(tie.id.value()); it != found_ties_.end()) {
      // The placing robots stand where the derivation checked this tie (up to IK rounding).
      for (const FoundTie& f : it->second) {
        if (f.holding != gripping_at_tie) continue;
        const double d = std::max(
            (f.q_scene.segment<kRobotDof>(RobotOffset(0)) - q_scene.segment<kRobotDof>(RobotOffset(0))).cwiseAbs().maxCoeff(),
            (f.q_scene.segment<kRobotDof>(RobotOffset(2)) - q_scene.segment<kRobotDof>(RobotOffset(2))).cwiseAbs().maxCoeff());
        if (d > 1e-6) continue;
        CellQ q_app = f.q_approach;
        q_app.segment<kRobotDof>(RobotOffset(0)) = q_scene.segment<kRobotDof>(RobotOffset(0));
        q_app.segment<kRobotDof>(RobotOffset(2)) = q_scene.segment<kRobotDof>(RobotOffset(2));
        cands.push_back({q_app, f.in_path});
        break;
      }
    }
    if (p_.tie.candidates > static_cast<int>(cands.size())) {
      std::string why_none;
      const int want = p_.tie.candidates - static_cast<int>(cands.size());
      if (!FindTieCandidates(tie, q_scene, gripping_at_tie, &cur_.q, want, cands, &why_none)) {
        if (why_none == "cancelled") return false;
        if (cands.empty()) {
          plan_.failed_tie = tie.id;
          return Fail(PlanStatus::kNoTieConfiguration, why_none, &q_scene);
        }
      }
    }
    if (cands.empty()) {
      CellQ q_app;
      std::vector<Waypoint> in_path;
      if (!SampleTieConfiguration(tie, q_scene, gripping_at_tie, q_app, in_path)) return false;
      cands.push_back({q_app, std::move(in_path)});
    }
    // The tying robot to the approach of this tie (from home, or from the tie after it), the
    // chosen candidate's linear path in left in `in_path`.
    const std::optional<model::TieId> from_tie =
        k + 1 == static_cast<int>(ties.size())
            ? std::nullopt
            : std::optional<model::TieId>(ties[static_cast<std::size_t>(k + 1)].id);
    std::vector<Waypoint> in_path;
    auto to_approach = [&]() {
      const BarScene scene{gripping_now_, false, nullptr};
      auto goal_of = [&](const TieCandidate& c) {
        CellQ goal = cur_.q;
        goal.segment<kRobotDof>(RobotOffset(kTyingRobot)) = c.q_approach.segment<kRobotDof>(RobotOffset(kTyingRobot));
        return goal;
      };
      // Ranked by the time of a straight move from where the tying robot stands (and for the
      // build's first tie also on to its safe place, where the build comes from).
      CellQ q_safe_tying = cur_.q;
      q_safe_tying.segment<kRobotDof>(RobotOffset(kTyingRobot)) = q_place_.segment<kRobotDof>(RobotOffset(kTyingRobot));
      std::vector<std::pair<double, std::size_t>> rank;
      for (std::size_t c = 0; c < cands.size(); ++c) {
        const CellQ g = goal_of(cands[c]);
        double t = TyingMoveEstimate(cur_.q, g);
        if (k == 0) t += TyingMoveEstimate(g, q_safe_tying);
        rank.push_back({t, c});
      }
      std::stable_sort(rank.begin(), rank.end(),
                       [](const auto& x, const auto& y) { return x.first < y.first; });
      // The best ranked one that a direct joint move reaches; else the best through FreeMove
      // (gantry moves, RRT-Connect) and the folded via, then the next ones.
      std::optional<std::vector<Waypoint>> path;
      MotionKind motion = MotionKind::kJoint;
      std::string why;
      std::size_t chosen = rank.front().second;
      const EdgeCheck check = MakeCheck(scene);
      for (const auto& [t, c] : rank) {
        InterpolationResult direct = InterpolateJoint(cell_, cur_, goal_of(cands[c]), p_.interpolation, check);
        if (direct.ok()) {
          path = std::move(direct.waypoints);
          chosen = c;
          break;
        }
      }
      for (std::size_t r = 0; !path && r < rank.size() && r < 3; ++r) {
        chosen = rank[r].second;
        std::string w;
        path = TyingMove(cur_, goal_of(cands[chosen]), scene, &motion, &w);
        if (r == 0) why = w;
        if (w == "cancelled") {
          why = w;
          break;
        }
      }
      const CellQ goal = goal_of(cands[chosen]);
      if (!path) {
        plan_.failed_tie = tie.id;
        return Fail(why == "cancelled" ? PlanStatus::kCancelled : PlanStatus::kNoFreePath,
                    "robot 2 cannot reach the approach of tie #" + std::to_string(tie.id.value()) +
                        ": " + why,
                    &goal);
      }
      in_path = cands[chosen].in_path;
      Add(from_tie ? DeconstructionKind::kUntie : DeconstructionKind::kLeaveHome, motion,
          std::move(*path), scene, kTyingRobot, from_tie, false, true);
      return true;
    };
    const Waypoint at_start = cur_;
    const std::vector<int> gripping_at_start = gripping_now_;
    const std::size_t decon_at_start = decon_.size();
    const bool direct_ok = to_approach();
    if (!direct_ok && (plan_.status == PlanStatus::kCancelled || pending.empty())) return false;
    bool returned = direct_ok;
    for (std::size_t i = 0; direct_ok && i < pending.size(); ++i) {
      if (!ReturnAndRegrasp(pending[i], false)) {
        returned = false;
        break;
      }
    }
    if (!returned) {
      // The released robots could not come back past the tying robot at this tie's approach
      // (rc6 A-23: robot 1's forearm above its grip hits the tying tool). Build order: after
      // this tie the tying robot steps aside to its waiting place, the robot lets go and leaves,
      // and only then the tying robot goes on to the next tie. De-construction: from the next
      // tie to the waiting place, the robots return (the waiting robot keeping between the
      // outer two), then to this tie's approach.
      // Also when the approach itself is out of reach with the released robots at home: next
      // to an end of the cage the tie lies less than a gantry separation from a released
      // robot's home x (rc6 B-3, B-37: "the goal configuration is not valid (it breaks a cell
      // limit)"); once they are back on their grips the gantry order leaves room for it.
      if (plan_.status == PlanStatus::kCancelled || !p_.tie.wait_aside_for_returns) return false;
      const std::string direct = plan_.message;
      const std::optional<model::TieId> direct_tie = plan_.failed_tie;
      plan_.failed_tie.reset();
      decon_.resize(decon_at_start);
      cur_ = at_start;
      gripping_now_ = gripping_at_start;
      const BarScene scene{gripping_now_, false, nullptr};
      MotionKind motion = MotionKind::kJoint;
      std::string why;
      auto aside = TyingMove(cur_, Idle(cur_.q), scene, &motion, &why);
      if (!aside) {
        if (why == "cancelled") return Fail(PlanStatus::kCancelled, why);
        plan_.message = direct + "; nor with robot 2 waiting aside: it cannot get there from tie #" +
                        std::to_string(from_tie ? from_tie->value() : 0) + ": " + why;
        plan_.failed_tie = direct_tie;
        return false;
      }
      Add(DeconstructionKind::kUntie, motion, std::move(*aside), scene, kTyingRobot, from_tie,
          false, true);
      for (int r : pending) {
        if (!ReturnAndRegrasp(r, /*middle_follows=*/true)) {
          if (plan_.status != PlanStatus::kCancelled) {
            plan_.message = direct + "; nor with robot 2 waiting aside: " + plan_.message;
            plan_.failed_tie = direct_tie;
          }
          return false;
        }
      }
      if (!to_approach()) return false;
    }
    pending.clear();
    // The linear path in was checked in the tie's scene; take the other robots' joints exactly
    // as they now are (they differ from q_scene only by IK rounding).
    for (Waypoint& w : in_path) {
      const RobotQ q1 = w.q.segment<kRobotDof>(RobotOffset(kTyingRobot));
      w.q = cur_.q;
      w.q.segment<kRobotDof>(RobotOffset(kTyingRobot)) = q1;
    }
    const BarScene at_tie{gripping_now_, false, &tie};
    // in_path starts at the approach: de-construction goes in and back out.
    std::vector<Waypoint> in = in_path;
    in.front() = cur_;  // the approach, exactly where the free move ended
    Add(DeconstructionKind::kUntie, MotionKind::kLinearTcp, in, at_tie, kTyingRobot, tie.id, true, true);
    std::vector<Waypoint> out(in.rbegin(), in.rend());
    Add(DeconstructionKind::kUntie, MotionKind::kLinearTcp, std::move(out), at_tie, kTyingRobot,
        tie.id, true, true);
    for (const model::Release& r : releases_) {
      if (r.before_tie == tie.id) pending.push_back(r.robot);
    }
  }
  // The tying robot to its safe place for the placement (between the outer robots where they
  // will stand), then the robots released before the first tie come back.
  CellQ q_safe = cur_.q;
  q_safe.segment<kRobotDof>(RobotOffset(kTyingRobot)) =
      q_place_.segment<kRobotDof>(RobotOffset(kTyingRobot));
  if (!ties.empty()) {
    const BarScene scene{gripping_now_, false, nullptr};
    MotionKind motion = MotionKind::kJoint;
    std::string why;
    auto path = TyingMove(cur_, q_safe, scene, &motion, &why);
    if (!path) {
      return Fail(why == "cancelled" ? PlanStatus::kCancelled : PlanStatus::kNoFreePath,
                  "robot 2 cannot go back to its safe place from tie #" +
                      std::to_string(ties.front().id.value()) + ": " + why,
                  &q_safe);
    }
    Add(DeconstructionKind::kUntie, motion, std::move(*path), scene, kTyingRobot, ties.front().id,
        false, true);
  }
  for (int r : pending) {
    if (!ReturnAndRegrasp(r, false)) return false;
  }
  if ((cur_.q - q_place_).cwiseAbs().maxCoeff() > 1e-9) {
    // The middle robot ended elsewhere (no ties and a released robot is impossible); move it.
    const BarScene scene{gripping_now_, false, nullptr};
    MotionKind motion = MotionKind::kJoint;
    std::string why;
    auto path = FreeMove(cur_, q_place_, kTyingRobot, false, scene, &motion, &why);
    if (!path) return Fail(PlanStatus::kNoFreePath, "robot 2 cannot reach its safe place: " + why, &q_place_);
    Add(DeconstructionKind::kLeaveHome, motion, std::move(*path), scene, kTyingRobot,
        std::nullopt, false, true);
  }
  return true;
}

bool Planner::KeepGantryOrder(std::vector<CarryGrip>& grips, const RigidTransform& X_next) {
  const double sep = cell_.description().min_gantry_x_separation_m;
  const double need = 2.0 * sep + 1e-6;
  Eigen::Vector3d& g0 = grips[0].gantry_goal;
  Eigen::Vector3d& g2 = grips[1].gantry_goal;
  if (g2.x() - g0.x() >= need) return true;
  for (int r : {2, 0}) {
    const Eigen::Vector3d wc = WristCenterFor(cell_, r, X_next * X_BarGrip_[r]);
    const double reach = cell_.opw_arm(r).params.reach_m();
    const auto& lx = cell_.joint_limits()[static_cast<std::size_t>(RobotOffset(r))];
    double lo = std::max(lx.lower, wc.x() - reach), hi = std::min(lx.upper, wc.x() + reach);
    if (r == 2) lo = std::max(lo, g0.x() + need);
    if (r == 0) hi = std::min(hi, g2.x() - need);
    if (lo > hi) continue;
    (r == 2 ? g2 : g0).x() = rng_.Uniform(lo, hi);
    return true;
  }
  return false;
}

Eigen::Vector3d Planner::ComfortableGantry(int r, const Eigen::Vector3d& g_now,
                                           const RigidTransform& X_grip_now,
                                           const RigidTransform& X_grip_next,
                                           const Eigen::Vector3d& g_follow) const {
  const kinematics::OpwParameters& opw = cell_.opw_arm(r).params;
  const Eigen::Vector3d z_base = cell_.X_CellBase(r, Eigen::Vector3d::Zero()).rotation().col(2);
  auto shoulder_at = [&](const Eigen::Vector3d& g) -> Eigen::Vector3d {
    return cell_.X_CellBase(r, g).translation() + opw.c1 * z_base;
  };
  const Eigen::Vector3d wc_now = WristCenterFor(cell_, r, X_grip_now);
  const Eigen::Vector3d wc_next = WristCenterFor(cell_, r, X_grip_next);
  // The side the arm reaches from now (robot 1 from -x, robot 3 from +x when it stands above).
  Eigen::Vector2d side = (shoulder_at(g_now) - wc_now).head<2>();
  if (side.norm() < 0.05) side = Eigen::Vector2d(r == 0 ? -1.0 : 1.0, 0.0);
  side.normalize();
  const double d = p_.transport.comfortable_reach * opw.reach_m();
  const double v = shoulder_at(g_follow).z() - wc_next.z();
  const double h = std::sqrt(std::max(0.0, d * d - v * v));
  Eigen::Vector3d shoulder = wc_next;
  shoulder.head<2>() += h * side;
  shoulder.z() += v;
  Eigen::Vector3d g = cell_.GantryForBaseOrigin(r, shoulder - opw.c1 * z_base);
  for (int i = 0; i < 3; ++i) {
    const auto& l = cell_.joint_limits()[static_cast<std::size_t>(RobotOffset(r) + i)];
    g[i] = std::clamp(g[i], l.lower, l.upper);
  }
  return g;
}

bool Planner::PlanTransport() {
  // §5.4: depth-first search along the rebar path with mode-3 interpolation between waypoints,
  // a fixed number of gantry samples per waypoint, backtracking.
  // Candidates at each waypoint: 0 follows the grips, 1 the arms at a comfortable reach, then
  // random samples. (The comfortable reach for straight bars only: measured on rc4's mats;
  // rc4's U-bar C-11 lost its transport with it.)
  const int reach_candidate =
      p_.transport.comfortable_reach > 0.0 && rebar_->shape == model::ShapeKind::kStraight ? 1 : -1;
  const int num_candidates = p_.transport.samples_per_waypoint + (reach_candidate > 0 ? 1 : 0);
  const std::vector<RigidTransform>& X = rebar_path_.X_CellBar;  // replaced for a hung U-bar
  int K = static_cast<int>(X.size()) - 1;
  const BarScene carry{{0, 2}, true, nullptr};
  const EdgeCheck check = MakeCheck(carry);
  const StepAdjust adjust = MiddleFollows();
  const Waypoint start = cur_;
  std::vector<Waypoint> path{cur_};
  std::vector<std::size_t> node_at(static_cast<std::size_t>(K) + 1, 0);
  std::int64_t expansions = 0;
  std::int64_t checks_at_start = stats_.collision_checks;
  int deepest = 0;
  bool budget = false;
  std::string last_why;
  // The guided pass (below): the gantry positions above the fixture it steers to, and the
  // waypoint they belong to (-1: no guide).
  int guide_k = -1;
  Eigen::Vector3d guide_g[kNumRobots];

  // Recursive search; depth = number of rebar waypoints.
  std::function<bool(int)> dfs = [&](int k) -> bool {
    if (k == K) {
      // The grippers must be able to let go in the fixture from this configuration; if not,
      // backtrack to other gantry samples for the last waypoints.
      std::string why;
      if (LetGo(path.back(), &why)) return true;
      last_why = "the grippers cannot leave the bar in the fixture: " + why;
      return false;
    }
    if (stop_.stop_requested()) return false;
    if (++expansions > p_.transport.max_expansions ||
        stats_.collision_checks - checks_at_start > p_.transport.max_collision_checks) {
      budget = true;
      return false;
    }
    deepest = std::max(deepest, k);
    const Waypoint w = path.back();
    const RigidTransform& X_next = X[static_cast<std::size_t>(k) + 1];
    // In the guided pass, between the end of the extraction and the waypoint above the
    // fixture, candidate -1 moves the gantries on a straight line towards the guide.
    const bool guided = guide_k > k && k >= rebar_path_.extraction_end;
    for (int c = guided ? -1 : 0; c <= num_candidates; ++c) {
      std::vector<CarryGrip> grips;
      bool sampled = true;
      for (int r : kPlacingRobots) {
        const int o = RobotOffset(r);
        const RigidTransform X_grip_now = w.X_CellBar * X_BarGrip_[r];
        const RigidTransform X_grip_next = X_next * X_BarGrip_[r];
        Eigen::Vector3d g;
        if (c < 0) {
          const Eigen::Vector3d g_now = w.q.segment<3>(o);
          g = g_now + (guide_g[r] - g_now) / static_cast<double>(guide_k - k);
        } else if (c == 0 || c == reach_candidate) {
          // First candidate: the gantry follows the grip's translation (arm unchanged for a
          // pure translation of the bar).
          g = w.q.segment<3>(o) + (X_grip_next.translation() - X_grip_now.translation());
          for (int i = 0; i < 3; ++i) {
            const auto& l = cell_.joint_limits()[static_cast<std::size_t>(o + i)];
            g[i] = std::clamp(g[i], l.lower, l.upper);  // at a limit the arm takes over
          }
          if (c == reach_candidate) g = ComfortableGantry(r, w.q.segment<3>(o), X_grip_now, X_grip_next, g);
        } else {
          ++stats_.samples;
          const Eigen::Vector3d wc = WristCenterFor(cell_, r, X_grip_next);
          const Eigen::Vector3d base = cell_.X_CellBase(r, w.q.segment<3>(o)).translation();
          const double phi0 = std::atan2(base.y() - wc.y(), base.x() - wc.x());
          const auto s = SampleGantry(cell_, r, X_grip_next, phi0, p_.beta_alpha, p_.beta_beta, rng_);
          if (!s) {
            sampled = false;
            break;
          }
          g = *s;
        }
        grips.push_back({r, X_BarGrip_[r], g});
      }
      if (!sampled) continue;
      if (c > 0 && !KeepGantryOrder(grips, X_next)) continue;
      InterpolationResult res =
          InterpolateBarCarry(cell_, w, X_next, grips, lever_, p_.interpolation, check, adjust);
      stats_.ik_calls += res.ik_calls;
      if (!res.ok()) {
        last_why = std::string(ToString(res.failure)) + " at step " +
                   std::to_string(res.failed_step) + " (" + res.detail + ")";
        continue;
      }
      const std::size_t size = path.size();
      path.insert(path.end(), res.waypoints.begin() + 1, res.waypoints.end());
      node_at[static_cast<std::size_t>(k) + 1] = path.size() - 1;
      if (dfs(k + 1)) return true;
      path.resize(size);
      ++stats_.dfs_backtracks;
      if (budget || stop_.stop_requested()) return false;
    }
    return false;
  };
  bool found = dfs(0);
  // The guided searches (docs/decisions.md, "Guided transport"). The search above steers by the
  // grips it follows; near the fixture it finds the arms folded into themselves or reaching back
  // over the cage. Find a valid pair of arms for the bar above the fixture, with room below to
  // lower it in, and search again with the gantries steered there: a straight bar lying in the
  // fixture as before, a U-bar hung by its web (legs down, gripped like a straight bar; lying
  // flat it is gripped from the side). Only after the first search failed: every bar that
  // planned before plans the same. The failure reported is the first search's, with a note.
  const int first_deepest = deepest;
  const bool first_budget = budget;
  const std::string first_why = last_why;
  std::string guided_note;
  auto guided_search = [&](const char* what) {
    int ka = K;
    while (ka > 0 && rebar_path_.phase[static_cast<std::size_t>(ka)] == RebarPhase::kLower) --ka;
    if (!FindTransportGuide(X[static_cast<std::size_t>(ka)], X[static_cast<std::size_t>(K)], start,
                            guide_g)) {
      guided_note += std::string("; no pair of arms holds the bar ") + what + " above the fixture within " +
                     std::to_string(p_.transport.guide_samples) + " gantry draws (no guided search)";
      return false;
    }
    guided_note += std::string("; the search guided to arms found above the fixture ") + what +
                   " found no path either";
    guide_k = ka;
    path.assign(1, start);
    node_at.assign(static_cast<std::size_t>(K) + 1, 0);
    expansions = 0;
    checks_at_start = stats_.collision_checks;
    budget = false;
    return dfs(0);
  };
  // The guide steers only after the extraction: a search that failed in it is not repeated.
  const bool guides = p_.transport.guide_samples > 0 && first_deepest + 1 > rebar_path_.extraction_end;
  const bool u_bar = rebar_->shape == model::ShapeKind::kU;
  if (!found && guides && !u_bar && !stop_.stop_requested()) found = guided_search("as it lies");
  if (!found && guides && u_bar && !stop_.stop_requested()) {
    const RigidTransform X_hung = HangingFixturePose(cell_.description().fixture.X_CellFixture, X_placed_,
                                                     points_Bar_, GripPoints_Bar());
    RebarPath hung = PlanRebarPathTo(X_hung);
    if (hung.status == PlanStatus::kSuccess) {
      RebarPath flat = std::move(rebar_path_);
      const RigidTransform X_flat = X_fixture_;
      rebar_path_ = std::move(hung);
      X_fixture_ = X_hung;
      K = static_cast<int>(X.size()) - 1;
      found = guided_search("hung by its web");
      if (found) {
        stats_.rebar_waypoints = static_cast<std::int64_t>(rebar_path_.X_CellBar.size());
      } else {
        rebar_path_ = std::move(flat);
        X_fixture_ = X_flat;
        K = static_cast<int>(X.size()) - 1;
      }
    } else {
      guided_note += "; hung by its web in the fixture, the bar has no rebar path: " + hung.message;
    }
  }
  if (!found) {
    if (Cancelled()) return false;
    deepest = first_deepest;
    budget = first_budget;
    last_why = first_why;
    plan_.failed_waypoint = deepest + 1;
    std::ostringstream m;
    m << "no path for the carried bar past rebar waypoint " << deepest + 1 << " of " << K << " ("
      << ToString(rebar_path_.phase[static_cast<std::size_t>(deepest) + 1]) << ")"
      << (budget ? " within the search budget" : "") << "; last failure: " << last_why << guided_note;
    return Fail(budget ? PlanStatus::kBudgetExhausted : PlanStatus::kNoTransportPath, m.str(),
                &path.back().q);
  }
  const std::size_t split = node_at[static_cast<std::size_t>(rebar_path_.extraction_end)];
  std::vector<Waypoint> extract(path.begin(), path.begin() + static_cast<std::ptrdiff_t>(split) + 1);
  std::vector<Waypoint> carry_rest(path.begin() + static_cast<std::ptrdiff_t>(split), path.end());
  Add(DeconstructionKind::kExtract, MotionKind::kBarCarry, std::move(extract), carry, std::nullopt,
      std::nullopt, false, false);
  Add(DeconstructionKind::kCarryToFixture, MotionKind::kBarCarry, std::move(carry_rest), carry,
      std::nullopt, std::nullopt, false, false);
  cur_ = path.back();
  return true;
}

bool Planner::FindTransportGuide(const RigidTransform& X_above, const RigidTransform& X_fixture,
                                 const Waypoint& from, Eigen::Vector3d* g) {
  const BarScene carry{{0, 2}, true, nullptr};
  const double drop = X_above.translation().z() - X_fixture.translation().z();
  for (int t = 0; t < p_.transport.guide_samples; ++t) {
    if (stop_.stop_requested()) return false;
    CellQ q_above = from.q, q_fix = from.q;
    bool ok = true;
    Eigen::Vector3d gs[kNumRobots];
    for (int r : kPlacingRobots) {
      ++stats_.samples;
      const RigidTransform X_tcp = X_above * X_BarGrip_[r];
      const auto s = SampleGantry(cell_, r, X_tcp, std::nullopt, p_.beta_alpha, p_.beta_beta, rng_);
      if (!s) { ok = false; break; }
      gs[r] = *s;
    }
    if (!ok) continue;
    std::vector<CarryGrip> pair{{0, X_BarGrip_[0], gs[0]}, {2, X_BarGrip_[2], gs[2]}};
    if (!KeepGantryOrder(pair, X_above)) continue;
    gs[0] = pair[0].gantry_goal;
    gs[2] = pair[1].gantry_goal;
    for (int r : kPlacingRobots) {
      const int o = RobotOffset(r);
      ++stats_.ik_calls;
      const auto arm = SolveArmIk(cell_, r, gs[r], X_above * X_BarGrip_[r], from.q.segment<6>(o + 3));
      if (!arm) { ok = false; break; }
      Eigen::Vector3d g_low = gs[r] - Eigen::Vector3d(0, 0, drop);
      const auto& lz = cell_.joint_limits()[static_cast<std::size_t>(o + 2)];
      g_low.z() = std::max(g_low.z(), lz.lower);
      ++stats_.ik_calls;
      const auto arm_low = SolveArmIk(cell_, r, g_low, X_fixture * X_BarGrip_[r], *arm);
      if (!arm_low) { ok = false; break; }
      q_above.segment<3>(o) = gs[r];
      q_above.segment<6>(o + 3) = *arm;
      q_fix.segment<3>(o) = g_low;
      q_fix.segment<6>(o + 3) = *arm_low;
    }
    if (!ok) continue;
    q_above = Idle(q_above);
    q_fix = Idle(q_fix);
    if (!StateValid(q_above, carry, X_above) || !StateValid(q_fix, carry, X_fixture)) continue;
    for (int r : kPlacingRobots) g[r] = gs[r];
    return true;
  }
  return false;
}

bool Planner::LetGo(const Waypoint& at, std::string* why) {
  const BarScene both{{0, 2}, false, nullptr};
  std::vector<LinearTcpTarget> targets;
  for (int r : kPlacingRobots) {
    targets.push_back({r, at.q.segment<3>(RobotOffset(r)),
                       X_fixture_ * X_BarGrip_[r] * TransZ(-p_.transport.grasp_approach_m)});
  }
  InterpolationResult lin = InterpolateLinearTcp(cell_, at, targets, p_.interpolation,
                                                 MakeCheck(both), MiddleFollows());
  stats_.ik_calls += lin.ik_calls;
  if (!lin.ok()) {
    let_go_.clear();
    *why = std::string(ToString(lin.failure)) + " (" + lin.detail + ")";
    return false;
  }
  let_go_ = std::move(lin.waypoints);
  return true;
}

bool Planner::PlanFixtureAndHome() {
  // Let go at the fixture: both grippers back along -tool z.
  const BarScene both{{0, 2}, false, nullptr};
  std::string why;
  // The search ended with a successful LetGo from its last state (cur_).
  if (let_go_.empty() && !LetGo(cur_, &why)) {
    return Fail(PlanStatus::kNoTransportPath,
                "the grippers cannot leave the bar in the fixture: " + why, &cur_.q);
  }
  Add(DeconstructionKind::kLetGoAtFixture, MotionKind::kLinearTcp, std::move(let_go_), both,
      std::nullopt, std::nullopt, false, false);
  // Home: both placing robots together when the joint-space move is free, else one by one.
  const BarScene none{{}, false, nullptr};
  const CellQ home = cell_.home();
  InterpolationResult direct = InterpolateJoint(cell_, cur_, home, p_.interpolation,
                                                MakeCheck(none), MiddleFollows());
  if (direct.ok()) {
    Add(DeconstructionKind::kGoHome, MotionKind::kJoint, std::move(direct.waypoints), none,
        std::nullopt, std::nullopt, false, false);
    return TyingRobotHome();
  }
  for (int r : kPlacingRobots) {
    CellQ goal = cur_.q;
    goal.segment<kRobotDof>(RobotOffset(r)) = home.segment<kRobotDof>(RobotOffset(r));
    goal = Idle(goal);
    MotionKind motion = MotionKind::kJoint;
    std::string why;
    auto path = FreeMove(cur_, goal, r, true, none, &motion, &why);
    if (!path) {
      return Fail(why == "cancelled" ? PlanStatus::kCancelled : PlanStatus::kNoFreePath,
                  "robot " + std::to_string(r + 1) + " cannot go home from the fixture: " + why,
                  &cur_.q);
    }
    Add(DeconstructionKind::kGoHome, motion, std::move(*path), none, r, std::nullopt, false, false);
  }
  return TyingRobotHome();
}

bool Planner::TyingRobotHome() {
  const BarScene none{{}, false, nullptr};
  if ((cur_.q - cell_.home()).cwiseAbs().maxCoeff() == 0.0) return true;
  MotionKind motion = MotionKind::kJoint;
  std::string why;
  auto path = FreeMove(cur_, cell_.home(), kTyingRobot, false, none, &motion, &why);
  if (!path) {
    return Fail(why == "cancelled" ? PlanStatus::kCancelled : PlanStatus::kNoFreePath,
                "robot 2 cannot go home: " + why, &cur_.q);
  }
  Add(DeconstructionKind::kGoHome, motion, std::move(*path), none, kTyingRobot, std::nullopt,
      false, false);
  return true;
}

void Planner::Run() {
  if (!Setup()) return;
  if (!PlanPlaceConfiguration()) return;
  // U-bars (docs/decisions.md, "U-bars (2026-12-14, morning)"): the place pair of the largest
  // spread can stand a placing robot's base and upper arm over the U's top leg, where the tying
  // robot must come down to its ties. When the tie phase fails with it, the place configuration
  // is sampled again with every placing robot's gantry at least
  // PlaceParams::u_bar_tie_clearance_m (horizontally) from each tie, and its valid pairs are
  // tried in turn. The first try is the same as for every other bar, so a bar that planned with
  // it plans the same.
  if (!PlanTiePhase()) {
    if (plan_.status == PlanStatus::kCancelled || rebar_->shape != model::ShapeKind::kU ||
        p_.place.u_bar_tie_clearance_m <= 0.0 || ties_.empty()) {
      return;
    }
    const std::string first = plan_.message;
    avoid_ties_ = true;
    place_pairs_.clear();
    plan_.status = PlanStatus::kInvalidTask;
    plan_.message.clear();
    if (!PlanPlaceConfiguration()) {
      if (plan_.status != PlanStatus::kCancelled) {
        plan_.message = first + "; with the placing robots away from the ties: " + plan_.message;
      }
      return;
    }
    for (std::size_t k = 0;; ++k) {
      q_place_ = place_pairs_[k];
      decon_.clear();
      gripping_now_.clear();
      let_go_.clear();
      found_ties_.clear();
      ties_ = task_.ties;
      releases_ = task_.releases;
      plan_.status = PlanStatus::kInvalidTask;
      plan_.message.clear();
      plan_.failed_tie.reset();
      if (PlanTiePhase()) break;
      if (plan_.status == PlanStatus::kCancelled) return;
      if (k + 1 >= place_pairs_.size()) {
        plan_.message = first + "; with the placing robots away from the ties (" +
                        std::to_string(k + 1) + " place pairs): " + plan_.message;
        return;
      }
    }
  }
  if (!PlanTransport()) return;
  if (!PlanFixtureAndHome()) return;
  plan_.segments = ReverseIntoBuildOrder(std::move(decon_));
  plan_.status = PlanStatus::kSuccess;
  plan_.message = "planned";
}

}  // namespace

namespace {
BarPlan PlanBarImpl(const CellModel& cell, const collision::CollisionWorld& world,
                    collision::QueryContext& context, const model::Cage& cage, const BarTask& task,
                    const PlannerParams& params, geometry::RandomGenerator& rng,
                    const StopToken& stop, std::uint64_t seed) {
  const auto t0 = std::chrono::steady_clock::now();
  BarPlan plan;
  plan.bar = task.bar;
  plan.seed = seed;
  Planner planner(cell, world, context, cage, task, params, rng, stop, plan);
  planner.Run();
  plan.stats.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return plan;
}
}  // namespace

BarPlan PlanBar(const CellModel& cell, const collision::CollisionWorld& world,
                collision::QueryContext& context, const model::Cage& cage, const BarTask& task,
                const PlannerParams& params, geometry::RandomGenerator& rng,
                const StopToken& stop) {
  return PlanBarImpl(cell, world, context, cage, task, params, rng, stop, rng.key());
}

BarPlan PlanBarWithSeed(const CellModel& cell, const collision::CollisionWorld& world,
                        collision::QueryContext& context, const model::Cage& cage,
                        const BarTask& task, const PlannerParams& params, std::uint64_t seed,
                        const StopToken& stop) {
  geometry::RandomGenerator rng =
      geometry::RandomGenerator(seed).Fork(static_cast<std::uint64_t>(task.bar.value()));
  return PlanBarImpl(cell, world, context, cage, task, params, rng, stop, seed);
}

}  // namespace rebarcell::planning
