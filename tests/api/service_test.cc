// The dispatcher without sockets: auth matrix, validation problems, planning jobs, approval with
// ETags, the cell's program/execution/event flow and the twin.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "api/job_runner.h"
#include "api/planning_job.h"
#include "api/problem_json.h"
#include "core/formats/cage_json.h"
#include "core/model/reference_cages.h"
#include "tests/api/api_test_util.h"

namespace rebarcell::api {
namespace {

using testing::ApiFixture;
using json = nlohmann::json;

class ServiceTest : public ApiFixture {
 protected:
  // A cage stored directly (the upload path is tested in upload_test.cc).
  storage::Cage MakeCage(int bars = 3) {
    storage::NewCageVersion v;
    v.media_type = "application/json";
    v.original = "{\"fixture\":true}";
    v.cage_document = "{\"fixture\":true}";
    v.import_report = "{}";
    v.bar_count = bars;
    return store_->CreateCage("fixture cage", v).value();
  }
  // A plan row inserted by the test itself: there is no planner in this build, so the approval
  // and cell flows are exercised on a stored fixture plan (never presented as a planner result).
  storage::Plan MakePlan(const storage::Cage& cage, int bars = 3, int ties = 2) {
    storage::NewPlan p;
    p.cage_version = cage.latest.id;
    p.document = "{\"test_fixture_plan\":true}";
    p.report = "{\"note\":\"inserted by the test\",\"verified\":true}";
    for (int i = 0; i < bars; ++i) p.bars.push_back({model::RebarId(i), ties});
    return store_->InsertPlan(p).value();
  }
};

std::string Fill(std::string pattern) {
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"{cage}", "1"}, {"{job}", "1"}, {"{plan}", "1"}, {"{execution}", "1"}, {"{cell}", "cell-1"}}) {
    for (auto p = pattern.find(from); p != std::string::npos; p = pattern.find(from)) pattern.replace(p, from.size(), to);
  }
  return pattern;
}

TEST_F(ServiceTest, AuthMatrixRoleTimesRoute) {
  const std::map<std::string, std::pair<std::string, std::optional<Role>>> principals = {
      {"none", {"", std::nullopt}},
      {"bad", {"rbc_0000000000000000000000000000000000000000000000000000000000000000", std::nullopt}},
      {"viewer", {viewer_, Role::kViewer}},
      {"engineer", {engineer_, Role::kEngineer}},
      {"cell", {cell1_, Role::kCell}}};
  for (const auto& route : Service::Routes()) {
    for (const auto& [who, p] : principals) {
      SCOPED_TRACE(route.method + " " + route.pattern + " as " + who);
      const auto r = Call(route.method, Fill(route.pattern), p.first, route.method == "POST" ? "{}" : "");
      EXPECT_TRUE(std::count(route.statuses.begin(), route.statuses.end(), r.status)) << "undocumented status " << r.status;
      if (route.roles.empty()) {
        EXPECT_NE(r.status, 401);
        EXPECT_NE(r.status, 403);
      } else if (!p.second) {
        EXPECT_EQ(r.status, 401);
        EXPECT_EQ(Header(r, "WWW-Authenticate"), "Bearer realm=\"rebarcell\"");
      } else if (std::count(route.roles.begin(), route.roles.end(), *p.second) == 0) {
        EXPECT_EQ(r.status, 403) << r.body;
      } else {
        EXPECT_NE(r.status, 401) << r.body;
        EXPECT_NE(r.status, 403) << r.body;
      }
      if (r.status >= 400) {
        EXPECT_EQ(Header(r, "Content-Type"), kProblemContentType);
        const auto body = Json(r);
        EXPECT_EQ(body["status"], r.status);
        EXPECT_TRUE(body.contains("type") && body.contains("title") && body.contains("detail"));
      }
    }
  }
}

TEST_F(ServiceTest, DevOpenActsWithoutTokenButStillChecksGivenTokens) {
  ServiceOptions o;
  o.dev_open = true;
  Open(o);
  auto r = Call("GET", "/api/v1/session", "");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(Json(r)["dev_open"], true);
  EXPECT_EQ(Call("GET", "/api/v1/cages", "rbc_bogus").status, 401);
  EXPECT_EQ(Call("GET", "/api/v1/cages", viewer_).status, 200);
}

TEST_F(ServiceTest, HealthzSaysWhetherTheServerIsDevOpen) {
  auto r = Call("GET", "/healthz", "");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(Json(r)["dev_open"], false);
  ServiceOptions o;
  o.dev_open = true;
  Open(o);
  EXPECT_EQ(Json(Call("GET", "/healthz", ""))["dev_open"], true);
}

