#pragma once
// Value types of the store: typed ids, states, and one struct per table row. Plain values, no
// SQLite and no JSON; every text field that holds a document (cage JSON, plan, report, params,
// payloads) is stored and returned byte for byte as the caller gave it.

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/model/ids.h"

namespace rebarcell::storage {

// ---- ids -------------------------------------------------------------------------------------
// Row ids are positive; a default-constructed id is -1 (invalid).
struct CageIdTag {};
struct CageVersionIdTag {};
struct CellIdTag {};
struct JobIdTag {};
struct PlanIdTag {};
struct ApprovalIdTag {};
struct ProgramIdTag {};
struct ExecutionIdTag {};
struct TokenIdTag {};
struct EventSeqTag {};
using CageId = model::TypedId<CageIdTag>;
using CageVersionId = model::TypedId<CageVersionIdTag>;
using CellId = model::TypedId<CellIdTag>;
using JobId = model::TypedId<JobIdTag>;
using PlanId = model::TypedId<PlanIdTag>;
using ApprovalId = model::TypedId<ApprovalIdTag>;
using ProgramId = model::TypedId<ProgramIdTag>;
using ExecutionId = model::TypedId<ExecutionIdTag>;
using TokenId = model::TypedId<TokenIdTag>;
// The global, gap-free sequence number of an event, assigned by the database at commit.
// EventSeq(0) means "before the first event" (ReadEventsAfter(EventSeq(0), ...) reads all).
using EventSeq = model::TypedId<EventSeqTag>;

// ---- time ------------------------------------------------------------------------------------
// Wall-clock time in milliseconds since the Unix epoch (UTC); stored as INTEGER.
using Timestamp = std::chrono::sys_time<std::chrono::milliseconds>;
// The source of "now" for every timestamp and lease the store writes. Injected so that tests can
// drive leases; must be callable from any thread.
using Clock = std::function<Timestamp()>;
// The system clock, truncated to milliseconds.
Clock SystemClock();

// ---- states ----------------------------------------------------------------------------------
// queued -> running -> succeeded | failed | cancelled; running -> queued when a lease expires or
// at start-up. The strings (ToString) are what the database and the API use.
enum class JobState { kQueued, kRunning, kSucceeded, kFailed, kCancelled };
enum class Role { kViewer, kEngineer, kCell };
enum class ProgramFormat { kJson, kRapid, kBvbs };
// kPaused: still open (the cell's one open execution) but stopped by a failure (tie failed,
// fault, e-stop) until the cell reports `resumed`; stored as state 'running' with paused = 1.
enum class ExecutionState { kRunning, kPaused, kSucceeded, kFailed, kCancelled };
// The digital twin's state of one bar: planned (a plan exists), approved (its plan is approved),
// requested (from the cut-and-bend machine), picked, placed (held in place), tying (ties_done of
// ties_total made), tied (all ties made), failed (with a reason; a later event moves it on).
enum class BarState { kPlanned, kApproved, kRequested, kPicked, kPlaced, kTying, kTied, kFailed };
// What a cell reports about a bar or about the execution as a whole (docs/api.md "Cell
// events"). ToString gives the current name; ParseCellEventKind also accepts the older names
// tie_done, bar_tied, execution_succeeded, execution_failed.
enum class CellEventKind {
  kProgramAccepted,     // the cell checked the program and starts it (no bar)
  kBarRequested,        // the bar was requested from the cut-and-bend machine
  kBarPicked,           // the bar was picked at the fixture
  kBarPlaced,           // the bar is held at its place in the cage
  kTieDone,             // "tie_made": one tie of the bar was made (tie required)
  kTieFailed,           // a tie failed (bar, tie, reason required): pauses the execution
  kBarTied,             // "bar_done": all ties of the bar are made (sets ties_done = ties_total)
  kBarFailed,           // the bar failed (reason required); does not pause
  kFault,               // a fault (reason required; bar and tie optional): pauses
  kEstop,               // an emergency stop (bar, tie optional): pauses
  kResumed,             // a paused execution continues (no bar)
  kExecutionSucceeded,  // "program_complete": the whole program was executed (no bar)
  kExecutionFailed,     // "program_failed": the execution stopped (reason required; no bar)
};
// Whether the kind is about one bar (bar required), may name a bar (fault, estop), or never
// does (program_accepted, resumed, program_complete, program_failed).
bool CellEventNeedsBar(CellEventKind kind);
bool CellEventMayHaveBar(CellEventKind kind);
// Whether the kind pauses the execution (tie_failed, fault, estop).
bool CellEventPauses(CellEventKind kind);

// Lower-case names: "queued", "running", ...; "viewer"; "json"; "bar_picked", "tie_done", ...
std::string_view ToString(JobState state);
std::string_view ToString(Role role);
std::string_view ToString(ProgramFormat format);
std::string_view ToString(ExecutionState state);
std::string_view ToString(BarState state);
std::string_view ToString(CellEventKind kind);
// Inverse of ToString; nullopt for an unknown name.
std::optional<JobState> ParseJobState(std::string_view name);
std::optional<Role> ParseRole(std::string_view name);
std::optional<ProgramFormat> ParseProgramFormat(std::string_view name);
std::optional<ExecutionState> ParseExecutionState(std::string_view name);
std::optional<BarState> ParseBarState(std::string_view name);
std::optional<CellEventKind> ParseCellEventKind(std::string_view name);

// ---- cages -----------------------------------------------------------------------------------
// One upload of a cage, as the api hands it over after a successful import.
struct NewCageVersion {
  std::string media_type;     // Content-Type of the upload ("application/json", "model/ifc"...)
  std::string original;       // the uploaded bytes, kept exactly (may contain NUL bytes)
  std::string cage_document;  // the imported cage as cage JSON (what planning reads)
  std::string import_report;  // the import report (text, typically JSON)
  int bar_count = 0;          // number of bars in the imported cage
};

// A stored cage version without its large texts (original, cage_document).
struct CageVersion {
  CageVersionId id;
  CageId cage;
  int version = 0;           // 1, 2, ... per cage
  std::string content_hash;  // lower-case hex SHA-256 of `original`
  std::string media_type;
  std::int64_t original_size = 0;  // bytes
  int bar_count = 0;
  std::string import_report;
  Timestamp created_at;
};

// The large texts of a cage version.
struct CageContent {
  std::string original;
  std::string cage_document;
};

// A cage with its latest version.
struct Cage {
  CageId id;
  std::string name;
  Timestamp created_at;
  CageVersion latest;
};

// One page of cages, newest first. `next_cursor` is set when more cages follow: pass it as the
// cursor of the next ListCages call.
struct CagePage {
  std::vector<Cage> items;
  std::optional<CageId> next_cursor;
};

// ---- cells -----------------------------------------------------------------------------------
struct Cell {
  CellId id;
  std::string name;  // 1..128 characters, unique ("cell-1")
  Timestamp created_at;
};

// ---- jobs ------------------------------------------------------------------------------------
// An Idempotency-Key as the api received it: unique per (route, key); `request_hash` is a hash of
// the request the api chose (e.g. Sha256Hex of method, path and body), to detect key reuse with a
// different request.
struct IdempotencyKey {
  std::string route;  // e.g. "POST /api/v1/cages/{id}/plans"
  std::string key;
  std::string request_hash;
};

struct NewJob {
  std::string kind;     // 1..64 characters, e.g. "plan"
  std::string params;   // the job's parameters as text (JSON), stored as given
  std::optional<CageId> cage;  // the cage the job works on, if any (deleting it cascades)
  int max_attempts = 3;        // a job whose lease expired this many times fails
  std::optional<IdempotencyKey> idempotency;
};

// A bar a planning job finished since its previous progress event (api/planning_job.h
// FinishedBar): carried by the job.progress event only, not kept in the job row.
struct JobBarOutcome {
  model::RebarId bar;
  std::string mark;
  std::string status;   // "success" or the plan report's failure status
  std::string message;  // the report's reason for a failed bar; empty otherwise
  bool reused = false;
};

struct JobProgress {
  std::int64_t done = 0;   // e.g. bars planned
  std::int64_t total = 0;  // e.g. bars in the cage
  std::string note;        // e.g. "bar 12"
  std::vector<JobBarOutcome> bars_finished;  // event payload only ("bars_finished")
};

struct Job {
  JobId id;
  std::string kind;
  JobState state = JobState::kQueued;
  std::optional<CageId> cage;
  std::string params;
  int attempts = 0;  // number of times the job was claimed
  int max_attempts = 3;
  std::optional<std::string> lease_owner;    // set exactly when running
  std::optional<Timestamp> lease_expires_at;  // set exactly when running
  bool cancel_requested = false;  // set by CancelJob on a running job; the worker must stop
  JobProgress progress;
  std::string result;              // set by CompleteJob
  std::optional<PlanId> result_plan;  // set by CompleteJob
  std::string error;               // set by FailJob, lease expiry, cancellation
  Timestamp created_at;
  Timestamp updated_at;
  std::optional<Timestamp> started_at;   // last claim
  std::optional<Timestamp> finished_at;  // when it reached a final state
};

struct EnqueueResult {
  Job job;
  bool created = true;  // false: the idempotency key was seen before and this is that job
};

// What a worker learns when it renews its lease.
struct LeaseRenewal {
  Timestamp expires_at;
  bool cancel_requested = false;  // stop and call FinishCancelledJob
};

// Number of jobs in each state (for /metrics).
struct JobCounts {
  std::int64_t queued = 0, running = 0, succeeded = 0, failed = 0, cancelled = 0;
};

// ---- plans, approvals, programs --------------------------------------------------------------
// A bar the plan installs and how many ties it gets; seeds the digital twin.
struct PlannedBar {
  model::RebarId bar;
  int ties_total = 0;
};

struct NewPlan {
  CageVersionId cage_version;
  std::optional<JobId> job;   // the job that produced it
  std::string document;       // the plan document (text, JSON); its SHA-256 is the content hash
  std::string report;         // the planning report (text, JSON)
  std::vector<PlannedBar> bars;
  // A replan: the paused (or failed) execution whose remaining bars this plan covers. Approving
  // the plan ends that execution (cancelled, superseded_by this plan).
  std::optional<ExecutionId> replans_execution;
};

// A program to store with an approval (Store::ApprovePlanWithPrograms).
struct NewProgram {
  ProgramFormat format = ProgramFormat::kJson;
  std::string content;
};

struct Approval {
  ApprovalId id;
  PlanId plan;
  std::string plan_hash;  // the content hash that was approved
  std::string approved_by;
  Timestamp approved_at;
};

// A program that Store::ApprovePlanWithPrograms stored (its content is the caller's NewProgram).
struct StoredProgram {
  ProgramId id;
  ProgramFormat format = ProgramFormat::kJson;
  std::string content_hash;  // lower-case hex SHA-256 of the content
};

// What Store::ApprovePlanWithPrograms committed: the approval and its programs, in the order given.
struct ApprovalWithPrograms {
  Approval approval;
  std::vector<StoredProgram> programs;
};

// An immutable plan row.
struct Plan {
  PlanId id;
  CageVersionId cage_version;
  CageId cage;
  std::optional<JobId> job;
  std::string content_hash;  // lower-case hex SHA-256 of `document`; the ETag
  std::string document;
  std::string report;
  Timestamp created_at;
  std::optional<Approval> approval;
  std::optional<ExecutionId> replans_execution;  // see NewPlan
};

// A plan as the plan list of a cage shows it: its row without document and report texts, with
// the totals its report states (nullopt when the report does not state them, e.g. a report that
// is not JSON).
struct PlanSummary {
  Plan plan;  // document and report empty
  std::optional<std::int64_t> bars_total, bars_planned, bars_failed;
  std::optional<bool> verified;
};

struct PlanPage {
  std::vector<PlanSummary> items;
  std::optional<PlanId> next_cursor;  // pass as `cursor` for the next page; nullopt: last page
};

struct Program {
  ProgramId id;
  PlanId plan;
  ProgramFormat format = ProgramFormat::kJson;
  std::string content_hash;  // lower-case hex SHA-256 of `content`
  std::string content;
  Timestamp created_at;
};

// ---- executions and the digital twin ---------------------------------------------------------
// Why an execution is paused: the failure event that paused it.
struct ExecutionPause {
  std::string kind;                 // "tie_failed", "fault", "estop"
  std::int64_t cell_seq = 0;
  std::optional<model::RebarId> bar;
  std::optional<model::TieId> tie;
  std::string message;
  Timestamp at;
};

struct Execution {
  ExecutionId id;
  ProgramId program;
  PlanId plan;
  CageVersionId cage_version;
  CellId cell;
  ExecutionState state = ExecutionState::kRunning;
  std::int64_t last_cell_seq = 0;  // highest cell sequence number applied (0: none)
  std::string error;
  Timestamp started_at;
  std::optional<Timestamp> finished_at;
  std::optional<Timestamp> accepted_at;  // the cell's program_accepted
  std::optional<ExecutionPause> pause;   // set exactly when state is kPaused
  std::optional<PlanId> superseded_by;   // the approved replan that ended it
};

// One event as the cell sent it. `cell_seq` is the cell's own sequence number (>= 1), unique per
// execution: a resent event with a known cell_seq is recognised and not applied again.
struct CellEvent {
  std::int64_t cell_seq = 0;
  CellEventKind kind = CellEventKind::kBarPicked;
  // Required for bar events, optional for fault / estop (invalid id = none), ignored otherwise.
  model::RebarId bar;
  std::optional<model::TieId> tie;  // required for kTieDone and kTieFailed
  // Required for kTieFailed, kBarFailed, kFault and kExecutionFailed.
  std::string reason;
  std::string payload;             // extra text from the cell (JSON), stored as given
};

struct IngestResult {
  std::vector<std::int64_t> applied;     // cell_seq of events applied now, in batch order
  std::vector<std::int64_t> duplicates;  // cell_seq of events that were already applied
  // Applied events the twin ignored, with why (cell_seq, note): a tie_made for a tie already made.
  std::vector<std::pair<std::int64_t, std::string>> notes;
  EventSeq last_event;  // seq of the last event appended (EventSeq(0) when none was)
};

struct BarStatus {
  model::RebarId bar;
  BarState state = BarState::kPlanned;
  int ties_done = 0;
  int ties_total = 0;
  std::string failure_reason;  // set when failed
  std::optional<PlanId> plan;
  std::optional<ExecutionId> execution;  // the last execution that changed it
  Timestamp updated_at;
};

// The digital twin of one cage version: every planned bar, ordered by bar id, and the running
// execution if there is one (else the most recent one).
struct Twin {
  CageVersionId cage_version;
  std::vector<BarStatus> bars;
  std::optional<Execution> current_execution;
};

// ---- events ----------------------------------------------------------------------------------
// An entry of the append-only event log. Topics the store writes itself: "cage", "job", "plan",
// "execution", "twin" (docs/storage.md lists their payloads); AppendEvent may add others.
struct Event {
  EventSeq seq;
  std::string topic;    // 1..64 characters
  std::string entity;   // e.g. "job/12", "cage/3"
  std::string payload;  // text (JSON)
  Timestamp created_at;
};

// ---- tokens and idempotency ------------------------------------------------------------------
struct TokenInfo {
  TokenId id;
  Role role = Role::kViewer;
  std::optional<CellId> cell;  // set exactly for cell tokens
  std::string label;
  Timestamp created_at;
};

// A token as created: `token` is the secret, shown once; only its SHA-256 is stored.
struct CreatedToken {
  TokenInfo info;
  std::string token;
};

// A response the api stored under an Idempotency-Key.
struct StoredResponse {
  std::string request_hash;
  int status = 0;
  std::string content_type;
  std::string body;
  Timestamp created_at;
};

}  // namespace rebarcell::storage
