#pragma once
// Integration-test helpers: the real Server on 127.0.0.1 with a free port (bound to port 0) over
// a temporary database, and Beast HTTP / WebSocket clients with timeouts.

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "api/service.h"
#include "server/server.h"
#include "storage/sqlite_store.h"

namespace rebarcell::server::testing {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using json = nlohmann::json;

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "rbc-server-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

struct HttpResult {
  int status = 0;
  std::map<std::string, std::string> headers;
  std::string body;
  bool closed = false;  // the server closed the connection after it
  json Json() const { return json::parse(body, nullptr, false); }
  std::string Header(const std::string& name) const {
    auto it = headers.find(name);
    return it == headers.end() ? "" : it->second;
  }
};

// A keep-alive HTTP/1.1 client on one connection. Not thread-safe.
class HttpClient {
 public:
  explicit HttpClient(std::uint16_t port) : port_(port), stream_(ioc_) { Connect(); }

  // A refused connection (the crash test kills the server while threads are sending) is
  // reported as status -1 by Send, not thrown: a throw inside a test thread would abort.
  void Connect() {
    stream_.expires_after(std::chrono::seconds(10));
    connect_error_ = {};
    stream_.socket().connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port_), connect_error_);
  }
  bool connected() const { return !connect_error_; }

  HttpResult Send(const std::string& method, const std::string& target, const std::string& token = "",
                  const std::string& body = "", std::map<std::string, std::string> headers = {}) {
    http::request<http::string_body> req;
    req.method_string(method);
    req.target(target);
    req.version(11);
    req.set(http::field::host, "127.0.0.1:" + std::to_string(port_));
    if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
    for (auto& [k, v] : headers) req.set(k, v);
    if (!body.empty() && !headers.count("Content-Type")) req.set(http::field::content_type, "application/json");
    req.body() = body;
    req.prepare_payload();
    return Exchange(req);
  }

  HttpResult Exchange(http::request<http::string_body>& req) {
    HttpResult out;
    if (connect_error_) {
      out.status = -1;
      out.closed = true;
      return out;
    }
    beast::error_code ec;
    beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(30));
    http::write(stream_.socket(), req, ec);
    if (ec) {
      out.status = -1;
      return out;
    }
    return Read(req.method() == http::verb::head);
  }

  HttpResult Read(bool head = false) {
    HttpResult out;
    beast::error_code ec;
    http::response_parser<http::string_body> parser;
    parser.body_limit(256 * 1024 * 1024);
    parser.skip(head);
    http::read(stream_.socket(), buffer_, parser, ec);
    if (ec) {
      out.status = -1;
      out.closed = true;
      return out;
    }
    auto& res = parser.get();
    out.status = static_cast<int>(res.result_int());
    for (const auto& f : res) out.headers[std::string(f.name_string())] = std::string(f.value());
    out.body = res.body();
    out.closed = !res.keep_alive();
    return out;
  }

  // Writes raw bytes (for malformed or partial requests).
  void WriteRaw(const std::string& bytes) {
    beast::error_code ec;
    net::write(stream_.socket(), net::buffer(bytes), ec);
  }

  // True when the server closed the connection (reads EOF) within `timeout`.
  bool WaitClosed(std::chrono::milliseconds timeout) {
    stream_.socket().non_blocking(false);
    timeval tv{static_cast<long>(timeout.count() / 1000), static_cast<long>((timeout.count() % 1000) * 1000)};
    setsockopt(stream_.socket().native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    char c;
    beast::error_code ec;
    for (;;) {
      const auto n = stream_.socket().read_some(net::buffer(&c, 1), ec);
      if (ec == net::error::eof || ec == net::error::connection_reset) return true;
      if (ec) return false;  // timeout
      (void)n;
    }
  }

 private:
  std::uint16_t port_;
  net::io_context ioc_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  beast::error_code connect_error_;
};

// One request on a fresh connection.
inline HttpResult Http(std::uint16_t port, const std::string& method, const std::string& target,
                       const std::string& token = "", const std::string& body = "",
                       std::map<std::string, std::string> headers = {}) {
  HttpClient c(port);
  return c.Send(method, target, token, body, std::move(headers));
}

