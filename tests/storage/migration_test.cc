// Migrations: a database at every earlier schema version, holding rows, upgrades to the latest and
// keeps its rows; a failing migration leaves the database at its previous version; a newer or
// damaged file is refused with a clear message.
#include <gtest/gtest.h>

#include <fstream>

#include "storage/migrations.h"
#include "storage/sha256.h"
#include "storage/sqlite_connection.h"
#include "storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace rebarcell::storage {
namespace {

using internal::Connection;
using testing::OpenOrDie;
using testing::TempDir;

const std::string kTokenAtV1 = "rbc_token_made_at_v1";

// Rows valid at schema version k, written with that version's SQL (as an older program would).
void SeedAtVersion(Connection& c, int k) {
  if (k >= 1) {
    c.Exec("INSERT INTO cells(id, name, created_at_ms) VALUES (1, 'cell-1', 1000)");
    c.Exec("INSERT INTO cages(id, name, created_at_ms) VALUES (1, 'old cage', 1000)");
    c.Exec(
        "INSERT INTO cage_versions(id, cage_id, version, content_hash, media_type, original, "
        "cage_document, import_report, bar_count, created_at_ms) VALUES (1, 1, 1, '" +
        Sha256Hex("orig") + "', 'application/json', CAST('orig' AS BLOB), '{}', 'report v1', 2, "
        "1000)");
    c.Exec(
        "INSERT INTO jobs(id, kind, state, cage_id, params, max_attempts, created_at_ms, "
        "updated_at_ms) VALUES (1, 'plan', 'queued', 1, '{\"seed\":1}', 3, 1000, 1000)");
    c.Exec(
        "INSERT INTO jobs(id, kind, state, params, attempts, max_attempts, lease_owner, "
        "lease_expires_at_ms, created_at_ms, updated_at_ms, started_at_ms) VALUES (2, 'plan', "
        "'running', '{}', 1, 3, 'old-worker', 2000, 1000, 1000, 1000)");
    c.Exec("INSERT INTO events(seq, topic, entity, payload, created_at_ms) VALUES "
           "(1, 'cage', 'cage/1', '{\"v\":1}', 1000), (2, 'job', 'job/1', '{}', 1000)");
    c.Exec("INSERT INTO api_tokens(token_sha256, role, label, created_at_ms) VALUES ('" +
           Sha256Hex(kTokenAtV1) + "', 'engineer', 'v1', 1000)");
    c.Exec(
        "INSERT INTO idempotency_keys(route, key, request_hash, response_status, "
        "response_content_type, response_body, created_at_ms) VALUES ('POST /x', 'k', 'h', 201, "
        "'application/json', CAST('{}' AS BLOB), 1000)");
  }
  if (k >= 2) {
    c.Exec("INSERT INTO plans(id, cage_version_id, job_id, content_hash, document, report, "
           "created_at_ms) VALUES (1, 1, 1, '" + Sha256Hex("plan doc") +
           "', 'plan doc', 'r', 1000)");
    c.Exec("INSERT INTO plan_bars(plan_id, bar_id, ties_total) VALUES (1, 0, 1), (1, 1, 1)");
    c.Exec("INSERT INTO bar_status(cage_version_id, bar_id, state, ties_total, plan_id, "
           "updated_at_ms) VALUES (1, 0, 'planned', 1, 1, 1000), (1, 1, 'planned', 1, 1, 1000)");
    // An approved plan with a program, an execution running on it and one applied cell event
    // (with the kind's name of version 2): migration 3 rebuilds bar_status and cell_events.
    c.Exec("INSERT INTO approvals(plan_id, plan_hash, approved_by, approved_at_ms) VALUES (1, '" +
           Sha256Hex("plan doc") + "', 'eng', 1000)");
    c.Exec("INSERT INTO programs(id, plan_id, format, content_hash, content, created_at_ms) VALUES "
           "(1, 1, 'json', '" + Sha256Hex("{}") + "', '{}', 1000)");
    c.Exec("INSERT INTO executions(id, program_id, cell_id, state, last_cell_seq, started_at_ms) "
           "VALUES (1, 1, 1, 'running', 1, 1000)");
    c.Exec("UPDATE bar_status SET state = 'tying', ties_done = 1, ties_total = 2, execution_id = 1 "
           "WHERE bar_id = 1");
    c.Exec("INSERT INTO cell_events(execution_id, cell_seq, kind, bar_id, tie_id, event_seq, "
           "received_at_ms) VALUES (1, 1, 'tie_done', 1, 5, 2, 1000)");
  }
}

// What every upgraded database must still hold, whatever version it started at.
void ExpectSeededRows(Store& store, int k) {
  if (k < 1) return;
  auto cage = store.GetCage(CageId(1)).value();
  EXPECT_EQ(cage.name, "old cage");
  EXPECT_EQ(cage.latest.import_report, "report v1");
  EXPECT_EQ(store.GetCageContent(cage.latest.id)->original, "orig");
  auto job = store.GetJob(JobId(1)).value();
  EXPECT_EQ(job.state, JobState::kQueued);
  EXPECT_EQ(job.params, "{\"seed\":1}");
  EXPECT_FALSE(job.result_plan.has_value());  // column added by migration 2
  EXPECT_EQ(store.GetJob(JobId(2))->lease_owner, "old-worker");
  auto events = store.ReadEventsAfter(EventSeq(0), {}, 10).value();
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].payload, "{\"v\":1}");
  EXPECT_EQ(store.VerifyToken(kTokenAtV1)->role, Role::kEngineer);
  EXPECT_EQ(store.LookupIdempotency("POST /x", "k")->value().status, 201);
  EXPECT_EQ(store.GetCellByName("cell-1")->id, CellId(1));
  // New rows continue the old sequences.
  EXPECT_EQ(store.AppendEvent("t", "e", "p")->value(), 3);
  if (k >= 2) {
    auto plan = store.GetPlan(PlanId(1)).value();
    EXPECT_EQ(plan.document, "plan doc");
    auto twin = store.GetTwin(CageVersionId(1)).value();
    ASSERT_EQ(twin.bars.size(), 2u);
    EXPECT_EQ(twin.bars[1].state, BarState::kTying);
    EXPECT_EQ(twin.bars[1].ties_done, 1);
    auto ex = store.GetExecution(ExecutionId(1)).value();
    EXPECT_EQ(ex.state, ExecutionState::kRunning);
    EXPECT_FALSE(ex.pause.has_value());
    EXPECT_FALSE(ex.superseded_by.has_value());
    // The old event is still recognised as a resend (its kind under the name of version 2).
    CellEvent resend;
    resend.cell_seq = 1;
    resend.kind = CellEventKind::kTieDone;
    resend.bar = model::RebarId(1);
    resend.tie = model::TieId(5);
    auto ingested = store.IngestCellEvents(ExecutionId(1), {resend}).value();
    EXPECT_EQ(ingested.duplicates, std::vector<std::int64_t>{1});
    EXPECT_TRUE(ingested.applied.empty());
    // The old tie (its kind under the name of version 2) counts: reported again under another
    // cell_seq, it is stored and ignored by the twin.
    CellEvent again = resend;
    again.cell_seq = 2;
    auto repeat = store.IngestCellEvents(ExecutionId(1), {again}).value();
    EXPECT_EQ(repeat.applied, std::vector<std::int64_t>{2});
    EXPECT_EQ(repeat.notes.size(), 1u);
    EXPECT_EQ(store.GetTwin(CageVersionId(1))->bars[1].ties_done, 1);
    // The kinds of version 3 apply to old rows: a tie failure pauses it.
    CellEvent failed = resend;
    failed.cell_seq = 3;
    failed.kind = CellEventKind::kTieFailed;
    failed.tie = model::TieId(6);
    failed.reason = "wire jammed";
    ASSERT_TRUE(store.IngestCellEvents(ExecutionId(1), {failed}).ok());
    EXPECT_EQ(store.GetExecution(ExecutionId(1))->state, ExecutionState::kPaused);
  }
}

