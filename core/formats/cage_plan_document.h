#pragma once
// Between the whole-cage planner's result (planning::CagePlan) and the plan file
// (docs/formats/plan-json.md): the plan document of a cage plan, its report as JSON, and the
// bar plans of a plan file back for the verifier. Used by `rebarcell plan`, `rebarcell verify`
// and the service's planning job, so that all three write and read the same thing.

#include <string>
#include <string_view>

#include "core/formats/plan_json.h"
#include "core/planning/cage_planner.h"

namespace rebarcell::formats {

// The plan document: every bar of the order, planned or not (a failed bar has no segments and
// says why in its message), the report filled from plan.report. Hashes as FileContentHash of the
// cell and cage files the plan was made from. Thread-safe (pure).
PlanDocument MakePlanDocument(const planning::CagePlan& plan, const planning::CagePlanParams& params,
                              std::string cell_name, std::string cell_hash, std::string cage_name,
                              std::string cage_hash);

// The planning report as JSON text: the totals of plan.report, per-bar status, attempts and
// time, and `failed: [{bar, mark, reason}]`. Deterministic member order. Thread-safe.
std::string CagePlanReportJson(const planning::CagePlan& plan, std::string_view cage_name);

// The bar's plan as the verifier takes it (segments, waypoints with the bar's pose, tie ids,
// gripping robots), from a plan file. Thread-safe (pure).
planning::BarPlan BarPlanFromDocument(const PlanJsonBar& bar);

}  // namespace rebarcell::formats
