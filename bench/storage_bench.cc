// Storage throughput with FULL durability (WAL, synchronous=FULL, one fsync per commit):
// batched cell-event ingestion (each batch one transaction that dedups, updates the twin and
// appends an event per cell event), single event appends, job claim/complete, event reads.
#include <benchmark/benchmark.h>
#include <sys/vfs.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "storage/sqlite_store.h"

namespace rebarcell::storage {
namespace {

constexpr long kTmpfsMagic = 0x01021994;

// One database per benchmark run, in $TMPDIR (must be a real disk for the figures to mean
// durability: a tmpfs makes fsync free, and the program says so).
class BenchDb {
 public:
  BenchDb() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "rbc-bench-XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) std::abort();
    dir_ = tmpl;
    struct statfs fs {};
    if (statfs(dir_.c_str(), &fs) == 0 && static_cast<long>(fs.f_type) == kTmpfsMagic) {
      std::fprintf(stderr, "WARNING: %s is on tmpfs: fsync is free, figures overstate\n",
                   dir_.c_str());
    }
    SqliteOptions o;
    o.path = dir_ + "/bench.sqlite";
    auto r = OpenSqliteStore(o);
    if (!r.ok()) {
      std::fprintf(stderr, "open: %s\n", r.error().message.c_str());
      std::abort();
    }
    store_ = std::move(r).value();
  }
  ~BenchDb() {
    store_.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  Store& store() { return *store_; }

 private:
  std::string dir_;
  std::unique_ptr<Store> store_;
};

template <typename T>
T Must(Result<T> r, const char* what) {
  if (!r.ok()) {
    std::fprintf(stderr, "%s: %s\n", what, r.error().message.c_str());
    std::abort();
  }
  return std::move(r).value();
}

// An execution whose single bar is placed and takes (practically) unlimited ties, so every
// benchmark event is a real tie_done twin transition.
ExecutionId PrepareExecution(Store& s) {
  NewCageVersion v;
  v.media_type = "application/json";
  v.original = "{}";
  v.bar_count = 1;
  auto cage = Must(s.CreateCage("bench", v), "cage");
  NewPlan np;
  np.cage_version = cage.latest.id;
  np.document = "plan";
  np.bars = {{model::RebarId(0), 1'000'000'000}};
  auto plan = Must(s.InsertPlan(np), "plan");
  auto program = Must(s.PutProgram(plan.id, ProgramFormat::kJson, "p"), "program");
  Must(s.ApprovePlan(plan.id, plan.content_hash, "bench"), "approve");
  auto cell = Must(s.EnsureCell("cell-1"), "cell");
  auto ex = Must(s.StartExecution(program.id, cell.id), "execution");
  std::vector<CellEvent> start(2);
  start[0].cell_seq = 1;
  start[0].kind = CellEventKind::kBarPicked;
  start[0].bar = model::RebarId(0);
  start[1] = start[0];
  start[1].cell_seq = 2;
  start[1].kind = CellEventKind::kBarPlaced;
  Must(s.IngestCellEvents(ex.id, start), "start");
  return ex.id;
}

void BM_IngestCellEventsBatched(benchmark::State& state) {
  BenchDb db;
  const ExecutionId ex = PrepareExecution(db.store());
  const int batch = static_cast<int>(state.range(0));
  std::int64_t seq = 2;
  std::vector<CellEvent> events(batch);
  for (auto _ : state) {
    for (int i = 0; i < batch; ++i) {
      events[i].cell_seq = ++seq;
      events[i].kind = CellEventKind::kTieDone;
      events[i].bar = model::RebarId(0);
      events[i].tie = model::TieId(seq);
      events[i].payload = "{\"t_s\":1.5}";
    }
    auto r = db.store().IngestCellEvents(ex, events);
    if (!r.ok() || static_cast<int>(r->applied.size()) != batch) {
      state.SkipWithError("ingest failed");
      break;
    }
  }
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["events_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * batch), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_IngestCellEventsBatched)->Arg(1)->Arg(10)->Arg(50)->Arg(200)->UseRealTime()->MinTime(1.0);

// A resent batch: every event is recognised as a duplicate (no twin change, nothing appended).
void BM_IngestResentBatch(benchmark::State& state) {
  BenchDb db;
  const ExecutionId ex = PrepareExecution(db.store());
  std::vector<CellEvent> events(50);
  for (int i = 0; i < 50; ++i) {
    events[i].cell_seq = 3 + i;
    events[i].kind = CellEventKind::kTieDone;
    events[i].bar = model::RebarId(0);
    events[i].tie = model::TieId(i);
  }
  Must(db.store().IngestCellEvents(ex, events), "first");
  for (auto _ : state) {
    auto r = db.store().IngestCellEvents(ex, events);
    if (!r.ok() || r->duplicates.size() != 50) {
      state.SkipWithError("resend failed");
      break;
    }
  }
  state.counters["events_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * 50), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_IngestResentBatch)->UseRealTime()->MinTime(1.0);

void BM_AppendEventOnePerCommit(benchmark::State& state) {
  BenchDb db;
  for (auto _ : state) {
    if (!db.store().AppendEvent("bench", "e/1", "{\"n\":1}").ok()) {
      state.SkipWithError("append failed");
      break;
    }
  }
  state.counters["commits_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_AppendEventOnePerCommit)->UseRealTime()->MinTime(1.0);

// Enqueue, claim, complete: three durable commits per job.
void BM_JobEnqueueClaimComplete(benchmark::State& state) {
  BenchDb db;
  NewJob j;
  j.kind = "plan";
  j.params = "{}";
  for (auto _ : state) {
    auto id = db.store().EnqueueJob(j);
    auto c = db.store().ClaimNextJob("w", std::chrono::seconds(30));
    if (!id.ok() || !c.ok() || !c->has_value() ||
        !db.store().CompleteJob(id->job.id, "w", "", std::nullopt).ok()) {
      state.SkipWithError("job failed");
      break;
    }
  }
  state.counters["jobs_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_JobEnqueueClaimComplete)->UseRealTime()->MinTime(1.0);

// Reading the log from a random position (a WebSocket client resuming), page size = arg.
void BM_ReadEventsAfter(benchmark::State& state) {
  BenchDb db;
  const ExecutionId ex = PrepareExecution(db.store());
  std::int64_t seq = 2;
  for (int b = 0; b < 100; ++b) {  // 20 000 events, in batches
    std::vector<CellEvent> events(200);
    for (auto& e : events) {
      e.cell_seq = ++seq;
      e.kind = CellEventKind::kTieDone;
      e.bar = model::RebarId(0);
      e.tie = model::TieId(seq);
    }
    Must(db.store().IngestCellEvents(ex, events), "fill");
  }
  const std::int64_t last = Must(db.store().LastEventSeq(), "last").value();
  const int limit = static_cast<int>(state.range(0));
  const std::vector<std::string> topics =
      state.range(1) != 0 ? std::vector<std::string>{"twin"} : std::vector<std::string>{};
  std::uint64_t x = 88172645463325252ull;  // xorshift: a fixed sequence of start positions
  std::int64_t read = 0;
  for (auto _ : state) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    const std::int64_t after = static_cast<std::int64_t>(x % static_cast<std::uint64_t>(last - limit));
    auto r = db.store().ReadEventsAfter(EventSeq(after), topics, limit);
    if (!r.ok()) {
      state.SkipWithError("read failed");
      break;
    }
    read += static_cast<std::int64_t>(r->size());
  }
  state.counters["events_per_s"] =
      benchmark::Counter(static_cast<double>(read), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReadEventsAfter)->Args({100, 0})->Args({1000, 0})->Args({1000, 1})->UseRealTime();

}  // namespace
}  // namespace rebarcell::storage

BENCHMARK_MAIN();
