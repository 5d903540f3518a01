#pragma once
// Helpers for the storage tests: a temporary folder, a manual clock, a fresh store.

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "storage/sqlite_store.h"

namespace rebarcell::storage::testing {

// A fresh folder under $TMPDIR, removed with its contents on destruction.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "rbc-storage-XXXXXX").string();
    char* p = mkdtemp(tmpl.data());
    if (p == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = p;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// A clock the test moves by hand; thread-safe.
class ManualClock {
 public:
  explicit ManualClock(std::int64_t start_ms = 1'700'000'000'000) : ms_(start_ms) {}
  Timestamp Now() const { return Timestamp(std::chrono::milliseconds(ms_.load())); }
  void Advance(std::chrono::milliseconds d) { ms_ += d.count(); }
  Clock AsClock() {
    return [this] { return Now(); };
  }

 private:
  std::atomic<std::int64_t> ms_;
};

inline std::unique_ptr<Store> OpenOrDie(const std::string& path, Clock clock = SystemClock()) {
  SqliteOptions o;
  o.path = path;
  o.clock = std::move(clock);
  o.read_connections = 2;
  auto r = OpenSqliteStore(o);
  if (!r.ok()) {
    ADD_FAILURE() << "open " << path << ": " << r.error().message;
    return nullptr;
  }
  return std::move(r).value();
}

inline NewCageVersion SampleUpload(const std::string& bytes = std::string("{\"bars\":[]}\0x", 13),
                                   int bars = 3) {
  NewCageVersion v;
  v.media_type = "application/json";
  v.original = bytes;
  v.cage_document = "{\"cage\":true}";
  v.import_report = "{\"warnings\":[]}";
  v.bar_count = bars;
  return v;
}

}  // namespace rebarcell::storage::testing
