// Several writer threads (and a second Store on the same file, as a CLI next to the server would
// be) against readers: every write commits once, event seqs are strictly increasing with no gap,
// a job is claimed by exactly one worker. Bounded: a few hundred durable commits.
#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <set>
#include <thread>

#include "storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace rebarcell::storage {
namespace {

using std::chrono::seconds;
using testing::OpenOrDie;
using testing::TempDir;

TEST(ConcurrencyTest, WritersFromSeveralThreadsAndTwoStoresSerializeWithoutGaps) {
  TempDir dir;
  const std::string path = dir.File("db.sqlite");
  auto a = OpenOrDie(path);
  auto b = OpenOrDie(path);  // a second handle on the same file: file locks, busy_timeout
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  constexpr int kThreads = 4;
  constexpr int kJobsPerThread = 8;
  constexpr int kEventsPerThread = 20;

  std::atomic<bool> stop{false};
  std::atomic<int> reader_failures{0};
  std::mutex mu;
  std::set<std::int64_t> claimed;
  std::vector<std::string> errors;

  auto record_error = [&](const std::string& what) {
    std::lock_guard lock(mu);
    errors.push_back(what);
  };

  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      Store& s = t % 2 == 0 ? *a : *b;
      const std::string worker = "w" + std::to_string(t);
      for (int i = 0; i < kJobsPerThread; ++i) {
        NewJob j;
        j.kind = "plan";
        j.params = worker;
        if (auto r = s.EnqueueJob(j); !r.ok()) record_error(r.error().message);
      }
      for (int i = 0; i < kEventsPerThread; ++i) {
        if (auto r = s.AppendEvent("t" + std::to_string(t), worker, std::to_string(i)); !r.ok()) {
          record_error(r.error().message);
        }
      }
      for (;;) {
        auto r = s.ClaimNextJob(worker, seconds(60));
        if (!r.ok()) {
          record_error(r.error().message);
          break;
        }
        if (!r->has_value()) break;
        std::lock_guard lock(mu);
        if (!claimed.insert((*r)->id.value()).second) {
          errors.push_back("job claimed twice: " + std::to_string((*r)->id.value()));
        }
      }
    });
  }
  // Readers: every read sees a contiguous, strictly increasing run of seqs from its cursor.
  std::vector<std::thread> readers;
  for (int r = 0; r < 2; ++r) {
    readers.emplace_back([&, r] {
      Store& s = r == 0 ? *a : *b;
      std::int64_t cursor = 0;
      while (!stop.load()) {
        auto events = s.ReadEventsAfter(EventSeq(cursor), {}, 50);
        if (!events.ok()) {
          ++reader_failures;
          continue;
        }
        for (const Event& e : *events) {
          if (e.seq.value() != cursor + 1) ++reader_failures;
          cursor = e.seq.value();
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  stop = true;
  for (auto& t : readers) t.join();

  EXPECT_TRUE(errors.empty()) << errors.front();
  EXPECT_EQ(reader_failures.load(), 0);
  EXPECT_EQ(static_cast<int>(claimed.size()), kThreads * kJobsPerThread);
  // Every commit appended exactly its events: enqueue + claim per job, plus the plain ones.
  const std::int64_t expected = kThreads * (2 * kJobsPerThread + kEventsPerThread);
  auto all = a->ReadEventsAfter(EventSeq(0), {}, 10000).value();
  ASSERT_EQ(static_cast<std::int64_t>(all.size()), expected);
  for (std::size_t i = 0; i < all.size(); ++i) {
    ASSERT_EQ(all[i].seq.value(), static_cast<std::int64_t>(i + 1));
  }
  // Per writer, its own events appear in the order it wrote them.
  for (int t = 0; t < kThreads; ++t) {
    auto mine = b->ReadEventsAfter(EventSeq(0), {"t" + std::to_string(t)}, 1000).value();
    ASSERT_EQ(static_cast<int>(mine.size()), kEventsPerThread);
    for (int i = 0; i < kEventsPerThread; ++i) EXPECT_EQ(mine[i].payload, std::to_string(i));
  }
  EXPECT_EQ(a->CountJobsByState()->running, kThreads * kJobsPerThread);
  EXPECT_TRUE(a->QuickCheck().ok());
}

TEST(ConcurrencyTest, ConcurrentApprovalsOfOnePlanHaveOneWinner) {
  TempDir dir;
  auto store = OpenOrDie(dir.File("db.sqlite"));
  ASSERT_NE(store, nullptr);
  auto cage = store->CreateCage("c", testing::SampleUpload()).value();
  NewPlan np;
  np.cage_version = cage.latest.id;
  np.document = "doc";
  auto plan = store->InsertPlan(np).value();
  std::atomic<int> wins{0};
  std::atomic<int> conflicts{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      auto r = store->ApprovePlan(plan.id, plan.content_hash, "eng" + std::to_string(t));
      if (r.ok()) {
        ++wins;
      } else if (r.error().code == ErrorCode::kConflict) {
        ++conflicts;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(wins.load(), 1);
  EXPECT_EQ(conflicts.load(), 3);
}

}  // namespace
}  // namespace rebarcell::storage
