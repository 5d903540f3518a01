#include "core/planning/time_parameterization.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace rebarcell::planning {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Path parameter s: an edge k from node k to node k + 1 has length len[k] = max_j |dq_j| /
// max_speed_j (the time it takes at full speed), so u_k = dq / len[k] has |u_kj| <= max_speed_j
// and s-dot <= speed_override keeps every joint under max_speed_j * speed_override.
// Time of each edge of the rest-to-rest path through `nodes` (size >= 2). See docs/decisions.md.
std::vector<double> TimeRun(const std::array<kinematics::JointLimits, kCellDof>& limits,
                            const std::vector<const CellQ*>& nodes, double speed_override) {
  const int n_edges = static_cast<int>(nodes.size()) - 1;
  std::vector<double> len(n_edges);
  std::vector<CellQ> u(n_edges);
  for (int k = 0; k < n_edges; ++k) {
    const CellQ d = *nodes[k + 1] - *nodes[k];
    double l = 0.0;
    for (int j = 0; j < kCellDof; ++j) l = std::max(l, std::abs(d[j]) / limits[j].max_speed);
    len[k] = l;  // > 0: nodes are distinct
    u[k] = d / l;
  }
  // Corner speed caps W at interior nodes, and the acceleration left for the path acceleration.
  // Finite-difference acceleration at node i (edges i-1, i; mean path speeds w, durations dt):
  //   a_j = ubar_j (w_i - w_{i-1}) / tau + du_j (w_i + w_{i-1}) / (2 tau),
  //   tau = (dt_{i-1} + dt_i) / 2, ubar = (u_{i-1} + u_i) / 2, du = u_i - u_{i-1}.
  // With w <= W on both edges the second term is at most 2 |du_j| W^2 / (len_{i-1} + len_i);
  // W is chosen so that it uses at most half of max_acceleration_j.
  std::vector<double> edge_cap(n_edges, speed_override);
  std::vector<double> node_accel(n_edges + 1, kInf);
  std::vector<double> corner_w(n_edges + 1, kInf);
  for (int i = 1; i < n_edges; ++i) {
    const CellQ du = u[i] - u[i - 1];
    const double span = len[i - 1] + len[i];
    double w2 = kInf;
    for (int j = 0; j < kCellDof; ++j) {
      if (du[j] != 0.0) w2 = std::min(w2, 0.25 * limits[j].max_acceleration * span / std::abs(du[j]));
    }
    corner_w[i] = std::sqrt(w2);
  }
  for (int k = 0; k < n_edges; ++k) {
    edge_cap[k] = std::min({speed_override, corner_w[k], corner_w[k + 1]});
  }
  for (int i = 1; i < n_edges; ++i) {
    const CellQ du = u[i] - u[i - 1];
    const CellQ ubar = 0.5 * (u[i] + u[i - 1]);
    const double w = std::max(edge_cap[i - 1], edge_cap[i]);  // <= corner_w[i]
    const double corner_scale = 2.0 * w * w / (len[i - 1] + len[i]);
    double a = kInf;
    for (int j = 0; j < kCellDof; ++j) {
      const double left = limits[j].max_acceleration - std::abs(du[j]) * corner_scale;
      if (ubar[j] != 0.0) a = std::min(a, std::max(0.0, left) / std::abs(ubar[j]));
    }
    node_accel[i] = a;
  }
  // Path acceleration bound per edge: the edge's own (|u_kj| s-ddot <= max_acceleration_j) and
  // the bounds of both its end nodes, so that over the two edges around a node the bound is at
  // most that node's.
  std::vector<double> edge_accel(n_edges);
  for (int k = 0; k < n_edges; ++k) {
    double a = std::min(node_accel[k], node_accel[k + 1]);
    for (int j = 0; j < kCellDof; ++j) {
      if (u[k][j] != 0.0) a = std::min(a, limits[j].max_acceleration / std::abs(u[k][j]));
    }
    edge_accel[k] = a;
  }
  // Forward and backward passes on the node speeds (rest at both ends).
  std::vector<double> v(n_edges + 1, 0.0);
  for (int i = 1; i < n_edges; ++i) v[i] = std::min(edge_cap[i - 1], edge_cap[i]);
  v[0] = 0.0;
  v[n_edges] = 0.0;
  for (int k = 0; k < n_edges; ++k) {
    v[k + 1] = std::min(v[k + 1], std::sqrt(v[k] * v[k] + 2.0 * edge_accel[k] * len[k]));
  }
  for (int k = n_edges - 1; k >= 0; --k) {
    v[k] = std::min(v[k], std::sqrt(v[k + 1] * v[k + 1] + 2.0 * edge_accel[k] * len[k]));
  }
  // Per edge: accelerate from v[k], cruise at the cap, decelerate to v[k+1] (all at the edge's
  // path acceleration). Each constant-acceleration piece takes distance / mean speed.
  std::vector<double> dt(n_edges);
  for (int k = 0; k < n_edges; ++k) {
    const double a = edge_accel[k];
    const double c = edge_cap[k];
    const double l = len[k];
    const double v0 = v[k];
    const double v1 = v[k + 1];
    const double x_up = (c * c - v0 * v0) / (2.0 * a);
    const double x_down = (c * c - v1 * v1) / (2.0 * a);
    double t = 0.0;
    if (x_up + x_down <= l) {
      t = (x_up > 0.0 ? 2.0 * x_up / (v0 + c) : 0.0) + (l - x_up - x_down) / c +
          (x_down > 0.0 ? 2.0 * x_down / (v1 + c) : 0.0);
    } else {
      // Peak below the cap: v0^2 + 2 a x = v1^2 + 2 a (l - x).
      const double x = std::clamp((v1 * v1 - v0 * v0 + 2.0 * a * l) / (4.0 * a), 0.0, l);
      const double vp = std::sqrt(std::max(v0 * v0 + 2.0 * a * x, 0.0));
      t = (x > 0.0 ? 2.0 * x / (v0 + vp) : 0.0) + (l - x > 0.0 ? 2.0 * (l - x) / (vp + v1) : 0.0);
    }
    dt[k] = t;
  }
  return dt;
}

