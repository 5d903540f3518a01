// The `rebarcell cage` commands, run as a user runs them: the real binary in build/bin.
#include <gtest/gtest.h>
#include "tests/tools/cli_test_util.h"
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace {

using rebarcell::cli::testing::CliRun;
using rebarcell::cli::testing::CliTest;
using rebarcell::cli::testing::ReadFile;

namespace fs = std::filesystem;
using Json = nlohmann::json;

class CliCageTest : public CliTest {};

// Two bars crossing with a 5 mm clear gap and a U-bar, in millimetres.
constexpr const char* kSmallCage = R"({
  "format": "rebarcell-cage", "version": 1,
  "units": {"length": "mm", "angle": "deg"},
  "name": "small", "source": "hand",
  "bars": [
    {"id": 0, "mark": "A-1", "group": "A", "shape": "straight", "diameter_mm": 10,
     "centerline": {"points_mm": [[0, 0, 0], [1200, 0, 0]]},
     "X_CageRebar": {"xyz_mm": [0, 300, 35]}},
    {"id": 1, "mark": "B-1", "group": "B", "shape": "straight", "diameter_mm": 8,
     "centerline": {"points_mm": [[0, 0, 0], [600, 0, 0]]},
     "X_CageRebar": {"xyz_mm": [500, 0, 49], "rxyz_deg": [0, 0, 90]}},
    {"id": 2, "mark": "C-1", "group": "C", "shape": "U", "diameter_mm": 8,
     "centerline": {"points_mm": [[0, 0, 0], [300, 0, 0], [300, 200, 0], [0, 200, 0]],
                    "bend_radii_mm": [0, 20, 20, 0]},
     "X_CageRebar": {"xyz_mm": [2000, 2000, 500]}}
  ],
  "supplementary": {
    "installation_order": [0, 1, 2],
    "ties": [{"id": 0, "bar_a": 0, "bar_b": 1,
              "X_CageTie": {"xyz_mm": [500, 300, 44], "rxyz_deg": [180, 0, 0]}}]
  }
})";

void ExpectInfoKeys(const Json& j) {
  for (const char* k : {"bars", "by_group", "by_shape", "length_m", "mass_kg", "bbox_m",
                        "crossings", "ties", "problems"}) {
    EXPECT_TRUE(j.contains(k)) << "missing key " << k << " in " << j.dump();
  }
}

TEST_F(CliCageTest, InfoJsonOfAHandMadeCage) {
  Write("small.json", kSmallCage);
  const CliRun r = Rebarcell("cage info small.json --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = Json::parse(r.out);  // exactly one JSON object on stdout
  ASSERT_TRUE(j.is_object());
  ExpectInfoKeys(j);
  EXPECT_EQ(j["bars"], 3);
  EXPECT_EQ(j["by_group"]["A"]["bars"], 1);
  EXPECT_EQ(j["by_shape"]["straight"]["bars"], 2);
  EXPECT_EQ(j["crossings"], 1);
  EXPECT_EQ(j["ties"], 1);
  EXPECT_NEAR(j["length_m"].get<double>(), 1.2 + 0.6 + 0.3 + 0.2 + 0.3 - 4 * 0.02 +
                                               std::acos(-1.0) * 0.02, 1e-6);
  // bbox of the bar surfaces: A-1 starts at x = 0 with radius 5 mm.
  EXPECT_NEAR(j["bbox_m"]["min"][0].get<double>(), -0.005, 1e-9);
  EXPECT_TRUE(j["problems"].empty()) << j["problems"].dump();
}

TEST_F(CliCageTest, ValidateOfAValidCageExitsZeroAndPrintsWarnings) {
  std::string text = kSmallCage;
  const std::string radii = "\"bend_radii_mm\": [0, 20, 20, 0]";
  text.replace(text.find(radii), radii.size(), "\"bend_radii_mm\": [0, 15, 20, 0]");
  Write("warn.json", text);
  const CliRun r = Rebarcell("cage validate warn.json");
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("warning /bars/2/centerline/bend_radii_mm/1"), std::string::npos) << r.out;
}

