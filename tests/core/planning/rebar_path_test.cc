// The rebar path of seed §5.1 on hand-made scenes of straight bars (capsules): the potential
// field pushes a bar out of a crossing and stops where the potential vanishes; a blocked lift
// falls back to threading along the bar's axis; a bar blocked both ways is reported with the
// neighbour that blocks it.
#include "core/planning/rebar_path.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

namespace rebarcell::planning {
namespace {

using geometry::RigidTransform;

struct Capsule {
  Eigen::Vector3d a, b;
  double r;
  int id;
};

// Closest points of segments p0-p1 and q0-q1 (Ericson §5.1.9).
void Closest(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
             const Eigen::Vector3d& q1, Eigen::Vector3d& c1, Eigen::Vector3d& c2) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.dot(d1), e = d2.dot(d2), f = d2.dot(r);
  double s = 0, t = 0;
  const double c = d1.dot(r), b = d1.dot(d2), den = a * e - b * b;
  s = den > 1e-15 ? std::clamp((b * f - c * e) / den, 0.0, 1.0) : 0.0;
  t = (b * s + f) / e;
  if (t < 0) {
    t = 0;
    s = std::clamp(-c / a, 0.0, 1.0);
  } else if (t > 1) {
    t = 1;
    s = std::clamp((b - c) / a, 0.0, 1.0);
  }
  c1 = p0 + d1 * s;
  c2 = q0 + d2 * t;
}

// The bar: a 1 m straight bar along its own x axis, radius 5 mm.
constexpr double kR = 0.005;

struct Scene {
  std::vector<Capsule> others;
  RebarPathScene Make() const {
    RebarPathScene s;
    s.neighbours = [this](const RigidTransform& X, double cutoff) {
      std::vector<NeighbourDistance> out;
      const Eigen::Vector3d a = X * Eigen::Vector3d(0, 0, 0), b = X * Eigen::Vector3d(1, 0, 0);
      for (const Capsule& o : others) {
        Eigen::Vector3d c1, c2;
        Closest(a, b, o.a, o.b, c1, c2);
        const double d = (c1 - c2).norm() - kR - o.r;
        if (d > cutoff) continue;
        NeighbourDistance n;
        n.bar = model::RebarId(o.id);
        n.distance_m = d;
        n.direction = (c1 - c2).normalized();
        out.push_back(n);
      }
      return out;
    };
    s.collides = [this](const RigidTransform& X) -> std::optional<NeighbourDistance> {
      const Eigen::Vector3d a = X * Eigen::Vector3d(0, 0, 0), b = X * Eigen::Vector3d(1, 0, 0);
      for (const Capsule& o : others) {
        Eigen::Vector3d c1, c2;
        Closest(a, b, o.a, o.b, c1, c2);
        const double d = (c1 - c2).norm() - kR - o.r;
        if (d <= 0) {
          NeighbourDistance n;
          n.bar = model::RebarId(o.id);
          n.distance_m = d;
          return n;
        }
      }
      return std::nullopt;
    };
    return s;
  }
};

RebarPathTask Task() {
  RebarPathTask t;
  t.X_CellBar_placed = RigidTransform(Eigen::Vector3d(1.0, 1.0, 0.5));
  t.X_CellBar_fixture = RigidTransform(Eigen::Vector3d(1.0, 3.0, 0.9));
  for (int i = 0; i <= 100; ++i) t.points_Bar.push_back(Eigen::Vector3d(0.01 * i, 0, 0));
  t.radius_m = kR;
  t.cage_top_z_m = 0.6;
  t.cage_center_xy_m = Eigen::Vector2d(1.5, 1.5);
  t.thread_axis_Bar = Eigen::Vector3d::UnitX();
  return t;
}

double MinDistance(const RebarPathScene& s, const RigidTransform& X) {
  double m = 1e9;
  for (const auto& n : s.neighbours(X, 1.0)) m = std::min(m, n.distance_m);
  return m;
}

TEST(RebarPathTest, PotentialMatchesSeedEquation) {
  const RebarPathParams p;
  EXPECT_DOUBLE_EQ(PotentialOffset(0.005, p), 0.002 * 0.005 * (1 / 0.005 - 1 / 0.1));
  EXPECT_DOUBLE_EQ(PotentialOffset(0.010, p), 0.002 * 0.010 * (1 / 0.010 - 1 / 0.1));
  EXPECT_EQ(PotentialOffset(0.0101, p), 0.0);
  EXPECT_DOUBLE_EQ(PotentialOffset(-0.001, p), 0.002);
  // Clamp to [1 mm, 2.5 mm].
  EXPECT_NEAR(ClampStep(Eigen::Vector3d(0, 0, 0.0001), p).norm(), 0.001, 1e-15);
  EXPECT_NEAR(ClampStep(Eigen::Vector3d(0.01, 0, 0), p).norm(), 0.0025, 1e-15);
  EXPECT_NEAR(ClampStep(Eigen::Vector3d(0, 0.0019, 0), p).norm(), 0.0019, 1e-15);
  // Neighbours that cancel: straight up by the minimum step.
  EXPECT_EQ(ClampStep(Eigen::Vector3d::Zero(), p), Eigen::Vector3d(0, 0, 0.001));
}

TEST(RebarPathTest, PushesOutOfACrossingAndStopsWherePotentialVanishes) {
  const RebarPathTask t = Task();
  Scene sc;
  // A cross bar 5 mm below (surface gap) and a parallel bar 4 mm beside it in +y.
  sc.others.push_back({Eigen::Vector3d(1.5, 0.5, 0.485), Eigen::Vector3d(1.5, 1.5, 0.485), kR, 7});
  sc.others.push_back({Eigen::Vector3d(1.2, 1.014, 0.5), Eigen::Vector3d(1.8, 1.014, 0.5), kR, 8});
  const RebarPathScene s = sc.Make();
  const RebarPathParams p;
  const RebarPath path = PlanRebarPath(s, t, p, {});
  ASSERT_EQ(path.status, PlanStatus::kSuccess) << path.message;
  int pushes = 0;
  for (std::size_t i = 1; i < path.X_CellBar.size() && path.phase[i] == RebarPhase::kPush; ++i) {
    const double step = path.X_CellBar[i].TranslationDistanceTo(path.X_CellBar[i - 1]);
    EXPECT_GE(step, p.min_step_m - 1e-12);
    EXPECT_LE(step, p.max_step_m + 1e-12);
    ++pushes;
  }
  ASSERT_GT(pushes, 0);
  const RigidTransform& X_end = path.X_CellBar[static_cast<std::size_t>(pushes)];
  const RigidTransform& X_before = path.X_CellBar[static_cast<std::size_t>(pushes) - 1];
  // Stop rule: every neighbour at least 10 mm away after the push, not before.
  EXPECT_GE(MinDistance(s, X_end), p.influence_distance_m);
  EXPECT_LT(MinDistance(s, X_before), p.influence_distance_m);
  // Pushed up (away from the bar below) and towards -y (away from the bar beside it).
  EXPECT_GT(X_end.translation().z(), t.X_CellBar_placed.translation().z());
  EXPECT_LT(X_end.translation().y(), t.X_CellBar_placed.translation().y());
  // Then lifted, carried and lowered into the fixture; every waypoint is collision-free.
  EXPECT_EQ(path.X_CellBar.back().translation(), t.X_CellBar_fixture.translation());
  for (const auto& X : path.X_CellBar) EXPECT_FALSE(s.collides(X).has_value());
  EXPECT_GT(path.extraction_end, pushes);
}

TEST(RebarPathTest, ThreadsAlongItsAxisWhenTheLiftIsBlocked) {
  const RebarPathTask t = Task();
  Scene sc;
  // A "stirrup" top leg 20 mm above the bar, across it at x = 1.3 (bar spans x 1.0 .. 2.0),
  // and side legs that stop sideways motion are not needed: the lift is blocked.
  sc.others.push_back({Eigen::Vector3d(1.3, 0.9, 0.53), Eigen::Vector3d(1.3, 1.1, 0.53), kR, 3});
  const RebarPathScene s = sc.Make();
  const RebarPath path = PlanRebarPath(s, t, RebarPathParams{}, {});
  ASSERT_EQ(path.status, PlanStatus::kSuccess) << path.message;
  const bool threaded = std::count(path.phase.begin(), path.phase.end(), RebarPhase::kThread) > 0;
  EXPECT_TRUE(threaded);
  // The shorter way out is +x (0.3 m of bar lies before the leg at x = 1.3 in -x... the bar
  // must move until no part is under the leg: +x needs > 0.3 m, -x needs > 0.7 m).
  const RigidTransform& X_top = path.X_CellBar[static_cast<std::size_t>(path.extraction_end)];
  EXPECT_GT(X_top.translation().x(), 1.29);
  for (const auto& X : path.X_CellBar) EXPECT_FALSE(s.collides(X).has_value());
}

// A closed link slid off the bar ends is held by grippers that reach along the slide past the
// link (docs/decisions.md, "Stirrups on the jig"): with thread_extra_m the bar is threaded at
// least that much further than where it alone could first be lifted, in whole thread steps.
TEST(RebarPathTest, ThreadsOnByTheGrippersReachBeforeTheLift) {
  Scene sc;
  sc.others.push_back({Eigen::Vector3d(1.3, 0.9, 0.53), Eigen::Vector3d(1.3, 1.1, 0.53), kR, 3});
  const RebarPathScene s = sc.Make();
  const RebarPathParams p;
  auto thread_length = [&](const RebarPath& path) {
    std::size_t k = 0;
    while (k + 1 < path.phase.size() && path.phase[k + 1] != RebarPhase::kLift) ++k;
    return path.X_CellBar[k].TranslationDistanceTo(path.X_CellBar[0]);
  };
  RebarPathTask t = Task();
  const RebarPath bare = PlanRebarPath(s, t, p, {});
  ASSERT_EQ(bare.status, PlanStatus::kSuccess) << bare.message;
  t.thread_extra_m = 0.04;
  const RebarPath held = PlanRebarPath(s, t, p, {});
  ASSERT_EQ(held.status, PlanStatus::kSuccess) << held.message;
  EXPECT_NEAR(thread_length(held), thread_length(bare) + p.thread_step_m, 1e-9);
  // The same direction (+x), and every waypoint still collision-free.
  EXPECT_GT(held.X_CellBar[static_cast<std::size_t>(held.extraction_end)].translation().x(),
            bare.X_CellBar[static_cast<std::size_t>(bare.extraction_end)].translation().x());
  for (const auto& X : held.X_CellBar) EXPECT_FALSE(s.collides(X).has_value());
}

TEST(RebarPathTest, ReportsTheBlockingNeighbour) {
  RebarPathTask t = Task();
  t.thread_axis_Bar = Eigen::Vector3d::Zero();  // e.g. a U-bar: no axis to thread along
  Scene sc;
  sc.others.push_back({Eigen::Vector3d(1.3, 0.9, 0.53), Eigen::Vector3d(1.3, 1.1, 0.53), kR, 42});
  const RebarPath path = PlanRebarPath(sc.Make(), t, RebarPathParams{}, {});
  ASSERT_EQ(path.status, PlanStatus::kExtractionBlocked);
  ASSERT_TRUE(path.blocking.has_value());
  ASSERT_TRUE(path.blocking->bar.has_value());
  EXPECT_EQ(path.blocking->bar->value(), 42);
  EXPECT_NE(path.message.find("#42"), std::string::npos) << path.message;

  // Threading allowed but blocked at both ends by closed ends (walls across the axis).
  t.thread_axis_Bar = Eigen::Vector3d::UnitX();
  sc.others.push_back({Eigen::Vector3d(0.97, 0.9, 0.5), Eigen::Vector3d(0.97, 1.1, 0.5), kR, 43});
  sc.others.push_back({Eigen::Vector3d(2.03, 0.9, 0.5), Eigen::Vector3d(2.03, 1.1, 0.5), kR, 44});
  const RebarPath blocked = PlanRebarPath(sc.Make(), t, RebarPathParams{}, {});
  ASSERT_EQ(blocked.status, PlanStatus::kExtractionBlocked);
  EXPECT_NE(blocked.message.find("#43"), std::string::npos) << blocked.message;
  EXPECT_NE(blocked.message.find("#44"), std::string::npos) << blocked.message;
}

TEST(RebarPathTest, FixturePoseLaysTheBarAlongTheFixtureWithGripsDown) {
  // A bar placed along the cell's y axis, grips pointing down (grip z = bar-frame -z rotated).
  const RigidTransform X_placed(geometry::RotZ(M_PI / 2), Eigen::Vector3d(2, 1, 0.5));
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i <= 100; ++i) pts.push_back(Eigen::Vector3d(0.017 * i, 0, 0));
  const RigidTransform X_fix(Eigen::Vector3d(2.8, 3.05, 0.95));
  const RigidTransform X = FixturePose(X_fix, X_placed, pts, {Eigen::Vector3d(0, 0, -1)});
  // The bar's axis along the fixture x, centred on it, grips pointing down.
  EXPECT_NEAR(std::abs((X.rotation() * Eigen::Vector3d::UnitX()).x()), 1.0, 1e-12);
  EXPECT_NEAR((X.rotation() * Eigen::Vector3d(0, 0, -1)).z(), -1.0, 1e-12);
  const Eigen::Vector3d mid = X * Eigen::Vector3d(0.85, 0, 0);
  EXPECT_NEAR(mid.x(), 2.8, 1e-12);
  EXPECT_NEAR(mid.y(), 3.05, 1e-12);
  EXPECT_NEAR(mid.z(), 0.95, 1e-12);
}

