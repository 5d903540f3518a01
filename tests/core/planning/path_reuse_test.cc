// Path reuse: translated twins found from the geometry, offset plans of a source bar kept only
// when the verifier accepts them in the twin's own scene, the result independent of the thread
// count. The stirrups of rc1 (D-5, D-7, ...) are twins that plan with the planner as it is.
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
  const model::Cage& rc1 = ReferenceScene("rc1").cage;
  const model::RebarId d5 = IdOf(rc1, "D-5"), d7 = IdOf(rc1, "D-7");
  const std::optional<TwinOffset> off = FindTwinOffset(rc1, d5, d7);
  ASSERT_TRUE(off.has_value());
  const Eigen::Vector3d t = rc1.FindBar(d7)->X_CageRebar.translation() - rc1.FindBar(d5)->X_CageRebar.translation();
  EXPECT_LT((off->t_Cage - t).norm(), 1e-12);
  EXPECT_GT(off->t_Cage.norm(), 0.1);
  EXPECT_FALSE(FindTwinOffset(rc1, d5, d5).has_value());  // a bar is not its own twin

  // A different diameter, a turned bar, a moved grip: no longer twins.
  model::Cage c = rc1;
  for (model::Rebar& b : c.bars) {
    if (b.id == d7) b.diameter_m += 0.002;
  }
  EXPECT_FALSE(FindTwinOffset(c, d5, d7).has_value());
  c = rc1;
  for (model::Rebar& b : c.bars) {
    if (b.id == d7) b.X_CageRebar = b.X_CageRebar * geometry::RigidTransform(geometry::RotZ(0.01), Eigen::Vector3d::Zero());
  }
  EXPECT_FALSE(FindTwinOffset(c, d5, d7).has_value());
  c = rc1;
  for (model::GripPoint& g : c.supplementary->grips) {
    if (g.bar == d7 && g.robot == 0) {
      g.X_RebarGrip.set_translation(g.X_RebarGrip.translation() + Eigen::Vector3d(0.01, 0, 0));
    }
  }
  EXPECT_FALSE(FindTwinOffset(c, d5, d7).has_value());

  // rc6: bottom-mat B bars tie to alternate A bars, so every other one is a twin; the ties map
  // one to one, translated like the bar.
  const model::Cage& rc6 = ReferenceScene("rc6").cage;
  const auto b4 = FindTwinOffset(rc6, IdOf(rc6, "B-2"), IdOf(rc6, "B-4"));
  ASSERT_TRUE(b4.has_value());
  EXPECT_FALSE(b4->ties.empty());
  EXPECT_FALSE(FindTwinOffset(rc6, IdOf(rc6, "B-2"), IdOf(rc6, "B-3")).has_value());
  for (const auto& [a, b] : b4->ties) {
    const model::TiePoint *ta = nullptr, *tb = nullptr;
    for (const model::TiePoint& tp : rc6.supplementary->ties) {
      if (tp.id == a) ta = &tp;
      if (tp.id == b) tb = &tp;
    }
    ASSERT_TRUE(ta && tb);
    EXPECT_LT((tb->X_CageTie.translation() - ta->X_CageTie.translation() - b4->t_Cage).norm(), 1e-6);
  }

  // Classes: each bar's representative is the first of its twins in the order.
  const auto& order = rc1.supplementary->installation_order;
  const std::vector<std::size_t> rep = TwinRepresentatives(rc1, order);
  ASSERT_EQ(rep.size(), order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    EXPECT_LE(rep[i], i);
    EXPECT_EQ(rep[rep[i]], rep[i]);
    if (rep[i] != i) {
      EXPECT_TRUE(FindTwinOffset(rc1, order[rep[i]], order[i]).has_value());
    }
  }
  const std::size_t i5 = static_cast<std::size_t>(std::find(order.begin(), order.end(), d5) - order.begin());
  const std::size_t i7 = static_cast<std::size_t>(std::find(order.begin(), order.end(), d7) - order.begin());
  EXPECT_EQ(rep[i5], rep[i7]);
}

