// The SQLite Store: one writer connection behind a mutex (every write is BEGIN IMMEDIATE ...
// COMMIT), a pool of read-only connections (every read is one short BEGIN ... COMMIT).
#include "storage/sqlite_store.h"

#include <sys/random.h>

#include <cerrno>
#include <climits>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <set>
#include <type_traits>
#include <utility>

#include "storage/migrations.h"
#include "storage/sha256.h"
#include "storage/sqlite_connection.h"

namespace rebarcell::storage {
namespace {

using internal::Connection;
using internal::ReadTransaction;
using internal::Statement;
using internal::StoreError;
using internal::WriteTransaction;

std::int64_t Ms(Timestamp t) { return t.time_since_epoch().count(); }
Timestamp FromMs(std::int64_t ms) { return Timestamp(std::chrono::milliseconds(ms)); }
std::optional<Timestamp> OptFromMs(const std::optional<std::int64_t>& ms) {
  if (!ms) return std::nullopt;
  return FromMs(*ms);
}

[[noreturn]] void Fail(ErrorCode code, const std::string& message) {
  throw StoreError(code, message);
}

// ---- a small JSON writer for the payloads of the events the store appends itself ------------
std::string JsonString(std::string_view s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) {
          static constexpr char kHex[] = "0123456789abcdef";
          out += "\\u00";
          out += kHex[c >> 4];
          out += kHex[c & 15];
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  out += '"';
  return out;
}

class Json {
 public:
  Json& Add(std::string_view key, std::string_view value) {
    return Raw(key, JsonString(value));
  }
  Json& Add(std::string_view key, const char* value) { return Add(key, std::string_view(value)); }
  Json& Add(std::string_view key, std::int64_t value) { return Raw(key, std::to_string(value)); }
  Json& Add(std::string_view key, int value) { return Raw(key, std::to_string(value)); }
  Json& Add(std::string_view key, bool value) { return Raw(key, value ? "true" : "false"); }
  std::string str() const { return "{" + body_ + "}"; }
  // `value` must be JSON text already (an array or object built by the caller).
  Json& Raw(std::string_view key, const std::string& value) {
    if (!body_.empty()) body_ += ',';
    body_ += JsonString(key);
    body_ += ':';
    body_ += value;
    return *this;
  }

 private:
  std::string body_;
};

std::string EntityOf(std::string_view kind, std::int64_t id) {
  return std::string(kind) + "/" + std::to_string(id);
}

// ---- the context of one write transaction ---------------------------------------------------
struct WriteCtx {
  Connection& c;
  Timestamp now;
  std::vector<Event> events;

  EventSeq Append(const std::string& topic, const std::string& entity, const std::string& payload) {
    if (topic.empty() || topic.size() > 64) {
      Fail(ErrorCode::kInvalidArgument, "event topic must be 1..64 characters, got " +
                                            std::to_string(topic.size()));
    }
    c.Prepare("INSERT INTO events(topic, entity, payload, created_at_ms) VALUES (?, ?, ?, ?)")
        .Bind(1, topic)
        .Bind(2, entity)
        .Bind(3, payload)
        .Bind(4, Ms(now))
        .Run();
    Event e{EventSeq(c.LastInsertRowId()), topic, entity, payload, now};
    events.push_back(e);
    return e.seq;
  }
};

// ---- row readers (column lists and the readers must match) ----------------------------------
constexpr const char* kVersionCols =
    "v.id, v.cage_id, v.version, v.content_hash, v.media_type, length(v.original), v.bar_count, "
    "v.import_report, v.created_at_ms";
constexpr int kVersionNCols = 9;

CageVersion ReadVersion(const Statement& s, int o) {
  CageVersion v;
  v.id = CageVersionId(s.Int(o + 0));
  v.cage = CageId(s.Int(o + 1));
  v.version = static_cast<int>(s.Int(o + 2));
  v.content_hash = s.Text(o + 3);
  v.media_type = s.Text(o + 4);
  v.original_size = s.Int(o + 5);
  v.bar_count = static_cast<int>(s.Int(o + 6));
  v.import_report = s.Text(o + 7);
  v.created_at = FromMs(s.Int(o + 8));
  return v;
}

const std::string kCageSelect = std::string("SELECT c.id, c.name, c.created_at_ms, ") +
                                kVersionCols +
                                " FROM cages c JOIN cage_versions v ON v.cage_id = c.id AND "
                                "v.version = (SELECT MAX(version) FROM cage_versions WHERE "
                                "cage_id = c.id) ";

Cage ReadCage(const Statement& s) {
  Cage c;
  c.id = CageId(s.Int(0));
  c.name = s.Text(1);
  c.created_at = FromMs(s.Int(2));
  c.latest = ReadVersion(s, 3);
  return c;
}

constexpr const char* kJobCols =
    "id, kind, state, cage_id, params, attempts, max_attempts, lease_owner, lease_expires_at_ms, "
    "cancel_requested, progress_done, progress_total, progress_note, result, result_plan_id, "
    "error, created_at_ms, updated_at_ms, started_at_ms, finished_at_ms";

Job ReadJob(const Statement& s) {
  Job j;
  j.id = JobId(s.Int(0));
  j.kind = s.Text(1);
  j.state = ParseJobState(s.Text(2)).value_or(JobState::kFailed);
  if (auto c = s.OptInt(3)) j.cage = CageId(*c);
  j.params = s.Text(4);
  j.attempts = static_cast<int>(s.Int(5));
  j.max_attempts = static_cast<int>(s.Int(6));
  j.lease_owner = s.OptText(7);
  j.lease_expires_at = OptFromMs(s.OptInt(8));
  j.cancel_requested = s.Int(9) != 0;
  j.progress.done = s.Int(10);
  j.progress.total = s.Int(11);
  j.progress.note = s.Text(12);
  j.result = s.Text(13);
  if (auto p = s.OptInt(14)) j.result_plan = PlanId(*p);
  j.error = s.Text(15);
  j.created_at = FromMs(s.Int(16));
  j.updated_at = FromMs(s.Int(17));
  j.started_at = OptFromMs(s.OptInt(18));
  j.finished_at = OptFromMs(s.OptInt(19));
  return j;
}

std::optional<Job> FindJob(Connection& c, JobId id) {
  Statement s = c.Prepare(std::string("SELECT ") + kJobCols + " FROM jobs WHERE id = ?");
  s.Bind(1, id.value());
  if (!s.Step()) return std::nullopt;
  return ReadJob(s);
}

Job LoadJob(Connection& c, JobId id) {
  auto j = FindJob(c, id);
  if (!j) Fail(ErrorCode::kNotFound, "job " + std::to_string(id.value()) + " does not exist");
  return *j;
}

constexpr const char* kPlanCols =
    "p.id, p.cage_version_id, v.cage_id, p.job_id, p.content_hash, p.created_at_ms, a.id, "
    "a.plan_hash, a.approved_by, a.approved_at_ms, p.replans_execution_id";

Plan ReadPlanMeta(const Statement& s) {
  Plan p;
  p.id = PlanId(s.Int(0));
  p.cage_version = CageVersionId(s.Int(1));
  p.cage = CageId(s.Int(2));
  if (auto j = s.OptInt(3)) p.job = JobId(*j);
  p.content_hash = s.Text(4);
  p.created_at = FromMs(s.Int(5));
  if (!s.IsNull(6)) {
    p.approval = Approval{ApprovalId(s.Int(6)), p.id, s.Text(7), s.Text(8), FromMs(s.Int(9))};
  }
  if (auto e = s.OptInt(10)) p.replans_execution = ExecutionId(*e);
  return p;
}

constexpr const char* kProgramCols =
    "pr.id, pr.plan_id, pr.format, pr.content_hash, pr.content, pr.created_at_ms";

Program ReadProgram(const Statement& s) {
  Program p;
  p.id = ProgramId(s.Int(0));
  p.plan = PlanId(s.Int(1));
  p.format = ParseProgramFormat(s.Text(2)).value_or(ProgramFormat::kJson);
  p.content_hash = s.Text(3);
  p.content = s.Text(4);
  p.created_at = FromMs(s.Int(5));
  return p;
}

// The same without the content (which can be tens of MB).
constexpr const char* kProgramMetaCols =
    "pr.id, pr.plan_id, pr.format, pr.content_hash, NULL, pr.created_at_ms";

Program ReadProgramMeta(const Statement& s) { return ReadProgram(s); }  // content: NULL -> ""

constexpr const char* kExecutionSelect =
    "SELECT e.id, e.program_id, pr.plan_id, pl.cage_version_id, e.cell_id, e.state, "
    "e.last_cell_seq, e.error, e.started_at_ms, e.finished_at_ms, e.paused, e.pause_kind, "
    "e.pause_cell_seq, e.pause_bar_id, e.pause_tie_id, e.pause_message, e.paused_at_ms, "
    "e.accepted_at_ms, e.superseded_by_plan_id FROM executions e "
    "JOIN programs pr ON pr.id = e.program_id JOIN plans pl ON pl.id = pr.plan_id ";

Execution ReadExecution(const Statement& s) {
  Execution e;
  e.id = ExecutionId(s.Int(0));
  e.program = ProgramId(s.Int(1));
  e.plan = PlanId(s.Int(2));
  e.cage_version = CageVersionId(s.Int(3));
  e.cell = CellId(s.Int(4));
  e.state = ParseExecutionState(s.Text(5)).value_or(ExecutionState::kFailed);
  e.last_cell_seq = s.Int(6);
  e.error = s.Text(7);
  e.started_at = FromMs(s.Int(8));
  e.finished_at = OptFromMs(s.OptInt(9));
  if (e.state == ExecutionState::kRunning && s.Int(10) != 0) {
    e.state = ExecutionState::kPaused;
    ExecutionPause p;
    p.kind = s.Text(11);
    p.cell_seq = s.OptInt(12).value_or(0);
    if (auto b = s.OptInt(13)) p.bar = model::RebarId(*b);
    if (auto t = s.OptInt(14)) p.tie = model::TieId(*t);
    p.message = s.Text(15);
    p.at = FromMs(s.OptInt(16).value_or(0));
    e.pause = std::move(p);
  }
  e.accepted_at = OptFromMs(s.OptInt(17));
  if (auto p = s.OptInt(18)) e.superseded_by = PlanId(*p);
  return e;
}

std::optional<Execution> FindExecution(Connection& c, ExecutionId id) {
  Statement s = c.Prepare(std::string(kExecutionSelect) + "WHERE e.id = ?");
  s.Bind(1, id.value());
  if (!s.Step()) return std::nullopt;
  return ReadExecution(s);
}

// NULL for a negative id ("none"), else the id.
std::optional<std::int64_t> NoneIfNegative(std::int64_t id) {
  if (id < 0) return std::nullopt;
  return id;
}

std::optional<Cell> FindCell(Connection& c, CellId id) {
  Statement s = c.Prepare("SELECT id, name, created_at_ms FROM cells WHERE id = ?");
  s.Bind(1, id.value());
  if (!s.Step()) return std::nullopt;
  return Cell{CellId(s.Int(0)), s.Text(1), FromMs(s.Int(2))};
}

void CheckLimit(int limit, int max) {
  if (limit < 1 || limit > max) {
    Fail(ErrorCode::kInvalidArgument,
         "limit must be 1.." + std::to_string(max) + ", got " + std::to_string(limit));
  }
}

void CheckVersionInput(const NewCageVersion& v) {
  if (v.media_type.empty() || v.media_type.size() > 255) {
    Fail(ErrorCode::kInvalidArgument, "cage media type must be 1..255 characters");
  }
  if (v.bar_count < 0) {
    Fail(ErrorCode::kInvalidArgument,
         "cage bar count must be >= 0, got " + std::to_string(v.bar_count));
  }
}

CageVersion InsertVersion(WriteCtx& w, CageId cage, int version, const NewCageVersion& in) {
  CageVersion v;
  v.cage = cage;
  v.version = version;
  v.content_hash = Sha256Hex(in.original);
  v.media_type = in.media_type;
  v.original_size = static_cast<std::int64_t>(in.original.size());
  v.bar_count = in.bar_count;
  v.import_report = in.import_report;
  v.created_at = w.now;
  w.c.Prepare(
         "INSERT INTO cage_versions(cage_id, version, content_hash, media_type, original, "
         "cage_document, import_report, bar_count, created_at_ms) "
         "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)")
      .Bind(1, cage.value())
      .Bind(2, version)
      .Bind(3, v.content_hash)
      .Bind(4, v.media_type)
      .BindBlob(5, in.original)
      .Bind(6, in.cage_document)
      .Bind(7, in.import_report)
      .Bind(8, v.bar_count)
      .Bind(9, Ms(w.now))
      .Run();
  v.id = CageVersionId(w.c.LastInsertRowId());
  return v;
}

// Checks that `worker` holds the running lease of job `id`; returns the job.
Job CheckLease(Connection& c, JobId id, const std::string& worker) {
  Job j = LoadJob(c, id);
  if (j.state != JobState::kRunning || j.lease_owner != worker) {
    Fail(ErrorCode::kLeaseLost,
         "job " + std::to_string(id.value()) + " is not running under worker '" + worker +
             "' (state " + std::string(ToString(j.state)) +
             (j.lease_owner ? ", lease held by '" + *j.lease_owner + "'" : std::string()) + ")");
  }
  return j;
}

std::string JobEvent(const Job& j, std::string_view type) {
  Json p;
  p.Add("type", type).Add("job_id", j.id.value()).Add("kind", j.kind).Add("state",
                                                                            ToString(j.state));
  if (j.cage) p.Add("cage_id", j.cage->value());
  p.Add("attempts", j.attempts);
  if (!j.error.empty()) p.Add("error", j.error);
  if (j.result_plan) p.Add("plan_id", j.result_plan->value());
  return p.str();
}

// Requeues (or fails, or cancels) one running job whose worker is gone.
void RescueJob(WriteCtx& w, const Job& j, std::string_view why) {
  const std::string owner = j.lease_owner.value_or("");
  std::string state;
  std::string error;
  if (j.cancel_requested) {
    state = "cancelled";
    error = "cancelled (worker '" + owner + "' gone: " + std::string(why) + ")";
  } else if (j.attempts >= j.max_attempts) {
    state = "failed";
    error = "gave up after " + std::to_string(j.attempts) + " attempts: worker '" + owner + "' " +
            std::string(why);
  } else {
    state = "queued";
    error = "requeued: worker '" + owner + "' " + std::string(why);
  }
  const bool final_state = state != "queued";
  w.c.Prepare(
         "UPDATE jobs SET state = ?, lease_owner = NULL, lease_expires_at_ms = NULL, error = ?, "
         "updated_at_ms = ?, finished_at_ms = ? WHERE id = ?")
      .Bind(1, state)
      .Bind(2, error)
      .Bind(3, Ms(w.now))
      .Bind(4, final_state ? std::optional<std::int64_t>(Ms(w.now)) : std::nullopt)
      .Bind(5, j.id.value())
      .Run();
  Job after = LoadJob(w.c, j.id);
  w.Append("job", EntityOf("job", j.id.value()),
           JobEvent(after, state == "queued" ? "job.requeued" : "job." + state));
}

std::string TokenHex(const std::uint8_t* bytes, std::size_t n) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < n; ++i) {
    out += kHex[bytes[i] >> 4];
    out += kHex[bytes[i] & 15];
  }
  return out;
}

