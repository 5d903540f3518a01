// The schema, as numbered migrations (docs/storage.md describes every table).
// Released migrations are never edited: add a new one.
#include "storage/migrations.h"

#include <string>

namespace rebarcell::storage::internal {
namespace {

// Version 1: cages, cells, the job queue, the event log, tokens, idempotency keys.
constexpr const char* kMigration1 = R"sql(
CREATE TABLE cells (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE CHECK (length(name) BETWEEN 1 AND 128),
  created_at_ms INTEGER NOT NULL
) STRICT;

CREATE TABLE cages (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL CHECK (length(name) BETWEEN 1 AND 256),
  created_at_ms INTEGER NOT NULL
) STRICT;

CREATE TABLE cage_versions (
  id INTEGER PRIMARY KEY,
  cage_id INTEGER NOT NULL REFERENCES cages(id) ON DELETE CASCADE,
  version INTEGER NOT NULL CHECK (version >= 1),
  content_hash TEXT NOT NULL CHECK (length(content_hash) = 64),
  media_type TEXT NOT NULL CHECK (length(media_type) BETWEEN 1 AND 255),
  original BLOB NOT NULL,
  cage_document TEXT NOT NULL,
  import_report TEXT NOT NULL,
  bar_count INTEGER NOT NULL CHECK (bar_count >= 0),
  created_at_ms INTEGER NOT NULL,
  UNIQUE (cage_id, version)
) STRICT;

CREATE TABLE jobs (
  id INTEGER PRIMARY KEY,
  kind TEXT NOT NULL CHECK (length(kind) BETWEEN 1 AND 64),
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  cage_id INTEGER REFERENCES cages(id) ON DELETE CASCADE,
  params TEXT NOT NULL,
  attempts INTEGER NOT NULL DEFAULT 0 CHECK (attempts >= 0),
  max_attempts INTEGER NOT NULL CHECK (max_attempts >= 1),
  lease_owner TEXT,
  lease_expires_at_ms INTEGER,
  cancel_requested INTEGER NOT NULL DEFAULT 0 CHECK (cancel_requested IN (0, 1)),
  progress_done INTEGER NOT NULL DEFAULT 0,
  progress_total INTEGER NOT NULL DEFAULT 0,
  progress_note TEXT NOT NULL DEFAULT '',
  result TEXT NOT NULL DEFAULT '',
  error TEXT NOT NULL DEFAULT '',
  idempotency_route TEXT,
  idempotency_key TEXT,
  idempotency_request_hash TEXT,
  created_at_ms INTEGER NOT NULL,
  updated_at_ms INTEGER NOT NULL,
  started_at_ms INTEGER,
  finished_at_ms INTEGER,
  -- a lease exists exactly while the job runs
  CHECK ((state = 'running') = (lease_owner IS NOT NULL AND lease_expires_at_ms IS NOT NULL)),
  CHECK ((state IN ('succeeded', 'failed', 'cancelled')) = (finished_at_ms IS NOT NULL)),
  CHECK ((idempotency_route IS NULL) = (idempotency_key IS NULL)),
  UNIQUE (idempotency_route, idempotency_key)
) STRICT;
CREATE INDEX jobs_queue ON jobs(state, id);
CREATE INDEX jobs_lease ON jobs(lease_expires_at_ms) WHERE state = 'running';
CREATE INDEX jobs_cage ON jobs(cage_id, id);

CREATE TABLE events (
  seq INTEGER PRIMARY KEY,
  topic TEXT NOT NULL CHECK (length(topic) BETWEEN 1 AND 64),
  entity TEXT NOT NULL,
  payload TEXT NOT NULL,
  created_at_ms INTEGER NOT NULL
) STRICT;
CREATE INDEX events_topic ON events(topic, seq);
CREATE TRIGGER events_no_update BEFORE UPDATE ON events
  BEGIN SELECT RAISE(ABORT, 'events are append-only'); END;
CREATE TRIGGER events_no_delete BEFORE DELETE ON events
  BEGIN SELECT RAISE(ABORT, 'events are append-only'); END;

CREATE TABLE api_tokens (
  id INTEGER PRIMARY KEY,
  token_sha256 TEXT NOT NULL UNIQUE CHECK (length(token_sha256) = 64),
  role TEXT NOT NULL CHECK (role IN ('viewer', 'engineer', 'cell')),
  cell_id INTEGER REFERENCES cells(id) ON DELETE CASCADE,
  label TEXT NOT NULL DEFAULT '',
  created_at_ms INTEGER NOT NULL,
  revoked_at_ms INTEGER,
  CHECK ((role = 'cell') = (cell_id IS NOT NULL))
) STRICT;

CREATE TABLE idempotency_keys (
  route TEXT NOT NULL,
  key TEXT NOT NULL CHECK (length(key) BETWEEN 1 AND 255),
  request_hash TEXT NOT NULL,
  response_status INTEGER NOT NULL CHECK (response_status BETWEEN 100 AND 599),
  response_content_type TEXT NOT NULL,
  response_body BLOB NOT NULL,
  created_at_ms INTEGER NOT NULL,
  PRIMARY KEY (route, key)
) STRICT, WITHOUT ROWID;
)sql";

// Version 2: plans, approvals, programs, executions, the digital twin, cell-event dedup; jobs get
// the plan they produced.
constexpr const char* kMigration2 = R"sql(
CREATE TABLE plans (
  id INTEGER PRIMARY KEY,
  cage_version_id INTEGER NOT NULL REFERENCES cage_versions(id) ON DELETE CASCADE,
  job_id INTEGER,
  content_hash TEXT NOT NULL CHECK (length(content_hash) = 64),
  document TEXT NOT NULL,
  report TEXT NOT NULL,
  created_at_ms INTEGER NOT NULL
) STRICT;
CREATE INDEX plans_cage_version ON plans(cage_version_id, id);
CREATE TRIGGER plans_immutable BEFORE UPDATE ON plans
  BEGIN SELECT RAISE(ABORT, 'plans are immutable'); END;

-- the bars a plan installs (seeds the twin when the plan is inserted and approved)
CREATE TABLE plan_bars (
  plan_id INTEGER NOT NULL REFERENCES plans(id) ON DELETE CASCADE,
  bar_id INTEGER NOT NULL CHECK (bar_id >= 0),
  ties_total INTEGER NOT NULL CHECK (ties_total >= 0),
  PRIMARY KEY (plan_id, bar_id)
) STRICT, WITHOUT ROWID;

CREATE TABLE approvals (
  id INTEGER PRIMARY KEY,
  plan_id INTEGER NOT NULL UNIQUE REFERENCES plans(id) ON DELETE RESTRICT,
  plan_hash TEXT NOT NULL CHECK (length(plan_hash) = 64),
  approved_by TEXT NOT NULL CHECK (length(approved_by) BETWEEN 1 AND 256),
  approved_at_ms INTEGER NOT NULL
) STRICT;
CREATE TRIGGER approvals_immutable BEFORE UPDATE ON approvals
  BEGIN SELECT RAISE(ABORT, 'approvals are immutable'); END;

CREATE TABLE programs (
  id INTEGER PRIMARY KEY,
  plan_id INTEGER NOT NULL REFERENCES plans(id) ON DELETE CASCADE,
  format TEXT NOT NULL CHECK (format IN ('json', 'rapid', 'bvbs')),
  content_hash TEXT NOT NULL CHECK (length(content_hash) = 64),
  content TEXT NOT NULL,
  created_at_ms INTEGER NOT NULL,
  UNIQUE (plan_id, format)
) STRICT;
CREATE TRIGGER programs_immutable BEFORE UPDATE ON programs
  BEGIN SELECT RAISE(ABORT, 'programs are immutable'); END;
CREATE TRIGGER programs_keep_approved BEFORE DELETE ON programs
  WHEN EXISTS (SELECT 1 FROM approvals WHERE plan_id = OLD.plan_id)
  BEGIN SELECT RAISE(ABORT, 'the program of an approved plan is immutable'); END;

CREATE TABLE executions (
  id INTEGER PRIMARY KEY,
  program_id INTEGER NOT NULL REFERENCES programs(id) ON DELETE RESTRICT,
  cell_id INTEGER NOT NULL REFERENCES cells(id) ON DELETE RESTRICT,
  state TEXT NOT NULL CHECK (state IN ('running', 'succeeded', 'failed', 'cancelled')),
  last_cell_seq INTEGER NOT NULL DEFAULT 0 CHECK (last_cell_seq >= 0),
  error TEXT NOT NULL DEFAULT '',
  started_at_ms INTEGER NOT NULL,
  finished_at_ms INTEGER,
  CHECK ((state = 'running') = (finished_at_ms IS NULL))
) STRICT;
CREATE UNIQUE INDEX executions_one_running_per_cell ON executions(cell_id) WHERE state = 'running';
CREATE INDEX executions_program ON executions(program_id);

CREATE TABLE bar_status (
  cage_version_id INTEGER NOT NULL REFERENCES cage_versions(id) ON DELETE CASCADE,
  bar_id INTEGER NOT NULL CHECK (bar_id >= 0),
  state TEXT NOT NULL
    CHECK (state IN ('planned', 'approved', 'picked', 'placed', 'tying', 'tied', 'failed')),
  ties_done INTEGER NOT NULL DEFAULT 0 CHECK (ties_done >= 0),
  ties_total INTEGER NOT NULL CHECK (ties_total >= 0),
  failure_reason TEXT NOT NULL DEFAULT '',
  plan_id INTEGER REFERENCES plans(id) ON DELETE SET NULL,
  execution_id INTEGER REFERENCES executions(id) ON DELETE SET NULL,
  updated_at_ms INTEGER NOT NULL,
  CHECK (ties_done <= ties_total),
  CHECK ((state = 'failed') = (failure_reason <> '')),
  PRIMARY KEY (cage_version_id, bar_id)
) STRICT, WITHOUT ROWID;

CREATE TABLE cell_events (
  execution_id INTEGER NOT NULL REFERENCES executions(id) ON DELETE CASCADE,
  cell_seq INTEGER NOT NULL CHECK (cell_seq >= 1),
  kind TEXT NOT NULL CHECK (kind IN ('bar_picked', 'bar_placed', 'tie_done', 'bar_tied',
                                     'bar_failed', 'execution_succeeded', 'execution_failed')),
  bar_id INTEGER,
  tie_id INTEGER,
  reason TEXT NOT NULL DEFAULT '',
  payload TEXT NOT NULL DEFAULT '',
  event_seq INTEGER NOT NULL,
  received_at_ms INTEGER NOT NULL,
  PRIMARY KEY (execution_id, cell_seq)
) STRICT, WITHOUT ROWID;

ALTER TABLE jobs ADD COLUMN result_plan_id INTEGER REFERENCES plans(id) ON DELETE SET NULL;
)sql";


