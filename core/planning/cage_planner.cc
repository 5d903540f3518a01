#include "core/planning/cage_planner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <ctime>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "core/collision/query_context.h"
#include "core/geometry/random_generator.h"
#include "core/planning/bar_task.h"
#include "core/planning/path_reuse.h"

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
  const double c0 = ThreadCpuSeconds();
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
  r.planning_cpu_s = ThreadCpuSeconds() - c0;
  return r;
}

// Members of a twin class without a source planned on their own per round (after the first).
constexpr std::size_t kSourceTriesPerWave = 2;
// Sources a twin tries (the nearest planned members of its class).
constexpr std::size_t kSourcesPerTwin = 2;

// A twin: the first offset plan of one of `sources` (planned bars of its class, nearest first)
// that the verifier accepts in this bar's scene, else the bar planned on its own.
BarResult PlanTwin(const PlanningScene& scene, collision::QueryContext& ctx, model::RebarId bar,
                   const std::vector<const BarResult*>& sources, const CagePlanParams& params,
                   const StopToken& stop) {
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = ThreadCpuSeconds();
  std::string note;
  auto add_note = [&](const std::string& what) { note += (note.empty() ? "not reused: " : "; ") + what; };
  for (const BarResult* source : sources) {
    if (stop.stop_requested()) break;
    const std::optional<TwinOffset> offset = FindTwinOffset(scene.cage, source->bar, bar);
    if (!source->planned() || !offset) {
      add_note(source->label + " is no planned twin");  // cannot happen
      continue;
    }
    const std::vector<ReuseCandidate> candidates = OffsetPlanCandidates(
        *scene.cell, scene.world->X_CellCage(), scene.cage, source->plan, *offset,
        params.planner.interpolation);
    if (candidates.empty()) add_note("the offset plan of " + source->label + " cannot be built");
    for (const ReuseCandidate& c : candidates) {
      if (stop.stop_requested()) break;
      // Joint limits first (cheap); the verifier re-checks them with everything else.
      std::string limits;
      for (const Segment& s : c.plan.segments) {
        for (const Waypoint& w : s.waypoints) {
          if (!limits.empty()) break;
          const auto v = scene.cell->CheckState(w.q);
          if (!v.empty()) limits = v.front().message;
        }
      }
      if (!limits.empty()) {
        add_note(source->label + " " + c.how + ": " + limits);
        continue;
      }
      Verdict verdict = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, c.plan);
      if (!verdict.ok) {
        std::string why = verdict.violations.empty() ? std::string("?") : verdict.violations.front().message;
        const auto at = why.find(" at q [");
        if (at != std::string::npos) why.resize(at);  // the configuration is in the verdict
        add_note(source->label + " " + c.how + ": verifier: " + why);
        continue;
      }
      BarResult r;
      r.bar = bar;
      const model::Rebar* rebar = scene.cage.FindBar(bar);
      r.label = rebar != nullptr ? rebar->label() : "#" + std::to_string(bar.value());
      r.plan = c.plan;
      r.verdict = std::move(verdict);
      r.reused_from = source->bar;
      r.reuse_tried = true;
      r.reuse_note = "reused from " + source->label + " (" + c.how + ")";
      r.timed = TimeParameterize(*scene.cell, r.plan, params.timing);
      r.planning_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      r.planning_cpu_s = ThreadCpuSeconds() - c0;
      r.plan.stats.wall_time_s = r.planning_s;
      return r;
    }
  }
  BarResult r = PlanOneBar(scene, ctx, bar, params, stop);
  r.reuse_note = note;
  r.reuse_tried = !sources.empty();
  r.planning_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.planning_cpu_s = ThreadCpuSeconds() - c0;
  return r;
}

}  // namespace

