// The cell simulator's parts without a server: the timeline of a real program (planned by
// `rebarcell plan` and exported by `rebarcell export --format program` from the generated cage
// `mini`, a 7-bar mat with 11 ties that plans completely), its faults, the rebuilt program
// bytes, the journal and the durable file.
#include <algorithm>
#include <nlohmann/json.hpp>

#include "core/formats/program_json.h"
#include "tests/cell/cell_test_util.h"
#include "tools/rebarcell-cell/durable_file.h"
#include "tools/rebarcell-cell/journal.h"
#include "tools/rebarcell-cell/random.h"
#include "tools/rebarcell-cell/timeline.h"

namespace rebarcell::cell {
namespace {

using namespace testing;

// Plans and exports the small cage once per process.
class CellSim : public ::testing::Test {
 protected:
  // The program is cached in build/test-artifacts/cell/ (ctest runs every test in its own
  // process): it is made again when build/bin/rebarcell (the generator, planner and exporter) is
  // newer.
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    const std::filesystem::path cache = std::filesystem::path(REBARCELL_BINARY_DIR) / "test-artifacts" / "cell";
    const std::filesystem::path cached = cache / "mini-program.json";
    std::error_code ec;
    const bool fresh = std::filesystem::exists(cached) &&
                       std::filesystem::last_write_time(cached) > std::filesystem::last_write_time(kBin + "rebarcell");
    if (!fresh) {
      std::string out;
      const std::string cage = dir_->File("mini.json");
      const std::string plan = dir_->File("plan.json");
      int rc = RunCommand({kBin + "rebarcell", "cage", "generate", "mini", "-o", cage}, out, dir_->File("gen.log"));
      ASSERT_EQ(rc, 0) << out;
      rc = RunCommand({kBin + "rebarcell", "plan", cage, "--seed", "1", "--threads", "2", "-o", plan}, out, dir_->File("plan.log"));
      ASSERT_EQ(rc, 0) << out;
      rc = RunCommand({kBin + "rebarcell", "export", plan, "--format", "program", "-o", dir_->File("export")}, out,
                      dir_->File("export.log"));
      ASSERT_EQ(rc, 0) << out;
      std::filesystem::create_directories(cache, ec);
      const std::filesystem::path tmp = cache / ("mini-program.json." + std::to_string(getpid()));
      std::filesystem::copy_file(dir_->File("export/program.json"), tmp, std::filesystem::copy_options::overwrite_existing);
      std::filesystem::rename(tmp, cached);
    }
    text_ = new std::string(ReadText(cached.string()));
    auto read = formats::ReadProgramJson(*text_);
    ASSERT_TRUE(read.document) << "the program " << cached << " does not read";
    program_ = new formats::ProgramDocument(*read.document);
  }
  static void TearDownTestSuite() {
    delete program_;
    delete text_;
    delete dir_;
  }
  void SetUp() override { ASSERT_NE(program_, nullptr); }

  static std::vector<SimEvent> Events(const std::vector<TimelineItem>& items) {
    std::vector<SimEvent> out;
    for (const auto& i : items)
      if (i.event) out.push_back(*i.event);
    return out;
  }
  static std::vector<model::TieId> ProgramTies() {
    std::vector<model::TieId> ties;
    for (const auto& b : program_->bars)
      for (const auto& s : b.steps)
        if (s.kind == formats::ProgramStepKind::kTie) ties.push_back(*s.tie);
    return ties;
  }

