// The Beast listener, HTTP sessions and WebSocket sessions. Shape after the Boost.Beast 1.74
// advanced server: each session owns itself through shared_from_this and runs on its own strand
// (the socket's executor is a strand made at accept); one write at a time per session.
#include "server/server.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <ctime>
#include <deque>
#include <fstream>
#include <iterator>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <unordered_map>
#include <vector>

#include <boost/asio/bind_executor.hpp>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "server/static_files.h"

namespace rebarcell::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {

using Clock = std::chrono::steady_clock;

std::string UtcNow() {
  const auto now = std::chrono::system_clock::now();
  const auto t = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()) % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                static_cast<int>(ms.count()));
  return buf;
}

// Strips control characters so that a request target cannot forge log lines.
std::string LogSafe(std::string_view s, std::size_t max = 512) {
  std::string out;
  out.reserve(std::min(s.size(), max));
  for (char c : s.substr(0, max)) out.push_back(static_cast<unsigned char>(c) < 0x20 || c == 0x7f ? '?' : c);
  return out;
}

}  // namespace

// Something the server must tell to stop at shutdown. Runs on its own strand.
class Session {
 public:
  virtual ~Session() = default;
  virtual void Shutdown() = 0;  // thread-safe: posts to the session's strand
  virtual void ForceClose() = 0;  // thread-safe: closes the socket (after the grace period)
};

struct Server::Impl : std::enable_shared_from_this<Server::Impl> {
  Impl(ServerOptions o, api::Service& s) : options(std::move(o)), service(s), acceptor(ioc) {}

  ServerOptions options;
  api::Service& service;
  net::io_context ioc;
  tcp::acceptor acceptor;
  std::unique_ptr<net::signal_set> signals;
  std::vector<std::thread> threads;
  std::atomic<bool> stopping{false};
  std::atomic<bool> started{false};
  std::atomic<std::size_t> connections{0};
  std::atomic<std::size_t> streams{0};
  std::uint16_t bound_port = 0;

  std::mutex sessions_mutex;
  std::unordered_map<Session*, std::weak_ptr<Session>> sessions;
  std::condition_variable sessions_cv;

  std::mutex log_mutex;
  std::mutex done_mutex;
  std::condition_variable done_cv;
  bool done = false;

  void Register(const std::shared_ptr<Session>& s) {
    std::lock_guard lock(sessions_mutex);
    sessions[s.get()] = s;
  }
  void Unregister(Session* s) {
    std::lock_guard lock(sessions_mutex);
    sessions.erase(s);
    sessions_cv.notify_all();
  }

  void Log(const std::string& line) {
    if (!options.access_log) return;
    std::lock_guard lock(log_mutex);
    std::fwrite(line.data(), 1, line.size(), options.access_log);
    std::fflush(options.access_log);
  }

  void DoAccept();
  void OnAccept(beast::error_code ec, tcp::socket socket);
  void BeginStop();
};

namespace {

// ------------------------------------------------------------------------------------------
// WebSocket session: replays events after the client's seq from the database, then sends live
// events. Keeps a cursor (the highest global seq handled) so that nothing is sent twice and any
// gap between live batches is read from the database.
class WsSession : public Session, public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(beast::tcp_stream&& stream, std::shared_ptr<Server::Impl> server, api::StreamGrant grant)
      : ws_(std::move(stream)),
        server_(std::move(server)),
        grant_(std::move(grant)),
        cursor_(grant_.after_seq),
        close_timer_(ws_.get_executor()) {
    ++server_->streams;
  }
  ~WsSession() override {
    if (subscription_) server_->service.hub().Unsubscribe(subscription_);
    --server_->streams;
    --server_->connections;
    server_->Unregister(this);
  }