// D-7 reuses D-5's plan offset by 0.28 m: the offset plan passes the verifier (re-run here on its
// own), ends the bar at D-7's place and differs from a plan made from scratch only in how it was
// made; the same plan comes out on one and on two threads.
TEST(PathReuseTest, AReusedPlanVerifiesAndDoesNotDependOnTheThreadCount) {
  const PlanningScene& scene = ReferenceScene("rc1");
  CagePlanParams params;
  params.attempts_per_bar = 1;
  params.only_bars = std::vector<model::RebarId>{IdOf(scene.cage, "D-5"), IdOf(scene.cage, "D-7"),
                                                 IdOf(scene.cage, "D-9")};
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
  const BarResult& d5 = Bar(one, "D-5");
  const BarResult& d7 = Bar(one, "D-7");
  ASSERT_TRUE(d5.planned()) << d5.FailureReason();
  EXPECT_FALSE(d5.reused_from.has_value());
  ASSERT_TRUE(d7.planned()) << d7.FailureReason() << " / " << d7.reuse_note;
  ASSERT_TRUE(d7.reused_from.has_value()) << d7.reuse_note;
  EXPECT_EQ(*d7.reused_from, d5.bar);
  EXPECT_EQ(d7.attempts, 0);
  EXPECT_TRUE(d7.reuse_tried);
  EXPECT_EQ(d7.plan.bar, d7.bar);
  EXPECT_NE(d7.plan.message.find("reused"), std::string::npos) << d7.plan.message;
  ASSERT_TRUE(d7.timed.has_value());
  EXPECT_GT(d7.timed->cycle_time_s, 0.0);
  // The independent verifier, once more, on the reused plan in D-7's scene.
  collision::QueryContext ctx(*scene.world);
  const Verdict v = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, d7.plan);
  EXPECT_TRUE(v.ok) << DescribeVerdict(v);
  // ... and the same offset plan checked as if it were D-5's is wrong (it ends at D-7's place).
  BarPlan as_d5 = d7.plan;
  as_d5.bar = d5.bar;
  const Verdict wrong = VerifyBarPlan(*scene.cell, *scene.world, ctx, scene.cage, as_d5);
  EXPECT_FALSE(wrong.ok);
  // Its arm joints are D-5's at the place: only the gantries moved.
  const Segment* place5 = nullptr;
  const Segment* place7 = nullptr;
  for (const Segment& s : d5.plan.segments) {
    if (s.kind == SegmentKind::kPlace && place5 == nullptr) place5 = &s;
  }
  for (const Segment& s : d7.plan.segments) {
    if (s.kind == SegmentKind::kPlace && place7 == nullptr) place7 = &s;
  }
  ASSERT_TRUE(place5 && place7);
  ASSERT_EQ(place5->waypoints.size(), place7->waypoints.size());
  const Eigen::Vector3d t = scene.world->X_CellCage().rotation() *
                            FindTwinOffset(scene.cage, d5.bar, d7.bar)->t_Cage;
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

  // Without reuse, D-7 is planned on its own.
  params.reuse = false;
  params.only_bars = std::vector<model::RebarId>{IdOf(scene.cage, "D-7")};
  const CagePlan alone = PlanCage(scene, params);
  ASSERT_EQ(alone.bars.size(), 1u);
  EXPECT_FALSE(alone.bars[0].reused_from.has_value());
  EXPECT_FALSE(alone.bars[0].reuse_tried);
  EXPECT_EQ(alone.report.bars_reused, 0);
}

