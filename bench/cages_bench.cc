// Whole-cage planning (issue 6): the six reference cages (rc1 also on its beam jig, in
// cells/beam-jig.json) and the small mat `mini` through planning::PlanCage on one and on two
// threads in the same run, side by side: success rate, planning wall and CPU time, the speed-up,
// whether both plans are byte-identical, reuse hits, cycle time, ties per hour; and on rc1-jig,
// rc6 and mini the same plan without path reuse, for what reuse saves.
// Bounded run time: one attempt per bar, and each cage of more than kMaxBars bars except rc4
// capped at its first kMaxBars bars of the installation order (the bars before them are in the
// scenes anyway). REBARCELL_BENCH_WHOLE=1 plans every cage whole (rc6 then takes tens of
// minutes); REBARCELL_BENCH_CAGES=rc1-jig,rc4 plans only the cages named (reuse section: those
// of rc1-jig, rc6 and mini among them). Figures go to docs/benchmarks.md via ./run bench cages.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cinttypes>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "core/formats/cell_json.h"
#include "core/model/reference_cages.h"
#include "core/planning/cage_planner.h"
#include "core/planning/planning_scene.h"

namespace {

using namespace rebarcell;

constexpr std::size_t kMaxBars = 30;

double CpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct Run {
  planning::CagePlan plan;
  double wall_s = 0.0;
  double cpu_s = 0.0;  // process CPU time (user + system) of the run
};

Run PlanOnce(const planning::PlanningScene& scene, planning::CagePlanParams params) {
  Run r;
  const double c0 = CpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  r.plan = planning::PlanCage(scene, params);
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.cpu_s = CpuSeconds() - c0;
  return r;
}

// One hash over every bar's plan (the whole cage plan, deterministic part).
std::string CageHash(const planning::CagePlan& p) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const planning::BarResult& b : p.bars) {
    for (unsigned char c : planning::SerializePlan(b.plan)) {
      h ^= c;
      h *= 1099511628211ULL;
    }
  }
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, h);
  return buf;
}

std::string TopFailures(const planning::CagePlan& p) {
  std::map<std::string, int> n;
  for (const planning::BarResult& b : p.bars) {
    if (!b.planned()) ++n[std::string(planning::ToString(b.plan.status))];
  }
  std::string s;
  for (const auto& [why, k] : n) s += (s.empty() ? "" : ", ") + std::to_string(k) + " " + why;
  return s.empty() ? "none" : s;
}

// The scene of bench cage `name`: a reference cage or mini in the default cell, or "rc1-jig",
// rc1 on its beam jig in cells/beam-jig.json.
planning::PlanningScene BenchScene(const std::string& name) {
  const std::string cells = std::string(REBARCELL_SOURCE_DIR) + "/cells/";
  const bool jig = name == "rc1-jig";
  const auto cell = std::make_shared<const kinematics::CellModel>(
      formats::LoadCellModel(cells + (jig ? "beam-jig.json" : "default.json")));
  return planning::MakePlanningScene(cell, jig ? model::GenerateReferenceCage("rc1", "jig")
                                               : model::GenerateReferenceCage(name));
}

}  // namespace