TEST(MigrationTest, EveryEarlierVersionUpgradesToLatestAndKeepsItsRows) {
  const int latest = LatestSchemaVersion();
  ASSERT_EQ(static_cast<int>(internal::Migrations().size()), latest);
  for (int k = 0; k < latest; ++k) {
    SCOPED_TRACE("starting at schema version " + std::to_string(k));
    TempDir dir;
    const std::string path = dir.File("db.sqlite");
    {
      Connection c(path, false, true, 1000);
      internal::ApplyMigrations(c, k);
      ASSERT_EQ(internal::ReadUserVersion(c), k);
      SeedAtVersion(c, k);
    }
    auto store = OpenOrDie(path);
    ASSERT_NE(store, nullptr);
    EXPECT_EQ(store->SchemaVersion().value(), latest);
    EXPECT_TRUE(store->QuickCheck().ok());
    ExpectSeededRows(*store, k);
    // The upgraded schema is fully usable: the whole path works on old rows.
    NewPlan np;
    np.cage_version = CageVersionId(1);
    np.document = "new plan";
    np.bars = {{model::RebarId(0), 1}};
    if (k >= 1) {
      auto plan = store->InsertPlan(np).value();
      EXPECT_TRUE(store->ApprovePlan(plan.id, plan.content_hash, "eng").ok());
    }
  }
}

