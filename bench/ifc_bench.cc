// IFC import throughput (MB/s) and peak memory against file size: on the largest shared export
// and on a ~50 MB file generated in memory by repeating the Tekla slab export with renumbered
// (still compact) ids.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "core/formats/ifc_import.h"
#include "core/formats/step_reader.h"

namespace {

using rebarcell::formats::ImportIfc;
using rebarcell::formats::Problem;
using rebarcell::formats::StepFile;

std::string SharedIfc(const std::string& name) {
  const char* env = std::getenv("REBARCELL_SHARED_DIR");
  const std::string dir = env && *env ? env : REBARCELL_SHARED_DIR_DEFAULT;
  std::ifstream in(dir + "/data/ifc/" + name, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Copies the DATA section of `file` `copies` times, adding k * stride to every #id (outside
// strings), so the result is one valid file with `copies` times the bars.
std::string Replicate(const std::string& file, std::size_t target_bytes) {
  const std::size_t d0 = file.find("DATA;") + 5;
  const std::size_t d1 = file.rfind("ENDSEC;");
  const std::string head = file.substr(0, d0), data = file.substr(d0, d1 - d0),
                    tail = file.substr(d1);
  const std::size_t copies = target_bytes / data.size() + 1;
  // Ids stay compact, as exporters write them: copy k adds k * (largest id + 1).
  std::uint64_t max_id = 0;
  for (std::size_t i = 0; i + 1 < data.size(); ++i) {
    if (data[i] != '#' || data[i + 1] < '0' || data[i + 1] > '9') continue;
    std::uint64_t id = 0;
    for (std::size_t j = i + 1; j < data.size() && data[j] >= '0' && data[j] <= '9'; ++j) {
      id = id * 10 + static_cast<std::uint64_t>(data[j] - '0');
    }
    max_id = std::max(max_id, id);
  }
  const std::uint64_t stride = max_id + 1;
  std::string out = head;
  out.reserve(target_bytes + data.size() * 2);
  for (std::size_t k = 0; k < copies; ++k) {
    bool in_string = false;
    for (std::size_t i = 0; i < data.size(); ++i) {
      const char c = data[i];
      if (c == '\'') in_string = !in_string;
      if (c == '#' && !in_string && i + 1 < data.size() && data[i + 1] >= '0' && data[i + 1] <= '9') {
        std::size_t j = i + 1;
        std::uint64_t id = 0;
        while (j < data.size() && data[j] >= '0' && data[j] <= '9') id = id * 10 + (data[j++] - '0');
        out += '#';
        out += std::to_string(id + k * stride);
        i = j - 1;
        continue;
      }
      out += c;
    }
  }
  out += tail;
  return out;
}

const std::string& Largest() {
  static const std::string s = SharedIfc("IfcReinforcingBar.ifc");
  return s;
}
const std::string& Generated() {
  static const std::string s = Replicate(SharedIfc("330--reinforcingBar--segfault--augmented.ifc"), 50u << 20);
  return s;
}

long ProcStatusKb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + std::string(key).size());
  }
  return -1;
}

// Peak resident memory while importing `bytes`, above what was resident before (the input
// buffer itself is already resident). Resets the kernel's high-water mark first.
void ReportMemory(const char* label, const std::string& bytes) {
  {
    std::ofstream clear("/proc/self/clear_refs");
    clear << "5";
  }
  const long before = ProcStatusKb("VmRSS:");
  std::size_t bars = 0;
  {
    const auto r = ImportIfc(bytes, label);
    bars = r.cage ? r.cage->bars.size() : 0;
  }
  const long peak = ProcStatusKb("VmHWM:");
  const double file_mb = bytes.size() / 1048576.0;
  const double extra_mb = (peak - before) / 1024.0;
  std::printf("memory %-12s file %8.2f MB, %6zu bars, peak above the input buffer %8.2f MB = %.2f x file size"
              " (with the buffer %.2f x)\n",
              label, file_mb, bars, extra_mb, extra_mb / file_mb, (extra_mb + file_mb) / file_mb);
}

void BM_StepIndex(benchmark::State& state, const std::string* bytes) {
  for (auto _ : state) {
    std::vector<Problem> problems;
    const StepFile f = StepFile::Parse(*bytes, problems);
    benchmark::DoNotOptimize(f.entities().size());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes->size()));
}

void BM_ImportIfc(benchmark::State& state, const std::string* bytes) {
  std::size_t bars = 0;
  for (auto _ : state) {
    const auto r = ImportIfc(*bytes, "bench");
    bars = r.cage ? r.cage->bars.size() : 0;
    benchmark::DoNotOptimize(bars);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes->size()));
  state.counters["bars"] = static_cast<double>(bars);
  state.counters["file_MB"] = bytes->size() / 1048576.0;
}

}  // namespace

int main(int argc, char** argv) {
  if (Largest().empty()) {
    std::printf("ifc bench: shared IFC files not found (set REBARCELL_SHARED_DIR)\n");
    return 1;
  }
  ReportMemory("allplan", Largest());
  ReportMemory("generated", Generated());
  benchmark::RegisterBenchmark("StepIndex/allplan_0.7MB", BM_StepIndex, &Largest())->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("ImportIfc/allplan_0.7MB", BM_ImportIfc, &Largest())->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("StepIndex/generated_50MB", BM_StepIndex, &Generated())->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("ImportIfc/generated_50MB", BM_ImportIfc, &Generated())->Unit(benchmark::kMillisecond);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
