#include "core/planning/rebar_path.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/geometry/point_spread.h"

namespace rebarcell::planning {

using geometry::RigidTransform;

double PotentialOffset(double distance_m, const RebarPathParams& p) {
  if (distance_m > p.influence_distance_m) return 0.0;
  // d(Δ) = gain·Δ·(1/Δ − 1/range) = gain·(1 − Δ/range); seed paper eq. (1).
  const double delta = std::max(distance_m, 0.0);
  return p.potential_gain * (1.0 - delta / p.potential_range_m);
}

Eigen::Vector3d PotentialPush(const std::vector<NeighbourDistance>& neighbours,
                              const RebarPathParams& params) {
  // Seed paper eq. (2): the bar's offset is the sum of the neighbours' contributions.
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  for (const NeighbourDistance& n : neighbours) {
    v += PotentialOffset(n.distance_m, params) * n.direction.normalized();
  }
  return v;
}

Eigen::Vector3d ClampStep(const Eigen::Vector3d& push, const RebarPathParams& params) {
  const double n = push.norm();
  if (n < 1e-12) return Eigen::Vector3d(0, 0, params.min_step_m);
  return push * (std::clamp(n, params.min_step_m, params.max_step_m) / n);
}

const char* ToString(RebarPhase phase) {
  switch (phase) {
    case RebarPhase::kPush: return "push";
    case RebarPhase::kThread: return "thread";
    case RebarPhase::kLift: return "lift";
    case RebarPhase::kTransport: return "transport";
    case RebarPhase::kLower: return "lower";
  }
  return "?";
}

namespace {

RigidTransform Translated(const RigidTransform& X, const Eigen::Vector3d& v) {
  return RigidTransform(X.rotation(), X.translation() + v);
}

double LowestZ(const RigidTransform& X, const std::vector<Eigen::Vector3d>& pts, double radius) {
  double z = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& p : pts) z = std::min(z, (X * p).z());
  return z - radius;
}

Eigen::Vector2d CentreXy(const RigidTransform& X, const std::vector<Eigen::Vector3d>& pts) {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const Eigen::Vector3d& p : pts) {
    const Eigen::Vector3d q = X * p;
    lo = lo.cwiseMin(q.head<2>());
    hi = hi.cwiseMax(q.head<2>());
  }
  return 0.5 * (lo + hi);
}

std::string Describe(const NeighbourDistance& n) {
  std::ostringstream s;
  if (n.bar) s << "bar #" << n.bar->value();
  else s << n.name;
  if (n.bar && !n.name.empty()) s << " (" << n.name << ")";
  return s.str();
}

// Builder with the bar collision check at every appended waypoint.
class PathBuilder {
 public:
  PathBuilder(const RebarPathScene& scene, RebarPath& out) : scene_(scene), out_(out) {}

  std::optional<NeighbourDistance> Check(const RigidTransform& X) {
    ++out_.checks;
    return scene_.collides(X);
  }

  // Appends the straight (translation + SLERP) motion from the last waypoint to X_goal in
  // n equal steps, each checked; stops at the first colliding waypoint and returns its body.
  std::optional<NeighbourDistance> MoveTo(const RigidTransform& X_goal, int n, RebarPhase phase,
                                          std::vector<RigidTransform>* poses = nullptr,
                                          std::vector<RebarPhase>* phases = nullptr) {
    std::vector<RigidTransform>& P = poses ? *poses : out_.X_CellBar;
    std::vector<RebarPhase>& F = phases ? *phases : out_.phase;
    const RigidTransform X_start = P.empty() ? out_.X_CellBar.back() : P.back();
    for (int i = 1; i <= n; ++i) {
      const RigidTransform X = geometry::Slerp(X_start, X_goal, static_cast<double>(i) / n);
      if (auto hit = Check(X)) return hit;
      P.push_back(X);
      F.push_back(phase);
    }
    return std::nullopt;
  }

 private:
  const RebarPathScene& scene_;
  RebarPath& out_;
};

int StepsFor(const RigidTransform& a, const RigidTransform& b, double step_m, double step_rad) {
  const double n = std::max(a.TranslationDistanceTo(b) / step_m, a.RotationAngleTo(b) / step_rad);
  return std::max(1, static_cast<int>(std::ceil(n - 1e-9)));
}

}  // namespace