TEST(MigrationTest, ReopeningAtLatestChangesNothing) {
  TempDir dir;
  const std::string path = dir.File("db.sqlite");
  {
    auto store = OpenOrDie(path);
    ASSERT_NE(store, nullptr);
    ASSERT_TRUE(store->AppendEvent("t", "e", "p").ok());
  }
  auto store = OpenOrDie(path);
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(store->LastEventSeq()->value(), 1);
}

TEST(MigrationTest, AFailingMigrationLeavesThePreviousVersionWhole) {
  TempDir dir;
  const std::string path = dir.File("db.sqlite");
  {
    Connection c(path, false, true, 1000);
    internal::ApplyMigrations(c, 1);
    SeedAtVersion(c, 1);
    // Something in the way of migration 2 (it creates table "approvals").
    c.Exec("CREATE TABLE approvals (x INTEGER) STRICT");
  }
  SqliteOptions o;
  o.path = path;
  auto r = OpenSqliteStore(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("migration 2"), std::string::npos) << r.error().message;
  Connection c(path, false, false, 1000);
  EXPECT_EQ(internal::ReadUserVersion(c), 1);
  // Nothing of migration 2 remains: its first table was rolled back with the rest.
  internal::Statement s = c.Prepare("SELECT COUNT(*) FROM sqlite_master WHERE name = 'plans'");
  ASSERT_TRUE(s.Step());
  EXPECT_EQ(s.Int(0), 0);
}

TEST(MigrationTest, RefusesADatabaseFromANewerProgram) {
  TempDir dir;
  const std::string path = dir.File("db.sqlite");
  {
    auto store = OpenOrDie(path);
    ASSERT_NE(store, nullptr);
  }
  {
    Connection c(path, false, false, 1000);
    c.Exec("PRAGMA user_version = 99");
  }
  SqliteOptions o;
  o.path = path;
  auto r = OpenSqliteStore(o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kSchemaTooNew);
  EXPECT_NE(r.error().message.find("99"), std::string::npos);
}

TEST(MigrationTest, RefusesAFileThatIsNotADatabase) {
  TempDir dir;
  const std::string path = dir.File("db.sqlite");
  std::ofstream(path, std::ios::binary) << std::string(8192, 'x');
  SqliteOptions o;
  o.path = path;
  auto r = OpenSqliteStore(o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kCorrupt);
  EXPECT_NE(r.error().message.find(path), std::string::npos) << r.error().message;
}

TEST(MigrationTest, RefusesToStartOnACorruptDatabase) {
  TempDir dir;
  const std::string path = dir.File("db.sqlite");
  {
    auto store = OpenOrDie(path);
    ASSERT_NE(store, nullptr);
    for (int i = 0; i < 300; ++i) {
      ASSERT_TRUE(store->AppendEvent("topic", "entity/" + std::to_string(i),
                                     std::string(200, static_cast<char>('a' + i % 26)))
                      .ok());
    }
  }  // closing the last connection checkpoints the WAL into the file
  std::int64_t page_size = 4096;
  {
    Connection c(path, false, false, 1000);
    internal::Statement s = c.Prepare("PRAGMA page_size");
    ASSERT_TRUE(s.Step());
    page_size = s.Int(0);
  }
  {
    // Overwrite the middle of the file (b-tree pages of the events table and its index).
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(0, std::ios::end);
    const std::int64_t size = f.tellg();
    ASSERT_GT(size, 8 * page_size);
    for (std::int64_t off = 3 * page_size; off < size - page_size; off += 2 * page_size) {
      f.seekp(off + 8);
      f << std::string(64, '\x5a');
    }
  }
  SqliteOptions o;
  o.path = path;
  auto r = OpenSqliteStore(o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kCorrupt);
  EXPECT_NE(r.error().message.find("refusing to start"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace rebarcell::storage