// A bar held between two parallel bars 6 mm above and below it (a U-leg lapping one bar under a
// crossing layer): the two pushes cancel, the bar is pushed 1 mm up and back down for ever and
// never gets 10 mm from both. The stall rule ends the push where the smallest distance was
// largest (here the start), instead of adding 200 waypoints of dithering that the transport
// search must carry the bar through; the bar is then threaded out along its axis.
TEST(RebarPathTest, PushBetweenTwoBarsStopsWhenItStalls) {
  Scene sc;
  sc.others.push_back({Eigen::Vector3d(0.8, 1.0, 0.516), Eigen::Vector3d(2.2, 1.0, 0.516), kR, 51});
  sc.others.push_back({Eigen::Vector3d(0.8, 1.0, 0.484), Eigen::Vector3d(2.2, 1.0, 0.484), kR, 52});
  const RebarPathTask t = Task();
  auto pushes = [](const RebarPath& p) {
    return std::count(p.phase.begin(), p.phase.end(), RebarPhase::kPush);
  };
  RebarPathParams params;
  ASSERT_GT(params.push_stall_steps, 0);
  const RebarPath path = PlanRebarPath(sc.Make(), t, params, {});
  ASSERT_EQ(path.status, PlanStatus::kSuccess) << path.message;
  EXPECT_EQ(pushes(path), 1) << "only the placed pose: no push step made the bar freer";
  EXPECT_TRUE(path.X_CellBar[1].translation().isApprox(t.X_CellBar_placed.translation(), 0.011))
      << "the thread starts next to where the bar lies";
  EXPECT_NE(std::find(path.phase.begin(), path.phase.end(), RebarPhase::kThread), path.phase.end());
  // Without the stall rule the same scene spends the whole push budget dithering.
  params.push_stall_steps = 0;
  const RebarPath dither = PlanRebarPath(sc.Make(), t, params, {});
  EXPECT_GT(pushes(dither), params.max_push_steps / 2);
}

