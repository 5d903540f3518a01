// `rebarcell plan` and `rebarcell verify`, run as a user runs them: a small cage cut from rc6
// planned into a plan file, the file re-checked by the verifier, a plan for another cage and a
// damaged file refused.
#include <gtest/gtest.h>
#include "tests/tools/cli_test_util.h"
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

namespace {

using rebarcell::cli::testing::CliRun;
using rebarcell::cli::testing::CliTest;
using rebarcell::cli::testing::ReadFile;

namespace fs = std::filesystem;
using Json = nlohmann::json;

class CliPlanTest : public CliTest {
 protected:
  // rc6 cut down to the bars with these marks (no ties among them), written as cage JSON.
  void WritePartOfRc6(const std::set<std::string>& marks, const std::string& name) const {
    ASSERT_EQ(Rebarcell("cage generate rc6 -o rc6.json").exit_code, 0);
    Json c = Json::parse(ReadFile(dir_ / "rc6.json"));
    std::set<std::int64_t> ids;
    Json bars = Json::array();
    for (const Json& b : c["bars"]) {
      if (marks.count(b["mark"].get<std::string>())) {
        ids.insert(b["id"].get<std::int64_t>());
        bars.push_back(b);
      }
    }
    c["bars"] = bars;
    Json& s = c["supplementary"];
    Json order = Json::array(), grips = Json::array(), instr = Json::array();
    for (const Json& id : s["installation_order"]) if (ids.count(id.get<std::int64_t>())) order.push_back(id);
    for (const Json& g : s["grips"]) if (ids.count(g["bar"].get<std::int64_t>())) grips.push_back(g);
    for (Json t : s["tie_instructions"]) {
      if (!ids.count(t["bar"].get<std::int64_t>())) continue;
      t["tie_order"] = Json::array();
      t["releases"] = Json::array();
      instr.push_back(t);
    }
    s["installation_order"] = order;
    s["grips"] = grips;
    s["ties"] = Json::array();
    s["tie_instructions"] = instr;
    c["name"] = name;
    std::ofstream(dir_ / (name + ".json"), std::ios::binary) << c.dump();
  }
};

TEST_F(CliPlanTest, PlansWritesAPlanFileThatTheVerifierAccepts) {
  // A-1, a bottom bar of rc6, lies on the table (a top bar alone would float: the sequencer
  // finds nothing it rests on).
  WritePartOfRc6({"A-1"}, "one");
  const CliRun plan = Rebarcell("plan one.json --threads 2 -o plan.json --report report.json");
  ASSERT_EQ(plan.exit_code, 0) << plan.out << plan.err;
  EXPECT_NE(plan.out.find("1 of 1 bars planned and verified"), std::string::npos) << plan.out;
  const Json report = Json::parse(ReadFile(dir_ / "report.json"));
  EXPECT_EQ(report["bars_total"], 1);
  EXPECT_EQ(report["bars_planned"], 1);
  EXPECT_EQ(report["verified"], true);
  EXPECT_GT(report["cycle_time_s"].get<double>(), 0.0);
  const CliRun verify = Rebarcell("verify one.json plan.json");
  EXPECT_EQ(verify.exit_code, 0) << verify.out << verify.err;
  EXPECT_NE(verify.out.find("the plan is verified"), std::string::npos) << verify.out;
  // The same plan checked against another cage: refused, saying so.
  WritePartOfRc6({"B-52", "B-66"}, "two");
  const CliRun other = Rebarcell("verify two.json plan.json");
  EXPECT_EQ(other.exit_code, 1);
  EXPECT_NE(other.out.find("the plan was made for cage 'one'"), std::string::npos) << other.out;
  EXPECT_NE(other.out.find("not in the plan"), std::string::npos) << other.out;
  // A damaged file: the reader's problem with its pointer.
  std::string text = ReadFile(dir_ / "plan.json");
  text.replace(text.find("\"seed\":"), 7, "\"seeds\":");
  std::ofstream(dir_ / "bad.json", std::ios::binary) << text;
  const CliRun bad = Rebarcell("verify one.json bad.json");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("is not a valid plan file"), std::string::npos) << bad.err;
}

TEST_F(CliPlanTest, ACageWithoutOrderIsSequencedFirstAndBadUsageIsAClearError) {
  // A-1, a bottom bar of rc6, lies on the table (a top bar alone would float: the sequencer
  // finds nothing it rests on).
  WritePartOfRc6({"A-1"}, "one");
  Json c = Json::parse(ReadFile(dir_ / "one.json"));
  c.erase("supplementary");
  std::ofstream(dir_ / "bare.json", std::ios::binary) << c.dump();
  // Without a sequence one is generated first, and the bar is then planned.
  CliRun r = Rebarcell("plan bare.json --report bare-report.json");
  EXPECT_NE(r.err.find("no installation order; generating a sequence"), std::string::npos) << r.err;
  EXPECT_EQ(Json::parse(ReadFile(dir_ / "bare-report.json"))["bars_total"], 1) << r.out << r.err;
  EXPECT_EQ(Rebarcell("plan").exit_code, 2);
  EXPECT_EQ(Rebarcell("plan one.json --threads 0").exit_code, 2);
  EXPECT_EQ(Rebarcell("verify one.json").exit_code, 2);
  r = Rebarcell("plan missing.json");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("missing.json"), std::string::npos) << r.err;
}

}  // namespace
