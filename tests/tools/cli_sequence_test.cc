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

TEST_F(CliSequenceTest, TiePatternChangesTheTies) {
  const CliRun all = Rebarcell("sequence rc1 --no-reach --tie-pattern all");
  ASSERT_EQ(all.exit_code, 0) << all.out << all.err;
  EXPECT_NE(all.out.find("189 ties"), std::string::npos) << all.out;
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
