#include "core/formats/cell_json.h"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace rebarcell::formats {
namespace {

using json = nlohmann::json;

std::string DefaultText() {
  std::ifstream in(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

json Default() { return json::parse(DefaultText()); }

// True when some error has pointer `where` and a message containing `fragment`.
bool HasProblem(const CellReadResult& r, const std::string& where, const std::string& fragment) {
  for (const Problem& p : r.problems) {
    if (p.severity == Severity::kError && p.where == where &&
        p.message.find(fragment) != std::string::npos) {
      return true;
    }
  }
  return false;
}

std::string Dump(const CellReadResult& r) {
  std::string s;
  for (const Problem& p : r.problems) s += p.where + ": " + p.message + "\n";
  return s;
}

TEST(CellJsonTest, DefaultCellReadsWithoutProblems) {
  const CellReadResult r = ReadCellJson(DefaultText());
  ASSERT_TRUE(r.cell.has_value()) << Dump(r);
  EXPECT_TRUE(r.problems.empty()) << Dump(r);
  EXPECT_EQ(r.cell->name, "default");
  EXPECT_EQ(r.cell->robots[1].tool.kind, kinematics::ToolKind::kTyingTool);
  EXPECT_DOUBLE_EQ(r.cell->min_gantry_x_separation_m, 0.4);
  EXPECT_EQ(r.cell->robots[0].arm.capsules.size(), 6u);
  EXPECT_EQ(r.cell->robots[0].gantry.boxes.size(), 2u);
  EXPECT_EQ(r.cell->fixture.supports.size(), 6u);
  EXPECT_NEAR(r.cell->fixture.X_CellFixture.translation().y(), 3.05, 1e-15);
  // gantry_to_base is 180 deg about x (the arms hang); robot 3 is turned 180 deg about z on
  // top of that, so that it faces robot 1 (its base x along -x of the cell).
  EXPECT_NEAR(r.cell->robots[0].gantry.X_GantryBase.rotation()(2, 2), -1.0, 1e-15);
  EXPECT_NEAR(r.cell->robots[0].gantry.X_GantryBase.rotation()(0, 0), 1.0, 1e-15);
  EXPECT_NEAR(r.cell->robots[1].gantry.X_GantryBase.rotation()(0, 0), 1.0, 1e-15);
  EXPECT_NEAR(r.cell->robots[2].gantry.X_GantryBase.rotation()(2, 2), -1.0, 1e-15);
  EXPECT_NEAR(r.cell->robots[2].gantry.X_GantryBase.rotation()(0, 0), -1.0, 1e-15);
  EXPECT_FALSE(r.cell->self_collision_skip.empty());
}

// A robot's own gantry_to_base replaces the gantry's for that robot only; a bad one is reported
// at its pointer.
TEST(CellJsonTest, ARobotsOwnMountReplacesTheGantrysForThatRobot) {
  json j = Default();
  j["robots"][0]["gantry_to_base"] = {{"xyz_m", {0, 0, 0.1}}, {"rpy_deg", {180, 0, 90}}};
  j["robots"][2].erase("gantry_to_base");
  const CellReadResult r = ReadCellJson(j.dump());
  ASSERT_TRUE(r.cell.has_value()) << Dump(r);
  EXPECT_NEAR(r.cell->robots[0].gantry.X_GantryBase.translation().z(), 0.1, 1e-15);
  EXPECT_NEAR(r.cell->robots[0].gantry.X_GantryBase.rotation()(1, 0), 1.0, 1e-12);  // base x = cell y
  EXPECT_NEAR(r.cell->robots[2].gantry.X_GantryBase.rotation()(0, 0), 1.0, 1e-15);  // the gantry's
  j["robots"][1]["gantry_to_base"] = {{"xyz_m", {0, 0}}, {"rpy_deg", {180, 0, 0}}};
  EXPECT_TRUE(HasProblem(ReadCellJson(j.dump()), "/robots/1/gantry_to_base/xyz_m", ""))
      << Dump(ReadCellJson(j.dump()));
}

TEST(CellJsonTest, SyntaxErrorIsOneProblemForTheFile) {
  const CellReadResult r = ReadCellJson("{\"format\": ");
  EXPECT_FALSE(r.cell);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0].where, "");
  EXPECT_THAT(r.problems[0].message, ::testing::HasSubstr("not valid JSON"));
  // A number beyond double range is a problem, not an exception.
  const CellReadResult big = ReadCellJson("{\"format\": 1e400}");
  EXPECT_FALSE(big.cell);
  ASSERT_EQ(big.problems.size(), 1u);
  EXPECT_THAT(big.problems[0].message, ::testing::HasSubstr("not valid JSON"));
}

TEST(CellJsonTest, ReportsEveryProblemWithItsPointer) {
  json j = Default();
  j["arms"]["irb1200_7_70"]["joints"][4].erase("upper_deg");
  j["arms"]["irb1200_7_70"]["joints"][1]["lower_deg"] = "minus hundred";
  j["arms"]["irb1200_7_70"]["collision"]["capsules"][2]["radius_m"] = -0.1;
  j["arms"]["irb1200_7_70"]["collision"]["capsules"][3]["frame"] = "link_9";
  j["tools"]["gripper"]["tcp"]["xyz_mm"] = {0, 0, 160};
  j["gantry"]["travel"]["z_m"] = {2.05, 1.25};
  j["robots"][1]["tool"] = "welder";
  j["robots"][2]["role"] = "weld";
  j["table"]["size_m"][1] = 0;
  j["fixture"]["supports"][0]["size_m"] = {0.1, 0.1};
  j["self_collision_skip"][0][1] = "wrist";
  const CellReadResult r = ReadCellJson(j.dump());
  EXPECT_FALSE(r.cell);
  const std::string arm = "/arms/irb1200_7_70";
  EXPECT_TRUE(HasProblem(r, arm + "/joints/4/upper_deg", "missing")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, arm + "/joints/1/lower_deg", "expected a number")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, arm + "/collision/capsules/2/radius_m", "> 0")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, arm + "/collision/capsules/3/frame", "link_9")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, "/tools/gripper/tcp/xyz_mm", "unknown field")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, "/gantry/travel/z_m", "min < max")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, "/robots/1/tool", "welder")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, "/robots/2/role", "weld")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, "/table/size_m/1", "> 0")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, "/fixture/supports/0/size_m", "3 numbers")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, "/self_collision_skip/0/1", "wrist")) << Dump(r);
}

