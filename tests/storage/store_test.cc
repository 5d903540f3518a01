// The Store's repositories: cages, cells, plans, approvals, programs, executions, twin, events,
// tokens, idempotency keys (jobs: job_queue_test.cc; migrations, concurrency, crashes: their own).
#include <gtest/gtest.h>

#include <fstream>

#include "storage/sha256.h"
#include "storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace rebarcell::storage {
namespace {

using testing::ManualClock;
using testing::OpenOrDie;
using testing::SampleUpload;
using testing::TempDir;

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    store_ = OpenOrDie(dir_.File("db.sqlite"), clock_.AsClock());
    ASSERT_NE(store_, nullptr);
  }

  // A cage with an approved plan of bars 0..n-1 (ties_total 2 each), a json program, a cell.
  struct Fixture {
    Cage cage;
    Plan plan;
    Program program;
    Cell cell;
  };
  Fixture MakeApproved(int n = 3) {
    Fixture f;
    f.cage = store_->CreateCage("cage", SampleUpload()).value();
    NewPlan np;
    np.cage_version = f.cage.latest.id;
    np.document = "{\"plan\":" + std::to_string(n) + "}";
    np.report = "{}";
    for (int i = 0; i < n; ++i) np.bars.push_back({model::RebarId(i), 2});
    f.plan = store_->InsertPlan(np).value();
    f.program = store_->PutProgram(f.plan.id, ProgramFormat::kJson, "{\"program\":1}").value();
    EXPECT_TRUE(store_->ApprovePlan(f.plan.id, f.plan.content_hash, "alice").ok());
    f.cell = store_->EnsureCell("cell-1").value();
    return f;
  }

  // An unapproved plan with the document "doc" of a new cage "c".
  Plan InsertDocPlan() {
    auto cage = store_->CreateCage("c", SampleUpload()).value();
    NewPlan np;
    np.cage_version = cage.latest.id;
    np.document = "doc";
    return store_->InsertPlan(np).value();
  }

  TempDir dir_;
  ManualClock clock_;
  std::unique_ptr<Store> store_;
};

TEST_F(StoreTest, OpensWithSchemaAtLatestAndPassesQuickCheck) {
  EXPECT_EQ(store_->SchemaVersion().value(), LatestSchemaVersion());
  EXPECT_TRUE(store_->QuickCheck().ok());
}

TEST_F(StoreTest, CageKeepsOriginalBytesExactlyAndHashesThem) {
  std::string bytes("IFC\0\xff\x01 binary", 14);
  auto cage = store_->CreateCage("wall W1", SampleUpload(bytes, 7)).value();
  EXPECT_EQ(cage.name, "wall W1");
  EXPECT_EQ(cage.latest.version, 1);
  EXPECT_EQ(cage.latest.content_hash, Sha256Hex(bytes));
  EXPECT_EQ(cage.latest.original_size, 14);
  EXPECT_EQ(cage.latest.bar_count, 7);
  EXPECT_EQ(cage.created_at, clock_.Now());
  auto content = store_->GetCageContent(cage.latest.id).value();
  EXPECT_EQ(content.original, bytes);
  EXPECT_EQ(content.cage_document, "{\"cage\":true}");
  auto got = store_->GetCage(cage.id).value();
  EXPECT_EQ(got.latest.import_report, "{\"warnings\":[]}");
  EXPECT_EQ(got.latest.media_type, "application/json");
}

TEST_F(StoreTest, CageVersionsCountUpAndLatestIsReturned) {
  auto cage = store_->CreateCage("c", SampleUpload("a")).value();
  auto v2 = store_->AddCageVersion(cage.id, SampleUpload("b")).value();
  EXPECT_EQ(v2.version, 2);
  EXPECT_EQ(store_->GetCage(cage.id)->latest.id, v2.id);
  auto versions = store_->ListCageVersions(cage.id).value();
  ASSERT_EQ(versions.size(), 2u);
  EXPECT_EQ(versions[0].version, 1);
  EXPECT_EQ(versions[1].content_hash, Sha256Hex("b"));
  EXPECT_EQ(store_->AddCageVersion(CageId(999), SampleUpload()).error().code,
            ErrorCode::kNotFound);
}

