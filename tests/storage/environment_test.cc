// Environment errors and bounds: a lock held by another process turns into kBusy (not a hang, not
// a crash) and leaves nothing half-written; read bounds are enforced; the listener sees every
// commit's events in seq order under concurrent writers.
#include <gtest/gtest.h>

#include <mutex>
#include <thread>

#include "storage/sqlite_connection.h"
#include "storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace rebarcell::storage {
namespace {

using testing::TempDir;

TEST(EnvironmentTest, WriteLockHeldElsewhereGivesBusyAndWritesNothing) {
  TempDir dir;
  const std::string path = dir.File("db.sqlite");
  SqliteOptions o;
  o.path = path;
  o.busy_timeout = std::chrono::milliseconds(200);
  auto store = std::move(OpenSqliteStore(o)).value();
  {
    // Another process (here: another connection) holds the write lock.
    internal::Connection other(path, false, false, 200);
    other.Exec("BEGIN IMMEDIATE");
    auto r = store->AppendEvent("t", "e", "p");
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code, ErrorCode::kBusy) << r.error().message;
    // Reads are not blocked by a writer in WAL mode.
    EXPECT_TRUE(store->LastEventSeq().ok());
    other.Exec("ROLLBACK");
  }
  EXPECT_EQ(store->LastEventSeq()->value(), 0);
  EXPECT_EQ(store->AppendEvent("t", "e", "p")->value(), 1);  // seq 1: the failed write left no gap
}

TEST(EnvironmentTest, ReadBoundsAreEnforced) {
  TempDir dir;
  auto store = testing::OpenOrDie(dir.File("db.sqlite"));
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(store->ReadEventsAfter(EventSeq(0), {}, 10001).error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(store->ReadEventsAfter(EventSeq(0), std::vector<std::string>(65, "t"), 10).error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_TRUE(store->ReadEventsAfter(EventSeq(0), std::vector<std::string>(64, "t"), 10).ok());
  EXPECT_EQ(store->VerifyToken(std::string(10000, 'x')).error().code, ErrorCode::kNotFound);
}

TEST(EnvironmentTest, ListenerGetsEveryEventOnceInSeqOrderUnderConcurrentWriters) {
  TempDir dir;
  auto store = testing::OpenOrDie(dir.File("db.sqlite"));
  ASSERT_NE(store, nullptr);
  std::mutex mu;
  std::vector<std::int64_t> seen;
  store->SetEventListener([&](const std::vector<Event>& events) {
    std::lock_guard lock(mu);
    for (const Event& e : events) seen.push_back(e.seq.value());
  });
  std::vector<std::thread> threads;
  for (int t = 0; t < 3; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 15; ++i) ASSERT_TRUE(store->AppendEvent("t", "e", "p").ok());
    });
  }
  for (auto& t : threads) t.join();
  ASSERT_EQ(seen.size(), 45u);
  for (std::size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], static_cast<std::int64_t>(i + 1));
}

}  // namespace
}  // namespace rebarcell::storage