// Version 3: the twin under faults and replanning. Executions can pause (with what happened
// and where), record the cell's acceptance and the replan that superseded them; a plan can be
// the replan of an execution; bar state 'requested'; the new cell event kinds. bar_status and
// cell_events are rebuilt for their CHECK constraints (no table references them); executions
// and plans only gain columns (other tables reference them).
constexpr const char* kMigration3 = R"sql(
ALTER TABLE executions ADD COLUMN paused INTEGER NOT NULL DEFAULT 0 CHECK (paused IN (0, 1));
ALTER TABLE executions ADD COLUMN pause_kind TEXT NOT NULL DEFAULT '';
ALTER TABLE executions ADD COLUMN pause_cell_seq INTEGER;
ALTER TABLE executions ADD COLUMN pause_bar_id INTEGER;
ALTER TABLE executions ADD COLUMN pause_tie_id INTEGER;
ALTER TABLE executions ADD COLUMN pause_message TEXT NOT NULL DEFAULT '';
ALTER TABLE executions ADD COLUMN paused_at_ms INTEGER;
ALTER TABLE executions ADD COLUMN accepted_at_ms INTEGER;
ALTER TABLE executions ADD COLUMN superseded_by_plan_id INTEGER;

ALTER TABLE plans ADD COLUMN replans_execution_id INTEGER;

