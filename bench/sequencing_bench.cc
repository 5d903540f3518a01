// Sequence generation (order by disassembly, ties, grips, tie instructions with the cell's reach
// checks) on the reference cages with their supplementary data stripped. See bench/sequencing.md.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "core/formats/cell_json.h"
#include "core/model/reference_cages.h"
#include "core/planning/cage_planner.h"
#include "core/planning/planning_scene.h"
#include "core/sequencing/sequencer.h"

namespace {

using namespace rebarcell;

struct Named {
  const char* label;
  const char* name;
  const char* variant;
  const char* cell;  // cells/<cell>.json
};
// rc1 on the table cannot be built in this cell (docs/decisions.md "rc1 cannot be built in this
// cell"); rc1-jig is rc1 on its beam jig in the beam-jig cell, the variant that is built.
// rc2 and rc3 (hoops) likewise: on the table they have no order (answered before the search),
// on their jigs (rc2-jig, rc3-jig) they are sequenced and then planned (PlanAfterSequence).
const Named kCages[] = {{"rc1", "rc1", "", "default"},           {"rc1-jig", "rc1", "jig", "beam-jig"},
                        {"rc2", "rc2", "", "default"},           {"rc2-jig", "rc2", "jig", "beam-jig"},
                        {"rc3-hoops", "rc3", "", "default"},     {"rc3-jig", "rc3", "jig", "beam-jig"},
                        {"rc3-helix", "rc3", "helix", "default"}, {"rc4", "rc4", "", "default"},
                        {"rc5", "rc5", "", "default"},           {"rc6", "rc6", "", "default"}};
// Whole-cage planning of a generated sequence (issue 7: "the whole cage then plans and
// verifies"; rc1-jig is a ctest, core_sequencing.GeneratedSequencePlanTest): 2 threads, 1 attempt
// per bar, seed 1.
const Named kPlanned[] = {{"rc2-jig", "rc2", "jig", "beam-jig"}, {"rc3-jig", "rc3", "jig", "beam-jig"}};

const planning::PlanningScene& SceneFor(const Named& n) {
  static std::map<std::string, std::shared_ptr<const kinematics::CellModel>> cells;
  static std::map<std::string, std::unique_ptr<planning::PlanningScene>> scenes;
  auto& cell = cells[n.cell];
  if (!cell) {
    cell = std::make_shared<const kinematics::CellModel>(
        formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/" + n.cell + ".json"));
  }
  auto& s = scenes[n.label];
  if (!s) {
    model::Cage cage = model::GenerateReferenceCage(n.name, n.variant);
    cage.supplementary.reset();
    s = std::make_unique<planning::PlanningScene>(planning::MakePlanningScene(cell, std::move(cage)));
  }
  return *s;
}

void Run(benchmark::State& state, const Named& n, bool reach) {
  const planning::PlanningScene& scene = SceneFor(n);
  sequencing::SequencerParams params;
  params.check_reachability = reach;
  sequencing::SequenceResult r;
  for (auto _ : state) {
    r = sequencing::GenerateSequence(scene, params);
    benchmark::DoNotOptimize(r.sequence.ties.data());
  }
  int reach_problems = 0;
  for (const auto& f : r.infeasible) reach_problems += sequencing::IsCellReachProblem(f.kind) ? 1 : 0;
  state.counters["bars"] = static_cast<double>(scene.cage.bars.size());
  state.counters["ok"] = r.ok() ? 1 : 0;
  state.counters["ties"] = r.stats.ties;
  state.counters["releases"] = r.stats.releases;
  state.counters["backtracks"] = r.stats.backtracks;
  state.counters["extractions"] = r.stats.oracle_calls;
  state.counters["blocked"] = r.stats.extraction_failures;
  state.counters["unreachable"] = reach_problems;
  state.counters["checks"] = static_cast<double>(r.stats.collision_checks);
}

void PlanAfterSequence(benchmark::State& state, const Named& n) {
  const planning::PlanningScene& scene = SceneFor(n);
  sequencing::SequenceResult seq;
  planning::CagePlan plan;
  for (auto _ : state) {
    seq = sequencing::GenerateSequence(scene, {});
    if (!seq.ok()) break;
    model::Cage cage = scene.cage;
    cage.supplementary = seq.sequence;
    planning::CagePlanParams params;
    params.threads = 2;
    params.attempts_per_bar = 1;
    plan = planning::PlanCage(planning::MakePlanningScene(scene.cell, std::move(cage)), params);
  }
  state.counters["bars"] = static_cast<double>(scene.cage.bars.size());
  state.counters["ok"] = seq.ok() ? 1 : 0;
  state.counters["ties"] = seq.stats.ties;
  state.counters["planned"] = plan.report.bars_planned;
  state.counters["reused"] = plan.report.bars_reused;
  state.counters["verified"] = plan.report.verified ? 1 : 0;
  std::map<std::string, int> why;
  for (const auto& b : plan.bars) {
    if (!b.planned()) ++why[std::string(planning::ToString(b.plan.status))];
  }
  std::string line = n.label;
  line += " failed:";
  for (const auto& [k, v] : why) line += " " + std::to_string(v) + " x " + k;
  std::printf("%s\n", line.c_str());
}

void Register() {
  for (const Named& n : kPlanned) {
    benchmark::RegisterBenchmark((std::string("PlanAfterSequence/") + n.label).c_str(),
                                 [n](benchmark::State& s) { PlanAfterSequence(s, n); })
        ->Unit(benchmark::kMillisecond)
        ->Iterations(1)
        ->Repetitions(1);
  }
  for (const Named& n : kCages) {
    for (bool reach : {false, true}) {
      benchmark::RegisterBenchmark((std::string("Sequence/") + (reach ? "with_reach/" : "geometry_only/") + n.label).c_str(),
                                   [n, reach](benchmark::State& s) { Run(s, n, reach); })
          ->Unit(benchmark::kMillisecond)
          ->Iterations(1)
          ->Repetitions(1);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  Register();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