TEST_F(StoreTest, RefusesBadCageInputWithAClearMessage) {
  auto r = store_->CreateCage("", SampleUpload());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("cage name"), std::string::npos);
  auto v = SampleUpload();
  v.media_type = "";
  EXPECT_EQ(store_->CreateCage("x", v).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(store_->GetCage(CageId(42)).error().code, ErrorCode::kNotFound);
}

TEST_F(StoreTest, ListCagesPagesNewestFirstWithoutOverlap) {
  std::vector<CageId> ids;
  for (int i = 0; i < 7; ++i) {
    ids.push_back(store_->CreateCage("c" + std::to_string(i), SampleUpload()).value().id);
  }
  std::vector<CageId> seen;
  std::optional<CageId> cursor;
  int pages = 0;
  do {
    auto page = store_->ListCages(cursor, 3).value();
    for (const Cage& c : page.items) seen.push_back(c.id);
    cursor = page.next_cursor;
    ++pages;
  } while (cursor);
  EXPECT_EQ(pages, 3);
  std::vector<CageId> expected(ids.rbegin(), ids.rend());
  EXPECT_EQ(seen, expected);
  EXPECT_EQ(store_->ListCages(std::nullopt, 0).error().code, ErrorCode::kInvalidArgument);
}

TEST_F(StoreTest, DeleteCageRefusedWhileAPlanIsApproved) {
  Fixture f = MakeApproved();
  auto r = store_->DeleteCage(f.cage.id);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInUse);
  EXPECT_NE(r.error().message.find("approved"), std::string::npos);
  EXPECT_TRUE(store_->GetCage(f.cage.id).ok());
}

TEST_F(StoreTest, DeleteCageRemovesUnapprovedPlansAndFinishedJobs) {
  auto cage = store_->CreateCage("c", SampleUpload()).value();
  NewPlan np;
  np.cage_version = cage.latest.id;
  np.document = "p";
  np.bars = {{model::RebarId(0), 1}};
  auto plan = store_->InsertPlan(np).value();
  ASSERT_TRUE(store_->PutProgram(plan.id, ProgramFormat::kRapid, "MODULE m").ok());
  NewJob nj;
  nj.kind = "plan";
  nj.cage = cage.id;
  auto job = store_->EnqueueJob(nj).value().job;
  // A queued job keeps the cage.
  EXPECT_EQ(store_->DeleteCage(cage.id).error().code, ErrorCode::kInUse);
  ASSERT_TRUE(store_->CancelJob(job.id).ok());
  ASSERT_TRUE(store_->DeleteCage(cage.id).ok());
  EXPECT_EQ(store_->GetCage(cage.id).error().code, ErrorCode::kNotFound);
  EXPECT_EQ(store_->GetPlan(plan.id).error().code, ErrorCode::kNotFound);
  EXPECT_EQ(store_->GetJob(job.id).error().code, ErrorCode::kNotFound);
  EXPECT_EQ(store_->GetTwin(cage.latest.id).error().code, ErrorCode::kNotFound);
  EXPECT_TRUE(store_->QuickCheck().ok());
}

TEST_F(StoreTest, PlanContentHashIsSha256OfDocumentAndTwinIsSeeded) {
  auto cage = store_->CreateCage("c", SampleUpload()).value();
  NewPlan np;
  np.cage_version = cage.latest.id;
  np.document = "{\"segments\":[]}";
  np.report = "{\"ok\":true}";
  np.bars = {{model::RebarId(4), 3}, {model::RebarId(2), 0}};
  auto plan = store_->InsertPlan(np).value();
  EXPECT_EQ(plan.content_hash, Sha256Hex(np.document));
  auto got = store_->GetPlan(plan.id).value();
  EXPECT_EQ(got.document, np.document);
  EXPECT_EQ(got.report, np.report);
  EXPECT_EQ(got.cage, cage.id);
  EXPECT_FALSE(got.approval.has_value());
  auto twin = store_->GetTwin(cage.latest.id).value();
  ASSERT_EQ(twin.bars.size(), 2u);
  EXPECT_EQ(twin.bars[0].bar, model::RebarId(2));
  EXPECT_EQ(twin.bars[1].state, BarState::kPlanned);
  EXPECT_EQ(twin.bars[1].ties_total, 3);
  EXPECT_FALSE(twin.current_execution.has_value());
  np.bars.push_back({model::RebarId(4), 1});  // repeated bar id
  EXPECT_EQ(store_->InsertPlan(np).error().code, ErrorCode::kInvalidArgument);
}

