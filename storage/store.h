#pragma once
// The store: every table of the service behind one interface, so that api/ and server/ do not
// know which database holds the data. OpenSqliteStore (storage/sqlite_store.h) is the embedded
// implementation; a PostgreSQL one would implement the same interface.
//
// Guarantees of every implementation (docs/storage.md):
// - A function that writes returns success only after its transaction is committed durably
//   (SQLite: WAL + synchronous=FULL); on error nothing of it was written.
// - Each function is one transaction: it is atomic and sees a consistent snapshot.
// - Timestamps and leases come from the Clock given at open time.
// Thread-safety: a Store is thread-safe; any thread may call any function at any time. Writes are
// serialized (one writer); reads run in parallel on a small pool of connections.

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "storage/result.h"
#include "storage/types.h"

namespace rebarcell::storage {

class Store {
 public:
  virtual ~Store() = default;

  // ---- cages ---------------------------------------------------------------------------------
  // Creates a cage named `name` (1..256 characters; names need not be unique) with `version` as
  // its version 1. Appends a "cage" event. kInvalidArgument for an empty name or media type.
  virtual Result<Cage> CreateCage(const std::string& name, const NewCageVersion& version) = 0;
  // Adds the next version (latest + 1) to an existing cage. kNotFound if the cage does not exist.
  virtual Result<CageVersion> AddCageVersion(CageId cage, const NewCageVersion& version) = 0;
  // The cage with its latest version (without the large texts). kNotFound if absent.
  virtual Result<Cage> GetCage(CageId cage) = 0;
  // One version's metadata. kNotFound if absent.
  virtual Result<CageVersion> GetCageVersion(CageVersionId version) = 0;
  // Every version of a cage, oldest first. kNotFound if the cage does not exist.
  virtual Result<std::vector<CageVersion>> ListCageVersions(CageId cage) = 0;
  // The original upload (byte for byte) and the imported cage document. kNotFound if absent.
  virtual Result<CageContent> GetCageContent(CageVersionId version) = 0;
  // Cages newest first: those with id < `cursor` (all when nullopt), at most `limit` (1..1000,
  // else kInvalidArgument).
  virtual Result<CagePage> ListCages(std::optional<CageId> cursor, int limit) = 0;
  // Deletes a cage with its versions, unapproved plans and programs, finished jobs and twin.
  // kInUse (and nothing deleted) when a plan of it is approved or a job of it is queued/running;
  // the message names what depends on it. kNotFound if absent. Appends a "cage" event.
  virtual Result<void> DeleteCage(CageId cage) = 0;

  // ---- cells ---------------------------------------------------------------------------------
  // The cell named `name`, created if it does not exist (1..128 characters).
  virtual Result<Cell> EnsureCell(const std::string& name) = 0;
  virtual Result<Cell> GetCell(CellId cell) = 0;               // kNotFound if absent
  virtual Result<Cell> GetCellByName(const std::string& name) = 0;  // kNotFound if absent
  virtual Result<std::vector<Cell>> ListCells() = 0;          // ordered by id

