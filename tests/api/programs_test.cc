// Programs generated at approval (json, rapid, bvbs; all or nothing), served by
// GET /plans/{id}/program and handed to the cell; the cell event kinds pausing and resuming an
// execution; replanning the rest of a paused execution. The plans here are REAL: the planning
// job plans a small cage (rc6 cut down to two bars, tests/api/small_cage.h) in the default cell
// and the verifier checks it; rc1 does not plan completely yet (the lead's status board).
#include <gtest/gtest.h>

#include <set>

#include "api/job_runner.h"
#include "api/planning_job.h"
#include "core/formats/program_json.h"
#include "storage/sha256.h"
#include "tests/api/api_test_util.h"
#include "tests/api/small_cage.h"

namespace rebarcell::api {
namespace {

using testing::ApiFixture;
using json = nlohmann::json;

// The real planning result of the small cage (made once per test binary: it is deterministic).
const PlanningResult& SmallCagePlan() {
  static const PlanningResult result = [] {
    PlanningRequest request;
    request.cage_document = testing::SmallCageJson();
    request.params_json = R"({"cage_version":1,"seed":0})";
    request.cell_document = testing::DefaultCellJson();
    return RunPlanning(request, std::stop_token{}, {});
  }();
  return result;
}

class ProgramsTest : public ApiFixture {
 protected:
  void SetUp() override {
    ServiceOptions o;
    o.cell_document = testing::DefaultCellJson();
    Open(o);
  }

  // The small cage, stored with the very cage document the planning job plans.
  storage::Cage StoreSmallCage() {
    storage::NewCageVersion v;
    v.media_type = "application/json";
    v.original = testing::SmallCageJson();
    v.cage_document = v.original;
    v.import_report = "{}";
    v.bar_count = 2;
    return store_->CreateCage("small", v).value();
  }

  // The real plan of the small cage, stored as the planning job stores it.
  storage::Plan StoreRealPlan(const storage::Cage& cage) {
    const PlanningResult& r = SmallCagePlan();
    EXPECT_EQ(r.status, PlanningResult::Status::kSucceeded) << r.error;
    EXPECT_TRUE(json::parse(r.report)["verified"].get<bool>()) << r.report;
    storage::NewPlan p;
    p.cage_version = cage.latest.id;
    p.document = r.plan_document;
    p.report = r.report;
    p.bars = r.bars;
    return store_->InsertPlan(p).value();
  }

  std::string PlanPath(storage::PlanId id) { return "/api/v1/plans/" + std::to_string(id.value()); }

  Response Approve(storage::PlanId id) {
    const std::string etag = Header(Call("GET", PlanPath(id), viewer_), "ETag");
    return Call("POST", PlanPath(id) + "/approve", engineer_, "", {{"If-Match", etag}});
  }

  // Posts events with consecutive cell_seq numbers (continuing from the last call).
  Response Post(std::int64_t execution, std::vector<json> events) {
    json batch = json::array();
    for (json& e : events) {
      e["cell_seq"] = ++cell_seq_;
      batch.push_back(e);
    }
    last_batch_ = json{{"events", batch}}.dump();
    return Call("POST", "/api/v1/executions/" + std::to_string(execution) + "/events", cell1_, last_batch_);
  }

  json Execution(std::int64_t id) { return Json(Call("GET", "/api/v1/executions/" + std::to_string(id), viewer_)); }

  json BarOf(const json& twin, std::int64_t bar) {
    for (const json& b : twin["bars"]) {
      if (b["bar"] == bar) return b;
    }
    return nullptr;
  }

