// Crash safety: a child process writes in a loop and reports each write on a pipe only after the
// store returned success (after COMMIT); the parent SIGKILLs it at a seeded random moment, then
// reopens the database (quick_check at open) and checks that every acknowledged write is there.
// 20 kills on one database file, bounded to a few seconds each.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <random>
#include <sstream>
#include <thread>

#include "storage/sha256.h"
#include "storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace rebarcell::storage {
namespace {

using std::chrono::milliseconds;
using testing::OpenOrDie;
using testing::SampleUpload;
using testing::TempDir;

constexpr int kBars = 4000;  // enough bars that the child never runs out of twin transitions

// Writes one acknowledgement line; a write of < PIPE_BUF bytes to a pipe is atomic.
void Ack(int fd, const std::string& line) {
  const std::string l = line + "\n";
  if (write(fd, l.data(), l.size()) != static_cast<ssize_t>(l.size())) _exit(3);
}

// The child: opens the store itself (nothing is shared with the parent) and writes forever.
[[noreturn]] void ChildLoop(const std::string& path, ExecutionId execution, int fd, int iteration) {
  SqliteOptions o;
  o.path = path;
  o.read_connections = 1;
  auto opened = OpenSqliteStore(o);
  if (!opened.ok()) _exit(4);
  auto store = std::move(opened).value();
  auto ex = store->GetExecution(execution);
  if (!ex.ok()) _exit(5);
  std::int64_t cell_seq = ex->last_cell_seq;
  for (std::int64_t i = 0;; ++i) {
    const std::string tag = std::to_string(iteration) + "." + std::to_string(i);
    switch (i % 4) {
      case 0: {
        auto r = store->AppendEvent("crash", "it/" + tag, "payload " + tag);
        if (!r.ok()) _exit(6);
        Ack(fd, "E " + std::to_string(r->value()) + " " + tag);
        break;
      }
      case 1: {
        auto r = store->CreateCage("crash " + tag, SampleUpload("upload " + tag));
        if (!r.ok()) _exit(7);
        Ack(fd, "C " + std::to_string(r->id.value()) + " " + tag);
        break;
      }
      case 2: {
        NewJob j;
        j.kind = "plan";
        j.params = tag;
        auto r = store->EnqueueJob(j);
        if (!r.ok()) _exit(8);
        auto c = store->ClaimNextJob("child-" + std::to_string(iteration), milliseconds(60000));
        if (!c.ok()) _exit(9);
        Ack(fd, "J " + std::to_string(r->job.id.value()) + " " + tag);
        break;
      }
      default: {
        // One bar per batch: picked, placed, tied; the bar follows from the cell_seq.
        const std::int64_t bar = cell_seq / 3;
        if (bar >= kBars) _exit(10);
        std::vector<CellEvent> batch;
        const CellEventKind kinds[] = {CellEventKind::kBarPicked, CellEventKind::kBarPlaced,
                                       CellEventKind::kBarTied};
        for (std::int64_t k = cell_seq % 3; k < 3; ++k) {
          CellEvent e;
          e.cell_seq = bar * 3 + k + 1;
          e.kind = kinds[k];
          e.bar = model::RebarId(bar);
          batch.push_back(e);
        }
        auto r = store->IngestCellEvents(execution, batch);
        if (!r.ok()) _exit(11);
        for (const CellEvent& e : batch) Ack(fd, "X " + std::to_string(e.cell_seq) + " " + tag);
        cell_seq = batch.back().cell_seq;
        break;
      }
    }
  }
}

TEST(CrashTest, EveryAcknowledgedWriteSurvivesSigkill) {
  TempDir dir;
  const std::string path = dir.File("db.sqlite");
  ExecutionId execution;
  {
    auto store = OpenOrDie(path);
    ASSERT_NE(store, nullptr);
    auto cage = store->CreateCage("cell cage", SampleUpload()).value();
    NewPlan np;
    np.cage_version = cage.latest.id;
    np.document = "plan";
    for (int b = 0; b < kBars; ++b) np.bars.push_back({model::RebarId(b), 0});
    auto plan = store->InsertPlan(np).value();
    auto program = store->PutProgram(plan.id, ProgramFormat::kJson, "p").value();
    ASSERT_TRUE(store->ApprovePlan(plan.id, plan.content_hash, "eng").ok());
    auto cell = store->EnsureCell("cell-1").value();
    execution = store->StartExecution(program.id, cell.id).value().id;
  }  // closed before any fork

  std::mt19937_64 rng(20261213);  // the seed of the kill points
  std::int64_t acked_total = 0;
  std::vector<std::string> all_acks;
  for (int iteration = 0; iteration < 20; ++iteration) {
    const int delay_ms = 20 + static_cast<int>(rng() % 250);
    SCOPED_TRACE("iteration " + std::to_string(iteration) + ", seed 20261213, kill after " +
                 std::to_string(delay_ms) + " ms");
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      close(fds[0]);
      ChildLoop(path, execution, fds[1], iteration);
    }
    close(fds[1]);
    std::this_thread::sleep_for(milliseconds(delay_ms));
    kill(pid, SIGKILL);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        << "the child stopped by itself with status " << status;
    std::string acks;
    char buf[4096];
    for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) acks.append(buf, n);
    close(fds[0]);

