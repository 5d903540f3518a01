// Path reuse: translated twins found from the geometry, offset plans of a source bar kept only
// when the verifier accepts them in the twin's own scene, the result independent of the thread
// count. The B bars of the small mat `mini` (B-1 .. B-4, along y, no ties: they lie first) are
// twins that plan with the planner as it is (the reference cages do not plan completely yet).
#include "core/planning/path_reuse.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "core/planning/cage_planner.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

using testing::DefaultCell;
using testing::ReferenceScene;

model::RebarId IdOf(const model::Cage& cage, const std::string& mark) {
  for (const model::Rebar& b : cage.bars) {
    if (b.label() == mark) return b.id;
  }
  ADD_FAILURE() << "no bar " << mark;
  return model::RebarId{};
}

const BarResult& Bar(const CagePlan& p, const std::string& mark) {
  for (const BarResult& b : p.bars) {
    if (b.label == mark) return b;
  }
  ADD_FAILURE() << "no bar " << mark << " in the plan";
  return p.bars.front();
}

TEST(PathReuseTest, TwinsAreTranslatedCopiesWithTheSameGripsAndTiePattern) {
  const model::Cage& mini = ReferenceScene("mini").cage;
  const model::RebarId b1 = IdOf(mini, "B-1"), b2 = IdOf(mini, "B-2");
  const std::optional<TwinOffset> off = FindTwinOffset(mini, b1, b2);
  ASSERT_TRUE(off.has_value());
  const Eigen::Vector3d t = mini.FindBar(b2)->X_CageRebar.translation() - mini.FindBar(b1)->X_CageRebar.translation();
  EXPECT_LT((off->t_Cage - t).norm(), 1e-12);
  EXPECT_GT(off->t_Cage.norm(), 0.1);
  EXPECT_FALSE(FindTwinOffset(mini, b1, b1).has_value());  // a bar is not its own twin

  // A different diameter, a turned bar, a moved grip: no longer twins.
  model::Cage c = mini;
  for (model::Rebar& b : c.bars) {
    if (b.id == b2) b.diameter_m += 0.002;
  }
  EXPECT_FALSE(FindTwinOffset(c, b1, b2).has_value());
  c = mini;
  for (model::Rebar& b : c.bars) {
    if (b.id == b2) b.X_CageRebar = b.X_CageRebar * geometry::RigidTransform(geometry::RotZ(0.01), Eigen::Vector3d::Zero());
  }
  EXPECT_FALSE(FindTwinOffset(c, b1, b2).has_value());
  c = mini;
  for (model::GripPoint& g : c.supplementary->grips) {
    if (g.bar == b2 && g.robot == 0) {
      g.X_RebarGrip.set_translation(g.X_RebarGrip.translation() + Eigen::Vector3d(0.01, 0, 0));
    }
  }
  EXPECT_FALSE(FindTwinOffset(c, b1, b2).has_value());

  // rc6: bottom-mat B bars tie to alternate A bars, so every other one is a twin; the ties map
  // one to one, translated like the bar.
  const model::Cage& rc6 = ReferenceScene("rc6").cage;
  const auto rc6_b4 = FindTwinOffset(rc6, IdOf(rc6, "B-2"), IdOf(rc6, "B-4"));
  ASSERT_TRUE(rc6_b4.has_value());
  EXPECT_FALSE(rc6_b4->ties.empty());
  EXPECT_FALSE(FindTwinOffset(rc6, IdOf(rc6, "B-2"), IdOf(rc6, "B-3")).has_value());
  for (const auto& [a, b] : rc6_b4->ties) {
    const model::TiePoint *ta = nullptr, *tb = nullptr;
    for (const model::TiePoint& tp : rc6.supplementary->ties) {
      if (tp.id == a) ta = &tp;
      if (tp.id == b) tb = &tp;
    }
    ASSERT_TRUE(ta && tb);
    EXPECT_LT((tb->X_CageTie.translation() - ta->X_CageTie.translation() - rc6_b4->t_Cage).norm(), 1e-6);
  }

  // Classes: each bar's representative is the first of its twins in the order.
  const auto& order = mini.supplementary->installation_order;
  const std::vector<std::size_t> rep = TwinRepresentatives(mini, order);
  ASSERT_EQ(rep.size(), order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    EXPECT_LE(rep[i], i);
    EXPECT_EQ(rep[rep[i]], rep[i]);
    if (rep[i] != i) {
      EXPECT_TRUE(FindTwinOffset(mini, order[rep[i]], order[i]).has_value());
    }
  }
  const std::size_t i5 = static_cast<std::size_t>(std::find(order.begin(), order.end(), b1) - order.begin());
  const std::size_t i7 = static_cast<std::size_t>(std::find(order.begin(), order.end(), b2) - order.begin());
  EXPECT_EQ(rep[i5], rep[i7]);
}

