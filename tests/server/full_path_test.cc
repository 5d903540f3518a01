// The full path over the wire, on a REAL plan: upload a cage (HTTP) → planning job run by the
// server's worker pool (the real planner and verifier) → progress events on the WebSocket
// stream → approval with the ETag (programs generated) → the cell pulls next-program and
// downloads the exact bytes → POST /executions → batched events (one resent) → events on the
// stream → the twin shows every bar tied. Then the same with a tie failure: the execution
// pauses, the engineer replans the rest, the replanned plan covers exactly the remaining bar and
// verifies, is approved, and the cell finishes the cage with it.
//
// The cage is the generated `mini` mat (7 bars, 11 ties), which plans completely and verifies in
// the default cell: no reference cage plans completely today (the lead's status board, 15:15).
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <set>
#include <thread>

#include "api/job_runner.h"
#include "core/formats/cage_json.h"
#include "core/formats/program_json.h"
#include "core/model/reference_cages.h"
#include "server/worker_pool.h"
#include "storage/sha256.h"
#include "tests/api/small_cage.h"  // DefaultCellJson
#include "tests/server/server_test_util.h"

namespace rebarcell::server {
namespace {

using testing::HttpClient;
using testing::HttpResult;
using testing::WsClient;
using json = nlohmann::json;

// The cage JSON of the generated mini mat, as a client uploads it.
std::string MiniCageJson() { return formats::WriteCageJson(model::GenerateReferenceCage("mini")); }

class FullPathTest : public testing::ServerFixture {
 protected:
  void Configure(ServerOptions&, api::ServiceOptions& service) override {
    service.cell_document = api::testing::DefaultCellJson();
  }
  void SetUp() override {
    StartServer();
    api::JobRunnerOptions ro;
    ro.cell_document = api::testing::DefaultCellJson();
    ro.lease = std::chrono::seconds(30);
    ro.heartbeat = std::chrono::seconds(5);
    runner_ = std::make_unique<api::JobRunner>(*store_, service_->metrics(), ro);
    pool_ = std::make_unique<WorkerPool>(*runner_, service_->hub(), 1, "test");
  }
  void TearDown() override {
    if (pool_) pool_->Stop();
    StopServer();
    pool_.reset();
    runner_.reset();
  }