void CheckInputs(const std::array<kinematics::JointLimits, kCellDof>& limits,
                 const TimingParams& params) {
  if (!(params.speed_override > 0.0 && params.speed_override <= 1.0)) {
    throw std::invalid_argument("time parameterization: speed_override " +
                                std::to_string(params.speed_override) + " outside (0, 1]");
  }
  if (!(params.tie_dwell_s >= 0.0 && std::isfinite(params.tie_dwell_s))) {
    throw std::invalid_argument("time parameterization: tie_dwell_s " +
                                std::to_string(params.tie_dwell_s) + " must be finite and >= 0");
  }
  for (int j = 0; j < kCellDof; ++j) {
    const auto& l = limits[j];
    if (!(l.max_speed > 0.0 && std::isfinite(l.max_speed) && l.max_acceleration > 0.0 &&
          std::isfinite(l.max_acceleration))) {
      throw std::invalid_argument("time parameterization: joint " + std::to_string(j) +
                                  " needs a positive finite max_speed and max_acceleration");
    }
  }
}

// Times waypoints [first, last] of `wp` from rest to rest starting at `t0`, writing t_s.
void TimeRange(const std::array<kinematics::JointLimits, kCellDof>& limits,
               const std::vector<Waypoint>& wp, int first, int last, double t0,
               double speed_override, std::vector<double>& t_s) {
  std::vector<const CellQ*> nodes;
  std::vector<int> node_of(last - first + 1);
  for (int i = first; i <= last; ++i) {
    if (nodes.empty() || wp[i].q != *nodes.back()) nodes.push_back(&wp[i].q);
    node_of[i - first] = static_cast<int>(nodes.size()) - 1;
  }
  std::vector<double> node_t(nodes.size(), t0);
  if (nodes.size() >= 2) {
    const std::vector<double> dt = TimeRun(limits, nodes, speed_override);
    for (std::size_t k = 0; k < dt.size(); ++k) node_t[k + 1] = node_t[k] + dt[k];
  }
  for (int i = first; i <= last; ++i) t_s[i] = node_t[node_of[i - first]];
}

}  // namespace