  static TempDir* dir_;
  static std::string* text_;
  static formats::ProgramDocument* program_;
};
TempDir* CellSim::dir_ = nullptr;
std::string* CellSim::text_ = nullptr;
formats::ProgramDocument* CellSim::program_ = nullptr;

TEST_F(CellSim, TimelineReportsEveryBarInOrderAndEndsWithProgramComplete) {
  const auto items = BuildTimeline(*program_, {});
  for (std::size_t i = 1; i < items.size(); ++i) EXPECT_LE(items[i - 1].t_s, items[i].t_s) << i;
  const auto events = Events(items);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.front().type, CellEventType::kProgramAccepted);
  EXPECT_EQ(events.back().type, CellEventType::kProgramComplete);
  std::size_t e = 1;
  for (const auto& bar : program_->bars) {
    std::vector<CellEventType> got;
    std::vector<model::TieId> ties;
    for (; e < events.size() && events[e].bar == std::optional<model::RebarId>(bar.bar); ++e) {
      got.push_back(events[e].type);
      if (events[e].tie) ties.push_back(*events[e].tie);
    }
    std::vector<model::TieId> program_ties;
    for (const auto& s : bar.steps)
      if (s.kind == formats::ProgramStepKind::kTie) program_ties.push_back(*s.tie);
    std::vector<CellEventType> expected = {CellEventType::kBarRequested, CellEventType::kBarPicked, CellEventType::kBarPlaced};
    for (std::size_t k = 0; k < program_ties.size(); ++k) expected.push_back(CellEventType::kTieMade);
    expected.push_back(CellEventType::kBarDone);
    EXPECT_EQ(got, expected) << "bar " << bar.bar.value();
    EXPECT_EQ(ties, program_ties) << "bar " << bar.bar.value();
  }
  EXPECT_EQ(e, events.size() - 1);
  // The simulated time covers the plan's cycle times plus delivery and gripper time.
  double cycle = 0.0;
  for (const auto& b : program_->bars) cycle += b.cycle_time_s;
  EXPECT_GE(items.back().t_s, cycle);
}

TEST_F(CellSim, FailedTieStopsTheExecutionThere) {
  const auto ties = ProgramTies();
  ASSERT_FALSE(ties.empty()) << "the small cage should have a tie";
  FaultOptions f;
  f.fail_ties = {ties.front().value()};
  const auto events = Events(BuildTimeline(*program_, f));
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events.back().type, CellEventType::kTieFailed);
  EXPECT_EQ(events.back().tie, std::optional<model::TieId>(ties.front()));
  EXPECT_EQ(events[events.size() - 2].type, CellEventType::kBarPlaced);  // the first tie follows its bar's placing
  for (const auto& e : events) EXPECT_NE(e.type, CellEventType::kProgramComplete);
  EXPECT_NE(events.back().reason.find("--fail-tie " + std::to_string(ties.front().value())), std::string::npos) << events.back().reason;
}

TEST_F(CellSim, FailTieProbabilityIsSeededAndAllOrNothingAtTheExtremes) {
  FaultOptions f;
  f.fail_tie_prob = 1.0;
  auto events = Events(BuildTimeline(*program_, f));
  EXPECT_EQ(events.back().type, CellEventType::kTieFailed);
  f.fail_tie_prob = 0.5;
  for (std::uint64_t seed = 1; seed < 20; ++seed) {
    f.seed = seed;
    const auto a = Events(BuildTimeline(*program_, f));
    const auto b = Events(BuildTimeline(*program_, f));
    ASSERT_EQ(a.size(), b.size()) << "seed " << seed;
    EXPECT_EQ(a.back().reason, b.back().reason) << "seed " << seed;
  }
}

TEST_F(CellSim, DisplacedBarIsAFaultAfterItsPlaceStep) {
  FaultOptions f;
  f.displace_bars = {program_->bars.front().bar.value()};
  const auto events = Events(BuildTimeline(*program_, f));
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events[events.size() - 2].type, CellEventType::kBarPlaced);
  EXPECT_EQ(events.back().type, CellEventType::kFault);
  EXPECT_EQ(events.back().bar, std::optional<model::RebarId>(program_->bars.front().bar));
  EXPECT_NE(events.back().reason.find("20.0 mm from its expected position"), std::string::npos) << events.back().reason;
}

TEST_F(CellSim, EstopPausesAndResumesAndShiftsTheRest) {
  const auto plain = BuildTimeline(*program_, {});
  FaultOptions f;
  f.estop_at_s = plain.back().t_s / 2;
  SimParams p;
  const auto stopped = BuildTimeline(*program_, f, p);
  ASSERT_EQ(stopped.size(), plain.size() + 2);
  EXPECT_DOUBLE_EQ(stopped.back().t_s, plain.back().t_s + p.estop_hold_s);
  auto estop = std::find_if(stopped.begin(), stopped.end(), [](const TimelineItem& i) { return i.event && i.event->type == CellEventType::kEstop; });
  ASSERT_NE(estop, stopped.end());
  EXPECT_DOUBLE_EQ(estop->t_s, *f.estop_at_s);
  ASSERT_TRUE(std::next(estop)->event);
  EXPECT_EQ(std::next(estop)->event->type, CellEventType::kResumed);
  EXPECT_DOUBLE_EQ(std::next(estop)->t_s, *f.estop_at_s + p.estop_hold_s);
}

