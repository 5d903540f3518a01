// RAPID MultiMove export: a structural checker reads the three generated modules back (balanced
// MODULE/ENDMODULE and PROC/ENDPROC, sync ids declared and matching across the tasks in the
// same order, \ID on every MoveAbsJ inside a sync section and none outside, the same \ID
// sequence in every task, joint values within the cell's limits, unused axes 9E9), and checks
// the moves against the program they come from.
#include "core/formats/rapid.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/core/formats/test_plans.h"

namespace rebarcell::formats {
namespace {

const kinematics::CellModel& Cell() {
  static const kinematics::CellModel cell = testing::LoadDefaultCell();
  return cell;
}

std::vector<model::RebarId> Ids(std::initializer_list<int> ids) {
  std::vector<model::RebarId> out;
  for (int i : ids) out.emplace_back(i);
  return out;
}

ProgramDocument TestProgram(std::initializer_list<int> ids) {
  ProgramBuildResult built = MakeProgram(testing::MakeTestPlanDocument(Cell(), Ids(ids)));
  for (const Problem& p : built.problems) ADD_FAILURE() << p.where << ": " << p.message;
  return *built.program;
}

// What the checker extracts from one task's module.
struct TaskTrace {
  std::vector<std::string> sync_events;  // "on rcOn1_1", "off rcOff1_1", "wait rcBar1", ...
  std::vector<std::vector<int>> section_ids;  // \ID values per sync section, in order
  std::vector<std::string> calls;             // integrator procedure calls, in order
  std::vector<std::array<double, 9>> targets;  // per MoveAbsJ: eax_a..c (mm), J1..J6 (deg)
  std::vector<std::string> errors;
};

std::string Trim(const std::string& s) {
  const auto a = s.find_first_not_of(' ');
  return a == std::string::npos ? "" : s.substr(a);
}

// Reads a generated module line by line and reports every structural error it finds.
TaskTrace CheckModule(const std::string& text, int robot, const kinematics::CellModel& cell) {
  TaskTrace t;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  int modules = 0, module_depth = 0, proc_depth = 0;
  bool in_sync = false;
  std::set<std::string> declared, procs;
  std::vector<std::string> called;
  const std::regex decl(R"(^VAR syncident (\w+);$)");
  const std::regex on(R"(^SyncMoveOn (\w+), rcAllTasks;$)");
  const std::regex off(R"(^SyncMoveOff (\w+);$)");
  const std::regex wait(R"(^WaitSyncTask (\w+), rcAllTasks;$)");
  const std::regex move(
      R"(^MoveAbsJ \[\[([-0-9.,]+)\],\[([-0-9.,]+),9E9,9E9,9E9\]\]( \\ID:=(\d+))?, (rcToStart|rcTimed \\T:=([0-9.]+)), (fine|z0), (\w+);$)");
  const std::regex call(
      R"(^(RcCloseGripper|RcOpenGripper|RcTie \d+|RcBarStart \d+|RcBarDone \d+);.*$)");
  const std::regex local_call(R"(^(RcBar\d+);$)");
  const std::regex proc(R"(^PROC (\w+)\(\)$)");
  const std::string tool = robot == 1 ? "rcTyingTool" : "rcGripper";
  auto err = [&](const std::string& m) {
    t.errors.push_back("T_ROB" + std::to_string(robot + 1) + " line " + std::to_string(line_no) +
                       ": " + m);
  };
  while (std::getline(in, line)) {
    ++line_no;
    const std::string s = Trim(line);
    if (s.empty() || s[0] == '!') continue;
    std::smatch m;
    if (s.rfind("MODULE ", 0) == 0) {
      ++modules;
      if (module_depth++ != 0) err("nested MODULE");
    } else if (s == "ENDMODULE") {
      if (--module_depth != 0) err("ENDMODULE without MODULE");
      if (proc_depth != 0) err("ENDMODULE inside a PROC");
    } else if (std::regex_match(s, m, local_call)) {
      called.push_back(m[1]);
    } else if (s.rfind("PROC ", 0) == 0) {
      if (std::regex_match(s, m, proc)) procs.insert(m[1]); else err("PROC line: " + s);
      if (proc_depth++ != 0) err("nested PROC");
      if (module_depth != 1) err("PROC outside the module");
    } else if (s == "ENDPROC") {
      if (--proc_depth != 0) err("ENDPROC without PROC");
      if (in_sync) err("ENDPROC inside a sync section");
    } else if (std::regex_match(s, m, decl)) {
      if (proc_depth) err("declaration inside a PROC");
      declared.insert(m[1]);
    } else if (std::regex_match(s, m, on)) {
      if (in_sync) err("SyncMoveOn inside a sync section");
      if (!declared.count(m[1])) err("undeclared syncident " + m[1].str());
      in_sync = true;
      t.sync_events.push_back("on " + m[1].str());
      t.section_ids.emplace_back();
    } else if (std::regex_match(s, m, off)) {
      if (!in_sync) err("SyncMoveOff outside a sync section");
      if (!declared.count(m[1])) err("undeclared syncident " + m[1].str());
      in_sync = false;
      t.sync_events.push_back("off " + m[1].str());
    } else if (std::regex_match(s, m, wait)) {
      if (in_sync) err("WaitSyncTask inside a sync section");
      if (!declared.count(m[1])) err("undeclared syncident " + m[1].str());
      t.sync_events.push_back("wait " + m[1].str());
    } else if (s.rfind("MoveAbsJ", 0) == 0) {
      if (!std::regex_match(s, m, move)) {
        err("MoveAbsJ not in the expected form: " + s);
        continue;
      }
      if (!in_sync) err("MoveAbsJ outside a sync section");
      if (!m[3].matched) err("MoveAbsJ inside a sync section without \\ID");
      if (m[8] != tool) err("wrong tool " + m[8].str());
      if (m[6].matched && !(std::stod(m[6]) > 0.0)) err("\\T must be positive");
      if (in_sync && m[3].matched) t.section_ids.back().push_back(std::stoi(m[4]));
      std::array<double, 9> v{};
      std::vector<double> arm, eax;
      auto split = [](const std::string& list, std::vector<double>& out) {
        std::stringstream ss(list);
        std::string item;
        while (std::getline(ss, item, ',')) out.push_back(std::stod(item));
      };
      split(m[1].str(), arm);
      split(m[2].str(), eax);
      if (arm.size() != 6 || eax.size() != 3) {
        err("jointtarget needs 6 arm joints and 3 gantry axes");
        continue;
      }
      for (int k = 0; k < 3; ++k) v[static_cast<std::size_t>(k)] = eax[static_cast<std::size_t>(k)];
      for (int k = 0; k < 6; ++k) v[static_cast<std::size_t>(3 + k)] = arm[static_cast<std::size_t>(k)];
      // Within the cell's limits, in the file's units (mm, degrees).
      for (int k = 0; k < 9; ++k) {
        const kinematics::JointLimits& l =
            cell.joint_limits()[static_cast<std::size_t>(planning::RobotOffset(robot) + k)];
        const double scale = k < 3 ? 1000.0 : 180.0 / std::numbers::pi;
        const double x = v[static_cast<std::size_t>(k)];
        if (x < l.lower * scale || x > l.upper * scale) {
          err(cell.joint_name(planning::RobotOffset(robot) + k) + " = " + std::to_string(x) +
              " outside the cell's limits");
        }
      }
      t.targets.push_back(v);
    } else if (std::regex_match(s, m, call)) {
      if (in_sync) err("tool procedure called inside a sync section");
      t.calls.push_back(s.substr(0, s.find(';')));
    } else if (s.rfind("PERS ", 0) == 0 || s.rfind("CONST ", 0) == 0) {
      if (proc_depth) err("data declaration inside a PROC");
    } else {
      err("unexpected line: " + s);
    }
  }
  for (const std::string& c : called) {
    if (!procs.count(c)) err("call of a procedure the module does not define: " + c);
  }
  if (!procs.count("main")) err("no PROC main()");
  if (modules != 1) err("expected one MODULE, got " + std::to_string(modules));
  if (module_depth != 0 || proc_depth != 0) err("unbalanced MODULE/PROC at the end");
  if (in_sync) err("sync section open at the end");
  return t;
}

TEST(Rapid, ModulesPassTheStructuralCheck) {
  const ProgramDocument prog = TestProgram({5, 2, 9});
  const RapidExport ex = WriteRapid(prog, Cell());
  for (const Problem& p : ex.problems) ADD_FAILURE() << p.where << ": " << p.message;
  ASSERT_EQ(ex.files.size(), 4u);
  EXPECT_EQ(ex.files[3].file_name, "README.md");
  EXPECT_NE(ex.files[3].text.find("RcTie(num tie_id)"), std::string::npos);
  std::vector<TaskTrace> traces;
  for (int r = 0; r < 3; ++r) {
    EXPECT_EQ(ex.files[static_cast<std::size_t>(r)].task, "T_ROB" + std::to_string(r + 1));
    EXPECT_EQ(ex.files[static_cast<std::size_t>(r)].file_name,
              "T_ROB" + std::to_string(r + 1) + ".mod");
    traces.push_back(CheckModule(ex.files[static_cast<std::size_t>(r)].text, r, Cell()));
    for (const std::string& e : traces.back().errors) ADD_FAILURE() << e;
  }
  // The same sync events and \ID sequences in the same order in all three tasks.
  for (int r = 1; r < 3; ++r) {
    EXPECT_EQ(traces[static_cast<std::size_t>(r)].sync_events, traces[0].sync_events) << r;
    EXPECT_EQ(traces[static_cast<std::size_t>(r)].section_ids, traces[0].section_ids) << r;
  }
  // Every sync id used once; \ID increasing within each section.
  std::set<std::string> unique(traces[0].sync_events.begin(), traces[0].sync_events.end());
  EXPECT_EQ(unique.size(), traces[0].sync_events.size());
  for (const auto& ids : traces[0].section_ids) {
    EXPECT_FALSE(ids.empty());
    EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end()));
    EXPECT_EQ(std::set<int>(ids.begin(), ids.end()).size(), ids.size());
  }
  // One WaitSyncTask per bar boundary (and one at the end); sections: a bar has 6 (split by
  // close, tie, tie, open, open).
  const auto waits = std::count_if(traces[0].sync_events.begin(), traces[0].sync_events.end(),
                                   [](const std::string& e) { return e.rfind("wait", 0) == 0; });
  EXPECT_EQ(waits, 4);
  EXPECT_EQ(traces[0].section_ids.size(), 3u * 6u);
  // Tool calls per task, in program order.
  EXPECT_EQ(traces[1].calls, (std::vector<std::string>{"RcTie 100", "RcTie 101", "RcTie 102",
                                                       "RcTie 103", "RcTie 104", "RcTie 105"}));
  const std::vector<std::string> bar_calls_1 = {"RcBarStart 5", "RcCloseGripper", "RcOpenGripper",
                                                "RcBarDone 5"};
  ASSERT_GE(traces[0].calls.size(), 4u);
  EXPECT_EQ(std::vector<std::string>(traces[0].calls.begin(), traces[0].calls.begin() + 4),
            bar_calls_1);
  EXPECT_EQ(traces[2].calls.size(), 6u);  // close + open per bar
}