TEST_F(StoreTest, ApprovalIsACompareAndSetOnTheContentHash) {
  auto cage = store_->CreateCage("c", SampleUpload()).value();
  NewPlan np;
  np.cage_version = cage.latest.id;
  np.document = "doc";
  np.bars = {{model::RebarId(0), 1}};
  auto plan = store_->InsertPlan(np).value();
  auto stale = store_->ApprovePlan(plan.id, Sha256Hex("other"), "bob");
  ASSERT_FALSE(stale.ok());
  EXPECT_EQ(stale.error().code, ErrorCode::kStale);
  auto ok = store_->ApprovePlan(plan.id, plan.content_hash, "alice").value();
  EXPECT_EQ(ok.approved_by, "alice");
  EXPECT_EQ(ok.plan_hash, plan.content_hash);
  EXPECT_EQ(ok.approved_at, clock_.Now());
  auto again = store_->ApprovePlan(plan.id, plan.content_hash, "bob");
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().code, ErrorCode::kConflict);
  EXPECT_NE(again.error().message.find("alice"), std::string::npos);
  EXPECT_EQ(store_->GetPlan(plan.id)->approval->approved_by, "alice");
  EXPECT_EQ(store_->GetTwin(cage.latest.id)->bars[0].state, BarState::kApproved);
  EXPECT_EQ(store_->ApprovePlan(PlanId(77), plan.content_hash, "x").error().code,
            ErrorCode::kNotFound);
}

TEST_F(StoreTest, ApprovedProgramIsImmutable) {
  auto plan = InsertDocPlan();
  auto p1 = store_->PutProgram(plan.id, ProgramFormat::kBvbs, "v1").value();
  auto p2 = store_->PutProgram(plan.id, ProgramFormat::kBvbs, "v2").value();  // unapproved: ok
  EXPECT_EQ(p2.content, "v2");
  ASSERT_TRUE(store_->ApprovePlan(plan.id, plan.content_hash, "a").ok());
  EXPECT_EQ(store_->PutProgram(plan.id, ProgramFormat::kBvbs, "v3").error().code,
            ErrorCode::kConflict);
  auto same = store_->PutProgram(plan.id, ProgramFormat::kBvbs, "v2").value();
  EXPECT_EQ(same.id, p2.id);
  EXPECT_EQ(store_->GetProgram(plan.id, ProgramFormat::kBvbs)->content, "v2");
  EXPECT_EQ(store_->GetProgram(plan.id, ProgramFormat::kRapid).error().code, ErrorCode::kNotFound);
  (void)p1;
}

// ApprovePlanWithPrograms answers with each stored program's id and SHA-256, as GetProgram
// reads them back, in the order given.
TEST_F(StoreTest, ApprovalWithProgramsAnswersWithTheStoredProgramsAndTheirHashes) {
  auto plan = InsertDocPlan();
  const std::string big(3 * 1000 * 1000 + 7, 'x');
  auto approved = store_->ApprovePlanWithPrograms(
      plan.id, plan.content_hash, "alice", {{ProgramFormat::kRapid, "MODULE m"}, {ProgramFormat::kJson, big}});
  ASSERT_TRUE(approved.ok()) << approved.error().message;
  EXPECT_EQ(approved->approval.approved_by, "alice");
  ASSERT_EQ(approved->programs.size(), 2u);
  EXPECT_EQ(approved->programs[0].format, ProgramFormat::kRapid);
  EXPECT_EQ(approved->programs[1].format, ProgramFormat::kJson);
  for (const StoredProgram& p : approved->programs) {
    auto stored = store_->GetProgram(plan.id, p.format).value();
    EXPECT_EQ(stored.id, p.id);
    EXPECT_EQ(stored.content_hash, p.content_hash);
    EXPECT_EQ(Sha256Hex(stored.content), p.content_hash);
  }
  EXPECT_EQ(store_->GetProgram(plan.id, ProgramFormat::kJson)->content, big);
}

