// The real server over loopback with Beast's HTTP client: routes and their statuses, static
// files, limits, timeouts, the connection cap, keep-alive and graceful shutdown.
#include <gtest/gtest.h>

#include <fstream>
#include <thread>

#include "tests/server/server_test_util.h"

namespace rebarcell::server {
namespace {

using testing::Http;
using testing::HttpClient;
using testing::ServerFixture;

class ServerTest : public ServerFixture {
 protected:
  void Configure(ServerOptions& o, api::ServiceOptions& s) override {
    std::filesystem::create_directories(o.web_dir / "js");
    std::ofstream(o.web_dir / "index.html") << "<!doctype html><title>rebarcell</title>";
    std::ofstream(o.web_dir / "js" / "app.js") << "export const x = 1;";
    std::ofstream(o.web_dir.parent_path() / "secret.txt") << "secret";
    o.header_timeout = header_timeout_;
    o.max_connections = max_connections_;
    s.upload_body_limit = 1024 * 1024;  // small, so that the test can exceed it cheaply
  }
  std::chrono::seconds header_timeout_{10};
  std::size_t max_connections_ = 64;
};

TEST_F(ServerTest, OperationalRoutes) {
  auto r = Http(port_, "GET", "/healthz");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.Json()["status"], "ok");
  r = Http(port_, "GET", "/api/v1/openapi.json");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.Json()["openapi"], "3.1.0");
  // A request is counted once its response has been written, which can be a moment after the
  // client has read it: poll /metrics briefly (bounded) until the previous requests show.
  for (int attempt = 0; attempt < 100; ++attempt) {
    r = Http(port_, "GET", "/metrics");
    ASSERT_EQ(r.status, 200);
    if (r.body.find("rebarcell_http_request_duration_seconds_bucket{route=\"getOpenApi\"") != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(r.Header("Content-Type"), "text/plain; version=0.0.4; charset=utf-8");
  EXPECT_NE(r.body.find("rebarcell_http_requests_total{route=\"getHealth\",status=\"200\"} 1"), std::string::npos) << r.body;
  EXPECT_NE(r.body.find("rebarcell_http_request_duration_seconds_bucket{route=\"getOpenApi\""), std::string::npos);
  EXPECT_NE(r.body.find("rebarcell_open_connections"), std::string::npos);
  EXPECT_NE(r.body.find("rebarcell_jobs{state=\"queued\"} 0"), std::string::npos);
}

TEST_F(ServerTest, EveryRouteAnswersOverTheWireWithADocumentedStatus) {
  for (const auto& route : api::Service::Routes()) {
    std::string target = route.pattern;
    for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
             {"{cage}", "1"}, {"{job}", "1"}, {"{plan}", "1"}, {"{execution}", "1"}, {"{cell}", "cell-1"}}) {
      for (auto p = target.find(from); p != std::string::npos; p = target.find(from)) target.replace(p, from.size(), to);
    }
    const std::string token = route.roles.empty() ? "" :
        (std::count(route.roles.begin(), route.roles.end(), api::Role::kEngineer) ? engineer_ : cell1_);
    auto r = Http(port_, route.method, target, token, route.method == "POST" ? "{}" : "");
    SCOPED_TRACE(route.method + " " + target + ": " + r.body);
    EXPECT_TRUE(std::count(route.statuses.begin(), route.statuses.end(), r.status)) << r.status;
    if (!route.roles.empty()) {
      EXPECT_EQ(Http(port_, route.method, target, "", "").status, 401);
    }
  }
}

TEST_F(ServerTest, ProblemJsonForUnknownRoutesAndMethods) {
  auto r = Http(port_, "GET", "/api/v1/unknown", viewer_);
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(r.Header("Content-Type"), "application/problem+json");
  EXPECT_EQ(r.Json()["status"], 404);
  r = Http(port_, "PATCH", "/api/v1/cages", engineer_);
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(r.Header("Allow"), "POST, GET");
}

TEST_F(ServerTest, StaticFilesWithMimeTypesAndNoTraversal) {
  auto r = Http(port_, "GET", "/");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.Header("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(r.body.find("rebarcell"), std::string::npos);
  r = Http(port_, "GET", "/js/app.js");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.Header("Content-Type"), "text/javascript; charset=utf-8");
  for (const char* evil : {"/../secret.txt", "/%2e%2e/secret.txt", "/js/%2E%2E/%2e%2e/secret.txt", "/js/..%2f..%2fsecret.txt"}) {
    r = Http(port_, "GET", evil);
    EXPECT_EQ(r.status, 404) << evil;
    EXPECT_EQ(r.body.find("secret"), std::string::npos) << evil;
  }
  r = Http(port_, "GET", "/missing.js");
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(Http(port_, "POST", "/index.html", "", "x").status, 405);
  HttpClient c(port_);
  r = c.Send("HEAD", "/js/app.js");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.Header("Content-Length"), std::to_string(std::string("export const x = 1;").size()));
  EXPECT_TRUE(r.body.empty());
}