std::optional<int> FindTieWaypoint(const kinematics::CellModel& cell, const Segment& segment) {
  if (segment.kind != SegmentKind::kTie || segment.waypoints.empty() || !segment.robot) {
    return std::nullopt;
  }
  const model::RobotIndex r = *segment.robot;
  if (r < 0 || r >= kNumRobots) return std::nullopt;
  const geometry::RigidTransform X_CellTcp_last = cell.X_CellTcp(segment.waypoints.back().q, r);
  const Eigen::Vector3d p_CellTie =
      X_CellTcp_last.translation() +
      X_CellTcp_last.rotation().col(2) * cell.robot(r).tool.linear_approach_m;
  int best = 0;
  double best_d = kInf;
  for (int i = 0; i < static_cast<int>(segment.waypoints.size()); ++i) {
    const double d =
        (cell.X_CellTcp(segment.waypoints[i].q, r).translation() - p_CellTie).norm();
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

TimedBarPlan TimeParameterizeSegments(const std::array<kinematics::JointLimits, kCellDof>& limits,
                                      const std::vector<Segment>& segments,
                                      const std::vector<std::optional<int>>& dwell_waypoints,
                                      const TimingParams& params) {
  CheckInputs(limits, params);
  if (dwell_waypoints.size() != segments.size()) {
    throw std::invalid_argument("time parameterization: expected " +
                                std::to_string(segments.size()) + " dwell entries, got " +
                                std::to_string(dwell_waypoints.size()));
  }
  TimedBarPlan out;
  out.segments.resize(segments.size());
  double t = 0.0;
  for (std::size_t s = 0; s < segments.size(); ++s) {
    const Segment& seg = segments[s];
    const int n = static_cast<int>(seg.waypoints.size());
    for (int i = 0; i < n; ++i) {
      if (!seg.waypoints[i].q.allFinite()) {
        throw std::invalid_argument("time parameterization: segment " + std::to_string(s) +
                                    " waypoint " + std::to_string(i) + " is not finite");
      }
    }
    TimedSegment& ts = out.segments[s];
    ts.t_s.assign(n, t);
    ts.start_s = t;
    const std::optional<int> dwell = dwell_waypoints[s];
    if (dwell && (*dwell < 0 || *dwell >= n)) {
      throw std::invalid_argument("time parameterization: segment " + std::to_string(s) +
                                  " dwell waypoint " + std::to_string(*dwell) + " outside [0, " +
                                  std::to_string(n) + ")");
    }
    if (n > 0) {
      if (dwell) {
        TimeRange(limits, seg.waypoints, 0, *dwell, t, params.speed_override, ts.t_s);
        ts.dwell_waypoint = *dwell;
        ts.dwell_s = params.tie_dwell_s;
        const double leave = ts.t_s[*dwell] + params.tie_dwell_s;
        std::vector<double> rest(n, leave);
        TimeRange(limits, seg.waypoints, *dwell, n - 1, leave, params.speed_override, rest);
        for (int i = *dwell + 1; i < n; ++i) ts.t_s[i] = rest[i];
        ts.end_s = *dwell == n - 1 ? leave : ts.t_s.back();
        if (seg.tie) out.tie_events.push_back({*seg.tie, ts.t_s[*dwell], params.tie_dwell_s});
      } else {
        TimeRange(limits, seg.waypoints, 0, n - 1, t, params.speed_override, ts.t_s);
        ts.end_s = ts.t_s.back();
      }
    } else {
      ts.end_s = t;
    }
    if (seg.kind == SegmentKind::kTie) {
      out.tying_time_s += ts.end_s - ts.start_s;
      if (seg.tie && dwell) ++out.ties;  // a tie is made where the tool dwells, once per tie
    }
    t = ts.end_s;
  }
  out.cycle_time_s = t;
  return out;
}

TimedBarPlan TimeParameterize(const kinematics::CellModel& cell, const BarPlan& plan,
                              const TimingParams& params) {
  // One dwell per tie: on the first segment of that tie in which the tool may touch the bars
  // (the linear move in), at its waypoint nearest the tie. The free move towards the tie and the
  // move back out carry the tie id too but are not where the tie is made.
  std::vector<std::optional<int>> dwell(plan.segments.size());
  std::vector<std::int64_t> tied;
  for (std::size_t s = 0; s < plan.segments.size(); ++s) {
    const Segment& seg = plan.segments[s];
    if (!seg.tie || !seg.tie_contact) continue;
    if (std::find(tied.begin(), tied.end(), seg.tie->value()) != tied.end()) continue;
    dwell[s] = FindTieWaypoint(cell, seg);
    if (dwell[s]) tied.push_back(seg.tie->value());
  }
  return TimeParameterizeSegments(cell.joint_limits(), plan.segments, dwell, params);
}

void TieTimeBreakdown::Add(const TieTimeBreakdown& o) {
  ties += o.ties;
  tying_time_s += o.tying_time_s;
  to_first_tie_s += o.to_first_tie_s;
  between_ties_s += o.between_ties_s;
  linear_in_s += o.linear_in_s;
  dwell_s += o.dwell_s;
  linear_out_s += o.linear_out_s;
  free_moves += o.free_moves;
  direct_moves += o.direct_moves;
  free_straight_s += o.free_straight_s;
  after_last_tie_s += o.after_last_tie_s;
}

TieTimeBreakdown BreakDownTieTime(const std::array<kinematics::JointLimits, kCellDof>& limits,
                                  const std::vector<Segment>& segments, const TimedBarPlan& timed,
                                  const TimingParams& params) {
  CheckInputs(limits, params);
  if (timed.segments.size() != segments.size()) {
    throw std::invalid_argument("tie time breakdown: " + std::to_string(segments.size()) +
                                " segments, " + std::to_string(timed.segments.size()) + " timed");
  }
  TieTimeBreakdown b;
  bool tied = false;
  int last_tie = -1;
  for (std::size_t s = 0; s < segments.size(); ++s) {
    const Segment& seg = segments[s];
    const TimedSegment& ts = timed.segments[s];
    if (ts.t_s.size() != seg.waypoints.size()) {
      throw std::invalid_argument("tie time breakdown: segment " + std::to_string(s) +
                                  " has " + std::to_string(seg.waypoints.size()) +
                                  " waypoints, " + std::to_string(ts.t_s.size()) + " timed");
    }
    if (seg.kind != SegmentKind::kTie) continue;
    last_tie = static_cast<int>(s);
    const double d = ts.end_s - ts.start_s;
    b.tying_time_s += d;
    if (seg.tie_contact) {
      if (ts.dwell_waypoint) {
        ++b.ties;
        tied = true;
        const double at = ts.t_s[static_cast<std::size_t>(*ts.dwell_waypoint)];
        b.linear_in_s += at - ts.start_s;
        b.dwell_s += ts.dwell_s;
        b.linear_out_s += ts.end_s - at - ts.dwell_s;
      } else {
        b.linear_out_s += d;
      }
      continue;
    }
    ++b.free_moves;
    if (seg.motion == MotionKind::kJoint) ++b.direct_moves;
    (tied ? b.between_ties_s : b.to_first_tie_s) += d;
    if (seg.waypoints.size() >= 2 && seg.waypoints.front().q != seg.waypoints.back().q) {
      const std::vector<const CellQ*> ends{&seg.waypoints.front().q, &seg.waypoints.back().q};
      b.free_straight_s += TimeRun(limits, ends, params.speed_override).front();
    }
  }
  for (std::size_t s = static_cast<std::size_t>(last_tie + 1); last_tie >= 0 && s < segments.size(); ++s) {
    const Segment& seg = segments[s];
    if (seg.kind == SegmentKind::kHome && seg.robot && *seg.robot == 1) {
      b.after_last_tie_s = timed.segments[s].end_s - timed.segments[s].start_s;
      break;
    }
  }
  return b;
}

}  // namespace rebarcell::planning
