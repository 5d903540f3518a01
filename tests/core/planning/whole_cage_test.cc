// Whole cages planned and verified end to end: `mini`, the small mat that the service's
// end-to-end tests and the demo use, and rc1 on its beam jig in the beam-jig cell (docs/
// decisions.md "rc1 on a beam jig"; rc1 on the table cannot be tied in this cell, "rc1 cannot be
// built in this cell").
#include <gtest/gtest.h>

#include "core/model/reference_cages.h"
#include "core/planning/cage_planner.h"
#include "tests/core/planning/planning_test_util.h"

namespace rebarcell::planning {
namespace {

TEST(WholeCageTest, MiniMatPlansCompletelyAndVerifies) {
  testing::ExpectPlansCompletelyAndVerifies(MakePlanningScene(testing::DefaultCell(), model::GenerateReferenceCage("mini")), 7, 11);
}

// rc1, the 30-bar beam (9 longitudinal bars, 21 closed stirrups slid on over the bar ends), on
// its jig: every bar plans and passes the verifier, every one of its 139 ties is made.
TEST(WholeCageTest, Rc1OnItsJigPlansCompletelyAndVerifies) {
  testing::ExpectPlansCompletelyAndVerifies(testing::Rc1JigScene(), 30, 139);
}

}  // namespace
}  // namespace rebarcell::planning
