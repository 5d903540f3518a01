// FindCrossings (uniform grid over centreline segments) against FindCrossingsBruteForce (all
// pairs of bars, all pairs of segments) on every reference cage. See bench/crossings.md.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "core/model/crossings.h"
#include "core/model/reference_cages.h"

namespace {

using rebarcell::model::Cage;

struct Named {
  const char* label;
  const char* name;
  const char* variant;
};
const std::vector<Named> kCages = {{"rc1", "rc1", ""},       {"rc2", "rc2", ""},
                                   {"rc3", "rc3", ""},       {"rc3-helix", "rc3", "helix"},
                                   {"rc4", "rc4", ""},       {"rc5", "rc5", ""},
                                   {"rc6", "rc6", ""}};

const Cage& Get(const Named& n) {
  static std::map<std::string, Cage> cache;
  auto it = cache.find(n.label);
  if (it == cache.end()) {
    it = cache.emplace(n.label, rebarcell::model::GenerateReferenceCage(n.name, n.variant)).first;
  }
  return it->second;
}

// All segment pairs of different bars: the work of the brute force.
double SegmentPairs(const Cage& cage) {
  std::vector<double> segs;
  for (const auto& b : cage.bars) segs.push_back(static_cast<double>(b.SampledCenterline_Cage().points.size()) - 1);
  double total = 0, pairs = 0;
  for (double s : segs) {
    pairs += total * s;
    total += s;
  }
  return pairs;
}

void Run(benchmark::State& state, const Named& n, bool brute) {
  const Cage& cage = Get(n);
  std::size_t found = 0;
  for (auto _ : state) {
    const auto c = brute ? rebarcell::model::FindCrossingsBruteForce(cage)
                         : rebarcell::model::FindCrossings(cage);
    found = c.size();
    benchmark::DoNotOptimize(c.data());
  }
  state.counters["bars"] = static_cast<double>(cage.bars.size());
  state.counters["crossings"] = static_cast<double>(found);
  state.counters["segment_pairs"] = SegmentPairs(cage);
}

// Keeps the console output and remembers each run's real time, to print the ratios at the end.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      if (r.run_type == Run::RT_Iteration) times_[r.benchmark_name()] = r.GetAdjustedRealTime();
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    std::printf("\nbrute force / grid (same run, same machine; the machine-independent figure):\n");
    for (const auto& n : kCages) {
      const auto g = times_.find(std::string("FindCrossings/") + n.label);
      const auto b = times_.find(std::string("BruteForce/") + n.label);
      if (g == times_.end() || b == times_.end()) continue;
      std::printf("  %-10s grid %9.3f ms   brute %9.3f ms   ratio %6.1f\n", n.label, g->second,
                  b->second, b->second / g->second);
    }
  }

 private:
  std::map<std::string, double> times_;
};

}  // namespace

int main(int argc, char** argv) {
  for (const auto& n : kCages) {
    benchmark::RegisterBenchmark((std::string("FindCrossings/") + n.label).c_str(),
                                 [n](benchmark::State& s) { Run(s, n, false); })
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((std::string("BruteForce/") + n.label).c_str(),
                                 [n](benchmark::State& s) { Run(s, n, true); })
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::Initialize(&argc, argv);
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