TEST_F(ServerTest, BodyLimitsAnswer413) {
  // Default routes: 64 KiB.
  auto r = Http(port_, "POST", "/api/v1/executions", cell1_, std::string(64 * 1024 + 1, ' '));
  EXPECT_EQ(r.status, 413);
  EXPECT_EQ(r.Header("Content-Type"), "application/problem+json");
  EXPECT_TRUE(r.closed);
  // Uploads: their own (here 1 MiB) limit; below it the body reaches the route (415: no type).
  r = Http(port_, "POST", "/api/v1/cages", engineer_, std::string(512 * 1024, 'x'), {{"Content-Type", "text/plain"}});
  EXPECT_EQ(r.status, 415);
  r = Http(port_, "POST", "/api/v1/cages", engineer_, std::string(1024 * 1024 + 1, 'x'), {{"Content-Type", "model/ifc"}});
  EXPECT_EQ(r.status, 413);
  // Chunked bodies are limited while they stream in.
  HttpClient c(port_);
  c.WriteRaw("POST /api/v1/executions HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + cell1_ +
             "\r\nTransfer-Encoding: chunked\r\nContent-Type: application/json\r\n\r\n");
  std::string chunk(32 * 1024, ' ');
  char size[16];
  std::snprintf(size, sizeof size, "%zx\r\n", chunk.size());
  for (int i = 0; i < 3; ++i) c.WriteRaw(size + chunk + "\r\n");
  c.WriteRaw("0\r\n\r\n");
  r = c.Read();
  EXPECT_EQ(r.status, 413) << r.body;
}

TEST_F(ServerTest, MalformedRequestsGet400AndHugeHeaders431) {
  HttpClient c(port_);
  c.WriteRaw("GARBAGE\r\n\r\n");
  EXPECT_EQ(c.Read().status, 400);
  HttpClient d(port_);
  d.WriteRaw("GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: " + std::string(20000, 'a') + "\r\n\r\n");
  EXPECT_EQ(d.Read().status, 431);
}

TEST_F(ServerTest, KeepAliveServesManyRequestsOnOneConnection) {
  HttpClient c(port_);
  for (int i = 0; i < 50; ++i) {
    auto r = c.Send("GET", "/api/v1/cages", viewer_);
    ASSERT_EQ(r.status, 200) << i;
    ASSERT_FALSE(r.closed);
  }
}

class ServerTimeoutTest : public ServerTest {
 protected:
  void SetUp() override {
    header_timeout_ = std::chrono::seconds(1);
    ServerTest::SetUp();
  }
};

TEST_F(ServerTimeoutTest, AnIncompleteHeaderIsDroppedAfterTheHeaderTimeout) {
  HttpClient c(port_);
  c.WriteRaw("GET /healthz HTTP/1.1\r\nHost: x\r\n");  // never finished
  EXPECT_TRUE(c.WaitClosed(std::chrono::seconds(8)));
}

class ServerCapTest : public ServerTest {
 protected:
  void SetUp() override {
    max_connections_ = 2;
    ServerTest::SetUp();
  }
};

TEST_F(ServerCapTest, ConnectionsOverTheCapGet503) {
  HttpClient a(port_), b(port_);
  ASSERT_EQ(a.Send("GET", "/healthz").status, 200);
  ASSERT_EQ(b.Send("GET", "/healthz").status, 200);
  HttpClient c(port_);
  auto r = c.Read();
  EXPECT_EQ(r.status, 503);
  EXPECT_EQ(r.Header("Retry-After"), "1");
  EXPECT_EQ(r.Header("Content-Type"), "application/problem+json");
}

TEST_F(ServerTest, GracefulStopFinishesALongPollAndClosesIdleConnections) {
  HttpClient idle(port_);
  ASSERT_EQ(idle.Send("GET", "/healthz").status, 200);
  HttpClient poller(port_);
  poller.WriteRaw("GET /api/v1/cells/cell-1/next-program?wait=30 HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " +
                  cell1_ + "\r\n\r\n");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  server_->Stop();
  auto r = poller.Read();
  EXPECT_EQ(r.status, 204) << "the long-poll is answered at shutdown";
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(idle.WaitClosed(std::chrono::seconds(5)));
  server_->Wait();
  EXPECT_EQ(server_->connection_count(), 0u);
}

}  // namespace
}  // namespace rebarcell::server