  void Run(http::request<http::string_body> req) {
    beast::get_lowest_layer(ws_).expires_never();
    auto timeouts = websocket::stream_base::timeout::suggested(beast::role_type::server);
    timeouts.idle_timeout = std::chrono::seconds(120);
    timeouts.keep_alive_pings = true;
    ws_.set_option(timeouts);
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "rebarcell"); }));
    ws_.write_buffer_bytes(64 * 1024);
    req_ = std::move(req);
    ws_.async_accept(req_, beast::bind_front_handler(&WsSession::OnAccept, shared_from_this()));
  }

  void ForceClose() override {
    net::post(ws_.get_executor(), [self = shared_from_this()] {
      beast::get_lowest_layer(self->ws_).close();
    });
  }

  void Shutdown() override {
    net::post(ws_.get_executor(), [self = shared_from_this()] {
      self->CloseWith(websocket::close_code::going_away, "server shutting down");
    });
  }

 private:
  void OnAccept(beast::error_code ec) {
    if (ec) return;
    accepted_ = true;
    std::weak_ptr<WsSession> weak = shared_from_this();
    auto executor = ws_.get_executor();
    subscription_ = server_->service.hub().Subscribe([weak, executor](const api::LiveBatch& batch) {
      if (auto self = weak.lock()) {
        net::post(executor, [self, batch] { self->OnLive(batch); });
      }
    });
    if (server_->stopping) {
      CloseWith(websocket::close_code::going_away, "server shutting down");
      return;
    }
    DoRead();
    CatchUp();
  }

  void DoRead() {
    ws_.async_read(in_, beast::bind_front_handler(&WsSession::OnRead, shared_from_this()));
  }
  void OnRead(beast::error_code ec, std::size_t) {
    if (ec) {
      dead_ = true;
      return;  // closed by the peer, timeout or error: the session ends with its last handler
    }
    in_.consume(in_.size());  // client messages are ignored
    DoRead();
  }

  // Reads pages from the database after the cursor while the queue is short. Live batches are
  // ignored meanwhile: the database holds them too.
  void CatchUp() {
    catching_up_ = true;
    constexpr int kPage = 500;
    while (!closing_ && !dead_ && queue_.size() < static_cast<std::size_t>(kPage)) {
      auto events = server_->service.ReadEvents(cursor_, kPage);
      const bool full = static_cast<int>(events.size()) == kPage;
      for (auto& e : events) Accept(std::move(e));
      if (full) continue;
      // Caught up as far as the database showed. An event committed since then has raised
      // latest_seq before its live batch was posted to this strand: read once more. (An empty
      // read with latest_seq ahead is a storage error: the next live batch will see the gap.)
      if (!events.empty() && server_->service.hub().latest_seq() > cursor_) continue;
      catching_up_ = false;
      break;
    }
    Flush();
  }

  void Accept(api::LiveEvent e) {
    if (e.seq <= cursor_) return;
    cursor_ = e.seq;
    if (!grant_.topics.empty() && !grant_.topics.count(e.topic)) return;
    queue_.emplace_back(e.seq, std::make_shared<const std::string>(std::move(e.json)));
  }

  void OnLive(const api::LiveBatch& batch) {
    if (closing_ || dead_ || !accepted_) return;
    if (catching_up_) return;  // the database read will include these
    if (batch->empty() || batch->back().seq <= cursor_) return;
    if (batch->front().seq > cursor_ + 1) {
      // A gap (events published out of order or missed): read them from the database.
      catching_up_ = true;
      CatchUp();
      return;
    }
    for (const auto& e : *batch) Accept(e);
    if (queue_.size() > server_->options.ws_queue_limit) {
      server_->service.metrics().RecordSlowClientClosed();
      queue_.clear();
      CloseWith(websocket::close_code::try_again_later,
                "slow consumer: reconnect with after=" + std::to_string(last_sent_));
      return;
    }
    Flush();
  }

  void Flush() {
    if (writing_ || closing_ || dead_ || queue_.empty()) return;
    writing_ = true;
    current_ = queue_.front().second;
    current_seq_ = queue_.front().first;
    queue_.pop_front();
    ws_.text(true);
    ws_.async_write(net::buffer(*current_),
                    beast::bind_front_handler(&WsSession::OnWrite, shared_from_this()));
  }

  void OnWrite(beast::error_code ec, std::size_t) {
    writing_ = false;
    if (ec) {
      dead_ = true;
      return;
    }
    server_->service.metrics().RecordStreamEvent(1);
    last_sent_ = current_seq_;
    if (catching_up_ && queue_.empty()) {
      CatchUp();
      return;
    }
    Flush();
  }

  void CloseWith(websocket::close_code code, std::string reason) {
    // Before the handshake completed, OnAccept sees server_->stopping and closes then.
    if (closing_ || dead_ || !accepted_) return;
    closing_ = true;
    // A stuck peer cannot hold the session: the socket is closed if the close handshake does
    // not finish in 5 s.
    close_timer_.expires_after(std::chrono::seconds(5));
    close_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (!ec) beast::get_lowest_layer(self->ws_).close();
    });
    websocket::close_reason why(code);
    why.reason = reason.substr(0, 120);
    ws_.async_close(why, [self = shared_from_this()](beast::error_code) {
      self->close_timer_.cancel();
    });
  }

  websocket::stream<beast::tcp_stream> ws_;
  std::shared_ptr<Server::Impl> server_;
  api::StreamGrant grant_;
  std::int64_t cursor_ = 0;
  std::int64_t last_sent_ = 0;
  http::request<http::string_body> req_;
  beast::flat_buffer in_;
  std::deque<std::pair<std::int64_t, std::shared_ptr<const std::string>>> queue_;
  std::int64_t current_seq_ = 0;
  std::shared_ptr<const std::string> current_;
  net::steady_timer close_timer_;
  std::uint64_t subscription_ = 0;
  bool accepted_ = false;
  bool writing_ = false;
  bool closing_ = false;
  bool dead_ = false;
  bool catching_up_ = true;
};