RebarPath PlanRebarPath(const RebarPathScene& scene, const RebarPathTask& task,
                        const RebarPathParams& params, const StopToken& stop) {
  RebarPath out;
  PathBuilder b(scene, out);
  out.X_CellBar.push_back(task.X_CellBar_placed);
  out.phase.push_back(RebarPhase::kPush);

  // 1. Potential field (seed §5.1, eqs. 1-2). Stop rule: every neighbour >= influence distance.
  RigidTransform X = task.X_CellBar_placed;
  // Stall rule (docs/decisions.md, "U-bars"): a bar held between neighbours on opposite sides
  // (a U-leg lapping one bar under a crossing layer) is pushed back and forth without ever
  // getting every neighbour influence_distance_m away. When the smallest neighbour distance has
  // not grown for push_stall_steps steps, the push ends at the pose where it was largest.
  double best_min = -std::numeric_limits<double>::infinity();
  std::size_t best_size = out.X_CellBar.size();
  int since_best = 0;
  for (int k = 0; k < params.max_push_steps; ++k) {
    if (stop.stop_requested()) {
      out.status = PlanStatus::kCancelled;
      out.message = "cancelled during the potential-field push";
      return out;
    }
    ++out.checks;
    std::vector<NeighbourDistance> near = scene.neighbours(X, params.influence_distance_m);
    std::erase_if(near, [&](const NeighbourDistance& n) {
      return n.distance_m >= params.influence_distance_m;
    });
    if (near.empty()) break;
    double min_d = std::numeric_limits<double>::infinity();
    for (const NeighbourDistance& n : near) min_d = std::min(min_d, n.distance_m);
    if (min_d > best_min + 1e-6) {
      best_min = min_d;
      best_size = out.X_CellBar.size();
      since_best = 0;
    } else if (params.push_stall_steps > 0 && ++since_best >= params.push_stall_steps) {
      out.X_CellBar.resize(best_size);
      out.phase.resize(best_size);
      X = out.X_CellBar.back();
      break;
    }
    const RigidTransform Xn = Translated(X, ClampStep(PotentialPush(near, params), params));
    if (b.Check(Xn)) break;  // pushing further would hit something: let the lift decide
    X = Xn;
    out.X_CellBar.push_back(X);
    out.phase.push_back(RebarPhase::kPush);
  }

  // 2. Lift straight up until clear above the cage; else thread along the bar's axis first.
  auto lift_from = [&](const RigidTransform& X0, std::vector<RigidTransform>& poses,
                       std::vector<RebarPhase>& phases) -> std::optional<NeighbourDistance> {
    const double rise =
        task.cage_top_z_m + params.clearance_above_cage_m - LowestZ(X0, task.points_Bar,
                                                                     task.radius_m);
    if (rise <= 0) return std::nullopt;
    const int n = std::max(1, static_cast<int>(std::ceil(rise / params.lift_step_m - 1e-9)));
    poses.push_back(X0);
    phases.push_back(RebarPhase::kLift);
    auto hit = b.MoveTo(Translated(X0, Eigen::Vector3d(0, 0, rise)), n, RebarPhase::kLift, &poses,
                        &phases);
    poses.erase(poses.begin());
    phases.erase(phases.begin());
    return hit;
  };

  std::vector<RigidTransform> lift;
  std::vector<RebarPhase> lift_phase;
  std::optional<NeighbourDistance> lift_block = lift_from(X, lift, lift_phase);
  if (!lift_block) {
    out.X_CellBar.insert(out.X_CellBar.end(), lift.begin(), lift.end());
    out.phase.insert(out.phase.end(), lift_phase.begin(), lift_phase.end());
  } else {
    bool done = false;
    std::optional<NeighbourDistance> thread_block[2];
    if (task.thread_axis_Bar.norm() > 1e-9) {
      const Eigen::Vector3d axis = (X.rotation() * task.thread_axis_Bar).normalized();
      // way[d][0] is the start pose X (dropped when the path is appended).
      std::vector<RigidTransform> way[2] = {{X}, {X}};
      std::vector<RebarPhase> way_phase[2] = {{RebarPhase::kThread}, {RebarPhase::kThread}};
      bool alive[2] = {true, true};
      // The thread distance from which the lift counts, per direction: the first distance at
      // which the bar alone lifts free, plus the grippers' reach along the axis.
      double lift_from_dist[2] = {-1.0, -1.0};
      const int n = std::max(1, static_cast<int>(std::ceil(params.thread_step_m /
                                                           params.lift_step_m - 1e-9)));
      for (double dist = params.thread_step_m; !done && dist <= params.max_thread_m + 1e-9;
           dist += params.thread_step_m) {
        for (int d = 0; d < 2 && !done; ++d) {
          if (!alive[d]) continue;
          if (stop.stop_requested()) {
            out.status = PlanStatus::kCancelled;
            out.message = "cancelled while threading";
            return out;
          }
          const double sign = d == 0 ? 1.0 : -1.0;
          const RigidTransform X_goal = Translated(X, sign * dist * axis);
          if (auto hit = b.MoveTo(X_goal, n, RebarPhase::kThread, &way[d], &way_phase[d])) {
            alive[d] = false;
            thread_block[d] = hit;
            continue;
          }
          if (lift_from_dist[d] >= 0.0 && dist < lift_from_dist[d] - 1e-9) continue;
          lift.clear();
          lift_phase.clear();
          if (!lift_from(X_goal, lift, lift_phase)) {
            if (lift_from_dist[d] < 0.0 && task.thread_extra_m > 0.0) {
              lift_from_dist[d] = dist + task.thread_extra_m;
              continue;
            }
            out.X_CellBar.insert(out.X_CellBar.end(), way[d].begin() + 1, way[d].end());
            out.phase.insert(out.phase.end(), way_phase[d].begin() + 1, way_phase[d].end());
            out.X_CellBar.insert(out.X_CellBar.end(), lift.begin(), lift.end());
            out.phase.insert(out.phase.end(), lift_phase.begin(), lift_phase.end());
            done = true;
          }
        }
        if (!alive[0] && !alive[1]) break;
      }
    }
    if (!done) {
      out.status = PlanStatus::kExtractionBlocked;
      out.blocking = lift_block;
      std::ostringstream m;
      m << "the bar cannot be lifted straight up: it hits " << Describe(*lift_block);
      if (task.thread_axis_Bar.norm() > 1e-9) {
        m << "; threading along its axis is blocked by "
          << (thread_block[0] ? Describe(*thread_block[0]) : std::string("nothing within ") +
                                                                 std::to_string(params.max_thread_m) + " m")
          << " (+) and "
          << (thread_block[1] ? Describe(*thread_block[1]) : std::string("nothing within ") +
                                                                 std::to_string(params.max_thread_m) + " m")
          << " (-)";
      } else {
        m << "; it has no axis to thread along";
      }
      out.message = m.str();
      return out;
    }
  }
  out.extraction_end = static_cast<int>(out.X_CellBar.size()) - 1;

  // 3. Up to the transport height, above the middle of the cage, SLERP to above the fixture,
  // down into the fixture.
  auto fail_transport = [&](const NeighbourDistance& hit, const char* what) {
    out.status = PlanStatus::kExtractionBlocked;
    out.blocking = hit;
    out.message = std::string("the bar hits ") + Describe(hit) + " " + what;
    return out;
  };
  const RigidTransform X_top = out.X_CellBar.back();
  const double z_low = task.cage_top_z_m + params.transport_height_m;
  const double rise = std::max(0.0, z_low - LowestZ(X_top, task.points_Bar, task.radius_m));
  const RigidTransform X_high = Translated(X_top, Eigen::Vector3d(0, 0, rise));
  if (rise > 0) {
    if (auto hit = b.MoveTo(X_high, StepsFor(X_top, X_high, params.transport_step_m,
                                              params.transport_step_rad),
                            RebarPhase::kTransport)) {
      return fail_transport(*hit, "while rising to the transport height");
    }
  }
  const Eigen::Vector2d c = CentreXy(X_high, task.points_Bar);
  const Eigen::Vector2d shift = task.cage_center_xy_m - c;
  const RigidTransform X_mid = Translated(X_high, Eigen::Vector3d(shift.x(), shift.y(), 0));
  if (shift.norm() > 1e-9) {
    if (auto hit = b.MoveTo(X_mid, StepsFor(X_high, X_mid, params.transport_step_m,
                                             params.transport_step_rad),
                            RebarPhase::kTransport)) {
      return fail_transport(*hit, "while moving above the middle of the cage");
    }
  }
  const RigidTransform& X_fix = task.X_CellBar_fixture;
  const double fix_low = LowestZ(X_fix, task.points_Bar, task.radius_m);
  const double above = std::max(params.above_fixture_m, z_low - fix_low);
  const RigidTransform X_above = Translated(X_fix, Eigen::Vector3d(0, 0, above));
  if (auto hit = b.MoveTo(X_above, StepsFor(X_mid, X_above, params.transport_step_m,
                                            params.transport_step_rad),
                          RebarPhase::kTransport)) {
    return fail_transport(*hit, "while moving above the fixture");
  }
  const int n_low = std::max(1, static_cast<int>(std::ceil(above / params.transport_step_m)));
  if (auto hit = b.MoveTo(X_fix, n_low, RebarPhase::kLower)) {
    return fail_transport(*hit, "while lowering into the fixture");
  }
  out.status = PlanStatus::kSuccess;
  return out;
}

