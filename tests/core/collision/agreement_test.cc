// Both checkers agree exactly on random states of a synthetic cell (rotated boxes and capsules
// on frames, a mat of bars with U-bars and supports), and masking bars out gives the same answers
// as a world built without them.

#include <cstdint>
#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "core/collision/collision_queries.h"
#include "tests/core/collision/hand_cell.h"

namespace rebarcell::collision {
namespace {

using testing::Box;
using testing::Capsule;
using testing::StraightBar;
using testing::UBar;

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

Eigen::Matrix3d RandomRotation(std::mt19937_64& rng) {
  Eigen::Quaterniond q(Uniform(rng, -1, 1), Uniform(rng, -1, 1), Uniform(rng, -1, 1), Uniform(rng, -1, 1));
  if (q.norm() < 1e-3) q = Eigen::Quaterniond::Identity();
  return q.normalized().toRotationMatrix();
}

// 3 robots x (4 link capsules, a base box, jaws or a nose) on their own frames; a table, a fixture
// and a tall post; a 12 x 12 mat (phi 10 along x at z = 0, phi 8 along y above with a 5 mm gap),
// 6 U-bars hanging through it, 3 chairs.
struct Synthetic {
  CellCollisionGeometry cell;
  model::Cage cage;
  Synthetic() {
    for (int r = 0; r < 3; ++r) {
      const int base = static_cast<int>(cell.frames.size());
      for (int k = 0; k < 6; ++k) cell.frames.push_back({"frame " + std::to_string(k), r});
      cell.bodies.push_back({"base", BodyKind::kRobotBase, r, base, Box({0, 0, 0}, {0.3, 0.24, 0.23})});
      for (int k = 1; k <= 4; ++k) {
        cell.bodies.push_back({"link_" + std::to_string(k), BodyKind::kRobotLink, r, base + k,
                               Capsule({0, 0, 0}, {0.15 + 0.05 * k, 0, 0}, 0.1 - 0.015 * k)});
      }
      if (r == 1) {
        cell.bodies.push_back({"tool nose", BodyKind::kToolNose, r, base + 5, Capsule({0, 0, 0}, {0, 0, 0.05}, 0.01)});
        cell.bodies.push_back({"tool body", BodyKind::kToolBody, r, base + 5, Capsule({0, 0, -0.2}, {0, 0, -0.05}, 0.04)});
      } else {
        cell.bodies.push_back({"gripper jaws", BodyKind::kGripperJaw, r, base + 5, Box({0, 0, 0}, {0.03, 0.05, 0.04})});
        cell.bodies.push_back({"gripper body", BodyKind::kGripperBody, r, base + 5, Capsule({0, 0, -0.15}, {0, 0, -0.04}, 0.04)});
      }
      for (int k = 0; k < 5; ++k) cell.skipped_frame_pairs.push_back({base + k, base + k + 1});
      cell.skipped_frame_pairs.push_back({base + 2, base + 4});
      cell.tcp_frame.push_back(base + 5);
    }
    cell.bodies.push_back({"table", BodyKind::kTable, -1, kCellFrame, Box({0.55, 0.55, -0.3}, {1.6, 1.6, 0.2})});
    cell.bodies.push_back({"fixture", BodyKind::kFixture, -1, kCellFrame, Box({1.6, 0.5, 0.0}, {0.1, 0.4, 0.1})});
    cell.bodies.push_back({"post", BodyKind::kStructure, -1, kCellFrame, Capsule({-0.3, -0.3, -0.2}, {-0.3, -0.3, 1.0}, 0.05)});
    int id = 1;
    for (int i = 0; i < 12; ++i) {
      cage.bars.push_back(StraightBar(id++, "A-" + std::to_string(i + 1), 0.010, {0, 0.1 * i, 0}, {1.1, 0.1 * i, 0}));
    }
    for (int i = 0; i < 12; ++i) {
      cage.bars.push_back(StraightBar(id++, "B-" + std::to_string(i + 1), 0.008, {0.1 * i, 0, 0.014}, {0.1 * i, 1.1, 0.014}));
    }
    for (int i = 0; i < 6; ++i) {
      // Rotated into the cage frame with X_CageRebar so that held-bar poses are not identity.
      model::Rebar u = UBar(id++, "C-" + std::to_string(i + 1), 0.008, 0.0, 0.3, 0.0, 0.3, 0.0, 0.02);
      u.X_CageRebar = geometry::RigidTransform(geometry::RotZ(0.5 * i), Eigen::Vector3d(0.05 + 0.15 * i, 0.35, -0.14));
      cage.bars.push_back(u);
    }
    for (int i = 0; i < 3; ++i) {
      model::Support s;
      s.name = "chair " + std::to_string(i + 1);
      s.X_CageSupport = geometry::RigidTransform(Eigen::Vector3d(0.25 + 0.3 * i, 0.25, -0.055));
      s.size_m = {0.05, 0.05, 0.1};
      cage.supports.push_back(s);
    }
  }
  CollisionWorld Build(const model::Cage& c) const {
    return CollisionWorld(cell, nullptr, c, geometry::RigidTransform(RotZ(0.1), Eigen::Vector3d(0.02, -0.01, 0)),
                          WorldOptions{});
  }
  static Eigen::Matrix3d RotZ(double a) { return geometry::RotZ(a); }
};

struct RandomState {
  std::vector<geometry::RigidTransform> poses;
  StateQuery query;
};

RandomState MakeRandomState(const CollisionWorld& w, std::mt19937_64& rng) {
  RandomState s;
  for (int f = 0; f < w.num_frames(); ++f) {
    s.poses.emplace_back(RandomRotation(rng),
                         Eigen::Vector3d(Uniform(rng, -0.5, 1.8), Uniform(rng, -0.5, 1.8), Uniform(rng, -0.2, 2.5)));
  }
  s.query.present = w.AllBars();
  for (int b = 0; b < w.num_bars(); ++b) {
    if ((rng() & 7u) == 0) s.query.present.set(b, false);
  }
  const int mode = static_cast<int>(rng() % 4);
  if (mode > 0) {
    const int b = static_cast<int>(rng() % static_cast<std::uint64_t>(w.num_bars()));
    geometry::RigidTransform X = w.X_CellRebar(b);
    // Near its place (mode 1: a few mm; mode 2: anywhere nearby rotated; mode 3: at a TCP).
    if (mode == 1) {
      X.set_translation(X.translation() +
                        Eigen::Vector3d(Uniform(rng, -0.008, 0.008), Uniform(rng, -0.008, 0.008), Uniform(rng, -0.008, 0.008)));
      s.query.held = HeldBar::InCell(w.bar_id(b), X, {0});
    } else if (mode == 2) {
      X = geometry::RigidTransform(RandomRotation(rng), X.translation() + Eigen::Vector3d(Uniform(rng, -0.3, 0.3), Uniform(rng, -0.3, 0.3), Uniform(rng, -0.1, 0.3)));
      s.query.held = HeldBar::InCell(w.bar_id(b), X, {0, 2});
    } else {
      const int r = (rng() & 1u) ? 0 : 2;
      s.query.held = HeldBar::AtTcp(w.bar_id(b), r, geometry::RigidTransform(RandomRotation(rng), Eigen::Vector3d(0, 0, 0.02)), {r});
    }
  }
  if (rng() & 1u) {
    const int a = static_cast<int>(rng() % static_cast<std::uint64_t>(w.num_bars()));
    const int b = static_cast<int>(rng() % static_cast<std::uint64_t>(w.num_bars()));
    s.query.tie = ActiveTie{w.bar_id(a), w.bar_id(b), 1};
  }
  return s;
}

void ExpectSameReport(const CollisionReport& x, const CollisionReport& y, const std::string& where) {
  ASSERT_EQ(x.valid, y.valid) << where;
  ASSERT_EQ(x.collisions.size(), y.collisions.size()) << where << "\n" << x.Describe() << "\n" << y.Describe();
  for (std::size_t i = 0; i < x.collisions.size(); ++i) {
    const CollisionPair& a = x.collisions[i];
    const CollisionPair& b = y.collisions[i];
    ASSERT_EQ(a.description, b.description) << where;
    ASSERT_EQ(a.distance_m, b.distance_m) << where << " " << a.description;
    ASSERT_EQ(a.p_a_Cell, b.p_a_Cell) << where << " " << a.description;
    ASSERT_EQ(a.p_b_Cell, b.p_b_Cell) << where << " " << a.description;
  }
}

TEST(AgreementTest, CheckersAgreeExactlyOnRandomSyntheticStates) {
  const Synthetic syn;
  const CollisionWorld w = syn.Build(syn.cage);
  QueryContext fast(w, CheckerKind::kBroadphase);
  QueryContext brute(w, CheckerKind::kBruteForce);
  std::mt19937_64 rng(42);
  int invalid = 0;
  int tolerated = 0;
  for (int i = 0; i < 3000; ++i) {
    const RandomState s = MakeRandomState(w, rng);
    const std::string where = "seed 42 state " + std::to_string(i);
    const CollisionReport a = CheckPoses(w, fast, s.poses, s.query, ReportMode::kAllCollisions);
    const CollisionReport b = CheckPoses(w, brute, s.poses, s.query, ReportMode::kAllCollisions);
    ExpectSameReport(a, b, where);
    ASSERT_EQ(a.valid, CheckPoses(w, fast, s.poses, s.query).valid) << where;
    ASSERT_EQ(a.valid, CheckPoses(w, brute, s.poses, s.query).valid) << where;
    invalid += a.valid ? 0 : 1;
    const Clearance ca = PosesClearance(w, fast, s.poses, s.query, 0.03);
    const Clearance cb = PosesClearance(w, brute, s.poses, s.query, 0.03);
    ASSERT_EQ(ca.found, cb.found) << where;
    ASSERT_EQ(ca.clearance_m, cb.clearance_m) << where;
    ASSERT_EQ(ca.pair.description, cb.pair.description) << where;
    if (ca.found) {
      ASSERT_EQ(ca.clearance_m >= 0.0, a.valid) << where << " " << ca.pair.description;
    }
    if (s.query.held && s.query.held->carrier_robot < 0) {
      const auto da = BarNeighbourDistances(w, fast, s.query.held->bar, s.query.held->X_CellRebar, s.query.present, 0.02);
      const auto db = BarNeighbourDistances(w, brute, s.query.held->bar, s.query.held->X_CellRebar, s.query.present, 0.02);
      ASSERT_EQ(da.size(), db.size()) << where;
      for (std::size_t k = 0; k < da.size(); ++k) {
        ASSERT_EQ(da[k].neighbour, db[k].neighbour) << where;
        ASSERT_EQ(da[k].distance_m, db[k].distance_m) << where;
        ASSERT_EQ(da[k].direction_Cell, db[k].direction_Cell) << where;
        tolerated += da[k].distance_m < 0.0 ? 1 : 0;
      }
      ExpectSameReport(
          CheckBarPose(w, fast, s.query.held->bar, s.query.held->X_CellRebar, s.query.present, ReportMode::kAllCollisions),
          CheckBarPose(w, brute, s.query.held->bar, s.query.held->X_CellRebar, s.query.present, ReportMode::kAllCollisions),
          where + " bar alone");
    }
  }
  // The states must exercise both answers.
  std::printf("synthetic: %d of 3000 states invalid, %d overlapping neighbours\n", invalid, tolerated);
  EXPECT_GT(invalid, 300);
  EXPECT_LT(invalid, 2990);
  EXPECT_GT(tolerated, 0);
}

// Renders a report with bar labels (indices differ between worlds).
std::vector<std::string> Pairs(const CollisionReport& r) {
  std::vector<std::string> out;
  for (const auto& c : r.collisions) out.push_back(c.description + " " + std::to_string(c.distance_m));
  return out;
}

TEST(AgreementTest, MaskingBarsOutEqualsAFreshWorldWithoutThem) {
  const Synthetic syn;
  const CollisionWorld full = syn.Build(syn.cage);
  std::mt19937_64 rng(99);
  for (int round = 0; round < 6; ++round) {
    // Remove a random third of the bars.
    model::Cage reduced = syn.cage;
    reduced.bars.clear();
    BarMask mask = full.AllBars();
    for (int b = 0; b < full.num_bars(); ++b) {
      if (rng() % 3 == 0) {
        mask.set(b, false);
      } else {
        reduced.bars.push_back(syn.cage.bars[b]);
      }
    }
    const CollisionWorld fresh = syn.Build(reduced);
    for (const CheckerKind kind : {CheckerKind::kBroadphase, CheckerKind::kBruteForce}) {
      QueryContext cf(full, kind);
      QueryContext cr(fresh, kind);
      for (int i = 0; i < 150; ++i) {
        RandomState s = MakeRandomState(full, rng);
        s.query.present = mask;
        s.query.tie.reset();
        if (s.query.held && fresh.bar_index(s.query.held->bar) < 0) s.query.held.reset();
        StateQuery rq{fresh.AllBars(), s.query.held, {}};
        const std::string where = "round " + std::to_string(round) + " state " + std::to_string(i);
        const CollisionReport a = CheckPoses(full, cf, s.poses, s.query, ReportMode::kAllCollisions);
        const CollisionReport b = CheckPoses(fresh, cr, s.poses, rq, ReportMode::kAllCollisions);
        ASSERT_EQ(Pairs(a), Pairs(b)) << where;
      }
    }
  }
}

TEST(AgreementTest, RemovingAndReAddingBarsOneByOneRestoresTheAnswers) {
  const Synthetic syn;
  const CollisionWorld w = syn.Build(syn.cage);
  QueryContext ctx(w);
  std::mt19937_64 rng(5);
  std::vector<RandomState> states;
  std::vector<CollisionReport> before;
  for (int i = 0; i < 40; ++i) {
    states.push_back(MakeRandomState(w, rng));
    states.back().query.present = w.AllBars();
    before.push_back(CheckPoses(w, ctx, states.back().poses, states.back().query, ReportMode::kAllCollisions));
  }
  BarMask mask = w.AllBars();
  std::set<std::string> seen_while_removing;
  for (int b = w.num_bars() - 1; b >= 0; --b) {  // de-construction: one by one
    mask.set(b, false);
    for (std::size_t i = 0; i < states.size(); i += 7) {
      StateQuery q = states[i].query;
      q.present = mask;
      for (const auto& c : CheckPoses(w, ctx, states[i].poses, q, ReportMode::kAllCollisions).collisions) {
        seen_while_removing.insert(c.description);
      }
    }
  }
  EXPECT_EQ(mask.count(), 0);
  for (int b = 0; b < w.num_bars(); ++b) mask.set(b, true);
  for (std::size_t i = 0; i < states.size(); ++i) {
    StateQuery q = states[i].query;
    q.present = mask;
    ExpectSameReport(CheckPoses(w, ctx, states[i].poses, q, ReportMode::kAllCollisions), before[i],
                     "state " + std::to_string(i));
  }
  EXPECT_FALSE(seen_while_removing.empty());
}

}  // namespace
}  // namespace rebarcell::collision
