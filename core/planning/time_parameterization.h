#pragma once
// Time parameterization of a bar plan: every waypoint gets a timestamp so that no joint exceeds
// its speed limit (times a speed override) or its acceleration limit, the three robot systems
// sharing one time base (the slowest joint sets the pace, like ABB MultiMove), with a dwell at
// each tie. The profile and its guarantees are in docs/decisions.md, "Time parameterization".

#include <array>
#include <optional>
#include <vector>

#include "core/kinematics/cell_model.h"
#include "core/planning/plan_types.h"

namespace rebarcell::planning {

// Options of the time parameterization.
struct TimingParams {
  // Fraction of every joint's max_speed that may be used, in (0, 1]. 0.5 for a first run in a
  // cell. Accelerations are not scaled.
  double speed_override = 0.5;
  // Time the tying robot stays still at each tie (the tying tool's cycle), seconds, >= 0.
  double tie_dwell_s = 1.0;
};

// The timing of one segment. `t_s[i]` is the time at which the cell reaches waypoint i of the
// segment (seconds from the start of the bar). The cell stays at waypoint `dwell_waypoint` (if
// any) from t_s[dwell_waypoint] to t_s[dwell_waypoint] + dwell_s; every later waypoint's time
// includes the dwell. The segment starts and ends at rest.
struct TimedSegment {
  std::vector<double> t_s;
  std::optional<int> dwell_waypoint;  // the tie waypoint of a kTie segment
  double dwell_s = 0.0;
  double start_s = 0.0;  // t_s.front(), or the previous segment's end when there is no waypoint
  double end_s = 0.0;    // when the segment is done (t_s.back(), plus a dwell at the last one)
};

// One tie: the tying tool is at tie `tie` from `t_s` for `dwell_s` seconds.
struct TieEvent {
  model::TieId tie;
  double t_s = 0.0;
  double dwell_s = 0.0;
};

// The timed plan of one bar: one TimedSegment per BarPlan segment, in the same order.
struct TimedBarPlan {
  std::vector<TimedSegment> segments;
  std::vector<TieEvent> tie_events;
  double cycle_time_s = 0.0;  // from the first waypoint to the end of the last segment
  double tying_time_s = 0.0;  // total duration of the kTie segments (moves and dwells)
  int ties = 0;               // number of ties made (kTie segments with a tie id and a dwell)

  // Ties per hour while tying: ties / tying_time_s * 3600; 0 when there is no tying time.
  double ties_per_hour() const { return tying_time_s > 0.0 ? ties * 3600.0 / tying_time_s : 0.0; }
};

// The waypoint of kTie segment `segment` at which the tool is at the tie: the segment ends back
// out at the tie's approach, `linear_approach_m` back along the tool z from the tie, so the tie
// is p_CellTcp(last) + z_CellTcp(last) * linear_approach_m of the segment's robot; this returns
// the first waypoint whose TCP is nearest to that point. nullopt for an empty segment, a segment
// that is not kTie, or one without a robot. Thread-safe (reads `cell`).
std::optional<int> FindTieWaypoint(const kinematics::CellModel& cell, const Segment& segment);

// Times the segments of `plan` under `limits` (CellModel joint order). `dwell_waypoints` has one
// entry per segment: the waypoint at which to stop for `params.tie_dwell_s` (kTie segments), or
// nullopt. Pure function; thread-safe. Throws std::invalid_argument when a limit is not positive
// and finite, the params are out of range, `dwell_waypoints` has the wrong size or an index out
// of range, or a waypoint is not finite.
TimedBarPlan TimeParameterizeSegments(const std::array<kinematics::JointLimits, kCellDof>& limits,
                                      const std::vector<Segment>& segments,
                                      const std::vector<std::optional<int>>& dwell_waypoints,
                                      const TimingParams& params);

// Times `plan` under `cell`'s joint limits, with one dwell per tie: on the first segment of the
// tie with tie_contact (the move in), at FindTieWaypoint. A plan with no segment (a failed bar) gives an empty TimedBarPlan.
// Thread-safe (reads `cell`).
TimedBarPlan TimeParameterize(const kinematics::CellModel& cell, const BarPlan& plan,
                              const TimingParams& params);

// Where the tying time of a bar goes (docs/decisions.md, "Tie time (2026-12-14, morning)"): the
// kTie segments of `segments` timed by `timed`, split by what the tying robot does. The parts
// add up to `tying_time_s` (TimedBarPlan::tying_time_s of the same plan).
struct TieTimeBreakdown {
  int ties = 0;                 // dwells (ties made)
  double tying_time_s = 0.0;    // every kTie segment
  double to_first_tie_s = 0.0;  // free moves before a bar's first tie (from the safe place)
  double between_ties_s = 0.0;  // free moves from one tie's approach to the next
  double linear_in_s = 0.0;     // in contact, from the approach to the tie
  double dwell_s = 0.0;         // at the tie
  double linear_out_s = 0.0;    // in contact, from the tie back to the approach
  int free_moves = 0;           // kTie segments without contact
  int direct_moves = 0;         // ... of them one joint interpolation (MotionKind::kJoint)
  // The free moves' time if each were one straight joint move from its start to its end at rest
  // (not checked for collision: a lower bound of what a shorter path could give).
  double free_straight_s = 0.0;
  // The tying robot's move from its last tie to where it waits (the kHome segment of robot 2
  // after the last kTie segment); not tying time, reported for comparison.
  double after_last_tie_s = 0.0;

  // Sums the counts and times of `other` into this.
  void Add(const TieTimeBreakdown& other);
};

// The breakdown of one bar. `timed` must be TimeParameterizeSegments of `segments` (same
// counts; throws std::invalid_argument otherwise) under `limits` and `params` (used for the
// straight-move bound). Pure function; thread-safe.
TieTimeBreakdown BreakDownTieTime(const std::array<kinematics::JointLimits, kCellDof>& limits,
                                  const std::vector<Segment>& segments, const TimedBarPlan& timed,
                                  const TimingParams& params);

}  // namespace rebarcell::planning
