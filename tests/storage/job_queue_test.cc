// The durable job queue: claim, lease, renew, expiry and requeue, attempts, cancellation,
// idempotency, start-up requeue, progress events. Time comes from a manual clock.
#include <gtest/gtest.h>

#include "storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace rebarcell::storage {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
using testing::ManualClock;
using testing::OpenOrDie;
using testing::SampleUpload;
using testing::TempDir;

class JobQueueTest : public ::testing::Test {
 protected:
  void SetUp() override {
    store_ = OpenOrDie(dir_.File("db.sqlite"), clock_.AsClock());
    ASSERT_NE(store_, nullptr);
  }
  JobId Enqueue(const std::string& kind = "plan", int max_attempts = 3) {
    NewJob j;
    j.kind = kind;
    j.params = "{\"seed\":7}";
    j.max_attempts = max_attempts;
    return store_->EnqueueJob(j).value().job.id;
  }
  std::vector<std::string> JobEventTypes(JobId id) {
    std::vector<std::string> out;
    for (const Event& e : store_->ReadEventsAfter(EventSeq(0), {"job"}, 1000).value()) {
      if (e.entity != "job/" + std::to_string(id.value())) continue;
      const auto p = e.payload.find("\"type\":\"");
      out.push_back(e.payload.substr(p + 8, e.payload.find('"', p + 8) - p - 8));
    }
    return out;
  }

  TempDir dir_;
  ManualClock clock_;
  std::unique_ptr<Store> store_;
};

TEST_F(JobQueueTest, LifecycleQueuedRunningSucceeded) {
  const JobId id = Enqueue();
  auto queued = store_->GetJob(id).value();
  EXPECT_EQ(queued.state, JobState::kQueued);
  EXPECT_EQ(queued.params, "{\"seed\":7}");
  EXPECT_EQ(queued.attempts, 0);

  auto claimed = store_->ClaimNextJob("w1", seconds(30)).value();
  ASSERT_TRUE(claimed.has_value());
  EXPECT_EQ(claimed->id, id);
  EXPECT_EQ(claimed->state, JobState::kRunning);
  EXPECT_EQ(claimed->attempts, 1);
  EXPECT_EQ(claimed->lease_owner, "w1");
  EXPECT_EQ(claimed->lease_expires_at, clock_.Now() + seconds(30));
  EXPECT_FALSE(store_->ClaimNextJob("w2", seconds(30))->has_value());  // nothing else queued

  auto seq = store_->UpdateJobProgress(id, "w1", {3, 10, "bar 3", {}}).value();
  auto ev = store_->ReadEventsAfter(EventSeq(seq.value() - 1), {}, 1).value();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_NE(ev[0].payload.find("\"done\":3"), std::string::npos) << ev[0].payload;
  EXPECT_EQ(store_->GetJob(id)->progress.note, "bar 3");

  auto done = store_->CompleteJob(id, "w1", "{\"ok\":1}", std::nullopt).value();
  EXPECT_EQ(done.state, JobState::kSucceeded);
  EXPECT_EQ(done.result, "{\"ok\":1}");
  EXPECT_FALSE(done.lease_owner.has_value());
  EXPECT_EQ(done.finished_at, clock_.Now());
  EXPECT_EQ(JobEventTypes(id), (std::vector<std::string>{"job.queued", "job.running",
                                                         "job.progress", "job.succeeded"}));
  auto counts = store_->CountJobsByState().value();
  EXPECT_EQ(counts.succeeded, 1);
  EXPECT_EQ(counts.queued, 0);
}

