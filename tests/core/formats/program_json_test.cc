// Program JSON: made from a (hand-made, time-parameterized) whole-cage plan; tool actions and
// expected bar states derived as documented; write -> read -> write byte-identical; refusals
// and reader problems with their JSON pointers.
#include "core/formats/program_json.h"

#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/geometry/random_generator.h"
#include "core/model/reference_cages.h"
#include "tests/core/formats/test_plans.h"

namespace rebarcell::formats {
namespace {

using testing::LoadDefaultCell;
using testing::MakeTestPlanDocument;

const kinematics::CellModel& Cell() {
  static const kinematics::CellModel cell = LoadDefaultCell();
  return cell;
}

std::vector<model::RebarId> Ids(std::initializer_list<int> ids) {
  std::vector<model::RebarId> out;
  for (int i : ids) out.emplace_back(i);
  return out;
}

bool HasProblemAt(const std::vector<Problem>& problems, const std::string& where) {
  return std::any_of(problems.begin(), problems.end(),
                     [&](const Problem& p) { return p.where == where; });
}

TEST(ProgramJson, TestPlansAreWithinTheCellsLimits) {
  const PlanDocument plan = MakeTestPlanDocument(Cell(), Ids({3, 1, 2}));
  for (const PlanJsonBar& b : plan.bars) {
    for (const PlanJsonSegment& s : b.segments) {
      for (const PlanJsonWaypoint& w : s.waypoints) {
        const auto violations = Cell().CheckState(w.q);
        EXPECT_TRUE(violations.empty()) << "bar " << b.bar.value() << " "
                                        << planning::FormatQ(w.q);
      }
    }
  }
}

TEST(ProgramJson, StepsToolActionsAndBarStatesFollowThePlan) {
  const PlanDocument plan = MakeTestPlanDocument(Cell(), Ids({3, 1}));
  const ProgramBuildResult built = MakeProgram(plan);
  for (const Problem& p : built.problems) ADD_FAILURE() << p.where << ": " << p.message;
  ASSERT_TRUE(built.program);
  const ProgramDocument& prog = *built.program;
  EXPECT_EQ(prog.plan_hash, PlanContentHash(plan));
  ASSERT_EQ(prog.bars.size(), 2u);
  EXPECT_EQ(prog.bars[0].bar, model::RebarId(3));
  EXPECT_EQ(prog.bars[1].bar, model::RebarId(1));

  const ProgramBar& bar = prog.bars[0];
  using K = ProgramStepKind;
  std::vector<K> kinds;
  for (const ProgramStep& s : bar.steps) kinds.push_back(s.kind);
  const std::vector<K> expected = {K::kMove,  K::kMove,        K::kCloseGripper, K::kCloseGripper,
                                   K::kMove,  K::kMove,        K::kMove,         K::kTie,
                                   K::kMove,  K::kMove,        K::kTie,          K::kMove,
                                   K::kOpenGripper, K::kMove,  K::kOpenGripper,  K::kMove,
                                   K::kMove};
  ASSERT_EQ(kinds, expected);
  EXPECT_EQ(bar.steps[2].robot, 0);
  EXPECT_EQ(bar.steps[3].robot, 2);
  EXPECT_EQ(bar.steps[7].tie, model::TieId(100));
  EXPECT_EQ(bar.steps[7].robot, 1);
  EXPECT_EQ(bar.steps[10].tie, model::TieId(101));
  EXPECT_DOUBLE_EQ(bar.steps[7].t_end_s - bar.steps[7].t_start_s, plan.timing.tie_dwell_s);
  EXPECT_EQ(bar.steps[12].robot, 0);
  EXPECT_EQ(bar.steps[14].robot, 2);

  // Expected bar states.
  EXPECT_EQ(bar.initial.phase, BarPhase::kInFixture);
  EXPECT_EQ(bar.steps[1].after.phase, BarPhase::kInFixture);
  EXPECT_EQ(bar.steps[3].after.held_by, (std::vector<model::RobotIndex>{0, 2}));
  EXPECT_EQ(bar.steps[3].after.phase, BarPhase::kHeld);
  EXPECT_EQ(bar.steps[4].after.phase, BarPhase::kHeld);
  EXPECT_EQ(bar.steps[5].after.phase, BarPhase::kInPlace);
  EXPECT_EQ(bar.steps[10].after.tied, (std::vector<model::TieId>{model::TieId(100), model::TieId(101)}));
  EXPECT_EQ(bar.steps[12].after.held_by, (std::vector<model::RobotIndex>{2}));
  EXPECT_TRUE(bar.steps.back().after.held_by.empty());
  EXPECT_EQ(bar.steps.back().after.phase, BarPhase::kInPlace);
  const PlanJsonWaypoint& last = plan.bars[0].segments.back().waypoints.back();
  EXPECT_EQ(bar.steps.back().after.xyz_m, last.bar_xyz_m);
  EXPECT_EQ(bar.steps.back().after.quat_wxyz, last.bar_quat_wxyz);
  EXPECT_EQ(bar.steps[4].after.xyz_m, plan.bars[0].segments[2].waypoints.back().bar_xyz_m);

  // Every plan waypoint appears once in the moves (the tie waypoint twice: before and after the
  // tie, the second time after the dwell); times never go backwards.
  std::size_t plan_waypoints = 0;
  for (const PlanJsonSegment& s : plan.bars[0].segments) plan_waypoints += s.waypoints.size();
  std::size_t samples = 0;
  double t = 0.0;
  for (const ProgramStep& s : bar.steps) {
    EXPECT_GE(s.t_start_s, t);
    EXPECT_GE(s.t_end_s, s.t_start_s);
    t = s.t_end_s;
    if (s.kind != K::kMove) continue;
    samples += s.t_s.size();
    EXPECT_EQ(s.t_s.front(), s.t_start_s);
    EXPECT_EQ(s.t_s.back(), s.t_end_s);
  }
  EXPECT_EQ(samples, plan_waypoints + 2);
  EXPECT_EQ(bar.steps[8].q.front(), bar.steps[6].q.back());
  EXPECT_DOUBLE_EQ(bar.steps[8].t_s.front(), bar.steps[6].t_s.back() + plan.timing.tie_dwell_s);
  EXPECT_NEAR(t, plan.bars[0].cycle_time_s, 1e-9);
}

TEST(ProgramJson, RoundTripFromACageGivesIdenticalBytes) {
  // The bars of a real reference cage, in its installation order: cage -> plan -> program ->
  // bytes -> program -> bytes.
  const model::Cage cage = model::GenerateReferenceCage("rc1");
  std::vector<model::RebarId> ids;
  if (cage.supplementary && !cage.supplementary->installation_order.empty()) {
    ids.assign(cage.supplementary->installation_order.begin(),
               cage.supplementary->installation_order.begin() + 4);
  } else {
    for (int i = 0; i < 4; ++i) ids.push_back(cage.bars[static_cast<std::size_t>(i)].id);
  }
  const PlanDocument plan = MakeTestPlanDocument(Cell(), ids, cage.name);
  const ProgramBuildResult built = MakeProgram(plan);
  ASSERT_TRUE(built.program);
  const std::string text = WriteProgramJson(*built.program);
  const ProgramReadResult read = ReadProgramJson(text);
  for (const Problem& p : read.problems) ADD_FAILURE() << p.where << ": " << p.message;
  ASSERT_TRUE(read.document);
  EXPECT_EQ(WriteProgramJson(*read.document), text);
  EXPECT_EQ(read.content_hash, ProgramContentHash(*built.program));
  std::string written_hash;
  EXPECT_EQ(WriteProgramJson(*built.program, &written_hash), text);
  EXPECT_EQ(written_hash, read.content_hash);  // the hash it wrote, without a second serialization
  const ProgramDocument& a = *built.program;
  const ProgramDocument& b = *read.document;
  EXPECT_EQ(b.plan_hash, a.plan_hash);
  EXPECT_EQ(b.cage_name, "rc1");
  EXPECT_EQ(b.joint_names, a.joint_names);
  ASSERT_EQ(b.bars.size(), a.bars.size());
  for (std::size_t i = 0; i < a.bars.size(); ++i) {
    EXPECT_EQ(b.bars[i].bar, ids[i]);
    ASSERT_EQ(b.bars[i].steps.size(), a.bars[i].steps.size());
    for (std::size_t s = 0; s < a.bars[i].steps.size(); ++s) {
      const ProgramStep& x = a.bars[i].steps[s];
      const ProgramStep& y = b.bars[i].steps[s];
      EXPECT_EQ(x.kind, y.kind);
      EXPECT_EQ(x.robot, y.robot);
      EXPECT_EQ(x.tie, y.tie);
      EXPECT_EQ(x.t_s, y.t_s);
      ASSERT_EQ(x.q.size(), y.q.size());
      for (std::size_t k = 0; k < x.q.size(); ++k) EXPECT_EQ(x.q[k], y.q[k]);  // bit-exact
      EXPECT_EQ(x.after.held_by, y.after.held_by);
      EXPECT_EQ(x.after.tied, y.after.tied);
      EXPECT_EQ(x.after.phase, y.after.phase);
      EXPECT_EQ(x.after.xyz_m, y.after.xyz_m);
    }
  }
  // The hash covers the trajectories.
  ProgramDocument changed = a;
  changed.bars[2].steps[4].q[3][20] += 1e-12;
  EXPECT_NE(ProgramContentHash(changed), ProgramContentHash(a));
}

TEST(ProgramJson, RefusesUnverifiedFailedAndInconsistentPlans) {
  PlanDocument plan = MakeTestPlanDocument(Cell(), Ids({0, 1, 2}));
  plan.report.verified = false;
  plan.bars[1].status = planning::PlanStatus::kNoFreePath;
  plan.bars[1].message = "robot 2 cannot reach tie 5";
  ProgramBuildResult r = MakeProgram(plan);
  EXPECT_FALSE(r.program);
  EXPECT_TRUE(HasProblemAt(r.problems, "/report/verified"));
  EXPECT_TRUE(HasProblemAt(r.problems, "/bars/1/status"));

  plan = MakeTestPlanDocument(Cell(), Ids({0, 1}));
  plan.bars[1].segments.erase(plan.bars[1].segments.begin() + 1);  // no grasp: release fails
  r = MakeProgram(plan);
  EXPECT_FALSE(r.program);
  EXPECT_TRUE(HasProblemAt(r.problems, "/bars/1/segments/5/robot")) << r.problems.size();

  plan = MakeTestPlanDocument(Cell(), Ids({0, 1}));
  plan.bars[0].segments.erase(plan.bars[0].segments.end() - 2);  // robot 3 never lets go
  r = MakeProgram(plan);
  EXPECT_FALSE(r.program);
  EXPECT_TRUE(HasProblemAt(r.problems, "/bars/0/segments"));

  plan = MakeTestPlanDocument(Cell(), Ids({4, 4}));
  EXPECT_TRUE(HasProblemAt(MakeProgram(plan).problems, "/bars/1/bar_id"));
  plan.bars.clear();
  EXPECT_TRUE(HasProblemAt(MakeProgram(plan).problems, "/bars"));
}

TEST(ProgramJson, EachTieIsMadeOnceAndAnUnmadeTieIsRefused) {
  // The planner may give several segments of one tie a dwell (the way in, the way out, the free
  // move towards it): the tie is made once, the other dwells are waits (a repeated sample).
  PlanDocument plan = MakeTestPlanDocument(Cell(), Ids({0}));
  PlanJsonBar& bar = plan.bars[0];
  ASSERT_EQ(bar.segments[4].kind, planning::SegmentKind::kTie);
  bar.segments.insert(bar.segments.begin() + 5, bar.segments[4]);  // tie 100 twice
  bar.segments.insert(bar.segments.begin() + 4, bar.segments[4]);
  bar.segments[4].tie_contact = false;  // a free move towards tie 100, with a dwell
  // Keep the times non-decreasing: shift everything after the original tie segment.
  double shift = 0.0;
  for (std::size_t s = 5; s < bar.segments.size(); ++s) {
    if (s == 5 || s == 6) shift += bar.segments[4].waypoints.back().t_s + bar.segments[4].dwell_s -
                                   bar.segments[4].waypoints.front().t_s;
    for (PlanJsonWaypoint& w : bar.segments[s].waypoints) w.t_s += shift;
  }
  const ProgramBuildResult r = MakeProgram(plan);
  for (const Problem& p : r.problems) ADD_FAILURE() << p.where << ": " << p.message;
  ASSERT_TRUE(r.program);
  std::vector<model::TieId> ties;
  std::size_t repeats = 0;
  for (const ProgramStep& s : r.program->bars[0].steps) {
    if (s.kind == ProgramStepKind::kTie) ties.push_back(*s.tie);
    for (std::size_t i = 1; i < s.q.size(); ++i) {
      if (s.q[i] == s.q[i - 1] && s.t_s[i] > s.t_s[i - 1]) ++repeats;
    }
  }
  EXPECT_EQ(ties, (std::vector<model::TieId>{model::TieId(100), model::TieId(101)}));
  EXPECT_EQ(repeats, 2u);  // the free move's dwell and the second segment's dwell at tie 100

  plan = MakeTestPlanDocument(Cell(), Ids({0}));
  plan.bars[0].segments[5].dwell_waypoint.reset();  // tie 101 never dwells
  const ProgramBuildResult r2 = MakeProgram(plan);
  EXPECT_FALSE(r2.program);
  ASSERT_TRUE(HasProblemAt(r2.problems, "/bars/0/segments"));
  EXPECT_NE(r2.problems[0].message.find("tie 101"), std::string::npos) << r2.problems[0].message;
}

TEST(ProgramJson, ReaderReportsEveryProblemWithItsPointer) {
  const ProgramBuildResult built = MakeProgram(MakeTestPlanDocument(Cell(), Ids({0, 1})));
  ASSERT_TRUE(built.program);
  std::string text = WriteProgramJson(*built.program);
  auto replace = [&](const std::string& from, const std::string& to) {
    const std::size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
  };
  replace("\"version\":1", "\"version\":2");
  replace("\"kind\":\"close_gripper\"", "\"kind\":\"wave\"");
  replace("\"kind\":\"tie\",\"segment\":null,\"motion\":null,\"robot\":2,\"tie_id\":100",
          "\"kind\":\"tie\",\"segment\":null,\"motion\":null,\"robot\":2,\"tie_id\":null");
  replace("\"phase\":\"held\"", "\"phase\":\"flying\"");
  replace("\"unit\":\"rad\"", "\"unit\":\"deg\"");
  replace("\"systems\":[[[", "\"systems\":[[[1,");
  const ProgramReadResult r = ReadProgramJson(text);
  EXPECT_FALSE(r.document);
  for (const char* where : {"/version", "/bars/0/steps/2/kind", "/bars/0/steps/7/tie_id",
                            "/bars/0/steps/2/after/phase", "/systems/0/joints/3/unit",
                            "/bars/0/steps/0/trajectory/systems/0/0", "/content_hash"}) {
    EXPECT_TRUE(HasProblemAt(r.problems, where)) << where;
  }
  for (const Problem& p : r.problems) EXPECT_FALSE(p.message.empty()) << p.where;

  // Times out of order and sample counts that do not match.
  text = WriteProgramJson(*built.program);
  replace("\"t_start_s\":", "\"t_start_s\":9");
  const ProgramReadResult r2 = ReadProgramJson(text);
  EXPECT_TRUE(HasProblemAt(r2.problems, "/bars/0/steps/0/trajectory/t_s/0"));

  EXPECT_FALSE(ReadProgramJson("").problems.empty());
  EXPECT_TRUE(HasProblemAt(ReadProgramJson("{}").problems, "/format"));
  EXPECT_FALSE(ReadProgramJson("{\"format\":1e400}").problems.empty());
}

TEST(ProgramJson, DamagedInputGivesProblemsNeverACrash) {
  const ProgramBuildResult built = MakeProgram(MakeTestPlanDocument(Cell(), Ids({0})));
  ASSERT_TRUE(built.program);
  const std::string text = WriteProgramJson(*built.program);
  for (std::size_t n = 0; n < text.size(); n += 97) {
    const ProgramReadResult r = ReadProgramJson(std::string_view(text).substr(0, n));
    EXPECT_FALSE(r.document) << "prefix " << n;
    EXPECT_FALSE(r.problems.empty()) << "prefix " << n;
  }
  // Every byte before the hash is covered: any change there is refused.
  const std::size_t hashed_end = text.find(",\"content_hash\"");
  geometry::RandomGenerator rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    std::string bad = text;
    const std::size_t at = static_cast<std::size_t>(rng.NextU64() % hashed_end);
    bad[at] = static_cast<char>(rng.NextU64() % 256);
    if (bad == text) continue;
    const ProgramReadResult r = ReadProgramJson(bad);
    EXPECT_FALSE(r.document) << "seed 11, trial " << trial << ", byte " << at;
  }
}

}  // namespace
}  // namespace rebarcell::formats
