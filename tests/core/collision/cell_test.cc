// The default cell (cells/default.json) with the rc6 cage: the adapter's geometry, the travel
// bound, and exact agreement of both checkers on 10 000 seeded random states.

#include <cmath>
#include <limits>
#include <optional>
#include <cstdio>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/collision/cell_geometry.h"
#include "core/collision/collision_queries.h"
#include "core/collision/narrowphase.h"
#include "core/formats/cell_json.h"
#include "core/geometry/random_generator.h"
#include "tests/core/collision/hand_cell.h"
#include "core/collision/world_data.h"
#include "core/geometry/segment_distance.h"
#include "core/model/reference_cages.h"

namespace rebarcell::collision {
namespace {

using kinematics::CellQ;
using kinematics::Frame;

const kinematics::CellModel& DefaultCell() {
  static const kinematics::CellModel cell =
      formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json");
  return cell;
}

const model::Cage& Rc6() {
  static const model::Cage cage = model::GenerateReferenceCage("rc6");
  return cage;
}

// A random state within the joint limits, with the gantry x order kept.
CellQ RandomState(const kinematics::CellModel& cell, geometry::RandomGenerator& rng) {
  CellQ q;
  for (int i = 0; i < kinematics::kCellDof; ++i) {
    const auto& l = cell.joint_limits()[i];
    q[i] = rng.Uniform(l.lower, l.upper);
  }
  // Gantry x: three values in order, at least the separation apart.
  const double sep = cell.description().min_gantry_x_separation_m;
  const auto& lx = cell.joint_limits()[0];
  const double span = (lx.upper - lx.lower) - 2 * sep;
  double x[3] = {rng.Uniform(0, span), rng.Uniform(0, span), rng.Uniform(0, span)};
  std::sort(x, x + 3);
  for (int r = 0; r < 3; ++r) q[kinematics::CellJointIndex(r, 0)] = lx.lower + x[r] + r * sep;
  return q;
}

TEST(CellTest, GeometryOfTheDefaultCell) {
  const CollisionWorld w = BuildCollisionWorld(DefaultCell(), Rc6());
  EXPECT_EQ(w.num_frames(), 33);
  EXPECT_EQ(w.num_bars(), 224);
  std::set<std::string> names;
  int jaws = 0;
  for (int b = 0; b < w.num_bodies(); ++b) {
    names.insert(w.body_name(b));
    jaws += w.body_kind(b) == BodyKind::kGripperJaw ? 1 : 0;
  }
  EXPECT_EQ(jaws, 4);  // two fingers on each placing robot
  for (const char* n : {"robot 1 base", "robot 2 link_3", "robot 3 link_5", "robot 2 tying_tool_body",
                        "robot 1 finger_left", "robot 3 ram", "robot 2 bridge", "table"}) {
    EXPECT_TRUE(names.count(n)) << n;
  }
  // Every bar of rc6 has at least one crossing partner.
  for (int b = 0; b < w.num_bars(); ++b) EXPECT_FALSE(w.crossing_partners(b).empty()) << w.bar_label(b);
}

TEST(CellTest, HomeIsValidWithTheWholeCage) {
  const CollisionWorld w = BuildCollisionWorld(DefaultCell(), Rc6());
  for (const CheckerKind kind : {CheckerKind::kBroadphase, CheckerKind::kBruteForce}) {
    QueryContext ctx(w, kind);
    const CollisionReport r = CheckState(w, ctx, DefaultCell().home(), StateQuery{w.AllBars(), {}, {}},
                                         ReportMode::kAllCollisions);
    EXPECT_TRUE(r.valid) << r.Describe();
  }
}

// The travel bound holds: sampled along random segments, no body point (capsule ends, box
// corners, TCP, a payload point) travels farther than PointTravelBound says.
TEST(CellTest, TravelBoundBoundsEveryBodyPoint) {
  const kinematics::CellModel& cell = DefaultCell();
  const auto kin = MakeCellKinematics(cell);
  const CellCollisionGeometry g = CellCollisionGeometryFrom(cell);
  geometry::RandomGenerator rng(77);
  for (int trial = 0; trial < 200; ++trial) {
    const CellQ a = RandomState(cell, rng);
    CellQ b = a;
    for (int i = 0; i < kinematics::kCellDof; ++i) b[i] += rng.Uniform(-0.2, 0.2);
    const Eigen::Vector3d payload_TcpP(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    const std::vector<double> payload = {payload_TcpP.norm(), 0.0, 0.0};
    const double bound = kin->PointTravelBound(a, b, payload);
    std::vector<geometry::RigidTransform> X0, X1;
    kin->ComputeFramePoses(a, &X0);
    std::vector<double> travelled(g.bodies.size() * 2 + 1, 0.0);
    auto points = [&](const std::vector<geometry::RigidTransform>& X) {
      std::vector<Eigen::Vector3d> p;
      for (const BodySpec& body : g.bodies) {
        if (body.frame == kCellFrame) continue;
        if (const auto* c = std::get_if<CapsuleShape>(&body.shape)) {
          p.push_back(X[body.frame] * c->p0);
          p.push_back(X[body.frame] * c->p1);
        } else {
          const auto& bx = std::get<BoxShape>(body.shape);
          p.push_back(X[body.frame] * (bx.X_FrameBox * Eigen::Vector3d(bx.size_m / 2)));
          p.push_back(X[body.frame] * (bx.X_FrameBox * Eigen::Vector3d(-bx.size_m / 2)));
        }
      }
      p.push_back(X[CellFrameIndex(0, Frame::kTcp)] * payload_TcpP);
      return p;
    };
    std::vector<Eigen::Vector3d> prev = points(X0);
    std::vector<double> length(prev.size(), 0.0);
    const int n = 400;
    for (int i = 1; i <= n; ++i) {
      const CellQ q = a + (b - a) * (static_cast<double>(i) / n);
      kin->ComputeFramePoses(q, &X1);
      const std::vector<Eigen::Vector3d> cur = points(X1);
      for (std::size_t k = 0; k < cur.size(); ++k) length[k] += (cur[k] - prev[k]).norm();
      prev = cur;
    }
    for (std::size_t k = 0; k < length.size(); ++k) {
      ASSERT_LE(length[k], bound + 1e-12) << "trial " << trial << " point " << k;
    }
  }
}

// Run on two threads, each with its own contexts over the one shared world (the world is
// immutable and shareable); state i is drawn from rng.Fork(i), so the states do not depend on
// the split.
TEST(CellTest, CheckersAgreeExactlyOn10000RandomStatesWithRc6) {
  const kinematics::CellModel& cell = DefaultCell();
  const CollisionWorld w = BuildCollisionWorld(cell, Rc6());
  const geometry::RandomGenerator root(20261213);
  struct Tally {
    int invalid = 0;
    int with_held = 0;
    int held_invalid = 0;
    std::string failure;
  };
  auto run = [&](int first, int step, Tally* t) {
    QueryContext fast(w, CheckerKind::kBroadphase);
    QueryContext brute(w, CheckerKind::kBruteForce);
    for (int i = first; i < 10000 && t->failure.empty(); i += step) {
      geometry::RandomGenerator rng = root.Fork(static_cast<std::uint64_t>(i));
      const CellQ q = RandomState(cell, rng);
      StateQuery query{w.AllBars(), {}, {}};
      // A third of the states with bars removed (de-construction), a third with a held bar.
      if (i % 3 == 1) {
        for (int b = 0; b < w.num_bars(); ++b) {
          if (rng.Uniform01() < 0.3) query.present.set(b, false);
        }
      }
      if (i % 3 == 2) {
        const int b = static_cast<int>(rng.UniformInt(0, w.num_bars() - 1));
        if (rng.Uniform01() < 0.5) {
          query.held = HeldBar::InCell(w.bar_id(b), w.X_CellRebar(b), {0, 2});  // in its place
        } else {
          // Carried at robot 1's TCP, its frame origin 5 cm from the TCP.
          query.held = HeldBar::AtTcp(w.bar_id(b), 0, geometry::RigidTransform(Eigen::Vector3d(0.05, 0, 0)), {0});
        }
        ++t->with_held;
      }
      if (i % 5 == 0) query.tie = ActiveTie{w.bar_id(0), w.bar_id(1), 1};
      const CollisionReport a = CheckState(w, fast, q, query, ReportMode::kAllCollisions);
      const CollisionReport b = CheckState(w, brute, q, query, ReportMode::kAllCollisions);
      bool same = a.valid == b.valid && a.collisions.size() == b.collisions.size() &&
                  IsStateValid(w, fast, q, query) == a.valid;
      for (std::size_t k = 0; same && k < a.collisions.size(); ++k) {
        same = a.collisions[k].description == b.collisions[k].description &&
               a.collisions[k].distance_m == b.collisions[k].distance_m;
      }
      if (!same) {
        t->failure = "seed 20261213 fork " + std::to_string(i) + ":\n  broadphase " + a.Describe() +
                     "\n  brute force " + b.Describe();
      }
      t->invalid += a.valid ? 0 : 1;
      t->held_invalid += (query.held && !a.valid) ? 1 : 0;
    }
  };
  Tally t0, t1;
  std::thread th(run, 1, 2, &t1);
  run(0, 2, &t0);
  th.join();
  ASSERT_EQ(t0.failure, "");
  ASSERT_EQ(t1.failure, "");
  const int invalid = t0.invalid + t1.invalid;
  std::printf("rc6 random states: %d of 10000 invalid (%d of %d with a held bar)\n", invalid,
              t0.held_invalid + t1.held_invalid, t0.with_held + t1.with_held);
  EXPECT_GT(invalid, 1000);
  EXPECT_LT(invalid, 9900);
}

// The broadphase context remembers between queries (frame poses of robots that did not move,
// prims of bodies whose frame pose kept its bits, pairs and groups found clean, broadphase
// candidates near each body: docs/decisions.md "Planner speed (2026-12-14)"). Walks of small
// steps in which one robot at a time moves, with the query (bars present, held bar, tie) and
// other kinds of query (clearance, neighbour distances, a bar alone) changing now and then,
// must give at every step exactly the answers of a fresh broadphase context (first collision:
// the same pair as without the memo) and of the brute-force checker (all collisions).
TEST(CellTest, CheckersAgreeExactlyAlongWalksWhereOneRobotMovesAtATime) {
  const kinematics::CellModel& cell = DefaultCell();
  const CollisionWorld w = BuildCollisionWorld(cell, Rc6());
  QueryContext fast(w, CheckerKind::kBroadphase);
  geometry::RandomGenerator rng(20261214);
  int states = 0, invalid = 0, motions_invalid = 0;
  for (int walk = 0; walk < 24; ++walk) {
    // Half the walks start at home (valid), half at a random state (mostly invalid).
    CellQ q = walk % 2 == 0 ? cell.home() : RandomState(cell, rng);
    StateQuery query{w.AllBars(), {}, {}};
    // The bars out in every other stretch of 5 steps: at random walks those the start state
    // touches (so robots that stand still meet them again when they come back), else half.
    BarMask out_mask = w.AllBars();
    if (walk % 2 == 1) {
      QueryContext brute(w, CheckerKind::kBruteForce);
      for (const CollisionPair& c : CheckState(w, brute, q, query, ReportMode::kAllCollisions).collisions) {
        for (const BodyRef& ref : {c.a, c.b}) {
          if (ref.type == BodyRef::Type::kBar) out_mask.set(ref.index, false);
        }
      }
    } else {
      for (int b = 0; b < w.num_bars(); ++b) out_mask.set(b, rng.Uniform01() < 0.5);
    }
    for (int step = 0; step < 60; ++step) {
      const int r = (step / 20 + walk) % 3;  // 20 steps of one robot, then the next
      CellQ q_next = q;
      for (int j = 0; j < kinematics::kDofPerRobot; ++j) {
        // Home is folded (link_1 close to link_3 and link_4): walks from home keep joints 2, 3.
        if (walk % 2 == 0 && (j == 4 || j == 5)) continue;
        q_next[r * kinematics::kDofPerRobot + j] += rng.Uniform(-0.04, 0.04);
      }
      if (step % 10 == 5) query.present = out_mask;
      if (step % 10 == 0) query.present = w.AllBars();
      if (step % 20 == 11) {
        const int b = static_cast<int>(rng.UniformInt(0, w.num_bars() - 1));
        query.held = rng.Uniform01() < 0.5
                         ? std::optional<HeldBar>(HeldBar::InCell(w.bar_id(b), w.X_CellRebar(b), {0, 1}))
                         : std::optional<HeldBar>(HeldBar::AtTcp(
                               w.bar_id(b), 0, geometry::RigidTransform(Eigen::Vector3d(0.05, 0, 0)), {0}));
      }
      if (step % 20 == 17) query.held.reset();
      if (step % 25 == 3) query.tie = ActiveTie{w.bar_id(step % 7), w.bar_id(step % 7 + 1), 2};
      if (step % 25 == 13) query.tie.reset();
      if (step % 9 == 4) (void)StateClearance(w, fast, q_next, query, 0.05);
      if (step % 13 == 6) (void)BarNeighbourDistances(w, fast, w.bar_id(3), w.X_CellRebar(3), query.present, 0.02);
      if (step % 17 == 8) (void)CheckBarPose(w, fast, w.bar_id(5), w.X_CellRebar(5), query.present);
      QueryContext fresh(w, CheckerKind::kBroadphase);
      QueryContext brute(w, CheckerKind::kBruteForce);
      const std::string where = "walk " + std::to_string(walk) + " step " + std::to_string(step);
      const CollisionReport first = CheckState(w, fast, q_next, query, ReportMode::kFirstCollision);
      ASSERT_EQ(first.Describe(), CheckState(w, fresh, q_next, query, ReportMode::kFirstCollision).Describe()) << where;
      const CollisionReport all = CheckState(w, fast, q_next, query, ReportMode::kAllCollisions);
      const CollisionReport all_brute = CheckState(w, brute, q_next, query, ReportMode::kAllCollisions);
      ASSERT_EQ(all.Describe(), all_brute.Describe()) << where;
      ASSERT_EQ(first.valid, all_brute.valid) << where;
      ASSERT_EQ(IsStateValid(w, fast, q_next, query), all_brute.valid) << where;
      invalid += all_brute.valid ? 0 : 1;
      const MotionOptions mo;
      QueryContext fresh_motion(w, CheckerKind::kBroadphase);
      const MotionCheck ma = CheckMotion(w, fast, q, q_next, query, mo);
      const MotionCheck mb = CheckMotion(w, fresh_motion, q, q_next, query, mo);
      ASSERT_EQ(ma.valid, mb.valid) << where;
      ASSERT_EQ(ma.first_invalid_step, mb.first_invalid_step) << where;
      ASSERT_EQ(ma.report.Describe(), mb.report.Describe()) << where;
      motions_invalid += mb.valid ? 0 : 1;
      ++states;
      q = q_next;
    }
  }
  std::printf("walks: %d states, %d invalid, %d invalid motions\n", states, invalid, motions_invalid);
  EXPECT_GT(invalid, 50);
  EXPECT_LT(invalid, states - 50);
}

// The memo marks every pair between two groups (a robot's arm and tool; its gantry) clean at
// once when the groups' union boxes are apart. Walks in which robot 1's gantry closes in on
// robot 2's and backs off again, arms moving, so that the groups go from apart to overlapping
// to colliding and back: the context that keeps its memo answers like a fresh context (first
// collision) and like brute force (every collision) at every state and along every motion.
TEST(CellTest, MemoOfPairsBetweenGroupsAgreesWhileTwoRobotsCloseIn) {
  const kinematics::CellModel& cell = DefaultCell();
  const CollisionWorld w = BuildCollisionWorld(cell, Rc6());
  QueryContext fast(w, CheckerKind::kBroadphase);
  geometry::RandomGenerator rng(20261225);
  const StateQuery query{w.NoBars(), {}, {}};
  int states = 0, robot_pairs = 0, free_states = 0;
  for (int walk = 0; walk < 6; ++walk) {
    CellQ q = cell.home();
    const int x1 = kinematics::CellJointIndex(0, 0), x2 = kinematics::CellJointIndex(1, 0);
    q[x2] = q[x1] + 1.1;
    for (int step = 0; step < 80; ++step) {
      CellQ q_next = q;
      // In for 40 steps (2.5 cm each), out for 40; robot 2's arm and robot 1's arm move too.
      q_next[x1] += step < 40 ? 0.025 : -0.025;
      for (int j = 3; j < kinematics::kDofPerRobot; ++j) {
        q_next[kinematics::CellJointIndex(0, j)] += rng.Uniform(-0.03, 0.03);
        if (walk % 2 == 1) q_next[kinematics::CellJointIndex(1, j)] += rng.Uniform(-0.03, 0.03);
      }
      QueryContext fresh(w, CheckerKind::kBroadphase);
      QueryContext brute(w, CheckerKind::kBruteForce);
      const std::string where = "walk " + std::to_string(walk) + " step " + std::to_string(step);
      const CollisionReport first = CheckState(w, fast, q_next, query, ReportMode::kFirstCollision);
      ASSERT_EQ(first.Describe(), CheckState(w, fresh, q_next, query, ReportMode::kFirstCollision).Describe())
          << where;
      const CollisionReport all = CheckState(w, fast, q_next, query, ReportMode::kAllCollisions);
      const CollisionReport all_brute = CheckState(w, brute, q_next, query, ReportMode::kAllCollisions);
      ASSERT_EQ(all.Describe(), all_brute.Describe()) << where;
      ASSERT_EQ(IsStateValid(w, fast, q_next, query), all_brute.valid) << where;
      for (const CollisionPair& c : all_brute.collisions) {
        if (c.a.type == BodyRef::Type::kCellBody && c.b.type == BodyRef::Type::kCellBody &&
            w.body_robot(c.a.index) >= 0 && w.body_robot(c.b.index) >= 0 &&
            w.body_robot(c.a.index) != w.body_robot(c.b.index)) {
          ++robot_pairs;
        }
      }
      free_states += all_brute.valid ? 1 : 0;
      QueryContext fresh_motion(w, CheckerKind::kBroadphase);
      const MotionCheck ma = CheckMotion(w, fast, q, q_next, query);
      const MotionCheck mb = CheckMotion(w, fresh_motion, q, q_next, query);
      ASSERT_EQ(ma.valid, mb.valid) << where;
      ASSERT_EQ(ma.first_invalid_step, mb.first_invalid_step) << where;
      ASSERT_EQ(ma.report.Describe(), mb.report.Describe()) << where;
      ++states;
      q = q_next;
    }
  }
  std::printf("closing in: %d states, %d free, %d robot-robot pairs in collision\n", states, free_states,
              robot_pairs);
  // Both sides of the shortcut are exercised: free states (groups apart) and robot-robot hits.
  EXPECT_GT(free_states, 50);
  EXPECT_GT(robot_pairs, 20);
}

TEST(CellTest, NeighbourDistancesMatchTheSegmentDistanceOfTheCentrelines) {
  const CollisionWorld w = BuildCollisionWorld(DefaultCell(), Rc6());
  QueryContext fast(w, CheckerKind::kBroadphase);
  QueryContext brute(w, CheckerKind::kBruteForce);
  geometry::RandomGenerator rng(3);
  int compared = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const int b = static_cast<int>(rng.UniformInt(0, w.num_bars() - 1));
    geometry::RigidTransform X = w.X_CellRebar(b);
    X.set_translation(X.translation() + Eigen::Vector3d(rng.Uniform(-0.01, 0.01), rng.Uniform(-0.01, 0.01),
                                                        rng.Uniform(-0.01, 0.01)));
    const auto da = BarNeighbourDistances(w, fast, w.bar_id(b), X, w.AllBars(), 0.05);
    const auto db = BarNeighbourDistances(w, brute, w.bar_id(b), X, w.AllBars(), 0.05);
    ASSERT_EQ(da.size(), db.size());
    for (std::size_t k = 0; k < da.size(); ++k) {
      ASSERT_EQ(da[k].neighbour, db[k].neighbour);
      ASSERT_EQ(da[k].distance_m, db[k].distance_m);
      ASSERT_NEAR(da[k].direction_Cell.norm(), 1.0, 1e-12);
      // The witness points are on the two nominal surfaces, distance_m apart along the direction.
      ASSERT_NEAR((da[k].p_bar_Cell - da[k].p_neighbour_Cell).dot(da[k].direction_Cell), da[k].distance_m, 1e-9);
      // Against the analytic segment-segment distance of core/geometry over the two capsule chains.
      const internal::WorldData& data = w.data();
      const internal::BarData& bar = data.bars[b];
      const internal::BarData& nb = data.bars[da[k].neighbour];
      double ref = std::numeric_limits<double>::infinity();
      for (int i = bar.first_seg; i < bar.first_seg + bar.num_segs; ++i) {
        for (int j = nb.first_seg; j < nb.first_seg + nb.num_segs; ++j) {
          ref = std::min(ref, geometry::SegmentSegmentDistance(X * data.segs[i].p0_Rebar, X * data.segs[i].p1_Rebar,
                                                               data.seg_prims[j].p0, data.seg_prims[j].p1) -
                                  data.segs[i].radius_nominal - data.segs[j].radius_nominal);
        }
      }
      ASSERT_NEAR(da[k].distance_m, ref, 1e-9) << w.bar_label(b) << " vs " << w.bar_label(da[k].neighbour);
      ++compared;
    }
  }
  EXPECT_GT(compared, 200);
}

}  // namespace
}  // namespace rebarcell::collision
