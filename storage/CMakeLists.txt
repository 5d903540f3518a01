find_package(SQLite3 REQUIRED)
# SQLite stays inside storage/ .cc files.
rebarcell_module(rebarcell_storage DEPS rebarcell_model Threads::Threads PRIVATE_DEPS SQLite::SQLite3)