TEST(CellJsonTest, RejectsAnArmWhoseUrdfAndOpwDisagree) {
  json j = Default();
  j["arms"]["irb1200_7_70"]["opw"]["c3_m"] = 0.361;  // forearm 10 mm longer than the joints say
  const CellReadResult r = ReadCellJson(j.dump());
  EXPECT_FALSE(r.cell);
  EXPECT_TRUE(HasProblem(r, "/arms/irb1200_7_70/joints", "disagree")) << Dump(r);
}

TEST(CellJsonTest, RejectsAHomeOutsideTheLimitsOrTheGantryOrder) {
  json j = Default();
  j["robots"][0]["home"]["arm_deg"][4] = 140;  // J5 beyond 130 deg
  j["robots"][2]["home"]["gantry_xyz_m"][0] = 3.0;  // 0.2 m from robot 2 at 2.8
  const CellReadResult r = ReadCellJson(j.dump());
  EXPECT_FALSE(r.cell);
  EXPECT_TRUE(HasProblem(r, "/robots/0/home/arm_deg/4", "joint_5")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, "/robots/2/home/gantry_xyz_m/0", "gantry order")) << Dump(r);
}

TEST(CellJsonTest, RejectsASafePositionOutsideTheTravel) {
  json j = Default();
  j["safe_position"]["gantry_z_m"] = 2.5;
  j["safe_position"]["middle_robot_x"] = "anywhere";
  const CellReadResult r = ReadCellJson(j.dump());
  EXPECT_FALSE(r.cell);
  EXPECT_TRUE(HasProblem(r, "/safe_position/middle_robot_x", "midpoint_of_outer")) << Dump(r);
}

TEST(CellJsonTest, WrongRobotCountAndMissingSections) {
  json j = Default();
  j["robots"].erase(2);
  j.erase("table");
  j["format_version"] = 2;
  const CellReadResult r = ReadCellJson(j.dump());
  EXPECT_FALSE(r.cell);
  EXPECT_TRUE(HasProblem(r, "/robots", "exactly 3")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, "/table", "missing")) << Dump(r);
  EXPECT_TRUE(HasProblem(r, "/format_version", "unsupported")) << Dump(r);
}

TEST(CellJsonTest, PointersEscapeSlashAndTilde) {
  json j = Default();
  j["tools"]["a/b~c"] = json::object();
  const CellReadResult r = ReadCellJson(j.dump());
  EXPECT_TRUE(HasProblem(r, "/tools/a~1b~0c/kind", "missing")) << Dump(r);
}