TEST_F(JobQueueTest, ClaimsOldestFirstAndFiltersByKind) {
  const JobId a = Enqueue("plan");
  const JobId b = Enqueue("export");
  const JobId c = Enqueue("plan");
  EXPECT_EQ(store_->ClaimNextJob("w", seconds(1), {"export"})->value().id, b);
  EXPECT_EQ(store_->ClaimNextJob("w", seconds(1))->value().id, a);
  EXPECT_EQ(store_->ClaimNextJob("w", seconds(1), {"plan", "x"})->value().id, c);
  EXPECT_EQ(store_->ClaimNextJob("", seconds(1)).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(store_->ClaimNextJob("w", milliseconds(0)).error().code, ErrorCode::kInvalidArgument);
}

TEST_F(JobQueueTest, ExpiredLeaseIsRequeuedAndTheOldWorkerLosesIt) {
  const JobId id = Enqueue();
  ASSERT_TRUE(store_->ClaimNextJob("w1", seconds(10)).ok());
  clock_.Advance(seconds(9));
  EXPECT_TRUE(store_->RequeueExpiredLeases()->empty());  // not yet expired
  auto renewed = store_->RenewLease(id, "w1", seconds(10)).value();
  EXPECT_EQ(renewed.expires_at, clock_.Now() + seconds(10));
  EXPECT_FALSE(renewed.cancel_requested);
  clock_.Advance(seconds(9));
  EXPECT_TRUE(store_->RequeueExpiredLeases()->empty());  // the renewal moved the expiry
  clock_.Advance(seconds(1));                              // now == expiry: expired
  auto rescued = store_->RequeueExpiredLeases().value();
  ASSERT_EQ(rescued.size(), 1u);
  EXPECT_EQ(rescued[0], id);
  auto job = store_->GetJob(id).value();
  EXPECT_EQ(job.state, JobState::kQueued);
  EXPECT_FALSE(job.lease_owner.has_value());
  EXPECT_NE(job.error.find("w1"), std::string::npos);

  // The old worker can neither renew, report progress, nor complete.
  EXPECT_EQ(store_->RenewLease(id, "w1", seconds(10)).error().code, ErrorCode::kLeaseLost);
  EXPECT_EQ(store_->UpdateJobProgress(id, "w1", {}).error().code, ErrorCode::kLeaseLost);
  EXPECT_EQ(store_->CompleteJob(id, "w1", "", std::nullopt).error().code, ErrorCode::kLeaseLost);

  // Another worker takes it over (attempt 2) and the first still cannot touch it.
  auto again = store_->ClaimNextJob("w2", seconds(10)).value();
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->attempts, 2);
  auto lost = store_->CompleteJob(id, "w1", "", std::nullopt);
  ASSERT_FALSE(lost.ok());
  EXPECT_NE(lost.error().message.find("w2"), std::string::npos);
  EXPECT_TRUE(store_->CompleteJob(id, "w2", "r", std::nullopt).ok());
}

TEST_F(JobQueueTest, JobFailsAfterMaxAttemptsOfExpiredLeases) {
  const JobId id = Enqueue("plan", 2);
  for (int attempt = 1; attempt <= 2; ++attempt) {
    auto c = store_->ClaimNextJob("w", seconds(5)).value();
    ASSERT_TRUE(c.has_value()) << "attempt " << attempt;
    EXPECT_EQ(c->attempts, attempt);
    clock_.Advance(seconds(5));
    ASSERT_EQ(store_->RequeueExpiredLeases()->size(), 1u);
  }
  auto job = store_->GetJob(id).value();
  EXPECT_EQ(job.state, JobState::kFailed);
  EXPECT_NE(job.error.find("gave up after 2 attempts"), std::string::npos) << job.error;
  EXPECT_TRUE(job.finished_at.has_value());
  EXPECT_FALSE(store_->ClaimNextJob("w", seconds(5))->has_value());
}

TEST_F(JobQueueTest, FailJobRetriesWhileAttemptsRemain) {
  const JobId id = Enqueue("plan", 2);
  ASSERT_TRUE(store_->ClaimNextJob("w", seconds(5)).ok());
  EXPECT_EQ(store_->FailJob(id, "w", "transient", true)->state, JobState::kQueued);
  ASSERT_TRUE(store_->ClaimNextJob("w", seconds(5)).ok());
  auto failed = store_->FailJob(id, "w", "still broken", true).value();
  EXPECT_EQ(failed.state, JobState::kFailed);
  EXPECT_EQ(failed.error, "still broken");
  const JobId other = Enqueue();
  ASSERT_TRUE(store_->ClaimNextJob("w", seconds(5)).ok());
  EXPECT_EQ(store_->FailJob(other, "w", "no path", false)->state, JobState::kFailed);
}

TEST_F(JobQueueTest, CancelIsImmediateForQueuedAndCooperativeForRunning) {
  const JobId queued = Enqueue();
  auto c = store_->CancelJob(queued).value();
  EXPECT_EQ(c.state, JobState::kCancelled);
  EXPECT_FALSE(store_->ClaimNextJob("w", seconds(5))->has_value());

  const JobId running = Enqueue();
  ASSERT_TRUE(store_->ClaimNextJob("w", seconds(5)).ok());
  auto flagged = store_->CancelJob(running).value();
  EXPECT_EQ(flagged.state, JobState::kRunning);
  EXPECT_TRUE(flagged.cancel_requested);
  EXPECT_TRUE(store_->RenewLease(running, "w", seconds(5))->cancel_requested);
  auto done = store_->FinishCancelledJob(running, "w").value();
  EXPECT_EQ(done.state, JobState::kCancelled);
  // Cancelling a finished job changes nothing.
  EXPECT_EQ(store_->CancelJob(running)->state, JobState::kCancelled);
  EXPECT_EQ(store_->CancelJob(JobId(999)).error().code, ErrorCode::kNotFound);
  EXPECT_EQ(JobEventTypes(running),
            (std::vector<std::string>{"job.queued", "job.running", "job.cancel_requested",
                                      "job.cancelled"}));
}