namespace {

// The pose with rotation R (cell frame) that puts the bar's bounding box centre over the
// fixture origin in x and y and its lowest (or, `hang`, highest) centreline point at its height.
RigidTransform OverFixture(const RigidTransform& X_CellFixture, const Eigen::Matrix3d& R,
                           const std::vector<Eigen::Vector3d>& points_Bar, bool hang) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& p : points_Bar) {
    const Eigen::Vector3d q = R * p;
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const Eigen::Vector3d o = X_CellFixture.translation();
  return RigidTransform(R, Eigen::Vector3d(o.x() - 0.5 * (lo.x() + hi.x()), o.y() - 0.5 * (lo.y() + hi.y()),
                                           o.z() - (hang ? hi.z() : lo.z())));
}

}  // namespace

RigidTransform HangingFixturePose(const RigidTransform& X_CellFixture, const RigidTransform& X_CellBar_placed,
                                  const std::vector<Eigen::Vector3d>& points_Bar,
                                  const std::vector<Eigen::Vector3d>& grip_p_Bar) {
  const geometry::PointSpread spread = geometry::SpreadOf(points_Bar);
  const Eigen::Vector3d& mean = spread.mean;
  const Eigen::Vector3d web = spread.Largest();  // the web is a U's longest extent
  const Eigen::Vector3d across = spread.Middle();
  // The legs run along the second axis, from the web's side of the centroid to the far side:
  // the web is the nearer extreme (it holds more of the bar's length than either leg).
  double a = std::numeric_limits<double>::infinity(), b = -a;
  for (const auto& p : points_Bar) {
    a = std::min(a, (p - mean).dot(across));
    b = std::max(b, (p - mean).dot(across));
  }
  const Eigen::Vector3d legs = std::abs(a) < std::abs(b) ? across : Eigen::Vector3d(-across);
  const Eigen::Matrix3d& R_CellFix = X_CellFixture.rotation();
  Eigen::Matrix3d best = Eigen::Matrix3d::Identity();
  bool best_ordered = false;
  double best_turn = std::numeric_limits<double>::infinity();
  for (int flip = 0; flip < 2; ++flip) {
    // Bar frame -> fixture frame: web along x (flipped: -x), legs along -z.
    Eigen::Matrix3d R_FixBar_T;  // rows: the fixture axes in the bar frame
    const Eigen::Vector3d x = flip ? Eigen::Vector3d(-web) : web;
    const Eigen::Vector3d z = -legs;
    R_FixBar_T.row(0) = x.transpose();
    R_FixBar_T.row(1) = z.cross(x).transpose();
    R_FixBar_T.row(2) = z.transpose();
    const Eigen::Matrix3d R = R_CellFix * R_FixBar_T;
    const bool ordered = grip_p_Bar.size() < 2 || (R * (grip_p_Bar[1] - grip_p_Bar[0])).x() >= -1e-3;
    const double turn = geometry::RotationAngle(X_CellBar_placed.rotation(), R);
    if (flip == 0 || (ordered != best_ordered ? ordered : turn < best_turn - 1e-9)) {
      best = R;
      best_ordered = ordered;
      best_turn = turn;
    }
  }
  return OverFixture(X_CellFixture, best, points_Bar, /*hang=*/true);
}

