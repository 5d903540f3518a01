#include "core/planning/cage_planner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "core/collision/query_context.h"
#include "core/geometry/random_generator.h"
#include "core/planning/bar_task.h"

namespace rebarcell::planning {

std::uint64_t AttemptSeed(std::uint64_t plan_seed, int attempt) {
  if (attempt <= 0) return plan_seed;
  // A stream of its own per attempt, away from the bar-id forks PlanBarWithSeed makes.
  return geometry::RandomGenerator(plan_seed).Fork(0xA77E'0000'0000'0000ULL + static_cast<std::uint64_t>(attempt)).key();
}

std::string BarResult::FailureReason() const {
  if (planned()) return "";
  if (!plan.ok()) {
    // The planner's message without the 27 joint values it ends with (they stay in the plan).
    const auto at = plan.message.find(" at q = [");
    return at == std::string::npos ? plan.message : plan.message.substr(0, at);
  }
  std::string why = "the verifier rejected the plan (a planner bug)";
  if (!verdict.violations.empty()) why += ": " + verdict.violations.front().message;
  return why;
}

namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const auto hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

BarResult PlanOneBar(const PlanningScene& scene, collision::QueryContext& ctx, model::RebarId bar,
                     const CagePlanParams& params, const StopToken& stop) {
  BarResult r;
  r.bar = bar;
  const model::Rebar* rebar = scene.cage.FindBar(bar);
  r.label = rebar != nullptr ? rebar->label() : "#" + std::to_string(bar.value());
  const auto t0 = std::chrono::steady_clock::now();
  const BarTaskResult task = MakeBarTask(scene.cage, bar);
  if (!task.ok()) {
    r.plan.bar = bar;
    r.plan.status = PlanStatus::kInvalidTask;
    r.plan.message = "invalid_task: " + task.problems.front();
    r.verdict.violations.push_back({ViolationKind::kMalformed, -1, -1, "", r.plan.message});
    return r;
  }
  const int attempts = std::max(1, params.attempts_per_bar);
  for (int a = 0; a < attempts; ++a) {
    if (stop.stop_requested()) break;
    ++r.attempts;
    r.plan = PlanBarWithSeed(*scene.cell, *scene.world, ctx, scene.cage, task.task, params.planner,
                             AttemptSeed(params.seed, a), stop);
    if (!r.plan.ok()) {
      r.verdict = Verdict{};
      if (r.plan.status == PlanStatus::kCancelled) break;
      continue;
    }
    r.verdict = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, r.plan);
    if (r.verdict.ok) break;
  }
  if (r.planned()) r.timed = TimeParameterize(*scene.cell, r.plan, params.timing);
  r.planning_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace

CagePlan PlanCage(const PlanningScene& scene, const CagePlanParams& params, const StopToken& stop,
                  const CageProgressFn& progress) {
  CagePlan out;
  out.seed = params.seed;
  const auto t0 = std::chrono::steady_clock::now();
  if (!scene.cage.supplementary || scene.cage.supplementary->installation_order.empty()) {
    out.error = "the cage has no installation order (supplementary data); generate one with "
                "`rebarcell sequence` first";
    return out;
  }
  const std::vector<model::RebarId>& full_order = scene.cage.supplementary->installation_order;
  std::vector<model::RebarId> order;
  if (params.only_bars) {
    std::set<std::int64_t> wanted;
    for (model::RebarId id : *params.only_bars) {
      if (std::find(full_order.begin(), full_order.end(), id) == full_order.end()) {
        out.error = "only_bars: bar #" + std::to_string(id.value()) +
                    " is not in the installation order of cage '" + scene.cage.name + "'";
        return out;
      }
      if (!wanted.insert(id.value()).second) {
        out.error = "only_bars: bar #" + std::to_string(id.value()) + " is listed twice";
        return out;
      }
    }
    for (model::RebarId id : full_order) {
      if (wanted.count(id.value())) order.push_back(id);
    }
  } else {
    order = full_order;
  }
  const std::size_t n = order.size();
  out.bars.resize(n);
  int threads = params.threads > 0 ? params.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, static_cast<int>(std::max<std::size_t>(1, n)));
  out.report.threads = threads;

  std::vector<char> started(n, 0);  // written by the worker that owns index i only
  std::atomic<std::size_t> next{0};
  std::mutex progress_mu;
  std::size_t done = 0;
  auto work = [&] {
    collision::QueryContext ctx(*scene.world);
    for (std::size_t i = next++; i < n; i = next++) {
      if (stop.stop_requested()) break;
      started[i] = 1;
      out.bars[i] = PlanOneBar(scene, ctx, order[i], params, stop);
      std::lock_guard<std::mutex> lock(progress_mu);
      ++done;
      if (progress) progress(done, n, out.bars[i]);
    }
  };
  if (threads == 1) {
    work();
  } else {
    std::vector<std::jthread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(work);
  }
  out.cancelled = stop.stop_requested();

  CagePlanReport& rep = out.report;
  rep.bars_total = static_cast<std::int64_t>(n);
  std::vector<double> times;
  for (std::size_t i = 0; i < n; ++i) {
    BarResult& b = out.bars[i];
    if (!started[i]) {
      // Never started (cancelled before its turn).
      b.bar = order[i];
      const model::Rebar* rebar = scene.cage.FindBar(order[i]);
      b.label = rebar != nullptr ? rebar->label() : "#" + std::to_string(order[i].value());
      b.plan.bar = order[i];
      b.plan.status = PlanStatus::kCancelled;
      b.plan.message = "cancelled before this bar was planned";
    }
    times.push_back(b.planning_s);
    rep.planning_cpu_s += b.planning_s;
    if (!b.planned()) {
      ++rep.bars_failed;
      continue;
    }
    ++rep.bars_planned;
    rep.cycle_time_s += b.timed->cycle_time_s;
    rep.tying_time_s += b.timed->tying_time_s;
    rep.ties += b.timed->ties;
    for (const Segment& s : b.plan.segments) {
      for (std::size_t k = 1; k < s.waypoints.size(); ++k) {
        for (int r = 0; r < kNumRobots; ++r) {
          rep.gantry_path_m[r] += (s.waypoints[k].q.segment<3>(RobotOffset(r)) -
                                   s.waypoints[k - 1].q.segment<3>(RobotOffset(r)))
                                      .norm();
        }
      }
    }
  }
  rep.verified = rep.bars_total > 0 && rep.bars_failed == 0 && !out.cancelled;
  rep.ties_per_hour = rep.tying_time_s > 0 ? static_cast<double>(rep.ties) * 3600.0 / rep.tying_time_s : 0.0;
  rep.bar_time_median_s = Quantile(times, 0.5);
  rep.bar_time_p95_s = Quantile(times, 0.95);
  rep.bar_time_max_s = times.empty() ? 0.0 : *std::max_element(times.begin(), times.end());
  rep.planning_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

std::string DescribeCagePlan(const CagePlan& plan) {
  std::ostringstream s;
  if (!plan.error.empty()) {
    s << "error: " << plan.error << "\n";
    return s.str();
  }
  for (const BarResult& b : plan.bars) {
    char t[32];
    std::snprintf(t, sizeof t, "%.2f s", b.planning_s);
    if (b.planned()) {
      s << b.label << " planned in " << b.attempts << " attempt(s), " << t << "\n";
    } else {
      s << b.label << " FAILED after " << b.attempts << " attempt(s), " << t << ": " << b.FailureReason() << "\n";
    }
  }
  const CagePlanReport& r = plan.report;
  char line[256];
  std::snprintf(line, sizeof line,
                "%lld of %lld bars planned and verified, %lld failed; planning %.1f s wall on %d thread(s); "
                "cycle time %.0f s; %.0f ties per hour while tying\n",
                static_cast<long long>(r.bars_planned), static_cast<long long>(r.bars_total),
                static_cast<long long>(r.bars_failed), r.planning_wall_s, r.threads, r.cycle_time_s,
                r.ties_per_hour);
  s << line;
  return s.str();
}

}  // namespace rebarcell::planning