TEST_F(JobQueueTest, CancelRequestedJobWhoseWorkerDiedEndsCancelled) {
  const JobId id = Enqueue();
  ASSERT_TRUE(store_->ClaimNextJob("w", seconds(5)).ok());
  ASSERT_TRUE(store_->CancelJob(id).ok());
  clock_.Advance(seconds(6));
  ASSERT_EQ(store_->RequeueExpiredLeases()->size(), 1u);
  EXPECT_EQ(store_->GetJob(id)->state, JobState::kCancelled);
}

TEST_F(JobQueueTest, StartupRequeuesEveryRunningJobWhateverItsLease) {
  const JobId a = Enqueue();
  const JobId b = Enqueue();
  const JobId c = Enqueue();
  ASSERT_TRUE(store_->ClaimNextJob("w1", std::chrono::hours(1)).ok());
  ASSERT_TRUE(store_->ClaimNextJob("w2", std::chrono::hours(1)).ok());
  // A restart: close and reopen the database.
  store_.reset();
  store_ = OpenOrDie(dir_.File("db.sqlite"), clock_.AsClock());
  ASSERT_NE(store_, nullptr);
  EXPECT_EQ(store_->GetJob(a)->state, JobState::kRunning);  // opening alone requeues nothing
  auto rescued = store_->RequeueRunningJobs().value();
  EXPECT_EQ(rescued, (std::vector<JobId>{a, b}));
  EXPECT_EQ(store_->GetJob(a)->state, JobState::kQueued);
  EXPECT_EQ(store_->GetJob(c)->state, JobState::kQueued);
  EXPECT_EQ(store_->ClaimNextJob("w3", seconds(5))->value().id, a);
}

TEST_F(JobQueueTest, IdempotencyKeyReturnsTheSameJob) {
  auto cage = store_->CreateCage("c", SampleUpload()).value();
  NewJob j;
  j.kind = "plan";
  j.cage = cage.id;
  j.idempotency = IdempotencyKey{"POST /api/v1/cages/{id}/plans", "key-1", "hash-a"};
  auto first = store_->EnqueueJob(j).value();
  EXPECT_TRUE(first.created);
  auto second = store_->EnqueueJob(j).value();
  EXPECT_FALSE(second.created);
  EXPECT_EQ(second.job.id, first.job.id);
  j.idempotency->request_hash = "hash-b";
  auto reused = store_->EnqueueJob(j);
  ASSERT_FALSE(reused.ok());
  EXPECT_EQ(reused.error().code, ErrorCode::kConflict);
  j.idempotency->route = "POST /other";  // unique per route
  EXPECT_TRUE(store_->EnqueueJob(j)->created);
  EXPECT_EQ(store_->ListJobsForCage(cage.id, 10)->size(), 2u);
  NewJob missing;
  missing.kind = "plan";
  missing.cage = CageId(12345);
  EXPECT_EQ(store_->EnqueueJob(missing).error().code, ErrorCode::kNotFound);
}

TEST_F(JobQueueTest, CompleteJobRecordsThePlanItProduced) {
  auto cage = store_->CreateCage("c", SampleUpload()).value();
  NewJob nj;
  nj.kind = "plan";
  nj.cage = cage.id;
  const JobId id = store_->EnqueueJob(nj)->job.id;
  ASSERT_TRUE(store_->ClaimNextJob("w", seconds(5)).ok());
  NewPlan np;
  np.cage_version = cage.latest.id;
  np.job = id;
  np.document = "d";
  auto plan = store_->InsertPlan(np).value();
  EXPECT_EQ(store_->CompleteJob(id, "w", "", PlanId(999)).error().code, ErrorCode::kNotFound);
  auto done = store_->CompleteJob(id, "w", "", plan.id).value();
  EXPECT_EQ(done.result_plan, plan.id);
  EXPECT_EQ(store_->GetPlan(plan.id)->job, id);
}

}  // namespace
}  // namespace rebarcell::storage