// B-2 reuses B-1's plan offset by 0.38 m: the offset plan passes the
// verifier (re-run here on its own) in B-2's scene, and the same plans come out on one and on two
// threads (three waves: B-1 on its own, B-2 from B-1, B-3 from the nearer of the two).
TEST(PathReuseTest, AReusedPlanVerifiesAndDoesNotDependOnTheThreadCount) {
  const PlanningScene& scene = ReferenceScene("mini");
  CagePlanParams params;
  params.attempts_per_bar = 1;
  params.only_bars = std::vector<model::RebarId>{IdOf(scene.cage, "B-1"), IdOf(scene.cage, "B-2"),
                                                 IdOf(scene.cage, "B-3")};
  params.threads = 1;
  const CagePlan one = PlanCage(scene, params);
  params.threads = 2;
  const CagePlan two = PlanCage(scene, params);
  ASSERT_EQ(one.bars.size(), 3u);
  ASSERT_EQ(two.bars.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(SerializePlan(one.bars[i].plan), SerializePlan(two.bars[i].plan)) << one.bars[i].label;
    EXPECT_EQ(one.bars[i].reused_from, two.bars[i].reused_from) << one.bars[i].label;
  }
  const BarResult& b1 = Bar(one, "B-1");
  const BarResult& b2 = Bar(one, "B-2");
  ASSERT_TRUE(b1.planned()) << b1.FailureReason();
  EXPECT_FALSE(b1.reused_from.has_value());
  ASSERT_TRUE(b2.planned()) << b2.FailureReason() << " / " << b2.reuse_note;
  ASSERT_TRUE(b2.reused_from.has_value()) << b2.reuse_note;
  EXPECT_EQ(*b2.reused_from, b1.bar);
  EXPECT_EQ(b2.attempts, 0);
  EXPECT_TRUE(b2.reuse_tried);
  EXPECT_EQ(b2.plan.bar, b2.bar);
  EXPECT_NE(b2.plan.message.find("reused"), std::string::npos) << b2.plan.message;
  ASSERT_TRUE(b2.timed.has_value());
  EXPECT_GT(b2.timed->cycle_time_s, 0.0);
  // The independent verifier, once more, on the reused plan in B-2's scene.
  collision::QueryContext ctx(*scene.world);
  const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, b2.plan);
  EXPECT_TRUE(v.ok) << DescribeVerdict(v);
  // ... and the same offset plan checked as if it were B-1's is wrong (it ends at B-2's place).
  BarPlan as_d5 = b2.plan;
  as_d5.bar = b1.bar;
  const Verdict wrong = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, as_d5);
  EXPECT_FALSE(wrong.ok);
  // Its arm joints are B-1's at the place: only the gantries moved.
  const Segment* place5 = nullptr;
  const Segment* place7 = nullptr;
  for (const Segment& s : b1.plan.segments) {
    if (s.kind == SegmentKind::kPlace && place5 == nullptr) place5 = &s;
  }
  for (const Segment& s : b2.plan.segments) {
    if (s.kind == SegmentKind::kPlace && place7 == nullptr) place7 = &s;
  }
  ASSERT_TRUE(place5 && place7);
  ASSERT_EQ(place5->waypoints.size(), place7->waypoints.size());
  const Eigen::Vector3d t = scene.world->X_CellCage().rotation() *
                            FindTwinOffset(scene.cage, b1.bar, b2.bar)->t_Cage;
  for (int r = 0; r < kNumRobots; ++r) {
    const CellQ& q5 = place5->waypoints.back().q;
    const CellQ& q7 = place7->waypoints.back().q;
    EXPECT_LT((q7.segment<3>(RobotOffset(r)) - q5.segment<3>(RobotOffset(r)) - t).norm(), 1e-9) << r;
    EXPECT_EQ(q7.segment<6>(RobotOffset(r) + 3), q5.segment<6>(RobotOffset(r) + 3)) << r;
  }
  // The report counts it.
  EXPECT_EQ(one.report.bars_reused, static_cast<std::int64_t>(std::count_if(
                                        one.bars.begin(), one.bars.end(),
                                        [](const BarResult& b) { return b.reused_from.has_value(); })));
  EXPECT_GE(one.report.bars_reused, 1);
  EXPECT_GE(one.report.reuse_tried, one.report.bars_reused);

  // Without reuse, B-2 is planned on its own.
  params.reuse = false;
  params.only_bars = std::vector<model::RebarId>{IdOf(scene.cage, "B-2")};
  const CagePlan alone = PlanCage(scene, params);
  ASSERT_EQ(alone.bars.size(), 1u);
  EXPECT_FALSE(alone.bars[0].reused_from.has_value());
  EXPECT_FALSE(alone.bars[0].reuse_tried);
  EXPECT_EQ(alone.report.bars_reused, 0);
}