// The program hash a caller passes (ExportPrograms: the one it just wrote) gives the same files
// as the one WriteRapid computes itself; the modules and the README name it.
TEST(Rapid, AGivenProgramHashGivesTheSameFiles) {
  const ProgramDocument prog = TestProgram({5, 2});
  const RapidExport computed = WriteRapid(prog, Cell());
  RapidOptions options;
  options.program_hash = ProgramContentHash(prog);
  const RapidExport given = WriteRapid(prog, Cell(), options);
  ASSERT_EQ(computed.files.size(), 4u);
  ASSERT_EQ(given.files.size(), computed.files.size());
  for (std::size_t i = 0; i < computed.files.size(); ++i) {
    EXPECT_EQ(given.files[i].text, computed.files[i].text) << computed.files[i].file_name;
    EXPECT_NE(computed.files[i].text.find(options.program_hash), std::string::npos) << computed.files[i].file_name;
  }
}

TEST(Rapid, TargetsAreTheProgramsSamplesInDegreesAndMillimetres) {
  const ProgramDocument prog = TestProgram({0});
  const RapidExport ex = WriteRapid(prog, Cell());
  ASSERT_TRUE(ex.problems.empty());
  const TaskTrace t = CheckModule(ex.files[2].text, 2, Cell());
  ASSERT_TRUE(t.errors.empty());
  // The distinct consecutive configurations of the program, robot 3's 9 joints.
  std::vector<planning::CellQ> distinct;
  for (const ProgramStep& s : prog.bars[0].steps) {
    for (const planning::CellQ& q : s.q) {
      if (distinct.empty() || (q - distinct.back()).cwiseAbs().maxCoeff() > 1e-9) {
        distinct.push_back(q);
      }
    }
  }
  ASSERT_EQ(t.targets.size(), distinct.size());
  for (std::size_t i = 0; i < distinct.size(); ++i) {
    for (int k = 0; k < 9; ++k) {
      const double si = distinct[i][planning::RobotOffset(2) + k];
      const double expected = k < 3 ? si * 1000.0 : si * 180.0 / std::numbers::pi;
      EXPECT_NEAR(t.targets[i][static_cast<std::size_t>(k)], expected, k < 3 ? 0.005 : 5e-5)
          << "move " << i << " joint " << k;
    }
  }
  // Move times: \T sum equals the bar's motion time (tool steps take none in RAPID).
  double total = 0.0;
  const std::regex tt(R"(\\T:=([0-9.]+))");
  const std::string& text = ex.files[0].text;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), tt); it != std::sregex_iterator();
       ++it) {
    total += std::stod((*it)[1]);
  }
  double moving = 0.0;
  for (const ProgramStep& s : prog.bars[0].steps) {
    if (s.kind == ProgramStepKind::kTie) moving -= s.t_end_s - s.t_start_s;
  }
  moving += prog.bars[0].steps.back().t_end_s - prog.bars[0].steps.front().t_start_s;
  EXPECT_NEAR(total, moving, 1e-4 * static_cast<double>(t.targets.size()));
}