std::string Placeholders(std::size_t n) {
  std::string s;
  for (std::size_t i = 0; i < n; ++i) s += i == 0 ? "?" : ", ?";
  return s;
}

// ---- the store ------------------------------------------------------------------------------
class SqliteStore final : public Store {
 public:
  SqliteStore(const SqliteOptions& options, std::unique_ptr<Connection> writer,
              std::vector<std::unique_ptr<Connection>> readers)
      : clock_(options.clock), writer_(std::move(writer)), readers_(std::move(readers)) {
    for (auto& r : readers_) free_.push_back(r.get());
  }

  // ---- transaction plumbing ----
  template <typename F>
  auto Write(F&& body) -> Result<std::invoke_result_t<F, WriteCtx&>> {
    using T = std::invoke_result_t<F, WriteCtx&>;
    std::lock_guard lock(write_mu_);
    try {
      WriteCtx ctx{*writer_, clock_(), {}};
      WriteTransaction tx(*writer_);
      if constexpr (std::is_void_v<T>) {
        body(ctx);
        tx.Commit();
        Notify(ctx.events);
        return Result<void>();
      } else {
        T value = body(ctx);
        tx.Commit();
        Notify(ctx.events);
        return value;
      }
    } catch (const StoreError& e) {
      return e.ToError();
    } catch (const std::exception& e) {
      return Error{ErrorCode::kInternal, e.what()};
    }
  }

  template <typename F>
  auto Read(F&& body) -> Result<std::invoke_result_t<F, Connection&>> {
    using T = std::invoke_result_t<F, Connection&>;
    Connection* c = Acquire();
    struct Release {
      SqliteStore* self;
      Connection* c;
      ~Release() { self->ReleaseReader(c); }
    } release{this, c};
    try {
      ReadTransaction tx(*c);
      if constexpr (std::is_void_v<T>) {
        body(*c);
        return Result<void>();
      } else {
        return body(*c);
      }
    } catch (const StoreError& e) {
      return e.ToError();
    } catch (const std::exception& e) {
      return Error{ErrorCode::kInternal, e.what()};
    }
  }

  Connection* Acquire() {
    std::unique_lock lock(pool_mu_);
    pool_cv_.wait(lock, [&] { return !free_.empty(); });
    Connection* c = free_.back();
    free_.pop_back();
    return c;
  }

  void ReleaseReader(Connection* c) {
    {
      std::lock_guard lock(pool_mu_);
      free_.push_back(c);
    }
    pool_cv_.notify_one();
  }

  void Notify(const std::vector<Event>& events) {
    if (events.empty()) return;
    std::lock_guard lock(listener_mu_);
    if (listener_) {
      try {
        listener_(events);
      } catch (...) {
        // The data is committed; a listener's failure must not turn the write into an error.
      }
    }
  }

  // ---- cages ----
  Result<Cage> CreateCage(const std::string& name, const NewCageVersion& version) override {
    return Write([&](WriteCtx& w) {
      if (name.empty() || name.size() > 256) {
        Fail(ErrorCode::kInvalidArgument,
             "cage name must be 1..256 characters, got " + std::to_string(name.size()));
      }
      CheckVersionInput(version);
      w.c.Prepare("INSERT INTO cages(name, created_at_ms) VALUES (?, ?)")
          .Bind(1, name)
          .Bind(2, Ms(w.now))
          .Run();
      Cage cage;
      cage.id = CageId(w.c.LastInsertRowId());
      cage.name = name;
      cage.created_at = w.now;
      cage.latest = InsertVersion(w, cage.id, 1, version);
      w.Append("cage", EntityOf("cage", cage.id.value()),
               Json()
                   .Add("type", "cage.created")
                   .Add("cage_id", cage.id.value())
                   .Add("version", 1)
                   .Add("cage_version_id", cage.latest.id.value())
                   .Add("name", name)
                   .Add("content_hash", cage.latest.content_hash)
                   .str());
      return cage;
    });
  }

  Result<CageVersion> AddCageVersion(CageId cage, const NewCageVersion& version) override {
    return Write([&](WriteCtx& w) {
      CheckVersionInput(version);
      Statement s = w.c.Prepare(
          "SELECT (SELECT MAX(version) FROM cage_versions WHERE cage_id = c.id) FROM cages c "
          "WHERE c.id = ?");
      s.Bind(1, cage.value());
      if (!s.Step()) {
        Fail(ErrorCode::kNotFound, "cage " + std::to_string(cage.value()) + " does not exist");
      }
      const int next = static_cast<int>(s.Int(0)) + 1;
      CageVersion v = InsertVersion(w, cage, next, version);
      w.Append("cage", EntityOf("cage", cage.value()),
               Json()
                   .Add("type", "cage.version_added")
                   .Add("cage_id", cage.value())
                   .Add("version", next)
                   .Add("cage_version_id", v.id.value())
                   .Add("content_hash", v.content_hash)
                   .str());
      return v;
    });
  }

  Result<Cage> GetCage(CageId cage) override {
    return Read([&](Connection& c) {
      Statement s = c.Prepare(kCageSelect + "WHERE c.id = ?");
      s.Bind(1, cage.value());
      if (!s.Step()) {
        Fail(ErrorCode::kNotFound, "cage " + std::to_string(cage.value()) + " does not exist");
      }
      return ReadCage(s);
    });
  }

  Result<CageVersion> GetCageVersion(CageVersionId version) override {
    return Read([&](Connection& c) {
      Statement s = c.Prepare(std::string("SELECT ") + kVersionCols +
                              " FROM cage_versions v WHERE v.id = ?");
      s.Bind(1, version.value());
      if (!s.Step()) {
        Fail(ErrorCode::kNotFound,
             "cage version " + std::to_string(version.value()) + " does not exist");
      }
      return ReadVersion(s, 0);
    });
  }

  Result<std::vector<CageVersion>> ListCageVersions(CageId cage) override {
    return Read([&](Connection& c) {
      {
        Statement e = c.Prepare("SELECT 1 FROM cages WHERE id = ?");
        e.Bind(1, cage.value());
        if (!e.Step()) {
          Fail(ErrorCode::kNotFound, "cage " + std::to_string(cage.value()) + " does not exist");
        }
      }
      Statement s = c.Prepare(std::string("SELECT ") + kVersionCols +
                              " FROM cage_versions v WHERE v.cage_id = ? ORDER BY v.version");
      s.Bind(1, cage.value());
      std::vector<CageVersion> out;
      while (s.Step()) out.push_back(ReadVersion(s, 0));
      return out;
    });
  }

  Result<CageContent> GetCageContent(CageVersionId version) override {
    return Read([&](Connection& c) {
      Statement s = c.Prepare("SELECT original, cage_document FROM cage_versions WHERE id = ?");
      s.Bind(1, version.value());
      if (!s.Step()) {
        Fail(ErrorCode::kNotFound,
             "cage version " + std::to_string(version.value()) + " does not exist");
      }
      return CageContent{s.Text(0), s.Text(1)};
    });
  }

  Result<CagePage> ListCages(std::optional<CageId> cursor, int limit) override {
    return Read([&](Connection& c) {
      CheckLimit(limit, 1000);
      Statement s = c.Prepare(kCageSelect + "WHERE c.id < ? ORDER BY c.id DESC LIMIT ?");
      s.Bind(1, cursor ? cursor->value() : INT64_MAX).Bind(2, limit + 1);
      CagePage page;
      while (s.Step()) page.items.push_back(ReadCage(s));
      if (static_cast<int>(page.items.size()) > limit) {
        page.items.pop_back();
        page.next_cursor = page.items.back().id;
      }
      return page;
    });
  }