// Centreline points of a U in its bar frame's yz plane: the web along z (0.41 m), both legs
// 0.3 m along +y.
std::vector<Eigen::Vector3d> UBarPoints() {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i <= 30; ++i) pts.push_back(Eigen::Vector3d(0, 0.01 * i, 0));    // bottom leg
  for (int i = 0; i <= 41; ++i) pts.push_back(Eigen::Vector3d(0, 0, 0.01 * i));    // web
  for (int i = 0; i <= 30; ++i) pts.push_back(Eigen::Vector3d(0, 0.01 * i, 0.41)); // top leg
  return pts;
}

// A U-bar standing in the cell's yz plane (web vertical, legs along +y), gripped on its web
// from outside, robot 1 on the upper grip. The fixture lays the web along x; of the candidates
// that point the grips down, only those keeping robot 1's grip left of robot 3's are usable
// (the robots cannot pass each other on the rails). Swapping which grip robot 1 holds swaps
// the pose.
TEST(RebarPathTest, FixturePoseKeepsRobot1sGripLeftOfRobot3s) {
  const std::vector<Eigen::Vector3d> pts = UBarPoints();
  const RigidTransform X_placed(Eigen::Vector3d(2.1, 1.0, 0.5));
  const RigidTransform X_fix(Eigen::Vector3d(2.8, 3.05, 0.95));
  const std::vector<Eigen::Vector3d> grip_z = {Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitY()};
  const Eigen::Vector3d upper(0, 0, 0.35), lower(0, 0, 0.06);
  for (const bool robot1_upper : {true, false}) {
    const std::vector<Eigen::Vector3d> grips =
        robot1_upper ? std::vector<Eigen::Vector3d>{upper, lower} : std::vector<Eigen::Vector3d>{lower, upper};
    const RigidTransform X = FixturePose(X_fix, X_placed, pts, grip_z, grips);
    EXPECT_LT((X * grips[0]).x(), (X * grips[1]).x()) << "robot 1 upper: " << robot1_upper;
    EXPECT_NEAR((X.rotation() * Eigen::Vector3d::UnitY()).z(), -1.0, 1e-9) << "grips down";
    EXPECT_NEAR(std::abs((X.rotation() * Eigen::Vector3d::UnitZ()).x()), 1.0, 1e-9) << "web along x";
  }
}