  // ---- jobs (durable queue; docs/storage.md "Jobs and leases") -------------------------------
  // Inserts a queued job and appends a "job" event. With `job.idempotency`: if a job with the same
  // (route, key) exists, returns it with created=false when request_hash matches, or kConflict
  // when it differs (the key was reused for another request).
  virtual Result<EnqueueResult> EnqueueJob(const NewJob& job) = 0;
  virtual Result<Job> GetJob(JobId job) = 0;  // kNotFound if absent
  // The job enqueued under (key.route, key.key), or nullopt when there is none; kConflict when
  // it was enqueued for another request (its request_hash differs from key.request_hash).
  virtual Result<std::optional<Job>> FindJobByIdempotencyKey(const IdempotencyKey& key) = 0;
  // Jobs of a cage, newest first (at most `limit`, 1..1000).
  virtual Result<std::vector<Job>> ListJobsForCage(CageId cage, int limit) = 0;
  // Claims the oldest queued job (of one of `kinds`; any kind when empty): running, attempts + 1,
  // lease owned by `worker_id` until now + lease_duration. nullopt when none is queued.
  // Appends a "job" event. `lease_duration` must be positive.
  virtual Result<std::optional<Job>> ClaimNextJob(const std::string& worker_id,
                                                  std::chrono::milliseconds lease_duration,
                                                  const std::vector<std::string>& kinds = {}) = 0;
  // Extends the lease to now + lease_duration and tells the worker whether cancellation was
  // requested. kLeaseLost when the job is not running under `worker_id` any more.
  virtual Result<LeaseRenewal> RenewLease(JobId job, const std::string& worker_id,
                                          std::chrono::milliseconds lease_duration) = 0;
  // Records progress and appends a "job" progress event (returned). kLeaseLost as RenewLease.
  virtual Result<EventSeq> UpdateJobProgress(JobId job, const std::string& worker_id,
                                             const JobProgress& progress) = 0;
  // running -> succeeded with `result` (and the plan it produced). kLeaseLost as RenewLease.
  virtual Result<Job> CompleteJob(JobId job, const std::string& worker_id,
                                  const std::string& result, std::optional<PlanId> plan) = 0;
  // running -> failed with `error`; with `retry` and attempts < max_attempts, -> queued instead.
  // kLeaseLost as RenewLease.
  virtual Result<Job> FailJob(JobId job, const std::string& worker_id, const std::string& error,
                              bool retry) = 0;
  // A worker that saw cancel_requested stops and reports: running -> cancelled.
  virtual Result<Job> FinishCancelledJob(JobId job, const std::string& worker_id) = 0;
  // Cancels a job: queued -> cancelled at once; running -> cancel_requested (the worker stops at
  // its next check and calls FinishCancelledJob); a finished job is returned unchanged.
  // Appends a "job" event when something changed. kNotFound if absent.
  virtual Result<Job> CancelJob(JobId job) = 0;
  // The periodic rescuer: every running job whose lease expired (expiry <= now) goes back to
  // queued, or to failed when it has used max_attempts. Returns the jobs it changed.
  virtual Result<std::vector<JobId>> RequeueExpiredLeases() = 0;
  // At start-up of the only server process: every running job (its worker died with the previous
  // process) is requeued as by RequeueExpiredLeases, whatever its lease. A tool that opens the
  // database next to a live server (token create) must not call this.
  virtual Result<std::vector<JobId>> RequeueRunningJobs() = 0;
  virtual Result<JobCounts> CountJobsByState() = 0;

  // ---- plans, approvals, programs ------------------------------------------------------------
  // Inserts an immutable plan (content hash = SHA-256 of document) with the bars it installs,
  // seeds the twin rows of those bars that are absent or still planned (state planned; rows of
  // an approved or executing plan are left alone), appends a "plan" event.
  // kNotFound if the cage version does not exist.
  virtual Result<Plan> InsertPlan(const NewPlan& plan) = 0;
  virtual Result<Plan> GetPlan(PlanId plan) = 0;  // with its approval; kNotFound if absent
  // Plans of a cage version without their document and report texts, newest first.
  virtual Result<std::vector<Plan>> ListPlans(CageVersionId version) = 0;
  // Plans of every version of a cage, newest first, with their report totals: those with
  // id < `cursor` (all when nullopt), at most `limit` (1..1000, else kInvalidArgument).
  // kNotFound if the cage does not exist.
  virtual Result<PlanPage> ListPlansForCage(CageId cage, std::optional<PlanId> cursor, int limit) = 0;
  // Compare-and-set approval: succeeds only if the plan's content hash equals `expected_hash` and
  // the plan is not approved yet; then records who and when, moves its planned bars to approved
  // and appends a "plan" event. kStale on a hash mismatch, kConflict when already approved (the
  // message says by whom), kNotFound if absent, kInvalidArgument for an empty `who`.
  // A replan (NewPlan::replans_execution): its execution must be paused or failed (kInvalidState
  // otherwise, e.g. the cell resumed it); it ends as cancelled with superseded_by = this plan, and
  // the plan's bars become approved for it whatever their state (they are the bars not yet tied).
  virtual Result<Approval> ApprovePlan(PlanId plan, const std::string& expected_hash,
                                       const std::string& who) = 0;
  // ApprovePlan and PutProgram of every one of `programs` in ONE transaction: either the plan is
  // approved with all of them stored, or nothing is written (a failing program store, e.g. an
  // approved program of the same format with other content, fails the approval). Returns the
  // approval and each program's id and SHA-256, in the order of `programs`.
  virtual Result<ApprovalWithPrograms> ApprovePlanWithPrograms(PlanId plan, const std::string& expected_hash,
                                                               const std::string& who,
                                                               const std::vector<NewProgram>& programs) = 0;
  // Stores a plan's program in one format. Storing the same content again returns the existing
  // row; different content replaces it while the plan is unapproved and is kConflict once it is
  // approved (an approved program is immutable).
  virtual Result<Program> PutProgram(PlanId plan, ProgramFormat format,
                                     const std::string& content) = 0;
  virtual Result<Program> GetProgram(PlanId plan, ProgramFormat format) = 0;  // kNotFound
  // The next program for `cell` in `format`: the oldest approved plan that has a program in that
  // format and no running, paused or succeeded execution and that was not superseded by a replan
  // (a superseded execution's plan is not handed out again). nullopt when there is none.
  // Without `with_content` the program's `content` is left empty (it is not read).
  virtual Result<std::optional<Program>> NextProgramForCell(CellId cell, ProgramFormat format,
                                                            bool with_content = true) = 0;

