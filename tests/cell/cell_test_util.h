#pragma once
// Helpers for the cell simulator's tests: child processes (rebarcell-server, rebarcell-cell,
// rebarcell), a free port on 127.0.0.1, HTTP through the simulator's own client, the event
// stream through a Beast WebSocket client, and the path from a cage file to an approved plan
// (uploaded, planned by the real planner in the server, verified, approved).

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tools/rebarcell-cell/http_client.h"

namespace rebarcell::cell::testing {

using json = nlohmann::json;

inline const std::string kBin = std::string(REBARCELL_BINARY_DIR) + "/bin/";
inline const std::string kSource = REBARCELL_SOURCE_DIR;

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "rbc-cell-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    if (!std::getenv("REBARCELL_KEEP_TEST_DIRS")) std::filesystem::remove_all(path_, ec);
  }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A child process with stdout and stderr appended to `log`.
class Process {
 public:
  Process(std::vector<std::string> argv, const std::string& log) {
    pid_ = fork();
    if (pid_ == 0) {
      FILE* f = std::freopen(log.c_str(), "a", stderr);
      (void)f;
      dup2(fileno(stderr), fileno(stdout));
      std::vector<char*> a;
      for (auto& s : argv) a.push_back(s.data());
      a.push_back(nullptr);
      execv(a[0], a.data());
      _exit(127);
    }
  }
  ~Process() {
    if (pid_ > 0) Kill(SIGKILL);
  }
  // The exit code (128 + signal when killed), or nullopt if still running after `timeout`.
  std::optional<int> Wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      int status = 0;
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      if (std::chrono::steady_clock::now() > end) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  void Kill(int sig) {
    if (pid_ <= 0) return;
    ::kill(pid_, sig);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  bool running() const { return pid_ > 0; }

 private:
  pid_t pid_ = -1;
};

// Runs a command to its end; returns its exit code and output.
inline int RunCommand(std::vector<std::string> argv, std::string& output, const std::string& log) {
  std::filesystem::remove(log);
  Process p(std::move(argv), log);
  auto rc = p.Wait(std::chrono::seconds(240));
  output = ReadText(log);
  return rc.value_or(-1);
}

// A port on 127.0.0.1 that was free a moment ago (the server is restarted on the same port).
inline std::uint16_t FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

inline HttpResponse Http(std::uint16_t port, const std::string& method, const std::string& target, const std::string& token,
                         const std::string& body = "", const std::map<std::string, std::string>& headers = {}) {
  HttpClient c(HttpUrl{"127.0.0.1", port, ""}, token);
  return c.Send(method, target, body, std::chrono::seconds(30), headers);
}

// rebarcell-server as a child process on 127.0.0.1:`port` over `db`, serving the cell file
// `cell` (in cells/); its access log goes to `access_log` ("off": none).
class ServerProcess {
 public:
  ServerProcess(const TempDir& dir, std::string db, std::uint16_t port, std::string cell = "default.json",
                std::string access_log = "off")
      : dir_(dir), db_(std::move(db)), port_(port), cell_(std::move(cell)), access_log_(std::move(access_log)) {
    Start();
  }
  void Start() {
    process_.emplace(std::vector<std::string>{kBin + "rebarcell-server", "--db", db_, "--port", std::to_string(port_), "--workers",
                                              "1", "--access-log", access_log_, "--cell", kSource + "/cells/" + cell_, "--web",
                                              kSource + "/web"},
                     dir_.File("server.log"));
    for (int i = 0; i < 300; ++i) {
      if (Http(port_, "GET", "/healthz", "").status == 200) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "rebarcell-server did not answer /healthz on port " << port_ << "; log:\n" << ReadText(dir_.File("server.log"));
  }
  void KillNine() { process_->Kill(SIGKILL); }
  void Stop() { process_->Kill(SIGTERM); }
  std::uint16_t port() const { return port_; }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }

