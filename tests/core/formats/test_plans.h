#pragma once
// Hand-made whole-cage plans for the export tests (until the whole-cage planner produces real
// ones): per bar the segments a real bar plan has (approach, grasp, transport, place, ties,
// releases, home), 27-DOF waypoints interpolated in joint space between key configurations
// near the default cell's home (all within its limits and gantry order), timed by
// planning::TimeParameterizeSegments (dwell at each tie waypoint), wrapped in a PlanDocument.
// Not a planner: nothing is collision checked; these exercise the formats only.

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/formats/cell_json.h"
#include "core/formats/plan_json.h"
#include "core/kinematics/cell_model.h"
#include "core/planning/time_parameterization.h"

namespace rebarcell::formats::testing {

inline kinematics::CellModel LoadDefaultCell() {
  return LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json");
}

// Joint-space interpolation from `a` to `b` in `n` steps (n + 1 waypoints; the first is `a`),
// the bar pose interpolated linearly in position with a fixed rotation.
inline std::vector<planning::Waypoint> Interpolate(const planning::CellQ& a,
                                                   const planning::CellQ& b,
                                                   const Eigen::Vector3d& p_a,
                                                   const Eigen::Vector3d& p_b, int n,
                                                   double yaw) {
  std::vector<planning::Waypoint> out;
  for (int i = 0; i <= n; ++i) {
    const double s = static_cast<double>(i) / n;
    planning::Waypoint w;
    w.q = a + s * (b - a);
    w.X_CellBar = geometry::RigidTransform::FromFixedAxisAngles(0.0, 0.0, yaw, p_a + s * (p_b - p_a));
    out.push_back(w);
  }
  return out;
}

// One bar's plan: `ties` ties with ids first_tie, first_tie + 1, ...; the cage position of the
// bar shifts by `shift_x_m` along x so that bars differ.
inline planning::BarPlan MakeTestBarPlan(const kinematics::CellModel& cell, model::RebarId bar,
                                         int first_tie, int ties, double shift_x_m) {
  using planning::SegmentKind;
  using planning::MotionKind;
  const planning::CellQ home = cell.home();
  auto with = [&](planning::CellQ q, int robot, std::initializer_list<std::pair<int, double>> d) {
    for (const auto& [k, v] : d) q[planning::RobotOffset(robot) + k] += v;
    return q;
  };
  // Placing robots 1 and 3 (0 and 2): down over the fixture, onto the bar, over the cage, down.
  planning::CellQ above_pick = with(with(home, 0, {{2, -0.25}, {4, 0.3}, {5, -0.2}}), 2,
                                    {{2, -0.25}, {4, 0.3}, {5, -0.2}});
  planning::CellQ pick = with(with(above_pick, 0, {{2, -0.05}}), 2, {{2, -0.05}});
  planning::CellQ above_place =
      with(with(pick, 0, {{0, shift_x_m}, {1, -1.2}, {2, 0.2}, {3, 0.1}}), 2,
           {{0, shift_x_m}, {1, -1.2}, {2, 0.2}, {3, -0.1}});
  planning::CellQ place = with(with(above_place, 0, {{2, -0.3}}), 2, {{2, -0.3}});
  const Eigen::Vector3d p_fixture(2.8, 3.05, 0.95);
  const Eigen::Vector3d p_above(2.8 + shift_x_m, 1.85, 0.95 + 0.2);
  const Eigen::Vector3d p_place(2.8 + shift_x_m, 1.85, 0.65);
  const double yaw = 0.0;

  planning::BarPlan plan;
  plan.bar = bar;
  plan.seed = 1000 + static_cast<std::uint64_t>(bar.value());
  plan.status = planning::PlanStatus::kSuccess;
  auto add = [&](SegmentKind kind, MotionKind motion, std::vector<planning::Waypoint> w,
                 std::optional<int> robot, std::vector<int> gripping, bool in_place) {
    planning::Segment s;
    s.kind = kind;
    s.motion = motion;
    s.robot = robot;
    s.gripping = std::move(gripping);
    s.bar_in_place = in_place;
    s.waypoints = std::move(w);
    plan.segments.push_back(std::move(s));
    return &plan.segments.back();
  };
  add(SegmentKind::kApproachPick, MotionKind::kJoint,
      Interpolate(home, above_pick, p_fixture, p_fixture, 8, yaw), std::nullopt, {}, false);
  add(SegmentKind::kGrasp, MotionKind::kLinearTcp,
      Interpolate(above_pick, pick, p_fixture, p_fixture, 4, yaw), std::nullopt, {0, 2}, false);
  add(SegmentKind::kTransport, MotionKind::kBarCarry,
      Interpolate(pick, above_place, p_fixture, p_above, 12, yaw), 0, {0, 2}, false);
  add(SegmentKind::kPlace, MotionKind::kBarCarry,
      Interpolate(above_place, place, p_above, p_place, 6, yaw), 0, {0, 2}, false);
  planning::CellQ q = place;
  for (int t = 0; t < ties; ++t) {
    // The tying robot (robot 2, index 1) from where it is, in to the tie and back out.
    const planning::CellQ at_tie =
        with(place, 1, {{0, shift_x_m + 0.1 * t - 0.1}, {1, -1.2}, {2, -0.35}, {4, 0.4}});
    std::vector<planning::Waypoint> w = Interpolate(q, at_tie, p_place, p_place, 6, yaw);
    std::vector<planning::Waypoint> back = Interpolate(at_tie, place, p_place, p_place, 6, yaw);
    w.insert(w.end(), back.begin() + 1, back.end());
    planning::Segment* s = add(SegmentKind::kTie, MotionKind::kFreeSpace, std::move(w), 1,
                               {0, 2}, true);
    s->tie = model::TieId(first_tie + t);
    s->tie_contact = true;
    q = place;
  }
  for (int r : {0, 2}) {
    const planning::CellQ off = with(q, r, {{2, 0.1}});
    add(SegmentKind::kRelease, MotionKind::kLinearTcp,
        Interpolate(q, off, p_place, p_place, 3, yaw), r, {r}, true);
    q = off;
  }
  add(SegmentKind::kHome, MotionKind::kJoint, Interpolate(q, home, p_place, p_place, 10, yaw),
      std::nullopt, {}, true);
  return plan;
}

// A verified-looking plan document over `bar_ids` (in this order), two ties per bar.
inline PlanDocument MakeTestPlanDocument(const kinematics::CellModel& cell,
                                         const std::vector<model::RebarId>& bar_ids,
                                         const std::string& cage_name = "test cage",
                                         const std::string& cage_hash = "fnv1a64:0000000000000000") {
  PlanDocument doc;
  doc.cell_name = cell.description().name;
  {
    std::ifstream in(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json", std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    doc.cell_hash = FileContentHash(bytes.str());  // the hash convention of plan-json.md
  }
  doc.cage_name = cage_name;
  doc.cage_hash = cage_hash;
  for (int j = 0; j < planning::kCellDof; ++j) doc.joint_names[j] = cell.joint_name(j);
  doc.seed = 7;
  doc.timing = planning::TimingParams{};
  int tie = 100;
  double cycle = 0.0, tying = 0.0;
  int ties = 0;
  for (std::size_t i = 0; i < bar_ids.size(); ++i) {
    const planning::BarPlan plan =
        MakeTestBarPlan(cell, bar_ids[i], tie, 2, -0.3 + 0.2 * static_cast<double>(i % 4));
    tie += 2;
    // The dwell of each tie segment at its tie waypoint (the 7th: in, then back out).
    std::vector<std::optional<int>> dwell(plan.segments.size());
    for (std::size_t s = 0; s < plan.segments.size(); ++s) {
      if (plan.segments[s].kind == planning::SegmentKind::kTie) dwell[s] = 6;
    }
    const planning::TimedBarPlan timed =
        planning::TimeParameterizeSegments(cell.joint_limits(), plan.segments, dwell, doc.timing);
    doc.bars.push_back(MakePlanJsonBar(plan, "M-" + std::to_string(bar_ids[i].value()), timed));
    cycle += timed.cycle_time_s;
    tying += timed.tying_time_s;
    ties += timed.ties;
  }
  doc.report.bars_total = static_cast<std::int64_t>(bar_ids.size());
  doc.report.bars_planned = doc.report.bars_total;
  doc.report.verified = true;  // stands in for the verifier's verdict (formats tests only)
  doc.report.cycle_time_s = cycle;
  doc.report.ties_per_hour = tying > 0 ? ties * 3600.0 / tying : 0.0;
  return doc;
}

}  // namespace rebarcell::formats::testing
