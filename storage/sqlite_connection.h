#pragma once
// Internal to storage/: a thin RAII wrapper over one SQLite connection, its prepared statements
// and its transactions. Not for api/ or server/ (they use storage/store.h). sqlite3.h stays in
// the .cc files; this header only forward-declares the handle types.

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>

#include "storage/result.h"

struct sqlite3;
struct sqlite3_stmt;

namespace rebarcell::storage::internal {

// Thrown inside a transaction body for any failure; caught at the Store boundary, where the
// transaction is rolled back (RAII) and the error returned as a Result.
class StoreError : public std::runtime_error {
 public:
  StoreError(ErrorCode code, const std::string& message)
      : std::runtime_error(message), code_(code) {}
  ErrorCode code() const { return code_; }
  Error ToError() const { return Error{code_, what()}; }

 private:
  ErrorCode code_;
};

// Maps an SQLite result code (and the connection's message) to an ErrorCode; for messages.
ErrorCode MapSqliteCode(int rc);

class Connection;

// A prepared statement borrowed from a Connection's cache; resets and clears its bindings when
// destroyed. Parameters are 1-based, columns 0-based (SQLite's convention).
// Not thread-safe: used by the thread that holds the connection.
class Statement {
 public:
  // `in_use` is the cache's busy flag for `stmt` (nullptr: the statement is owned and finalized).
  Statement(Connection& connection, sqlite3_stmt* stmt, bool* in_use)
      : conn_(&connection), stmt_(stmt), in_use_(in_use) {}
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement(Statement&& o) noexcept : conn_(o.conn_), stmt_(o.stmt_), in_use_(o.in_use_) {
    o.stmt_ = nullptr;
  }
  ~Statement();

  Statement& Bind(int index, std::int64_t value);
  Statement& Bind(int index, int value) { return Bind(index, std::int64_t{value}); }
  Statement& Bind(int index, std::string_view text);  // TEXT (copied)
  Statement& Bind(int index, const std::string& text) { return Bind(index, std::string_view(text)); }
  Statement& Bind(int index, const char* text) { return Bind(index, std::string_view(text)); }
  // TEXT, not copied: `text` must stay valid until the statement is destroyed or bound again
  // (for large texts, e.g. a program of tens of MB, stored by the statement right away).
  Statement& BindUncopied(int index, std::string_view text);
  Statement& BindBlob(int index, std::string_view bytes);  // BLOB (copied)
  Statement& BindNull(int index);
  template <typename T>
  Statement& Bind(int index, const std::optional<T>& value) {
    if (value) return Bind(index, *value);
    return BindNull(index);
  }

  // Runs one step: true when a row is available, false when done. Throws StoreError.
  bool Step();
  // Runs to completion (for statements without result rows).
  void Run();

  bool IsNull(int column) const;
  std::int64_t Int(int column) const;
  std::string Text(int column) const;  // TEXT or BLOB bytes (NULL -> "")
  std::optional<std::int64_t> OptInt(int column) const;
  std::optional<std::string> OptText(int column) const;

 private:
  Connection* conn_;
  sqlite3_stmt* stmt_;
  bool* in_use_;
};

// One SQLite connection with a statement cache. Not thread-safe: one thread at a time (the
// store's writer mutex or read pool guarantees it).
class Connection {
 public:
  // Opens `path` with the pragmas of docs/storage.md. Throws StoreError (kCorrupt for a file that
  // is not a database, kIoError when it cannot be opened).
  Connection(const std::string& path, bool read_only, bool create, int busy_timeout_ms);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Runs one or more statements without parameters. Throws StoreError.
  void Exec(const std::string& sql);
  // A cached prepared statement for `sql` (one statement). Throws StoreError.
  Statement Prepare(const std::string& sql);
  // rowid of the last INSERT on this connection.
  std::int64_t LastInsertRowId() const;
  // Rows changed by the last statement.
  int Changes() const;
  // Throws StoreError for `rc` with the connection's message, prefixed by `what`.
  [[noreturn]] void Throw(int rc, std::string_view what) const;
  sqlite3* handle() { return db_; }

 private:
  sqlite3* db_ = nullptr;
  struct Cached {
    sqlite3_stmt* stmt = nullptr;
    bool in_use = false;
  };
  std::unordered_map<std::string, std::unique_ptr<Cached>> cache_;
};

// RAII write transaction: BEGIN IMMEDIATE in the constructor (takes the database write lock at
// once, so the transaction never fails half-way for lock reasons), ROLLBACK in the destructor
// unless Commit() succeeded. The caller must already hold the store's writer mutex.
class WriteTransaction {
 public:
  explicit WriteTransaction(Connection& connection);
  ~WriteTransaction();
  WriteTransaction(const WriteTransaction&) = delete;
  WriteTransaction& operator=(const WriteTransaction&) = delete;
  // COMMIT; with synchronous=FULL it returns after the WAL is fsync'ed. Throws StoreError (then
  // the destructor rolls back).
  void Commit();

 private:
  Connection& conn_;
  bool done_ = false;
};

// RAII read transaction: BEGIN (deferred; the snapshot starts at the first read) and COMMIT or
// ROLLBACK in the destructor. Keep it short: never held across a wait.
class ReadTransaction {
 public:
  explicit ReadTransaction(Connection& connection);
  ~ReadTransaction();
  ReadTransaction(const ReadTransaction&) = delete;
  ReadTransaction& operator=(const ReadTransaction&) = delete;

 private:
  Connection& conn_;
};

}  // namespace rebarcell::storage::internal