// ------------------------------------------------------------------------------------------
// HTTP session: one request at a time (no pipelining of responses), keep-alive.
class HttpSession : public Session, public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, std::shared_ptr<Server::Impl> server)
      : stream_(std::move(socket)), server_(std::move(server)), poll_timer_(stream_.get_executor()) {
    beast::error_code ec;
    const auto ep = stream_.socket().remote_endpoint(ec);
    if (!ec) remote_ = ep.address().to_string() + ":" + std::to_string(ep.port());
  }
  ~HttpSession() override {
    if (subscription_) server_->service.hub().Unsubscribe(subscription_);
    if (!handed_over_) {
      --server_->connections;
      server_->Unregister(this);
    }
  }

  void Run() {
    net::dispatch(stream_.get_executor(),
                  beast::bind_front_handler(&HttpSession::StartRead, shared_from_this(), true));
  }

  void ForceClose() override {
    net::post(stream_.get_executor(), [self = shared_from_this()] {
      if (self->state_ == State::kLongPoll) self->FinishLongPoll(std::nullopt);
      self->stream_.close();
    });
  }

  void Shutdown() override {
    net::post(stream_.get_executor(), [self = shared_from_this()] {
      self->shutdown_ = true;
      if (self->state_ == State::kIdle) {
        beast::error_code ec;
        self->stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
        self->stream_.cancel();
      } else if (self->state_ == State::kLongPoll) {
        self->FinishLongPoll(std::nullopt);
      }
    });
  }

 private:
  enum class State { kIdle, kReading, kHandling, kLongPoll, kWriting };

  void StartRead(bool first) {
    if (shutdown_) return Close();
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(server_->options.header_limit));
    // The body limit is decided per route once the header is known (OnHeader); until then the
    // largest one applies so that the header parse itself never fails on Content-Length.
    parser_->body_limit(server_->service.options().upload_body_limit);
    if (!first && buffer_.size() == 0) {
      // Keep-alive idle: wait for the first byte of the next request.
      state_ = State::kIdle;
      stream_.expires_after(server_->options.idle_timeout);
      stream_.async_read_some(buffer_.prepare(4096),
                              beast::bind_front_handler(&HttpSession::OnIdleData, shared_from_this()));
      return;
    }
    ReadHeader();
  }

  void OnIdleData(beast::error_code ec, std::size_t n) {
    if (ec) return Close();
    buffer_.commit(n);
    ReadHeader();
  }

  void ReadHeader() {
    state_ = State::kReading;
    started_ = Clock::now();
    stream_.expires_after(server_->options.header_timeout);
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&HttpSession::OnHeader, shared_from_this()));
  }

  void OnHeader(beast::error_code ec, std::size_t) {
    if (ec == http::error::end_of_stream || ec == net::error::eof || ec == net::error::operation_aborted)
      return Close();
    if (ec == beast::error::timeout) return Close();
    if (ec == http::error::header_limit) {
      return SendError(431, "the request line and header fields exceed " +
                                std::to_string(server_->options.header_limit) + " bytes");
    }
    if (ec == http::error::body_limit) {
      return SendError(413, "the request body exceeds " +
                                std::to_string(server_->service.options().upload_body_limit) + " bytes");
    }
    if (ec) return SendError(400, "malformed HTTP request: " + ec.message());

    auto& req = parser_->get();
    if (websocket::is_upgrade(req)) return Upgrade();

    const auto policy = server_->service.BodyPolicyFor(std::string(req.method_string()),
                                                       std::string(req.target()));
    const auto length = parser_->content_length();
    if (length && *length > policy.limit) {
      return SendError(413, "the request body has " + std::to_string(*length) +
                                " bytes; this route accepts at most " + std::to_string(policy.limit));
    }
    parser_->body_limit(policy.limit);
    if (parser_->is_done()) return Handle();
    stream_.expires_after(policy.upload ? server_->options.upload_timeout : server_->options.body_timeout);
    limit_ = policy.limit;
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&HttpSession::OnBody, shared_from_this()));
  }

  void OnBody(beast::error_code ec, std::size_t) {
    if (ec == http::error::body_limit)
      return SendError(413, "the request body exceeds " + std::to_string(limit_) + " bytes");
    if (ec == beast::error::timeout) return SendError(408, "the request body did not arrive in time");
    if (ec) return Close();
    Handle();
  }

  api::Request MakeRequest() {
    auto& req = parser_->get();
    api::Request r;
    r.method = std::string(req.method_string());
    r.target = std::string(req.target());
    for (const auto& f : req) {
      auto name = std::string(f.name_string());
      auto it = r.headers.find(name);
      if (it == r.headers.end()) r.headers.emplace(std::move(name), std::string(f.value()));
      else it->second += ", " + std::string(f.value());
    }
    r.body = std::move(req.body());
    r.remote = remote_;
    return r;
  }

  void Handle() {
    state_ = State::kHandling;
    stream_.expires_never();
    keep_alive_ = parser_->get().keep_alive();
    api::Request request = MakeRequest();
    method_ = request.method;
    target_ = request.target;
    const auto path = api::DecodePath(request.target);
    if (!path) return Send(api::Service::Problem(400, "malformed percent-encoding in the path"), "unmatched");
    if (!api::Service::IsApiPath(*path)) return Send(ServeStatic(request, *path), "static");
    auto result = server_->service.Dispatch(request);
    if (result.poll && !shutdown_) return StartLongPoll(std::move(result));
    Send(std::move(result.response), result.route);
  }

  api::Response ServeStatic(const api::Request& request, const std::string& path) {
    if (request.method != "GET" && request.method != "HEAD") {
      auto r = api::Service::Problem(405, "static files answer GET and HEAD only");
      r.set("Allow", "GET, HEAD");
      return r;
    }
    const auto& root = server_->options.web_dir;
    if (root.empty()) return api::Service::Problem(404, "no dashboard is served (--web not given)");
    const auto mapped = DashboardFilePath(path);
    if (!mapped) return api::Service::Problem(404, "no such file");
    const auto file = ResolveStaticPath(root, *mapped);
    if (!file) return api::Service::Problem(404, "no such file");
    std::ifstream in(*file, std::ios::binary);
    if (!in) return api::Service::Problem(404, "no such file");
    api::Response r;
    r.body.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    r.set("Content-Type", std::string(MimeTypeFor(*file)));
    r.set("Cache-Control", "no-cache");
    r.set("X-Content-Type-Options", "nosniff");
    return r;
  }

  void StartLongPoll(api::DispatchResult result) {
    state_ = State::kLongPoll;
    poll_ = std::move(result);
    std::weak_ptr<HttpSession> weak = shared_from_this();
    auto executor = stream_.get_executor();
    auto topics = poll_.wake_topics;
    subscription_ = server_->service.hub().Subscribe([weak, executor, topics](const api::LiveBatch& batch) {
      bool wake = topics.empty();
      for (const auto& e : *batch) {
        for (const auto& t : topics) wake = wake || e.topic == t;
      }
      if (!wake) return;
      if (auto self = weak.lock()) net::post(executor, [self] { self->OnPollWake(); });
    });
    poll_timer_.expires_after(poll_.wait);
    poll_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (!ec) self->FinishLongPoll(std::nullopt);
    });
    // Something may have been committed between Dispatch and the subscription.
    OnPollWake();
  }

  void OnPollWake() {
    if (state_ != State::kLongPoll) return;
    auto r = poll_.poll();
    if (r) FinishLongPoll(std::move(r));
  }

  void FinishLongPoll(std::optional<api::Response> r) {
    if (state_ != State::kLongPoll) return;
    if (subscription_) server_->service.hub().Unsubscribe(subscription_);
    subscription_ = 0;
    poll_timer_.cancel();
    auto route = poll_.route;
    auto response = r ? std::move(*r) : std::move(poll_.response);
    poll_ = {};
    Send(std::move(response), route);
  }

  void SendError(int status, const std::string& detail) {
    keep_alive_ = false;  // the rest of the request is not read
    linger_ = true;       // ... so drain it before closing (see LingeringClose)
    if (parser_) {
      method_ = std::string(parser_->get().method_string());
      target_ = std::string(parser_->get().target());
    }
    Send(api::Service::Problem(status, detail), "rejected");
  }

  void Send(api::Response response, const std::string& route) {
    state_ = State::kWriting;
    route_ = route;
    auto res = std::make_shared<http::response<http::string_body>>();
    res->version(11);
    res->result(static_cast<unsigned>(response.status));
    res->set(http::field::server, "rebarcell");
    for (auto& [name, value] : response.headers) res->set(name, value);
    const bool head = method_ == "HEAD";
    res->body() = std::move(response.body);
    res->prepare_payload();
    if (head) {
      // HEAD: the length of what GET would send, and no body.
      const auto length = res->body().size();
      res->body().clear();
      res->content_length(length);
    }
    if (shutdown_ || server_->stopping) keep_alive_ = false;
    res->keep_alive(keep_alive_);
    status_ = response.status;
    bytes_ = res->body().size();
    response_ = res;
    stream_.expires_after(server_->options.write_timeout);
    http::async_write(stream_, *res, beast::bind_front_handler(&HttpSession::OnWrite, shared_from_this()));
  }

  void OnWrite(beast::error_code ec, std::size_t) {
    const double seconds = std::chrono::duration<double>(Clock::now() - started_).count();
    server_->service.metrics().RecordRequest(route_, status_, seconds);
    char dur[32];
    std::snprintf(dur, sizeof dur, "%.3f", seconds * 1000.0);
    server_->Log(UtcNow() + " " + remote_ + " \"" + LogSafe(method_) + " " + LogSafe(target_) + "\" " +
                 std::to_string(status_) + " " + std::to_string(bytes_) + " " + dur + "ms " + route_ +
                 (ec ? " write-error=" + ec.message() : "") + "\n");
    response_.reset();
    if (ec || !keep_alive_) return Close();
    StartRead(false);
  }

  void Upgrade() {
    auto& req = parser_->get();
    api::Request request;
    request.method = std::string(req.method_string());
    request.target = std::string(req.target());
    method_ = request.method;
    target_ = request.target;
    for (const auto& f : req) request.headers[std::string(f.name_string())] = std::string(f.value());
    request.remote = remote_;
    const auto path = api::DecodePath(request.target);
    if (!path || *path != "/api/v1/stream") {
      keep_alive_ = false;
      return Send(api::Service::Problem(404, "WebSocket upgrades are served at /api/v1/stream only"), "unmatched");
    }
    if (server_->stopping) {
      keep_alive_ = false;
      return Send(api::Service::Problem(503, "the server is shutting down"), "stream");
    }
    auto grant = server_->service.AuthorizeStream(request);
    if (auto* error = std::get_if<api::Response>(&grant)) {
      keep_alive_ = false;
      return Send(std::move(*error), "stream");
    }
    const double seconds = std::chrono::duration<double>(Clock::now() - started_).count();
    server_->service.metrics().RecordRequest("stream", 101, seconds);
    server_->Log(UtcNow() + " " + remote_ + " \"GET " + LogSafe(target_) + "\" 101 0 - stream\n");
    handed_over_ = true;
    server_->Unregister(this);
    auto ws = std::make_shared<WsSession>(std::move(stream_), server_, std::get<api::StreamGrant>(std::move(grant)));
    server_->Register(ws);
    ws->Run(parser_->release());
  }

  void Close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    if (linger_ && !ec && !shutdown_) return LingeringClose();
    stream_.close();
  }

  // After an error answered before the request was read to its end (413, 431, 400), the client
  // may still be sending. Closing now would make the kernel answer its data with a reset, which
  // can destroy the error response in the client's receive buffer before the client reads it.
  // So, like nginx's lingering close, read and discard what still arrives, for a bounded time
  // and amount, until the client closes its side.
  void LingeringClose() {
    linger_ = false;
    state_ = State::kIdle;  // a server shutdown ends the drain at once
    linger_deadline_ = Clock::now() + kLingerTime;
    DrainSome();
  }

  void DrainSome() {
    const auto now = Clock::now();
    if (now >= linger_deadline_ || drained_ > kLingerBytes) return stream_.close();
    stream_.expires_after(std::min<Clock::duration>(linger_deadline_ - now, kLingerIdle));
    stream_.async_read_some(net::buffer(drain_buffer_), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
      self->drained_ += n;
      if (ec) return self->stream_.close();
      self->DrainSome();
    });
  }

  static constexpr std::chrono::seconds kLingerTime{5};
  static constexpr std::chrono::seconds kLingerIdle{2};
  static constexpr std::size_t kLingerBytes = 64u << 20;

  beast::tcp_stream stream_;
  std::shared_ptr<Server::Impl> server_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<http::response<http::string_body>> response_;
  net::steady_timer poll_timer_;
  api::DispatchResult poll_;
  std::uint64_t subscription_ = 0;
  State state_ = State::kReading;
  std::string remote_, method_, target_, route_ = "unmatched";
  Clock::time_point started_ = Clock::now();
  std::size_t limit_ = 0;
  std::size_t bytes_ = 0;
  int status_ = 0;
  bool keep_alive_ = true;
  bool shutdown_ = false;
  bool handed_over_ = false;
  bool linger_ = false;
  Clock::time_point linger_deadline_{};
  std::size_t drained_ = 0;
  std::array<char, 16384> drain_buffer_{};
};

}  // namespace

