#pragma once
// A small REAL cage for the service tests that need a verified plan: rc6 cut down to a few bars
// (their ties among themselves kept), which the real planner plans and verifies in the default
// cell in seconds. Until rc1 plans completely (the lead's status board), the full-path tests run
// on this cage instead of a whole reference cage; nothing here is a fake plan: the plans are made
// by the planning job and checked by the verifier.

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/formats/cage_json.h"
#include "tests/core/model/part_of_cage.h"

namespace rebarcell::api::testing {

using model::testing::PartOfRc6;

// The marks of the small cage: B-66 then B-52 (both plan and verify in the default cell; see
// tests/core/planning/cage_planner_test.cc).
inline std::vector<std::string> SmallCageMarks() { return {"B-66", "B-52"}; }

// The small cage as cage JSON (what a client uploads).
inline std::string SmallCageJson() { return formats::WriteCageJson(PartOfRc6(SmallCageMarks())); }

// cells/default.json of the source tree (the cell the server plans in).
inline std::string DefaultCellJson() {
  std::ifstream in(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json", std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace rebarcell::api::testing