    // Reopen: quick_check runs at open; the previous process's running jobs are requeued.
    auto store = OpenOrDie(path);
    ASSERT_NE(store, nullptr);
    ASSERT_TRUE(store->QuickCheck().ok());
    ASSERT_TRUE(store->RequeueRunningJobs().ok());
    std::istringstream lines(acks);
    std::string kind, tag;
    std::int64_t id = 0;
    std::int64_t max_cell_seq = 0;
    while (lines >> kind >> id >> tag) {
      ++acked_total;
      if (kind == "E") {
        auto e = store->ReadEventsAfter(EventSeq(id - 1), {"crash"}, 1).value();
        ASSERT_FALSE(e.empty()) << "acknowledged event " << id << " is missing";
        EXPECT_EQ(e[0].seq.value(), id);
        EXPECT_EQ(e[0].payload, "payload " + tag);
      } else if (kind == "C") {
        auto c = store->GetCage(CageId(id));
        ASSERT_TRUE(c.ok()) << "acknowledged cage " << id << " is missing";
        EXPECT_EQ(c->latest.content_hash, Sha256Hex("upload " + tag));
      } else if (kind == "J") {
        auto j = store->GetJob(JobId(id));
        ASSERT_TRUE(j.ok()) << "acknowledged job " << id << " is missing";
        EXPECT_EQ(j->params, tag);
      } else if (kind == "X") {
        max_cell_seq = std::max(max_cell_seq, id);
      }
    }
    if (max_cell_seq > 0) {
      auto ex = store->GetExecution(execution).value();
      EXPECT_GE(ex.last_cell_seq, max_cell_seq);
      // A resend of the last acknowledged cell event is recognised, not applied again. The child
      // acknowledges a batch event by event after its commit, so a kill between two acks leaves a
      // picked or placed event last: the resend is the event that cell_seq had.
      const CellEventKind kinds[] = {CellEventKind::kBarPicked, CellEventKind::kBarPlaced,
                                     CellEventKind::kBarTied};
      CellEvent e;
      e.cell_seq = max_cell_seq;
      e.kind = kinds[(max_cell_seq - 1) % 3];
      e.bar = model::RebarId((max_cell_seq - 1) / 3);
      auto r = store->IngestCellEvents(execution, {e}).value();
      EXPECT_EQ(r.duplicates.size(), 1u);
      EXPECT_TRUE(r.applied.empty());
      auto twin = store->GetTwin(ex.cage_version).value();
      EXPECT_EQ(twin.bars[static_cast<std::size_t>(e.bar.value())].state, BarState::kTied);
    }
    EXPECT_EQ(store->CountJobsByState()->running, 0);
  }
  // The kills must have landed while the child was writing, or the test proves nothing.
  EXPECT_GT(acked_total, 20);
  RecordProperty("acknowledged_writes", static_cast<int>(acked_total));
}

}  // namespace
}  // namespace rebarcell::storage