TEST(CellJsonTest, MissingFileIsAProblemAndLoadThrows) {
  const CellReadResult r = ReadCellJsonFile("/nonexistent/cell.json");
  EXPECT_FALSE(r.cell);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_THROW(LoadCellModel("/nonexistent/cell.json"), std::runtime_error);
}

// A directory of its own under gtest's temporary directory, removed afterwards.
struct ScratchDir {
  explicit ScratchDir(const std::string& name)
      : path(std::filesystem::path(::testing::TempDir()) / ("cell_json_test_" + name)) {
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~ScratchDir() { std::filesystem::remove_all(path); }
  std::string Write(const std::string& file, const std::string& text) const {
    const std::string p = (path / file).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  std::filesystem::path path;
};

// "extends": the base cell with the file laid over it as a JSON merge patch; everything the
// file does not name is the base's.
TEST(CellJsonTest, ExtendsLaysTheFileOverItsBase) {
  const ScratchDir dir("extends");
  dir.Write("base.json", DefaultText());
  const std::string child = dir.Write(
      "child.json", R"({"extends": "base.json", "name": "tall", "gantry": {"travel": {"z_m": [1.25, 2.65]}}})");
  const CellReadResult r = ReadCellJsonFile(child);
  ASSERT_TRUE(r.cell.has_value()) << Dump(r);
  EXPECT_EQ(r.cell->name, "tall");
  for (const auto& robot : r.cell->robots) {
    EXPECT_DOUBLE_EQ(robot.gantry.axes[2].upper, 2.65);
    EXPECT_DOUBLE_EQ(robot.gantry.axes[2].lower, 1.25);
    EXPECT_DOUBLE_EQ(robot.gantry.axes[0].upper, 5.6);  // the base's x travel
  }
  EXPECT_NEAR(r.cell->fixture.X_CellFixture.translation().y(), 3.05, 1e-15);
  // The text a plan's cell hash is taken over: the whole resolved cell, so the hash changes with
  // the base; a file that extends nothing is its own bytes.
  const std::string before = *ReadCellFileText(child).text;
  json base = Default();
  base["fixture"]["pose"]["xyz_m"][1] = 3.1;
  dir.Write("base.json", base.dump());
  EXPECT_NE(*ReadCellFileText(child).text, before);
  EXPECT_EQ(*ReadCellFileText(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json").text, DefaultText());
}

TEST(CellJsonTest, ExtendsReportsAMissingBaseACycleAndTextWithoutAFile) {
  const ScratchDir dir("extends_bad");
  const CellReadResult missing = ReadCellJsonFile(dir.Write("a.json", R"({"extends": "nope.json"})"));
  EXPECT_FALSE(missing.cell);
  EXPECT_TRUE(HasProblem(missing, "/extends", "cannot open")) << Dump(missing);
  dir.Write("b.json", R"({"extends": "c.json"})");
  dir.Write("c.json", R"({"extends": "b.json"})");
  const CellReadResult cycle = ReadCellJsonFile((dir.path / "b.json").string());
  EXPECT_FALSE(cycle.cell);
  EXPECT_TRUE(HasProblem(cycle, "/extends", "a cycle?")) << Dump(cycle);
  const CellReadResult text = ReadCellJson(R"({"extends": "default.json"})");
  EXPECT_TRUE(HasProblem(text, "/extends", "only when the cell is read from a file")) << Dump(text);
}

// cells/beam-jig.json (rc1 on its jig) is the default cell with a higher gantry z travel.
TEST(CellJsonTest, BeamJigCellIsTheDefaultWithAHigherGantry) {
  const CellReadResult jig = ReadCellJsonFile(std::string(REBARCELL_SOURCE_DIR) + "/cells/beam-jig.json");
  ASSERT_TRUE(jig.cell.has_value()) << Dump(jig);
  const CellReadResult def = ReadCellJson(DefaultText());
  ASSERT_TRUE(def.cell.has_value());
  EXPECT_EQ(jig.cell->name, "beam-jig");
  for (std::size_t r = 0; r < jig.cell->robots.size(); ++r) {
    EXPECT_DOUBLE_EQ(jig.cell->robots[r].gantry.axes[2].upper, 2.65);
    EXPECT_DOUBLE_EQ(def.cell->robots[r].gantry.axes[2].upper, 2.05);
    EXPECT_EQ(jig.cell->robots[r].home, def.cell->robots[r].home);
  }
}

}  // namespace
}  // namespace rebarcell::formats
