// End to end: the real rebarcell-server (child process on 127.0.0.1, temporary database) plans a
// small cage with the real planner, the plan is verified and approved, and rebarcell-cell builds
// it. The twin must end with every bar tied and the server must have applied every cell event
// exactly once (cell_seq 1..N, no gap, no duplicate), also when the cell's connection drops and
// the cell crashes in the middle, and when the server is killed with kill -9 during the build.
//
// The cages: rc1 on its beam jig (`rebarcell cage generate rc1 --variant jig`, 30 bars, 139 ties,
// planned in cells/beam-jig.json: docs/decisions.md "rc1 on a beam jig") is built once, with the
// cell's connection dropped and the cell crashed in the middle; the generated mat `mini` (7 bars,
// 11 ties), which plans in a few seconds, serves the other faults (server kill -9, a failed tie
// and the replanned rest), each of which plans its cage afresh.

#include "core/formats/program_json.h"
#include "tests/cell/cell_test_util.h"
#include "tools/rebarcell-cell/cell_runner.h"
#include "tools/rebarcell-cell/timeline.h"

namespace rebarcell::cell {
namespace {

using namespace testing;

// The program's last tie and its bar.
struct LastTieOf {
  std::optional<model::TieId> tie;
  model::RebarId bar;
};
LastTieOf LastTie(const formats::ProgramDocument& program) {
  LastTieOf out;
  for (const auto& b : program.bars)
    for (const auto& st : b.steps)
      if (st.kind == formats::ProgramStepKind::kTie) out = {st.tie, b.bar};
  return out;
}

class CellEndToEnd : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(std::filesystem::exists(kBin + "rebarcell-cell")) << "build rebarcell-cell first";
    db_ = dir_.File("rebarcell.db");
    engineer_ = CreateToken(dir_, db_, "engineer");
    viewer_ = CreateToken(dir_, db_, "viewer");
    cell_token_ = CreateToken(dir_, db_, "cell", "cell-1");
    std::string out;
    ASSERT_EQ(RunCommand({kBin + "rebarcell", "cage", "generate", "mini", "-o", dir_.File("mini.json")}, out, dir_.File("gen.log")), 0)
        << out;
    server_.emplace(dir_, db_, FreePort(), "default.json", dir_.File("access.log"));
    plan_ = PlanAndApprove(server_->port(), engineer_, dir_.File("mini.json"));
    ASSERT_GT(plan_.plan_id, 0);
    // The approved program, as the engineer sees it: its timeline gives the fault times.
    auto p = Http(server_->port(), "GET", "/api/v1/plans/" + std::to_string(plan_.plan_id) + "/program?format=json", engineer_);
    ASSERT_EQ(p.status, 200) << "no JSON program for the approved plan: " << p.body;
    auto read = formats::ReadProgramJson(p.body);
    ASSERT_TRUE(read.document) << "the server's program does not read";
    program_ = *read.document;
    duration_s_ = BuildTimeline(program_, {}).back().t_s;
    ASSERT_GT(duration_s_, 1.0);
  }

