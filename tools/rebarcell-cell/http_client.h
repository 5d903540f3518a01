#pragma once
// A small synchronous HTTP/1.1 client for the cell simulator (Boost.Beast 1.74 inside the .cc):
// one keep-alive connection to one server, a timeout per request, bearer token.

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace rebarcell::cell {

// http://HOST[:PORT][/PREFIX]: only plain http (the cell talks to the server on its network).
struct HttpUrl {
  std::string host;
  std::uint16_t port = 80;
  std::string prefix;  // path prefix without a trailing slash ("" for none)
};

// Parses `url`; on failure returns nullopt and says why in `error`.
std::optional<HttpUrl> ParseHttpUrl(std::string_view url, std::string& error);

// One response. status 0: no response (connection refused, reset, timeout, or dropped on
// purpose); `error` then says what happened.
struct HttpResponse {
  int status = 0;
  std::string error;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;
  std::string Header(const std::string& lower_name) const {
    auto it = headers.find(lower_name);
    return it == headers.end() ? std::string() : it->second;
  }
};

// Not thread-safe: one client per thread. A failed exchange closes the connection; the next
// request connects again.
class HttpClient {
 public:
  HttpClient(HttpUrl url, std::string token);
  ~HttpClient();
  HttpClient(const HttpClient&) = delete;
  HttpClient& operator=(const HttpClient&) = delete;

  // Sends `method target` (target starts with '/', the URL's prefix is put before it) with an
  // optional JSON body and extra headers, and reads the response within `timeout`.
  HttpResponse Send(std::string_view method, const std::string& target, const std::string& body,
                    std::chrono::milliseconds timeout,
                    const std::map<std::string, std::string>& headers = {});

  // Fault injection: sends the request and closes the connection, throwing the answer away (the
  // server has applied it; the caller never learns). Returns false if there was no answer.
  bool SendAndDrop(std::string_view method, const std::string& target, const std::string& body);

  // Closes the connection (if open).
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rebarcell::cell
