#pragma once
// The whole cage (seed paper Algorithm 2): every bar of the installation order planned against
// the cage as it stands before it, robots starting and ending at home, so that the bars are
// independent problems; they are planned on a pool of worker threads. Each bar's plan is checked
// by the independent verifier and counts as planned only when it passes. A bar that fails is
// retried with further seeds up to a budget; the result names every bar that failed and why and
// still holds every bar that succeeded.
//
// Path reuse (seed paper; core/planning/path_reuse.h): bars that are translated twins of an
// earlier bar of the order (same shape, diameter, orientation, grips, tie pattern) form a class
// whose first bar is its representative. The planner works in waves: the first plans every
// representative (every bar that is no twin) on its own; in each later wave, a class whose
// source is known (the first of its members that planned on its own) tries the source's plan
// offset through the gantry axes for every remaining member, kept only when the independent
// verifier accepts it in that bar's own scene, the bar planned on its own otherwise; a class
// still without a source plans its next two members on its own.
//
// Determinism: a bar planned on its own has a plan that is a function of (cell, cage, bar, plan
// seed, attempt), and a reused plan is a function of its source's plan; the waves do not depend
// on the thread count (a wave starts when the previous one is complete), and results are stored
// by the bar's place in the order, so the plan is the same whatever the thread count.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/planning/bar_planner.h"
#include "core/planning/planner_params.h"
#include "core/planning/planning_scene.h"
#include "core/planning/time_parameterization.h"
#include "core/planning/verifier.h"

namespace rebarcell::planning {

struct CagePlanParams {
  std::uint64_t seed = 1;
  int threads = 0;           // worker threads; 0 = every hardware thread
  int attempts_per_bar = 3;  // seeds tried per bar before it is reported failed
  PlannerParams planner;
  TimingParams timing;
  // Plan only these bars (ids; any order, each once, each in the installation order): for
  // replanning the rest of a cage after a fault, or one bar again. Every bar before a planned
  // bar in the installation order stands in its scene, whether it is in the subset or not (it
  // is installed already, as always); bars not in the subset are neither planned nor reported.
  // The plan and report cover exactly the subset, in installation order (bars_total = its
  // size). A bar's plan does not depend on which other bars are planned with it (its seeds
  // derive from the plan seed and its id only). nullopt: every bar of the order.
  std::optional<std::vector<model::RebarId>> only_bars;
  // Path reuse for translated twins (see above). The twin classes are formed over the bars
  // planned (only_bars when given), so with reuse a twin planned in a subset without its
  // representative may get another plan than in the whole cage (its class's source differs).
  bool reuse = true;
};

// The seed of attempt `attempt` (0-based) of a bar: attempt 0 uses the plan seed itself (so
// `rebarcell plan-bar --seed S` reproduces it), later attempts a fork of it. The bar planner
// then forks by the bar id (PlanBarWithSeed).
std::uint64_t AttemptSeed(std::uint64_t plan_seed, int attempt);

// One bar of the cage plan.
struct BarResult {
  model::RebarId bar;
  std::string label;    // mark, or "#id"
  int attempts = 0;     // seeds tried
  BarPlan plan;         // the attempt that planned and verified, else the last attempt
  Verdict verdict;      // the verifier's on `plan` (ok only for a planned bar)
  std::optional<TimedBarPlan> timed;  // planned bars only
  double planning_s = 0.0;            // wall time of all attempts, on the worker thread
  double planning_cpu_s = 0.0;        // CPU time of the worker thread over the same span
  // Set when `plan` is the source `*reused_from`'s plan offset through the gantry axes
  // (attempts is then 0: no seed was tried). The verdict is the verifier's on the offset plan.
  std::optional<model::RebarId> reused_from;
  // For a twin that tried reuse: what became of it ("reused from B-66 (...)", or why the
  // offset plan was rejected and the bar planned on its own instead); empty otherwise.
  std::string reuse_note;
  bool reuse_tried = false;  // an offset plan of its class's source was tried
  // Planned and passed the verifier.
  bool planned() const { return plan.ok() && verdict.ok; }
  // The reason a person can act on, for a failed bar: the planner's message, or the verifier's
  // first violation when the planner claimed success (a planner bug).
  std::string FailureReason() const;
};

// Totals over the cage (JSON report of docs/formats/plan-json.md).
struct CagePlanReport {
  std::int64_t bars_total = 0;
  std::int64_t bars_planned = 0;
  std::int64_t bars_failed = 0;
  std::int64_t bars_reused = 0;  // planned bars whose plan is a twin's offset plan (verified)
  std::int64_t reuse_tried = 0;  // twins for which an offset plan was tried
  bool verified = false;         // every bar planned and verified
  double planning_wall_s = 0.0;
  double planning_cpu_s = 0.0;   // sum over bars of their worker thread's CPU time
  double bar_time_median_s = 0.0, bar_time_p95_s = 0.0, bar_time_max_s = 0.0;
  double cycle_time_s = 0.0;     // sum of the planned bars' cycle times
  double tying_time_s = 0.0;
  std::int64_t ties = 0;
  double ties_per_hour = 0.0;    // ties / tying time
  double gantry_path_m[3] = {0.0, 0.0, 0.0};  // per robot, planned bars
  int threads = 1;
};

struct CagePlan {
  std::uint64_t seed = 0;
  std::vector<BarResult> bars;  // in installation order
  CagePlanReport report;
  bool cancelled = false;
  std::string error;  // set when the cage cannot be planned at all (no installation order, ...)
};

// Called from worker threads (serialized by the planner) after each bar: bars done so far, the
// total, and the bar just finished.
using CageProgressFn = std::function<void(std::size_t done, std::size_t total, const BarResult& bar)>;

// CPU time of the calling thread (CLOCK_THREAD_CPUTIME_ID), seconds.
double ThreadCpuSeconds();

// Plans every bar of scene.cage's installation order (or the subset params.only_bars).
// An id of only_bars that is not in the installation order, or listed twice, makes the whole
// request an error (CagePlan::error says which), nothing planned. Thread-safe with respect to `scene`
// (shared read-only); `progress` is never called concurrently with itself.
CagePlan PlanCage(const PlanningScene& scene, const CagePlanParams& params, const StopToken& stop = {},
                  const CageProgressFn& progress = {});

// One line per bar ("B-52 planned in 1 attempt(s), 0.81 s" / "A-1 failed after 3 attempt(s):
// no_transport_path: ...") and the totals; for the CLI and logs.
std::string DescribeCagePlan(const CagePlan& plan);

}  // namespace rebarcell::planning
