#include "core/planning/verifier.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>

#include "core/planning/bar_task.h"

namespace rebarcell::planning {

namespace col = rebarcell::collision;
using geometry::RigidTransform;

std::string_view ToString(ViolationKind kind) {
  switch (kind) {
    case ViolationKind::kMalformed: return "malformed";
    case ViolationKind::kCollision: return "collision";
    case ViolationKind::kJointLimit: return "joint_limit";
    case ViolationKind::kJointJump: return "joint_jump";
    case ViolationKind::kDiscontinuity: return "discontinuity";
    case ViolationKind::kGripOffset: return "grip_offset";
    case ViolationKind::kBarTarget: return "bar_target";
    case ViolationKind::kTieMissed: return "tie_missed";
    case ViolationKind::kTieOffset: return "tie_offset";
    case ViolationKind::kNotHome: return "not_home";
  }
  return "?";
}

namespace {

constexpr int kTyingRobot = 1;

bool SamePose(const RigidTransform& a, const RigidTransform& b) {
  return a.TranslationDistanceTo(b) <= 1e-12 && a.RotationAngleTo(b) <= 1e-12;
}

std::string Fmt(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

class Checker {
 public:
  Checker(const kinematics::CellModel& cell, const col::CollisionWorld& world,
          col::QueryContext& ctx, const model::Cage& cage, const BarPlan& plan,
          const VerifierParams& p, Verdict& out)
      : cell_(cell), world_(world), ctx_(ctx), cage_(cage), plan_(plan), p_(p), out_(out) {}

  void Run();

 private:
  void Add(ViolationKind kind, int seg, int step, std::string message, std::string bodies = {}) {
    out_.violations.push_back({kind, seg, step, std::move(bodies), std::move(message)});
  }
  bool ReadCage();
  void CheckWaypoint(int si, int wi);
  void CheckEdge(int si, int wi);
  col::StateQuery QueryFor(const Segment& s, const Waypoint& a, const Waypoint& b, bool* ok) const;

  const kinematics::CellModel& cell_;
  const col::CollisionWorld& world_;
  col::QueryContext& ctx_;
  const model::Cage& cage_;
  const BarPlan& plan_;
  const VerifierParams& p_;
  Verdict& out_;

  int bar_index_ = -1;
  col::BarMask present_;
  col::BarMask supports_;  // the supports standing (size 0: all)
  std::map<int, RigidTransform> X_BarGrip_;     // by robot
  std::vector<model::TiePoint> ties_;           // the bar's tie order
  std::map<std::int64_t, int> tie_first_made_;  // tie id -> global waypoint counter
  // Release sets as bit masks (1: robot 1 has let go of the bar, 2: robot 3 has): what the
  // instructions give each tie (tie order index), and what the plan had when it made the tie.
  std::vector<int> instructed_released_;
  std::map<std::int64_t, int> released_when_made_;
  std::map<std::int64_t, double> tie_best_m_;
  int counter_ = 0;
  bool bar_static_ = false;  // of the segment being checked
};

bool Checker::ReadCage() {
  bar_index_ = world_.bar_index(plan_.bar);
  if (bar_index_ < 0 || cage_.FindBar(plan_.bar) == nullptr) {
    Add(ViolationKind::kMalformed, -1, -1, "bar #" + std::to_string(plan_.bar.value()) +
                                               " is not in the cage or its collision world");
    return false;
  }
  if (!cage_.supplementary) {
    Add(ViolationKind::kMalformed, -1, -1, "the cage has no supplementary data to verify against");
    return false;
  }
  const model::SupplementaryData& s = *cage_.supplementary;
  present_ = world_.NoBars();
  const auto it = std::find(s.installation_order.begin(), s.installation_order.end(), plan_.bar);
  if (it == s.installation_order.end()) {
    Add(ViolationKind::kMalformed, -1, -1, "the bar is not in the installation order");
    return false;
  }
  for (auto b = s.installation_order.begin(); b != it; ++b) {
    const int i = world_.bar_index(*b);
    if (i >= 0) present_.set(i, true);
  }
  // The supports standing when the bar is installed (the same rule the tasks use).
  const std::vector<bool> standing =
      SupportsStanding(cage_, static_cast<int>(it - s.installation_order.begin()));
  if (static_cast<int>(standing.size()) == world_.num_supports()) {
    supports_ = col::BarMask(world_.num_supports(), false);
    for (int i = 0; i < world_.num_supports(); ++i) supports_.set(i, standing[static_cast<std::size_t>(i)]);
  }
  for (const model::GripPoint& g : s.grips) {
    if (g.bar == plan_.bar) X_BarGrip_[g.robot] = g.X_RebarGrip;
  }
  for (const auto& ti : s.tie_instructions) {
    if (ti.bar != plan_.bar) continue;
    int released = 0;
    for (model::TieId id : ti.tie_order) {
      for (const model::Release& r : ti.releases) {
        if (r.before_tie == id) released |= r.robot == 0 ? 1 : 2;
      }
      for (const model::TiePoint& t : s.ties) {
        if (t.id == id) {
          ties_.push_back(t);
          instructed_released_.push_back(released);
        }
      }
    }
  }
  return true;
}

col::StateQuery Checker::QueryFor(const Segment& s, const Waypoint& a, const Waypoint& b,
                                  bool* ok) const {
  col::StateQuery q;
  q.present = present_;
  q.supports_present = supports_;
  *ok = true;
  std::vector<int> gripping(s.gripping.begin(), s.gripping.end());
  if (SamePose(a.X_CellBar, b.X_CellBar)) {
    q.held = col::HeldBar::InCell(plan_.bar, a.X_CellBar, gripping);
  } else if (!gripping.empty()) {
    // The bar moves rigidly with its first gripping robot's TCP (from the kinematics).
    const int carrier = gripping.front();
    const RigidTransform X_TcpRebar = cell_.X_CellTcp(a.q, carrier).inverse() * a.X_CellBar;
    q.held = col::HeldBar::AtTcp(plan_.bar, carrier, X_TcpRebar, gripping);
  } else {
    *ok = false;
    q.held = col::HeldBar::InCell(plan_.bar, b.X_CellBar, gripping);
  }
  if (s.tie_contact && s.tie) {
    for (const model::TiePoint& t : ties_) {
      if (t.id == *s.tie) q.tie = col::ActiveTie{t.bar_a, t.bar_b, kTyingRobot};
    }
  }
  return q;
}

void Checker::CheckWaypoint(int si, int wi) {
  const Segment& s = plan_.segments[static_cast<std::size_t>(si)];
  const Waypoint& w = s.waypoints[static_cast<std::size_t>(wi)];
  for (const auto& v : cell_.CheckState(w.q)) Add(ViolationKind::kJointLimit, si, wi, v.message);

  const bool bar_static = bar_static_;
  for (int r : s.gripping) {
    const auto g = X_BarGrip_.find(r);
    if (g == X_BarGrip_.end()) {
      if (wi == 0) Add(ViolationKind::kMalformed, si, -1,
                       "robot " + std::to_string(r + 1) + " is said to grip, but the cage has no grip for it");
      continue;
    }
    const RigidTransform X_GripTcp = (w.X_CellBar * g->second).inverse() * cell_.X_CellTcp(w.q, r);
    const bool moves = (s.waypoints.front().q.segment<kRobotDof>(RobotOffset(r)) -
                        s.waypoints.back().q.segment<kRobotDof>(RobotOffset(r)))
                           .cwiseAbs()
                           .maxCoeff() > 1e-12;
    const Eigen::Vector3d p = X_GripTcp.translation();
    const double angle = geometry::RotationAngle(Eigen::Matrix3d::Identity(), X_GripTcp.rotation());
    bool off = angle > p_.grip_tolerance_rad;
    if (bar_static && moves) {
      // Moving onto or off its grip: on the grip's tool axis, backed off along -z.
      off = off || p.head<2>().norm() > p_.grip_tolerance_m || p.z() > p_.grip_tolerance_m ||
            p.z() < -p_.max_tool_backoff_m - p_.grip_tolerance_m;
    } else {
      off = off || p.norm() > p_.grip_tolerance_m;
    }
    if (off) {
      Add(ViolationKind::kGripOffset, si, wi,
          "robot " + std::to_string(r + 1) + " TCP is " + Fmt(p.norm() * 1e3) + " mm, " +
              Fmt(angle * 180 / M_PI) + " deg from its grip frame");
    }
  }
  if (!bar_static && s.gripping.empty() && wi == 0) {
    Add(ViolationKind::kMalformed, si, -1, "the bar moves but no robot grips it");
  }
  // The tie being made: the tying TCP on the tie's axis, and how close it gets.
  if (s.tie) {
    const model::TiePoint* tie = nullptr;
    for (const model::TiePoint& t : ties_) {
      if (t.id == *s.tie) tie = &t;
    }
    if (tie == nullptr) {
      if (wi == 0) Add(ViolationKind::kMalformed, si, -1,
                       "segment names tie #" + std::to_string(s.tie->value()) + ", not in the bar's tie order");
    } else {
      const RigidTransform X_CellTie = world_.X_CellCage() * tie->X_CageTie;
      const RigidTransform X_TieTcp = X_CellTie.inverse() * cell_.X_CellTcp(w.q, kTyingRobot);
      const Eigen::Vector3d p = X_TieTcp.translation();
      const double axis = std::acos(std::clamp(X_TieTcp.rotation()(2, 2), -1.0, 1.0));
      if (s.tie_contact) {
        if (p.head<2>().norm() > p_.tie_tolerance_m || axis > p_.tie_axis_tolerance_rad ||
            p.z() > p_.tie_tolerance_m) {
          Add(ViolationKind::kTieOffset, si, wi,
              "tying TCP " + Fmt(p.head<2>().norm() * 1e3) + " mm off the axis of tie #" +
                  std::to_string(tie->id.value()) + ", tool axis " + Fmt(axis * 180 / M_PI) + " deg off");
        }
      }
      if (p.norm() <= p_.tie_tolerance_m && axis <= p_.tie_axis_tolerance_rad) {
        if (tie_first_made_.emplace(tie->id.value(), counter_).second) {
          int released = 0;
          for (int r : {0, 2}) {  // the placing robots
            if (std::find(s.gripping.begin(), s.gripping.end(), r) == s.gripping.end()) released |= r == 0 ? 1 : 2;
          }
          released_when_made_[tie->id.value()] = released;
        }
      }
      auto& best = tie_best_m_.try_emplace(tie->id.value(), 1e9).first->second;
      best = std::min(best, p.norm());
    }
  }
  ++counter_;
}

void Checker::CheckEdge(int si, int wi) {
  const Segment& s = plan_.segments[static_cast<std::size_t>(si)];
  const Waypoint& a = s.waypoints[static_cast<std::size_t>(wi - 1)];
  const Waypoint& b = s.waypoints[static_cast<std::size_t>(wi)];
  const Eigen::Matrix<double, kCellDof, 1> d = (b.q - a.q).cwiseAbs();
  for (int r = 0; r < kNumRobots; ++r) {
    const int o = RobotOffset(r);
    const double gj = d.segment<3>(o).maxCoeff();
    const double aj = d.segment<6>(o + 3).maxCoeff();
    if (gj > p_.max_gantry_jump_m || aj > p_.max_joint_jump_rad) {
      Add(ViolationKind::kJointJump, si, wi,
          "robot " + std::to_string(r + 1) + " jumps " + Fmt(gj) + " m / " + Fmt(aj) + " rad");
    }
  }
  bool ok = true;
  const col::StateQuery q = QueryFor(s, a, b, &ok);
  if (!ok) return;  // reported as malformed
  const col::MotionCheck mc = col::CheckMotion(world_, ctx_, Eigen::VectorXd(a.q),
                                               Eigen::VectorXd(b.q), q, p_.motion);
  ++out_.edges_checked;
  out_.states_checked += mc.num_steps + 1;
  if (!mc.valid) {
    const col::CollisionReport all = col::CheckState(world_, ctx_, mc.q_first_invalid, q,
                                                     col::ReportMode::kAllCollisions);
    std::string bodies;
    for (const col::CollisionPair& c : all.collisions) {
      if (!bodies.empty()) bodies += "; ";
      bodies += c.description;
    }
    Add(ViolationKind::kCollision, si, wi,
        "collision at t = " + Fmt(mc.t_first_invalid) + " of the motion into this waypoint: " +
            mc.report.Describe(),
        bodies);
  }
  // The carried bar must be where its carrier's TCP puts it at the end of the edge.
  if (q.held && q.held->carrier_robot >= 0) {
    const RigidTransform X = cell_.X_CellTcp(b.q, q.held->carrier_robot) * q.held->X_TcpRebar;
    if (X.TranslationDistanceTo(b.X_CellBar) > p_.grip_tolerance_m ||
        X.RotationAngleTo(b.X_CellBar) > p_.grip_tolerance_rad) {
      Add(ViolationKind::kGripOffset, si, wi,
          "the bar slips in robot " + std::to_string(q.held->carrier_robot + 1) + "'s grip by " +
              Fmt(X.TranslationDistanceTo(b.X_CellBar) * 1e3) + " mm");
    }
  }
}

void Checker::Run() {
  if (!plan_.ok()) {
    Add(ViolationKind::kMalformed, -1, -1,
        std::string("the plan is not a success: ") + std::string(ToString(plan_.status)));
    return;
  }
  if (!ReadCage()) return;
  if (plan_.segments.empty() || plan_.segments.front().waypoints.empty()) {
    Add(ViolationKind::kMalformed, -1, -1, "the plan has no waypoints");
    return;
  }
  const CellQ home = cell_.home();
  const Waypoint* prev = nullptr;
  for (int si = 0; si < static_cast<int>(plan_.segments.size()); ++si) {
    const Segment& s = plan_.segments[static_cast<std::size_t>(si)];
    if (s.waypoints.empty()) {
      Add(ViolationKind::kMalformed, si, -1, "segment without waypoints");
      continue;
    }
    if (prev != nullptr) {
      const Waypoint& f = s.waypoints.front();
      const double dq = (f.q - prev->q).cwiseAbs().maxCoeff();
      if (dq > 1e-9 || !prev->X_CellBar.IsNearlyEqualTo(f.X_CellBar, 1e-9, 1e-9)) {
        Add(ViolationKind::kDiscontinuity, si, 0,
            "starts " + Fmt(dq) + " (m or rad) away from where segment " + std::to_string(si - 1) + " ended");
      }
    } else {
      // The very first state: check it alone.
      bool ok = true;
      const col::StateQuery q = QueryFor(s, s.waypoints[0], s.waypoints[0], &ok);
      const col::CollisionReport rep = col::CheckState(world_, ctx_, Eigen::VectorXd(s.waypoints[0].q), q,
                                                       col::ReportMode::kAllCollisions);
      ++out_.states_checked;
      if (!rep.valid) Add(ViolationKind::kCollision, si, 0, rep.Describe());
    }
    bar_static_ = std::all_of(s.waypoints.begin(), s.waypoints.end(), [&](const Waypoint& x) {
      return SamePose(x.X_CellBar, s.waypoints.front().X_CellBar);
    });
    for (int wi = 0; wi < static_cast<int>(s.waypoints.size()); ++wi) {
      CheckWaypoint(si, wi);
      if (wi > 0) CheckEdge(si, wi);
    }
    prev = &s.waypoints.back();
  }
  const Waypoint& first = plan_.segments.front().waypoints.front();
  const Waypoint& last = plan_.segments.back().waypoints.back();
  if ((first.q - home).cwiseAbs().maxCoeff() > p_.home_tolerance) {
    Add(ViolationKind::kNotHome, 0, 0, "the robots do not start at home");
  }
  if ((last.q - home).cwiseAbs().maxCoeff() > p_.home_tolerance) {
    Add(ViolationKind::kNotHome, static_cast<int>(plan_.segments.size()) - 1, -1,
        "the robots do not end at home");
  }
  const RigidTransform& target = world_.X_CellRebar(bar_index_);
  if (last.X_CellBar.TranslationDistanceTo(target) > p_.bar_target_tolerance_m ||
      last.X_CellBar.RotationAngleTo(target) > p_.bar_target_tolerance_rad) {
    Add(ViolationKind::kBarTarget, static_cast<int>(plan_.segments.size()) - 1, -1,
        "the bar ends " + Fmt(last.X_CellBar.TranslationDistanceTo(target) * 1e3) + " mm, " +
            Fmt(last.X_CellBar.RotationAngleTo(target) * 180 / M_PI) + " deg from its place");
  }
  // The tie order (docs/decisions.md, "tie instructions completed by the planner"): the plan
  // may let a placing robot go earlier than instructed, never later, and make the ties that
  // need it after that release; the ties made in each release stage keep their instructed
  // order; releases are for good; a robot lets go only after as many ties as the instructions
  // make before their first release hold the bar, at most two (at most one for a short U-bar,
  // TiesBeforeFirstRelease; then both let go only after two, fewer only when the instructions
  // make fewer before releasing both).
  struct Made {
    int counter, released, index;
  };
  std::vector<Made> made;
  int instructed_before_release = 0, instructed_before_both = 0;
  for (std::size_t i = 0; i < ties_.size(); ++i) {
    const model::TiePoint& t = ties_[i];
    if (instructed_released_[i] == 0) ++instructed_before_release;
    if (instructed_released_[i] != 3) ++instructed_before_both;
    const auto it = tie_first_made_.find(t.id.value());
    if (it == tie_first_made_.end()) {
      const auto b = tie_best_m_.find(t.id.value());
      Add(ViolationKind::kTieMissed, -1, -1,
          "tie #" + std::to_string(t.id.value()) + " is never made (closest approach " +
              (b == tie_best_m_.end() ? std::string("none") : Fmt(b->second * 1e3) + " mm") + ")");
      continue;
    }
    const int released = released_when_made_.at(t.id.value());
    if ((released & instructed_released_[i]) != instructed_released_[i]) {
      Add(ViolationKind::kTieMissed, -1, -1,
          "tie #" + std::to_string(t.id.value()) + " is made while a placing robot still holds the bar that the tie instructions release before it");
    }
    made.push_back({it->second, released, static_cast<int>(i)});
  }
  std::sort(made.begin(), made.end(), [](const Made& a, const Made& b) { return a.counter < b.counter; });
  std::vector<Eigen::Vector3d> grips_Bar;
  for (const auto& [robot, X] : X_BarGrip_) grips_Bar.push_back(X.translation());
  const int rule = TiesBeforeFirstRelease(*cage_.FindBar(plan_.bar), grips_Bar);
  const int needed = std::min(rule, instructed_before_release);
  const int needed_both = rule < 2 ? std::min(2, instructed_before_both) : 0;
  int before_release = 0, before_both = 0;
  for (std::size_t k = 0; k < made.size(); ++k) {
    const Made& m = made[k];
    const std::string id = std::to_string(ties_[static_cast<std::size_t>(m.index)].id.value());
    if (m.released == 0) ++before_release;
    if (m.released != 3) ++before_both;
    if (m.released != 0 && before_release < needed) {
      Add(ViolationKind::kTieMissed, -1, -1,
          "tie #" + id + " is made after a placing robot let go of the bar held by only " +
              std::to_string(before_release) + " ties (" + std::to_string(needed) + " needed)");
    }
    if (m.released == 3 && before_both < needed_both) {
      Add(ViolationKind::kTieMissed, -1, -1,
          "tie #" + id + " is made after both placing robots let go of the bar held by only " +
              std::to_string(before_both) + " ties (" + std::to_string(needed_both) + " needed)");
    }
    if (k == 0) continue;
    const Made& p = made[k - 1];
    if ((p.released & m.released) != p.released) {
      Add(ViolationKind::kTieMissed, -1, -1,
          "tie #" + id + " is made after a placing robot that had let go grips the bar again");
    } else if (p.released == m.released && p.index > m.index) {
      Add(ViolationKind::kTieMissed, -1, -1, "tie #" + id + " is made out of the tie order");
    }
  }
}

}  // namespace

Verdict VerifyBarPlan(const kinematics::CellModel& cell, const collision::CollisionWorld& world,
                      collision::QueryContext& context, const model::Cage& cage,
                      const BarPlan& plan, const VerifierParams& params) {
  Verdict v;
  Checker(cell, world, context, cage, plan, params, v).Run();
  v.ok = v.violations.empty();
  return v;
}

std::string DescribeVerdict(const Verdict& verdict) {
  if (verdict.ok) return "ok";
  std::ostringstream s;
  for (const Violation& v : verdict.violations) {
    s << ToString(v.kind) << " segment " << v.segment << " step " << v.step << ": " << v.message;
    if (!v.bodies.empty()) s << " [" << v.bodies << "]";
    s << "\n";
  }
  return s.str();
}

}  // namespace rebarcell::planning
