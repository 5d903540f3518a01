#include "storage/sqlite_connection.h"

#include <sqlite3.h>

namespace rebarcell::storage::internal {
namespace {
constexpr std::size_t kMaxCachedStatements = 128;
}  // namespace

ErrorCode MapSqliteCode(int rc) {
  switch (rc & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return ErrorCode::kBusy;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return ErrorCode::kCorrupt;
    case SQLITE_IOERR:
    case SQLITE_FULL:
    case SQLITE_CANTOPEN:
    case SQLITE_READONLY:
    case SQLITE_PERM:
      return ErrorCode::kIoError;
    case SQLITE_CONSTRAINT:
      return ErrorCode::kConflict;
    default:
      return ErrorCode::kInternal;
  }
}

Statement::~Statement() {
  if (stmt_ == nullptr) return;
  if (in_use_ != nullptr) {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
    *in_use_ = false;
  } else {
    sqlite3_finalize(stmt_);
  }
}

Statement& Statement::Bind(int index, std::int64_t value) {
  const int rc = sqlite3_bind_int64(stmt_, index, value);
  if (rc != SQLITE_OK) conn_->Throw(rc, "bind");
  return *this;
}

Statement& Statement::Bind(int index, std::string_view text) {
  const int rc = sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT,
                                     SQLITE_UTF8);
  if (rc != SQLITE_OK) conn_->Throw(rc, "bind");
  return *this;
}

Statement& Statement::BindUncopied(int index, std::string_view text) {
  const int rc = sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_STATIC,
                                     SQLITE_UTF8);
  if (rc != SQLITE_OK) conn_->Throw(rc, "bind");
  return *this;
}

Statement& Statement::BindBlob(int index, std::string_view bytes) {
  const int rc = sqlite3_bind_blob64(stmt_, index, bytes.data(), bytes.size(), SQLITE_TRANSIENT);
  if (rc != SQLITE_OK) conn_->Throw(rc, "bind");
  return *this;
}

Statement& Statement::BindNull(int index) {
  const int rc = sqlite3_bind_null(stmt_, index);
  if (rc != SQLITE_OK) conn_->Throw(rc, "bind");
  return *this;
}

bool Statement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  conn_->Throw(rc, sqlite3_sql(stmt_));
}

void Statement::Run() {
  while (Step()) {
  }
}

bool Statement::IsNull(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}

std::int64_t Statement::Int(int column) const { return sqlite3_column_int64(stmt_, column); }

std::string Statement::Text(int column) const {
  const void* p = sqlite3_column_blob(stmt_, column);
  const int n = sqlite3_column_bytes(stmt_, column);
  if (p == nullptr || n <= 0) return std::string();
  return std::string(static_cast<const char*>(p), static_cast<std::size_t>(n));
}

std::optional<std::int64_t> Statement::OptInt(int column) const {
  if (IsNull(column)) return std::nullopt;
  return Int(column);
}

std::optional<std::string> Statement::OptText(int column) const {
  if (IsNull(column)) return std::nullopt;
  return Text(column);
}

Connection::Connection(const std::string& path, bool read_only, bool create, int busy_timeout_ms) {
  int flags = SQLITE_OPEN_NOMUTEX | SQLITE_OPEN_URI;
  flags |= read_only ? SQLITE_OPEN_READONLY
                     : (SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0));
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = "cannot open database '" + path + "': " +
                      (db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc));
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw StoreError(MapSqliteCode(rc), msg);
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, busy_timeout_ms);
  try {
    // foreign_keys and synchronous are per connection; journal_mode=WAL is persistent and set
    // by the writer (a read-only connection cannot change it).
    Exec("PRAGMA foreign_keys = ON");
    Exec("PRAGMA synchronous = FULL");
    if (!read_only) {
      Statement s = Prepare("PRAGMA journal_mode = WAL");
      std::string mode = s.Step() ? s.Text(0) : std::string();
      if (mode != "wal") {
        throw StoreError(ErrorCode::kIoError,
                         "database '" + path + "': cannot switch to WAL mode (got '" + mode + "')");
      }
      // After a large transaction (a 64 MiB upload) the WAL file is truncated back to this size
      // at the next checkpoint instead of staying large.
      Exec("PRAGMA journal_size_limit = 16777216");
    }
  } catch (...) {
    for (auto& [sql, c] : cache_) sqlite3_finalize(c->stmt);
    cache_.clear();
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw;
  }
}

Connection::~Connection() {
  for (auto& [sql, c] : cache_) sqlite3_finalize(c->stmt);
  sqlite3_close_v2(db_);
}

void Connection::Exec(const std::string& sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err != nullptr ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    const std::string head = sql.size() > 60 ? sql.substr(0, 60) + "..." : sql;
    throw StoreError(MapSqliteCode(rc), "SQLite: " + msg + " (in: " + head + ")");
  }
}

Statement Connection::Prepare(const std::string& sql) {
  auto it = cache_.find(sql);
  if (it != cache_.end() && !it->second->in_use) {
    it->second->in_use = true;
    return Statement(*this, it->second->stmt, &it->second->in_use);
  }
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v3(db_, sql.c_str(), static_cast<int>(sql.size()),
                                    SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
  if (rc != SQLITE_OK) Throw(rc, "prepare: " + sql);
  // The cached one is busy, or the cache is full (SQL built from a caller's list, e.g. topic
  // filters, must not grow it without bound): an owned statement, finalized after use.
  if (it != cache_.end() || cache_.size() >= kMaxCachedStatements) {
    return Statement(*this, stmt, nullptr);
  }
  auto cached = std::make_unique<Cached>();
  cached->stmt = stmt;
  cached->in_use = true;
  bool* flag = &cached->in_use;
  cache_.emplace(sql, std::move(cached));
  return Statement(*this, stmt, flag);
}

std::int64_t Connection::LastInsertRowId() const { return sqlite3_last_insert_rowid(db_); }

int Connection::Changes() const { return sqlite3_changes(db_); }

void Connection::Throw(int rc, std::string_view what) const {
  std::string msg = "SQLite: ";
  msg += sqlite3_errmsg(db_);
  msg += " (";
  msg += sqlite3_errstr(rc);
  msg += ")";
  if (!what.empty()) {
    msg += " in: ";
    msg += what.size() > 80 ? std::string(what.substr(0, 80)) + "..." : std::string(what);
  }
  throw StoreError(MapSqliteCode(rc), msg);
}

WriteTransaction::WriteTransaction(Connection& connection) : conn_(connection) {
  conn_.Exec("BEGIN IMMEDIATE");
}

WriteTransaction::~WriteTransaction() {
  if (!done_) {
    // A failed COMMIT may already have ended the transaction; ROLLBACK then fails harmlessly.
    sqlite3_exec(conn_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
  }
}

void WriteTransaction::Commit() {
  conn_.Exec("COMMIT");
  done_ = true;
}

ReadTransaction::ReadTransaction(Connection& connection) : conn_(connection) {
  conn_.Exec("BEGIN");
}

ReadTransaction::~ReadTransaction() {
  if (sqlite3_get_autocommit(conn_.handle()) == 0) {
    sqlite3_exec(conn_.handle(), "COMMIT", nullptr, nullptr, nullptr);
  }
}

}  // namespace rebarcell::storage::internal