RigidTransform FixturePose(const RigidTransform& X_CellFixture,
                           const RigidTransform& X_CellBar_placed,
                           const std::vector<Eigen::Vector3d>& points_Bar,
                           const std::vector<Eigen::Vector3d>& grip_z_Bar,
                           const std::vector<Eigen::Vector3d>& grip_p_Bar,
                           bool grips_low_first) {
  // Principal axes of the centreline points (bar frame).
  const geometry::PointSpread spread = geometry::SpreadOf(points_Bar);
  const Eigen::Vector3d& ev = spread.values;
  Eigen::Vector3d e1 = spread.Largest();
  Eigen::Vector3d e3 = spread.Smallest();
  Eigen::Vector3d gz = Eigen::Vector3d::Zero();
  for (const auto& g : grip_z_Bar) gz += g;
  if (ev(1) - ev(0) <= 1e-6 * std::max(1e-12, ev(2))) {
    // Round cross-section (straight bar): the roll is free; tie e3 to the grips' mean z so that
    // one candidate points them straight down.
    const Eigen::Vector3d g = gz - gz.dot(e1) * e1;
    if (g.norm() > 1e-9) e3 = g.normalized();
  }
  e3 = (e3 - e3.dot(e1) * e1).normalized();
  const Eigen::Vector3d e2 = e3.cross(e1);
  Eigen::Matrix3d R_BarP;  // principal frame in the bar frame: columns e1, e2, e3
  R_BarP.col(0) = e1;
  R_BarP.col(1) = e2;
  R_BarP.col(2) = e3;
  const Eigen::Matrix3d R_PBar = R_BarP.transpose();

  const Eigen::Matrix3d& R_CellFix = X_CellFixture.rotation();
  double best_score = -1e9, best_turn = 1e9, best_height = 1e9;
  bool best_ordered = false;
  // Height of the highest grip above the bar's lowest point (the fixture's height) for R.
  auto grip_height = [&](const Eigen::Matrix3d& R) {
    if (!grips_low_first || grip_p_Bar.empty()) return 0.0;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& p : points_Bar) lo = std::min(lo, (R * p).z());
    for (const auto& g : grip_p_Bar) hi = std::max(hi, (R * g).z());
    return std::round((hi - lo) / 0.01) * 0.01;  // compared in whole centimetres
  };
  Eigen::Matrix3d best = R_CellFix * R_PBar;
  for (int flip = 0; flip < 2; ++flip) {
    for (int k = 0; k < 4; ++k) {
      const Eigen::Matrix3d R_FixP =
          (flip ? geometry::RotZ(M_PI) : Eigen::Matrix3d::Identity()) * geometry::RotX(k * M_PI_2);
      const Eigen::Matrix3d R = R_CellFix * R_FixP * R_PBar;
      const double score = gz.norm() > 1e-12 ? -(R * gz.normalized()).z() : 0.0;
      const double turn = geometry::RotationAngle(X_CellBar_placed.rotation(), R);
      // Robot 1 stands left of robot 3 on the shared rails: its grip must not lie right of
      // robot 3's in the fixture (the arms would cross while the bar turns into it).
      const bool ordered =
          grip_p_Bar.size() < 2 || (R * (grip_p_Bar[1] - grip_p_Bar[0])).x() >= -1e-3;
      const double height = grip_height(R);
      const bool better =
          ordered != best_ordered ? ordered
          : std::abs(height - best_height) > 1e-9 ? height < best_height
          : score > best_score + 1e-6 || (std::abs(score - best_score) <= 1e-6 && turn < best_turn);
      if (better) {
        best_ordered = ordered;
        best_height = height;
        best_score = score;
        best_turn = turn;
        best = R;
      }
    }
  }
  // Place: bounding-box centre over the fixture origin (x, y), lowest point at its height.
  return OverFixture(X_CellFixture, best, points_Bar, /*hang=*/false);
}

}  // namespace rebarcell::planning