// A WebSocket client with timeouts (async operations run on its own io_context).
class WsClient {
 public:
  // Returns the HTTP status of a refused handshake in `refused_status` (0 when accepted).
  WsClient(std::uint16_t port, const std::string& target, const std::string& token = "",
           const std::string& origin = "")
      : ws_(ioc_) {
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(10));
    beast::get_lowest_layer(ws_).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    ws_.set_option(websocket::stream_base::decorator([token, origin](websocket::request_type& req) {
      if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
      if (!origin.empty()) req.set(http::field::origin, origin);
    }));
    beast::error_code ec;
    ws_.handshake(response_, "127.0.0.1:" + std::to_string(port), target, ec);
    if (ec) refused_status = static_cast<int>(response_.result_int());
    beast::get_lowest_layer(ws_).expires_never();
  }

  // The next text message, or nullopt on timeout / close (then close_code() says why).
  std::optional<std::string> Next(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    if (closed_) return std::nullopt;
    std::optional<std::string> out;
    bool done = false;
    buffer_.clear();
    ws_.async_read(buffer_, [&](beast::error_code ec, std::size_t) {
      done = true;
      if (ec) {
        closed_ = true;
        return;
      }
      out = beast::buffers_to_string(buffer_.data());
    });
    ioc_.restart();
    ioc_.run_for(timeout);
    if (!done) {
      // Timed out: cancel the read (the stream is unusable afterwards).
      beast::get_lowest_layer(ws_).cancel();
      ioc_.restart();
      ioc_.run_for(std::chrono::seconds(1));
      closed_ = true;
      timed_out_ = true;
    }
    return out;
  }

  std::vector<json> NextN(std::size_t n, std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    std::vector<json> out;
    while (out.size() < n) {
      auto m = Next(timeout);
      if (!m) break;
      out.push_back(json::parse(*m));
    }
    return out;
  }

  int close_code() const { return static_cast<int>(ws_.reason().code); }
  bool timed_out() const { return timed_out_; }
  void Close() {
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws_).close();
  }
  int refused_status = 0;

 private:
  net::io_context ioc_;
  websocket::stream<beast::tcp_stream> ws_;
  websocket::response_type response_;
  beast::flat_buffer buffer_;
  bool closed_ = false;
  bool timed_out_ = false;
};

// The real server in this process on 127.0.0.1:<free port> over a temporary database, with a
// token per role.
class ServerFixture : public ::testing::Test {
 protected:
  void SetUp() override { StartServer(); }
  void TearDown() override { StopServer(); }

  virtual void Configure(ServerOptions&, api::ServiceOptions&) {}

  void StartServer() {
    storage::SqliteOptions o;
    o.path = dir_.File("server.db");
    o.read_connections = 4;
    auto s = storage::OpenSqliteStore(o);
    ASSERT_TRUE(s.ok()) << s.error().message;
    store_ = std::move(s).value();
    ServerOptions options;
    options.port = 0;
    options.io_threads = 2;
    options.access_log = nullptr;
    options.web_dir = dir_.path() / "web";
    options.shutdown_grace = std::chrono::seconds(3);
    api::ServiceOptions service_options;
    Configure(options, service_options);
    service_ = std::make_unique<api::Service>(*store_, service_options);
    server_ = std::make_unique<Server>(options, *service_);
    server_->Start();
    port_ = server_->port();
    auto make = [&](storage::Role role, const std::string& cell) {
      std::optional<storage::CellId> id;
      if (!cell.empty()) id = store_->EnsureCell(cell).value().id;
      return store_->CreateToken(role, id, "test").value().token;
    };
    viewer_ = make(storage::Role::kViewer, "");
    engineer_ = make(storage::Role::kEngineer, "");
    cell1_ = make(storage::Role::kCell, "cell-1");
  }

  void StopServer() {
    if (server_) {
      server_->Stop();
      server_->Wait();
    }
    server_.reset();
    service_.reset();
    store_.reset();
  }

  // A cage stored directly and a fixture plan (no planner in this build), approved, with a JSON
  // program, and a running execution on cell-1: what event ingestion needs.
  std::int64_t MakeRunningExecution(int bars, int ties_per_bar, storage::CageId* cage_out = nullptr) {
    storage::NewCageVersion v;
    v.media_type = "application/json";
    v.original = "{}";
    v.cage_document = "{}";
    v.import_report = "{}";
    v.bar_count = bars;
    auto cage = store_->CreateCage("fixture", v).value();
    storage::NewPlan p;
    p.cage_version = cage.latest.id;
    p.document = "{\"test_fixture_plan\":" + std::to_string(cage.id.value()) + "}";
    p.report = "{\"verified\":true}";  // a fixture: approvable
    for (int i = 0; i < bars; ++i) p.bars.push_back({model::RebarId(i), ties_per_bar});
    auto plan = store_->InsertPlan(p).value();
    EXPECT_TRUE(store_->ApprovePlan(plan.id, plan.content_hash, "test").ok());
    auto program = store_->PutProgram(plan.id, storage::ProgramFormat::kJson, "{}").value();
    auto cell = store_->GetCellByName("cell-1").value();
    auto execution = store_->StartExecution(program.id, cell.id);
    EXPECT_TRUE(execution.ok()) << execution.error().message;
    if (cage_out) *cage_out = cage.id;
    return execution->id.value();
  }

  TempDir dir_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<api::Service> service_;
  std::unique_ptr<Server> server_;
  std::uint16_t port_ = 0;
  std::string viewer_, engineer_, cell1_;
};

}  // namespace rebarcell::server::testing