TEST_F(StoreTest, NextProgramIsOldestApprovedWithoutExecution) {
  Fixture f = MakeApproved();
  auto next = store_->NextProgramForCell(f.cell.id, ProgramFormat::kJson).value();
  ASSERT_TRUE(next.has_value());
  EXPECT_EQ(next->id, f.program.id);
  EXPECT_EQ(next->content, "{\"program\":1}");
  // Without its content: the same program, the content not read.
  auto named = store_->NextProgramForCell(f.cell.id, ProgramFormat::kJson, false).value();
  ASSERT_TRUE(named.has_value());
  EXPECT_EQ(named->id, f.program.id);
  EXPECT_EQ(named->content_hash, next->content_hash);
  EXPECT_TRUE(named->content.empty());
  EXPECT_FALSE(store_->NextProgramForCell(f.cell.id, ProgramFormat::kRapid)->has_value());
  auto ex = store_->StartExecution(f.program.id, f.cell.id).value();
  EXPECT_EQ(ex.state, ExecutionState::kRunning);
  EXPECT_EQ(ex.plan, f.plan.id);
  EXPECT_FALSE(store_->NextProgramForCell(f.cell.id, ProgramFormat::kJson)->has_value());
  // One running execution per cell.
  EXPECT_EQ(store_->StartExecution(f.program.id, f.cell.id).error().code, ErrorCode::kConflict);
}

TEST_F(StoreTest, ExecutionNeedsAnApprovedPlan) {
  auto plan = InsertDocPlan();
  auto program = store_->PutProgram(plan.id, ProgramFormat::kJson, "p").value();
  auto cell = store_->EnsureCell("c1").value();
  EXPECT_EQ(store_->StartExecution(program.id, cell.id).error().code, ErrorCode::kInvalidState);
}

TEST_F(StoreTest, CellEventsUpdateTheTwinAndResendsAreRecognised) {
  Fixture f = MakeApproved(2);
  auto ex = store_->StartExecution(f.program.id, f.cell.id).value();
  auto bar = [](std::int64_t seq, CellEventKind k, int b, std::optional<int> tie = {}) {
    CellEvent e;
    e.cell_seq = seq;
    e.kind = k;
    e.bar = model::RebarId(b);
    if (tie) e.tie = model::TieId(*tie);
    return e;
  };
  std::vector<CellEvent> batch = {bar(1, CellEventKind::kBarPicked, 0),
                                  bar(2, CellEventKind::kBarPlaced, 0),
                                  bar(3, CellEventKind::kTieDone, 0, 10)};
  auto r1 = store_->IngestCellEvents(ex.id, batch).value();
  EXPECT_EQ(r1.applied, (std::vector<std::int64_t>{1, 2, 3}));
  EXPECT_TRUE(r1.duplicates.empty());
  auto twin = store_->GetTwin(f.cage.latest.id).value();
  EXPECT_EQ(twin.bars[0].state, BarState::kTying);
  EXPECT_EQ(twin.bars[0].ties_done, 1);
  EXPECT_EQ(twin.bars[1].state, BarState::kApproved);
  ASSERT_TRUE(twin.current_execution.has_value());
  EXPECT_EQ(twin.current_execution->id, ex.id);
  EXPECT_EQ(twin.current_execution->last_cell_seq, 3);

  // The whole batch again plus one new event: only the new one is applied.
  batch.push_back(bar(4, CellEventKind::kTieDone, 0, 11));
  const EventSeq before = store_->LastEventSeq().value();
  auto r2 = store_->IngestCellEvents(ex.id, batch).value();
  EXPECT_EQ(r2.applied, (std::vector<std::int64_t>{4}));
  EXPECT_EQ(r2.duplicates, (std::vector<std::int64_t>{1, 2, 3}));
  EXPECT_EQ(store_->LastEventSeq()->value(), before.value() + 1);
  twin = store_->GetTwin(f.cage.latest.id).value();
  EXPECT_EQ(twin.bars[0].state, BarState::kTied);
  EXPECT_EQ(twin.bars[0].ties_done, 2);

  // A resend with the same seq but different content is refused, and nothing is applied.
  auto bad = store_->IngestCellEvents(ex.id, {bar(5, CellEventKind::kBarPicked, 1),
                                              bar(2, CellEventKind::kBarFailed, 1)});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kConflict);
  EXPECT_EQ(store_->GetTwin(f.cage.latest.id)->bars[1].state, BarState::kApproved);

  CellEvent fail = bar(5, CellEventKind::kBarFailed, 1);
  fail.reason = "gripper slipped";
  CellEvent done;
  done.cell_seq = 6;
  done.kind = CellEventKind::kExecutionFailed;
  done.reason = "operator stop";
  ASSERT_TRUE(store_->IngestCellEvents(ex.id, {fail, done}).ok());
  twin = store_->GetTwin(f.cage.latest.id).value();
  EXPECT_EQ(twin.bars[1].state, BarState::kFailed);
  EXPECT_EQ(twin.bars[1].failure_reason, "gripper slipped");
  EXPECT_EQ(store_->GetExecution(ex.id)->state, ExecutionState::kFailed);
  // A finished execution takes no new events but still acknowledges resends.
  EXPECT_EQ(store_->IngestCellEvents(ex.id, {bar(7, CellEventKind::kBarPicked, 1)}).error().code,
            ErrorCode::kInvalidState);
  EXPECT_EQ(store_->IngestCellEvents(ex.id, {fail})->duplicates.size(), 1u);
}