// The same U with grips_low_first (what the planner asks for U-bars): instead of hanging legs
// down with the grips 0.3 m above the fixture (above the shoulders of the hanging arms), the U
// lies flat on the fixture, gripped from the side at the fixture's height, robot 1 still left.
TEST(RebarPathTest, FixturePoseLaysAUFlatWhenTheGripsComeFirst) {
  const std::vector<Eigen::Vector3d> pts = UBarPoints();
  const RigidTransform X_placed(Eigen::Vector3d(2.1, 1.0, 0.5));
  const RigidTransform X_fix(Eigen::Vector3d(2.8, 3.05, 0.95));
  const std::vector<Eigen::Vector3d> grip_z = {Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitY()};
  const std::vector<Eigen::Vector3d> grips = {Eigen::Vector3d(0, 0, 0.35), Eigen::Vector3d(0, 0, 0.06)};
  const RigidTransform hanging = FixturePose(X_fix, X_placed, pts, grip_z, grips);
  EXPECT_GT((hanging * grips[0]).z(), 0.95 + 0.25) << "legs down: the web 0.3 m up";
  const RigidTransform flat = FixturePose(X_fix, X_placed, pts, grip_z, grips, /*grips_low_first=*/true);
  for (const auto& g : grips) EXPECT_NEAR((flat * g).z(), 0.95, 1e-9);
  EXPECT_NEAR((flat.rotation() * Eigen::Vector3d::UnitX()).z(), 1.0, 1e-9) << "plane horizontal";
  EXPECT_LT((flat * grips[0]).x(), (flat * grips[1]).x());
}