TEST_F(CliCageTest, ValidateOfABrokenFileExitsOneAndNamesThePointer) {
  std::string text = kSmallCage;
  const std::string d = "\"diameter_mm\": 8,";
  text.replace(text.find(d), d.size(), "\"diameter_mm\": -8,");
  Write("broken.json", text);
  CliRun r = Rebarcell("cage validate broken.json");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("error   /bars/1/diameter_mm: diameter must be positive"),
            std::string::npos)
      << r.out;
  // info --json still gives one object, with the problems and "valid": false.
  r = Rebarcell("cage info broken.json --json");
  EXPECT_EQ(r.exit_code, 1);
  const Json j = Json::parse(r.out);
  ExpectInfoKeys(j);
  EXPECT_EQ(j["valid"], false);
  ASSERT_FALSE(j["problems"].empty());
  EXPECT_EQ(j["problems"][0]["where"], "/bars/1/diameter_mm");
  // Not JSON at all: line and column.
  Write("garbage.json", "{\n  \"bars\": [1, 2,\n");
  r = Rebarcell("cage validate garbage.json");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("line 3, column 1"), std::string::npos) << r.out;
  // A file that does not exist.
  r = Rebarcell("cage validate missing.json");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("cannot open 'missing.json'"), std::string::npos) << r.out;
}

TEST_F(CliCageTest, WrongUsageExitsTwo) {
  EXPECT_EQ(Rebarcell("cage").exit_code, 2);
  EXPECT_EQ(Rebarcell("cage frobnicate").exit_code, 2);
  EXPECT_EQ(Rebarcell("cage validate").exit_code, 2);
  EXPECT_EQ(Rebarcell("cage validate a.json b.json").exit_code, 2);
  EXPECT_EQ(Rebarcell("cage info").exit_code, 2);
  EXPECT_EQ(Rebarcell("cage info x.json --yaml").exit_code, 2);
  EXPECT_EQ(Rebarcell("cage generate").exit_code, 2);
  const CliRun r = Rebarcell("cage generate rc9");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("rc9"), std::string::npos) << r.err;
  EXPECT_EQ(Rebarcell("cage generate rc6 --units inch").exit_code, 2);
}

TEST_F(CliCageTest, GenerateRc6InfoHas224Bars) {
  CliRun r = Rebarcell("cage generate rc6 -o rc6.json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = Rebarcell("cage info rc6.json --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = Json::parse(r.out);
  ExpectInfoKeys(j);
  EXPECT_EQ(j["bars"], 224);
  EXPECT_EQ(j["by_group"]["A"]["bars"], 38);
  EXPECT_EQ(j["by_group"]["B"]["bars"], 74);
  EXPECT_EQ(j["by_group"]["C"]["bars"], 112);
  EXPECT_NEAR(j["mass_kg"].get<double>(), 183.0, 0.02 * 183.0);
  EXPECT_GT(j["crossings"].get<int>(), 0);
  EXPECT_GT(j["ties"].get<int>(), 1000);
  for (const auto& p : j["problems"]) EXPECT_NE(p["severity"], "error") << p.dump();
  r = Rebarcell("cage validate rc6.json");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  // The text summary, as `./run demo` prints it.
  r = Rebarcell("cage info rc6.json");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("bars        224,"), std::string::npos) << r.out;
}

TEST_F(CliCageTest, GenerateToStandardOutputEqualsTheFileAndIsDeterministic) {
  CliRun a = Rebarcell("cage generate rc1 -o rc1.json");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const CliRun b = Rebarcell("cage generate rc1");
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_TRUE(b.out == ReadFile(dir_ / "rc1.json"));
  const CliRun c = Rebarcell("cage generate rc3 --variant helix --units mm");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_NE(c.out.find("\"helix\""), std::string::npos);
  EXPECT_NE(c.out.find("\"length\": \"mm\""), std::string::npos);
}

}  // namespace