CREATE TABLE bar_status_v3 (
  cage_version_id INTEGER NOT NULL REFERENCES cage_versions(id) ON DELETE CASCADE,
  bar_id INTEGER NOT NULL CHECK (bar_id >= 0),
  state TEXT NOT NULL
    CHECK (state IN ('planned', 'approved', 'requested', 'picked', 'placed', 'tying', 'tied',
                     'failed')),
  ties_done INTEGER NOT NULL DEFAULT 0 CHECK (ties_done >= 0),
  ties_total INTEGER NOT NULL CHECK (ties_total >= 0),
  failure_reason TEXT NOT NULL DEFAULT '',
  plan_id INTEGER REFERENCES plans(id) ON DELETE SET NULL,
  execution_id INTEGER REFERENCES executions(id) ON DELETE SET NULL,
  updated_at_ms INTEGER NOT NULL,
  CHECK (ties_done <= ties_total),
  CHECK ((state = 'failed') = (failure_reason <> '')),
  PRIMARY KEY (cage_version_id, bar_id)
) STRICT, WITHOUT ROWID;
INSERT INTO bar_status_v3 SELECT cage_version_id, bar_id, state, ties_done, ties_total,
  failure_reason, plan_id, execution_id, updated_at_ms FROM bar_status;
DROP TABLE bar_status;
ALTER TABLE bar_status_v3 RENAME TO bar_status;

