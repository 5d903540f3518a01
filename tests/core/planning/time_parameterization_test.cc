// Time parameterization: finite-difference joint speeds and accelerations between the timestamps
// stay within the limits on many random dense paths; hand-computed trapezoid times; tie dwell.
#include "core/planning/time_parameterization.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "core/geometry/random_generator.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

using Limits = std::array<kinematics::JointLimits, kCellDof>;

// Limits like the default cell's: gantry axes 1 m/s, 2 m/s^2; arm joints a few rad/s.
Limits CellLikeLimits(geometry::RandomGenerator& rng) {
  Limits l{};
  for (int j = 0; j < kCellDof; ++j) {
    const bool gantry = j % kRobotDof < 3;
    l[j].lower = -10.0;
    l[j].upper = 10.0;
    l[j].max_speed = gantry ? rng.Uniform(0.5, 1.5) : rng.Uniform(2.0, 7.0);
    l[j].max_acceleration = gantry ? rng.Uniform(1.0, 3.0) : rng.Uniform(5.0, 20.0);
  }
  return l;
}

// A dense random path: a random walk whose direction drifts, some joints still, steps up to
// ~1 cm / 0.02 rad, with occasional repeated waypoints and sharp turns.
Segment RandomSegment(geometry::RandomGenerator& rng, int n) {
  Segment seg;
  CellQ q = CellQ::Zero();
  CellQ dir = CellQ::Zero();
  std::array<bool, kCellDof> moving{};
  for (int j = 0; j < kCellDof; ++j) moving[j] = rng.Uniform01() < 0.6;
  for (int i = 0; i < n; ++i) {
    seg.waypoints.push_back({q, {}});
    const double u = rng.Uniform01();
    if (u < 0.03) continue;  // a repeated waypoint
    const double turn = u < 0.08 ? 1.0 : 0.15;  // now and then a sharp turn
    for (int j = 0; j < kCellDof; ++j) {
      if (!moving[j]) continue;
      dir[j] = std::clamp(dir[j] + turn * rng.Uniform(-1.0, 1.0), -1.0, 1.0);
      const double scale = j % kRobotDof < 3 ? 0.01 : 0.02;
      q[j] += scale * dir[j] * rng.Uniform(0.2, 1.0);
    }
  }
  return seg;
}

// Relative tolerance of the checks below. The profile meets the limits exactly in real
// arithmetic (docs/decisions.md); the timestamps are sums of ~1e3 edge times (relative rounding
// ~1e-16 each, so ~1e-13 on a time of a few seconds, ~1e-10 relative on a 1e-3 s edge), and a
// finite-difference acceleration divides a difference of two such velocities by such a time:
// relative errors stay below ~1e-9 of the limit. 1e-7 leaves a margin while any real violation
// (a wrong profile) is orders of magnitude larger.
constexpr double kRelTol = 1e-7;

struct Worst {
  double speed_ratio = 0.0;  // max over joints and edges of |v_j| / (max_speed_j * override)
  double accel_ratio = 0.0;  // max of |a_j| / max_acceleration_j
};

