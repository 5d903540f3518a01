// Per-bar outcomes in planning progress: every bar a planning job finishes is in exactly one of
// its job.progress events ("bars_finished"), with the status, reason and reuse the plan's report
// gives it, and the last progress event comes before the job's terminal event.
//
// The cage is a REAL one planned by the real planner: the four B bars of the generated `mini`
// mat (B-2..B-4 plan by path reuse from B-1) and a copy of B-1 lifted 1.5 m above the table,
// which no robot reaches (it fails with no_place_configuration in a fraction of a second).
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <thread>

#include "api/job_runner.h"
#include "api/planning_job.h"
#include "core/formats/cage_json.h"
#include "core/model/reference_cages.h"
#include "tests/api/api_test_util.h"
#include "tests/api/small_cage.h"

namespace rebarcell::api {
namespace {

using testing::ApiFixture;
using json = nlohmann::json;

// mini's B bars (ids 0..3, no ties: they lie on the table) and "B-9", bar 0 lifted by 1.5 m.
std::string BarsWithAnUnreachableOne() {
  json cage = json::parse(formats::WriteCageJson(model::GenerateReferenceCage("mini")));
  json& sup = cage["supplementary"];
  json bars = json::array();
  for (const json& b : cage["bars"]) {
    if (b["mark"].get<std::string>().rfind("B-", 0) == 0) bars.push_back(b);
  }
  json lifted = bars[0];
  lifted["id"] = 7;
  lifted["mark"] = "B-9";
  lifted["X_CageRebar"]["xyz_m"][2] = lifted["X_CageRebar"]["xyz_m"][2].get<double>() + 1.5;
  bars.push_back(lifted);
  cage["bars"] = bars;
  auto keep = [](json& list) {
    json out = json::array();
    for (const json& e : list) {
      if (e["bar"].get<int>() < 4) out.push_back(e);
    }
    list = out;
  };
  keep(sup["grips"]);
  keep(sup["tie_instructions"]);
  json copies = json::array();
  for (const json& g : sup["grips"]) {
    if (g["bar"] == 0) {
      json c = g;
      c["bar"] = 7;
      copies.push_back(c);
    }
  }
  for (const json& c : copies) sup["grips"].push_back(c);
  sup["tie_instructions"].push_back({{"bar", 7}, {"tie_order", json::array()}, {"releases", json::array()}});
  sup["ties"] = json::array();
  sup["installation_order"] = {0, 1, 2, 3, 7};
  cage["name"] = "mini-b-and-unreachable";
  return cage.dump();
}

class PlanningProgressTest : public ApiFixture {};

TEST_F(PlanningProgressTest, EveryFinishedBarIsInExactlyOneProgressEventBeforeTheOutcome) {
  auto r = Call("POST", "/api/v1/cages?name=five", engineer_, BarsWithAnUnreachableOne());
  ASSERT_EQ(r.status, 201) << r.body;
  const std::int64_t cage = Json(r)["id"];
  r = Call("POST", "/api/v1/cages/" + std::to_string(cage) + "/plans", engineer_, R"({"seed":0,"threads":2})");
  ASSERT_EQ(r.status, 202) << r.body;
  const std::int64_t job = Json(r)["id"];

  JobRunnerOptions o;
  o.cell_document = testing::DefaultCellJson();
  JobRunner runner(*store_, service_->metrics(), o);
  ASSERT_EQ(runner.RunNext("test-worker", std::stop_token{}), RunOutcome::kSucceeded);

  const json job_body = Json(Call("GET", "/api/v1/jobs/" + std::to_string(job), viewer_));
  const json plan = Json(Call("GET", "/api/v1/plans/" + std::to_string(job_body["plan_id"].get<std::int64_t>()), viewer_));
  const json& report = plan["report"];
  ASSERT_EQ(report["bars_total"], 5);
  ASSERT_EQ(report["bars_failed"], 1) << report.dump();

  // The job's events, in seq order.
  const auto events = store_->ReadEventsAfter(storage::EventSeq(0), {"job"}, 1000).value();
  std::map<std::int64_t, json> seen;  // bar id -> its bars_finished entry
  std::int64_t last_progress_seq = 0, terminal_seq = 0, previous_done = 0;
  for (const auto& e : events) {
    if (e.entity != "job/" + std::to_string(job)) continue;
    const json p = json::parse(e.payload);
    if (p["type"] == "job.succeeded") terminal_seq = e.seq.value();
    if (p["type"] != "job.progress") continue;
    EXPECT_EQ(terminal_seq, 0) << "a progress event after the job's outcome";
    last_progress_seq = e.seq.value();
    ASSERT_TRUE(p.contains("bars_finished") && p["bars_finished"].is_array()) << p.dump();
    // done counts exactly the bars finished so far.
    EXPECT_EQ(p["done"].get<std::int64_t>(), previous_done + static_cast<std::int64_t>(p["bars_finished"].size())) << p.dump();
    previous_done = p["done"];
    EXPECT_EQ(p["total"], 5);
    for (const json& b : p["bars_finished"]) {
      EXPECT_TRUE(seen.emplace(b["bar"].get<std::int64_t>(), b).second) << "bar reported twice: " << b.dump();
    }
  }
  ASSERT_GT(terminal_seq, 0);
  EXPECT_GT(terminal_seq, last_progress_seq);
  EXPECT_EQ(previous_done, 5);
  // Each bar exactly as the report says it.
  ASSERT_EQ(seen.size(), 5u);
  for (const json& b : report["bars"]) {
    const std::int64_t id = b["bar"];
    ASSERT_TRUE(seen.count(id)) << "bar " << id << " never reported";
    const json& f = seen[id];
    SCOPED_TRACE(f.dump());
    EXPECT_EQ(f["mark"], b["mark"]);
    EXPECT_EQ(f["status"], b["status"]);
    EXPECT_EQ(f["message"], b.value("reason", std::string()));
    EXPECT_EQ(f["reused"], b.contains("reused_from"));
  }
  EXPECT_EQ(seen[7]["status"], "no_place_configuration");
  EXPECT_NE(seen[7]["message"].get<std::string>().find("no valid configuration"), std::string::npos);
  EXPECT_EQ(seen[0]["status"], "success");
  EXPECT_EQ(seen[0]["message"], "");
  int reused = 0;
  for (const auto& [id, f] : seen) reused += f["reused"].get<bool>() ? 1 : 0;
  EXPECT_GE(reused, 1) << "B-2..B-4 are twins of B-1";
}

// RunPlanning itself: a consumer that is slow (here: the first call takes 3 s, while the planner
// goes on) gets the bars finished meanwhile together in its next call, none lost, none repeated,
// and the last one before RunPlanning returns.
TEST_F(PlanningProgressTest, BarsFinishedWhileTheConsumerIsBusyComeTogetherInTheNextCall) {
  PlanningRequest request;
  request.cage_document = BarsWithAnUnreachableOne();
  request.params_json = R"({"seed":0,"threads":2})";
  request.cell_document = testing::DefaultCellJson();
  std::vector<std::vector<std::int64_t>> calls;
  std::int64_t last_done = 0;
  const PlanningResult result = RunPlanning(request, std::stop_token{}, [&](const PlanningProgress& p) {
    std::vector<std::int64_t> ids;
    for (const FinishedBar& b : p.bars_finished) ids.push_back(b.bar);
    calls.push_back(ids);
    last_done = p.bars_done;
    if (calls.size() == 1) std::this_thread::sleep_for(std::chrono::seconds(3));
  });
  ASSERT_EQ(result.status, PlanningResult::Status::kSucceeded) << result.error;
  EXPECT_EQ(last_done, 5);
  std::map<std::int64_t, int> count;
  std::size_t largest = 0;
  for (const auto& c : calls) {
    largest = std::max(largest, c.size());
    for (std::int64_t id : c) ++count[id];
  }
  EXPECT_EQ(count.size(), 5u);
  for (const auto& [id, n] : count) EXPECT_EQ(n, 1) << "bar " << id;
  EXPECT_GE(largest, 2u) << "the bars finished during the slow call arrive together";
}

}  // namespace
}  // namespace rebarcell::api