  Result<void> DeleteCage(CageId cage) override {
    return Write([&](WriteCtx& w) {
      const std::string what = "cage " + std::to_string(cage.value());
      {
        Statement s = w.c.Prepare("SELECT 1 FROM cages WHERE id = ?");
        s.Bind(1, cage.value());
        if (!s.Step()) Fail(ErrorCode::kNotFound, what + " does not exist");
      }
      {
        Statement s = w.c.Prepare(
            "SELECT p.id, a.approved_by FROM plans p JOIN cage_versions v ON v.id = "
            "p.cage_version_id JOIN approvals a ON a.plan_id = p.id WHERE v.cage_id = ? "
            "ORDER BY p.id LIMIT 1");
        s.Bind(1, cage.value());
        if (s.Step()) {
          Fail(ErrorCode::kInUse, what + " cannot be deleted: its plan " +
                                      std::to_string(s.Int(0)) + " is approved (by " +
                                      s.Text(1) + ")");
        }
      }
      {
        Statement s = w.c.Prepare(
            "SELECT id, state FROM jobs WHERE cage_id = ? AND state IN ('queued', 'running') "
            "ORDER BY id LIMIT 1");
        s.Bind(1, cage.value());
        if (s.Step()) {
          Fail(ErrorCode::kInUse, what + " cannot be deleted: its job " +
                                      std::to_string(s.Int(0)) + " is " + s.Text(1));
        }
      }
      w.c.Prepare("DELETE FROM cages WHERE id = ?").Bind(1, cage.value()).Run();
      w.Append("cage", EntityOf("cage", cage.value()),
               Json().Add("type", "cage.deleted").Add("cage_id", cage.value()).str());
    });
  }

  // ---- cells ----
  Result<Cell> EnsureCell(const std::string& name) override {
    return Write([&](WriteCtx& w) {
      if (name.empty() || name.size() > 128) {
        Fail(ErrorCode::kInvalidArgument,
             "cell name must be 1..128 characters, got " + std::to_string(name.size()));
      }
      w.c.Prepare("INSERT INTO cells(name, created_at_ms) VALUES (?, ?) ON CONFLICT(name) DO "
                  "NOTHING")
          .Bind(1, name)
          .Bind(2, Ms(w.now))
          .Run();
      Statement s = w.c.Prepare("SELECT id, name, created_at_ms FROM cells WHERE name = ?");
      s.Bind(1, name);
      if (!s.Step()) Fail(ErrorCode::kInternal, "cell '" + name + "' vanished");
      return Cell{CellId(s.Int(0)), s.Text(1), FromMs(s.Int(2))};
    });
  }

  Result<Cell> GetCell(CellId cell) override {
    return Read([&](Connection& c) {
      auto found = FindCell(c, cell);
      if (!found) {
        Fail(ErrorCode::kNotFound, "cell " + std::to_string(cell.value()) + " does not exist");
      }
      return *found;
    });
  }

  Result<Cell> GetCellByName(const std::string& name) override {
    return Read([&](Connection& c) {
      Statement s = c.Prepare("SELECT id, name, created_at_ms FROM cells WHERE name = ?");
      s.Bind(1, name);
      if (!s.Step()) Fail(ErrorCode::kNotFound, "cell '" + name + "' does not exist");
      return Cell{CellId(s.Int(0)), s.Text(1), FromMs(s.Int(2))};
    });
  }

  Result<std::vector<Cell>> ListCells() override {
    return Read([&](Connection& c) {
      Statement s = c.Prepare("SELECT id, name, created_at_ms FROM cells ORDER BY id");
      std::vector<Cell> out;
      while (s.Step()) out.push_back(Cell{CellId(s.Int(0)), s.Text(1), FromMs(s.Int(2))});
      return out;
    });
  }

  // ---- jobs ----
  Result<std::optional<Job>> FindJobByIdempotencyKey(const IdempotencyKey& k) override {
    return Read([&](Connection& c) -> std::optional<Job> {
      Statement s = c.Prepare(
          "SELECT id, idempotency_request_hash FROM jobs WHERE idempotency_route = ? AND "
          "idempotency_key = ?");
      s.Bind(1, k.route).Bind(2, k.key);
      if (!s.Step()) return std::nullopt;
      if (s.Text(1) != k.request_hash) {
        Fail(ErrorCode::kConflict, "Idempotency-Key '" + k.key + "' was already used on " +
                                       k.route + " for a different request");
      }
      const JobId id(s.Int(0));
      return LoadJob(c, id);
    });
  }

  Result<EnqueueResult> EnqueueJob(const NewJob& job) override {
    return Write([&](WriteCtx& w) {
      if (job.kind.empty() || job.kind.size() > 64) {
        Fail(ErrorCode::kInvalidArgument, "job kind must be 1..64 characters");
      }
      if (job.max_attempts < 1) {
        Fail(ErrorCode::kInvalidArgument,
             "max_attempts must be >= 1, got " + std::to_string(job.max_attempts));
      }
      if (job.idempotency) {
        const IdempotencyKey& k = *job.idempotency;
        if (k.key.empty() || k.key.size() > 255) {
          Fail(ErrorCode::kInvalidArgument, "Idempotency-Key must be 1..255 characters");
        }
        Statement s = w.c.Prepare(
            "SELECT id, idempotency_request_hash FROM jobs WHERE idempotency_route = ? AND "
            "idempotency_key = ?");
        s.Bind(1, k.route).Bind(2, k.key);
        if (s.Step()) {
          if (s.Text(1) != k.request_hash) {
            Fail(ErrorCode::kConflict, "Idempotency-Key '" + k.key + "' was already used on " +
                                           k.route + " for a different request");
          }
          return EnqueueResult{LoadJob(w.c, JobId(s.Int(0))), false};
        }
      }
      if (job.cage) {
        Statement s = w.c.Prepare("SELECT 1 FROM cages WHERE id = ?");
        s.Bind(1, job.cage->value());
        if (!s.Step()) {
          Fail(ErrorCode::kNotFound,
               "cage " + std::to_string(job.cage->value()) + " does not exist");
        }
      }
      w.c.Prepare(
             "INSERT INTO jobs(kind, state, cage_id, params, max_attempts, idempotency_route, "
             "idempotency_key, idempotency_request_hash, created_at_ms, updated_at_ms) "
             "VALUES (?, 'queued', ?, ?, ?, ?, ?, ?, ?, ?)")
          .Bind(1, job.kind)
          .Bind(2, job.cage ? std::optional<std::int64_t>(job.cage->value()) : std::nullopt)
          .Bind(3, job.params)
          .Bind(4, job.max_attempts)
          .Bind(5, job.idempotency ? std::optional<std::string>(job.idempotency->route)
                                   : std::nullopt)
          .Bind(6, job.idempotency ? std::optional<std::string>(job.idempotency->key)
                                   : std::nullopt)
          .Bind(7, job.idempotency ? std::optional<std::string>(job.idempotency->request_hash)
                                   : std::nullopt)
          .Bind(8, Ms(w.now))
          .Bind(9, Ms(w.now))
          .Run();
      Job j = LoadJob(w.c, JobId(w.c.LastInsertRowId()));
      w.Append("job", EntityOf("job", j.id.value()), JobEvent(j, "job.queued"));
      return EnqueueResult{j, true};
    });
  }

  Result<Job> GetJob(JobId job) override {
    return Read([&](Connection& c) { return LoadJob(c, job); });
  }

  Result<std::vector<Job>> ListJobsForCage(CageId cage, int limit) override {
    return Read([&](Connection& c) {
      CheckLimit(limit, 1000);
      Statement s = c.Prepare(std::string("SELECT ") + kJobCols +
                              " FROM jobs WHERE cage_id = ? ORDER BY id DESC LIMIT ?");
      s.Bind(1, cage.value()).Bind(2, limit);
      std::vector<Job> out;
      while (s.Step()) out.push_back(ReadJob(s));
      return out;
    });
  }

  Result<std::optional<Job>> ClaimNextJob(const std::string& worker_id,
                                          std::chrono::milliseconds lease_duration,
                                          const std::vector<std::string>& kinds) override {
    return Write([&](WriteCtx& w) -> std::optional<Job> {
      if (worker_id.empty()) Fail(ErrorCode::kInvalidArgument, "worker id must not be empty");
      if (lease_duration.count() <= 0) {
        Fail(ErrorCode::kInvalidArgument, "lease duration must be positive");
      }
      std::string sql = "SELECT id FROM jobs WHERE state = 'queued'";
      if (!kinds.empty()) sql += " AND kind IN (" + Placeholders(kinds.size()) + ")";
      sql += " ORDER BY id LIMIT 1";
      std::int64_t id = 0;
      {
        Statement s = w.c.Prepare(sql);
        for (std::size_t i = 0; i < kinds.size(); ++i) s.Bind(static_cast<int>(i + 1), kinds[i]);
        if (!s.Step()) return std::nullopt;
        id = s.Int(0);
      }
      w.c.Prepare(
             "UPDATE jobs SET state = 'running', attempts = attempts + 1, lease_owner = ?, "
             "lease_expires_at_ms = ?, started_at_ms = ?, updated_at_ms = ? WHERE id = ?")
          .Bind(1, worker_id)
          .Bind(2, Ms(w.now + lease_duration))
          .Bind(3, Ms(w.now))
          .Bind(4, Ms(w.now))
          .Bind(5, id)
          .Run();
      Job j = LoadJob(w.c, JobId(id));
      w.Append("job", EntityOf("job", id), JobEvent(j, "job.running"));
      return j;
    });
  }

  Result<LeaseRenewal> RenewLease(JobId job, const std::string& worker_id,
                                  std::chrono::milliseconds lease_duration) override {
    return Write([&](WriteCtx& w) {
      if (lease_duration.count() <= 0) {
        Fail(ErrorCode::kInvalidArgument, "lease duration must be positive");
      }
      Job j = CheckLease(w.c, job, worker_id);
      const Timestamp expires = w.now + lease_duration;
      w.c.Prepare("UPDATE jobs SET lease_expires_at_ms = ?, updated_at_ms = ? WHERE id = ?")
          .Bind(1, Ms(expires))
          .Bind(2, Ms(w.now))
          .Bind(3, job.value())
          .Run();
      return LeaseRenewal{expires, j.cancel_requested};
    });
  }

  Result<EventSeq> UpdateJobProgress(JobId job, const std::string& worker_id,
                                     const JobProgress& progress) override {
    return Write([&](WriteCtx& w) {
      Job j = CheckLease(w.c, job, worker_id);
      w.c.Prepare(
             "UPDATE jobs SET progress_done = ?, progress_total = ?, progress_note = ?, "
             "updated_at_ms = ? WHERE id = ?")
          .Bind(1, progress.done)
          .Bind(2, progress.total)
          .Bind(3, progress.note)
          .Bind(4, Ms(w.now))
          .Bind(5, job.value())
          .Run();
      Json p;
      p.Add("type", "job.progress").Add("job_id", job.value());
      if (j.cage) p.Add("cage_id", j.cage->value());
      p.Add("done", progress.done).Add("total", progress.total).Add("note", progress.note);
      std::string finished = "[";
      for (const JobBarOutcome& b : progress.bars_finished) {
        if (finished.size() > 1) finished += ',';
        finished += Json()
                        .Add("bar", b.bar.value())
                        .Add("mark", b.mark)
                        .Add("status", b.status)
                        .Add("message", b.message)
                        .Add("reused", b.reused)
                        .str();
      }
      p.Raw("bars_finished", finished + "]");
      return w.Append("job", EntityOf("job", job.value()), p.str());
    });
  }