// Finite differences between consecutive distinct waypoints. Edge k takes the time from leaving
// node k (arrival plus any dwell) to reaching node k + 1; the acceleration at a node is
// (v_out - v_in) / ((dt_in + dt_out) / 2), with a zero-duration edge at rest before the first
// node, after the last and on both sides of a dwell (the cell is still there).
Worst CheckSegment(const Limits& limits, const Segment& seg, const TimedSegment& ts,
                   double speed_override) {
  struct Node {
    CellQ q;
    double arrive, leave;
    bool rest;
  };
  std::vector<Node> nodes;
  const int n = static_cast<int>(seg.waypoints.size());
  for (int i = 0; i < n; ++i) {
    const bool dwell = ts.dwell_waypoint && *ts.dwell_waypoint == i;
    if (!nodes.empty() && nodes.back().q == seg.waypoints[i].q) {
      EXPECT_EQ(ts.t_s[i], nodes.back().arrive) << "repeated waypoint " << i;
      if (dwell) {
        nodes.back().leave = ts.t_s[i] + ts.dwell_s;
        nodes.back().rest = true;
      }
      continue;
    }
    if (!nodes.empty()) {
      EXPECT_GT(ts.t_s[i], nodes.back().leave) << "waypoint " << i;
    }
    nodes.push_back({seg.waypoints[i].q, ts.t_s[i], ts.t_s[i] + (dwell ? ts.dwell_s : 0.0),
                     dwell});
  }
  Worst worst;
  if (nodes.size() < 2) return worst;
  const int m = static_cast<int>(nodes.size());
  std::vector<CellQ> v(m - 1);
  std::vector<double> dt(m - 1);
  for (int k = 0; k + 1 < m; ++k) {
    dt[k] = nodes[k + 1].arrive - nodes[k].leave;
    v[k] = (nodes[k + 1].q - nodes[k].q) / dt[k];
    for (int j = 0; j < kCellDof; ++j) {
      worst.speed_ratio = std::max(
          worst.speed_ratio, std::abs(v[k][j]) / (limits[j].max_speed * speed_override));
    }
  }
  for (int i = 0; i < m; ++i) {
    // Incoming and outgoing edges; a rest node sees zero velocity on its dwell side.
    const bool first = i == 0, last = i == m - 1;
    auto accel_at = [&](const CellQ& v_in, double dt_in, const CellQ& v_out, double dt_out) {
      const CellQ a = (v_out - v_in) / (0.5 * (dt_in + dt_out));
      for (int j = 0; j < kCellDof; ++j) {
        worst.accel_ratio =
            std::max(worst.accel_ratio, std::abs(a[j]) / limits[j].max_acceleration);
      }
    };
    const CellQ zero = CellQ::Zero();
    if (!last && (first || nodes[i].rest)) accel_at(zero, 0.0, v[i], dt[i]);
    if (!first && (last || nodes[i].rest)) accel_at(v[i - 1], dt[i - 1], zero, 0.0);
    if (!first && !last && !nodes[i].rest) accel_at(v[i - 1], dt[i - 1], v[i], dt[i]);
  }
  return worst;
}

TEST(TimeParameterization, RandomDensePathsRespectLimits) {
  geometry::RandomGenerator root(20261213);
  double max_speed_ratio = 0.0;
  double max_accel_ratio = 0.0;
  for (int trial = 0; trial < 60; ++trial) {
    geometry::RandomGenerator rng = root.Fork(trial);
    const Limits limits = CellLikeLimits(rng);
    TimingParams params;
    params.speed_override = trial % 3 == 0 ? 1.0 : (trial % 3 == 1 ? 0.5 : 0.1);
    params.tie_dwell_s = trial % 2 == 0 ? 1.0 : 0.0;
    std::vector<Segment> segments;
    std::vector<std::optional<int>> dwell;
    for (int s = 0; s < 3; ++s) {
      const int n = static_cast<int>(rng.UniformInt(2, 400));
      segments.push_back(RandomSegment(rng, n));
      if (s == 1) {
        segments.back().kind = SegmentKind::kTie;
        segments.back().tie = model::TieId(trial);
        dwell.push_back(static_cast<int>(rng.UniformInt(0, n - 1)));
      } else {
        dwell.push_back(std::nullopt);
      }
    }
    const TimedBarPlan timed = TimeParameterizeSegments(limits, segments, dwell, params);
    ASSERT_EQ(timed.segments.size(), segments.size());
    double prev_end = 0.0;
    for (std::size_t s = 0; s < segments.size(); ++s) {
      SCOPED_TRACE("trial " + std::to_string(trial) + " segment " + std::to_string(s));
      const TimedSegment& ts = timed.segments[s];
      ASSERT_EQ(ts.t_s.size(), segments[s].waypoints.size());
      EXPECT_EQ(ts.start_s, prev_end);
      EXPECT_EQ(ts.t_s.front(), ts.start_s);
      const Worst w = CheckSegment(limits, segments[s], ts, params.speed_override);
      EXPECT_LE(w.speed_ratio, 1.0 + kRelTol);
      EXPECT_LE(w.accel_ratio, 1.0 + kRelTol);
      max_speed_ratio = std::max(max_speed_ratio, w.speed_ratio);
      max_accel_ratio = std::max(max_accel_ratio, w.accel_ratio);
      prev_end = ts.end_s;
    }
    EXPECT_EQ(timed.cycle_time_s, prev_end);
    EXPECT_EQ(timed.ties, 1);
    ASSERT_EQ(timed.tie_events.size(), 1u);
    EXPECT_EQ(timed.tie_events[0].dwell_s, params.tie_dwell_s);
    EXPECT_DOUBLE_EQ(timed.tying_time_s,
                     timed.segments[1].end_s - timed.segments[1].start_s);
  }
  // The limits are not just met but used: the slowest joint sets the pace somewhere.
  EXPECT_GT(max_speed_ratio, 0.9);
  EXPECT_GT(max_accel_ratio, 0.5);
}