void Server::Impl::DoAccept() {
  acceptor.async_accept(net::make_strand(ioc), [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
    self->OnAccept(ec, std::move(socket));
  });
}

void Server::Impl::OnAccept(beast::error_code ec, tcp::socket socket) {
  if (stopping) return;
  if (ec) {
    if (ec == net::error::operation_aborted) return;
    // Out of descriptors and similar: wait a little and go on accepting.
    auto timer = std::make_shared<net::steady_timer>(ioc, std::chrono::milliseconds(50));
    timer->async_wait([self = shared_from_this(), timer](beast::error_code) { self->DoAccept(); });
    return;
  }
  if (connections.load() >= options.max_connections) {
    // Over the cap: a short 503 on the fresh socket (fits the socket buffer), then close.
    static const std::string kBusy = [] {
      const std::string body =
          "{\"type\":\"urn:rebarcell:problem:busy\",\"title\":\"Service Unavailable\","
          "\"status\":503,\"detail\":\"too many open connections; retry later\"}";
      return "HTTP/1.1 503 Service Unavailable\r\nServer: rebarcell\r\n"
             "Content-Type: application/problem+json\r\nRetry-After: 1\r\n"
             "Connection: close\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
    }();
    beast::error_code ignored;
    net::write(socket, net::buffer(kBusy), ignored);
    socket.shutdown(tcp::socket::shutdown_both, ignored);
    socket.close(ignored);
    service.metrics().RecordRequest("rejected", 503, 0);
  } else {
    ++connections;
    auto session = std::make_shared<HttpSession>(std::move(socket), shared_from_this());
    Register(session);
    session->Run();
  }
  DoAccept();
}

