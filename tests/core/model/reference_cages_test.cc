#include "core/model/reference_cages.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>

#include <gtest/gtest.h>

#include "core/geometry/segment_distance.h"
#include "core/model/crossings.h"

namespace rebarcell::model {
namespace {

using Eigen::Vector3d;

struct Named {
  std::string name;
  std::string variant;
};
// The six reference cages (rc1 and rc3 in both variants) and the generated demo mat `mini`.
const std::vector<Named> kAll = {{"rc1", ""},      {"rc1", "jig"}, {"rc2", ""},  {"rc2", "jig"},
                                 {"rc3", ""},      {"rc3", "jig"}, {"rc3", "helix"}, {"rc4", ""},
                                 {"rc5", ""},      {"rc6", ""},    {"mini", ""}};

std::string Label(const Named& n) { return n.variant.empty() ? n.name : n.name + "-" + n.variant; }

// Generated once per process: the cages are deterministic, so sharing them loses nothing.
const Cage& Get(const Named& n) {
  static std::map<std::string, Cage> cache;
  auto it = cache.find(Label(n));
  if (it == cache.end()) it = cache.emplace(Label(n), GenerateReferenceCage(n.name, n.variant)).first;
  return it->second;
}

struct Box {
  Vector3d lo = Vector3d::Constant(1e300), hi = Vector3d::Constant(-1e300);
};

// The box around every bar's surface (centreline samples widened by the radius).
Box BarsBox(const Cage& cage) {
  Box b;
  for (const Rebar& bar : cage.bars) {
    for (const Vector3d& p : bar.SampledCenterline_Cage().points) {
      b.lo = b.lo.cwiseMin(p - Vector3d::Constant(0.5 * bar.diameter_m));
      b.hi = b.hi.cwiseMax(p + Vector3d::Constant(0.5 * bar.diameter_m));
    }
  }
  return b;
}

TEST(ReferenceCagesTest, NamesAndErrors) {
  EXPECT_EQ(ReferenceCageNames(), (std::vector<std::string>{"rc1", "rc2", "rc3", "rc4", "rc5", "rc6"}));
  EXPECT_EQ(GeneratedCageNames(), (std::vector<std::string>{"rc1", "rc2", "rc3", "rc4", "rc5", "rc6", "mini"}));
  EXPECT_TRUE(IsGeneratedCageName("rc4"));
  EXPECT_TRUE(IsGeneratedCageName("mini"));
  EXPECT_FALSE(IsGeneratedCageName("rc3-helix"));
  EXPECT_FALSE(IsGeneratedCageName("rc7"));
  MiniMatParams bad_mini;
  bad_mini.x_bars = 1;
  EXPECT_THROW(GenerateMiniMat(bad_mini), std::invalid_argument);
  EXPECT_THROW(GenerateReferenceCage("rc7"), std::invalid_argument);
  EXPECT_THROW(GenerateReferenceCage("rc3", "spiral"), std::invalid_argument);
  EXPECT_THROW(GenerateReferenceCage("rc6", "helix"), std::invalid_argument);
  EXPECT_THROW(GenerateReferenceCage("rc4", "jig"), std::invalid_argument);
  Rc3Params helix_on_jig;
  helix_on_jig.helix = true;
  helix_on_jig.jig_height_m = kRc3JigHeightM;
  EXPECT_THROW(GenerateRc3(helix_on_jig), std::invalid_argument);
  try {
    GenerateReferenceCage("nope");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("nope"), std::string::npos);
  }
  Rc6Params bad;
  bad.a_spacing_max_m = 0.0;
  EXPECT_THROW(GenerateRc6(bad), std::invalid_argument);
  Rc1Params bad1;
  bad1.stirrup_diameter_m = -0.006;
  EXPECT_THROW(GenerateRc1(bad1), std::invalid_argument);
}

TEST(ReferenceCagesTest, Rc6HasTheSeedScale) {
  const Cage& cage = Get({"rc6", ""});
  EXPECT_EQ(cage.bars.size(), 224u);
  std::map<std::string, int> groups;
  std::map<std::string, std::map<ShapeKind, int>> shapes;
  for (const auto& b : cage.bars) {
    ++groups[b.group];
    ++shapes[b.group][b.shape];
  }
  EXPECT_EQ(groups["A"], 38);
  EXPECT_EQ(groups["B"], 74);
  EXPECT_EQ(groups["C"], 112);
  EXPECT_EQ(shapes["A"][ShapeKind::kStraight], 38);
  EXPECT_EQ(shapes["B"][ShapeKind::kStraight], 74);
  EXPECT_EQ(shapes["C"][ShapeKind::kU], 112);
  EXPECT_NEAR(cage.total_mass_kg(), 183.0, 0.02 * 183.0);
  for (const auto& b : cage.bars) {
    if (b.group == "A") {
      EXPECT_NEAR(b.length_m(), 3.524, 1e-9) << b.mark;
      EXPECT_EQ(b.diameter_m, 0.010);
    }
    if (b.group == "B") {
      EXPECT_NEAR(b.length_m(), 1.724, 1e-9) << b.mark;
    }
  }
  EXPECT_EQ(cage.supports.size(), 21u);
  EXPECT_FALSE(cage.X_CellCage.has_value());
  EXPECT_EQ(cage.bars.front().mark, "A-1");
}

TEST(ReferenceCagesTest, BarCountsOfEveryCage) {
  const std::map<std::string, std::size_t> expect = {{"rc1", 30}, {"rc1-jig", 30}, {"rc2", 58}, {"rc2-jig", 58}, {"rc3", 44}, {"rc3-jig", 44},
                                                     {"rc3-helix", 14}, {"rc4", 98}, {"rc5", 92},
                                                     {"rc6", 224}, {"mini", 7}};
  for (const auto& n : kAll) EXPECT_EQ(Get(n).bars.size(), expect.at(Label(n))) << Label(n);
  EXPECT_EQ(Get({"rc4", ""}).supports.size(), 9u);
  int helices = 0;
  for (const auto& b : Get({"rc3", "helix"}).bars) helices += b.shape == ShapeKind::kHelix;
  EXPECT_EQ(helices, 1);
  int hoops = 0;
  for (const auto& b : Get({"rc3", ""}).bars) hoops += b.shape == ShapeKind::kHoop && b.group == "B";
  EXPECT_EQ(hoops, 31);
}

// Tie counts of rebar-domain.md §6 (rc3 hoop variant: not in the notes, see docs/decisions.md;
// mini: its 12 crossings, all on the perimeter but one interior one of odd parity; rc6: U-bars
// tied on their top leg only, 3 crossings on the B-closing ones: 1 186, not the notes' 1 260,
// see docs/decisions.md).
TEST(ReferenceCagesTest, TieCountsMatchTheNotes) {
  const std::map<std::string, std::size_t> expect = {{"rc1", 139}, {"rc1-jig", 139}, {"rc2", 252}, {"rc2-jig", 252}, {"rc3", 185}, {"rc3-jig", 185},
                                                     {"rc3-helix", 180}, {"rc4", 327}, {"rc5", 284},
                                                     {"rc6", 1186}, {"mini", 11}};
  for (const auto& n : kAll) {
    ASSERT_TRUE(Get(n).supplementary.has_value()) << Label(n);
    EXPECT_EQ(Get(n).supplementary->ties.size(), expect.at(Label(n))) << Label(n);
  }
}

// Minimum clear distance between any two bars, from exact segment distances over the sampled
// centrelines (bar pairs whose boxes are farther apart than `cutoff` are skipped: they are clear).
struct Clearance {
  double min_m = 1e300;
  std::string pair;
};
Clearance MinimumClearance(const Cage& cage, double cutoff) {
  std::vector<geometry::SampledCurve> c;
  std::vector<Box> box;
  for (const auto& b : cage.bars) {
    c.push_back(b.SampledCenterline_Cage());
    Box bx;
    for (const auto& p : c.back().points) {
      bx.lo = bx.lo.cwiseMin(p);
      bx.hi = bx.hi.cwiseMax(p);
    }
    box.push_back(bx);
  }
  Clearance out;
  for (std::size_t a = 0; a < c.size(); ++a) {
    for (std::size_t b = a + 1; b < c.size(); ++b) {
      const double radii = 0.5 * (cage.bars[a].diameter_m + cage.bars[b].diameter_m);
      const Vector3d gap = (box[b].lo - box[a].hi).cwiseMax(box[a].lo - box[b].hi).cwiseMax(0.0);
      if (gap.norm() - radii > cutoff) continue;
      for (std::size_t i = 0; i + 1 < c[a].points.size(); ++i) {
        for (std::size_t j = 0; j + 1 < c[b].points.size(); ++j) {
          const double d = geometry::SegmentSegmentDistance(c[a].points[i], c[a].points[i + 1],
                                                            c[b].points[j], c[b].points[j + 1]);
          if (d - radii < out.min_m) {
            out.min_m = d - radii;
            out.pair = cage.bars[a].mark + " / " + cage.bars[b].mark;
          }
        }
      }
    }
  }
  return out;
}

TEST(ReferenceCagesTest, EveryCageIsCollisionFreeAtItsCrossingGap) {
  for (const auto& n : kAll) {
    const Clearance c = MinimumClearance(Get(n), 0.02);
    EXPECT_GE(c.min_m, kDefaultCrossingGapM - 1e-4) << Label(n) << ": " << c.pair;
    // The gap is really used: bars do touch at the gap (this is not an exploded cage).
    EXPECT_LE(c.min_m, kDefaultCrossingGapM + 1e-4) << Label(n);
  }
}

TEST(ReferenceCagesTest, ParametricGapAndSpacing) {
  Rc6Params p;
  p.crossing_gap_m = 0.010;
  const Cage wide = GenerateRc6(p);
  EXPECT_EQ(wide.bars.size(), 224u);
  const Clearance c = MinimumClearance(wide, 0.03);
  EXPECT_GE(c.min_m, 0.010 - 1e-4) << c.pair;
  Rc6Params q;
  q.b_spacing_max_m = 0.2;
  q.a_spacing_max_m = 0.2;
  const Cage sparse = GenerateRc6(q);
  std::map<std::string, int> groups;
  for (const auto& b : sparse.bars) ++groups[b.group];
  EXPECT_EQ(groups["A"], 2 * (1 + 9));   // 1.724 / 0.2 -> 9 gaps
  EXPECT_EQ(groups["B"], 2 * (1 + 18));  // 3.524 / 0.2 -> 18 gaps
  Rc1Params r;
  r.length_m = 2.0;
  EXPECT_LT(GenerateRc1(r).bars.size(), 30u);
  Rc3Params h;
  h.helix = true;
  h.crossing_gap_m = 0.008;
  EXPECT_GE(MinimumClearance(GenerateRc3(h), 0.03).min_m, 0.008 - 1e-4);
}

// Lowest layer: bars whose bottom is within 1 mm of the lowest bar bottom rest on the table
// spacers.
bool RestsOnTable(const Cage& cage, const Rebar& bar) {
  double lowest = 1e300;
  for (const auto& b : cage.bars) {
    for (const auto& p : b.SampledCenterline_Cage().points) lowest = std::min(lowest, p.z() - b.diameter_m / 2);
  }
  double mine = 1e300;
  for (const auto& p : bar.SampledCenterline_Cage().points) mine = std::min(mine, p.z() - bar.diameter_m / 2);
  return mine <= lowest + 0.001;
}

TEST(ReferenceCagesTest, EveryBarHasTwoTiesOrRestsOnTheTable) {
  for (const auto& n : kAll) {
    const Cage& cage = Get(n);
    std::map<std::int64_t, int> ties;
    for (const auto& t : cage.supplementary->ties) {
      ++ties[t.bar_a.value()];
      ++ties[t.bar_b.value()];
    }
    for (const auto& b : cage.bars) {
      EXPECT_TRUE(ties[b.id.value()] >= 2 || RestsOnTable(cage, b))
          << Label(n) << " " << b.mark << " has " << ties[b.id.value()] << " ties";
    }
  }
}

double DistanceToCurve(const geometry::SampledCurve& c, const Vector3d& x) {
  double best = 1e300;
  for (std::size_t i = 0; i + 1 < c.points.size(); ++i) {
    best = std::min(best, geometry::SegmentSegmentDistance(c.points[i], c.points[i + 1], x, x));
  }
  return best;
}

TEST(ReferenceCagesTest, EveryTieIsWhereItsTwoBarsCross) {
  for (const auto& n : kAll) {
    const Cage& cage = Get(n);
    for (const auto& t : cage.supplementary->ties) {
      const Rebar* a = cage.FindBar(t.bar_a);
      const Rebar* b = cage.FindBar(t.bar_b);
      ASSERT_TRUE(a && b) << Label(n);
      ASSERT_NE(a, b);
      const Vector3d p = t.X_CageTie.translation();
      const auto ca = a->SampledCenterline_Cage(), cb = b->SampledCenterline_Cage();
      const double da = DistanceToCurve(ca, p), db = DistanceToCurve(cb, p);
      const double limit = 0.5 * (a->diameter_m + b->diameter_m) + kDefaultCrossingGapM + 0.001;
      EXPECT_LE(da + db, limit + 1e-9) << Label(n) << " tie " << t.id.value();
      // Frame: a rotation; z (approach) perpendicular to both bars; x along bar_a.
      const Eigen::Matrix3d R = t.X_CageTie.rotation();
      EXPECT_LE((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
      const Vector3d z = R.col(2);
      double sa = 0, sb = 0;
      {
        // Tangents of both bars nearest the tie.
        auto tangent = [&](const geometry::SampledCurve& c) {
          double best = 1e300;
          Vector3d tan = Vector3d::UnitX();
          for (std::size_t i = 0; i + 1 < c.points.size(); ++i) {
            const double d = geometry::SegmentSegmentDistance(c.points[i], c.points[i + 1], p, p);
            if (d < best) {
              best = d;
              tan = (c.points[i + 1] - c.points[i]).normalized();
            }
          }
          return tan;
        };
        sa = std::abs(z.dot(tangent(ca)));
        sb = std::abs(z.dot(tangent(cb)));
        EXPECT_GT(std::abs(R.col(0).dot(tangent(ca))), 0.95) << Label(n) << " tie " << t.id.value();
      }
      // Exactly perpendicular where both bars are straight; within one arc chord's turn on bends.
      const bool straight = a->shape == ShapeKind::kStraight && b->shape == ShapeKind::kStraight;
      EXPECT_LT(sa, straight ? 1e-9 : 0.3) << Label(n) << " tie " << t.id.value();
      EXPECT_LT(sb, straight ? 1e-9 : 0.3) << Label(n) << " tie " << t.id.value();
      // Approach from above on mats (horizontal bar planes): z points down. (A cage on its jig
      // is open below: Rc1JigRaisesTheBeamOnPostsAndTiesTheBottomFromBelow.)
      if (std::abs(z.z()) > 0.5 && n.variant != "jig") {
        EXPECT_LT(z.z(), 0.0) << Label(n) << " tie " << t.id.value();
      }
    }
  }
}

TEST(ReferenceCagesTest, SupplementaryDataIsConsistent) {
  for (const auto& n : kAll) {
    const Cage& cage = Get(n);
    const SupplementaryData& s = *cage.supplementary;
    const std::string what = Label(n);
    // Installation order is a permutation of the bars.
    std::vector<std::int64_t> order;
    for (const auto& id : s.installation_order) order.push_back(id.value());
    std::vector<std::int64_t> ids;
    for (const auto& b : cage.bars) ids.push_back(b.id.value());
    std::sort(order.begin(), order.end());
    std::sort(ids.begin(), ids.end());
    EXPECT_EQ(order, ids) << what;
    std::map<std::int64_t, std::size_t> pos;
    for (std::size_t k = 0; k < s.installation_order.size(); ++k) pos[s.installation_order[k].value()] = k;
    // Grips: two per bar, robots 0 and 2, on the centreline, x along the bar.
    const std::vector<Crossing> crossings = FindCrossings(cage);
    std::map<std::int64_t, std::set<int>> robots;
    for (const auto& g : s.grips) {
      const Rebar* bar = cage.FindBar(g.bar);
      ASSERT_TRUE(bar) << what;
      robots[g.bar.value()].insert(g.robot);
      const geometry::RigidTransform X_CageGrip = bar->X_CageRebar * g.X_RebarGrip;
      const auto c = bar->SampledCenterline_Cage();
      EXPECT_LE(DistanceToCurve(c, X_CageGrip.translation()), 1e-9) << what << " " << bar->mark;
      const Eigen::Matrix3d R = X_CageGrip.rotation();
      EXPECT_LE((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
      // Straight bars: gripped from above at 0.22 L / 0.78 L (rc4's top mat 0.18 L / 0.82 L),
      // slid along the bar by at most 80 mm to keep the fingers 35 mm from every crossing.
      if (bar->shape == ShapeKind::kStraight) {
        EXPECT_NEAR(R.col(2).z(), -1.0, 1e-9) << what << " " << bar->mark;
        const double along = (X_CageGrip.translation() - c.points.front()).norm();
        const double f = what == "rc4" && bar->group == "B" ? 0.18 : 0.22;
        EXPECT_LE(std::abs((g.robot == 0 ? f : 1.0 - f) * c.length() - along), 0.08 + 1e-9)
            << what << " " << bar->mark;
        for (const Crossing& x : crossings) {
          if (x.bar_a == g.bar || x.bar_b == g.bar) {
            const double s_x = x.bar_a == g.bar ? x.s_a_m : x.s_b_m;
            EXPECT_GE(std::abs(s_x - along), 0.035 - 1e-9) << what << " " << bar->mark;
          }
        }
      }
    }
    for (const auto& b : cage.bars) {
      EXPECT_EQ(robots[b.id.value()], (std::set<int>{0, 2})) << what << " " << b.mark;
    }
    // Ties: unique ids, bar_b placed after bar_a.
    std::set<std::int64_t> tie_ids;
    std::map<std::int64_t, std::int64_t> tie_bar_b;
    for (const auto& t : s.ties) {
      EXPECT_TRUE(tie_ids.insert(t.id.value()).second) << what;
      EXPECT_LT(pos.at(t.bar_a.value()), pos.at(t.bar_b.value())) << what << " tie " << t.id.value();
      tie_bar_b[t.id.value()] = t.bar_b.value();
    }
    // Tie instructions: one per bar, in installation order; every tie in the instruction of the
    // bar it ties in, exactly once; releases name ties of that instruction, robots 0 or 2, once.
    ASSERT_EQ(s.tie_instructions.size(), cage.bars.size()) << what;
    std::set<std::int64_t> seen;
    for (std::size_t k = 0; k < s.tie_instructions.size(); ++k) {
      const TieInstruction& in = s.tie_instructions[k];
      EXPECT_EQ(in.bar, s.installation_order[k]) << what;
      for (const auto& id : in.tie_order) {
        EXPECT_TRUE(seen.insert(id.value()).second) << what;
        EXPECT_EQ(tie_bar_b.at(id.value()), in.bar.value()) << what;
      }
      std::set<int> released;
      for (const auto& r : in.releases) {
        EXPECT_TRUE(r.robot == 0 || r.robot == 2) << what;
        EXPECT_TRUE(released.insert(r.robot).second) << what;
        EXPECT_NE(std::find(in.tie_order.begin(), in.tie_order.end(), r.before_tie), in.tie_order.end())
            << what;
      }
      // A robot that lets go is never the last hold: some tie was made before it, or the other
      // robot still holds.
      EXPECT_LE(in.releases.size(), 2u);
      if (in.releases.size() == 2u) {
        EXPECT_NE(in.releases[1].before_tie, in.tie_order.front()) << what;
      }
    }
    EXPECT_EQ(seen, tie_ids) << what;
    // Marks are unique.
    std::set<std::string> marks;
    for (const auto& b : cage.bars) EXPECT_TRUE(marks.insert(b.mark).second) << what << " " << b.mark;
  }
}

// Precedences of rebar-domain.md §6: bottom mat before top mat, links after what they enclose.
TEST(ReferenceCagesTest, InstallationOrderRespectsPrecedences) {
  auto order_of = [](const Cage& cage) {
    std::map<std::string, std::size_t> pos;
    const auto& o = cage.supplementary->installation_order;
    for (std::size_t k = 0; k < o.size(); ++k) pos[cage.FindBar(o[k])->mark] = k;
    return pos;
  };
  {
    const Cage& cage = Get({"rc6", ""});
    auto pos = order_of(cage);
    // A-1..A-19 bottom, A-20..A-38 top; B-1..B-37 bottom, B-38..B-74 top.
    EXPECT_LT(pos["A-19"], pos["B-1"]);
    EXPECT_LT(pos["B-37"], pos["B-38"]);
    EXPECT_LT(pos["B-74"], pos["A-20"]);
    EXPECT_LT(pos["A-38"], pos["C-1"]);
    // Every bottom-mat tie is made before the first top-mat bar goes in.
    std::size_t first_top = pos["B-38"];
    for (const auto& t : cage.supplementary->ties) {
      const Rebar* a = cage.FindBar(t.bar_a);
      const Rebar* b = cage.FindBar(t.bar_b);
      if (a->group != "C" && b->group != "C" && t.X_CageTie.translation().z() < 0.25) {
        EXPECT_LT(pos[b->mark], first_top);
      }
    }
  }
  {
    const Cage& cage = Get({"rc5", ""});
    auto pos = order_of(cage);
    std::size_t last_face = 0, first_link = 1000;
    for (const auto& b : cage.bars) {
      if (b.group == "A" || b.group == "B") last_face = std::max(last_face, pos[b.mark]);
      if (b.group == "D") first_link = std::min(first_link, pos[b.mark]);
    }
    EXPECT_LT(last_face, first_link);
  }
}

TEST(ReferenceCagesTest, CrossingDetectionMatchesBruteForceOnEveryCage) {
  for (const auto& n : kAll) {
    const Cage& cage = Get(n);
    const auto fast = FindCrossings(cage);
    const auto slow = FindCrossingsBruteForce(cage);
    ASSERT_EQ(fast.size(), slow.size()) << Label(n);
    for (std::size_t k = 0; k < fast.size(); ++k) {
      EXPECT_EQ(fast[k].bar_a, slow[k].bar_a) << Label(n) << " " << k;
      EXPECT_EQ(fast[k].bar_b, slow[k].bar_b) << Label(n) << " " << k;
      EXPECT_EQ(fast[k].p_Cage, slow[k].p_Cage) << Label(n) << " " << k;
      EXPECT_EQ(fast[k].s_a_m, slow[k].s_a_m) << Label(n) << " " << k;
      EXPECT_EQ(fast[k].s_b_m, slow[k].s_b_m) << Label(n) << " " << k;
      EXPECT_EQ(fast[k].distance_m, slow[k].distance_m) << Label(n) << " " << k;
      EXPECT_EQ(fast[k].dir_a_Cage, slow[k].dir_a_Cage) << Label(n) << " " << k;
    }
    // Every crossing is clear at the gap (collision-free) and within the tolerance.
    for (const auto& c : fast) {
      EXPECT_GE(c.clearance_m, kDefaultCrossingGapM - 1e-4) << Label(n);
      EXPECT_LE(c.clearance_m, CrossingOptions{}.gap_tolerance_m + 1e-12) << Label(n);
    }
  }
}

// Counts of crossings per cage, pinned so that a change in the generator or the detector shows;
// docs/decisions.md explains the difference to the notes (laps and U-bar/U-bar crossings).
TEST(ReferenceCagesTest, CrossingCounts) {
  const std::map<std::string, std::size_t> expect = {{"rc1", 189}, {"rc2", 300}, {"rc3", 340},
                                                     {"rc3-helix", 330}};
  for (const auto& [name, count] : expect) {
    const Named n = name == "rc3-helix" ? Named{"rc3", "helix"} : Named{name, ""};
    EXPECT_EQ(FindCrossings(Get(n)).size(), count) << name;
  }
  // rc6: 2 x 703 mat crossings; every U leg laps its bar once; A-closing legs cross 4 B bars,
  // B-closing legs 3 A bars.
  const auto c6 = FindCrossings(Get({"rc6", ""}));
  std::size_t mat = 0, lap = 0, u_mat = 0, u_u = 0;
  const Cage& cage = Get({"rc6", ""});
  for (const auto& c : c6) {
    const bool ua = cage.FindBar(c.bar_a)->group == "C", ub = cage.FindBar(c.bar_b)->group == "C";
    const bool parallel = std::abs(c.dir_a_Cage.dot(c.dir_b_Cage)) > 0.5;
    if (!ua && !ub) ++mat;
    else if (ua && ub) ++u_u;
    else if (parallel) ++lap;
    else ++u_mat;
  }
  EXPECT_EQ(mat, 1406u);
  EXPECT_EQ(lap, 224u);
  EXPECT_EQ(u_mat, 38u * 2 * 4 + 74u * 2 * 3);
  EXPECT_EQ(mat + lap + u_mat + u_u, c6.size());
}

void ExpectSameCage(const Cage& a, const Cage& b) {
  ASSERT_EQ(a.bars.size(), b.bars.size());
  EXPECT_EQ(a.name, b.name);
  for (std::size_t i = 0; i < a.bars.size(); ++i) {
    const Rebar &x = a.bars[i], &y = b.bars[i];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.mark, y.mark);
    EXPECT_EQ(x.group, y.group);
    EXPECT_EQ(x.shape, y.shape);
    EXPECT_EQ(x.diameter_m, y.diameter_m);
    EXPECT_EQ(x.centerline_Rebar.vertices, y.centerline_Rebar.vertices);
    EXPECT_EQ(x.centerline_Rebar.bend_radius_m, y.centerline_Rebar.bend_radius_m);
    EXPECT_EQ(x.X_CageRebar.rotation(), y.X_CageRebar.rotation());
    EXPECT_EQ(x.X_CageRebar.translation(), y.X_CageRebar.translation());
  }
  ASSERT_EQ(a.supports.size(), b.supports.size());
  for (std::size_t i = 0; i < a.supports.size(); ++i) {
    EXPECT_EQ(a.supports[i].X_CageSupport.translation(), b.supports[i].X_CageSupport.translation());
    EXPECT_EQ(a.supports[i].size_m, b.supports[i].size_m);
  }
  const auto &s = *a.supplementary, &t = *b.supplementary;
  EXPECT_EQ(s.installation_order, t.installation_order);
  ASSERT_EQ(s.grips.size(), t.grips.size());
  for (std::size_t i = 0; i < s.grips.size(); ++i) {
    EXPECT_EQ(s.grips[i].bar, t.grips[i].bar);
    EXPECT_EQ(s.grips[i].X_RebarGrip.rotation(), t.grips[i].X_RebarGrip.rotation());
    EXPECT_EQ(s.grips[i].X_RebarGrip.translation(), t.grips[i].X_RebarGrip.translation());
  }
  ASSERT_EQ(s.ties.size(), t.ties.size());
  for (std::size_t i = 0; i < s.ties.size(); ++i) {
    EXPECT_EQ(s.ties[i].id, t.ties[i].id);
    EXPECT_EQ(s.ties[i].bar_a, t.ties[i].bar_a);
    EXPECT_EQ(s.ties[i].bar_b, t.ties[i].bar_b);
    EXPECT_EQ(s.ties[i].X_CageTie.rotation(), t.ties[i].X_CageTie.rotation());
    EXPECT_EQ(s.ties[i].X_CageTie.translation(), t.ties[i].X_CageTie.translation());
  }
  ASSERT_EQ(s.tie_instructions.size(), t.tie_instructions.size());
  for (std::size_t i = 0; i < s.tie_instructions.size(); ++i) {
    EXPECT_EQ(s.tie_instructions[i].tie_order, t.tie_instructions[i].tie_order);
    ASSERT_EQ(s.tie_instructions[i].releases.size(), t.tie_instructions[i].releases.size());
    for (std::size_t k = 0; k < s.tie_instructions[i].releases.size(); ++k) {
      EXPECT_EQ(s.tie_instructions[i].releases[k].before_tie, t.tie_instructions[i].releases[k].before_tie);
      EXPECT_EQ(s.tie_instructions[i].releases[k].robot, t.tie_instructions[i].releases[k].robot);
    }
  }
}

TEST(ReferenceCagesTest, GenerationIsDeterministic) {
  for (const auto& n : kAll) {
    SCOPED_TRACE(Label(n));
    ExpectSameCage(Get(n), GenerateReferenceCage(n.name, n.variant));
  }
}

// A U-bar lies in a vertical plane, its bottom leg under its top leg: once it is in place no
// tool axis perpendicular to both bars reaches a crossing of the bottom leg, so every U-bar tie
// of rc4, rc5 and rc6 is on the top leg (docs/decisions.md, tie patterns).
TEST(ReferenceCagesTest, UBarTiesAreOnTheTopLeg) {
  for (const std::string name : {"rc4", "rc5", "rc6"}) {
    const Cage& cage = Get({name, ""});
    std::map<std::int64_t, std::pair<double, double>> z_range;  // U-bar id -> lowest, highest z
    for (const auto& b : cage.bars) {
      if (b.shape != ShapeKind::kU) continue;
      double lo = 1e9, hi = -1e9;
      for (const auto& p : b.SampledCenterline_Cage().points) lo = std::min(lo, p.z()), hi = std::max(hi, p.z());
      z_range[b.id.value()] = {lo, hi};
    }
    ASSERT_FALSE(z_range.empty()) << name;
    int u_ties = 0;
    for (const auto& t : cage.supplementary->ties) {
      for (const auto id : {t.bar_a.value(), t.bar_b.value()}) {
        const auto it = z_range.find(id);
        if (it == z_range.end()) continue;
        ++u_ties;
        const auto [lo, hi] = it->second;
        EXPECT_GT(t.X_CageTie.translation().z(), 0.5 * (lo + hi)) << name << " tie #" << t.id.value();
      }
    }
    EXPECT_GE(u_ties, 2 * static_cast<int>(z_range.size())) << name;
  }
}

// rc4's top mat rests on chairs: a gripper's fingers (20 mm wide along the bar, reaching 15 mm
// below its centreline) must not come down on one. At 0.22 L they did on B-4, B-6 and B-8
// ("robot 1 finger_left vs support chair-1"); now every grip of a bar that rests on a chair is
// at least 40 mm along the bar from the chair's edge.
TEST(ReferenceCagesTest, Rc4TopMatGripsAreClearOfTheChairs) {
  const Cage& cage = Get({"rc4", ""});
  int checked = 0;
  for (const GripPoint& g : cage.supplementary->grips) {
    const Rebar* bar = cage.FindBar(g.bar);
    ASSERT_NE(bar, nullptr);
    const Vector3d p = (bar->X_CageRebar * g.X_RebarGrip).translation();
    for (const Support& s : cage.supports) {
      const Vector3d c = s.X_CageSupport.translation();
      const double top = c.z() + 0.5 * s.size_m.z();
      if (std::abs(p.z() - 0.5 * bar->diameter_m - top) > 0.003) continue;  // not resting on it
      const Vector3d d = (p - c).cwiseAbs();
      // Along the bar (x or y): the gap between the fingers' 10 mm half-width and the chair.
      const Vector3d axis = bar->X_CageRebar.rotation().col(0).cwiseAbs();
      const double along = axis.x() > 0.5 ? d.x() - 0.5 * s.size_m.x() : d.y() - 0.5 * s.size_m.y();
      const double across = axis.x() > 0.5 ? d.y() - 0.5 * s.size_m.y() : d.x() - 0.5 * s.size_m.x();
      if (across > 0.02) continue;  // a chair under another bar
      ++checked;
      EXPECT_GE(along - 0.010, 0.040) << bar->mark << " grip of robot " << g.robot + 1 << " over " << s.name;
    }
  }
  EXPECT_GE(checked, 6) << "the bars carried by chairs were not found";
}

// rc1 on its jig (docs/decisions.md, "rc1 on a beam jig"): the same bars and ties as rc1, two
// posts beyond the bar ends and clear below the beam, and every tie approached from outside the
// beam, the bottom bars' from below. On the table the bottom bars' ties are approached from
// above, through the stirrup's own top leg.
TEST(ReferenceCagesTest, Rc1JigRaisesTheBeamOnPostsAndTiesTheBottomFromBelow) {
  const Cage& table = Get({"rc1", ""});
  const Cage& jig = Get({"rc1", "jig"});
  EXPECT_EQ(jig.name, "rc1-jig");
  EXPECT_TRUE(table.supports.empty());
  ASSERT_EQ(jig.bars.size(), table.bars.size());
  ASSERT_EQ(jig.supplementary->ties.size(), table.supplementary->ties.size());
  const Box bars = BarsBox(jig);
  ASSERT_EQ(jig.supports.size(), 2u);
  for (const Support& s : jig.supports) {
    SCOPED_TRACE(s.name);
    EXPECT_EQ(s.name.rfind("jig-post-", 0), 0u);
    const Vector3d c = s.X_CageSupport.translation(), h = 0.5 * s.size_m;
    EXPECT_TRUE(c.x() + h.x() < bars.lo.x() || c.x() - h.x() > bars.hi.x());
    EXPECT_NEAR(c.z() + h.z(), bars.lo.z() - Rc1Params{}.jig_post_clearance_m, 1e-9);
    EXPECT_NEAR(c.z() - h.z(), bars.lo.z() - kRc1JigHeightM, 1e-9);
  }
  const Vector3d centre = 0.5 * (bars.lo + bars.hi);
  int from_below = 0;
  for (std::size_t i = 0; i < jig.supplementary->ties.size(); ++i) {
    const TiePoint& t = jig.supplementary->ties[i];
    SCOPED_TRACE("tie #" + std::to_string(t.id.value()));
    const Vector3d p = t.X_CageTie.translation();
    const Vector3d approach = t.X_CageTie.rotation().col(2);
    EXPECT_LT(approach.dot(p - centre), 0.0);  // from outside
    const bool bottom = p.z() < bars.lo.z() + 0.05;
    if (bottom) {
      EXPECT_GT(approach.z(), 0.5);
      ++from_below;
    }
    const Vector3d on_table = table.supplementary->ties[i].X_CageTie.rotation().col(2);
    if (bottom && std::abs(p.y() - centre.y()) < 0.08) {
      EXPECT_LT(on_table.z(), -0.99);
    }
  }
  // 21 stirrups x 2 bottom corners, 11 x 2 bottom middle bars.
  EXPECT_EQ(from_below, 21 * 2 + 11 * 2);
}

// rc2 and rc3 (hoops) on a jig, as rc1's (issue 7: their straight bars cannot be threaded
// through closed links or hoops by two rigid grippers, so they are held at their ends first):
// the same bars at the same places and the same ties as on the table, two posts beyond the bar
// ends clear below the cage, every straight bar installed before every closed one, the links
// from the middle outwards, and every tie approached from outside the cage.
TEST(ReferenceCagesTest, Rc2AndRc3JigsHoldTheStraightBarsAndSlideTheLinksOn) {
  for (const std::string name : {"rc2", "rc3"}) {
    SCOPED_TRACE(name);
    const Cage& table = Get({name, ""});
    const Cage& jig = Get({name, "jig"});
    EXPECT_EQ(jig.name, name + "-jig");
    ASSERT_EQ(jig.bars.size(), table.bars.size());
    for (std::size_t i = 0; i < jig.bars.size(); ++i) {
      EXPECT_EQ(jig.bars[i].mark, table.bars[i].mark);
      const auto a = jig.bars[i].SampledCenterline_Cage().points, b = table.bars[i].SampledCenterline_Cage().points;
      ASSERT_EQ(a.size(), b.size());
      // rc3's rings move to the nearest midpoint between two hoops (at most half a spacing).
      const bool ring = name == "rc3" && jig.bars[i].group == "C";
      for (std::size_t k = 0; k < a.size(); ++k) {
        if (ring) {
          EXPECT_LE(std::abs(a[k].x() - b[k].x()), 0.05) << jig.bars[i].mark;
          EXPECT_EQ(a[k].tail<2>(), b[k].tail<2>()) << jig.bars[i].mark;
        } else {
          EXPECT_EQ(a[k], b[k]) << jig.bars[i].mark;
        }
      }
    }
    if (name == "rc3") {
      // No ring in the plane of a hoop: a hoop spacing is 97 mm.
      for (const Rebar& r : jig.bars) {
        if (r.group != "C") continue;
        for (const Rebar& h : jig.bars) {
          if (h.group != "B") continue;
          EXPECT_GT(std::abs(r.SampledCenterline_Cage().points.front().x() - h.SampledCenterline_Cage().points.front().x()), 0.045)
              << r.mark << " " << h.mark;
        }
      }
    }
    ASSERT_EQ(jig.supplementary->ties.size(), table.supplementary->ties.size());
    const Box bars = BarsBox(jig);
    double straight_x0 = 1e9, straight_x1 = -1e9;
    for (const Rebar& b : jig.bars) {
      if (b.shape != ShapeKind::kStraight) continue;
      for (const Vector3d& p : b.SampledCenterline_Cage().points) {
        straight_x0 = std::min(straight_x0, p.x());
        straight_x1 = std::max(straight_x1, p.x());
      }
    }
    std::size_t posts = 0;
    for (const Support& s : jig.supports) {
      if (s.name.rfind("jig-post-", 0) != 0) continue;
      ++posts;
      const Vector3d c = s.X_CageSupport.translation(), h = 0.5 * s.size_m;
      EXPECT_TRUE(c.x() + h.x() < straight_x0 || c.x() - h.x() > straight_x1) << s.name;
      EXPECT_NEAR(std::min(std::abs(c.x() - h.x() - straight_x1), std::abs(c.x() + h.x() - straight_x0)), 0.05, 1e-9);
      EXPECT_NEAR(c.z() + h.z(), bars.lo.z() - 0.10, 1e-9) << s.name;
      EXPECT_NEAR(c.z() - h.z(), bars.lo.z() - kRc1JigHeightM, 1e-9) << s.name;
      EXPECT_LE(c.y() - h.y(), bars.lo.y() + 1e-9) << s.name;
      EXPECT_GE(c.y() + h.y(), bars.hi.y() - 1e-9) << s.name;
    }
    EXPECT_EQ(posts, 2u);
    EXPECT_EQ(jig.supports.size(), table.supports.size() + 2);
    // Order: straight bars, then the closed links (and rc3's rings) from the middle out.
    const auto& order = jig.supplementary->installation_order;
    bool closed_started = false;
    double first_closed_x = -1;
    for (const RebarId id : order) {
      const Rebar& b = *jig.FindBar(id);
      if (b.shape == ShapeKind::kStraight) {
        EXPECT_FALSE(closed_started) << b.mark;
      } else {
        if (!closed_started) first_closed_x = b.SampledCenterline_Cage().points.front().x();
        closed_started = true;
      }
    }
    EXPECT_NEAR(first_closed_x, 0.5 * (bars.lo.x() + bars.hi.x()), 0.1);
    const Vector3d centre = 0.5 * (bars.lo + bars.hi);
    int from_below = 0;
    for (const TiePoint& t : jig.supplementary->ties) {
      const Vector3d p = t.X_CageTie.translation(), approach = t.X_CageTie.rotation().col(2);
      Vector3d out = p - centre;
      out.x() = 0;
      EXPECT_LT(approach.dot(out), 1e-9) << "tie #" << t.id.value();
      if (approach.z() > 0.5) ++from_below;
    }
    EXPECT_GT(from_below, 0);
  }
}

}  // namespace
}  // namespace rebarcell::model