Limits UniformLimits(double v, double a) {
  Limits l{};
  for (auto& j : l) j = {-10.0, 10.0, v, a};
  return l;
}

Segment StraightMove(int joint, double distance, int n) {
  Segment seg;
  for (int i = 0; i < n; ++i) {
    CellQ q = CellQ::Zero();
    q[joint] = distance * i / (n - 1);
    seg.waypoints.push_back({q, {}});
  }
  return seg;
}

TEST(TimeParameterization, StraightMoveMatchesTrapezoid) {
  const Limits limits = UniformLimits(1.0, 2.0);
  TimingParams params;  // speed override 0.5: cruise at 0.5 m/s
  // 1 m: accelerate 0.0625 m in 0.25 s, cruise 0.875 m in 1.75 s, decelerate 0.25 s.
  TimedBarPlan t = TimeParameterizeSegments(limits, {StraightMove(0, 1.0, 1001)}, {std::nullopt},
                                            params);
  EXPECT_NEAR(t.cycle_time_s, 2.25, 1e-9);
  // 0.05 m never reaches cruise: triangle, 2 sqrt(d / a).
  t = TimeParameterizeSegments(limits, {StraightMove(4, 0.05, 57)}, {std::nullopt}, params);
  EXPECT_NEAR(t.cycle_time_s, 2.0 * std::sqrt(0.05 / 2.0), 1e-9);
  // Two joints moving together with different limits: the slower sets the pace (MultiMove).
  Limits mixed = UniformLimits(4.0, 20.0);
  mixed[10] = {-10.0, 10.0, 1.0, 2.0};
  Segment seg = StraightMove(3, 2.0, 801);
  for (int i = 0; i < 801; ++i) seg.waypoints[i].q[10] = 1.0 * i / 800;
  t = TimeParameterizeSegments(mixed, {seg}, {std::nullopt}, params);
  EXPECT_NEAR(t.cycle_time_s, 2.25, 1e-9);
}

TEST(TimeParameterization, SinglePointHasZeroDuration) {
  const Limits limits = UniformLimits(1.0, 2.0);
  Segment one;
  one.waypoints.push_back({CellQ::Constant(0.3), {}});
  Segment same = one;
  same.waypoints.push_back(same.waypoints[0]);
  same.waypoints.push_back(same.waypoints[0]);
  const TimedBarPlan t =
      TimeParameterizeSegments(limits, {one, same, Segment{}}, {std::nullopt, std::nullopt,
                                                                std::nullopt}, {});
  EXPECT_EQ(t.cycle_time_s, 0.0);
  for (double ts : t.segments[1].t_s) EXPECT_EQ(ts, 0.0);
  EXPECT_TRUE(t.segments[2].t_s.empty());
}