TEST_F(ServiceTest, GeometryGivesEachBarItsTieCount) {
  const auto rc6 = model::GenerateReferenceCage("rc6");
  ASSERT_TRUE(rc6.supplementary.has_value());
  std::map<std::int64_t, int> expected;
  int total = 0;
  for (const auto& ti : rc6.supplementary->tie_instructions) {
    expected[ti.bar.value()] = static_cast<int>(ti.tie_order.size());
    total += static_cast<int>(ti.tie_order.size());
  }
  ASSERT_GT(total, 0);
  auto up = Call("POST", "/api/v1/cages?name=rc6", engineer_, formats::WriteCageJson(rc6));
  ASSERT_EQ(up.status, 201) << up.body;
  auto g = Call("GET", "/api/v1/cages/" + std::to_string(Json(up)["id"].get<int>()) + "/geometry", viewer_);
  ASSERT_EQ(g.status, 200) << g.body;
  const auto bars = Json(g)["bars"];
  ASSERT_EQ(bars.size(), rc6.bars.size());
  int seen = 0;
  for (const auto& b : bars) {
    ASSERT_TRUE(b.contains("ties")) << b.dump();
    EXPECT_EQ(b["ties"].get<int>(), expected[b["id"].get<std::int64_t>()]);
    seen += b["ties"].get<int>();
  }
  EXPECT_EQ(seen, total);
}

TEST_F(ServiceTest, UnknownRouteAndWrongMethodAreProblems) {
  auto r = Call("GET", "/api/v1/nothing", viewer_);
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(Header(r, "Content-Type"), kProblemContentType);
  r = Call("PUT", "/api/v1/cages", engineer_);
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(Header(r, "Allow"), "POST, GET");
}

TEST_F(ServiceTest, ValidationListsEveryProblemWithAPointer) {
  const auto body = R"({"events":[{"cell_seq":0,"kind":"bar_picked","bar":1},
                                  {"kind":"teleported","bar":-4},
                                  {"cell_seq":3,"kind":"tie_done","bar":2},
                                  {"cell_seq":4,"kind":"bar_failed","bar":2,"colour":"red"}]})";
  auto r = Call("POST", "/api/v1/executions/1/events", cell1_, body);
  ASSERT_EQ(r.status, 400) << r.body;
  std::set<std::string> pointers;
  const auto problem = Json(r);
  for (const auto& e : problem["errors"]) pointers.insert(e["pointer"].get<std::string>());
  EXPECT_EQ(pointers, (std::set<std::string>{"/events/0/cell_seq", "/events/1/kind", "/events/1/bar",
                                             "/events/1/cell_seq", "/events/2/tie", "/events/3/colour"}));
  r = Call("GET", "/api/v1/cages?limit=0&cursor=abc", viewer_);
  ASSERT_EQ(r.status, 400);
  EXPECT_EQ(Json(r)["errors"].size(), 2u);
  r = Call("GET", "/api/v1/cages/x1", viewer_);
  ASSERT_EQ(r.status, 400);
  EXPECT_EQ(Json(r)["errors"][0]["pointer"], "/path/cage");
}