  Result<Job> CompleteJob(JobId job, const std::string& worker_id, const std::string& result,
                          std::optional<PlanId> plan) override {
    return Write([&](WriteCtx& w) {
      CheckLease(w.c, job, worker_id);
      if (plan) {
        Statement s = w.c.Prepare("SELECT 1 FROM plans WHERE id = ?");
        s.Bind(1, plan->value());
        if (!s.Step()) {
          Fail(ErrorCode::kNotFound, "plan " + std::to_string(plan->value()) + " does not exist");
        }
      }
      w.c.Prepare(
             "UPDATE jobs SET state = 'succeeded', lease_owner = NULL, lease_expires_at_ms = NULL, "
             "result = ?, result_plan_id = ?, error = '', updated_at_ms = ?, finished_at_ms = ? "
             "WHERE id = ?")
          .Bind(1, result)
          .Bind(2, plan ? std::optional<std::int64_t>(plan->value()) : std::nullopt)
          .Bind(3, Ms(w.now))
          .Bind(4, Ms(w.now))
          .Bind(5, job.value())
          .Run();
      Job j = LoadJob(w.c, job);
      w.Append("job", EntityOf("job", job.value()), JobEvent(j, "job.succeeded"));
      return j;
    });
  }

  Result<Job> FailJob(JobId job, const std::string& worker_id, const std::string& error,
                      bool retry) override {
    return Write([&](WriteCtx& w) {
      Job before = CheckLease(w.c, job, worker_id);
      const bool requeue = retry && before.attempts < before.max_attempts;
      w.c.Prepare(
             "UPDATE jobs SET state = ?, lease_owner = NULL, lease_expires_at_ms = NULL, "
             "error = ?, updated_at_ms = ?, finished_at_ms = ? WHERE id = ?")
          .Bind(1, requeue ? "queued" : "failed")
          .Bind(2, error)
          .Bind(3, Ms(w.now))
          .Bind(4, requeue ? std::nullopt : std::optional<std::int64_t>(Ms(w.now)))
          .Bind(5, job.value())
          .Run();
      Job j = LoadJob(w.c, job);
      w.Append("job", EntityOf("job", job.value()),
               JobEvent(j, requeue ? "job.requeued" : "job.failed"));
      return j;
    });
  }

  Result<Job> FinishCancelledJob(JobId job, const std::string& worker_id) override {
    return Write([&](WriteCtx& w) {
      CheckLease(w.c, job, worker_id);
      w.c.Prepare(
             "UPDATE jobs SET state = 'cancelled', lease_owner = NULL, lease_expires_at_ms = NULL, "
             "error = 'cancelled', updated_at_ms = ?, finished_at_ms = ? WHERE id = ?")
          .Bind(1, Ms(w.now))
          .Bind(2, Ms(w.now))
          .Bind(3, job.value())
          .Run();
      Job j = LoadJob(w.c, job);
      w.Append("job", EntityOf("job", job.value()), JobEvent(j, "job.cancelled"));
      return j;
    });
  }

  Result<Job> CancelJob(JobId job) override {
    return Write([&](WriteCtx& w) {
      Job j = LoadJob(w.c, job);
      if (j.state == JobState::kQueued) {
        w.c.Prepare(
               "UPDATE jobs SET state = 'cancelled', error = 'cancelled', updated_at_ms = ?, "
               "finished_at_ms = ? WHERE id = ?")
            .Bind(1, Ms(w.now))
            .Bind(2, Ms(w.now))
            .Bind(3, job.value())
            .Run();
        j = LoadJob(w.c, job);
        w.Append("job", EntityOf("job", job.value()), JobEvent(j, "job.cancelled"));
      } else if (j.state == JobState::kRunning && !j.cancel_requested) {
        w.c.Prepare("UPDATE jobs SET cancel_requested = 1, updated_at_ms = ? WHERE id = ?")
            .Bind(1, Ms(w.now))
            .Bind(2, job.value())
            .Run();
        j = LoadJob(w.c, job);
        w.Append("job", EntityOf("job", job.value()), JobEvent(j, "job.cancel_requested"));
      }
      return j;
    });
  }

  Result<std::vector<JobId>> RequeueExpiredLeases() override {
    return Write([&](WriteCtx& w) {
      std::vector<Job> expired;
      {
        Statement s = w.c.Prepare(std::string("SELECT ") + kJobCols +
                                  " FROM jobs WHERE state = 'running' AND lease_expires_at_ms <= "
                                  "? ORDER BY id");
        s.Bind(1, Ms(w.now));
        while (s.Step()) expired.push_back(ReadJob(s));
      }
      std::vector<JobId> out;
      for (const Job& j : expired) {
        RescueJob(w, j, "let its lease expire");
        out.push_back(j.id);
      }
      return out;
    });
  }

  Result<std::vector<JobId>> RequeueRunningJobs() override {
    return Write([&](WriteCtx& w) {
      std::vector<Job> running;
      {
        Statement s = w.c.Prepare(std::string("SELECT ") + kJobCols +
                                  " FROM jobs WHERE state = 'running' ORDER BY id");
        while (s.Step()) running.push_back(ReadJob(s));
      }
      std::vector<JobId> out;
      for (const Job& j : running) {
        RescueJob(w, j, "stopped with the previous server process");
        out.push_back(j.id);
      }
      return out;
    });
  }

  Result<JobCounts> CountJobsByState() override {
    return Read([&](Connection& c) {
      Statement s = c.Prepare("SELECT state, COUNT(*) FROM jobs GROUP BY state");
      JobCounts n;
      while (s.Step()) {
        const auto state = ParseJobState(s.Text(0));
        const std::int64_t k = s.Int(1);
        if (!state) continue;
        switch (*state) {
          case JobState::kQueued: n.queued = k; break;
          case JobState::kRunning: n.running = k; break;
          case JobState::kSucceeded: n.succeeded = k; break;
          case JobState::kFailed: n.failed = k; break;
          case JobState::kCancelled: n.cancelled = k; break;
        }
      }
      return n;
    });
  }

  // ---- plans ----
  Result<Plan> InsertPlan(const NewPlan& plan) override {
    return Write([&](WriteCtx& w) {
      CageId cage;
      {
        Statement s = w.c.Prepare("SELECT cage_id FROM cage_versions WHERE id = ?");
        s.Bind(1, plan.cage_version.value());
        if (!s.Step()) {
          Fail(ErrorCode::kNotFound, "cage version " +
                                         std::to_string(plan.cage_version.value()) +
                                         " does not exist");
        }
        cage = CageId(s.Int(0));
      }
      if (plan.job && !FindJob(w.c, *plan.job)) {
        Fail(ErrorCode::kNotFound, "job " + std::to_string(plan.job->value()) + " does not exist");
      }
      if (plan.replans_execution) {
        auto ex = FindExecution(w.c, *plan.replans_execution);
        if (!ex) {
          Fail(ErrorCode::kNotFound, "execution " +
                                         std::to_string(plan.replans_execution->value()) +
                                         " (the one replanned) does not exist");
        }
        if (ex->cage_version != plan.cage_version) {
          Fail(ErrorCode::kInvalidArgument,
               "execution " + std::to_string(plan.replans_execution->value()) +
                   " builds cage version " + std::to_string(ex->cage_version.value()) +
                   ", not " + std::to_string(plan.cage_version.value()));
        }
      }
      std::set<std::int64_t> seen;
      for (std::size_t i = 0; i < plan.bars.size(); ++i) {
        const PlannedBar& b = plan.bars[i];
        if (!b.bar.is_valid() || b.ties_total < 0 || !seen.insert(b.bar.value()).second) {
          Fail(ErrorCode::kInvalidArgument,
               "plan bar " + std::to_string(i) + " (bar id " + std::to_string(b.bar.value()) +
                   "): bar ids must be >= 0 and unique, ties_total >= 0");
        }
      }
      Plan p;
      p.cage_version = plan.cage_version;
      p.cage = cage;
      p.job = plan.job;
      p.content_hash = Sha256Hex(plan.document);
      p.document = plan.document;
      p.report = plan.report;
      p.created_at = w.now;
      p.replans_execution = plan.replans_execution;
      w.c.Prepare(
             "INSERT INTO plans(cage_version_id, job_id, content_hash, document, report, "
             "created_at_ms, replans_execution_id) VALUES (?, ?, ?, ?, ?, ?, ?)")
          .Bind(1, plan.cage_version.value())
          .Bind(2, plan.job ? std::optional<std::int64_t>(plan.job->value()) : std::nullopt)
          .Bind(3, p.content_hash)
          .Bind(4, plan.document)
          .Bind(5, plan.report)
          .Bind(6, Ms(w.now))
          .Bind(7, plan.replans_execution
                       ? std::optional<std::int64_t>(plan.replans_execution->value())
                       : std::nullopt)
          .Run();
      p.id = PlanId(w.c.LastInsertRowId());
      for (const PlannedBar& b : plan.bars) {
        w.c.Prepare("INSERT INTO plan_bars(plan_id, bar_id, ties_total) VALUES (?, ?, ?)")
            .Bind(1, p.id.value())
            .Bind(2, b.bar.value())
            .Bind(3, b.ties_total)
            .Run();
        w.c.Prepare(
               "INSERT INTO bar_status(cage_version_id, bar_id, state, ties_total, plan_id, "
               "updated_at_ms) VALUES (?, ?, 'planned', ?, ?, ?) "
               "ON CONFLICT(cage_version_id, bar_id) DO UPDATE SET ties_total = "
               "excluded.ties_total, ties_done = 0, plan_id = excluded.plan_id, updated_at_ms = "
               "excluded.updated_at_ms WHERE bar_status.state = 'planned'")
            .Bind(1, plan.cage_version.value())
            .Bind(2, b.bar.value())
            .Bind(3, b.ties_total)
            .Bind(4, p.id.value())
            .Bind(5, Ms(w.now))
            .Run();
      }
      Json e;
      e.Add("type", "plan.created")
          .Add("plan_id", p.id.value())
          .Add("cage_id", cage.value())
          .Add("cage_version_id", plan.cage_version.value())
          .Add("content_hash", p.content_hash);
      if (plan.job) e.Add("job_id", plan.job->value());
      if (plan.replans_execution) e.Add("replans_execution_id", plan.replans_execution->value());
      w.Append("plan", EntityOf("plan", p.id.value()), e.str());
      return p;
    });
  }

  Result<Plan> GetPlan(PlanId plan) override {
    return Read([&](Connection& c) {
      Statement s = c.Prepare(std::string("SELECT ") + kPlanCols +
                              ", p.document, p.report FROM plans p JOIN cage_versions v ON v.id = "
                              "p.cage_version_id LEFT JOIN approvals a ON a.plan_id = p.id "
                              "WHERE p.id = ?");
      s.Bind(1, plan.value());
      if (!s.Step()) {
        Fail(ErrorCode::kNotFound, "plan " + std::to_string(plan.value()) + " does not exist");
      }
      Plan p = ReadPlanMeta(s);
      p.document = s.Text(11);
      p.report = s.Text(12);
      return p;
    });
  }

