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

// GET /api/v1/cages/{id}/plans: every version's plans, newest first, cursor-paginated, each with
// what the dashboard lists (no document, no report).
TEST_F(ServiceTest, PlansOfACageArePagedNewestFirstWithTheirReportTotals) {
  const auto cage = MakeCage();
  const auto other = MakeCage();
  auto insert = [&](const storage::Cage& c, const std::string& report) {
    storage::NewPlan p;
    p.cage_version = c.latest.id;
    p.document = "{\"test_fixture_plan\":" + std::to_string(report.size()) + "}";
    p.report = report;
    p.bars = {{model::RebarId(0), 1}};
    return store_->InsertPlan(p).value();
  };
  const auto verified = insert(cage, R"({"verified":true,"bars_total":3,"bars_planned":3,"bars_failed":0})");
  const auto failed = insert(cage, R"({"verified":false,"bars_total":3,"bars_planned":2,"bars_failed":1})");
  insert(other, R"({"verified":true,"bars_total":1,"bars_planned":1,"bars_failed":0})");
  const auto unreadable = insert(cage, "not json");
  ASSERT_TRUE(store_->ApprovePlan(verified.id, verified.content_hash, "token/7").ok());

  const std::string base = "/api/v1/cages/" + std::to_string(cage.id.value()) + "/plans";
  auto r = Call("GET", base + "?limit=2", viewer_);
  ASSERT_EQ(r.status, 200) << r.body;
  json page = Json(r);
  ASSERT_EQ(page["items"].size(), 2u);
  EXPECT_EQ(page["items"][0]["id"], unreadable.id.value());
  EXPECT_EQ(page["items"][1]["id"], failed.id.value());
  ASSERT_TRUE(page["next_cursor"].is_string());
  EXPECT_EQ(page["next_cursor"], std::to_string(failed.id.value()));
  EXPECT_EQ(page["links"]["next"], base + "?cursor=" + std::to_string(failed.id.value()) + "&limit=2");
  // A report that is not JSON states nothing.
  EXPECT_TRUE(page["items"][0]["bars_total"].is_null());
  EXPECT_EQ(page["items"][0]["verified"], false);
  EXPECT_EQ(page["items"][1]["bars_planned"], 2);
  EXPECT_EQ(page["items"][1]["bars_failed"], 1);
  EXPECT_EQ(page["items"][1]["approved"], false);
  EXPECT_TRUE(page["items"][1]["approval"].is_null());

  r = Call("GET", page["links"]["next"].get<std::string>(), engineer_);
  ASSERT_EQ(r.status, 200) << r.body;
  page = Json(r);
  ASSERT_EQ(page["items"].size(), 1u);
  EXPECT_TRUE(page["next_cursor"].is_null());
  const json& item = page["items"][0];
  EXPECT_EQ(item["id"], verified.id.value());
  EXPECT_EQ(item["cage_id"], cage.id.value());
  EXPECT_EQ(item["cage_version"], cage.latest.id.value());
  EXPECT_TRUE(item["job_id"].is_null());
  EXPECT_EQ(item["content_hash"], verified.content_hash);
  EXPECT_TRUE(item["created_at"].is_string());
  EXPECT_EQ(item["bars_total"], 3);
  EXPECT_EQ(item["bars_planned"], 3);
  EXPECT_EQ(item["bars_failed"], 0);
  EXPECT_EQ(item["verified"], true);
  EXPECT_EQ(item["approved"], true);
  EXPECT_EQ(item["approval"]["approved_by"], "token/7");
  EXPECT_EQ(item["links"]["self"], "/api/v1/plans/" + std::to_string(verified.id.value()));
  EXPECT_FALSE(item.contains("document"));
  EXPECT_FALSE(item.contains("report"));

  EXPECT_EQ(Call("GET", "/api/v1/cages/999/plans", viewer_).status, 404);
  EXPECT_EQ(Call("GET", base + "?limit=0", viewer_).status, 400);
  EXPECT_EQ(Call("GET", base + "?cursor=abc", viewer_).status, 400);
  EXPECT_EQ(Call("GET", base, cell1_).status, 403);
  EXPECT_EQ(Call("GET", base, "").status, 401);
}

