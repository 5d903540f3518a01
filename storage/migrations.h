#pragma once
// Internal to storage/: the numbered schema migrations. Migration k takes a database from
// user_version k-1 to k; its SQL is never edited once released (a change is a new migration),
// so that every earlier database upgrades the same way (tests/storage/migration_test.cc keeps a
// database at every earlier version and upgrades it).

#include <string>
#include <vector>

#include "storage/sqlite_connection.h"

namespace rebarcell::storage::internal {

struct Migration {
  int version;       // the user_version after it (1, 2, ...)
  const char* name;  // what it does, for logs
  const char* sql;   // statements run inside one transaction
};

// Every migration, in order; Migrations()[k-1].version == k.
const std::vector<Migration>& Migrations();

// Reads PRAGMA user_version of `connection`.
int ReadUserVersion(Connection& connection);

// Applies migrations (current user_version, up_to], each in its own BEGIN IMMEDIATE transaction
// that also sets user_version, so a crash leaves the database at a whole version. Throws
// StoreError: kSchemaTooNew when user_version > up_to.
void ApplyMigrations(Connection& connection, int up_to);

}  // namespace rebarcell::storage::internal