TEST_F(ServiceTest, PlanningJobFailsHonestlyUntilThePlannerExists) {
  const auto cage = MakeCage();
  const std::string target = "/api/v1/cages/" + std::to_string(cage.id.value()) + "/plans";
  auto r = Call("POST", target, engineer_, R"({"seed":7})", {{"Idempotency-Key", "k-1"}});
  ASSERT_EQ(r.status, 202) << r.body;
  const auto job = Json(r);
  EXPECT_EQ(job["state"], "queued");
  EXPECT_EQ(job["params"]["seed"], 7);
  EXPECT_EQ(Header(r, "Location"), "/api/v1/jobs/" + std::to_string(job["id"].get<int>()));
  // Same key, same request: the same job, marked as a replay.
  r = Call("POST", target, engineer_, R"({"seed":7})", {{"Idempotency-Key", "k-1"}});
  ASSERT_EQ(r.status, 202);
  EXPECT_EQ(Json(r)["id"], job["id"]);
  EXPECT_EQ(Header(r, "Idempotent-Replayed"), "true");
  // Same key, other request: refused.
  r = Call("POST", target, engineer_, R"({"seed":8})", {{"Idempotency-Key", "k-1"}});
  EXPECT_EQ(r.status, 422);
  // Unknown fields are listed.
  r = Call("POST", target, engineer_, R"({"seed":-1,"speed":3})");
  ASSERT_EQ(r.status, 400);
  EXPECT_EQ(Json(r)["errors"].size(), 2u);

  JobRunner runner(*store_, service_->metrics());
  std::stop_source never;
  EXPECT_EQ(runner.RunNext("test-worker", never.get_token()), RunOutcome::kFailed);
  r = Call("GET", "/api/v1/jobs/" + std::to_string(job["id"].get<int>()), viewer_);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(Json(r)["state"], "failed");
  EXPECT_EQ(Json(r)["error"], kNoCellDescription) << "this runner was made without a cell";
  EXPECT_EQ(Json(r)["plan_id"], nullptr);
  EXPECT_EQ(runner.RunNext("test-worker", never.get_token()), RunOutcome::kIdle);
  // Cancelling a finished job is a conflict; a queued one is cancelled at once.
  EXPECT_EQ(Call("DELETE", "/api/v1/jobs/" + std::to_string(job["id"].get<int>()), engineer_).status, 409);
  r = Call("POST", target, engineer_, "");
  ASSERT_EQ(r.status, 202);
  r = Call("DELETE", "/api/v1/jobs/" + std::to_string(Json(r)["id"].get<int>()), engineer_);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(Json(r)["state"], "cancelled");
  EXPECT_EQ(Call("GET", "/api/v1/jobs/999", viewer_).status, 404);
  EXPECT_EQ(Call("POST", "/api/v1/cages/999/plans", engineer_, "").status, 404);
  // /metrics shows the jobs by state and the planning time.
  r = Call("GET", "/metrics", "");
  EXPECT_NE(r.body.find("rebarcell_jobs{state=\"failed\"} 1"), std::string::npos) << r.body;
  EXPECT_NE(r.body.find("rebarcell_jobs{state=\"cancelled\"} 1"), std::string::npos);
  EXPECT_NE(r.body.find("rebarcell_planning_duration_seconds_count{outcome=\"failed\"} 1"), std::string::npos);
}

TEST_F(ServiceTest, AnUnverifiedPlanCannotBeApproved) {
  const auto cage = MakeCage();
  storage::NewPlan p;
  p.cage_version = cage.latest.id;
  p.document = "{\"test_fixture_plan\":true}";
  p.report = R"({"verified":false,"bars_total":3,"bars_failed":1,"failed":[{"bar":2,"mark":"A-1","reason":"no_place_configuration: ..."}]})";
  const auto plan = store_->InsertPlan(p).value();
  const std::string base = "/api/v1/plans/" + std::to_string(plan.id.value());
  auto r = Call("POST", base + "/approve", engineer_, "", {{"If-Match", "\"" + plan.content_hash + "\""}});
  ASSERT_EQ(r.status, 409) << r.body;
  const std::string detail = Json(r)["detail"];
  EXPECT_NE(detail.find("not verified: 1 of 3 bars did not plan (first: A-1: no_place_configuration"), std::string::npos) << detail;
  EXPECT_TRUE(Json(Call("GET", base, viewer_))["approval"].is_null());
}

// Approval with ETags on a real plan (approval generates the programs): programs_test.cc.

