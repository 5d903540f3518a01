#pragma once
// The installation sequence of a cage generated from its geometry (ARCHITECTURE.md §5, "beyond
// the paper"): installation order by assembly-by-disassembly, tie points, grip points and tie
// instructions (model::SupplementaryData), and the check of a sequence that came with the cage.
//
// Order (GenerateSequence): from the complete cage, repeatedly remove a bar that can leave now
//  - its extraction exists: planning::PlanRebarPath (potential-field push, lift, threading,
//    transport to the fixture) against the bars still in place, the seed's §5.1 path;
//  - it was supported when it went in: it rests on the table or a chair, or it crosses at least
//    `min_ties_per_bar` bars still in place (each becomes a tie to a bar placed before it);
//  - what is left stays supported: every bar still in place rests on the table or a chair or
//    crosses `min_ties_per_bar` others still in place, and all are connected to a resting bar;
// trying candidates top layer first (mean centreline height in 1 cm classes), outside before
// inside within a layer (horizontal distance of the bar's centre from the cage centre), by id
// last; with depth-first backtracking under `max_backtracks`. The reverse is the installation
// order. Then per bar in build order: grips (grip_points.h), a place configuration of the two
// placing robots at the grips (kinematics::SampleForTargets, collision-checked with the bars
// placed before it), the tie points under the pattern (tie_points.h) made when the later of the
// two bars goes in, topped up to `min_ties_per_bar` from the remaining crossings with earlier
// bars, each tie's approach from the side that is open at that moment, and for each tie a
// configuration of the tying robot (gantry sampling + IK + collision check with the placing
// robots where they are); a placing robot is released only when no configuration is found while
// it holds the bar, and only once the bar has `min_ties_per_bar` ties (or rests on a support).
//
// Everything is deterministic: one RandomGenerator(seed), forked per bar id; budgets are counts.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/model/cage.h"
#include "core/planning/plan_types.h"
#include "core/planning/planner_params.h"
#include "core/planning/planning_scene.h"
#include "core/sequencing/grip_points.h"
#include "core/sequencing/tie_points.h"