 private:
  const TempDir& dir_;
  std::string db_;
  std::uint16_t port_;
  std::string cell_;
  std::string access_log_;
  std::optional<Process> process_;
};

// Creates a token with `rebarcell-server token create` (the last line of its output).
inline std::string CreateToken(const TempDir& dir, const std::string& db, const std::string& role, const std::string& cell = "") {
  std::vector<std::string> argv = {kBin + "rebarcell-server", "token", "create", "--db", db, "--role", role};
  if (!cell.empty()) argv.insert(argv.end(), {"--cell", cell});
  std::string out;
  const int rc = RunCommand(argv, out, dir.File("token.log"));
  EXPECT_EQ(rc, 0) << out;
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out.substr(out.find_last_of('\n') == std::string::npos ? 0 : out.find_last_of('\n') + 1);
}

// Polls the job at `job_url` until it ends (succeeded, failed, cancelled) or `limit` passes (a
// hang guard, not a performance check); returns its last JSON (an object, maybe empty).
inline json WaitForJob(std::uint16_t port, const std::string& token, const std::string& job_url, std::chrono::seconds limit) {
  json j = json::object();
  const auto give_up = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < give_up) {
    j = json::parse(Http(port, "GET", job_url, token).body, nullptr, false);
    if (!j.is_object()) j = json::object();
    const std::string state = j.value("state", "");
    if (state == "succeeded" || state == "failed" || state == "cancelled") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return j;
}

struct ApprovedPlan {
  std::int64_t cage_id = 0;
  std::int64_t cage_version = 0;
  std::int64_t plan_id = 0;
  json report;
  int bars = 0;
};

// Uploads `cage_file`, plans it with the server's real planner (seed 1), requires the report to
// say verified, and approves it with its ETag; the server must then serve the JSON program it
// made at approval. Fails the test (ADD_FAILURE, plan_id 0) on any step.
inline ApprovedPlan PlanAndApprove(std::uint16_t port, const std::string& engineer, const std::string& cage_file,
                                   std::chrono::seconds planning_limit = std::chrono::seconds(120)) {
  ApprovedPlan out;
  auto up = Http(port, "POST", "/api/v1/cages?name=cell-test", engineer, ReadText(cage_file));
  if (up.status != 201) {
    ADD_FAILURE() << "upload: " << up.status << " " << up.body;
    return out;
  }
  const json cage = json::parse(up.body);
  out.cage_id = cage["id"].get<std::int64_t>();
  auto job = Http(port, "POST", "/api/v1/cages/" + std::to_string(out.cage_id) + "/plans", engineer, R"({"seed":1,"threads":2})");
  if (job.status != 202) {
    ADD_FAILURE() << "plan: " << job.status << " " << job.body;
    return out;
  }
  const std::string job_url = "/api/v1/jobs/" + std::to_string(json::parse(job.body)["id"].get<std::int64_t>());
  const json j = WaitForJob(port, engineer, job_url, planning_limit);
  if (j.value("state", "") != "succeeded" || !j.contains("plan_id") || j["plan_id"].is_null()) {
    ADD_FAILURE() << "planning job did not succeed: " << j.dump();
    return out;
  }
  const std::string plan_url = "/api/v1/plans/" + std::to_string(j["plan_id"].get<std::int64_t>());
  auto plan = Http(port, "GET", plan_url, engineer);
  const json p = json::parse(plan.body);
  out.report = p["report"];
  out.cage_version = p["cage_version"].get<std::int64_t>();
  if (out.report.value("verified", false) != true) {
    ADD_FAILURE() << "the plan is not verified: " << out.report.dump();
    return out;
  }
  auto ok = Http(port, "POST", plan_url + "/approve", engineer, "", {{"If-Match", plan.Header("etag")}});
  if (ok.status != 200) {
    ADD_FAILURE() << "approve: " << ok.status << " " << ok.body;
    return out;
  }
  out.bars = out.report.value("bars_planned", 0);
  const auto program = Http(port, "GET", plan_url + "/program?format=json", engineer);
  if (program.status != 200) {
    ADD_FAILURE() << "no JSON program after approval: " << program.status << " " << program.body;
    return out;
  }
  out.plan_id = p["id"].get<std::int64_t>();
  return out;
}

// Every cell_seq the server applied for `execution`, read from the event stream replayed from
// the start (after=0), in stream order, up to the execution's final event.
inline std::vector<std::int64_t> StreamCellSeqs(std::uint16_t port, const std::string& token, std::int64_t execution) {
  namespace beast = boost::beast;
  namespace websocket = beast::websocket;
  using tcp = boost::asio::ip::tcp;
  std::vector<std::int64_t> seqs;
  boost::asio::io_context ioc;
  websocket::stream<beast::tcp_stream> ws(ioc);
  beast::get_lowest_layer(ws).expires_after(std::chrono::seconds(10));
  beast::get_lowest_layer(ws).connect(tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port));
  ws.set_option(websocket::stream_base::decorator(
      [&](websocket::request_type& req) { req.set(beast::http::field::authorization, "Bearer " + token); }));
  ws.handshake("127.0.0.1:" + std::to_string(port), "/api/v1/stream?after=0");
  for (;;) {
    beast::flat_buffer buffer;
    beast::get_lowest_layer(ws).expires_after(std::chrono::seconds(10));
    beast::error_code ec;
    ws.read(buffer, ec);
    if (ec) {
      ADD_FAILURE() << "stream ended before execution " << execution << " finished: " << ec.message();
      break;
    }
    const json m = json::parse(beast::buffers_to_string(buffer.data()), nullptr, false);
    if (!m.is_object() || !m.contains("data") || !m["data"].is_object()) continue;
    const json& d = m["data"];
    if (d.value("execution_id", std::int64_t{0}) != execution) continue;
    if (d.contains("cell_seq") && d["cell_seq"].is_number_integer()) seqs.push_back(d["cell_seq"].get<std::int64_t>());
    const std::string type = d.value("type", "");
    if (type == "execution.succeeded" || type == "execution.failed") break;
  }
  beast::error_code ec;
  beast::get_lowest_layer(ws).close();
  return seqs;
}

