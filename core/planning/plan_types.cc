#include "core/planning/plan_types.h"

#include <cinttypes>
#include <cstdio>
#include <cstring>

namespace rebarcell::planning {

RobotQ GetRobotQ(const CellQ& q, model::RobotIndex robot) {
  return q.segment<kRobotDof>(RobotOffset(robot));
}

void SetRobotQ(CellQ& q, model::RobotIndex robot, const RobotQ& q_robot) {
  q.segment<kRobotDof>(RobotOffset(robot)) = q_robot;
}

std::string_view ToString(SegmentKind kind) {
  switch (kind) {
    case SegmentKind::kApproachPick: return "approach_pick";
    case SegmentKind::kGrasp: return "grasp";
    case SegmentKind::kTransport: return "transport";
    case SegmentKind::kPlace: return "place";
    case SegmentKind::kTie: return "tie";
    case SegmentKind::kRelease: return "release";
    case SegmentKind::kRetreat: return "retreat";
    case SegmentKind::kHome: return "home";
  }
  return "?";
}

std::string_view ToString(MotionKind kind) {
  switch (kind) {
    case MotionKind::kJoint: return "joint";
    case MotionKind::kLinearTcp: return "linear_tcp";
    case MotionKind::kBarCarry: return "bar_carry";
    case MotionKind::kFreeSpace: return "free_space";
  }
  return "?";
}

std::string_view ToString(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSuccess: return "success";
    case PlanStatus::kInvalidTask: return "invalid_task";
    case PlanStatus::kNoPlaceConfiguration: return "no_place_configuration";
    case PlanStatus::kNoTieConfiguration: return "no_tie_configuration";
    case PlanStatus::kExtractionBlocked: return "extraction_blocked";
    case PlanStatus::kNoTransportPath: return "no_transport_path";
    case PlanStatus::kNoFreePath: return "no_free_path";
    case PlanStatus::kBudgetExhausted: return "budget_exhausted";
    case PlanStatus::kCancelled: return "cancelled";
  }
  return "?";
}

namespace {

void AppendBits(std::string& out, double v) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016" PRIx64 " ", bits);
  out += buf;
}

void AppendInt(std::string& out, std::int64_t v) {
  out += std::to_string(v);
  out += ' ';
}

}  // namespace

std::string SerializePlan(const BarPlan& plan) {
  std::string out;
  out.reserve(64 + CountWaypoints(plan) * 36 * 17);
  out += "bar ";
  AppendInt(out, plan.bar.value());
  out += "seed ";
  AppendInt(out, static_cast<std::int64_t>(plan.seed));
  out += "status ";
  out += ToString(plan.status);
  out += '\n';
  out += plan.message;
  out += '\n';
  AppendInt(out, plan.failed_tie ? plan.failed_tie->value() : -1);
  AppendInt(out, plan.failed_waypoint ? *plan.failed_waypoint : -1);
  AppendInt(out, plan.blocking_bar ? plan.blocking_bar->value() : -1);
  const PlanStats& s = plan.stats;
  for (std::int64_t v : {s.samples, s.ik_calls, s.collision_checks, s.rebar_waypoints,
                         s.dfs_backtracks, s.rrt_iterations, s.rrt_calls}) {
    AppendInt(out, v);
  }
  out += '\n';
  for (const Segment& seg : plan.segments) {
    out += "segment ";
    out += ToString(seg.kind);
    out += ' ';
    out += ToString(seg.motion);
    out += ' ';
    AppendInt(out, seg.tie ? seg.tie->value() : -1);
    AppendInt(out, seg.robot ? *seg.robot : -1);
    for (int r : seg.gripping) AppendInt(out, r);
    out += seg.bar_in_place ? "in_place " : "moving ";
    out += seg.tie_contact ? "tie_contact\n" : "no_contact\n";
    for (const Waypoint& w : seg.waypoints) {
      for (int i = 0; i < kCellDof; ++i) AppendBits(out, w.q[i]);
      const Eigen::Matrix3d& R = w.X_CellBar.rotation();
      for (int i = 0; i < 9; ++i) AppendBits(out, R(i / 3, i % 3));
      for (int i = 0; i < 3; ++i) AppendBits(out, w.X_CellBar.translation()[i]);
      out += '\n';
    }
  }
  return out;
}

std::string PlanHash(const BarPlan& plan) {
  const std::string s = SerializePlan(plan);
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, h);
  return buf;
}

std::size_t CountWaypoints(const BarPlan& plan) {
  std::size_t n = 0;
  for (const Segment& s : plan.segments) n += s.waypoints.size();
  return n;
}

std::string FormatQ(const CellQ& q) {
  std::string out = "[";
  char buf[40];
  for (int i = 0; i < kCellDof; ++i) {
    std::snprintf(buf, sizeof buf, "%.17g", q[i]);
    if (i) out += ", ";
    out += buf;
  }
  out += "]";
  return out;
}

}  // namespace rebarcell::planning
