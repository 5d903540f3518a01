// Reversal of a de-construction into build order, and the byte-exact plan serialization.
#include "core/planning/reversal.h"

#include <gtest/gtest.h>

namespace rebarcell::planning {
namespace {

Waypoint W(double v) {
  Waypoint w;
  w.q = CellQ::Constant(v);
  w.X_CellBar = geometry::RigidTransform(Eigen::Vector3d(v, 0, 0));
  return w;
}

TEST(ReversalTest, ReversesOrderWaypointsAndMapsKinds) {
  std::vector<DeconstructionSegment> d;
  const DeconstructionKind kinds[] = {
      DeconstructionKind::kLeaveHome, DeconstructionKind::kReturnToBar,
      DeconstructionKind::kRegrasp,   DeconstructionKind::kUntie,
      DeconstructionKind::kExtract,   DeconstructionKind::kCarryToFixture,
      DeconstructionKind::kLetGoAtFixture, DeconstructionKind::kGoHome};
  double v = 0;
  for (DeconstructionKind k : kinds) {
    DeconstructionSegment s;
    s.kind = k;
    s.segment.waypoints = {W(v), W(v + 0.5), W(v + 1)};
    if (k == DeconstructionKind::kUntie) s.segment.tie = model::TieId(9);
    if (k == DeconstructionKind::kRegrasp) s.segment.robot = 2;
    d.push_back(s);
    v += 1;
  }
  const std::vector<Segment> b = ReverseIntoBuildOrder(d);
  ASSERT_EQ(b.size(), 8u);
  const SegmentKind expected[] = {SegmentKind::kApproachPick, SegmentKind::kGrasp,
                                  SegmentKind::kTransport,    SegmentKind::kPlace,
                                  SegmentKind::kTie,          SegmentKind::kRelease,
                                  SegmentKind::kRetreat,      SegmentKind::kHome};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(b[i].kind, expected[i]) << i;
  // Build order runs the de-construction backwards in time: continuous, from 8 down to 0.
  EXPECT_EQ(b.front().waypoints.front().q[0], 8.0);
  EXPECT_EQ(b.back().waypoints.back().q[0], 0.0);
  for (std::size_t i = 0; i + 1 < b.size(); ++i) {
    EXPECT_EQ(b[i].waypoints.back().q, b[i + 1].waypoints.front().q);
  }
  EXPECT_EQ(b[4].tie->value(), 9);  // untie -> tie keeps its tie
  EXPECT_EQ(*b[5].robot, 2);        // regrasp -> release keeps its robot
}

TEST(PlanTypesTest, SerializationIsExactAndExcludesWallTime) {
  BarPlan a;
  a.bar = model::RebarId(3);
  a.status = PlanStatus::kSuccess;
  Segment s;
  s.waypoints = {W(0.1), W(0.2)};
  a.segments.push_back(s);
  BarPlan b = a;
  b.stats.wall_time_s = 123.0;
  EXPECT_EQ(SerializePlan(a), SerializePlan(b));
  EXPECT_EQ(PlanHash(a), PlanHash(b));
  b.segments[0].waypoints[1].q[26] = std::nextafter(0.2, 1.0);  // one ulp
  EXPECT_NE(SerializePlan(a), SerializePlan(b));
  EXPECT_NE(PlanHash(a), PlanHash(b));
  EXPECT_EQ(CountWaypoints(a), 2u);
  EXPECT_NE(FormatQ(CellQ::Constant(0.1)).find("0.10000000000000001"), std::string::npos);
}

}  // namespace
}  // namespace rebarcell::planning
