#pragma once
// The network front of rebarcell: one port for HTTP/1.1 (the REST API through api::Service),
// the WebSocket event stream and the dashboard's static files. Beast/Asio stay in server/*.cc.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "api/service.h"

namespace rebarcell::server {

struct ServerOptions {
  std::string address = "127.0.0.1";
  std::uint16_t port = 0;  // 0: any free port (see Server::port())
  int io_threads = 2;
  std::filesystem::path web_dir;  // static files; empty: none served
  std::size_t max_connections = 1024;
  std::chrono::seconds header_timeout{10};
  std::chrono::seconds body_timeout{30};
  std::chrono::seconds upload_timeout{60};
  std::chrono::seconds idle_timeout{60};      // keep-alive: between requests
  std::chrono::seconds write_timeout{30};
  std::chrono::seconds shutdown_grace{10};    // max wait for open responses at shutdown
  std::size_t header_limit = 16 * 1024;       // bytes of request line + fields
  std::size_t ws_queue_limit = 4096;          // messages queued per WebSocket client
  // One line per request; nullptr: no access log. Not owned.
  std::FILE* access_log = stderr;
};

// Thread-safe: Start/Stop/Wait may be called from any thread. The service must outlive it.
class Server {
 public:
  Server(ServerOptions options, api::Service& service);
  ~Server();  // stops (gracefully) if still running
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds and listens (throws std::runtime_error naming the address on failure) and starts
  // the io threads.
  void Start();
  // The bound port (after Start).
  std::uint16_t port() const;
  // Stops on SIGINT or SIGTERM (call before Start or after; the first signal begins Stop).
  void StopOnSignals();
  // Graceful stop: no new connections; idle keep-alive connections are closed; responses in
  // progress are finished (long-polls answered at once); WebSockets are closed with 1001.
  // Returns immediately; Wait() blocks until done.
  void Stop();
  // Blocks until the server stopped and its io threads ended.
  void Wait();
  // True once Stop began (by a call or a signal).
  bool stopping() const;
  // Open connections (HTTP + WebSocket) and open WebSocket streams.
  std::size_t connection_count() const;
  std::size_t stream_count() const;

  // Implementation (Beast types), defined in server/server.cc.
  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace rebarcell::server
