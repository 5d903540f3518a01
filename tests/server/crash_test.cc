// kill -9 of the real server binary (build/bin/rebarcell-server) during event ingestion, job
// submission and approvals, at seeded random moments; after a restart every acknowledged write
// is there, and a job left running is requeued and then runs to its (honest) outcome.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <random>
#include <thread>

#include "api/planning_job.h"
#include "tests/server/server_test_util.h"

namespace rebarcell::server {
namespace {

using testing::Http;
using testing::json;
using testing::TempDir;

const std::string kBinary = std::string(REBARCELL_BINARY_DIR) + "/bin/rebarcell-server";
const std::string kCell = std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json";

// The server as a child process; killed with SIGKILL by the test.
class ServerProcess {
 public:
  ServerProcess(const TempDir& dir, const std::string& db, int workers) {
    const std::string port_file = dir.File("port");
    std::filesystem::remove(port_file);
    pid_ = fork();
    if (pid_ == 0) {
      const std::string log = dir.File("server.log");
      FILE* f = std::freopen(log.c_str(), "a", stderr);
      (void)f;
      f = std::freopen("/dev/null", "w", stdout);
      (void)f;
      const std::string w = std::to_string(workers);
      execl(kBinary.c_str(), kBinary.c_str(), "--db", db.c_str(), "--port", "0", "--port-file", port_file.c_str(),
            "--workers", w.c_str(), "--access-log", "off", "--lease-ms", "2000", "--rescue-ms", "200",
            "--cell", kCell.c_str(),
            static_cast<char*>(nullptr));
      _exit(127);
    }
    for (int i = 0; i < 200 && port_ == 0; ++i) {
      std::ifstream in(port_file);
      int p = 0;
      if (in >> p) port_ = static_cast<std::uint16_t>(p);
      else std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
  }
  ~ServerProcess() {
    if (pid_ > 0) Kill();
  }
  void Kill() {
    ::kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  std::uint16_t port() const { return port_; }

 private:
  pid_t pid_ = -1;
  std::uint16_t port_ = 0;
};

struct Fixture {
  std::string engineer, viewer, cell;
  std::int64_t execution = 0;
  storage::CageId cage;
  std::vector<std::pair<std::int64_t, std::string>> plans;  // id, ETag
};

// Prepares the database before the first start: tokens, a fixture plan approved with a JSON
// program and a running execution (no planner in this build), plus unapproved fixture plans.
Fixture Prepare(const std::string& db, int extra_plans) {
  storage::SqliteOptions o;
  o.path = db;
  auto store = std::move(storage::OpenSqliteStore(o)).value();
  Fixture f;
  f.engineer = store->CreateToken(storage::Role::kEngineer, std::nullopt, "t").value().token;
  f.viewer = store->CreateToken(storage::Role::kViewer, std::nullopt, "t").value().token;
  const auto cell = store->EnsureCell("cell-1").value();
  f.cell = store->CreateToken(storage::Role::kCell, cell.id, "t").value().token;
  storage::NewCageVersion v;
  v.media_type = "application/json";
  v.original = v.cage_document = "{}";
  v.import_report = "{}";
  v.bar_count = 1;
  auto cage = store->CreateCage("crash", v).value();
  f.cage = cage.id;
  auto plan_with = [&](int i) {
    storage::NewPlan p;
    p.cage_version = cage.latest.id;
    p.document = "{\"test_fixture_plan\":" + std::to_string(i) + "}";
    p.report = "{\"verified\":true}";  // a fixture: approvable
    p.bars.push_back({model::RebarId(0), 1000000});
    return store->InsertPlan(p).value();
  };
  auto plan = plan_with(0);
  EXPECT_TRUE(store->ApprovePlan(plan.id, plan.content_hash, "test").ok());
  auto program = store->PutProgram(plan.id, storage::ProgramFormat::kJson, "{}").value();
  f.execution = store->StartExecution(program.id, cell.id).value().id.value();
  auto first = store->IngestCellEvents(storage::ExecutionId(f.execution),
                                       {{1, storage::CellEventKind::kBarPicked, model::RebarId(0), {}, "", ""},
                                        {2, storage::CellEventKind::kBarPlaced, model::RebarId(0), {}, "", ""}});
  EXPECT_TRUE(first.ok());
  for (int i = 1; i <= extra_plans; ++i) {
    auto p = plan_with(i);
    f.plans.emplace_back(p.id.value(), "\"" + p.content_hash + "\"");
  }
  return f;
}

TEST(CrashTest, KillNineDuringIngestionJobsAndApprovalsLosesNothingAcknowledged) {
  ASSERT_TRUE(std::filesystem::exists(kBinary)) << kBinary << " is not built";
  TempDir dir;
  const std::string db = dir.File("crash.db");
  constexpr int kIterations = 20;  // issue 9: 20 random kill points in CI
  Fixture f = Prepare(db, kIterations * 3);
  std::mt19937_64 rng(20261213);  // kill moments; the seed is in the test name's trace below
  std::int64_t next_seq = 3;
  std::int64_t acked_seq = 2;
  std::vector<std::int64_t> acked_jobs;
  std::vector<std::int64_t> acked_approvals;
  std::size_t next_plan = 0;
  for (int it = 0; it < kIterations; ++it) {
    SCOPED_TRACE("iteration " + std::to_string(it) + " (seed 20261213)");
    ServerProcess server(dir, db, 0);
    ASSERT_NE(server.port(), 0) << "server did not start; see " << dir.File("server.log");
    const auto port = server.port();
    // After the restart: every acknowledged write is there.
    auto ex = Http(port, "GET", "/api/v1/executions/" + std::to_string(f.execution), f.viewer);
    ASSERT_EQ(ex.status, 200) << ex.body;
    const auto last_cell_seq = ex.Json()["last_cell_seq"].get<std::int64_t>();
    ASSERT_GE(last_cell_seq, acked_seq) << "an acknowledged event batch was lost";
    json resend = json::array();
    for (std::int64_t s = 3; s <= acked_seq; ++s) resend.push_back({{"cell_seq", s}, {"kind", "tie_done"}, {"bar", 0}, {"tie", s}});
    if (!resend.empty()) {
      for (std::size_t from = 0; from < resend.size(); from += 1000) {
        json part = json::array();
        for (std::size_t k = from; k < std::min(resend.size(), from + 1000); ++k) part.push_back(resend[k]);
        auto r = Http(port, "POST", "/api/v1/executions/" + std::to_string(f.execution) + "/events", f.cell, json{{"events", part}}.dump());
        ASSERT_EQ(r.status, 200) << r.body;
        EXPECT_TRUE(r.Json()["applied"].empty()) << "a resent event was applied twice";
        EXPECT_EQ(r.Json()["duplicates"].size(), part.size());
      }
    }
    for (auto job : acked_jobs) EXPECT_EQ(Http(port, "GET", "/api/v1/jobs/" + std::to_string(job), f.viewer).status, 200);
    for (auto plan : acked_approvals) {
      auto r = Http(port, "GET", "/api/v1/plans/" + std::to_string(plan), f.viewer);
      ASSERT_EQ(r.status, 200);
      EXPECT_FALSE(r.Json()["approval"].is_null()) << "acknowledged approval of plan " << plan << " lost";
    }
    next_seq = last_cell_seq + 1;
    acked_seq = last_cell_seq;

    // Load, then kill -9 at a random moment.
    std::atomic<bool> stop{false};
    std::atomic<std::int64_t> acked{acked_seq};
    std::thread events([&] {
      std::int64_t seq = next_seq;
      while (!stop) {
        json batch = json::array();
        for (int k = 0; k < 20; ++k, ++seq) batch.push_back({{"cell_seq", seq}, {"kind", "tie_done"}, {"bar", 0}, {"tie", seq}});
        auto r = Http(port, "POST", "/api/v1/executions/" + std::to_string(f.execution) + "/events", f.cell,
                      json{{"events", batch}}.dump());
        if (r.status != 200) break;  // killed
        acked = seq - 1;
      }
    });
    std::vector<std::int64_t> jobs_now, approvals_now;
    std::mutex m;
    std::thread writes([&] {
      int k = 0;
      while (!stop) {
        auto r = Http(port, "POST", "/api/v1/cages/" + std::to_string(f.cage.value()) + "/plans", f.engineer, "",
                      {{"Idempotency-Key", "it" + std::to_string(it) + "-" + std::to_string(k++)}});
        if (r.status != 202) break;
        std::lock_guard lock(m);
        jobs_now.push_back(r.Json()["id"].get<std::int64_t>());
        if (next_plan < f.plans.size()) {
          const auto [plan, etag] = f.plans[next_plan];
          auto a = Http(port, "POST", "/api/v1/plans/" + std::to_string(plan) + "/approve", f.engineer, "", {{"If-Match", etag}});
          if (a.status == 200) {
            approvals_now.push_back(plan);
            ++next_plan;
          } else if (a.status == 412) {
            ++next_plan;  // approved by the request whose response the kill swallowed
          } else {
            break;
          }
        }
      }
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(20 + static_cast<int>(rng() % 230)));
    server.Kill();
    stop = true;
    events.join();
    writes.join();
    acked_seq = acked;
    acked_jobs.insert(acked_jobs.end(), jobs_now.begin(), jobs_now.end());
    acked_approvals.insert(acked_approvals.end(), approvals_now.begin(), approvals_now.end());
  }
  EXPECT_GT(acked_seq, 2) << "no batch was acknowledged at all";
}

TEST(CrashTest, AJobRunningWhenTheServerIsKilledIsRequeuedAndThenRuns) {
  ASSERT_TRUE(std::filesystem::exists(kBinary)) << kBinary << " is not built";
  TempDir dir;
  const std::string db = dir.File("job.db");
  Fixture f = Prepare(db, 0);
  std::int64_t job = 0;
  {
    ServerProcess server(dir, db, 0);  // no workers: the job stays queued
    ASSERT_NE(server.port(), 0);
    auto r = Http(server.port(), "POST", "/api/v1/cages/" + std::to_string(f.cage.value()) + "/plans", f.engineer, "{\"seed\":3}");
    ASSERT_EQ(r.status, 202) << r.body;
    job = r.Json()["id"];
    // A worker of that process claims it (the store is shared through the file), then the
    // process dies with the job running.
    storage::SqliteOptions o;
    o.path = db;
    auto store = std::move(storage::OpenSqliteStore(o)).value();
    auto claimed = store->ClaimNextJob("pid-killed:w1", std::chrono::minutes(10), {"plan"});
    ASSERT_TRUE(claimed.ok() && claimed->has_value());
    EXPECT_EQ((*claimed)->state, storage::JobState::kRunning);
    server.Kill();
  }
  {
    ServerProcess server(dir, db, 0);  // start-up requeues every running job
    ASSERT_NE(server.port(), 0);
    auto r = Http(server.port(), "GET", "/api/v1/jobs/" + std::to_string(job), f.viewer);
    ASSERT_EQ(r.status, 200);
    EXPECT_EQ(r.Json()["state"], "queued");
    EXPECT_EQ(r.Json()["attempts"], 1);
    server.Kill();
  }
  ServerProcess server(dir, db, 1);  // a worker runs it to its outcome
  ASSERT_NE(server.port(), 0);
  json j;
  for (int i = 0; i < 200; ++i) {
    j = Http(server.port(), "GET", "/api/v1/jobs/" + std::to_string(job), f.viewer).Json();
    if (j["state"] != "queued" && j["state"] != "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(j["state"], "failed") << j.dump();
  // The fixture's cage document is "{}": the real planner refuses it, saying why.
  EXPECT_EQ(j["error"].get<std::string>().rfind("the cage version cannot be read", 0), 0u) << j.dump();
  EXPECT_EQ(j["attempts"], 2);
}

}  // namespace
}  // namespace rebarcell::server
