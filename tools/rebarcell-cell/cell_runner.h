#pragma once
// The cell PC simulator's main loop: long-poll the server for the cell's next approved program,
// check it, start an execution, run the program in simulated time (timeline.h) and report its
// events in batches with the cell's own sequence numbers. Every event is journaled durably
// before it is sent and dropped from the journal only once the server acknowledged it (applied
// or recognised as a duplicate), so a crash, a restart or a dropped connection loses nothing and
// applies nothing twice. docs/cell-simulator.md describes the behaviour and the options.

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "tools/rebarcell-cell/timeline.h"

namespace rebarcell::cell {

// Command-line options of rebarcell-cell.
struct CellOptions {
  std::string server;  // http://127.0.0.1:8080
  std::string token;   // a cell token bound to `cell`
  std::string cell;    // the cell's name
  double time_scale = 20.0;  // simulated seconds per wall second
  std::filesystem::path state_dir;  // journal and program; default var/cell-<cell>
  bool once = false;   // exit after one execution
  FaultOptions faults;  // shape the timeline (kept in the journal)
  SimParams sim;
  std::optional<double> disconnect_at_s;  // simulated time of the dropped connection
  double disconnect_for_s = 2.0;          // wall seconds the link stays down
  std::optional<double> crash_at_s;       // simulated time of the hard exit
  int poll_wait_s = 50;                   // long-poll wait
  std::size_t max_batch = 200;            // events per POST
  double flush_interval_s = 0.25;         // wall seconds an event may wait for its batch
  double backoff_base_s = 0.1;            // first retry delay (doubles, jittered)
  double backoff_max_s = 5.0;             // longest retry delay
  bool verbose = false;                   // also log every step
};

// Exit codes of RunCell.
inline constexpr int kExitCompleted = 0;      // the program was built completely (or, without
                                              // --once, the loop was stopped)
inline constexpr int kExitUsage = 2;          // bad options or a journal of another cell
inline constexpr int kExitRefused = 3;        // the server refused a request for good (4xx)
inline constexpr int kExitBadProgram = 4;     // the program failed its hash or format check
inline constexpr int kExitLocal = 5;          // the state directory cannot be written or read
inline constexpr int kExitStopped = 10;       // --once: the execution stopped on a fault
inline constexpr int kExitCrashed = 86;       // --crash-at-s: the simulated crash (std::_Exit)

// Runs the simulator until --once is satisfied (or forever). Logs to `log`. Not thread-safe:
// one runner per process (it owns the state directory).
int RunCell(const CellOptions& options, std::FILE* log);

}  // namespace rebarcell::cell
