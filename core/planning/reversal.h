#pragma once
// Reversal of a de-construction (seed paper §5: the cage is taken apart in simulation, then every
// path and the order are reversed; untying becomes tying, extraction becomes placing).

#include <vector>

#include "core/planning/plan_types.h"

namespace rebarcell::planning {

// What a de-construction segment does, in de-construction time.
enum class DeconstructionKind {
  kLeaveHome,       // robots leave home towards the cage          -> build kHome (reversed)
  kReturnToBar,     // a placing robot comes back above its grip   -> build kRetreat
  kRegrasp,         // a placing robot moves onto its grip          -> build kRelease
  kUntie,           // the tying robot visits a tie                 -> build kTie
  kExtract,         // the bar leaves its place                     -> build kPlace
  kCarryToFixture,  // the bar is carried to the fixture            -> build kTransport
  kLetGoAtFixture,  // the placing robots leave their grips         -> build kGrasp
  kGoHome,          // the placing robots go home from the fixture  -> build kApproachPick
};

// The build-order kind of a de-construction segment kind (see the table above).
SegmentKind BuildKind(DeconstructionKind kind);

// A de-construction segment: `segment.waypoints` are in de-construction time order;
// `segment.kind` is ignored (set from `kind` on reversal).
struct DeconstructionSegment {
  DeconstructionKind kind = DeconstructionKind::kLeaveHome;
  Segment segment;
};

// The build-order segments: the list reversed, each segment's waypoints reversed, each kind
// mapped by BuildKind. Every other field (tie, robot, gripping, bar_in_place, motion) is kept,
// since it describes the whole segment in either direction.
std::vector<Segment> ReverseIntoBuildOrder(std::vector<DeconstructionSegment> deconstruction);

}  // namespace rebarcell::planning