TEST_F(StoreTest, CellEventsThatTheTwinDoesNotAllowAreRefusedWithWhere) {
  Fixture f = MakeApproved(1);
  auto ex = store_->StartExecution(f.program.id, f.cell.id).value();
  CellEvent placed;
  placed.cell_seq = 1;
  placed.kind = CellEventKind::kBarPlaced;
  placed.bar = model::RebarId(0);
  auto r = store_->IngestCellEvents(ex.id, {placed});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("event 0 (cell_seq 1, bar_placed)"), std::string::npos)
      << r.error().message;
  CellEvent unknown = placed;
  unknown.kind = CellEventKind::kBarPicked;
  unknown.bar = model::RebarId(9);
  EXPECT_NE(store_->IngestCellEvents(ex.id, {unknown}).error().message.find("not in plan"),
            std::string::npos);
  CellEvent zero = unknown;
  zero.cell_seq = 0;
  EXPECT_EQ(store_->IngestCellEvents(ex.id, {zero}).error().code, ErrorCode::kInvalidArgument);
}

TEST_F(StoreTest, EventsAreReadInOrderWithTopicFilter) {
  const EventSeq start = store_->LastEventSeq().value();
  auto a = store_->AppendEvent("alpha", "x/1", "{\"n\":1}").value();
  auto b = store_->AppendEvent("beta", "x/2", "{\"n\":2}").value();
  auto c = store_->AppendEvent("alpha", "x/3", "{\"n\":3}").value();
  EXPECT_EQ(a.value(), start.value() + 1);
  EXPECT_EQ(b.value(), a.value() + 1);
  EXPECT_EQ(c.value(), b.value() + 1);
  auto all = store_->ReadEventsAfter(start, {}, 100).value();
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[1].payload, "{\"n\":2}");
  auto alpha = store_->ReadEventsAfter(start, {"alpha"}, 100).value();
  ASSERT_EQ(alpha.size(), 2u);
  EXPECT_EQ(alpha[1].seq, c);
  EXPECT_EQ(store_->ReadEventsAfter(a, {}, 1)->at(0).seq, b);
  EXPECT_EQ(store_->AppendEvent("", "x", "y").error().code, ErrorCode::kInvalidArgument);
}