void Server::Impl::BeginStop() {
  if (stopping.exchange(true)) return;
  net::post(ioc, [self = shared_from_this()] {
    beast::error_code ec;
    self->acceptor.close(ec);
    if (self->signals) self->signals->cancel(ec);
  });
  std::vector<std::shared_ptr<Session>> live;
  {
    std::lock_guard lock(sessions_mutex);
    for (auto& [ptr, weak] : sessions) {
      if (auto s = weak.lock()) live.push_back(std::move(s));
    }
  }
  for (auto& s : live) s->Shutdown();
  live.clear();
  // Wait (off the io threads) for the sessions to finish; after the grace period close what is
  // left. The io threads end when no work remains; ioc.stop() is the last resort.
  std::thread([self = shared_from_this()] {
    const auto deadline = Clock::now() + self->options.shutdown_grace;
    std::vector<std::shared_ptr<Session>> left;
    {
      std::unique_lock lock(self->sessions_mutex);
      if (!self->sessions_cv.wait_until(lock, deadline, [&] { return self->sessions.empty(); })) {
        for (auto& [ptr, weak] : self->sessions) {
          if (auto s = weak.lock()) left.push_back(std::move(s));
        }
      }
    }
    for (auto& s : left) s->ForceClose();
    left.clear();
    std::unique_lock lock(self->sessions_mutex);
    if (!self->sessions_cv.wait_for(lock, std::chrono::seconds(2), [&] { return self->sessions.empty(); }))
      self->ioc.stop();
  }).detach();
}