  // Waits for a job to finish (the real planner: seconds).
  json WaitForJob(HttpClient& c, std::int64_t job) {
    json j;
    for (int i = 0; i < 600; ++i) {
      j = c.Send("GET", "/api/v1/jobs/" + std::to_string(job), viewer_).Json();
      if (j["state"] != "queued" && j["state"] != "running") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return j;
  }

  // Events (cell_seq from `seq_`) for every bar of a program: requested, picked, placed, its
  // ties, done; `fail_tie_of` names a bar whose first tie fails (and nothing after it is sent).
  std::vector<json> BuildEvents(const json& program, std::int64_t fail_tie_of = -1) {
    std::vector<json> ev = {{{"cell_seq", ++seq_}, {"kind", "program_accepted"}}};
    for (const json& bar : program["bars"]) {
      const std::int64_t id = bar["bar_id"];
      for (const char* k : {"bar_requested", "bar_picked", "bar_placed"}) ev.push_back({{"cell_seq", ++seq_}, {"kind", k}, {"bar", id}});
      for (const json& step : bar["steps"]) {
        if (step["kind"] != "tie") continue;
        if (id == fail_tie_of) {
          ev.push_back({{"cell_seq", ++seq_}, {"kind", "tie_failed"}, {"bar", id}, {"tie", step["tie_id"]}, {"message", "wire jammed"}});
          return ev;
        }
        ev.push_back({{"cell_seq", ++seq_}, {"kind", "tie_made"}, {"bar", id}, {"tie", step["tie_id"]}});
      }
      if (id == fail_tie_of) {  // no tie to fail: the bar is found displaced instead
        ev.push_back({{"cell_seq", ++seq_}, {"kind", "fault"}, {"bar", id}, {"message", "bar displaced"}});
        return ev;
      }
      ev.push_back({{"cell_seq", ++seq_}, {"kind", "bar_done"}, {"bar", id}});
    }
    ev.push_back({{"cell_seq", ++seq_}, {"kind", "program_complete"}});
    return ev;
  }

  // Plans the uploaded cage (job through the worker pool) and approves the plan with its ETag.
  // Returns the plan id.
  std::int64_t PlanAndApprove(HttpClient& c, const std::string& plans_target, const std::string& body) {
    auto r = c.Send("POST", plans_target, engineer_, body);
    EXPECT_EQ(r.status, 202) << r.body;
    const json job = WaitForJob(c, r.Json()["id"]);
    EXPECT_EQ(job["state"], "succeeded") << job.dump();
    const std::int64_t plan = job["plan_id"].is_number() ? job["plan_id"].get<std::int64_t>() : -1;
    r = c.Send("GET", "/api/v1/plans/" + std::to_string(plan), viewer_);
    EXPECT_EQ(r.status, 200);
    EXPECT_EQ(r.Json()["report"]["verified"], true) << r.Json()["report"].dump();
    r = c.Send("POST", "/api/v1/plans/" + std::to_string(plan) + "/approve", engineer_, "", {{"If-Match", r.Header("ETag")}});
    EXPECT_EQ(r.status, 200) << r.body;
    return plan;
  }

  // The cell's side: next-program, download and check the bytes, start the execution.
  std::pair<std::int64_t, json> PullAndStart(HttpClient& c, std::int64_t expected_plan) {
    auto r = c.Send("GET", "/api/v1/cells/cell-1/next-program?wait=5", cell1_);
    EXPECT_EQ(r.status, 200) << r.body;
    const json next = r.Json();
    EXPECT_EQ(next["plan_id"], expected_plan);
    auto bytes = c.Send("GET", next["links"]["program"].get<std::string>(), cell1_);
    EXPECT_EQ(storage::Sha256Hex(bytes.body), next["content_hash"]) << "the cell checks the hash of what it runs";
    const formats::ProgramReadResult program = formats::ReadProgramJson(bytes.body);
    EXPECT_TRUE(program.document.has_value()) << "the program's own content hash checks";
    r = c.Send("POST", "/api/v1/executions", cell1_, json{{"program_id", next["program_id"]}}.dump());
    EXPECT_EQ(r.status, 201) << r.body;
    return {r.Json()["id"].get<std::int64_t>(), json::parse(bytes.body)};
  }

  std::unique_ptr<api::JobRunner> runner_;
  std::unique_ptr<WorkerPool> pool_;
  std::int64_t seq_ = 0;
};

TEST_F(FullPathTest, UploadPlanApprovePullExecuteAndTheTwinFollows) {
  HttpClient c(port_);
  WsClient ws(port_, "/api/v1/stream?after=0&topics=job,plan,execution,twin", viewer_);
  ASSERT_EQ(ws.refused_status, 0);
  auto r = c.Send("POST", "/api/v1/cages?name=mini", engineer_, MiniCageJson());
  ASSERT_EQ(r.status, 201) << r.body;
  const std::int64_t cage = r.Json()["id"];
  const std::int64_t plan = PlanAndApprove(c, "/api/v1/cages/" + std::to_string(cage) + "/plans", R"({"seed":0})");
  ASSERT_GT(plan, 0);
  auto [execution, program] = PullAndStart(c, plan);
  ASSERT_EQ(program["bars"].size(), 7u);
  const std::vector<json> events = BuildEvents(program);
  // Two batches; the second is sent twice (a resend after a lost acknowledgement).
  const std::size_t half = events.size() / 2;
  const std::string target = "/api/v1/executions/" + std::to_string(execution) + "/events";
  const std::string first = json{{"events", std::vector<json>(events.begin(), events.begin() + half)}}.dump();
  const std::string second = json{{"events", std::vector<json>(events.begin() + half, events.end())}}.dump();
  r = c.Send("POST", target, cell1_, first);
  ASSERT_EQ(r.status, 200) << r.body;
  r = c.Send("POST", target, cell1_, second);
  ASSERT_EQ(r.status, 200) << r.body;
  r = c.Send("POST", target, cell1_, second);
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_TRUE(r.Json()["applied"].empty());
  EXPECT_EQ(r.Json()["duplicates"].size(), events.size() - half);

  // The twin: every bar tied with all its ties, the execution succeeded.
  const json twin = c.Send("GET", "/api/v1/cages/" + std::to_string(cage) + "/twin", viewer_).Json();
  ASSERT_EQ(twin["bars"].size(), 7u) << twin.dump();
  for (const json& b : twin["bars"]) {
    EXPECT_EQ(b["state"], "tied") << b.dump();
    EXPECT_EQ(b["ties_done"], b["ties_total"]);
  }
  EXPECT_EQ(twin["execution"]["state"], "succeeded");
  EXPECT_EQ(twin["execution"]["last_cell_seq"], seq_);

  // The stream saw it all, in seq order without gap: job progress, the plan, its approval, the
  // execution and a twin update per bar event.
  std::set<std::string> types;
  std::int64_t last = 0, progress_total = 0, twin_updates = 0;
  std::map<std::int64_t, int> bars_finished;  // bar id -> progress events naming it
  bool job_finished = false;
  for (int i = 0; i < 500; ++i) {
    auto m = ws.Next(std::chrono::seconds(2));
    if (!m) break;
    const json j = json::parse(*m);
    if (last != 0) {
      EXPECT_GT(j["seq"].get<std::int64_t>(), last);
    }
    last = j["seq"];
    const std::string type = j["data"].value("type", "");
    types.insert(type);
    if (type == "job.progress") {
      progress_total = j["data"]["total"];
      EXPECT_FALSE(job_finished) << "a progress event after job.succeeded";
      for (const json& b : j["data"]["bars_finished"]) {
        ++bars_finished[b["bar"].get<std::int64_t>()];
        EXPECT_EQ(b["status"], "success") << b.dump();
        EXPECT_EQ(b["message"], "");
      }
    }
    if (type == "job.succeeded") job_finished = true;
    if (type == "bar.updated" && j["data"]["execution_id"] == execution) ++twin_updates;
    if (type == "execution.succeeded") break;
  }
  EXPECT_EQ(progress_total, 7) << "planning progress (bars planned of total) is on the stream";
  EXPECT_TRUE(job_finished);
  EXPECT_EQ(bars_finished.size(), 7u) << "every bar's outcome is in the job's progress events";
  for (const auto& [bar, n] : bars_finished) EXPECT_EQ(n, 1) << "bar " << bar << " reported " << n << " times";
  for (const char* t : {"job.progress", "plan.created", "plan.approved", "execution.started", "execution.accepted", "bar.updated", "execution.succeeded"}) {
    EXPECT_TRUE(types.count(t)) << t;
  }
  EXPECT_EQ(twin_updates, static_cast<std::int64_t>(events.size()) - 2) << "one per bar event, none for the resend";
  // Nothing more for the cell.
  EXPECT_EQ(c.Send("GET", "/api/v1/cells/cell-1/next-program", cell1_).status, 204);
}

TEST_F(FullPathTest, ATieFailurePausesAndTheReplannedRestIsBuilt) {
  HttpClient c(port_);
  auto r = c.Send("POST", "/api/v1/cages?name=mini", engineer_, MiniCageJson());
  ASSERT_EQ(r.status, 201) << r.body;
  const std::int64_t cage = r.Json()["id"];
  const std::int64_t plan = PlanAndApprove(c, "/api/v1/cages/" + std::to_string(cage) + "/plans", R"({"seed":0})");
  ASSERT_GT(plan, 0);
  auto [execution, program] = PullAndStart(c, plan);
  // The last bar fails (all before it are built): the rest is that bar.
  const std::int64_t second_bar = program["bars"].back()["bar_id"];
  r = c.Send("POST", "/api/v1/executions/" + std::to_string(execution) + "/events", cell1_,
             json{{"events", BuildEvents(program, second_bar)}}.dump());
  ASSERT_EQ(r.status, 200) << r.body;
  json ex = c.Send("GET", "/api/v1/executions/" + std::to_string(execution), viewer_).Json();
  ASSERT_EQ(ex["state"], "paused");
  EXPECT_EQ(ex["pause"]["bar"], second_bar);
  json twin = c.Send("GET", "/api/v1/cages/" + std::to_string(cage) + "/twin", viewer_).Json();
  EXPECT_EQ(twin["execution"]["state"], "paused");
  EXPECT_EQ(twin["summary"]["by_state"]["tied"], 6);
  EXPECT_EQ(twin["summary"]["by_state"]["failed"], 1);
  // Nothing new for the paused cell yet.
  EXPECT_EQ(c.Send("GET", "/api/v1/cells/cell-1/next-program", cell1_).status, 204);

  // Replan the rest: exactly the failed bar, verified; approved; the paused execution ends.
  const std::int64_t replanned =
      PlanAndApprove(c, "/api/v1/executions/" + std::to_string(execution) + "/replan", R"({"seed":0})");
  ASSERT_GT(replanned, 0);
  const json rp = c.Send("GET", "/api/v1/plans/" + std::to_string(replanned), viewer_).Json();
  ASSERT_EQ(rp["document"]["bars"].size(), 1u);
  EXPECT_EQ(rp["document"]["bars"][0]["bar_id"], second_bar);
  EXPECT_EQ(rp["report"]["bars_total"], 1);
  EXPECT_EQ(rp["report"]["replan"]["flagged"][0]["bar"], second_bar);
  ex = c.Send("GET", "/api/v1/executions/" + std::to_string(execution), viewer_).Json();
  EXPECT_EQ(ex["state"], "cancelled");
  EXPECT_EQ(ex["superseded_by_plan_id"], replanned);

  // The cell continues with it and finishes the cage.
  seq_ = 0;
  auto [execution2, program2] = PullAndStart(c, replanned);
  ASSERT_EQ(program2["bars"].size(), 1u);
  r = c.Send("POST", "/api/v1/executions/" + std::to_string(execution2) + "/events", cell1_,
             json{{"events", BuildEvents(program2)}}.dump());
  ASSERT_EQ(r.status, 200) << r.body;
  twin = c.Send("GET", "/api/v1/cages/" + std::to_string(cage) + "/twin", viewer_).Json();
  EXPECT_EQ(twin["summary"]["by_state"]["tied"], 7) << twin.dump();
  EXPECT_EQ(twin["execution"]["id"], execution2);
  EXPECT_EQ(twin["execution"]["state"], "succeeded");
  EXPECT_EQ(c.Send("GET", "/api/v1/cells/cell-1/next-program", cell1_).status, 204);
}

}  // namespace
}  // namespace rebarcell::server