int main() {
  const auto bench_t0 = std::chrono::steady_clock::now();
  const char* whole_env = std::getenv("REBARCELL_BENCH_WHOLE");
  const bool whole = whole_env != nullptr && std::string(whole_env) == "1";
  if (whole) {
    std::printf("seed 1, one attempt per bar, default planner parameters; every cage whole.\n");
  } else {
    std::printf("seed 1, one attempt per bar, default planner parameters; every cage whole except that rc2, rc3,\n"
                "rc5 and rc6 are capped at the first %zu bars of their installation order (earlier bars are in\n"
                "every scene anyway; REBARCELL_BENCH_WHOLE=1 plans them whole).\n",
                kMaxBars);
  }
  std::printf("1T / 2T = one / two worker threads in this same run; CPU = process CPU time of the run;\n"
              "'same' = the 1T and 2T plans are byte-identical; CPU/bar = 2T CPU per bar tried.\n\n");
  std::printf("%-7s %5s %9s %8s %8s %8s %8s %7s %7s %5s %12s %9s %8s %9s\n", "cage", "bars", "planned", "1T wall",
              "2T wall", "speedup", "1T CPU", "2T CPU", "CPU/bar", "same", "reused/tried", "cycle s", "ties",
              "ties/h");
  std::vector<std::string> notes;
  std::map<std::string, planning::CagePlanParams> with_params;
  std::map<std::string, Run> two_thread_runs;
  std::vector<std::string> names = model::ReferenceCageNames();
  names.insert(names.begin() + 1, "rc1-jig");  // rc1 on its beam jig: the rc1 that plans
  names.push_back("mini");  // the small mat that plans completely (4 twins along y, 3 tied on top)
  if (const char* only = std::getenv("REBARCELL_BENCH_CAGES"); only != nullptr && *only != '\0') {
    std::vector<std::string> picked;
    std::string list = only;
    for (std::size_t a = 0; a <= list.size();) {
      const std::size_t b = std::min(list.find(',', a), list.size());
      const std::string name = list.substr(a, b - a);
      if (std::find(names.begin(), names.end(), name) == names.end()) {
        std::fprintf(stderr, "REBARCELL_BENCH_CAGES: unknown cage '%s'\n", name.c_str());
        return 2;
      }
      picked.push_back(name);
      a = b + 1;
    }
    names = picked;
    std::printf("only the cages in REBARCELL_BENCH_CAGES=%s\n\n", only);
  }
  for (const std::string& name : names) {
    const planning::PlanningScene scene = BenchScene(name);
    const auto& order = scene.cage.supplementary->installation_order;
    planning::CagePlanParams params;
    params.seed = 1;
    params.attempts_per_bar = 1;
    if (!whole && name != "rc4" && order.size() > kMaxBars) {
      params.only_bars = std::vector<model::RebarId>(order.begin(), order.begin() + kMaxBars);
    }
    params.threads = 1;
    const Run one = PlanOnce(scene, params);
    params.threads = 2;
    const Run two = PlanOnce(scene, params);
    const planning::CagePlanReport& r = one.plan.report;
    char planned[32], reuse[32];
    std::snprintf(planned, sizeof planned, "%lld/%lld", static_cast<long long>(r.bars_planned),
                  static_cast<long long>(r.bars_total));
    std::snprintf(reuse, sizeof reuse, "%lld/%lld", static_cast<long long>(r.bars_reused),
                  static_cast<long long>(r.reuse_tried));
    std::printf("%-7s %5zu %9s %7.1fs %7.1fs %8.2f %7.1fs %6.1fs %6.2fs %5s %12s %9.0f %8lld %9.0f\n",
                name.c_str(), order.size(), planned, one.wall_s, two.wall_s,
                two.wall_s > 0 ? one.wall_s / two.wall_s : 0.0, one.cpu_s, two.cpu_s,
                r.bars_total > 0 ? two.cpu_s / static_cast<double>(r.bars_total) : 0.0, CageHash(one.plan) == CageHash(two.plan) ? "yes" : "NO", reuse,
                r.cycle_time_s, static_cast<long long>(r.ties), r.ties_per_hour);
    std::fflush(stdout);
    notes.push_back(name + " failures: " + TopFailures(one.plan));
    if (name == "rc1-jig" || name == "rc6" || name == "mini") {
      with_params[name] = params;
      two_thread_runs[name] = two;
    }
  }
  std::printf("\n");
  for (const std::string& n : notes) std::printf("%s\n", n.c_str());

  // What reuse saves: the same bars, two threads, with and without path reuse.
  std::printf("\npath reuse on rc1-jig, rc6 and mini (two threads, same bars as above):\n");
  std::printf("%-7s %-9s %9s %8s %8s %12s %14s\n", "cage", "reuse", "planned", "wall", "CPU", "reused/tried",
              "bar time sum");
  for (const std::string name : {"rc1-jig", "rc6", "mini"}) {
    if (two_thread_runs.count(name) == 0) continue;
    const planning::PlanningScene scene = BenchScene(name);
    planning::CagePlanParams params = with_params[name];
    params.reuse = false;
    const Run off = PlanOnce(scene, params);
    const Run& on = two_thread_runs[name];
    for (const auto& [label, run] : {std::pair<const char*, const Run*>{"on", &on}, {"off", &off}}) {
      const planning::CagePlanReport& r = run->plan.report;
      char planned[32], reuse[32];
      std::snprintf(planned, sizeof planned, "%lld/%lld", static_cast<long long>(r.bars_planned),
                    static_cast<long long>(r.bars_total));
      std::snprintf(reuse, sizeof reuse, "%lld/%lld", static_cast<long long>(r.bars_reused),
                    static_cast<long long>(r.reuse_tried));
      std::printf("%-7s %-9s %9s %7.1fs %7.1fs %12s %13.1fs\n", name.c_str(), label, planned, run->wall_s,
                  run->cpu_s, reuse, r.planning_cpu_s);
    }
    // Per reused bar: its time with reuse against the same bar planned on its own.
    double t_reused = 0.0, t_alone = 0.0;
    int n = 0;
    for (std::size_t i = 0; i < on.plan.bars.size() && i < off.plan.bars.size(); ++i) {
      if (!on.plan.bars[i].reused_from) continue;
      t_reused += on.plan.bars[i].planning_s;
      t_alone += off.plan.bars[i].planning_s;
      ++n;
    }
    if (n > 0) {
      std::printf("        %d reused bars: %.2f s with reuse vs %.2f s planned on their own (%.1fx)\n", n, t_reused,
                  t_alone, t_reused > 0 ? t_alone / t_reused : 0.0);
    }
    std::fflush(stdout);
  }
  std::printf("\nbenchmark run time %.0f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_t0).count());
  return 0;
}