TEST_F(StoreTest, ListenerSeesCommittedEventsInOrder) {
  std::vector<std::int64_t> seen;
  store_->SetEventListener([&](const std::vector<Event>& events) {
    for (const Event& e : events) seen.push_back(e.seq.value());
  });
  auto a = store_->AppendEvent("t", "e", "1").value();
  auto cage = store_->CreateCage("c", SampleUpload()).value();
  EXPECT_FALSE(store_->CreateCage("", SampleUpload()).ok());  // rolled back: no event
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0], a.value());
  EXPECT_EQ(seen[1], a.value() + 1);
  store_->SetEventListener(nullptr);
  (void)cage;
}

TEST_F(StoreTest, TokensAreStoredHashedAndVerified) {
  auto cell = store_->EnsureCell("cell-7").value();
  auto t = store_->CreateToken(Role::kCell, cell.id, "pc").value();
  EXPECT_EQ(t.token.rfind("rbc_", 0), 0u);
  EXPECT_EQ(t.token.size(), 68u);
  auto info = store_->VerifyToken(t.token).value();
  EXPECT_EQ(info.role, Role::kCell);
  EXPECT_EQ(info.cell, cell.id);
  EXPECT_EQ(store_->VerifyToken(t.token + "x").error().code, ErrorCode::kNotFound);
  EXPECT_EQ(store_->VerifyToken("").error().code, ErrorCode::kNotFound);
  EXPECT_EQ(store_->CreateToken(Role::kCell, std::nullopt, "").error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(store_->CreateToken(Role::kViewer, cell.id, "").error().code,
            ErrorCode::kInvalidArgument);
  auto e = store_->CreateToken(Role::kEngineer, std::nullopt, "eng").value();
  EXPECT_NE(e.token, t.token);
  ASSERT_TRUE(store_->RevokeToken(e.info.id).ok());
  EXPECT_EQ(store_->VerifyToken(e.token).error().code, ErrorCode::kNotFound);
  // The file holds only the hash, never the token.
  store_.reset();
  std::ifstream in(dir_.File("db.sqlite"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ifstream wal(dir_.File("db.sqlite-wal"), std::ios::binary);
  bytes.append((std::istreambuf_iterator<char>(wal)), std::istreambuf_iterator<char>());
  EXPECT_EQ(bytes.find(t.token.substr(4)), std::string::npos);
  EXPECT_NE(bytes.find(Sha256Hex(t.token)), std::string::npos);
}

TEST_F(StoreTest, IdempotencyKeysReplayAndDetectReuse) {
  StoredResponse r{"h1", 201, "application/json", "{\"id\":1}", {}};
  EXPECT_FALSE(store_->LookupIdempotency("POST /x", "k")->has_value());
  ASSERT_TRUE(store_->SaveIdempotency("POST /x", "k", r).ok());
  auto got = store_->LookupIdempotency("POST /x", "k").value();
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->status, 201);
  EXPECT_EQ(got->body, "{\"id\":1}");
  EXPECT_TRUE(store_->SaveIdempotency("POST /x", "k", r).ok());  // same request: no-op
  StoredResponse other = r;
  other.request_hash = "h2";
  EXPECT_EQ(store_->SaveIdempotency("POST /x", "k", other).error().code, ErrorCode::kConflict);
  EXPECT_TRUE(store_->SaveIdempotency("POST /y", "k", other).ok());  // unique per route
  clock_.Advance(std::chrono::hours(25));
  ASSERT_TRUE(store_->SaveIdempotency("POST /z", "k", r).ok());
  EXPECT_EQ(store_->PurgeIdempotencyKeys(clock_.Now() - std::chrono::hours(24)).value(), 2);
  EXPECT_FALSE(store_->LookupIdempotency("POST /x", "k")->has_value());
  EXPECT_TRUE(store_->LookupIdempotency("POST /z", "k")->has_value());
}

TEST_F(StoreTest, CellsAreEnsuredOnce) {
  auto a = store_->EnsureCell("cell-1").value();
  auto b = store_->EnsureCell("cell-1").value();
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(store_->GetCellByName("cell-1")->id, a.id);
  EXPECT_EQ(store_->GetCellByName("nope").error().code, ErrorCode::kNotFound);
  EXPECT_EQ(store_->ListCells()->size(), 1u);
}

}  // namespace
}  // namespace rebarcell::storage