// An obstacle bar installed after D-5 and before D-7, across the way D-5's offset plan carries
// D-7 (at the height D-5 was carried, between the two): the offset plan collides, so D-7 is not
// reused but planned on its own (its own scene has the obstacle, so it is carried above it).
TEST(PathReuseTest, ATwinWhoseOffsetPlanWouldCollideIsPlannedInstead) {
  const PlanningScene& base = ReferenceScene("rc1");
  const model::RebarId d5 = IdOf(base.cage, "D-5"), d7 = IdOf(base.cage, "D-7");
  CagePlanParams params;
  params.attempts_per_bar = 1;
  params.threads = 2;
  params.only_bars = std::vector<model::RebarId>{d5};
  const CagePlan first = PlanCage(base, params);
  ASSERT_EQ(first.bars.size(), 1u);
  ASSERT_TRUE(first.bars[0].planned()) << first.bars[0].FailureReason();
  // Where D-5's plan carries its bar over the cage (the last transport waypoint with the bar's
  // centroid at its highest): the lowest point of the bar there.
  const model::Rebar& bar5 = *base.cage.FindBar(d5);
  const std::vector<Eigen::Vector3d> pts = bar5.SampledCenterline_Rebar().points;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : pts) centroid += p;
  centroid /= static_cast<double>(pts.size());
  double z_low = -1e9, top = -1e9;
  for (const Segment& s : first.bars[0].plan.segments) {
    if (s.kind != SegmentKind::kTransport) continue;
    for (const Waypoint& w : s.waypoints) top = std::max(top, (w.X_CellBar * centroid).z());
    for (const Waypoint& w : s.waypoints) {
      if ((w.X_CellBar * centroid).z() < top - 0.001) continue;
      z_low = 1e9;
      for (const auto& p : pts) z_low = std::min(z_low, (w.X_CellBar * p).z());
    }
    break;
  }
  ASSERT_GT(z_low, -1e8);
  const geometry::RigidTransform& X_CellCage = base.world->X_CellCage();
  auto centre_cell = [&](model::RebarId id) {
    const model::Rebar& b = *base.cage.FindBar(id);
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    const auto c = b.SampledCenterline_Cage().points;
    for (const auto& p : c) m += p;
    return Eigen::Vector3d(X_CellCage * (m / static_cast<double>(c.size())));
  };
  const Eigen::Vector3d c5 = centre_cell(d5), c7 = centre_cell(d7);
  // A horizontal φ10 bar across the stirrups' sweep, 30 % of the way from D-5 to D-7, 3 cm above
  // the carried bar's lowest point, longer than the stirrup is wide.
  model::Cage cage = base.cage;
  model::Rebar obstacle;
  std::int64_t max_id = 0;
  for (const model::Rebar& b : cage.bars) max_id = std::max(max_id, b.id.value());
  obstacle.id = model::RebarId{max_id + 1};
  obstacle.mark = "X-1";
  obstacle.group = "X";
  obstacle.shape = model::ShapeKind::kStraight;
  obstacle.diameter_m = 0.010;
  obstacle.centerline_Rebar.vertices = {Eigen::Vector3d(-0.2, 0, 0), Eigen::Vector3d(0.2, 0, 0)};
  obstacle.centerline_Rebar.bend_radius_m = {0.0, 0.0};
  Eigen::Vector3d p_Cell = c5 + 0.3 * (c7 - c5);
  p_Cell.z() = z_low + 0.03;
  const Eigen::Vector3d across = Eigen::Vector3d::UnitZ().cross(c7 - c5).normalized();
  obstacle.X_CageRebar = X_CellCage.inverse() *
                         geometry::RigidTransform(geometry::RotZ(std::atan2(across.y(), across.x())), p_Cell);
  cage.bars.push_back(obstacle);
  auto& order = cage.supplementary->installation_order;
  order.insert(std::find(order.begin(), order.end(), d5) + 1, obstacle.id);
  const PlanningScene scene = MakePlanningScene(DefaultCell(), cage);

  params.only_bars = std::vector<model::RebarId>{d5, d7};
  const CagePlan p = PlanCage(scene, params);
  ASSERT_EQ(p.bars.size(), 2u);
  ASSERT_TRUE(p.bars[0].planned()) << p.bars[0].FailureReason();
  const BarResult& b7 = p.bars[1];
  EXPECT_EQ(b7.label, "D-7");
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