  Result<std::vector<Plan>> ListPlans(CageVersionId version) override {
    return Read([&](Connection& c) {
      Statement s = c.Prepare(std::string("SELECT ") + kPlanCols +
                              " FROM plans p JOIN cage_versions v ON v.id = p.cage_version_id "
                              "LEFT JOIN approvals a ON a.plan_id = p.id WHERE p.cage_version_id "
                              "= ? ORDER BY p.id DESC");
      s.Bind(1, version.value());
      std::vector<Plan> out;
      while (s.Step()) out.push_back(ReadPlanMeta(s));
      return out;
    });
  }

  Result<PlanPage> ListPlansForCage(CageId cage, std::optional<PlanId> cursor,
                                    int limit) override {
    return Read([&](Connection& c) {
      CheckLimit(limit, 1000);
      {
        Statement s = c.Prepare("SELECT 1 FROM cages WHERE id = ?");
        s.Bind(1, cage.value());
        if (!s.Step()) {
          Fail(ErrorCode::kNotFound, "cage " + std::to_string(cage.value()) + " does not exist");
        }
      }
      // The report's totals, read by SQLite's JSON functions (only when the report is JSON and
      // the value has the expected type), so that no report text leaves the database.
      auto total = [](const char* key) {
        return std::string(", CASE WHEN json_valid(p.report) AND json_type(p.report, '$.") + key +
               "') = 'integer' THEN json_extract(p.report, '$." + key + "') END";
      };
      Statement s = c.Prepare(
          std::string("SELECT ") + kPlanCols + total("bars_total") + total("bars_planned") +
          total("bars_failed") +
          ", CASE WHEN json_valid(p.report) AND json_type(p.report, '$.verified') IN ('true', "
          "'false') THEN json_extract(p.report, '$.verified') END"
          " FROM plans p JOIN cage_versions v ON v.id = p.cage_version_id LEFT JOIN approvals a "
          "ON a.plan_id = p.id WHERE v.cage_id = ? AND p.id < ? ORDER BY p.id DESC LIMIT ?");
      s.Bind(1, cage.value())
          .Bind(2, cursor ? cursor->value() : INT64_MAX)
          .Bind(3, limit + 1);
      PlanPage page;
      while (s.Step()) {
        PlanSummary p;
        p.plan = ReadPlanMeta(s);
        p.bars_total = s.OptInt(11);
        p.bars_planned = s.OptInt(12);
        p.bars_failed = s.OptInt(13);
        if (auto v = s.OptInt(14)) p.verified = *v != 0;
        page.items.push_back(std::move(p));
      }
      if (static_cast<int>(page.items.size()) > limit) {
        page.items.pop_back();
        page.next_cursor = page.items.back().plan.id;
      }
      return page;
    });
  }

  Result<Approval> ApprovePlan(PlanId plan, const std::string& expected_hash,
                               const std::string& who) override {
    return Write([&](WriteCtx& w) { return ApproveInTx(w, plan, expected_hash, who); });
  }

  Result<ApprovalWithPrograms> ApprovePlanWithPrograms(PlanId plan, const std::string& expected_hash,
                                                       const std::string& who,
                                                       const std::vector<NewProgram>& programs) override {
    return Write([&](WriteCtx& w) {
      // Programs first (the plan is still unapproved, so an earlier unapproved program of a
      // format is replaced), then the approval; a failure of either rolls back both.
      {
        Statement s = w.c.Prepare("SELECT 1 FROM plans WHERE id = ?");
        s.Bind(1, plan.value());
        if (!s.Step()) {
          Fail(ErrorCode::kNotFound, "plan " + std::to_string(plan.value()) + " does not exist");
        }
      }
      ApprovalWithPrograms out;
      for (const NewProgram& p : programs) {
        const Program stored = PutProgramInTx(w, plan, p.format, p.content);
        out.programs.push_back({stored.id, stored.format, stored.content_hash});
      }
      out.approval = ApproveInTx(w, plan, expected_hash, who);
      return out;
    });
  }

  Approval ApproveInTx(WriteCtx& w, PlanId plan, const std::string& expected_hash,
                       const std::string& who) {
    const std::string what = "plan " + std::to_string(plan.value());
    if (who.empty() || who.size() > 256) {
      Fail(ErrorCode::kInvalidArgument, "approver must be 1..256 characters");
    }
    std::string hash;
    std::int64_t version = 0;
    std::optional<std::int64_t> replans;
    {
      Statement s = w.c.Prepare(
          "SELECT p.content_hash, p.cage_version_id, a.approved_by, a.approved_at_ms, "
          "p.replans_execution_id FROM plans p LEFT JOIN approvals a ON a.plan_id = p.id "
          "WHERE p.id = ?");
      s.Bind(1, plan.value());
      if (!s.Step()) Fail(ErrorCode::kNotFound, what + " does not exist");
      hash = s.Text(0);
      version = s.Int(1);
      if (hash != expected_hash) {
        Fail(ErrorCode::kStale, what + " has content hash " + hash + ", not " + expected_hash);
      }
      if (!s.IsNull(2)) {
        Fail(ErrorCode::kConflict, what + " is already approved by " + s.Text(2));
      }
      replans = s.OptInt(4);
    }
    w.c.Prepare(
           "INSERT INTO approvals(plan_id, plan_hash, approved_by, approved_at_ms) "
           "VALUES (?, ?, ?, ?)")
        .Bind(1, plan.value())
        .Bind(2, hash)
        .Bind(3, who)
        .Bind(4, Ms(w.now))
        .Run();
    Approval a{ApprovalId(w.c.LastInsertRowId()), plan, hash, who, w.now};
    if (replans) {
      // A replan: the execution it continues must still be stopped (paused or failed); it ends
      // here, and the remaining bars (whatever state the failure left them in) are this plan's.
      auto ex = FindExecution(w.c, ExecutionId(*replans));
      if (!ex) Fail(ErrorCode::kNotFound, "execution " + std::to_string(*replans) + " does not exist");
      if (ex->state != ExecutionState::kPaused && ex->state != ExecutionState::kFailed) {
        Fail(ErrorCode::kInvalidState,
             what + " replans execution " + std::to_string(*replans) + ", which is " +
                 std::string(ToString(ex->state)) +
                 " (only a paused or failed execution can be superseded by a replan)");
      }
      if (ex->superseded_by) {
        Fail(ErrorCode::kInvalidState, "execution " + std::to_string(*replans) +
                                           " was already superseded by plan " +
                                           std::to_string(ex->superseded_by->value()));
      }
      w.c.Prepare(
             "UPDATE executions SET state = CASE WHEN state = 'running' THEN 'cancelled' ELSE "
             "state END, paused = 0, error = CASE WHEN state = 'running' THEN ? ELSE error END, "
             "finished_at_ms = coalesce(finished_at_ms, ?), superseded_by_plan_id = ? WHERE id = ?")
          .Bind(1, "superseded by plan " + std::to_string(plan.value()) + " (replan of the rest)")
          .Bind(2, Ms(w.now))
          .Bind(3, plan.value())
          .Bind(4, *replans)
          .Run();
      w.c.Prepare(
             "UPDATE bar_status SET state = 'approved', ties_done = 0, failure_reason = '', "
             "ties_total = (SELECT ties_total FROM plan_bars WHERE plan_id = ?1 AND bar_id = "
             "bar_status.bar_id), plan_id = ?1, updated_at_ms = ?2 WHERE cage_version_id = ?3 AND "
             "bar_id IN (SELECT bar_id FROM plan_bars WHERE plan_id = ?1) AND state <> 'tied'")
          .Bind(1, plan.value())
          .Bind(2, Ms(w.now))
          .Bind(3, version)
          .Run();
      w.Append("execution", EntityOf("execution", *replans),
               Json()
                   .Add("type", "execution.superseded")
                   .Add("execution_id", *replans)
                   .Add("cage_version_id", version)
                   .Add("superseded_by_plan_id", plan.value())
                   .str());
    }
    // The plan's bars become approved unless the cell is already building them.
    w.c.Prepare(
           "INSERT INTO bar_status(cage_version_id, bar_id, state, ties_total, plan_id, "
           "updated_at_ms) SELECT ?, bar_id, 'approved', ties_total, plan_id, ? FROM plan_bars "
           "WHERE plan_id = ? ON CONFLICT(cage_version_id, bar_id) DO UPDATE SET state = "
           "'approved', ties_total = excluded.ties_total, ties_done = 0, plan_id = "
           "excluded.plan_id, updated_at_ms = excluded.updated_at_ms WHERE bar_status.state IN "
           "('planned', 'approved')")
        .Bind(1, version)
        .Bind(2, Ms(w.now))
        .Bind(3, plan.value())
        .Run();
    Json e;
    e.Add("type", "plan.approved")
        .Add("plan_id", plan.value())
        .Add("cage_version_id", version)
        .Add("content_hash", hash)
        .Add("approved_by", who);
    if (replans) e.Add("replans_execution_id", *replans);
    w.Append("plan", EntityOf("plan", plan.value()), e.str());
    return a;
  }

  Result<Program> PutProgram(PlanId plan, ProgramFormat format,
                             const std::string& content) override {
    return Write([&](WriteCtx& w) {
      Program p = PutProgramInTx(w, plan, format, content);
      p.content = content;
      return p;
    });
  }

  // The stored program without its content (`content` is it: not copied for the answer).
  Program PutProgramInTx(WriteCtx& w, PlanId plan, ProgramFormat format,
                         const std::string& content) {
    const std::string what = "plan " + std::to_string(plan.value());
    bool approved = false;
    {
      Statement s = w.c.Prepare(
          "SELECT EXISTS (SELECT 1 FROM approvals WHERE plan_id = p.id) FROM plans p WHERE "
          "p.id = ?");
      s.Bind(1, plan.value());
      if (!s.Step()) Fail(ErrorCode::kNotFound, what + " does not exist");
      approved = s.Int(0) != 0;
    }
    const std::string hash = Sha256Hex(content);
    {
      Statement s = w.c.Prepare(std::string("SELECT ") + kProgramMetaCols +
                                " FROM programs pr WHERE pr.plan_id = ? AND pr.format = ?");
      s.Bind(1, plan.value()).Bind(2, ToString(format));
      if (s.Step()) {
        Program existing = ReadProgramMeta(s);
        if (existing.content_hash == hash) return existing;
        if (approved) {
          Fail(ErrorCode::kConflict, what + " is approved; its " +
                                         std::string(ToString(format)) +
                                         " program is immutable");
        }
      }
    }
    w.c.Prepare("DELETE FROM programs WHERE plan_id = ? AND format = ?")
        .Bind(1, plan.value())
        .Bind(2, ToString(format))
        .Run();
    w.c.Prepare(
           "INSERT INTO programs(plan_id, format, content_hash, content, created_at_ms) "
           "VALUES (?, ?, ?, ?, ?)")
        .Bind(1, plan.value())
        .Bind(2, ToString(format))
        .Bind(3, hash)
        .BindUncopied(4, content)
        .Bind(5, Ms(w.now))
        .Run();
    return Program{ProgramId(w.c.LastInsertRowId()), plan, format, hash, std::string(), w.now};
  }