namespace rebarcell::sequencing {

struct SequencerParams {
  TiePattern tie_pattern;
  GripOptions grips;
  // The rebar path parameters of the extraction oracle (the planner's, by default).
  planning::RebarPathParams rebar_path;
  int min_ties_per_bar = 2;
  // A bar rests on the table when its lowest surface point is within this of the lowest bar
  // surface point of the cage and the cage lies on the table (below), and on a support when
  // within this of the support's top face. A bent bar standing in a vertical plane (closed
  // link, hoop, U on its leg) never rests: it would tip over unless held.
  double rest_tolerance_m = 0.003;
  // The cage lies on the table (on spacers) when its lowest bar surface is at most the cell's
  // spacer height plus this above the table top. A cage raised on supports of its own (a beam
  // on a jig) does not: none of its bars rests on the table.
  double table_spacer_play_m = 0.01;
  // Jig holders: a straight bar is held at both ends (and rests, needing no ties) when beyond
  // each of its ends, within this distance along its axis, stands a support whose footprint
  // across the bar contains the bar's axis and whose top lies below the bar: the posts of a
  // beam jig, whose holders keep the longitudinal bars in place until the stirrups are tied
  // (the holders themselves are not collision bodies: they open for a stirrup sliding past).
  double holder_reach_m = 0.10;
  // Depth-first search budget: bars put back after a dead end, and extraction oracle calls.
  int max_backtracks = 5000;
  int max_oracle_calls_per_bar = 200;
  // Reachability in the cell (gantry sampling + IK + collision check). Off gives the order and
  // ties from geometry alone (no place/tie configurations, no releases).
  bool check_reachability = true;
  int place_samples = 400;  // SampleForTargets tries per bar (both placing robots at once)
  int tie_samples = 120;    // gantry + tool-roll samples per tie and holder set
  double tie_approach_m = 0.08;   // the tying tool's linear approach (cell: 0.08 m)
  double tie_tool_radius_m = 0.045;  // body of the tying tool, for the open-side test
  double tie_tool_length_m = 0.35;   // how far along the approach the open-side test looks
  std::uint64_t seed = 1;
};

enum class InfeasibilityKind {
  kNotBarByBar,          // a bar that two grippers cannot install bar by bar (a helix)
  kInvalidSequence,      // supplied data inconsistent: unknown / duplicate / missing bars, ...
  kUnsupported,          // a bar placed before what carries it (no rest, too few crossings)
  kExtractionBlocked,    // the bar cannot reach its place with the bars placed before it
  kNoPlaceConfiguration, // the placing robots cannot hold the bar at its grips in its place
  kNoTieConfiguration,   // the tying robot cannot reach a tie (also after the allowed releases)
  kTooFewTies,           // a bar with fewer ties to earlier bars than needed
  kEnclosedBar,          // a straight bar threaded through closed links / hoops with nothing
                         // to carry it before them (no order exists; found before the search)
  kBudgetExhausted,      // the order search ran out of backtracks / oracle calls
  kCancelled,
};
const char* ToString(InfeasibilityKind kind);
// True for the kinds about the cell's reach (kNoPlaceConfiguration, kNoTieConfiguration): the
// sequence itself stands, the robots as laid out cannot execute that bar or tie. The one-bar
// planner reports the same bars (planning::PlanStatus::kNoPlaceConfiguration / kNoTieConfiguration).
bool IsCellReachProblem(InfeasibilityKind kind);

// One infeasible item, with the bar (and tie) it concerns and a sentence a person can act on.
struct Infeasibility {
  InfeasibilityKind kind = InfeasibilityKind::kInvalidSequence;
  std::optional<model::RebarId> bar;
  std::optional<model::TieId> tie;
  std::string message;
};

// Per bar, in installation order: for the report.
struct BarSequenceReport {
  model::RebarId bar;
  std::string label;
  int position = 0;           // 0-based place in the installation order
  bool rests = false;         // on the table or on a support (needs no ties to earlier bars)
  std::string rests_on;       // "table", "support chair 2", or ""
  int ties = 0;               // ties made while installing it (to bars placed before it)
  std::vector<model::Release> releases;
  bool place_checked = false; // a place configuration was found
  std::vector<std::string> notes;
};

// Counts (deterministic) and wall time (not deterministic; reports only).
struct SequenceStats {
  int oracle_calls = 0;          // PlanRebarPath calls
  int extraction_failures = 0;   // of which the bar could not leave
  int transport_failures = 0;    // out of the cage, but the way on to the fixture is blocked
  int backtracks = 0;            // bars put back after a dead end of the order search
  int support_rejections = 0;    // candidates skipped by the support rules
  int enclosure_skips = 0;       // candidates skipped: a closed bar round them still in place
  std::int64_t collision_checks = 0;
  std::int64_t place_samples = 0;
  std::int64_t tie_samples = 0;
  int ties = 0;
  int releases = 0;
  int crossings = 0;
  double wall_time_s = 0.0;
};

struct SequenceResult {
  // The sequence (complete when ok(); what could be made otherwise).
  model::SupplementaryData sequence;
  std::vector<Infeasibility> infeasible;
  std::vector<BarSequenceReport> bars;
  SequenceStats stats;
  // A complete sequence with no sequence-level problem (IsCellReachProblem problems allowed:
  // the order, grips and ties stand, but the cell as laid out cannot reach some of them).
  bool ok() const;
  // ok() and every grip and tie reached in the cell.
  bool reachable() const { return ok() && infeasible.empty(); }
};

// Generates the sequence of scene.cage from its geometry (the cage's own supplementary data, if
// any, is ignored). Thread-safe: reads `scene`; makes its own collision::QueryContext. Never
// throws for an infeasible cage: a helix is reported as kNotBarByBar naming it (with the hoop
// variant and a pre-formed fixture suggested) before any search; so is a straight bar that
// passes through closed links or hoops between its grips (its grippers cannot be threaded
// through them, so it must go in before all of them) but that nothing carries before them, as
// kEnclosedBar naming it (with a jig suggested; ClosedBarsAround); a cage the search cannot
// order within its budgets as kBudgetExhausted naming the bars that could not be removed and why.
SequenceResult GenerateSequence(const planning::PlanningScene& scene, const SequencerParams& params,
                                const planning::StopToken& stop = {});

// Checks `supplied` (usually scene.cage.supplementary) against the cage: every bar once in the
// order; each bar supported when it goes in (rests, or `min_ties_per_bar` ties to earlier bars
// among the supplied ties); its extraction with the bars before it in place (PlanRebarPath);
// ties between known bars, the later bar as bar_b; grips for robots 0 and 2, and, with
// check_reachability, a place configuration and a configuration of the tying robot for every tie
// under the supplied releases. Returns every problem found (ok() when none), `sequence` =
// `supplied`. Thread-safe like GenerateSequence.
SequenceResult CheckSequence(const planning::PlanningScene& scene,
                             const model::SupplementaryData& supplied,
                             const SequencerParams& params, const planning::StopToken& stop = {});

// True for a bar two grippers cannot install bar by bar: a helix (ShapeKind::kHelix), or any
// centreline that winds round more than twice (total turning of the sampled centreline > 4π,
// so closed links with hooks, ~2.5π, stay installable) with a developed length over 4 times its
// largest extent.
bool IsNotInstallableBarByBar(const model::Rebar& bar);

// A closed bar round a straight one: the closed bar (cage index) and where its loop meets the
// straight bar's axis (arc length from the straight bar's first vertex, metres).
struct Enclosure {
  int closed = -1;
  double s_m = 0.0;
};

// The closed bars (ShapeKind::kClosedLink, kHoop) of `cage` whose loop winds round the axis of
// the straight bar `straight` (cage index), in order along it. A loop counts when its plane is
// within 25° of perpendicular to the bar, it meets the bar's axis within the bar's length, and
// its centreline, closed by the segment from its last point to its first, winds round that
// point (|winding| > 3/4 turn). Pure; thread-safe.
// What follows for the order (the grippers are rigid with the bar and fit through no loop): the
// straight bar can be threaded out along +axis only when every loop still in place lies before
// its first grip (s < s of that grip), along -axis only when every one lies beyond its second
// grip; so a loop between its grips must come after it, and loops on both sides cannot all
// come before it.
std::vector<Enclosure> ClosedBarsAround(const model::Cage& cage, int straight);

}  // namespace rebarcell::sequencing