TEST(Rapid, RefusesValuesOutsideTheLimitsAndAnotherCellsJoints) {
  ProgramDocument prog = TestProgram({0, 1});
  prog.bars[1].steps[4].q[2][planning::RobotOffset(1) + 4] = 3.0;  // J2 of robot 2: 172 deg
  RapidExport ex = WriteRapid(prog, Cell());
  EXPECT_TRUE(ex.files.empty());
  ASSERT_FALSE(ex.problems.empty());
  EXPECT_EQ(ex.problems[0].where, "/bars/1/steps/4/trajectory/systems/1/4");
  EXPECT_NE(ex.problems[0].message.find("robot_2"), std::string::npos) << ex.problems[0].message;

  prog = TestProgram({0});
  prog.joint_names[0] = "left.x";
  ex = WriteRapid(prog, Cell());
  EXPECT_TRUE(ex.files.empty());
  ASSERT_FALSE(ex.problems.empty());
  EXPECT_EQ(ex.problems[0].where, "/systems/0/joints/0/name");

  // A jump with no time for it.
  prog = TestProgram({0});
  prog.bars[0].steps[0].t_s[3] = prog.bars[0].steps[0].t_s[2];
  ex = WriteRapid(prog, Cell());
  EXPECT_TRUE(ex.files.empty());
  ASSERT_FALSE(ex.problems.empty());
  EXPECT_EQ(ex.problems[0].where, "/bars/0/steps/0/trajectory/t_s/3");
}

TEST(Rapid, ValuesAtALimitAreRoundedInwards) {
  ProgramDocument prog = TestProgram({0});
  const int j = planning::RobotOffset(0) + 3;  // J1 of robot 1
  const double upper = Cell().joint_limits()[static_cast<std::size_t>(j)].upper;
  for (ProgramStep& st : prog.bars[0].steps) {
    for (planning::CellQ& q : st.q) q[j] = upper;  // exactly at the limit, the whole bar
  }
  const RapidExport ex = WriteRapid(prog, Cell());
  ASSERT_TRUE(ex.problems.empty());
  const TaskTrace t = CheckModule(ex.files[0].text, 0, Cell());
  for (const std::string& e : t.errors) ADD_FAILURE() << e;
}

}  // namespace
}  // namespace rebarcell::formats
