// Sequence generation (order by disassembly, ties, grips, tie instructions with the cell's reach
// checks) on the reference cages with their supplementary data stripped. See bench/sequencing.md.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "core/formats/cell_json.h"
#include "core/model/reference_cages.h"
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
const Named kCages[] = {{"rc1", "rc1", "", "default"},           {"rc1-jig", "rc1", "jig", "beam-jig"},
                        {"rc2", "rc2", "", "default"},           {"rc3-hoops", "rc3", "", "default"},
                        {"rc3-helix", "rc3", "helix", "default"}, {"rc4", "rc4", "", "default"},
                        {"rc5", "rc5", "", "default"},           {"rc6", "rc6", "", "default"}};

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

void Register() {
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
