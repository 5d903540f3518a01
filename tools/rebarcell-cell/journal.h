#pragma once
// The cell simulator's journal: what it must not forget across a crash or a restart. The
// execution it runs (program, hash, fault options that shape the timeline), how far it got (next
// timeline item, simulated time), its next sequence number, and every event not yet acknowledged
// by the server. Kept in DIR/journal.json, rewritten durably (temp + fsync + rename) after every
// change; the program itself in DIR/program.json.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "tools/rebarcell-cell/timeline.h"

namespace rebarcell::cell {

// One event with its cell sequence number, as sent to POST /executions/{id}/events.
struct JournalEvent {
  std::int64_t cell_seq = 0;
  std::string kind;  // wire name
  std::optional<std::int64_t> bar;
  std::optional<std::int64_t> tie;
  std::string reason;  // the event's text (sent as "message")
  double t_s = 0.0;  // simulated time (sent in the payload)
};

// Plain data; thread-compatible.
struct Journal {
  std::string cell;
  // The execution in progress (0: none). Set once POST /executions answered.
  std::int64_t execution_id = 0;
  std::int64_t program_id = 0;
  std::int64_t plan_id = 0;
  std::string content_hash;            // the server's SHA-256 of the program bytes
  std::vector<std::string> kinds;      // event kinds the server documented when it started
  std::string message_field = "message";  // the event member for its text ("message" or "reason")
  FaultOptions faults;                 // as when the execution started
  std::size_t next_item = 0;           // next timeline item to execute
  double sim_t_s = 0.0;                // simulated time reached
  std::int64_t next_cell_seq = 1;
  bool timeline_done = false;          // every item executed (events may still be pending)
  bool crash_done = false;             // --crash-at-s fired once for this execution
  bool disconnect_done = false;        // --disconnect-at-s fired once for this execution
  std::vector<JournalEvent> pending;   // not yet acknowledged, in cell_seq order
  std::int64_t executions_done = 0;    // executions finished by this state dir
};

// The journal as JSON text, and back. ParseJournal throws std::runtime_error saying what is wrong.
std::string JournalToJson(const Journal& journal);
Journal ParseJournal(const std::string& text);

// DIR/journal.json: loads it (nullopt when there is none) / saves it durably.
std::optional<Journal> LoadJournal(const std::filesystem::path& dir);
void SaveJournal(const std::filesystem::path& dir, const Journal& journal);

// An event in the JSON of the event API: {"cell_seq","kind","bar"?,"tie"?,"message"?,"payload"}
// (the text under `message_field`).
std::string EventToJson(const JournalEvent& event, const std::string& message_field = "message");

}  // namespace rebarcell::cell