double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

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

  // Twin classes (each bar its own class without reuse), members in installation order.
  std::vector<std::size_t> rep_of(n);
  if (params.reuse) {
    rep_of = TwinRepresentatives(scene.cage, order);
  } else {
    for (std::size_t i = 0; i < n; ++i) rep_of[i] = i;
  }
  struct TwinClass {
    std::vector<std::size_t> members;
    std::size_t next = 0;               // members before it are done
    std::vector<std::size_t> sources;   // members planned (on their own or by reuse)
    std::size_t chunk = 1;              // members offset in the next round (doubles)
    int rounds = 0;                     // rounds queued so far
    std::size_t in_flight = 0;          // tasks of the current round not finished yet
    std::vector<std::size_t> finished;  // bars of the current round that finished
  };
  std::vector<TwinClass> classes;
  std::vector<std::size_t> class_of(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (rep_of[i] == i) {
      class_of[i] = classes.size();
      classes.emplace_back();
    } else {
      class_of[i] = class_of[rep_of[i]];
    }
    classes[class_of[i]].members.push_back(i);
  }

  std::vector<char> started(n, 0);  // written by the worker that owns index i only
  // The bar-frame distance between bars i and j (to pick the nearest sources).
  auto distance = [&](std::size_t i, std::size_t j) {
    return (scene.cage.FindBar(order[i])->X_CageRebar.translation() -
            scene.cage.FindBar(order[j])->X_CageRebar.translation())
        .norm();
  };
  // A task: a bar index and the sources it tries (none: the bar is planned on its own).
  struct Task {
    std::size_t bar = 0;
    std::vector<std::size_t> sources;
  };
  // The next round of class c, from what its earlier rounds planned; each class goes through
  // its rounds on its own, so its rounds are the same whatever the thread count and whenever
  // the other classes' tasks finish. A class with sources offsets, for its next `chunk`
  // members (1, 2, 4, ... per round, so that sources stay near), the plan of its nearest
  // sources (kSourcesPerTwin); a class without one plans its next members on their own (the
  // first round: its representative; later rounds: the next kSourceTriesPerWave). Every member
  // that plans becomes a source of its class.
  auto next_round = [&](std::size_t ci) {
    TwinClass& c = classes[ci];
    std::vector<Task> round;
    if (!c.sources.empty()) {
      for (std::size_t k = 0; k < c.chunk && c.next < c.members.size(); ++k, ++c.next) {
        const std::size_t i = c.members[c.next];
        std::vector<std::size_t> near = c.sources;
        std::stable_sort(near.begin(), near.end(), [&](std::size_t a, std::size_t b) {
          const double da = distance(i, a), db = distance(i, b);
          return da < db || (da == db && a > b);
        });
        if (near.size() > kSourcesPerTwin) near.resize(kSourcesPerTwin);
        round.push_back({i, std::move(near)});
      }
      c.chunk *= 2;
    } else {
      const std::size_t batch = c.rounds == 0 ? 1 : kSourceTriesPerWave;
      for (std::size_t k = 0; k < batch && c.next < c.members.size(); ++k, ++c.next) {
        round.push_back({c.members[c.next], {}});
      }
    }
    ++c.rounds;
    return round;
  };

  // One pool for every class. Ready tasks wait in `ready`, bars planned on their own first (the
  // long tasks: started early, the workers finish together), then the reuse tries (a fraction
  // of a bar's planning time each), each group in installation order. Which worker takes a
  // task never changes a plan: a bar's result depends on its own seed and its sources only.
  std::mutex mu;
  std::condition_variable cv;
  std::vector<Task> ready;
  std::size_t outstanding = 0;  // tasks queued or running
  std::size_t done = 0;
  auto by_priority = [](const Task& a, const Task& b) {
    return a.sources.empty() != b.sources.empty() ? a.sources.empty() : a.bar < b.bar;
  };
  // Queues class ci's next round (mu held); a class with nothing left adds nothing.
  auto queue_round = [&](std::size_t ci) {
    std::vector<Task> round = next_round(ci);
    classes[ci].in_flight = round.size();
    outstanding += round.size();
    for (Task& t : round) ready.push_back(std::move(t));
    std::sort(ready.begin(), ready.end(), by_priority);
  };
  {
    std::lock_guard<std::mutex> lock(mu);
    for (std::size_t ci = 0; ci < classes.size(); ++ci) queue_round(ci);
  }
  auto work = [&] {
    collision::QueryContext ctx(*scene.world);
    std::unique_lock<std::mutex> lock(mu);
    for (;;) {
      cv.wait(lock, [&] { return !ready.empty() || outstanding == 0 || stop.stop_requested(); });
      if (ready.empty() || stop.stop_requested()) break;  // all done, or cancelled
      Task task = std::move(ready.front());
      ready.erase(ready.begin());
      lock.unlock();
      const std::size_t i = task.bar;
      started[i] = 1;
      if (task.sources.empty()) {
        out.bars[i] = PlanOneBar(scene, ctx, order[i], params, stop);
      } else {
        std::vector<const BarResult*> sources;
        for (std::size_t j : task.sources) sources.push_back(&out.bars[j]);
        out.bars[i] = PlanTwin(scene, ctx, order[i], sources, params, stop);
      }
      lock.lock();
      ++done;
      if (progress) progress(done, n, out.bars[i]);
      const std::size_t ci = class_of[i];
      TwinClass& c = classes[ci];
      c.finished.push_back(i);
      --outstanding;
      if (--c.in_flight == 0) {
        // The round is complete: its planned bars become sources (in installation order, so
        // that the class's state does not depend on which task finished first), then the next.
        std::sort(c.finished.begin(), c.finished.end());
        for (std::size_t b : c.finished) {
          if (out.bars[b].planned()) c.sources.push_back(b);
        }
        c.finished.clear();
        if (!stop.stop_requested()) queue_round(ci);
      }
      cv.notify_all();
    }
    cv.notify_all();
  };
  if (threads == 1) {
    work();
  } else {
    std::vector<std::jthread> pool;
    for (int k = 0; k < threads; ++k) pool.emplace_back(work);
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
    if (b.reuse_tried) ++rep.reuse_tried;
    rep.planning_cpu_s += b.planning_cpu_s;
    if (!b.planned()) {
      ++rep.bars_failed;
      continue;
    }
    ++rep.bars_planned;
    if (b.reused_from) ++rep.bars_reused;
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
    if (b.reused_from) {
      s << b.label << " " << b.reuse_note << ", verified, " << t << "\n";
    } else if (b.planned()) {
      s << b.label << " planned in " << b.attempts << " attempt(s), " << t << "\n";
    } else {
      s << b.label << " FAILED after " << b.attempts << " attempt(s), " << t << ": " << b.FailureReason() << "\n";
    }
  }
  const CagePlanReport& r = plan.report;
  char line[256];
  std::snprintf(line, sizeof line,
                "%lld of %lld bars planned and verified (%lld by path reuse), %lld failed; planning %.1f s wall on %d thread(s); "
                "cycle time %.0f s; %.0f ties per hour while tying\n",
                static_cast<long long>(r.bars_planned), static_cast<long long>(r.bars_total),
                static_cast<long long>(r.bars_reused), static_cast<long long>(r.bars_failed), r.planning_wall_s, r.threads, r.cycle_time_s,
                r.ties_per_hour);
  s << line;
  return s.str();
}

}  // namespace rebarcell::planning
