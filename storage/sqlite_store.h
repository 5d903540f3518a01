#pragma once
// The embedded SQLite implementation of Store (SQLite stays inside storage/*.cc).

#include <chrono>
#include <memory>
#include <string>

#include "storage/result.h"
#include "storage/store.h"
#include "storage/types.h"

namespace rebarcell::storage {

struct SqliteOptions {
  std::string path;                  // database file; its folder must exist
  int read_connections = 4;          // size of the read pool (>= 1)
  std::chrono::milliseconds busy_timeout{5000};  // how long a statement waits for a lock
  Clock clock = SystemClock();       // source of every timestamp and lease
  bool create = true;                // create the file when it does not exist
};

// Opens (or creates) the database at options.path: sets WAL, synchronous=FULL, foreign_keys=ON
// and busy_timeout on every connection, runs PRAGMA quick_check (kCorrupt with SQLite's findings
// when the file is damaged or not a database: refuse to start), then applies every missing
// migration, each in its own transaction (PRAGMA user_version tracks them; kSchemaTooNew when
// the file is newer than this program). The returned Store is thread-safe.
// Does not requeue running jobs: the server calls Store::RequeueRunningJobs at start-up.
Result<std::unique_ptr<Store>> OpenSqliteStore(const SqliteOptions& options);

// The schema version this program creates and upgrades to.
int LatestSchemaVersion();

}  // namespace rebarcell::storage