  Result<Program> GetProgram(PlanId plan, ProgramFormat format) override {
    return Read([&](Connection& c) {
      Statement s = c.Prepare(std::string("SELECT ") + kProgramCols +
                              " FROM programs pr WHERE pr.plan_id = ? AND pr.format = ?");
      s.Bind(1, plan.value()).Bind(2, ToString(format));
      if (!s.Step()) {
        Fail(ErrorCode::kNotFound, "plan " + std::to_string(plan.value()) + " has no " +
                                       std::string(ToString(format)) + " program");
      }
      return ReadProgram(s);
    });
  }

  Result<std::optional<Program>> NextProgramForCell(CellId cell, ProgramFormat format,
                                                    bool with_content) override {
    return Read([&](Connection& c) -> std::optional<Program> {
      if (!FindCell(c, cell)) {
        Fail(ErrorCode::kNotFound, "cell " + std::to_string(cell.value()) + " does not exist");
      }
      Statement s = c.Prepare(
          std::string("SELECT ") + (with_content ? kProgramCols : kProgramMetaCols) +
          " FROM approvals a JOIN programs pr ON pr.plan_id = a.plan_id AND pr.format = ? "
          "WHERE NOT EXISTS (SELECT 1 FROM executions e JOIN programs p2 ON p2.id = "
          "e.program_id WHERE p2.plan_id = a.plan_id AND (e.state IN ('running', 'succeeded') "
          "OR e.superseded_by_plan_id IS NOT NULL)) "
          "ORDER BY a.approved_at_ms, a.id LIMIT 1");
      s.Bind(1, ToString(format));
      if (!s.Step()) return std::nullopt;
      return ReadProgram(s);
    });
  }

  // ---- executions ----
  Result<Execution> StartExecution(ProgramId program, CellId cell) override {
    return Write([&](WriteCtx& w) {
      std::int64_t plan = 0;
      std::int64_t version = 0;
      {
        Statement s = w.c.Prepare(
            "SELECT pr.plan_id, pl.cage_version_id, EXISTS (SELECT 1 FROM approvals WHERE "
            "plan_id = pr.plan_id) FROM programs pr JOIN plans pl ON pl.id = pr.plan_id WHERE "
            "pr.id = ?");
        s.Bind(1, program.value());
        if (!s.Step()) {
          Fail(ErrorCode::kNotFound,
               "program " + std::to_string(program.value()) + " does not exist");
        }
        plan = s.Int(0);
        version = s.Int(1);
        if (s.Int(2) == 0) {
          Fail(ErrorCode::kInvalidState, "program " + std::to_string(program.value()) +
                                             " belongs to plan " + std::to_string(plan) +
                                             ", which is not approved");
        }
      }
      if (!FindCell(w.c, cell)) {
        Fail(ErrorCode::kNotFound, "cell " + std::to_string(cell.value()) + " does not exist");
      }
      {
        Statement s =
            w.c.Prepare("SELECT id FROM executions WHERE cell_id = ? AND state = 'running'");
        s.Bind(1, cell.value());
        if (s.Step()) {
          Fail(ErrorCode::kConflict, "cell " + std::to_string(cell.value()) +
                                         " is already running execution " +
                                         std::to_string(s.Int(0)) +
                                         " (a paused execution counts until it resumes, fails "
                                         "or is superseded by an approved replan)");
        }
      }
      w.c.Prepare(
             "INSERT INTO executions(program_id, cell_id, state, started_at_ms) VALUES (?, ?, "
             "'running', ?)")
          .Bind(1, program.value())
          .Bind(2, cell.value())
          .Bind(3, Ms(w.now))
          .Run();
      const ExecutionId id(w.c.LastInsertRowId());
      // A new build of the cage starts: the plan's bars are approved (not yet picked) again.
      w.c.Prepare(
             "UPDATE bar_status SET state = 'approved', ties_done = 0, failure_reason = '', "
             "execution_id = NULL, updated_at_ms = ? WHERE cage_version_id = ? AND plan_id = ?")
          .Bind(1, Ms(w.now))
          .Bind(2, version)
          .Bind(3, plan)
          .Run();
      w.Append("execution", EntityOf("execution", id.value()),
               Json()
                   .Add("type", "execution.started")
                   .Add("execution_id", id.value())
                   .Add("program_id", program.value())
                   .Add("plan_id", plan)
                   .Add("cage_version_id", version)
                   .Add("cell_id", cell.value())
                   .str());
      auto e = FindExecution(w.c, id);
      if (!e) Fail(ErrorCode::kInternal, "execution vanished");
      return *e;
    });
  }

  Result<Execution> GetExecution(ExecutionId execution) override {
    return Read([&](Connection& c) {
      auto e = FindExecution(c, execution);
      if (!e) {
        Fail(ErrorCode::kNotFound,
             "execution " + std::to_string(execution.value()) + " does not exist");
      }
      return *e;
    });
  }

  Result<std::optional<Execution>> ActiveExecutionForCell(CellId cell) override {
    return Read([&](Connection& c) -> std::optional<Execution> {
      Statement s = c.Prepare(std::string(kExecutionSelect) +
                              "WHERE e.cell_id = ? AND e.state = 'running' ORDER BY e.id DESC "
                              "LIMIT 1");
      s.Bind(1, cell.value());
      if (!s.Step()) return std::nullopt;
      return ReadExecution(s);
    });
  }

  Result<IngestResult> IngestCellEvents(ExecutionId execution,
                                        const std::vector<CellEvent>& batch) override {
    return Write([&](WriteCtx& w) {
      auto found = FindExecution(w.c, execution);
      if (!found) {
        Fail(ErrorCode::kNotFound,
             "execution " + std::to_string(execution.value()) + " does not exist");
      }
      Execution ex = *found;
      IngestResult out;
      out.last_event = EventSeq(0);
      std::set<std::int64_t> in_batch;
      for (std::size_t i = 0; i < batch.size(); ++i) {
        const CellEvent& ev = batch[i];
        const std::string where = "event " + std::to_string(i) + " (cell_seq " +
                                  std::to_string(ev.cell_seq) + ", " +
                                  std::string(ToString(ev.kind)) + ")";
        if (ev.cell_seq < 1) Fail(ErrorCode::kInvalidArgument, where + ": cell_seq must be >= 1");
        const bool has_bar = CellEventNeedsBar(ev.kind) ||
                             (CellEventMayHaveBar(ev.kind) && ev.bar.value() >= 0);
        // -1: the event names no bar (bar ids are >= 0).
        const std::int64_t bar_or_none = has_bar ? ev.bar.value() : -1;
        const std::int64_t tie_or_none = ev.tie ? ev.tie->value() : -1;
        // A known cell_seq: a resend. It must be the same event (older kind names count as the
        // same kind).
        {
          Statement s = w.c.Prepare(
              "SELECT kind, bar_id, tie_id FROM cell_events WHERE execution_id = ? AND "
              "cell_seq = ?");
          s.Bind(1, execution.value()).Bind(2, ev.cell_seq);
          if (s.Step()) {
            const bool same = ParseCellEventKind(s.Text(0)) == ev.kind &&
                              s.OptInt(1).value_or(-1) == bar_or_none &&
                              s.OptInt(2).value_or(-1) == tie_or_none;
            if (!same) {
              Fail(ErrorCode::kConflict,
                   where + ": cell_seq " + std::to_string(ev.cell_seq) +
                       " was already used for a different event (" + s.Text(0) + ")");
            }
            out.duplicates.push_back(ev.cell_seq);
            continue;
          }
        }
        if (!in_batch.insert(ev.cell_seq).second) {
          Fail(ErrorCode::kInvalidArgument, where + ": cell_seq repeated within the batch");
        }
        const bool open =
            ex.state == ExecutionState::kRunning || ex.state == ExecutionState::kPaused;
        if (!open) {
          Fail(ErrorCode::kInvalidState, where + ": execution " +
                                             std::to_string(execution.value()) + " is " +
                                             std::string(ToString(ex.state)));
        }
        const bool paused = ex.state == ExecutionState::kPaused;
        const bool allowed_while_paused =
            CellEventPauses(ev.kind) || ev.kind == CellEventKind::kResumed ||
            ev.kind == CellEventKind::kExecutionFailed || ev.kind == CellEventKind::kBarFailed;
        if (paused && !allowed_while_paused) {
          const ExecutionPause& p = *ex.pause;
          std::string at = p.kind + " (cell_seq " + std::to_string(p.cell_seq);
          if (p.bar) at += ", bar " + std::to_string(p.bar->value());
          if (p.tie) at += ", tie " + std::to_string(p.tie->value());
          at += ": " + p.message + ")";
          Fail(ErrorCode::kInvalidArgument, where + ": execution " +
                                                std::to_string(execution.value()) +
                                                " is paused by " + at +
                                                "; the cell must send resumed first");
        }
        const bool needs_reason = ev.kind == CellEventKind::kTieFailed ||
                                  ev.kind == CellEventKind::kBarFailed ||
                                  ev.kind == CellEventKind::kFault ||
                                  ev.kind == CellEventKind::kExecutionFailed;
        if (needs_reason && ev.reason.empty()) {
          Fail(ErrorCode::kInvalidArgument, where + ": a reason (message) is required");
        }
        if (ev.kind == CellEventKind::kTieFailed && !ev.tie) {
          Fail(ErrorCode::kInvalidArgument, where + ": a tie id is required");
        }
        EventSeq seq;
        if (has_bar) seq = ApplyBarEvent(w, ex, ev, where, out.notes);
        switch (ev.kind) {
          case CellEventKind::kProgramAccepted: {
            if (ex.accepted_at) {
              Fail(ErrorCode::kInvalidArgument,
                   where + ": execution " + std::to_string(execution.value()) +
                       " was already accepted at " + std::to_string(Ms(*ex.accepted_at)) + " ms");
            }
            ex.accepted_at = w.now;
            w.c.Prepare("UPDATE executions SET accepted_at_ms = ? WHERE id = ?")
                .Bind(1, Ms(w.now))
                .Bind(2, execution.value())
                .Run();
            seq = w.Append("execution", EntityOf("execution", execution.value()),
                           Json()
                               .Add("type", "execution.accepted")
                               .Add("execution_id", execution.value())
                               .Add("cage_version_id", ex.cage_version.value())
                               .Add("cell_seq", ev.cell_seq)
                               .str());
            break;
          }
          case CellEventKind::kTieFailed:
          case CellEventKind::kFault:
          case CellEventKind::kEstop: {
            ExecutionPause p;
            p.kind = std::string(ToString(ev.kind));
            p.cell_seq = ev.cell_seq;
            if (has_bar) p.bar = ev.bar;
            p.tie = ev.tie;
            p.message = ev.reason.empty() ? std::string("emergency stop") : ev.reason;
            p.at = w.now;
            w.c.Prepare(
                   "UPDATE executions SET paused = 1, pause_kind = ?, pause_cell_seq = ?, "
                   "pause_bar_id = ?, pause_tie_id = ?, pause_message = ?, paused_at_ms = ? "
                   "WHERE id = ?")
                .Bind(1, p.kind)
                .Bind(2, p.cell_seq)
                .Bind(3, NoneIfNegative(bar_or_none))
                .Bind(4, NoneIfNegative(tie_or_none))
                .Bind(5, p.message)
                .Bind(6, Ms(w.now))
                .Bind(7, execution.value())
                .Run();
            Json j;
            j.Add("type", "execution.paused")
                .Add("execution_id", execution.value())
                .Add("cage_version_id", ex.cage_version.value())
                .Add("cell_seq", ev.cell_seq)
                .Add("kind", p.kind)
                .Add("message", p.message);
            if (p.bar) j.Add("bar_id", p.bar->value());
            if (p.tie) j.Add("tie_id", p.tie->value());
            seq = w.Append("execution", EntityOf("execution", execution.value()), j.str());
            ex.state = ExecutionState::kPaused;
            ex.pause = std::move(p);
            break;
          }
          case CellEventKind::kResumed: {
            if (!paused) {
              Fail(ErrorCode::kInvalidArgument, where + ": execution " +
                                                    std::to_string(execution.value()) +
                                                    " is not paused");
            }
            w.c.Prepare(
                   "UPDATE executions SET paused = 0, pause_kind = '', pause_cell_seq = NULL, "
                   "pause_bar_id = NULL, pause_tie_id = NULL, pause_message = '', paused_at_ms "
                   "= NULL WHERE id = ?")
                .Bind(1, execution.value())
                .Run();
            Json j;
            j.Add("type", "execution.resumed")
                .Add("execution_id", execution.value())
                .Add("cage_version_id", ex.cage_version.value())
                .Add("cell_seq", ev.cell_seq)
                .Add("paused_by", ex.pause->kind);
            seq = w.Append("execution", EntityOf("execution", execution.value()), j.str());
            ex.state = ExecutionState::kRunning;
            ex.pause.reset();
            break;
          }
          case CellEventKind::kExecutionSucceeded:
          case CellEventKind::kExecutionFailed: {
            ex.state = ev.kind == CellEventKind::kExecutionSucceeded ? ExecutionState::kSucceeded
                                                                     : ExecutionState::kFailed;
            w.c.Prepare(
                   "UPDATE executions SET state = ?, error = ?, finished_at_ms = ?, paused = 0 "
                   "WHERE id = ?")
                .Bind(1, ToString(ex.state))
                .Bind(2, ev.reason)
                .Bind(3, Ms(w.now))
                .Bind(4, execution.value())
                .Run();
            Json p;
            p.Add("type", ex.state == ExecutionState::kSucceeded ? "execution.succeeded"
                                                                 : "execution.failed")
                .Add("execution_id", execution.value())
                .Add("cage_version_id", ex.cage_version.value())
                .Add("cell_seq", ev.cell_seq);
            if (!ev.reason.empty()) p.Add("reason", ev.reason);
            seq = w.Append("execution", EntityOf("execution", execution.value()), p.str());
            break;
          }
          default:
            break;  // bar events: applied above
        }
        w.c.Prepare(
               "INSERT INTO cell_events(execution_id, cell_seq, kind, bar_id, tie_id, reason, "
               "payload, event_seq, received_at_ms) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)")
            .Bind(1, execution.value())
            .Bind(2, ev.cell_seq)
            .Bind(3, ToString(ev.kind))
            .Bind(4, NoneIfNegative(bar_or_none))
            .Bind(5, NoneIfNegative(tie_or_none))
            .Bind(6, ev.reason)
            .Bind(7, ev.payload)
            .Bind(8, seq.value())
            .Bind(9, Ms(w.now))
            .Run();
        out.applied.push_back(ev.cell_seq);
        out.last_event = seq;
        ex.last_cell_seq = std::max(ex.last_cell_seq, ev.cell_seq);
      }
      if (!out.applied.empty()) {
        w.c.Prepare("UPDATE executions SET last_cell_seq = ? WHERE id = ?")
            .Bind(1, ex.last_cell_seq)
            .Bind(2, execution.value())
            .Run();
      }
      return out;
    });
  }