Server::Server(ServerOptions options, api::Service& service)
    : impl_(std::make_shared<Impl>(std::move(options), service)) {}

Server::~Server() {
  if (impl_->started && !impl_->done) {
    Stop();
    Wait();
  }
}

void Server::Start() {
  auto& impl = *impl_;
  beast::error_code ec;
  const auto address = net::ip::make_address(impl.options.address, ec);
  if (ec) throw std::runtime_error("bad listen address '" + impl.options.address + "': " + ec.message());
  const tcp::endpoint endpoint(address, impl.options.port);
  impl.acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl.acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) impl.acceptor.bind(endpoint, ec);
  if (!ec) impl.acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    throw std::runtime_error("cannot listen on " + impl.options.address + ":" +
                             std::to_string(impl.options.port) + ": " + ec.message());
  }
  impl.bound_port = impl.acceptor.local_endpoint().port();
  impl.service.SetGaugeSource([weak = std::weak_ptr<Impl>(impl_)] {
    std::vector<std::pair<std::string, double>> g;
    if (auto self = weak.lock()) {
      g.emplace_back("rebarcell_open_connections", static_cast<double>(self->connections.load()));
      g.emplace_back("rebarcell_open_streams", static_cast<double>(self->streams.load()));
    }
    return g;
  });
  impl.DoAccept();
  impl.started = true;
  const int n = std::max(1, impl.options.io_threads);
  for (int i = 0; i < n; ++i) {
    impl.threads.emplace_back([self = impl_] {
      for (;;) {
        try {
          self->ioc.run();
          break;
        } catch (const std::exception& e) {
          self->Log(UtcNow() + " io thread: uncaught exception: " + e.what() + "\n");
        }
      }
    });
  }
}

std::uint16_t Server::port() const { return impl_->bound_port; }

void Server::StopOnSignals() {
  auto& impl = *impl_;
  impl.signals = std::make_unique<net::signal_set>(impl.ioc, SIGINT, SIGTERM);
  impl.signals->async_wait([weak = std::weak_ptr<Impl>(impl_)](beast::error_code ec, int signal) {
    if (ec) return;
    if (auto self = weak.lock()) {
      self->Log(UtcNow() + " signal " + std::to_string(signal) + ": shutting down\n");
      self->BeginStop();
    }
  });
}

void Server::Stop() { impl_->BeginStop(); }

void Server::Wait() {
  auto& impl = *impl_;
  for (auto& t : impl.threads) {
    if (t.joinable()) t.join();
  }
  impl.threads.clear();
  impl.service.SetGaugeSource(nullptr);
  impl.done = true;
}

bool Server::stopping() const { return impl_->stopping; }
std::size_t Server::connection_count() const { return impl_->connections; }
std::size_t Server::stream_count() const { return impl_->streams; }

}  // namespace rebarcell::server
