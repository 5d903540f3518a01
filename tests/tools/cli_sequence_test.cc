// `rebarcell sequence`, run as a user runs it: the real binary in build/bin.
#include <gtest/gtest.h>
#include "tests/tools/cli_test_util.h"
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/formats/cage_json.h"

namespace {

using rebarcell::cli::testing::CliRun;
using rebarcell::cli::testing::CliTest;
using rebarcell::cli::testing::ReadFile;

namespace fs = std::filesystem;

class CliSequenceTest : public CliTest {};

TEST_F(CliSequenceTest, WritesACageWithAGeneratedSequenceAndReportsIt) {
  const CliRun r = Rebarcell("sequence rc4 -o seq.json");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("generated sequence: 98 bars"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("releases"), std::string::npos) << r.out;
  const auto read = rebarcell::formats::ReadCageJson(ReadFile(dir_ / "seq.json"));
  ASSERT_TRUE(read.cage.has_value());
  ASSERT_TRUE(read.cage->supplementary.has_value());
  EXPECT_EQ(read.cage->supplementary->installation_order.size(), 98u);
  EXPECT_EQ(read.cage->supplementary->grips.size(), 2u * 98u);
  // The written file has a sequence now: running again checks it instead of generating.
  const CliRun again = Rebarcell("sequence seq.json --no-reach");
  EXPECT_EQ(again.exit_code, 0) << again.out << again.err;
  EXPECT_NE(again.out.find("checked sequence: 98 bars"), std::string::npos) << again.out;
}

// rc1 on its beam jig (rc1 on the table has no order two grippers can build: its bars would
// have to be threaded through the closed stirrups): every one of its 189 crossings is tied
// with the pattern "all", fewer with the default pattern.
TEST_F(CliSequenceTest, TiePatternChangesTheTies) {
  ASSERT_EQ(Rebarcell("cage generate rc1 --variant jig -o jig.json").exit_code, 0);
  const CliRun all = Rebarcell("sequence jig.json --regenerate --no-reach --tie-pattern all");
  ASSERT_EQ(all.exit_code, 0) << all.out << all.err;
  EXPECT_NE(all.out.find("generated sequence: 30 bars, 189 ties"), std::string::npos) << all.out;
  const CliRun dflt = Rebarcell("sequence jig.json --regenerate --no-reach");
  ASSERT_EQ(dflt.exit_code, 0) << dflt.out << dflt.err;
  EXPECT_EQ(dflt.out.find("189 ties"), std::string::npos) << dflt.out;
  EXPECT_NE(dflt.out.find("generated sequence: 30 bars"), std::string::npos) << dflt.out;
  const CliRun bad = Rebarcell("sequence rc1 --tie-pattern sometimes");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("tie pattern 'sometimes'"), std::string::npos) << bad.err;
}

TEST_F(CliSequenceTest, HelixIsInfeasibleWithTheBarNamed) {
  const CliRun r = Rebarcell("sequence rc3-helix -o out.json");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("[not_bar_by_bar]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("bar B-1 (helix"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("hoop variant"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "out.json"));
}

TEST_F(CliSequenceTest, BadInputIsAClearError) {
  EXPECT_EQ(Rebarcell("sequence").exit_code, 2);
  EXPECT_EQ(Rebarcell("sequence rc1 --bogus").exit_code, 2);
  const CliRun missing = Rebarcell("sequence no-such-cage");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("'no-such-cage'"), std::string::npos) << missing.err;
  std::ofstream(dir_ / "broken.json") << "{\"format\": ";
  const CliRun broken = Rebarcell("sequence broken.json");
  EXPECT_EQ(broken.exit_code, 1);
  EXPECT_NE(broken.err.find("cannot be read"), std::string::npos) << broken.err;
}

}  // namespace
