// Tie patterns and tie frames on the reference cages.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/model/crossings.h"
#include "core/model/reference_cages.h"
#include "core/sequencing/tie_points.h"

namespace rebarcell::sequencing {
namespace {

TEST(TiePatternTest, ParsesAndPrintsEveryPattern) {
  for (const char* text : {"all", "perimeter-alternate", "every-1", "every-3", "every-12"}) {
    std::string error;
    const auto p = ParseTiePattern(text, &error);
    ASSERT_TRUE(p.has_value()) << text << ": " << error;
    EXPECT_EQ(ToString(*p), text);
  }
  EXPECT_EQ(ParseTiePattern("default")->kind, TiePatternKind::kPerimeterAlternate);
  for (const char* bad : {"", "every-0", "every-", "every-2x", "some", "ALL"}) {
    std::string error;
    EXPECT_FALSE(ParseTiePattern(bad, &error).has_value()) << bad;
    EXPECT_NE(error.find("tie pattern"), std::string::npos) << bad;
  }
}

std::size_t Count(const std::vector<bool>& v) {
  std::size_t n = 0;
  for (bool b : v) n += b ? 1 : 0;
  return n;
}

TEST(TiePatternTest, AllTiesEveryCrossingAndOthersTieFewer) {
  for (const std::string name : {"rc1", "rc4", "rc6"}) {
    const model::Cage cage = model::GenerateReferenceCage(name);
    const auto crossings = model::FindCrossings(cage);
    const std::size_t all = Count(SelectTieCrossings(cage, crossings, {TiePatternKind::kAll, 1}));
    const std::size_t def = Count(SelectTieCrossings(cage, crossings, {}));
    const std::size_t third = Count(SelectTieCrossings(cage, crossings, {TiePatternKind::kEveryNth, 3}));
    EXPECT_EQ(all, crossings.size()) << name;
    EXPECT_LT(def, all) << name;
    EXPECT_GT(def, all / 3) << name;
    EXPECT_EQ(third, (crossings.size() + 2) / 3) << name;
  }
}

// rc1: every corner crossing of a stirrup is tied, so each stirrup has at least its 4 corners
// (rebar-domain.md §6.3: 21 x 4 corner ties + alternate others = 139).
TEST(TiePatternTest, Rc1TiesEveryStirrupCornerPlusAlternateOthers) {
  const model::Cage cage = model::GenerateReferenceCage("rc1");
  const auto crossings = model::FindCrossings(cage);
  const auto tied = SelectTieCrossings(cage, crossings, {});
  std::map<std::int64_t, int> per_stirrup;
  for (std::size_t k = 0; k < crossings.size(); ++k) {
    if (!tied[k]) continue;
    for (model::RebarId id : {crossings[k].bar_a, crossings[k].bar_b}) {
      if (cage.FindBar(id)->shape == model::ShapeKind::kClosedLink) ++per_stirrup[id.value()];
    }
  }
  ASSERT_EQ(per_stirrup.size(), 21u);
  int total = 0;
  for (const auto& [id, n] : per_stirrup) {
    EXPECT_GE(n, 4) << "stirrup #" << id;
    EXPECT_LE(n, 7) << "stirrup #" << id;
    total += n;
  }
  EXPECT_NEAR(total, 139, 12);
}

// rc6 mats: every perimeter crossing of a mat is tied and the interior is a checkerboard.
TEST(TiePatternTest, Rc6MatPerimeterIsTiedAndInteriorIsHalf) {
  const model::Cage cage = model::GenerateReferenceCage("rc6");
  const auto crossings = model::FindCrossings(cage);
  const auto tied = SelectTieCrossings(cage, crossings, {});
  std::size_t mat = 0, mat_tied = 0;
  for (std::size_t k = 0; k < crossings.size(); ++k) {
    const auto& a = *cage.FindBar(crossings[k].bar_a);
    const auto& b = *cage.FindBar(crossings[k].bar_b);
    if (a.shape != model::ShapeKind::kStraight || b.shape != model::ShapeKind::kStraight) continue;
    ++mat;
    mat_tied += tied[k] ? 1 : 0;
  }
  EXPECT_EQ(mat, 2u * 19u * 37u);
  // 2 x (perimeter 108 + checkerboard of the 17 x 35 interior, 298) = 812 (rebar-domain.md §6.3).
  EXPECT_EQ(mat_tied, 812u);
}

TEST(TieFrameTest, FrameIsOrthonormalAlongTheEarlierBarAndPerpendicularToBoth) {
  const model::Cage cage = model::GenerateReferenceCage("rc4");
  const auto crossings = model::FindCrossings(cage);
  int checked = 0;
  for (const model::Crossing& c : crossings) {
    if (!IsPerpendicularCrossing(c)) continue;
    for (const Eigen::Vector3d& z : ApproachCandidates(c)) {
      const auto X = TieFrame(c, c.bar_b, z);
      const Eigen::Matrix3d R = X.rotation();
      EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
      EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
      EXPECT_NEAR(R.col(0).dot(c.dir_b_Cage.normalized()), 1.0, 1e-12);
      EXPECT_NEAR(std::abs(R.col(2).dot(c.dir_a_Cage)), 0.0, 1e-6);
      EXPECT_NEAR(std::abs(R.col(2).dot(c.dir_b_Cage)), 0.0, 1e-6);
      EXPECT_TRUE(X.translation().isApprox(c.p_Cage));
      ++checked;
    }
  }
  EXPECT_GT(checked, 500);
  EXPECT_THROW(TieFrame(crossings.front(), model::RebarId(9999), Eigen::Vector3d::UnitZ()), std::logic_error);
}

}  // namespace
}  // namespace rebarcell::sequencing
