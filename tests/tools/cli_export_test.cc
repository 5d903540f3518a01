// `rebarcell export`, run as a user runs it: the real binary in build/bin, on plan files built
// here (hand-made, time-parameterized bar plans of a reference cage's bars).
#include <gtest/gtest.h>
#include "tests/tools/cli_test_util.h"
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/formats/bvbs.h"
#include "core/formats/cage_json.h"
#include "core/formats/plan_json.h"
#include "core/formats/program_json.h"
#include "core/model/reference_cages.h"
#include "tests/core/formats/test_plans.h"

namespace rebarcell {
namespace {

using rebarcell::cli::testing::CliRun;
using rebarcell::cli::testing::CliTest;
using rebarcell::cli::testing::ReadFile;

namespace fs = std::filesystem;

class CliExportTest : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    cage_ = model::GenerateReferenceCage("rc1");
    cage_text_ = formats::WriteCageJson(cage_);
    Write("cage.json", cage_text_);
    std::vector<model::RebarId> ids;
    const auto& order = cage_.supplementary->installation_order;
    ids.assign(order.begin(), order.begin() + 3);
    plan_ = formats::testing::MakeTestPlanDocument(Cell(), ids, cage_.name,
                                                   formats::FileContentHash(cage_text_));
    plan_.cell_hash = formats::FileContentHash(
        ReadFile(fs::path(REBARCELL_SOURCE_DIR) / "cells" / "default.json"));
    Write("plan.json", formats::WritePlanJson(plan_));
  }

  static const kinematics::CellModel& Cell() {
    static const kinematics::CellModel cell = formats::testing::LoadDefaultCell();
    return cell;
  }

  model::Cage cage_;
  std::string cage_text_;
  formats::PlanDocument plan_;
};

TEST_F(CliExportTest, ProgramIsWrittenAndReadsBack) {
  const CliRun r = Rebarcell("export plan.json --format program -o out");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string text = ReadFile(dir_ / "out" / "program.json");
  const formats::ProgramReadResult read = formats::ReadProgramJson(text);
  for (const auto& p : read.problems) ADD_FAILURE() << p.where << ": " << p.message;
  ASSERT_TRUE(read.document);
  EXPECT_EQ(read.document->plan_hash, formats::PlanContentHash(plan_));
  ASSERT_EQ(read.document->bars.size(), 3u);
  EXPECT_EQ(read.document->bars[0].bar, plan_.bars[0].bar);
  // The same bytes as the library makes (nothing added by the CLI).
  EXPECT_EQ(text, formats::WriteProgramJson(*formats::MakeProgram(plan_).program));
  EXPECT_TRUE(fs::exists(dir_ / "out" / "README.md"));
}

TEST_F(CliExportTest, RapidWritesThreeModulesAndAReadme) {
  const CliRun r = Rebarcell("export plan.json --format rapid -o rapid");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"T_ROB1.mod", "T_ROB2.mod", "T_ROB3.mod", "README.md"}) {
    EXPECT_TRUE(fs::exists(dir_ / "rapid" / f)) << f;
  }
  const std::string rob2 = ReadFile(dir_ / "rapid" / "T_ROB2.mod");
  EXPECT_EQ(rob2.rfind("MODULE Rebarcell_T_ROB2\n", 0), 0u);
  EXPECT_NE(rob2.find("RcTie 100;"), std::string::npos);
  EXPECT_NE(rob2.find("SyncMoveOn rcOn1_1, rcAllTasks;"), std::string::npos);
}

TEST_F(CliExportTest, BvbsHasOneRecordPerBarInThePlansOrder) {
  const CliRun r = Rebarcell("export plan.json --format bvbs --cage cage.json -o bvbs");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string abs = ReadFile(dir_ / "bvbs" / "bars.abs");
  // One CRLF-terminated record per plan bar, each with a correct checksum, marks in plan order.
  std::vector<std::string> records;
  std::size_t start = 0;
  for (std::size_t at; (at = abs.find("\r\n", start)) != std::string::npos; start = at + 2) {
    records.push_back(abs.substr(start, at - start));
  }
  EXPECT_EQ(start, abs.size());
  ASSERT_EQ(records.size(), 3u);
  for (std::size_t i = 0; i < records.size(); ++i) {
    const std::string& rec = records[i];
    const std::size_t c = rec.rfind("@C");
    ASSERT_NE(c, std::string::npos);
    EXPECT_EQ(std::to_string(formats::BvbsChecksum(rec.substr(0, c + 2))),
              rec.substr(c + 2, rec.size() - c - 3))
        << rec;
    const model::Rebar* bar = cage_.FindBar(plan_.bars[i].bar);
    ASSERT_NE(bar, nullptr);
    const std::string p = "@p" + (bar->mark.empty() ? std::to_string(bar->id.value()) : bar->mark) + "@";
    EXPECT_NE(rec.find(p), std::string::npos) << rec << " should carry " << p;
  }
  // A reference cage name works too, and gives the same records (same hash convention).
  const CliRun r2 = Rebarcell("export plan.json --format bvbs --cage rc1 -o bvbs2");
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_EQ(ReadFile(dir_ / "bvbs2" / "bars.abs"), abs);
}

TEST_F(CliExportTest, RefusesAnUnverifiedPlan) {
  formats::PlanDocument plan = plan_;
  plan.report.verified = false;
  Write("unverified.json", formats::WritePlanJson(plan));
  for (const char* format : {"program", "rapid", "bvbs --cage cage.json"}) {
    const CliRun r = Rebarcell(std::string("export unverified.json --format ") + format + " -o x");
    EXPECT_EQ(r.exit_code, 1) << format;
    EXPECT_NE(r.err.find("not verified"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("/report/verified"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(dir_ / "x"));
}

TEST_F(CliExportTest, RefusesDamagedPlansOtherCagesAndBadUsage) {
  std::string text = formats::WritePlanJson(plan_);
  text.replace(text.find("\"mark\":\"M-"), 10, "\"mark\":\"X-");
  Write("tampered.json", text);
  CliRun r = Rebarcell("export tampered.json --format program -o x");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("/content_hash"), std::string::npos) << r.err;

  // Another cage than the plan's (hash differs).
  model::Cage other = model::GenerateReferenceCage("rc4");
  Write("other.json", formats::WriteCageJson(other));
  r = Rebarcell("export plan.json --format bvbs --cage other.json -o x");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("not the cage the plan was made for"), std::string::npos) << r.err;

  // A plan whose bar is not in the cage (no hash to compare).
  formats::PlanDocument plan = plan_;
  plan.cage_hash.clear();
  plan.bars[1].bar = model::RebarId(99999);
  Write("foreign.json", formats::WritePlanJson(plan));
  r = Rebarcell("export foreign.json --format bvbs --cage cage.json -o x");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("/bars/1/bar_id"), std::string::npos) << r.err;

  EXPECT_EQ(Rebarcell("export plan.json --format bvbs -o x").exit_code, 2);
  EXPECT_EQ(Rebarcell("export plan.json --format gcode -o x").exit_code, 2);
  EXPECT_EQ(Rebarcell("export plan.json -o x").exit_code, 2);
  EXPECT_EQ(Rebarcell("export missing.json --format program -o x").exit_code, 1);
  EXPECT_FALSE(fs::exists(dir_ / "x"));
}

}  // namespace
}  // namespace rebarcell