// A plan with a program, approved, of `bars` bars with `ties` ties each; its document lists the
// bars as a plan document does (for replanning).
class CellFlowTest : public ServiceTest {
 protected:
  void SetUp() override {
    ServiceTest::SetUp();
    cage_ = MakeCage(2);
    storage::NewPlan p;
    p.cage_version = cage_.latest.id;
    p.document = R"({"test_fixture_plan":true,"bars":[{"bar_id":0},{"bar_id":1}]})";
    p.report = R"({"note":"inserted by the test","verified":true})";
    p.bars = {{model::RebarId(0), 2}, {model::RebarId(1), 2}};
    plan_ = store_->InsertPlan(p).value();
    program_ = store_->PutProgram(plan_.id, storage::ProgramFormat::kJson, "{\"fixture_program\":true}").value().id.value();
    ASSERT_TRUE(store_->ApprovePlan(plan_.id, plan_.content_hash, "test").ok());
  }
  std::int64_t Start() {
    auto r = Call("POST", "/api/v1/executions", cell1_, json{{"program_id", program_}}.dump());
    EXPECT_EQ(r.status, 201) << r.body;
    return Json(r)["id"].get<std::int64_t>();
  }
  Response Post(std::int64_t execution, const std::string& events) {
    return Call("POST", "/api/v1/executions/" + std::to_string(execution) + "/events", cell1_,
                "{\"events\":" + events + "}");
  }
  json Bar(int bar) {
    return Json(Call("GET", "/api/v1/cages/" + std::to_string(cage_.id.value()) + "/twin", viewer_))["bars"][bar];
  }
  // The stream events appended for the given cell_seq of an execution, as (topic, type).
  std::vector<std::pair<std::string, std::string>> EventsOf(std::int64_t execution, std::int64_t cell_seq) {
    std::vector<std::pair<std::string, std::string>> out;
    for (const auto& e : store_->ReadEventsAfter(storage::EventSeq(0), {}, 10000).value()) {
      const json p = json::parse(e.payload, nullptr, false);
      if (p.is_object() && p.value("execution_id", std::int64_t{-1}) == execution &&
          p.value("cell_seq", std::int64_t{-1}) == cell_seq) {
        out.emplace_back(e.topic, p["type"].get<std::string>());
      }
    }
    return out;
  }
  storage::Cage cage_;
  storage::Plan plan_;
  std::int64_t program_ = 0;
};

TEST_F(CellFlowTest, StartingAnExecutionWhileOneRunsNamesTheRunningOne) {
  const std::int64_t execution = Start();
  auto r = Call("POST", "/api/v1/executions", cell1_, json{{"program_id", program_}}.dump());
  ASSERT_EQ(r.status, 409) << r.body;
  EXPECT_EQ(Header(r, "Content-Type"), kProblemContentType);
  json body = Json(r);
  EXPECT_EQ(body["type"], "urn:rebarcell:problem:execution-running");
  EXPECT_EQ(body["running_execution"], execution);
  EXPECT_EQ(body["running_execution_state"], "running");
  EXPECT_EQ(body["running_program_id"], program_);
  EXPECT_EQ(body["running_plan_id"], plan_.id.value());
  EXPECT_EQ(body["links"]["running_execution"], "/api/v1/executions/" + std::to_string(execution));
  // Cell PCs that predate the field read the id from the detail.
  EXPECT_NE(body["detail"].get<std::string>().find("running execution " + std::to_string(execution)), std::string::npos)
      << body["detail"];
  // Paused, it still holds the cell, and says so.
  ASSERT_EQ(Post(execution, R"([{"cell_seq":1,"kind":"estop"}])").status, 200);
  body = Json(Call("POST", "/api/v1/executions", cell1_, json{{"program_id", program_}}.dump()));
  EXPECT_EQ(body["status"], 409);
  EXPECT_EQ(body["running_execution"], execution);
  EXPECT_EQ(body["running_execution_state"], "paused");
  // Once it ended, the cell starts anew.
  ASSERT_EQ(Post(execution, R"([{"cell_seq":2,"kind":"program_failed","message":"operator stopped"}])").status, 200);
  EXPECT_NE(Start(), execution);
}