// An obstacle bar installed after B-1 and before B-2, in the way B-1's offset
// plan carries B-2 (upright, at the height B-1 was carried, between the two): the offset plan
// collides, so B-2 is not reused but planned on its own (its own scene has the obstacle, so it
// is carried above it).
TEST(PathReuseTest, ATwinWhoseOffsetPlanWouldCollideIsPlannedInstead) {
  const PlanningScene& base = ReferenceScene("mini");
  const model::RebarId b1 = IdOf(base.cage, "B-1"), b2 = IdOf(base.cage, "B-2");
  CagePlanParams params;
  params.attempts_per_bar = 3;
  params.threads = 2;
  params.only_bars = std::vector<model::RebarId>{b1};
  const CagePlan first = PlanCage(base, params);
  ASSERT_EQ(first.bars.size(), 1u);
  ASSERT_TRUE(first.bars[0].planned()) << first.bars[0].FailureReason();
  // Where B-1's plan carries its bar over the cage (the last transport waypoint with the bar's
  // centroid at its highest): the height of the centroid there.
  const model::Rebar& bar5 = *base.cage.FindBar(b1);
  const std::vector<Eigen::Vector3d> pts = bar5.SampledCenterline_Rebar().points;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : pts) centroid += p;
  centroid /= static_cast<double>(pts.size());
  // Over the cage (inside its footprint in x and y), where the centroid is highest: the
  // middle one of the waypoints at that height.
  const geometry::RigidTransform& X_CellCage = base.world->X_CellCage();
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const model::Rebar& b : base.cage.bars) {
    for (const auto& p : b.SampledCenterline_Cage().points) {
      const Eigen::Vector3d q = X_CellCage * p;
      lo = lo.cwiseMin(q.head<2>());
      hi = hi.cwiseMax(q.head<2>());
    }
  }
  std::vector<Eigen::Vector3d> over;
  for (const Segment& s : first.bars[0].plan.segments) {
    if (s.kind != SegmentKind::kTransport) continue;
    for (const Waypoint& w : s.waypoints) {
      const Eigen::Vector3d p = w.X_CellBar * centroid;
      if ((p.head<2>().array() >= lo.array()).all() && (p.head<2>().array() <= hi.array()).all()) {
        over.push_back(p);
      }
    }
    break;
  }
  ASSERT_FALSE(over.empty());
  double top = -1e9;
  for (const auto& p : over) top = std::max(top, p.z());
  std::vector<Eigen::Vector3d> at_top;
  for (const auto& p : over) {
    if (p.z() > top - 1e-3) at_top.push_back(p);
  }
  const Eigen::Vector3d p_top = at_top[at_top.size() / 2];
  auto centre_cell = [&](model::RebarId id) {
    const model::Rebar& b = *base.cage.FindBar(id);
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    const auto c = b.SampledCenterline_Cage().points;
    for (const auto& p : c) m += p;
    return Eigen::Vector3d(X_CellCage * (m / static_cast<double>(c.size())));
  };
  const Eigen::Vector3d c5 = centre_cell(b1), c7 = centre_cell(b2);
  // An upright φ10 bar, 0.2 m long, where B-1's offset plan carries B-2's centroid over the
  // cage at its highest (B-1's point shifted by the twins' offset). (It stood 30 % of the way
  // from B-1 to B-2 at that height, which the offset plan missed once B-1's placing robots
  // stood elsewhere.)
  model::Cage cage = base.cage;
  model::Rebar obstacle;
  std::int64_t max_id = 0;
  for (const model::Rebar& b : cage.bars) max_id = std::max(max_id, b.id.value());
  obstacle.id = model::RebarId{max_id + 1};
  obstacle.mark = "X-1";
  obstacle.group = "X";
  obstacle.shape = model::ShapeKind::kStraight;
  obstacle.diameter_m = 0.010;
  obstacle.centerline_Rebar.vertices = {Eigen::Vector3d(-0.1, 0, 0), Eigen::Vector3d(0.1, 0, 0)};
  obstacle.centerline_Rebar.bend_radius_m = {0.0, 0.0};
  const Eigen::Vector3d p_Cell = p_top + (c7 - c5);
  obstacle.X_CageRebar = X_CellCage.inverse() * geometry::RigidTransform(geometry::RotY(-M_PI / 2), p_Cell);
  cage.bars.push_back(obstacle);
  auto& order = cage.supplementary->installation_order;
  order.insert(std::find(order.begin(), order.end(), b1) + 1, obstacle.id);
  const PlanningScene scene = MakePlanningScene(DefaultCell(), cage);

  params.only_bars = std::vector<model::RebarId>{b1, b2};
  const CagePlan p = PlanCage(scene, params);
  ASSERT_EQ(p.bars.size(), 2u);
  ASSERT_TRUE(p.bars[0].planned()) << p.bars[0].FailureReason();
  const BarResult& b7 = p.bars[1];
  EXPECT_EQ(b7.label, "B-2");
  EXPECT_TRUE(b7.reuse_tried);
  EXPECT_FALSE(b7.reused_from.has_value()) << b7.reuse_note;
  EXPECT_GE(b7.attempts, 1);  // planned on its own ...
  EXPECT_TRUE(b7.planned()) << b7.FailureReason();  // ... and, in its own scene, it plans
  EXPECT_NE(b7.reuse_note.find("collision"), std::string::npos) << b7.reuse_note;
  EXPECT_NE(b7.reuse_note.find("X-1"), std::string::npos) << b7.reuse_note;
  EXPECT_EQ(p.report.bars_reused, 0);
  EXPECT_EQ(p.report.reuse_tried, 1);
}

}  // namespace
}  // namespace rebarcell::planning