TEST_F(ServiceTest, CellPullsProgramExecutesAndTheTwinFollowsWithoutDoubleApplying) {
  const auto cage = MakeCage(2);
  const auto plan = MakePlan(cage, 2, 2);
  ASSERT_TRUE(store_->PutProgram(plan.id, storage::ProgramFormat::kJson, "{\"fixture_program\":true}").ok());
  // Nothing approved yet: 204 at once; a long-poll returns a poll function.
  EXPECT_EQ(Call("GET", "/api/v1/cells/cell-1/next-program", cell1_).status, 204);
  auto waiting = Dispatch("GET", "/api/v1/cells/cell-1/next-program?wait=5", cell1_);
  ASSERT_EQ(waiting.response.status, 204);
  ASSERT_TRUE(waiting.poll);
  EXPECT_EQ(waiting.wait, std::chrono::seconds(5));
  EXPECT_FALSE(waiting.poll().has_value());
  ASSERT_TRUE(store_->ApprovePlan(plan.id, plan.content_hash, "test").ok());
  auto pulled = waiting.poll();
  ASSERT_TRUE(pulled.has_value());
  ASSERT_EQ(pulled->status, 200);
  const auto program = Json(*pulled);
  EXPECT_EQ(program["content"]["fixture_program"], true);
  // Another cell's token may not pull for cell-1.
  EXPECT_EQ(Call("GET", "/api/v1/cells/cell-1/next-program", cell2_).status, 403);
  EXPECT_EQ(Call("GET", "/api/v1/cells/cell-1/next-program?wait=999", cell1_).status, 400);

  auto r = Call("POST", "/api/v1/executions", cell1_, json{{"program_id", program["program_id"]}}.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const auto execution = Json(r)["id"].get<int>();
  const std::string events = "/api/v1/executions/" + std::to_string(execution) + "/events";
  const std::string batch = R"({"events":[{"cell_seq":1,"kind":"bar_picked","bar":0},
                                          {"cell_seq":2,"kind":"bar_placed","bar":0},
                                          {"cell_seq":3,"kind":"tie_done","bar":0,"tie":0}]})";
  r = Call("POST", events, cell1_, batch);
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(Json(r)["applied"], json::array({1, 2, 3}));
  const std::string twin_target = "/api/v1/cages/" + std::to_string(cage.id.value()) + "/twin";
  auto twin = Call("GET", twin_target, viewer_);
  ASSERT_EQ(twin.status, 200);
  const auto before = Json(twin);
  EXPECT_EQ(before["bars"][0]["state"], "tying");
  EXPECT_EQ(before["bars"][0]["ties_done"], 1);
  EXPECT_EQ(before["execution"]["id"], execution);
  // The resend is acknowledged and not applied twice; the twin is unchanged (304 on its ETag).
  r = Call("POST", events, cell1_, batch);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(Json(r)["applied"], json::array());
  EXPECT_EQ(Json(r)["duplicates"], json::array({1, 2, 3}));
  EXPECT_EQ(Call("GET", twin_target, viewer_, "", {{"If-None-Match", Header(twin, "ETag")}}).status, 304);
  EXPECT_EQ(Json(Call("GET", twin_target, viewer_))["bars"][0]["ties_done"], 1);
  // The other cell can neither post nor read it.
  EXPECT_EQ(Call("POST", events, cell2_, batch).status, 403);
  EXPECT_EQ(Call("GET", "/api/v1/executions/" + std::to_string(execution), cell2_).status, 403);
  EXPECT_EQ(Call("GET", "/api/v1/executions/" + std::to_string(execution), cell1_).status, 200);
  r = Call("GET", "/api/v1/executions/" + std::to_string(execution), viewer_);
  EXPECT_EQ(Json(r)["last_cell_seq"], 3);
  // A second tie finishes the bar.
  r = Call("POST", events, cell1_, R"({"events":[{"cell_seq":4,"kind":"tie_done","bar":0,"tie":1}]})");
  ASSERT_EQ(r.status, 200) << r.body;
  twin = Call("GET", twin_target, viewer_);
  EXPECT_EQ(Json(twin)["bars"][0]["ties_done"], 2);
}

TEST_F(ServiceTest, StreamUpgradeChecksTokenRoleOriginAndParameters) {
  auto req = [&](const std::string& target, const std::string& token, const std::string& origin) {
    Request r;
    r.method = "GET";
    r.target = target;
    r.headers["Host"] = "127.0.0.1:8080";
    if (!token.empty()) r.headers["Authorization"] = "Bearer " + token;
    if (!origin.empty()) r.headers["Origin"] = origin;
    return service_->AuthorizeStream(r);
  };
  auto status = [](const std::variant<StreamGrant, Response>& v) {
    return std::holds_alternative<Response>(v) ? std::get<Response>(v).status : 101;
  };
  EXPECT_EQ(status(req("/api/v1/stream", "", "")), 401);
  EXPECT_EQ(status(req("/api/v1/stream", cell1_, "")), 403);
  EXPECT_EQ(status(req("/api/v1/stream", viewer_, "http://evil.example")), 403);
  EXPECT_EQ(status(req("/api/v1/stream", viewer_, "http://127.0.0.1:8080")), 101);
  EXPECT_EQ(status(req("/api/v1/stream?after=-3&topics=job,weather", viewer_, "")), 400);
  auto ok = req("/api/v1/stream?after=12&topics=job,twin&access_token=" + viewer_, "", "");
  ASSERT_EQ(status(ok), 101);
  EXPECT_EQ(std::get<StreamGrant>(ok).after_seq, 12);
  EXPECT_EQ(std::get<StreamGrant>(ok).topics, (std::set<std::string>{"job", "twin"}));
}

TEST_F(ServiceTest, EventsReadBackInSeqOrderAsStreamMessages) {
  MakeCage();
  MakeCage();
  auto events = service_->ReadEvents(0, 100);
  ASSERT_GE(events.size(), 2u);
  for (std::size_t i = 0; i < events.size(); ++i) {
    const auto m = json::parse(events[i].json);
    EXPECT_EQ(m["seq"], events[i].seq);
    EXPECT_EQ(m["topic"], events[i].topic);
    if (i) {
      EXPECT_EQ(events[i].seq, events[i - 1].seq + 1);
    }
  }
  EXPECT_EQ(service_->hub().latest_seq(), events.back().seq);
}

}  // namespace
}  // namespace rebarcell::api