  std::vector<std::string> CellArgs(double time_scale, std::vector<std::string> extra = {}) const {
    std::vector<std::string> a = {kBin + "rebarcell-cell", "--server",     server_->url(),           "--token",
                                  cell_token_,             "--cell",       "cell-1",                 "--state-dir",
                                  dir_.File("cell-state"), "--time-scale", std::to_string(time_scale), "--once",
                                  "--backoff-max-s",       "1"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }

  // The twin after the build: every bar of the plan tied, the execution succeeded, and the
  // server applied cell_seq 1..N exactly once.
  void ExpectBuiltOnce(std::size_t min_events = 0) {
    auto t = Http(server_->port(), "GET", "/api/v1/cages/" + std::to_string(plan_.cage_id) + "/twin", viewer_);
    ASSERT_EQ(t.status, 200) << t.body;
    const json twin = json::parse(t.body);
    ExpectEveryBarTied(twin, program_.bars.size());
    ASSERT_TRUE(twin["execution"].is_object());
    const std::int64_t last = ExpectEachEventOnce(server_->port(), viewer_, twin);
    EXPECT_GT(last, static_cast<std::int64_t>(min_events ? min_events : 2 * program_.bars.size()));
  }

  std::string CellLog() const { return ReadText(dir_.File("cell.log")); }

  TempDir dir_;
  std::string db_, engineer_, viewer_, cell_token_;
  std::optional<ServerProcess> server_;
  ApprovedPlan plan_;
  formats::ProgramDocument program_;
  double duration_s_ = 0.0;
};

// rc1 on its jig, end to end, with every fault on one plan (planning the 30 bars once): the
// server plans them (seed 1, two threads), the plan is verified and approved. The cell builds it
// with its connection dropped at 30 % and a crash at 60 % of the program, restarts with the same
// state directory, and the program's last tie fails: the execution pauses there with every other
// bar tied. Replanning the rest gives a verified plan of exactly that bar; approved, the cell
// builds it while the server is killed with kill -9 and restarted. Every bar ends tied, 139 ties,
// and the server applied the cell events of the execution that completed exactly once.
TEST(CellEndToEndRc1, JigBuildsThroughADisconnectACrashAFailedTieAndAServerKill) {
  ASSERT_TRUE(std::filesystem::exists(kBin + "rebarcell-cell")) << "build rebarcell-cell first";
  TempDir dir;
  const std::string db = dir.File("rebarcell.db");
  const std::string engineer = CreateToken(dir, db, "engineer");
  const std::string viewer = CreateToken(dir, db, "viewer");
  const std::string cell_token = CreateToken(dir, db, "cell", "cell-1");
  std::string out;
  ASSERT_EQ(RunCommand({kBin + "rebarcell", "cage", "generate", "rc1", "--variant", "jig", "-o", dir.File("rc1-jig.json")}, out,
                       dir.File("gen.log")),
            0)
      << out;
  ServerProcess server(dir, db, FreePort(), "beam-jig.json");
  // A hang guard, not a performance check: planning rc1-jig takes about 100 s on two cores.
  const ApprovedPlan plan = PlanAndApprove(server.port(), engineer, dir.File("rc1-jig.json"), std::chrono::seconds(1800));
  ASSERT_GT(plan.plan_id, 0);
  ASSERT_EQ(plan.bars, 30) << plan.report.dump();
  auto p = Http(server.port(), "GET", "/api/v1/plans/" + std::to_string(plan.plan_id) + "/program?format=json", engineer);
  ASSERT_EQ(p.status, 200) << p.body;
  const auto read = formats::ReadProgramJson(p.body);
  ASSERT_TRUE(read.document);
  const formats::ProgramDocument& program = *read.document;
  ASSERT_EQ(program.bars.size(), 30u);
  const double duration_s = BuildTimeline(program, {}).back().t_s;
  const auto [last_tie, last_bar] = LastTie(program);
  ASSERT_TRUE(last_tie);
  auto cell_args = [&](const std::string& time_scale, std::vector<std::string> extra) {
    std::vector<std::string> a = {kBin + "rebarcell-cell", "--server", server.url(), "--token", cell_token, "--cell", "cell-1",
                                  "--state-dir", dir.File("cell-state"), "--time-scale", time_scale, "--once",
                                  "--backoff-max-s", "1"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  const std::string log = dir.File("cell.log");
  const std::vector<std::string> faults = {"--disconnect-at-s", std::to_string(0.3 * duration_s), "--disconnect-for-s", "1",
                                           "--crash-at-s",      std::to_string(0.6 * duration_s),
                                           "--fail-tie",        std::to_string(last_tie->value())};
  {
    Process cell(cell_args("400", faults), log);
    ASSERT_EQ(cell.Wait(std::chrono::seconds(120)), std::optional<int>(kExitCrashed)) << ReadText(log);
  }
  {
    Process again(cell_args("400", faults), log);
    ASSERT_EQ(again.Wait(std::chrono::seconds(120)), std::optional<int>(kExitStopped)) << ReadText(log);
  }
  EXPECT_NE(ReadText(log).find("connection dropped"), std::string::npos) << ReadText(log);
  EXPECT_NE(ReadText(log).find("resuming execution"), std::string::npos) << ReadText(log);

  const std::string twin_url = "/api/v1/cages/" + std::to_string(plan.cage_id) + "/twin";
  json twin = json::parse(Http(server.port(), "GET", twin_url, viewer).body);
  ASSERT_EQ(twin["execution"]["state"], "paused") << twin.dump();
  EXPECT_EQ(twin["execution"]["pause"]["kind"], "tie_failed") << twin.dump();
  EXPECT_EQ(twin["execution"]["pause"]["tie"], last_tie->value()) << twin.dump();
  ASSERT_EQ(twin["bars"].size(), 30u) << twin.dump();
  for (const auto& b : twin["bars"]) EXPECT_EQ(b["state"], b["bar"] == last_bar.value() ? "failed" : "tied") << b.dump();
  // The event stream of a paused execution has no final event to read up to, so its events are
  // checked by count: the server's last cell_seq is the number of events the cell sent (through
  // the dropped connection and the crash) and had acknowledged; the completed execution's are
  // checked one by one below.
  const std::int64_t last_seq = twin["execution"]["last_cell_seq"].get<std::int64_t>();
  EXPECT_GT(last_seq, 2 * 29 + 138);
  const std::string sent = " events sent, every one acknowledged";
  const std::string text = ReadText(log);
  const std::size_t at = text.rfind(sent);
  ASSERT_NE(at, std::string::npos) << text;
  const std::size_t from = text.find_last_of(' ', at - 1) + 1;
  EXPECT_EQ(std::stoll(text.substr(from, at - from)), last_seq) << text.substr(from, at - from + sent.size());

  // Replan the rest: exactly the failed bar, verified, approved.
  const std::int64_t paused = twin["execution"]["id"].get<std::int64_t>();
  auto job = Http(server.port(), "POST", "/api/v1/executions/" + std::to_string(paused) + "/replan", engineer,
                  R"({"seed":1,"threads":2})");
  ASSERT_EQ(job.status, 202) << job.body;
  const std::string job_url = "/api/v1/jobs/" + std::to_string(json::parse(job.body)["id"].get<std::int64_t>());
  const json j = WaitForJob(server.port(), engineer, job_url, std::chrono::seconds(900));
  ASSERT_EQ(j.value("state", ""), "succeeded") << j.dump();
  const std::string plan_url = "/api/v1/plans/" + std::to_string(j["plan_id"].get<std::int64_t>());
  auto replan = Http(server.port(), "GET", plan_url, engineer);
  const json report = json::parse(replan.body)["report"];
  ASSERT_EQ(report.value("verified", false), true) << report.dump();
  EXPECT_EQ(report["replan"]["bars"], json::array({last_bar.value()})) << report.dump();
  ASSERT_EQ(Http(server.port(), "POST", plan_url + "/approve", engineer, "", {{"If-Match", replan.Header("etag")}}).status, 200);

  // The cell builds the rest (in real time / 10, a few seconds); kill -9 the server once the bar
  // is under way, restart it: the cell resends what was not acknowledged.
  Process cell(cell_args("10", {}), log);
  bool started = false;
  for (int i = 0; i < 3000 && !started; ++i) {
    const json t = json::parse(Http(server.port(), "GET", twin_url, viewer).body, nullptr, false);
    if (t.is_object() && t.contains("bars"))
      for (const auto& b : t["bars"])
        started = started || (b["bar"] == last_bar.value() && b["state"] != "failed" && b["state"] != "approved");
    if (!started) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(started) << ReadText(log);
  server.KillNine();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  server.Start();
  ASSERT_EQ(cell.Wait(std::chrono::seconds(120)), std::optional<int>(kExitCompleted)) << ReadText(log);

  twin = json::parse(Http(server.port(), "GET", twin_url, viewer).body);
  EXPECT_EQ(ExpectEveryBarTied(twin, 30), 139);
  ASSERT_TRUE(twin["execution"].is_object()) << twin.dump();
  EXPECT_GT(ExpectEachEventOnce(server.port(), viewer, twin), 2);
}

// The access log's request lines ("GET /target") that contain `part`.
std::vector<std::string> Requests(const std::string& log, const std::string& part) {
  std::vector<std::string> out;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);) {
    if (line.find(part) != std::string::npos) out.push_back(line);
  }
  return out;
}

TEST_F(CellEndToEnd, BuildsEveryBarAndTheServerAppliesEachEventOnce) {
  const std::string program_path = "/api/v1/plans/" + std::to_string(plan_.plan_id) + "/program?format=json";
  const std::size_t downloads_before = Requests(ReadText(dir_.File("access.log")), "\"GET " + program_path).size();
  Process cell(CellArgs(100.0), dir_.File("cell.log"));
  const auto rc = cell.Wait(std::chrono::seconds(50));
  ASSERT_EQ(rc, std::optional<int>(kExitCompleted)) << CellLog();
  ExpectBuiltOnce();
  // The cell fetched the program's bytes once: one GET of links.program, and its long-polls
  // asked for the program without its content (content=none).
  const std::string log = ReadText(dir_.File("access.log"));
  EXPECT_EQ(Requests(log, "\"GET " + program_path).size(), downloads_before + 1) << log;
  const auto polls = Requests(log, "/next-program?");
  ASSERT_FALSE(polls.empty()) << log;
  for (const std::string& p : polls) EXPECT_NE(p.find("content=none"), std::string::npos) << p;
}

TEST_F(CellEndToEnd, DisconnectAndCrashInTheMiddleGiveTheSameEndStateAndNoDuplicate) {
  const double disconnect_at = 0.3 * duration_s_;
  const double crash_at = 0.6 * duration_s_;
  {
    Process cell(CellArgs(50.0, {"--disconnect-at-s", std::to_string(disconnect_at), "--disconnect-for-s", "1",
                                 "--crash-at-s", std::to_string(crash_at)}),
                 dir_.File("cell.log"));
    const auto rc = cell.Wait(std::chrono::seconds(50));
    ASSERT_EQ(rc, std::optional<int>(kExitCrashed)) << CellLog();
  }
  // The batch in flight when the connection dropped was applied and then resent: the server
  // recognised it.
  EXPECT_NE(CellLog().find("connection dropped"), std::string::npos) << CellLog();
  EXPECT_NE(CellLog().find("already applied"), std::string::npos) << CellLog();
  // Restarted with the same state directory (and the same options): it resumes where it was.
  Process again(CellArgs(50.0, {"--disconnect-at-s", std::to_string(disconnect_at), "--crash-at-s", std::to_string(crash_at)}),
                dir_.File("cell.log"));
  const auto rc = again.Wait(std::chrono::seconds(50));
  ASSERT_EQ(rc, std::optional<int>(kExitCompleted)) << CellLog();
  EXPECT_NE(CellLog().find("resuming execution"), std::string::npos) << CellLog();
  ExpectBuiltOnce();
}

TEST_F(CellEndToEnd, ServerKilledDuringTheBuildAndRestartedTheCellResendsAndTheTwinIsConsistent) {
  Process cell(CellArgs(40.0), dir_.File("cell.log"));
  // Wait until the build is under way (some bar picked), then kill -9 the server.
  bool started = false;
  for (int i = 0; i < 1000 && !started; ++i) {
    auto t = Http(server_->port(), "GET", "/api/v1/cages/" + std::to_string(plan_.cage_id) + "/twin", viewer_);
    const json twin = json::parse(t.body, nullptr, false);
    if (twin.is_object() && twin.contains("bars"))
      for (const auto& b : twin["bars"]) started = started || b["state"] != "approved";
    if (!started) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(started) << CellLog();
  server_->KillNine();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  server_->Start();
  const auto rc = cell.Wait(std::chrono::seconds(50));
  ASSERT_EQ(rc, std::optional<int>(kExitCompleted)) << CellLog();
  ExpectBuiltOnce();
}

TEST_F(CellEndToEnd, FailedTiePausesAndTheReplannedRestIsBuilt) {
  // The program's last tie fails: the cell reports it and stops, the server pauses the execution.
  const auto [last_tie, last_bar] = LastTie(program_);
  ASSERT_TRUE(last_tie);
  {
    Process cell(CellArgs(100.0, {"--fail-tie", std::to_string(last_tie->value())}), dir_.File("cell.log"));
    ASSERT_EQ(cell.Wait(std::chrono::seconds(50)), std::optional<int>(kExitStopped)) << CellLog();
  }
  const std::string twin_url = "/api/v1/cages/" + std::to_string(plan_.cage_id) + "/twin";
  json twin = json::parse(Http(server_->port(), "GET", twin_url, viewer_).body);
  ASSERT_EQ(twin["execution"]["state"], "paused") << twin.dump();
  EXPECT_EQ(twin["execution"]["pause"]["kind"], "tie_failed") << twin.dump();
  EXPECT_EQ(twin["execution"]["pause"]["tie"], last_tie->value()) << twin.dump();
  for (const auto& b : twin["bars"]) EXPECT_EQ(b["state"], b["bar"] == last_bar.value() ? "failed" : "tied") << b.dump();
  // Replan the rest: exactly the failed bar, verified, approved; the cell builds it.
  const std::int64_t paused = twin["execution"]["id"].get<std::int64_t>();
  auto job = Http(server_->port(), "POST", "/api/v1/executions/" + std::to_string(paused) + "/replan", engineer_,
                  R"({"seed":1,"threads":2})");
  ASSERT_EQ(job.status, 202) << job.body;
  const std::string job_url = "/api/v1/jobs/" + std::to_string(json::parse(job.body)["id"].get<std::int64_t>());
  const json j = WaitForJob(server_->port(), engineer_, job_url, std::chrono::seconds(120));
  ASSERT_EQ(j.value("state", ""), "succeeded") << j.dump();
  const std::string plan_url = "/api/v1/plans/" + std::to_string(j["plan_id"].get<std::int64_t>());
  auto plan = Http(server_->port(), "GET", plan_url, engineer_);
  const json report = json::parse(plan.body)["report"];
  ASSERT_EQ(report.value("verified", false), true) << report.dump();
  EXPECT_EQ(report["replan"]["bars"], json::array({last_bar.value()})) << report.dump();
  ASSERT_EQ(Http(server_->port(), "POST", plan_url + "/approve", engineer_, "", {{"If-Match", plan.Header("etag")}}).status, 200);
  Process cell(CellArgs(100.0), dir_.File("cell.log"));
  ASSERT_EQ(cell.Wait(std::chrono::seconds(50)), std::optional<int>(kExitCompleted)) << CellLog();
  ExpectBuiltOnce(3);
}

}  // namespace
}  // namespace rebarcell::cell