TEST(TimeParameterization, TieDwellIsAdded) {
  const Limits limits = UniformLimits(1.0, 2.0);
  TimingParams params;
  params.tie_dwell_s = 1.0;
  // In 0.5 m and back out to the start: the tie is the middle waypoint.
  Segment seg = StraightMove(20, 0.5, 101);
  for (int i = 99; i >= 0; --i) seg.waypoints.push_back(seg.waypoints[i]);
  seg.kind = SegmentKind::kTie;
  seg.tie = model::TieId(7);
  const TimedBarPlan t = TimeParameterizeSegments(limits, {seg}, {100}, params);
  // Each way: 0.5 m at 0.5 m/s, 2 m/s^2: 0.5 / 0.5 + 0.5 / 2 = 1.25 s.
  EXPECT_NEAR(t.segments[0].t_s[100], 1.25, 1e-9);
  EXPECT_GT(t.segments[0].t_s[101], t.segments[0].t_s[100] + 1.0);  // left after the dwell
  EXPECT_NEAR(t.cycle_time_s, 1.25 + 1.0 + 1.25, 1e-9);
  EXPECT_EQ(t.ties, 1);
  ASSERT_EQ(t.tie_events.size(), 1u);
  EXPECT_EQ(t.tie_events[0].tie, model::TieId(7));
  EXPECT_NEAR(t.tie_events[0].t_s, 1.25, 1e-9);
  EXPECT_DOUBLE_EQ(t.tying_time_s, t.cycle_time_s);
  EXPECT_NEAR(t.ties_per_hour(), 3600.0 / 3.5, 1e-6);
  // Without the dwell the robot still stops at the tie: 1 s less.
  params.tie_dwell_s = 0.0;
  EXPECT_NEAR(TimeParameterizeSegments(limits, {seg}, {100}, params).cycle_time_s, 2.5, 1e-9);
}

TEST(TimeParameterization, RejectsBadInput) {
  Limits limits = UniformLimits(1.0, 2.0);
  const Segment seg = StraightMove(0, 1.0, 11);
  TimingParams bad;
  bad.speed_override = 0.0;
  EXPECT_THROW(TimeParameterizeSegments(limits, {seg}, {std::nullopt}, bad),
               std::invalid_argument);
  EXPECT_THROW(TimeParameterizeSegments(limits, {seg}, {11}, {}), std::invalid_argument);
  EXPECT_THROW(TimeParameterizeSegments(limits, {seg}, {}, {}), std::invalid_argument);
  limits[5].max_acceleration = 0.0;
  EXPECT_THROW(TimeParameterizeSegments(limits, {seg}, {std::nullopt}, {}),
               std::invalid_argument);
}

// A tie is three kTie segments in a bar plan (the free move towards it, the linear move in, the
// move back out), all with the tie id; the tool dwells and the tie is counted once, on the first
// one in contact.
TEST(TimeParameterization, OneDwellPerTieAcrossItsSegments) {
  const kinematics::CellModel& cell = *testing::DefaultCell();
  BarPlan plan;
  plan.status = PlanStatus::kSuccess;
  for (bool contact : {false, true, true}) {
    Segment seg;
    seg.kind = SegmentKind::kTie;
    seg.tie = model::TieId(7);
    seg.robot = 1;
    seg.tie_contact = contact;
    seg.waypoints.assign(3, Waypoint{cell.home(), {}});
    plan.segments.push_back(seg);
  }
  TimingParams params;
  params.tie_dwell_s = 1.5;
  const TimedBarPlan t = TimeParameterize(cell, plan, params);
  ASSERT_EQ(t.segments.size(), 3u);
  EXPECT_FALSE(t.segments[0].dwell_waypoint.has_value());
  EXPECT_TRUE(t.segments[1].dwell_waypoint.has_value());
  EXPECT_FALSE(t.segments[2].dwell_waypoint.has_value());
  EXPECT_EQ(t.ties, 1);
  ASSERT_EQ(t.tie_events.size(), 1u);
  EXPECT_EQ(t.tie_events[0].tie, model::TieId(7));
  EXPECT_NEAR(t.cycle_time_s, 1.5, 1e-12);  // no motion: only the one dwell
}