  // ---- executions and the digital twin -------------------------------------------------------
  // Starts executing `program` on `cell`: a new build, so the twin rows of the plan's bars go back
  // to approved (ties_done 0). kInvalidState if its plan is not approved, kConflict if
  // the cell already runs (or has paused) an execution, kNotFound for an unknown program or cell. Appends an
  // "execution" event.
  virtual Result<Execution> StartExecution(ProgramId program, CellId cell) = 0;
  virtual Result<Execution> GetExecution(ExecutionId execution) = 0;  // kNotFound if absent
  // The execution `cell` is running or has paused (the one StartExecution's kConflict is about),
  // or nullopt when it runs none.
  virtual Result<std::optional<Execution>> ActiveExecutionForCell(CellId cell) = 0;
  // Applies a batch of cell events in one transaction: an event whose cell_seq was seen for this
  // execution is a duplicate (acknowledged, not applied; kConflict if it differs from the first
  // one); each new one updates the twin and appends a "twin" or "execution" event. A pausing
  // event (tie_failed, fault, estop) pauses the execution with what happened and where; resumed
  // continues it (docs/api.md "Cell events"). All or nothing: kInvalidArgument names the first
  // bad event (unknown bar, missing tie or reason, cell_seq < 1, a transition the twin does not
  // allow, a bar event or program_complete while paused, resumed while not paused), kInvalidState
  // if the execution is finished and the batch holds new events.
  virtual Result<IngestResult> IngestCellEvents(ExecutionId execution,
                                                const std::vector<CellEvent>& batch) = 0;
  // The twin of one cage version. kNotFound if the version does not exist.
  virtual Result<Twin> GetTwin(CageVersionId version) = 0;

  // ---- events --------------------------------------------------------------------------------
  // Appends an event and returns its seq. kInvalidArgument for a topic not 1..64 characters.
  virtual Result<EventSeq> AppendEvent(const std::string& topic, const std::string& entity,
                                       const std::string& payload) = 0;
  // Events with seq > after, ascending, of the given topics (all when empty; at most 64 topics),
  // at most `limit` (1..10000). Committed events only; seq has no gaps. kInvalidArgument outside
  // these bounds.
  virtual Result<std::vector<Event>> ReadEventsAfter(EventSeq after,
                                                     const std::vector<std::string>& topics,
                                                     int limit) = 0;
  // The highest committed seq (EventSeq(0) when the log is empty).
  virtual Result<EventSeq> LastEventSeq() = 0;
  // Called after every commit that appended events, with those events in seq order, on the
  // committing thread while writes are still serialized (so calls arrive in seq order). It must
  // be quick (hand the events to a queue) and must not call the Store. Replaces any previous
  // listener; an empty function removes it.
  virtual void SetEventListener(std::function<void(const std::vector<Event>&)> listener) = 0;

  // ---- tokens --------------------------------------------------------------------------------
  // Creates an API token: 32 random bytes from the OS, as "rbc_" + 64 hex digits; stores only its
  // SHA-256. A cell token needs `cell` (kInvalidArgument otherwise, and for `cell` on other
  // roles; kNotFound for an unknown cell).
  virtual Result<CreatedToken> CreateToken(Role role, std::optional<CellId> cell,
                                           const std::string& label) = 0;
  // The token's role and cell. kNotFound for an unknown or revoked token.
  virtual Result<TokenInfo> VerifyToken(std::string_view token) = 0;
  virtual Result<void> RevokeToken(TokenId token) = 0;  // kNotFound if absent

  // ---- idempotency keys ----------------------------------------------------------------------
  // The response stored under (route, key), or nullopt.
  virtual Result<std::optional<StoredResponse>> LookupIdempotency(const std::string& route,
                                                                   const std::string& key) = 0;
  // Stores a response under (route, key). Storing it again with the same request_hash is a no-op
  // (returns the first one); a different request_hash is kConflict.
  virtual Result<StoredResponse> SaveIdempotency(const std::string& route, const std::string& key,
                                                 const StoredResponse& response) = 0;

  // Deletes the stored responses created before `before` (keys older than a client may retry
  // with, e.g. 24 h); returns how many were deleted. Keeps the table from growing without bound.
  virtual Result<int> PurgeIdempotencyKeys(Timestamp before) = 0;

  // ---- maintenance ---------------------------------------------------------------------------
  // PRAGMA quick_check; kCorrupt with SQLite's findings when it is not "ok".
  virtual Result<void> QuickCheck() = 0;
  // The schema version of the open database (PRAGMA user_version).
  virtual Result<int> SchemaVersion() = 0;
};

}  // namespace rebarcell::storage
