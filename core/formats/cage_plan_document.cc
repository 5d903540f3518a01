#include "core/formats/cage_plan_document.h"

#include <nlohmann/json.hpp>

namespace rebarcell::formats {

using nlohmann::ordered_json;

PlanDocument MakePlanDocument(const planning::CagePlan& plan, const planning::CagePlanParams& params,
                              std::string cell_name, std::string cell_hash, std::string cage_name,
                              std::string cage_hash) {
  PlanDocument doc;
  doc.cell_name = std::move(cell_name);
  doc.cell_hash = std::move(cell_hash);
  doc.cage_name = std::move(cage_name);
  doc.cage_hash = std::move(cage_hash);
  doc.seed = plan.seed;
  doc.timing = params.timing;
  for (const planning::BarResult& b : plan.bars) {
    planning::BarPlan bar_plan = b.plan;
    planning::TimedBarPlan timed;
    if (b.planned()) {
      timed = *b.timed;
    } else {
      bar_plan.segments.clear();  // a failed attempt's partial motion is not part of the plan
      if (bar_plan.ok()) bar_plan.status = planning::PlanStatus::kInvalidTask;  // verifier refused it
      bar_plan.message = b.FailureReason();
    }
    doc.bars.push_back(MakePlanJsonBar(bar_plan, b.label, timed, b.planned() && b.reused_from.has_value()));
  }
  const planning::CagePlanReport& r = plan.report;
  doc.report.bars_total = r.bars_total;
  doc.report.bars_planned = r.bars_planned;
  doc.report.bars_failed = r.bars_failed;
  doc.report.bars_reused = r.bars_reused;
  doc.report.verified = r.verified;
  doc.report.planning_wall_s = r.planning_wall_s;
  doc.report.planning_cpu_s = r.planning_cpu_s;
  doc.report.cycle_time_s = r.cycle_time_s;
  doc.report.ties_per_hour = r.ties_per_hour;
  return doc;
}

std::string CagePlanReportJson(const planning::CagePlan& plan, std::string_view cage_name) {
  const planning::CagePlanReport& r = plan.report;
  ordered_json bars = ordered_json::array();
  ordered_json failed = ordered_json::array();
  for (const planning::BarResult& b : plan.bars) {
    ordered_json j = {{"bar", b.bar.value()},
                      {"mark", b.label},
                      {"status", b.planned() ? std::string("success") : std::string(planning::ToString(b.plan.status))},
                      {"verified", b.planned()},
                      {"attempts", b.attempts},
                      {"planning_s", b.planning_s}};
    if (b.timed) {
      j["cycle_time_s"] = b.timed->cycle_time_s;
      j["ties"] = b.timed->ties;
    }
    if (b.reused_from) j["reused_from"] = b.reused_from->value();
    if (!b.reuse_note.empty()) j["reuse"] = b.reuse_note;
    if (!b.planned()) {
      j["reason"] = b.FailureReason();
      failed.push_back({{"bar", b.bar.value()}, {"mark", b.label}, {"reason", b.FailureReason()}});
    }
    bars.push_back(std::move(j));
  }
  ordered_json out = {{"cage", std::string(cage_name)},
                      {"seed", plan.seed},
                      {"bars_total", r.bars_total},
                      {"bars_planned", r.bars_planned},
                      {"bars_failed", r.bars_failed},
                      {"bars_reused", r.bars_reused},
                      {"reuse_tried", r.reuse_tried},
                      {"verified", r.verified},
                      {"cancelled", plan.cancelled},
                      {"planning_wall_s", r.planning_wall_s},
                      {"planning_cpu_s", r.planning_cpu_s},
                      {"bar_time_s", {{"median", r.bar_time_median_s}, {"p95", r.bar_time_p95_s}, {"max", r.bar_time_max_s}}},
                      {"threads", r.threads},
                      {"cycle_time_s", r.cycle_time_s},
                      {"tying_time_s", r.tying_time_s},
                      {"ties", r.ties},
                      {"ties_per_hour", r.ties_per_hour},
                      {"gantry_path_m", {r.gantry_path_m[0], r.gantry_path_m[1], r.gantry_path_m[2]}},
                      {"failed", failed},
                      {"bars", bars}};
  return out.dump();
}

planning::BarPlan BarPlanFromDocument(const PlanJsonBar& bar) {
  planning::BarPlan p;
  p.bar = bar.bar;
  p.seed = bar.seed;
  p.status = bar.status;
  p.message = bar.message;
  p.failed_tie = bar.failed_tie;
  p.failed_waypoint = bar.failed_waypoint;
  p.blocking_bar = bar.blocking_bar;
  for (const PlanJsonSegment& s : bar.segments) {
    planning::Segment seg;
    seg.kind = s.kind;
    seg.motion = s.motion;
    seg.tie = s.tie;
    seg.robot = s.robot;
    seg.gripping = s.gripping;
    seg.bar_in_place = s.bar_in_place;
    seg.tie_contact = s.tie_contact;
    for (const PlanJsonWaypoint& w : s.waypoints) {
      seg.waypoints.push_back({w.q, geometry::RigidTransform::FromQuaternionWxyz(w.bar_quat_wxyz, w.bar_xyz_m)});
    }
    p.segments.push_back(std::move(seg));
  }
  return p;
}

}  // namespace rebarcell::formats
