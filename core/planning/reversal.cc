#include "core/planning/reversal.h"

#include <algorithm>

namespace rebarcell::planning {

SegmentKind BuildKind(DeconstructionKind kind) {
  switch (kind) {
    case DeconstructionKind::kLeaveHome: return SegmentKind::kHome;
    case DeconstructionKind::kReturnToBar: return SegmentKind::kRetreat;
    case DeconstructionKind::kRegrasp: return SegmentKind::kRelease;
    case DeconstructionKind::kUntie: return SegmentKind::kTie;
    case DeconstructionKind::kExtract: return SegmentKind::kPlace;
    case DeconstructionKind::kCarryToFixture: return SegmentKind::kTransport;
    case DeconstructionKind::kLetGoAtFixture: return SegmentKind::kGrasp;
    case DeconstructionKind::kGoHome: return SegmentKind::kApproachPick;
  }
  return SegmentKind::kHome;
}

std::vector<Segment> ReverseIntoBuildOrder(std::vector<DeconstructionSegment> deconstruction) {
  std::vector<Segment> build;
  build.reserve(deconstruction.size());
  for (auto it = deconstruction.rbegin(); it != deconstruction.rend(); ++it) {
    Segment s = std::move(it->segment);
    s.kind = BuildKind(it->kind);
    std::reverse(s.waypoints.begin(), s.waypoints.end());
    build.push_back(std::move(s));
  }
  return build;
}

}  // namespace rebarcell::planning
