#pragma once
// The cell simulator's execution of a program, as a timeline: every step of every bar in
// program order at its simulated time, with the events the cell reports (bar requested from the
// cut-and-bend machine, picked, placed, each tie, bar done, program complete) and the faults it
// was told to inject (a failed tie, a displaced bar, an e-stop). A pure function of the program
// and the fault options, so that a restarted cell rebuilds the same timeline and continues at
// the item it had reached.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/formats/program_json.h"
#include "core/model/ids.h"

namespace rebarcell::cell {

// What the cell reports (docs/api.md, "Cell events"). The wire names are in CellEventWireNames.
enum class CellEventType {
  kProgramAccepted,   // the program was downloaded, its hash checked and the execution started
  kBarRequested,      // the cell asked the cut-and-bend machine for the bar
  kBarPicked,         // the first gripper closed on the bar at the fixture
  kBarPlaced,         // the bar is at its place in the cage (still held)
  kTieMade,           // one tie made (tie id)
  kTieFailed,         // a tie failed (tie id, reason): the cell stops, the server pauses the execution
  kBarDone,           // the bar's last step ended: placed, tied and released
  kFault,             // a fault the cell detected (reason; bar when it concerns one): the cell stops
  kEstop,             // emergency stop pressed (the server pauses the execution)
  kResumed,           // the operator released the e-stop and the cell goes on
  kProgramComplete,   // every bar of the program was built
};

// The event kind for `type` as the server documents it, then older names the server accepted
// before ("tie_made", "tie_done"; "program_complete", "execution_succeeded"; ...).
std::vector<std::string> CellEventWireNames(CellEventType type);

// One event as the cell reports it (before it gets its cell sequence number).
struct SimEvent {
  CellEventType type = CellEventType::kProgramAccepted;
  std::optional<model::RebarId> bar;
  std::optional<model::TieId> tie;
  std::string reason;
};

// One point of the timeline: at `t_s` (simulated seconds from the start of the execution) the
// step `step` of bar number `bar_index` (program order) starts, or an event happens (or both:
// events are emitted at the item's time, after the wait).
struct TimelineItem {
  double t_s = 0.0;
  int bar_index = -1;  // -1: before the first bar / after the last
  int step = -1;       // step index within the bar; -1: none (bar start, bar end, e-stop)
  std::optional<SimEvent> event;
  std::string note;  // what happens, for the log ("bar 3 B-12 step 5 move transport")
};

// Faults to inject, by the command line. Everything here shapes the timeline, so it is kept in
// the cell's journal and reused after a restart.
struct FaultOptions {
  std::uint64_t seed = 1;
  double fail_tie_prob = 0.0;             // each tie fails with this probability (seeded)
  std::vector<std::int64_t> fail_ties;    // these ties fail
  std::vector<std::int64_t> displace_bars;  // these bars end up displaced when placed
  std::optional<double> estop_at_s;       // e-stop at this simulated time
};

// Simulated durations that the program does not state (the real cell measures its own).
struct SimParams {
  double bar_delivery_s = 2.0;   // cut-and-bend machine: bar requested -> bar at the fixture
  double gripper_action_s = 0.4;  // one gripper closing or opening
  double estop_hold_s = 3.0;     // e-stop pressed -> released by the operator
  double displacement_m = 0.02;  // how far a displaced bar is off when placed (--displace-bar)
  double position_tolerance_m = 0.002;  // simulated vs expected bar position after each step
};

// The timeline of `program` under `faults`: items in time order, ending with kProgramComplete,
// or (when an injected fault stops it) with the kTieFailed or kFault that stopped it. The first item carries
// kProgramAccepted at t = 0. After each step the simulator compares its own bar state (who holds
// it, which ties it made, where it is) with the program's expected state; a difference is a
// fault that stops the execution. Thread-safe (pure function).
std::vector<TimelineItem> BuildTimeline(const formats::ProgramDocument& program, const FaultOptions& faults,
                                        const SimParams& params = {});

// The 27 joints of `step` (a move) at time `t_s` (bar time), interpolated linearly between its
// samples; the first / last sample outside them. nullopt for a tool action.
std::optional<planning::CellQ> JointsAt(const formats::ProgramStep& step, double t_s);

}  // namespace rebarcell::cell