TEST_F(CellFlowTest, ATieReportedAgainUnderAnotherCellSeqCountsOnce) {
  const std::int64_t execution = Start();
  auto r = Post(execution, R"([{"cell_seq":1,"kind":"bar_picked","bar":0},{"cell_seq":2,"kind":"bar_placed","bar":0},
                               {"cell_seq":3,"kind":"tie_made","bar":0,"tie":5},{"cell_seq":4,"kind":"tie_made","bar":0,"tie":5}])");
  ASSERT_EQ(r.status, 200) << r.body;
  json body = Json(r);
  EXPECT_EQ(body["applied"], json::array({1, 2, 3, 4})) << "acknowledged and stored";
  ASSERT_EQ(body["notes"].size(), 1u);
  EXPECT_EQ(body["notes"][0]["cell_seq"], 4);
  EXPECT_NE(body["notes"][0]["note"].get<std::string>().find("tie 5 of bar 0 was already made (cell_seq 3)"), std::string::npos);
  EXPECT_EQ(Bar(0)["ties_done"], 1);
  EXPECT_EQ(Bar(0)["state"], "tying");
  // The last tie, then both ties again (one on the tied bar): never more than n of n.
  r = Post(execution, R"([{"cell_seq":5,"kind":"tie_made","bar":0,"tie":6},{"cell_seq":6,"kind":"tie_made","bar":0,"tie":6},
                          {"cell_seq":7,"kind":"tie_made","bar":0,"tie":5}])");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(Json(r)["notes"].size(), 2u);
  EXPECT_EQ(Bar(0)["ties_done"], 2);
  EXPECT_EQ(Bar(0)["ties_total"], 2);
  EXPECT_EQ(Bar(0)["state"], "tied");
  // The repeat is in the event log, marked as ignored; the execution saw every cell_seq.
  const auto events = store_->ReadEventsAfter(storage::EventSeq(0), {"twin"}, 1000).value();
  int ignored = 0;
  for (const auto& e : events) {
    const json p = json::parse(e.payload);
    if (p.value("ignored", false)) {
      ++ignored;
      EXPECT_TRUE(p["cell_seq"] == 4 || p["cell_seq"] == 6 || p["cell_seq"] == 7) << p.dump();
      EXPECT_EQ(p["state"], p["cell_seq"] == 4 ? "tying" : "tied");
    }
  }
  EXPECT_EQ(ignored, 3);
  EXPECT_EQ(Json(Call("GET", "/api/v1/executions/" + std::to_string(execution), viewer_))["last_cell_seq"], 7);
  // A resend of the repeat (same cell_seq) is a duplicate as always.
  r = Post(execution, R"([{"cell_seq":4,"kind":"tie_made","bar":0,"tie":5}])");
  EXPECT_EQ(Json(r)["duplicates"], json::array({4}));
  // A bar picked again is tied anew: its ties count again.
  r = Post(execution, R"([{"cell_seq":8,"kind":"bar_failed","bar":1,"message":"bent"},{"cell_seq":9,"kind":"bar_picked","bar":1},
                          {"cell_seq":10,"kind":"bar_placed","bar":1},{"cell_seq":11,"kind":"tie_made","bar":1,"tie":7},
                          {"cell_seq":12,"kind":"bar_failed","bar":1,"message":"slipped"},{"cell_seq":13,"kind":"bar_picked","bar":1},
                          {"cell_seq":14,"kind":"bar_placed","bar":1},{"cell_seq":15,"kind":"tie_made","bar":1,"tie":7}])");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_TRUE(Json(r)["notes"].empty());
  EXPECT_EQ(Bar(1)["ties_done"], 1);
}

