// Bar tasks: the supports standing when a bar is installed (SupportEntryPositions).
#include "core/planning/bar_task.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "core/model/reference_cages.h"

namespace rebarcell::planning {
namespace {

// rc6's chairs stand on bottom-mat B bars and carry top-mat B bars: each enters just before the
// first top B bar that rests on it, so none stands while the bottom mat is laid.
TEST(BarTaskTest, Rc6ChairsEnterBeforeTheTopBarTheyCarry) {
  const model::Cage cage = model::GenerateReferenceCage("rc6");
  ASSERT_TRUE(cage.supplementary);
  ASSERT_EQ(cage.supports.size(), 21u);
  const std::vector<model::RebarId>& order = cage.supplementary->installation_order;
  const std::vector<int> entry = SupportEntryPositions(cage);
  ASSERT_EQ(entry.size(), cage.supports.size());
  for (std::size_t s = 0; s < entry.size(); ++s) {
    ASSERT_GT(entry[s], 0) << cage.supports[s].name;
    ASSERT_LT(entry[s], static_cast<int>(order.size()));
    const model::Rebar* carried = cage.FindBar(order[static_cast<std::size_t>(entry[s])]);
    ASSERT_NE(carried, nullptr);
    EXPECT_EQ(carried->label().substr(0, 2), "B-") << cage.supports[s].name;
    // The carried bar lies above the chair: its centreline is at the chair top + radius.
    const double top = cage.supports[s].X_CageSupport.translation().z() + 0.5 * cage.supports[s].size_m.z();
    const double z = (carried->X_CageRebar * carried->SampledCenterline_Rebar().points.front()).z();
    EXPECT_NEAR(z, top + 0.5 * carried->diameter_m, 0.003) << cage.supports[s].name;
  }
  const std::vector<bool> first = SupportsStanding(cage, 0);
  EXPECT_EQ(std::count(first.begin(), first.end(), true), 0);
  const std::vector<bool> last = SupportsStanding(cage, static_cast<int>(order.size()) - 1);
  EXPECT_EQ(std::count(last.begin(), last.end(), true), 21);
  // The task of a bar carries the same mask.
  const int k = *std::min_element(entry.begin(), entry.end());
  const BarTaskResult before = MakeBarTask(cage, order[static_cast<std::size_t>(k) - 1]);
  ASSERT_TRUE(before.ok());
  EXPECT_EQ(std::count(before.task.supports_present.begin(), before.task.supports_present.end(), true), 0);
  const BarTaskResult at = MakeBarTask(cage, order[static_cast<std::size_t>(k)]);
  ASSERT_TRUE(at.ok());
  EXPECT_GE(std::count(at.task.supports_present.begin(), at.task.supports_present.end(), true), 1);
  EXPECT_EQ(at.task.supports_present, SupportsStanding(cage, k));
}

// A support nothing rests on stands after the last bar it stands on; one touching no bar
// stands from the start.
TEST(BarTaskTest, SupportsWithoutACarriedBar) {
  model::Cage cage = model::GenerateReferenceCage("rc6");
  model::Support floating;
  floating.name = "floating";
  floating.X_CageSupport = geometry::RigidTransform(Eigen::Vector3d(-5, -5, -5));
  floating.size_m = {0.05, 0.05, 0.05};
  cage.supports.push_back(floating);
  // A copy of chair 1 shortened from the top: it still stands on its bottom bar.
  model::Support stub = cage.supports.front();
  stub.name = "stub";
  stub.size_m.z() -= 0.02;
  stub.X_CageSupport.set_translation(stub.X_CageSupport.translation() - Eigen::Vector3d(0, 0, 0.01));
  cage.supports.push_back(stub);
  const std::vector<int> entry = SupportEntryPositions(cage);
  EXPECT_EQ(entry[21], 0);
  const std::vector<model::RebarId>& order = cage.supplementary->installation_order;
  ASSERT_GT(entry[22], 0);
  const model::Rebar* below = cage.FindBar(order[static_cast<std::size_t>(entry[22]) - 1]);
  ASSERT_NE(below, nullptr);
  EXPECT_EQ(below->label().substr(0, 2), "B-");
  EXPECT_LT(entry[22], entry[0]);
}

}  // namespace
}  // namespace rebarcell::planning