// Expects the server to have applied every cell_seq 1..last of the execution in `twin` (a
// finished one: its stream ends with a final event) exactly once; returns last.
inline std::int64_t ExpectEachEventOnce(std::uint16_t port, const std::string& token, const json& twin) {
  const std::int64_t execution = twin["execution"]["id"].get<std::int64_t>();
  const std::int64_t last = twin["execution"]["last_cell_seq"].get<std::int64_t>();
  std::vector<std::int64_t> sorted = StreamCellSeqs(port, token, execution);
  std::sort(sorted.begin(), sorted.end());
  std::vector<std::int64_t> expected(static_cast<std::size_t>(last));
  std::iota(expected.begin(), expected.end(), 1);
  EXPECT_EQ(sorted, expected) << "the server's events for execution " << execution << " are not cell_seq 1.." << last
                              << " exactly once each";
  return last;
}

// Expects `twin` to show a finished build: `bars` bars, every one tied with all its ties, and
// the execution succeeded. Returns the ties made.
inline int ExpectEveryBarTied(const json& twin, std::size_t bars) {
  EXPECT_EQ(twin["bars"].size(), bars) << twin.dump();
  int ties = 0;
  for (const auto& b : twin["bars"]) {
    EXPECT_EQ(b["state"], "tied") << b.dump();
    EXPECT_EQ(b["ties_done"], b["ties_total"]) << b.dump();
    ties += b["ties_done"].get<int>();
  }
  EXPECT_TRUE(twin["execution"].is_object()) << twin.dump();
  EXPECT_EQ(twin["execution"]["state"], "succeeded") << twin.dump();
  return ties;
}

}  // namespace rebarcell::cell::testing