// The tie time breakdown (docs/decisions.md, "Tie time (2026-12-14, morning)"): two ties, each
// a free move to its approach (the first from the safe place), the move in with the dwell and
// the move out; then robot 2's move to its waiting place, which is not tying time. The parts
// add up to the tying time and each is the hand-computed trapezoid.
TEST(TimeParameterization, TieTimeBreakdownSplitsTheTyingTime) {
  const Limits limits = UniformLimits(1.0, 2.0);
  TimingParams params;  // 0.5 m/s, 2 m/s^2, 1 s dwell
  auto tie_segment = [](Segment s, bool contact, int tie) {
    s.kind = SegmentKind::kTie;
    s.robot = 1;
    s.tie = model::TieId(tie);
    s.tie_contact = contact;
    return s;
  };
  // A 1 m free move takes 2.25 s (see StraightMoveMatchesTrapezoid), 0.5 m in or out 1.25 s.
  const Segment free = StraightMove(9, 1.0, 201);
  const Segment in = StraightMove(10, 0.5, 101);
  Segment out = in;
  std::reverse(out.waypoints.begin(), out.waypoints.end());
  std::vector<Segment> segs = {tie_segment(free, false, 1), tie_segment(in, true, 1),
                               tie_segment(out, true, 1),   tie_segment(free, false, 2),
                               tie_segment(in, true, 2),    tie_segment(out, true, 2)};
  // A free move made of two straight pieces at a right angle (nearly stops at the corner):
  // about 2 x 2.25 s; 2.25 s as one straight move from its start to its end (both joints 1 m).
  Segment corner = StraightMove(9, 1.0, 201);
  for (int i = 1; i <= 200; ++i) {
    Waypoint w = corner.waypoints.back();
    w.q[11] = 1.0 * i / 200;
    corner.waypoints.push_back(w);
  }
  segs[3] = tie_segment(corner, false, 2);
  Segment home = StraightMove(12, 0.25, 51);
  home.kind = SegmentKind::kHome;
  home.robot = 1;
  segs.push_back(home);
  const std::vector<std::optional<int>> dwell = {std::nullopt, 100, std::nullopt, std::nullopt,
                                                 100,          std::nullopt, std::nullopt};
  const TimedBarPlan t = TimeParameterizeSegments(limits, segs, dwell, params);
  const TieTimeBreakdown b = BreakDownTieTime(limits, segs, t, params);
  EXPECT_EQ(b.ties, 2);
  EXPECT_DOUBLE_EQ(b.tying_time_s, t.tying_time_s);
  EXPECT_NEAR(b.to_first_tie_s + b.between_ties_s + b.linear_in_s + b.dwell_s + b.linear_out_s,
              b.tying_time_s, 1e-9);
  EXPECT_NEAR(b.to_first_tie_s, 2.25, 1e-9);
  // Nearly two rest-to-rest moves: the corner is passed a little above zero speed, and near
  // it the path acceleration leaves room for the turn (docs/decisions.md, "Corners").
  EXPECT_GT(b.between_ties_s, 4.4);
  EXPECT_LT(b.between_ties_s, 4.7);
  EXPECT_NEAR(b.linear_in_s, 2 * 1.25, 1e-9);
  EXPECT_NEAR(b.dwell_s, 2.0, 1e-12);
  EXPECT_NEAR(b.linear_out_s, 2 * 1.25, 1e-9);
  EXPECT_EQ(b.free_moves, 2);
  EXPECT_EQ(b.direct_moves, 2);  // StraightMove's motion kind is the default, kJoint
  EXPECT_NEAR(b.free_straight_s, 2.25 + 2.25, 1e-9);
  // 0.25 m reaches the cruise speed (0.0625 m each to speed up and to stop): 0.25 / 0.5 + 0.5 / 2.
  EXPECT_NEAR(b.after_last_tie_s, 0.75, 1e-9);
  TieTimeBreakdown sum;
  sum.Add(b);
  sum.Add(b);
  EXPECT_EQ(sum.ties, 4);
  EXPECT_NEAR(sum.tying_time_s, 2.0 * b.tying_time_s, 1e-9);
  // A timing of another plan is rejected.
  TimedBarPlan wrong = t;
  wrong.segments.pop_back();
  EXPECT_THROW(BreakDownTieTime(limits, segs, wrong, params), std::invalid_argument);
}

}  // namespace
}  // namespace rebarcell::planning