CREATE TABLE cell_events_v3 (
  execution_id INTEGER NOT NULL REFERENCES executions(id) ON DELETE CASCADE,
  cell_seq INTEGER NOT NULL CHECK (cell_seq >= 1),
  kind TEXT NOT NULL CHECK (kind IN ('program_accepted', 'bar_requested', 'bar_picked',
                                     'bar_placed', 'tie_made', 'tie_failed', 'bar_done',
                                     'bar_failed', 'fault', 'estop', 'resumed',
                                     'program_complete', 'program_failed', 'tie_done',
                                     'bar_tied', 'execution_succeeded', 'execution_failed')),
  bar_id INTEGER,
  tie_id INTEGER,
  reason TEXT NOT NULL DEFAULT '',
  payload TEXT NOT NULL DEFAULT '',
  event_seq INTEGER NOT NULL,
  received_at_ms INTEGER NOT NULL,
  PRIMARY KEY (execution_id, cell_seq)
) STRICT, WITHOUT ROWID;
INSERT INTO cell_events_v3 SELECT execution_id, cell_seq, kind, bar_id, tie_id, reason, payload,
  event_seq, received_at_ms FROM cell_events;
DROP TABLE cell_events;
ALTER TABLE cell_events_v3 RENAME TO cell_events;
)sql";

// Version 4: indexes for the twin's check that a tie_made names a tie not made yet (the tie's
// earlier tie_made, and the bar's last pick, without scanning the execution's events). The tie
// index covers the query: SQLite prefers a covering index over the primary key of a WITHOUT
// ROWID table (EXPLAIN QUERY PLAN: "USING COVERING INDEX cell_events_by_tie").
constexpr const char* kMigration4 = R"sql(
CREATE INDEX cell_events_by_tie ON cell_events(execution_id, bar_id, tie_id, kind, event_seq)
  WHERE tie_id IS NOT NULL;
CREATE INDEX cell_events_picks ON cell_events(execution_id, bar_id, event_seq)
  WHERE kind = 'bar_picked';
)sql";

}  // namespace

const std::vector<Migration>& Migrations() {
  static const std::vector<Migration> kAll = {
      {1, "cages, cells, jobs, events, tokens, idempotency keys", kMigration1},
      {2, "plans, approvals, programs, executions, twin, cell events", kMigration2},
      {3, "paused executions, replans, bar state requested, cell event kinds", kMigration3},
      {4, "cell event indexes for repeated tie_made", kMigration4},
  };
  return kAll;
}

int ReadUserVersion(Connection& connection) {
  Statement s = connection.Prepare("PRAGMA user_version");
  return s.Step() ? static_cast<int>(s.Int(0)) : 0;
}

void ApplyMigrations(Connection& connection, int up_to) {
  const int current = ReadUserVersion(connection);
  if (current > up_to) {
    throw StoreError(ErrorCode::kSchemaTooNew,
                     "database schema version " + std::to_string(current) +
                         " is newer than this program's " + std::to_string(up_to) +
                         "; use a newer rebarcell-server");
  }
  for (const Migration& m : Migrations()) {
    if (m.version <= current || m.version > up_to) continue;
    WriteTransaction tx(connection);
    // Re-check inside the write lock: another process may have migrated meanwhile.
    if (ReadUserVersion(connection) >= m.version) continue;
    try {
      connection.Exec(m.sql);
    } catch (const StoreError& e) {
      throw StoreError(e.code(), "migration " + std::to_string(m.version) + " (" + m.name +
                                     ") failed: " + e.what());
    }
    connection.Exec("PRAGMA user_version = " + std::to_string(m.version));
    {
      // foreign_key_check finds rows that a migration left dangling.
      Statement fk = connection.Prepare("PRAGMA foreign_key_check");
      if (fk.Step()) {
        throw StoreError(ErrorCode::kCorrupt, "migration " + std::to_string(m.version) +
                                                  " left a dangling reference in table " +
                                                  fk.Text(0));
      }
    }
    tx.Commit();
  }
}

}  // namespace rebarcell::storage::internal