// The same U hung by its web (the guided transport's second try for U-bars): the web along x at
// the fixture's height, the legs straight down, gripped from above like a straight bar (the
// tool axis, +y in the cage, turns to -z), robot 1 still left.
TEST(RebarPathTest, HangingFixturePoseHangsAUByItsWebLegsDown) {
  const std::vector<Eigen::Vector3d> pts = UBarPoints();
  const RigidTransform X_placed(Eigen::Vector3d(2.1, 1.0, 0.5));
  const RigidTransform X_fix(Eigen::Vector3d(2.8, 3.05, 0.95));
  for (const bool robot1_upper : {true, false}) {
    const Eigen::Vector3d upper(0, 0, 0.35), lower(0, 0, 0.06);
    const std::vector<Eigen::Vector3d> grips =
        robot1_upper ? std::vector<Eigen::Vector3d>{upper, lower} : std::vector<Eigen::Vector3d>{lower, upper};
    const RigidTransform X = HangingFixturePose(X_fix, X_placed, pts, grips);
    double lo = 1e9, hi = -1e9, x_lo = 1e9, x_hi = -1e9;
    for (const auto& p : pts) {
      const Eigen::Vector3d q = X * p;
      lo = std::min(lo, q.z());
      hi = std::max(hi, q.z());
      x_lo = std::min(x_lo, q.x());
      x_hi = std::max(x_hi, q.x());
      EXPECT_NEAR(q.y(), 3.05, 1e-9) << "the U's plane is vertical, through the fixture line";
    }
    EXPECT_NEAR(hi, 0.95, 1e-9) << "the web at the fixture's height";
    EXPECT_NEAR(lo, 0.95 - 0.3, 1e-9) << "the legs (0.3 m) hang below it";
    EXPECT_NEAR(0.5 * (x_lo + x_hi), 2.8, 1e-9);
    for (const auto& g : grips) EXPECT_NEAR((X * g).z(), 0.95, 1e-9);
    EXPECT_NEAR((X.rotation() * Eigen::Vector3d::UnitY()).z(), -1.0, 1e-9) << "tool axis down";
    EXPECT_LT((X * grips[0]).x(), (X * grips[1]).x()) << "robot 1 upper: " << robot1_upper;
  }
}

}  // namespace
}  // namespace rebarcell::planning