  // The cell_seq of the tie_made event of this execution that already made `tie` of `bar` since
  // the bar was last picked (a re-picked bar is tied anew), or nullopt.
  std::optional<std::int64_t> TieMadeBefore(Connection& c, ExecutionId execution, model::RebarId bar,
                                            model::TieId tie) {
    // MIN() with a bare column (SQLite: the row of the minimum), not ORDER BY ... LIMIT 1: the
    // sorter that an ORDER BY opens allocates and frees a large buffer on every call, which cost
    // ~8x the CPU of the whole ingestion per event (perf: TLB flushes from brk).
    Statement s = c.Prepare(
        "SELECT cell_seq, MIN(event_seq) FROM cell_events WHERE execution_id = ?1 AND bar_id = ?2 "
        "AND tie_id = ?3 AND kind IN ('tie_made', 'tie_done') AND event_seq > COALESCE((SELECT "
        "MAX(event_seq) FROM cell_events WHERE execution_id = ?1 AND bar_id = ?2 AND kind = "
        "'bar_picked'), 0)");
    s.Bind(1, execution.value()).Bind(2, bar.value()).Bind(3, tie.value());
    if (!s.Step()) return std::nullopt;
    return s.OptInt(0);
  }

  // Applies one bar event to the twin; returns the seq of the "twin" event it appends. A
  // tie_made for a tie the bar already has (another cell_seq: the cell reported it twice) changes
  // nothing; its event carries `ignored` and a note, which is also added to `notes`.
  EventSeq ApplyBarEvent(WriteCtx& w, const Execution& ex, const CellEvent& ev,
                         const std::string& where,
                         std::vector<std::pair<std::int64_t, std::string>>& notes) {
    BarState state;
    int done = 0;
    int total = 0;
    std::string reason;
    {
      Statement s = w.c.Prepare(
          "SELECT b.state, b.ties_done, b.ties_total, b.failure_reason FROM bar_status b JOIN "
          "plan_bars pb ON pb.plan_id = ? AND pb.bar_id = b.bar_id WHERE b.cage_version_id = ? "
          "AND b.bar_id = ?");
      s.Bind(1, ex.plan.value()).Bind(2, ex.cage_version.value()).Bind(3, ev.bar.value());
      if (!s.Step()) {
        Fail(ErrorCode::kInvalidArgument, where + ": bar " + std::to_string(ev.bar.value()) +
                                              " is not in plan " +
                                              std::to_string(ex.plan.value()));
      }
      state = ParseBarState(s.Text(0)).value_or(BarState::kPlanned);
      done = static_cast<int>(s.Int(1));
      total = static_cast<int>(s.Int(2));
      reason = s.Text(3);
    }
    auto refuse = [&] {
      Fail(ErrorCode::kInvalidArgument, where + ": bar " + std::to_string(ev.bar.value()) +
                                            " is " + std::string(ToString(state)) +
                                            ", which does not allow " +
                                            std::string(ToString(ev.kind)));
    };
    auto in = [&](std::initializer_list<BarState> allowed) {
      for (BarState a : allowed) {
        if (state == a) return true;
      }
      return false;
    };
    // The twin's event for this cell event; `ignored_note`: a repeat the twin did not apply.
    auto append_bar_updated = [&](const std::string* ignored_note) {
      Json p;
      p.Add("type", "bar.updated")
          .Add("execution_id", ex.id.value())
          .Add("cage_version_id", ex.cage_version.value())
          .Add("cell_seq", ev.cell_seq)
          .Add("event", ToString(ev.kind))
          .Add("bar_id", ev.bar.value())
          .Add("state", ToString(state))
          .Add("ties_done", done)
          .Add("ties_total", total);
      if (ev.tie) p.Add("tie_id", ev.tie->value());
      if (ignored_note) p.Add("ignored", true).Add("note", *ignored_note);
      if (!reason.empty()) p.Add("reason", reason);
      return w.Append("twin", EntityOf("cage_version", ex.cage_version.value()), p.str());
    };
    if (ev.kind == CellEventKind::kTieDone && ev.tie) {
      if (auto first = TieMadeBefore(w.c, ex.id, ev.bar, *ev.tie)) {
        // Ties k of n never exceed n and a tie counts once, however often it is reported.
        const std::string note = "tie " + std::to_string(ev.tie->value()) + " of bar " +
                                 std::to_string(ev.bar.value()) +
                                 " was already made (cell_seq " + std::to_string(*first) +
                                 "): the repeat is stored and ignored by the twin";
        notes.emplace_back(ev.cell_seq, note);
        return append_bar_updated(&note);
      }
    }
    switch (ev.kind) {
      case CellEventKind::kBarRequested:
        if (!in({BarState::kApproved, BarState::kFailed})) refuse();
        state = BarState::kRequested;
        break;
      case CellEventKind::kBarPicked:
        if (!in({BarState::kApproved, BarState::kRequested, BarState::kFailed})) refuse();
        state = BarState::kPicked;
        done = 0;
        break;
      case CellEventKind::kBarPlaced:
        if (!in({BarState::kPicked, BarState::kFailed})) refuse();
        state = BarState::kPlaced;
        break;
      case CellEventKind::kTieDone:
        if (!ev.tie) Fail(ErrorCode::kInvalidArgument, where + ": a tie id is required");
        if (!in({BarState::kPlaced, BarState::kTying, BarState::kFailed})) refuse();
        if (done >= total) {
          Fail(ErrorCode::kInvalidArgument, where + ": bar " + std::to_string(ev.bar.value()) +
                                                " has all its " + std::to_string(total) +
                                                " ties already");
        }
        ++done;
        state = done == total ? BarState::kTied : BarState::kTying;
        break;
      case CellEventKind::kTieFailed:
        if (!in({BarState::kPlaced, BarState::kTying, BarState::kFailed})) refuse();
        state = BarState::kFailed;
        break;
      case CellEventKind::kBarTied:
        // After its last tie_made the bar is tied already; bar_done then confirms it.
        if (!in({BarState::kPlaced, BarState::kTying, BarState::kTied, BarState::kFailed})) refuse();
        done = total;
        state = BarState::kTied;
        break;
      case CellEventKind::kBarFailed:
      case CellEventKind::kFault:
        if (state == BarState::kPlanned) refuse();
        if (ev.kind == CellEventKind::kBarFailed && state == BarState::kTied) refuse();
        state = BarState::kFailed;
        break;
      case CellEventKind::kEstop:
        break;  // names where the stop happened; the bar is unchanged
      default:
        refuse();
    }
    // A failing event says why; any other event keeps the reason of a bar that stays failed.
    if (ev.kind == CellEventKind::kTieFailed) {
      reason = "tie " + std::to_string(ev.tie->value()) + " failed: " + ev.reason;
    } else if (ev.kind == CellEventKind::kFault) {
      reason = "fault: " + ev.reason;
    } else if (ev.kind == CellEventKind::kBarFailed) {
      reason = ev.reason;
    }
    if (state != BarState::kFailed) reason.clear();
    w.c.Prepare(
           "UPDATE bar_status SET state = ?, ties_done = ?, failure_reason = ?, execution_id = ?, "
           "updated_at_ms = ? WHERE cage_version_id = ? AND bar_id = ?")
        .Bind(1, ToString(state))
        .Bind(2, done)
        .Bind(3, reason)
        .Bind(4, ex.id.value())
        .Bind(5, Ms(w.now))
        .Bind(6, ex.cage_version.value())
        .Bind(7, ev.bar.value())
        .Run();
    return append_bar_updated(nullptr);
  }