TEST_F(CellSim, JointsFollowTheTrajectorySamples) {
  for (const auto& s : program_->bars.front().steps) {
    if (s.kind != formats::ProgramStepKind::kMove || s.t_s.size() < 2 || !(s.t_s[1] > s.t_s[0])) continue;
    EXPECT_LT((*JointsAt(s, s.t_s.front() - 1.0) - s.q.front()).norm(), 1e-12);
    EXPECT_LT((*JointsAt(s, s.t_s.back() + 1.0) - s.q.back()).norm(), 1e-12);
    const double mid = 0.5 * (s.t_s[0] + s.t_s[1]);
    EXPECT_LT((*JointsAt(s, mid) - 0.5 * (s.q[0] + s.q[1])).norm(), 1e-9);
    return;
  }
  FAIL() << "no move step with two distinct sample times";
}

TEST(CellJournal, RoundTripsAndIsWrittenDurably) {
  TempDir dir;
  Journal j;
  j.cell = "cell-1";
  j.execution_id = 7;
  j.program_id = 3;
  j.plan_id = 2;
  j.content_hash = "ab";
  j.kinds = {"bar_picked", "tie_done"};
  j.faults.seed = 9;
  j.faults.fail_ties = {4};
  j.faults.estop_at_s = 12.5;
  j.next_item = 41;
  j.sim_t_s = 33.25;
  j.next_cell_seq = 12;
  j.crash_done = true;
  j.pending.push_back({10, "bar_picked", 1, std::nullopt, "", 30.0});
  j.pending.push_back({11, "tie_done", 1, 5, "", 31.5});
  SaveJournal(dir.File(""), j);
  auto back = LoadJournal(dir.File(""));
  ASSERT_TRUE(back);
  EXPECT_EQ(JournalToJson(*back), JournalToJson(j));
  EXPECT_FALSE(std::filesystem::exists(dir.File("journal.json.tmp")));
  EXPECT_EQ(EventToJson(j.pending[1]), R"({"cell_seq":11,"kind":"tie_done","bar":1,"tie":5,"payload":{"sim_t_s":31.5}})");
  WriteFileDurably(dir.File("journal.json"), "{\"format\":\"other\"}");
  EXPECT_THROW(LoadJournal(dir.File("")), std::runtime_error);
  EXPECT_FALSE(ReadWholeFile(dir.File("absent")));
}

TEST(CellRandom, SplitMixIsReproducibleAndUniformInRange) {
  SplitMix64 a(42), b(42);
  for (int i = 0; i < 1000; ++i) {
    const double u = a.Uniform();
    EXPECT_EQ(u, b.Uniform());
    EXPECT_GE(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
  EXPECT_EQ(HashUniform(1, 2, 3), HashUniform(1, 2, 3));
  EXPECT_NE(HashUniform(1, 2, 3), HashUniform(1, 3, 2));
}

TEST(CellHttp, ParsesServerUrls) {
  std::string error;
  auto u = ParseHttpUrl("http://127.0.0.1:8080/", error);
  ASSERT_TRUE(u) << error;
  EXPECT_EQ(u->host, "127.0.0.1");
  EXPECT_EQ(u->port, 8080);
  EXPECT_EQ(u->prefix, "");
  u = ParseHttpUrl("http://cellhost/rebarcell", error);
  ASSERT_TRUE(u);
  EXPECT_EQ(u->port, 80);
  EXPECT_EQ(u->prefix, "/rebarcell");
  EXPECT_FALSE(ParseHttpUrl("https://x", error));
  EXPECT_NE(error.find("http://"), std::string::npos);
  EXPECT_FALSE(ParseHttpUrl("http://x:99999", error));
  EXPECT_FALSE(ParseHttpUrl("http://:80", error));
}

}  // namespace
}  // namespace rebarcell::cell