// One stream event per thing an applied cell event changes: a bar event changes the bar (topic
// twin, bar.updated); an execution event the execution (topic execution); a pausing event that
// names a bar (tie_failed, fault with bar) changes both and so appends two events of two kinds,
// bar.updated then execution.paused, with the same cell_seq (docs/api.md, "Stream events").
TEST_F(CellFlowTest, EachAppliedCellEventAppendsOneEventPerTopicItChanges) {
  const std::int64_t execution = Start();
  auto r = Post(execution, R"([{"cell_seq":1,"kind":"program_accepted"},{"cell_seq":2,"kind":"bar_picked","bar":0},
                               {"cell_seq":3,"kind":"bar_placed","bar":0},{"cell_seq":4,"kind":"tie_made","bar":0,"tie":0},
                               {"cell_seq":5,"kind":"tie_failed","bar":0,"tie":1,"message":"wire jammed"}])");
  ASSERT_EQ(r.status, 200) << r.body;
  using Kinds = std::vector<std::pair<std::string, std::string>>;
  EXPECT_EQ(EventsOf(execution, 1), (Kinds{{"execution", "execution.accepted"}}));
  for (int seq : {2, 3, 4}) EXPECT_EQ(EventsOf(execution, seq), (Kinds{{"twin", "bar.updated"}})) << seq;
  EXPECT_EQ(EventsOf(execution, 5), (Kinds{{"twin", "bar.updated"}, {"execution", "execution.paused"}}));
  r = Post(execution, R"([{"cell_seq":6,"kind":"resumed"},{"cell_seq":7,"kind":"fault","message":"air pressure low"},
                          {"cell_seq":8,"kind":"resumed"}])");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(EventsOf(execution, 6), (Kinds{{"execution", "execution.resumed"}}));
  EXPECT_EQ(EventsOf(execution, 7), (Kinds{{"execution", "execution.paused"}}));
  // A resend appends nothing.
  r = Post(execution, R"([{"cell_seq":5,"kind":"tie_failed","bar":0,"tie":1,"message":"wire jammed"}])");
  EXPECT_EQ(Json(r)["duplicates"], json::array({5}));
  EXPECT_EQ(EventsOf(execution, 5).size(), 2u);
}

// POST /executions/{id}/replan honours Idempotency-Key as POST /cages/{id}/plans does.
TEST_F(CellFlowTest, ReplanHonoursIdempotencyKey) {
  const std::int64_t execution = Start();
  ASSERT_EQ(Post(execution, R"([{"cell_seq":1,"kind":"bar_picked","bar":0},{"cell_seq":2,"kind":"bar_placed","bar":0},
                                {"cell_seq":3,"kind":"tie_failed","bar":0,"tie":1,"message":"wire jammed"}])").status, 200);
  const std::string target = "/api/v1/executions/" + std::to_string(execution) + "/replan";
  auto r = Call("POST", target, engineer_, R"({"seed":1})", {{"Idempotency-Key", "k-1"}});
  ASSERT_EQ(r.status, 202) << r.body;
  const std::int64_t job = Json(r)["id"];
  EXPECT_EQ(Header(r, "Idempotent-Replayed"), "");
  EXPECT_EQ(Header(r, "Location"), "/api/v1/jobs/" + std::to_string(job));
  // Same key, same body: the same job, said to be replayed; no second job.
  r = Call("POST", target, engineer_, R"({"seed":1})", {{"Idempotency-Key", "k-1"}});
  ASSERT_EQ(r.status, 202) << r.body;
  EXPECT_EQ(Json(r)["id"], job);
  EXPECT_EQ(Header(r, "Idempotent-Replayed"), "true");
  EXPECT_EQ(store_->ListJobsForCage(cage_.id, 100).value().size(), 1u);
  // Same key, another body (or another execution): 422, nothing enqueued.
  r = Call("POST", target, engineer_, R"({"seed":2})", {{"Idempotency-Key", "k-1"}});
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(Json(r)["type"], "urn:rebarcell:problem:idempotency-key-reused");
  EXPECT_EQ(Call("POST", "/api/v1/executions/999/replan", engineer_, R"({"seed":1})", {{"Idempotency-Key", "k-1"}}).status, 422);
  EXPECT_EQ(Call("POST", target, engineer_, "", {{"Idempotency-Key", std::string(300, 'k')}}).status, 400);
  EXPECT_EQ(store_->ListJobsForCage(cage_.id, 100).value().size(), 1u);
  // The key replays its job even after the execution moved on (resumed: no replan allowed now).
  ASSERT_EQ(Post(execution, R"([{"cell_seq":4,"kind":"resumed"}])").status, 200);
  EXPECT_EQ(Call("POST", target, engineer_, R"({"seed":1})").status, 409);
  r = Call("POST", target, engineer_, R"({"seed":1})", {{"Idempotency-Key", "k-1"}});
  ASSERT_EQ(r.status, 202) << r.body;
  EXPECT_EQ(Json(r)["id"], job);
  // Another key is another request.
  ASSERT_EQ(Post(execution, R"([{"cell_seq":5,"kind":"estop"}])").status, 200);
  r = Call("POST", target, engineer_, R"({"seed":1})", {{"Idempotency-Key", "k-2"}});
  ASSERT_EQ(r.status, 202) << r.body;
  EXPECT_NE(Json(r)["id"], job);
}

}  // namespace
}  // namespace rebarcell::api