  Result<Twin> GetTwin(CageVersionId version) override {
    return Read([&](Connection& c) {
      {
        Statement s = c.Prepare("SELECT 1 FROM cage_versions WHERE id = ?");
        s.Bind(1, version.value());
        if (!s.Step()) {
          Fail(ErrorCode::kNotFound,
               "cage version " + std::to_string(version.value()) + " does not exist");
        }
      }
      Twin t;
      t.cage_version = version;
      {
        Statement s = c.Prepare(
            "SELECT bar_id, state, ties_done, ties_total, failure_reason, plan_id, execution_id, "
            "updated_at_ms FROM bar_status WHERE cage_version_id = ? ORDER BY bar_id");
        s.Bind(1, version.value());
        while (s.Step()) {
          BarStatus b;
          b.bar = model::RebarId(s.Int(0));
          b.state = ParseBarState(s.Text(1)).value_or(BarState::kPlanned);
          b.ties_done = static_cast<int>(s.Int(2));
          b.ties_total = static_cast<int>(s.Int(3));
          b.failure_reason = s.Text(4);
          if (auto p = s.OptInt(5)) b.plan = PlanId(*p);
          if (auto e = s.OptInt(6)) b.execution = ExecutionId(*e);
          b.updated_at = FromMs(s.Int(7));
          t.bars.push_back(std::move(b));
        }
      }
      Statement s = c.Prepare(std::string(kExecutionSelect) +
                              "WHERE pl.cage_version_id = ? ORDER BY (e.state = 'running') DESC, "
                              "e.id DESC LIMIT 1");
      s.Bind(1, version.value());
      if (s.Step()) t.current_execution = ReadExecution(s);
      return t;
    });
  }

  // ---- events ----
  Result<EventSeq> AppendEvent(const std::string& topic, const std::string& entity,
                               const std::string& payload) override {
    return Write([&](WriteCtx& w) { return w.Append(topic, entity, payload); });
  }

  Result<std::vector<Event>> ReadEventsAfter(EventSeq after, const std::vector<std::string>& topics,
                                             int limit) override {
    return Read([&](Connection& c) {
      CheckLimit(limit, 10000);
      if (topics.size() > 64) {
        Fail(ErrorCode::kInvalidArgument,
             "at most 64 topics per read, got " + std::to_string(topics.size()));
      }
      std::string sql = "SELECT seq, topic, entity, payload, created_at_ms FROM events WHERE seq > ?";
      if (!topics.empty()) sql += " AND topic IN (" + Placeholders(topics.size()) + ")";
      sql += " ORDER BY seq LIMIT ?";
      Statement s = c.Prepare(sql);
      int i = 1;
      s.Bind(i++, after.value());
      for (const std::string& t : topics) s.Bind(i++, t);
      s.Bind(i, limit);
      std::vector<Event> out;
      while (s.Step()) {
        out.push_back(Event{EventSeq(s.Int(0)), s.Text(1), s.Text(2), s.Text(3), FromMs(s.Int(4))});
      }
      return out;
    });
  }

  Result<EventSeq> LastEventSeq() override {
    return Read([&](Connection& c) {
      Statement s = c.Prepare("SELECT COALESCE(MAX(seq), 0) FROM events");
      s.Step();
      return EventSeq(s.Int(0));
    });
  }

  void SetEventListener(std::function<void(const std::vector<Event>&)> listener) override {
    std::lock_guard lock(listener_mu_);
    listener_ = std::move(listener);
  }

  // ---- tokens ----
  Result<CreatedToken> CreateToken(Role role, std::optional<CellId> cell,
                                   const std::string& label) override {
    return Write([&](WriteCtx& w) {
      if ((role == Role::kCell) != cell.has_value()) {
        Fail(ErrorCode::kInvalidArgument, role == Role::kCell
                                              ? "a cell token needs a cell"
                                              : "only a cell token can be bound to a cell");
      }
      if (label.size() > 256) {
        Fail(ErrorCode::kInvalidArgument, "token label must be at most 256 characters");
      }
      if (cell && !FindCell(w.c, *cell)) {
        Fail(ErrorCode::kNotFound, "cell " + std::to_string(cell->value()) + " does not exist");
      }
      std::uint8_t bytes[32];
      std::size_t got = 0;
      while (got < sizeof bytes) {
        const ssize_t n = getrandom(bytes + got, sizeof bytes - got, 0);
        if (n < 0) {
          if (errno == EINTR) continue;
          Fail(ErrorCode::kIoError, std::string("getrandom failed: ") + std::strerror(errno));
        }
        got += static_cast<std::size_t>(n);
      }
      CreatedToken t;
      t.token = "rbc_" + TokenHex(bytes, sizeof bytes);
      t.info.role = role;
      t.info.cell = cell;
      t.info.label = label;
      t.info.created_at = w.now;
      w.c.Prepare(
             "INSERT INTO api_tokens(token_sha256, role, cell_id, label, created_at_ms) VALUES "
             "(?, ?, ?, ?, ?)")
          .Bind(1, Sha256Hex(t.token))
          .Bind(2, ToString(role))
          .Bind(3, cell ? std::optional<std::int64_t>(cell->value()) : std::nullopt)
          .Bind(4, label)
          .Bind(5, Ms(w.now))
          .Run();
      t.info.id = TokenId(w.c.LastInsertRowId());
      return t;
    });
  }

  Result<TokenInfo> VerifyToken(std::string_view token) override {
    return Read([&](Connection& c) {
      Statement s = c.Prepare(
          "SELECT id, role, cell_id, label, created_at_ms FROM api_tokens WHERE token_sha256 = ? "
          "AND revoked_at_ms IS NULL");
      // Tokens are "rbc_" + 64 hex digits; anything much longer is not one (and is not hashed).
      s.Bind(1, Sha256Hex(token.size() <= 256 ? token : std::string_view()));
      if (token.empty() || token.size() > 256 || !s.Step()) Fail(ErrorCode::kNotFound, "unknown or revoked token");
      TokenInfo t;
      t.id = TokenId(s.Int(0));
      t.role = ParseRole(s.Text(1)).value_or(Role::kViewer);
      if (auto cell = s.OptInt(2)) t.cell = CellId(*cell);
      t.label = s.Text(3);
      t.created_at = FromMs(s.Int(4));
      return t;
    });
  }

  Result<void> RevokeToken(TokenId token) override {
    return Write([&](WriteCtx& w) {
      w.c.Prepare("UPDATE api_tokens SET revoked_at_ms = COALESCE(revoked_at_ms, ?) WHERE id = ?")
          .Bind(1, Ms(w.now))
          .Bind(2, token.value())
          .Run();
      if (w.c.Changes() == 0) {
        Fail(ErrorCode::kNotFound, "token " + std::to_string(token.value()) + " does not exist");
      }
    });
  }

  // ---- idempotency ----
  Result<std::optional<StoredResponse>> LookupIdempotency(const std::string& route,
                                                          const std::string& key) override {
    return Read([&](Connection& c) { return FindResponse(c, route, key); });
  }

  static std::optional<StoredResponse> FindResponse(Connection& c, const std::string& route,
                                                    const std::string& key) {
    Statement s = c.Prepare(
        "SELECT request_hash, response_status, response_content_type, response_body, "
        "created_at_ms FROM idempotency_keys WHERE route = ? AND key = ?");
    s.Bind(1, route).Bind(2, key);
    if (!s.Step()) return std::nullopt;
    return StoredResponse{s.Text(0), static_cast<int>(s.Int(1)), s.Text(2), s.Text(3),
                          FromMs(s.Int(4))};
  }

  Result<StoredResponse> SaveIdempotency(const std::string& route, const std::string& key,
                                         const StoredResponse& response) override {
    return Write([&](WriteCtx& w) {
      if (key.empty() || key.size() > 255) {
        Fail(ErrorCode::kInvalidArgument, "Idempotency-Key must be 1..255 characters");
      }
      if (response.status < 100 || response.status > 599) {
        Fail(ErrorCode::kInvalidArgument,
             "response status must be 100..599, got " + std::to_string(response.status));
      }
      if (auto existing = FindResponse(w.c, route, key)) {
        if (existing->request_hash != response.request_hash) {
          Fail(ErrorCode::kConflict, "Idempotency-Key '" + key + "' was already used on " + route +
                                         " for a different request");
        }
        return *existing;
      }
      w.c.Prepare(
             "INSERT INTO idempotency_keys(route, key, request_hash, response_status, "
             "response_content_type, response_body, created_at_ms) VALUES (?, ?, ?, ?, ?, ?, ?)")
          .Bind(1, route)
          .Bind(2, key)
          .Bind(3, response.request_hash)
          .Bind(4, response.status)
          .Bind(5, response.content_type)
          .BindBlob(6, response.body)
          .Bind(7, Ms(w.now))
          .Run();
      StoredResponse r = response;
      r.created_at = w.now;
      return r;
    });
  }

  Result<int> PurgeIdempotencyKeys(Timestamp before) override {
    return Write([&](WriteCtx& w) {
      w.c.Prepare("DELETE FROM idempotency_keys WHERE created_at_ms < ?").Bind(1, Ms(before)).Run();
      return w.c.Changes();
    });
  }

  // ---- maintenance ----
  Result<void> QuickCheck() override {
    return Read([&](Connection& c) { RunQuickCheck(c); });
  }

  Result<int> SchemaVersion() override {
    return Read([&](Connection& c) { return internal::ReadUserVersion(c); });
  }

  static void RunQuickCheck(Connection& c) {
    Statement s = c.Prepare("PRAGMA quick_check");
    std::string findings;
    int n = 0;
    while (s.Step()) {
      const std::string line = s.Text(0);
      if (line == "ok") continue;
      if (n++ < 10) findings += (findings.empty() ? "" : "; ") + line;
    }
    if (n > 0) {
      Fail(ErrorCode::kCorrupt, "database integrity check failed (" + std::to_string(n) +
                                    " problems): " + findings);
    }
  }

 private:
  Clock clock_;
  std::mutex write_mu_;
  std::unique_ptr<Connection> writer_;
  std::vector<std::unique_ptr<Connection>> readers_;
  std::mutex pool_mu_;
  std::condition_variable pool_cv_;
  std::vector<Connection*> free_;
  std::mutex listener_mu_;
  std::function<void(const std::vector<Event>&)> listener_;
};

}  // namespace

int LatestSchemaVersion() { return internal::Migrations().back().version; }

Result<std::unique_ptr<Store>> OpenSqliteStore(const SqliteOptions& options) {
  if (options.read_connections < 1) {
    return Error{ErrorCode::kInvalidArgument, "read_connections must be >= 1"};
  }
  if (!options.clock) return Error{ErrorCode::kInvalidArgument, "a clock is required"};
  const int busy = static_cast<int>(options.busy_timeout.count());
  try {
    auto writer = std::make_unique<Connection>(options.path, false, options.create, busy);
    try {
      SqliteStore::RunQuickCheck(*writer);
    } catch (const StoreError& e) {
      throw StoreError(ErrorCode::kCorrupt, "database '" + options.path +
                                                "' is damaged, refusing to start: " + e.what());
    }
    internal::ApplyMigrations(*writer, LatestSchemaVersion());
    std::vector<std::unique_ptr<Connection>> readers;
    for (int i = 0; i < options.read_connections; ++i) {
      readers.push_back(std::make_unique<Connection>(options.path, true, false, busy));
    }
    return std::unique_ptr<Store>(
        std::make_unique<SqliteStore>(options, std::move(writer), std::move(readers)));
  } catch (const StoreError& e) {
    std::string msg = e.what();
    if (e.code() == ErrorCode::kCorrupt && msg.find("refusing to start") == std::string::npos) {
      msg = "database '" + options.path +
            "' is damaged or not a database, refusing to start: " + msg;
    }
    return Error{e.code(), msg};
  } catch (const std::exception& e) {
    return Error{ErrorCode::kInternal, e.what()};
  }
}

}  // namespace rebarcell::storage