  std::int64_t cell_seq_ = 0;
  std::string last_batch_;
};

// The tie ids of each bar of a program JSON, in program order.
std::vector<std::pair<std::int64_t, std::vector<std::int64_t>>> TiesOf(const json& program) {
  std::vector<std::pair<std::int64_t, std::vector<std::int64_t>>> out;
  for (const json& bar : program["bars"]) {
    std::vector<std::int64_t> ties;
    for (const json& step : bar["steps"]) {
      if (step["kind"] == "tie") ties.push_back(step["tie_id"].get<std::int64_t>());
    }
    out.emplace_back(bar["bar_id"].get<std::int64_t>(), ties);
  }
  return out;
}

TEST_F(ProgramsTest, ApprovalNeedsTheCurrentETag) {
  const auto cage = StoreSmallCage();
  const auto plan = StoreRealPlan(cage);
  const std::string base = PlanPath(plan.id);
  auto r = Call("GET", base, viewer_);
  ASSERT_EQ(r.status, 200);
  const std::string etag = Header(r, "ETag");
  EXPECT_EQ(etag, "\"" + plan.content_hash + "\"");
  EXPECT_EQ(Call("GET", base, viewer_, "", {{"If-None-Match", etag}}).status, 304);
  r = Call("POST", base + "/approve", engineer_);
  EXPECT_EQ(r.status, 428);
  r = Call("POST", base + "/approve", engineer_, "", {{"If-Match", "\"not-the-hash\""}});
  ASSERT_EQ(r.status, 412);
  EXPECT_EQ(Json(r)["current_etag"], etag);
  EXPECT_TRUE(store_->GetProgram(plan.id, storage::ProgramFormat::kJson).error().code == storage::ErrorCode::kNotFound)
      << "a refused approval stores no program";
  r = Call("POST", base + "/approve", engineer_, "", {{"If-Match", etag}});
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(Json(r)["approval"]["plan_hash"], plan.content_hash);
  const std::string approved_etag = Header(r, "ETag");
  EXPECT_NE(approved_etag, etag);
  // A second engineer with the ETag from before the approval: 412 saying who approved it.
  r = Call("POST", base + "/approve", engineer_, "", {{"If-Match", etag}});
  ASSERT_EQ(r.status, 412);
  EXPECT_EQ(Json(r)["approval"]["approved_by"], Json(Call("GET", "/api/v1/session", engineer_))["name"]);
  EXPECT_NE(Json(r)["detail"].get<std::string>().find("already approved by"), std::string::npos);
  EXPECT_EQ(Call("POST", "/api/v1/plans/999/approve", engineer_, "", {{"If-Match", etag}}).status, 404);
  EXPECT_EQ(Call("POST", "/api/v1/plans/x/approve", engineer_, "", {{"If-Match", etag}}).status, 400);
  // The cage has an approved plan: it cannot be deleted; another can.
  EXPECT_EQ(Call("DELETE", "/api/v1/cages/" + std::to_string(cage.id.value()), engineer_).status, 409);
  const auto other = StoreSmallCage();
  EXPECT_EQ(Call("DELETE", "/api/v1/cages/" + std::to_string(other.id.value()), engineer_).status, 204);
}

TEST_F(ProgramsTest, ApprovalStoresAllThreeProgramsAndTheyAreServed) {
  const auto cage = StoreSmallCage();
  const auto plan = StoreRealPlan(cage);
  // Not approved yet: no program, and the answer says why.
  auto r = Call("GET", PlanPath(plan.id) + "/program?format=json", viewer_);
  ASSERT_EQ(r.status, 409) << r.body;
  EXPECT_EQ(Json(r)["type"], "urn:rebarcell:problem:plan-not-approved");
  EXPECT_NE(Json(r)["detail"].get<std::string>().find("generated and stored when it is approved"), std::string::npos);

  r = Approve(plan.id);
  ASSERT_EQ(r.status, 200) << r.body;
  const json approved = Json(r);
  for (const char* f : {"json", "rapid", "bvbs"}) {
    ASSERT_TRUE(approved["programs"].contains(f)) << r.body;
    auto p = Call("GET", approved["programs"][f]["href"].get<std::string>(), viewer_);
    ASSERT_EQ(p.status, 200) << f << ": " << p.body;
    EXPECT_EQ(Header(p, "ETag"), "\"" + storage::Sha256Hex(p.body) + "\"") << f;
    EXPECT_EQ(approved["programs"][f]["content_hash"], storage::Sha256Hex(p.body)) << f;
    const auto stored = store_->GetProgram(plan.id, *storage::ParseProgramFormat(f));
    ASSERT_TRUE(stored.ok()) << f;
    EXPECT_EQ(stored->content, p.body) << f;
  }
  // json: a program the cell PC accepts (its own hash checks), one entry per planned bar.
  auto program = Call("GET", PlanPath(plan.id) + "/program?format=json", viewer_);
  EXPECT_EQ(Header(program, "Content-Type"), "application/json");
  const formats::ProgramReadResult read = formats::ReadProgramJson(program.body);
  ASSERT_TRUE(read.document.has_value()) << (read.problems.empty() ? "" : read.problems[0].message);
  ASSERT_EQ(read.document->bars.size(), 2u);
  EXPECT_EQ(read.document->bars[0].mark, "B-66");
  EXPECT_EQ(read.document->bars[1].mark, "B-52");
  // rapid: the three MultiMove modules and the README.
  const json rapid = Json(Call("GET", PlanPath(plan.id) + "/program?format=rapid", viewer_));
  EXPECT_EQ(rapid["format"], "rebarcell.rapid-bundle");
  std::set<std::string> names;
  for (const json& f : rapid["files"]) {
    names.insert(f["file_name"].get<std::string>());
    EXPECT_FALSE(f["text"].get<std::string>().empty());
  }
  EXPECT_EQ(names, (std::set<std::string>{"T_ROB1.mod", "T_ROB2.mod", "T_ROB3.mod", "README.md"}));
  EXPECT_NE(rapid["files"][0]["text"].get<std::string>().find("MODULE"), std::string::npos);
  // bvbs: one record per bar, CRLF-terminated, in the plan's order.
  auto bvbs = Call("GET", PlanPath(plan.id) + "/program?format=bvbs", viewer_);
  EXPECT_EQ(Header(bvbs, "Content-Type"), "text/plain; charset=utf-8");
  std::vector<std::string> records;
  for (std::size_t at = 0, end; (end = bvbs.body.find("\r\n", at)) != std::string::npos; at = end + 2)
    records.push_back(bvbs.body.substr(at, end - at));
  ASSERT_EQ(records.size(), 2u) << bvbs.body;
  EXPECT_EQ(records[0].rfind("BF", 0), 0u);
  EXPECT_NE(records[0].find("@pB-66@"), std::string::npos) << records[0];
  EXPECT_NE(records[1].find("@pB-52@"), std::string::npos) << records[1];

  // The cell role may download the bytes too; bad format 400; unknown plan 404.
  EXPECT_EQ(Call("GET", PlanPath(plan.id) + "/program?format=json", cell1_).status, 200);
  EXPECT_EQ(Call("GET", PlanPath(plan.id) + "/program?format=gcode", viewer_).status, 400);
  EXPECT_EQ(Call("GET", "/api/v1/plans/999/program", viewer_).status, 404);

  // next-program hands the cell the json program: content spliced in unchanged, and the link to
  // the exact bytes whose SHA-256 is content_hash.
  r = Call("GET", "/api/v1/cells/cell-1/next-program", cell1_);
  ASSERT_EQ(r.status, 200) << r.body;
  const json next = Json(r);
  EXPECT_EQ(next["plan_id"], plan.id.value());
  EXPECT_NE(r.body.find(program.body.substr(0, program.body.size() - 1)), std::string::npos)
      << "the program bytes are not spliced in unchanged";
  auto bytes = Call("GET", next["links"]["program"].get<std::string>(), cell1_);
  EXPECT_EQ(storage::Sha256Hex(bytes.body), next["content_hash"]);
  r = Call("GET", "/api/v1/cells/cell-1/next-program?format=bvbs", cell1_);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(Json(r)["content"], bvbs.body);
  // content=none: the same program named, without its bytes (the cell downloads them once, from
  // links.program); another value is 400.
  r = Call("GET", "/api/v1/cells/cell-1/next-program?format=json&content=none", cell1_);
  ASSERT_EQ(r.status, 200) << r.body;
  const json named = Json(r);
  EXPECT_FALSE(named.contains("content")) << r.body.substr(0, 300);
  EXPECT_LT(r.body.size(), 1000u);
  for (const char* key : {"program_id", "plan_id", "format", "content_hash", "links"}) {
    EXPECT_EQ(named[key], next[key]) << key;
  }
  EXPECT_EQ(Header(r, "ETag"), "\"" + next["content_hash"].get<std::string>() + "\"");
  r = Call("GET", "/api/v1/cells/cell-1/next-program?content=some", cell1_);
  ASSERT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(Json(r)["errors"][0]["pointer"], "/query/content");
}

// The approval's answer carries the approved plan's ETag, as GET /plans/{id} gives it then.
TEST_F(ProgramsTest, ApprovalAnswersWithTheApprovedPlansETag) {
  const auto plan = StoreRealPlan(StoreSmallCage());
  auto r = Approve(plan.id);
  ASSERT_EQ(r.status, 200) << r.body;
  const std::string etag = Header(r, "ETag");
  EXPECT_EQ(etag, "\"" + plan.content_hash + ".approved-" + std::to_string(Json(r)["approval"]["id"].get<std::int64_t>()) + "\"");
  EXPECT_EQ(Header(Call("GET", PlanPath(plan.id), viewer_), "ETag"), etag);
}

TEST_F(ProgramsTest, AFailedExportApprovesNothingAndStoresNothing) {
  const auto cage = StoreSmallCage();
  // A plan row whose document is not a plan (inserted by the test, as a corrupt row would be).
  storage::NewPlan bad;
  bad.cage_version = cage.latest.id;
  bad.document = "{\"not\":\"a plan\"}";
  bad.report = "{\"verified\":true}";
  const auto broken = store_->InsertPlan(bad).value();
  auto r = Approve(broken.id);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(Json(r)["type"], "urn:rebarcell:problem:program-export-failed");
  EXPECT_FALSE(Json(r)["errors"].empty());
  EXPECT_TRUE(Json(Call("GET", PlanPath(broken.id), viewer_))["approval"].is_null());

  // A real plan, but the server now runs with another cell file: the RAPID joint limits and
  // the plan would not match; refused, nothing approved, no program of any format stored.
  const auto plan = StoreRealPlan(cage);
  ServiceOptions other;
  other.cell_document = testing::DefaultCellJson() + "\n";
  Open(other);
  r = Approve(plan.id);
  ASSERT_EQ(r.status, 422) << r.body;
  bool names_cell = false;
  const json problem = Json(r);
  for (const json& e : problem["errors"]) names_cell = names_cell || e["pointer"] == "/plan/cell_hash";
  EXPECT_TRUE(names_cell) << r.body;
  EXPECT_TRUE(Json(Call("GET", PlanPath(plan.id), viewer_))["approval"].is_null());
  for (auto f : {storage::ProgramFormat::kJson, storage::ProgramFormat::kRapid, storage::ProgramFormat::kBvbs}) {
    EXPECT_EQ(store_->GetProgram(plan.id, f).error().code, storage::ErrorCode::kNotFound);
  }
  // With its own cell it approves.
  SetUp();
  EXPECT_EQ(Approve(plan.id).status, 200);
}

TEST_F(ProgramsTest, AnApprovedPlanWithoutStoredProgramsIs404) {
  const auto cage = StoreSmallCage();
  const auto plan = StoreRealPlan(cage);
  // Approved by an older server (store-level approval without programs).
  ASSERT_TRUE(store_->ApprovePlan(plan.id, plan.content_hash, "older server").ok());
  auto r = Call("GET", PlanPath(plan.id) + "/program?format=rapid", viewer_);
  ASSERT_EQ(r.status, 404) << r.body;
  EXPECT_EQ(Json(r)["type"], "urn:rebarcell:problem:program-missing");
}

// The cell's event kinds on a stored fixture plan (ingestion does not read the program).
TEST_F(ProgramsTest, FailuresPauseTheExecutionWithWhatAndWhereAndResumedContinues) {
  storage::NewCageVersion v;
  v.media_type = "application/json";
  v.original = v.cage_document = "{\"fixture\":true}";
  v.import_report = "{}";
  const auto cage = store_->CreateCage("fixture", v).value();
  storage::NewPlan p;
  p.cage_version = cage.latest.id;
  p.document = "{\"test_fixture_plan\":true}";
  p.report = "{\"verified\":true}";
  p.bars = {{model::RebarId(0), 2}, {model::RebarId(1), 1}};
  const auto plan = store_->InsertPlan(p).value();
  ASSERT_TRUE(store_->ApprovePlan(plan.id, plan.content_hash, "test").ok());
  const auto program = store_->PutProgram(plan.id, storage::ProgramFormat::kJson, "{\"fixture_program\":true}").value();
  auto r = Call("POST", "/api/v1/executions", cell1_, json{{"program_id", program.id.value()}}.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const std::int64_t ex = Json(r)["id"];
  const std::string twin_path = "/api/v1/cages/" + std::to_string(cage.id.value()) + "/twin";

  r = Post(ex, {{{"kind", "program_accepted"}},
                {{"kind", "bar_requested"}, {"bar", 0}},
                {{"kind", "bar_picked"}, {"bar", 0}},
                {{"kind", "bar_placed"}, {"bar", 0}},
                {{"kind", "tie_made"}, {"bar", 0}, {"tie", 7}}});
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_FALSE(Execution(ex)["accepted_at"].is_null());
  EXPECT_EQ(BarOf(Json(Call("GET", twin_path, viewer_)), 0)["state"], "tying");
  // A tie fails: the bar is failed with the reason, the execution paused with what and where.
  r = Post(ex, {{{"kind", "tie_failed"}, {"bar", 0}, {"tie", 8}, {"message", "wire jammed"}, {"payload", {{"t_s", 41.5}}}}});
  ASSERT_EQ(r.status, 200) << r.body;
  const std::string tie_failed_batch = last_batch_;
  json e = Execution(ex);
  EXPECT_EQ(e["state"], "paused");
  EXPECT_EQ(e["pause"]["kind"], "tie_failed");
  EXPECT_EQ(e["pause"]["bar"], 0);
  EXPECT_EQ(e["pause"]["tie"], 8);
  EXPECT_EQ(e["pause"]["message"], "wire jammed");
  EXPECT_EQ(e["pause"]["cell_seq"], 6);
  json twin = Json(Call("GET", twin_path, viewer_));
  EXPECT_EQ(twin["execution"]["state"], "paused");
  EXPECT_EQ(twin["execution"]["pause"]["tie"], 8);
  EXPECT_EQ(BarOf(twin, 0)["state"], "failed");
  EXPECT_EQ(BarOf(twin, 0)["failure_reason"], "tie 8 failed: wire jammed");
  EXPECT_EQ(BarOf(twin, 0)["ties_done"], 1);
  // The resend is acknowledged, not applied twice.
  r = Call("POST", "/api/v1/executions/" + std::to_string(ex) + "/events", cell1_, tie_failed_batch);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(Json(r)["duplicates"], json::array({6}));
  EXPECT_EQ(Json(r)["applied"], json::array());
  // While paused, progress is refused (nothing of the batch applied); resumed continues.
  r = Post(ex, {{{"kind", "estop"}}, {{"kind", "tie_made"}, {"bar", 0}, {"tie", 8}}});
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_NE(Json(r)["detail"].get<std::string>().find("(cell_seq 8, tie_made): execution " + std::to_string(ex) + " is paused by estop"),
            std::string::npos) << r.body;
  EXPECT_EQ(Execution(ex)["pause"]["kind"], "tie_failed") << "the refused batch's estop was not applied";
  cell_seq_ -= 2;
  r = Post(ex, {{{"kind", "resumed"}}, {{"kind", "tie_made"}, {"bar", 0}, {"tie", 8}}});
  ASSERT_EQ(r.status, 200) << r.body;
  e = Execution(ex);
  EXPECT_EQ(e["state"], "running");
  EXPECT_TRUE(e["pause"].is_null());
  twin = Json(Call("GET", twin_path, viewer_));
  EXPECT_EQ(BarOf(twin, 0)["state"], "tied");
  EXPECT_FALSE(BarOf(twin, 0).contains("failure_reason"));
  // resumed while running: 422. An emergency stop pauses without touching a bar; a fault naming
  // a bar (displaced) marks it failed; resumed, the bar goes on.
  r = Post(ex, {{{"kind", "resumed"}}});
  EXPECT_EQ(r.status, 422) << r.body;
  cell_seq_ -= 1;
  r = Post(ex, {{{"kind", "bar_requested"}, {"bar", 1}},
                {{"kind", "bar_picked"}, {"bar", 1}},
                {{"kind", "estop"}, {"bar", 1}}});
  ASSERT_EQ(r.status, 200) << r.body;
  e = Execution(ex);
  EXPECT_EQ(e["pause"]["kind"], "estop");
  EXPECT_EQ(e["pause"]["message"], "emergency stop");
  EXPECT_EQ(BarOf(Json(Call("GET", twin_path, viewer_)), 1)["state"], "picked");
  r = Post(ex, {{{"kind", "fault"}, {"bar", 1}, {"message", "bar displaced by 14 mm"}}});
  ASSERT_EQ(r.status, 200) << r.body;
  twin = Json(Call("GET", twin_path, viewer_));
  EXPECT_EQ(twin["execution"]["pause"]["kind"], "fault");
  EXPECT_EQ(BarOf(twin, 1)["state"], "failed");
  EXPECT_EQ(BarOf(twin, 1)["failure_reason"], "fault: bar displaced by 14 mm");
  r = Post(ex, {{{"kind", "program_complete"}}});
  EXPECT_EQ(r.status, 422) << "program_complete while paused";
  cell_seq_ -= 1;
  r = Post(ex, {{{"kind", "resumed"}},
                {{"kind", "bar_picked"}, {"bar", 1}},
                {{"kind", "bar_placed"}, {"bar", 1}},
                {{"kind", "bar_done"}, {"bar", 1}},
                {{"kind", "program_complete"}}});
  ASSERT_EQ(r.status, 200) << r.body;
  twin = Json(Call("GET", twin_path, viewer_));
  EXPECT_EQ(twin["summary"]["by_state"]["tied"], 2);
  EXPECT_EQ(twin["execution"]["state"], "succeeded");
  EXPECT_EQ(Execution(ex)["last_cell_seq"], cell_seq_);
  // The stream carries the pause with its fields.
  bool saw_pause = false;
  for (const auto& m : service_->ReadEvents(0, 1000)) {
    const json j = json::parse(m.json);
    if (j["data"].value("type", "") == "execution.paused" && j["data"]["kind"] == "tie_failed") {
      saw_pause = true;
      EXPECT_EQ(j["data"]["tie_id"], 8);
      EXPECT_EQ(j["data"]["bar_id"], 0);
      EXPECT_EQ(j["data"]["message"], "wire jammed");
    }
  }
  EXPECT_TRUE(saw_pause);
}

TEST_F(ProgramsTest, EventFieldsAreCheckedPerKind) {
  auto r = Call("POST", "/api/v1/executions/1/events", cell1_,
                R"({"events":[{"cell_seq":1,"kind":"tie_failed","bar":0,"tie":1},
                              {"cell_seq":2,"kind":"resumed","bar":3},
                              {"cell_seq":3,"kind":"fault"},
                              {"cell_seq":4,"kind":"tie_made","bar":0},
                              {"cell_seq":5,"kind":"program_accepted","tie":2},
                              {"cell_seq":6,"kind":"fault","message":"x","reason":"y"},
                              {"cell_seq":7,"kind":"estop","message":""}]})");
  ASSERT_EQ(r.status, 400) << r.body;
  std::set<std::string> pointers;
  const json problem = Json(r);
  for (const json& e : problem["errors"]) pointers.insert(e["pointer"].get<std::string>());
  EXPECT_EQ(pointers, (std::set<std::string>{"/events/0/message", "/events/1/bar", "/events/2/message", "/events/3/tie",
                                             "/events/4/tie", "/events/5/message", "/events/6/message"}));
}

TEST_F(ProgramsTest, ReplanningTheRestCoversExactlyTheRemainingBarsAndTheCellContinues) {
  const auto cage = StoreSmallCage();
  const auto plan = StoreRealPlan(cage);
  ASSERT_EQ(Approve(plan.id).status, 200);
  auto r = Call("GET", "/api/v1/cells/cell-1/next-program", cell1_);
  ASSERT_EQ(r.status, 200);
  const json first = Json(r);
  const auto ties = TiesOf(first["content"]);
  ASSERT_EQ(ties.size(), 2u);
  r = Call("POST", "/api/v1/executions", cell1_, json{{"program_id", first["program_id"]}}.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const std::int64_t ex = Json(r)["id"];
  // Replanning a running execution: 409; an unknown one 404; bad body 400; viewers 403.
  const std::string replan = "/api/v1/executions/" + std::to_string(ex) + "/replan";
  EXPECT_EQ(Call("POST", replan, engineer_).status, 409);
  EXPECT_EQ(Call("POST", "/api/v1/executions/999/replan", engineer_).status, 404);
  EXPECT_EQ(Call("POST", replan, engineer_, R"({"seed":-3,"colour":1})").status, 400);
  EXPECT_EQ(Call("POST", replan, viewer_).status, 403);

  // The first bar is built completely; the second is placed and then something fails on it.
  const auto [bar0, ties0] = ties[0];
  const auto [bar1, ties1] = ties[1];
  std::vector<json> build = {{{"kind", "program_accepted"}},
                             {{"kind", "bar_requested"}, {"bar", bar0}},
                             {{"kind", "bar_picked"}, {"bar", bar0}},
                             {{"kind", "bar_placed"}, {"bar", bar0}}};
  for (std::int64_t t : ties0) build.push_back({{"kind", "tie_made"}, {"bar", bar0}, {"tie", t}});
  build.push_back({{"kind", "bar_done"}, {"bar", bar0}});
  build.push_back({{"kind", "bar_picked"}, {"bar", bar1}});
  build.push_back({{"kind", "bar_placed"}, {"bar", bar1}});
  if (!ties1.empty()) {
    build.push_back({{"kind", "tie_failed"}, {"bar", bar1}, {"tie", ties1[0]}, {"message", "wire jammed"}});
  } else {
    build.push_back({{"kind", "fault"}, {"bar", bar1}, {"message", "bar displaced"}});
  }
  r = Post(ex, build);
  ASSERT_EQ(r.status, 200) << r.body;
  ASSERT_EQ(Execution(ex)["state"], "paused");

  r = Call("POST", replan, engineer_, R"({"seed":0})");
  ASSERT_EQ(r.status, 202) << r.body;
  const json job = Json(r);
  EXPECT_EQ(job["params"]["replan"]["execution_id"], ex);
  EXPECT_EQ(job["params"]["replan"]["bars"], json::array({bar1}));
  ASSERT_EQ(job["params"]["replan"]["flagged"].size(), 1u);
  EXPECT_EQ(job["params"]["replan"]["flagged"][0]["bar"], bar1);
  EXPECT_EQ(job["params"]["replan"]["flagged"][0]["state"], "failed");

  JobRunnerOptions ro;
  ro.cell_document = testing::DefaultCellJson();
  JobRunner runner(*store_, service_->metrics(), ro);
  ASSERT_EQ(runner.RunNext("test-worker", std::stop_token{}), RunOutcome::kSucceeded);
  const json done = Json(Call("GET", "/api/v1/jobs/" + std::to_string(job["id"].get<int>()), viewer_));
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  const storage::PlanId replanned(done["plan_id"].get<std::int64_t>());
  const json rp = Json(Call("GET", PlanPath(replanned), viewer_));
  // Exactly the remaining bar, planned and verified, and the report says what it replans.
  EXPECT_EQ(rp["report"]["verified"], true) << rp["report"].dump();
  EXPECT_EQ(rp["report"]["bars_total"], 1);
  ASSERT_EQ(rp["document"]["bars"].size(), 1u);
  EXPECT_EQ(rp["document"]["bars"][0]["bar_id"], bar1);
  EXPECT_EQ(rp["report"]["replan"]["execution_id"], ex);
  // The replanned bar's plan is the one it gets in the whole cage (same seed, same bars standing).
  EXPECT_EQ(rp["document"]["bars"][0].dump(), Json(Call("GET", PlanPath(plan.id), viewer_))["document"]["bars"][1].dump());

  // Approving it ends the paused execution; the cell gets the new program and finishes.
  r = Approve(replanned);
  ASSERT_EQ(r.status, 200) << r.body;
  json e = Execution(ex);
  EXPECT_EQ(e["state"], "cancelled");
  EXPECT_EQ(e["superseded_by_plan_id"], replanned.value());
  EXPECT_EQ(Call("POST", replan, engineer_).status, 409) << "already superseded";
  r = Call("GET", "/api/v1/cells/cell-1/next-program", cell1_);
  ASSERT_EQ(r.status, 200) << r.body;
  const json second = Json(r);
  EXPECT_EQ(second["plan_id"], replanned.value());
  r = Call("POST", "/api/v1/executions", cell1_, json{{"program_id", second["program_id"]}}.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const std::int64_t ex2 = Json(r)["id"];
  const std::string twin_path = "/api/v1/cages/" + std::to_string(cage.id.value()) + "/twin";
  json twin = Json(Call("GET", twin_path, viewer_));
  EXPECT_EQ(BarOf(twin, bar0)["state"], "tied") << "a done bar stays done";
  EXPECT_EQ(BarOf(twin, bar1)["state"], "approved");
  EXPECT_EQ(BarOf(twin, bar1)["plan_id"], replanned.value());
  cell_seq_ = 0;
  std::vector<json> rest = {{{"kind", "program_accepted"}},
                            {{"kind", "bar_requested"}, {"bar", bar1}},
                            {{"kind", "bar_picked"}, {"bar", bar1}},
                            {{"kind", "bar_placed"}, {"bar", bar1}}};
  const auto second_ties = TiesOf(second["content"]);
  ASSERT_EQ(second_ties.size(), 1u);
  for (std::int64_t t : second_ties[0].second) rest.push_back({{"kind", "tie_made"}, {"bar", bar1}, {"tie", t}});
  rest.push_back({{"kind", "bar_done"}, {"bar", bar1}});
  rest.push_back({{"kind", "program_complete"}});
  r = Post(ex2, rest);
  ASSERT_EQ(r.status, 200) << r.body;
  twin = Json(Call("GET", twin_path, viewer_));
  EXPECT_EQ(twin["summary"]["by_state"]["tied"], 2) << twin.dump();
  EXPECT_EQ(twin["execution"]["id"], ex2);
  EXPECT_EQ(twin["execution"]["state"], "succeeded");
  // Nothing more for the cell: the superseded plan is not handed out again.
  EXPECT_EQ(Call("GET", "/api/v1/cells/cell-1/next-program", cell1_).status, 204);
}

}  // namespace
}  // namespace rebarcell::api
