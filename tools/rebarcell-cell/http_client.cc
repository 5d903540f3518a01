#include "tools/rebarcell-cell/http_client.h"

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <cctype>
#include <charconv>

namespace rebarcell::cell {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

std::optional<HttpUrl> ParseHttpUrl(std::string_view url, std::string& error) {
  constexpr std::string_view kScheme = "http://";
  if (url.substr(0, kScheme.size()) != kScheme) {
    error = "the server URL must start with http:// (got '" + std::string(url.substr(0, 64)) + "')";
    return std::nullopt;
  }
  url.remove_prefix(kScheme.size());
  HttpUrl out;
  const auto slash = url.find('/');
  std::string_view authority = url.substr(0, slash);
  if (slash != std::string_view::npos) {
    std::string_view path = url.substr(slash);
    while (!path.empty() && path.back() == '/') path.remove_suffix(1);
    out.prefix = std::string(path);
  }
  const auto colon = authority.rfind(':');
  std::string_view host = authority;
  if (colon != std::string_view::npos) {
    host = authority.substr(0, colon);
    std::string_view port = authority.substr(colon + 1);
    unsigned value = 0;
    auto [p, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
    if (ec != std::errc() || p != port.data() + port.size() || value == 0 || value > 65535) {
      error = "bad port '" + std::string(port) + "' in the server URL";
      return std::nullopt;
    }
    out.port = static_cast<std::uint16_t>(value);
  }
  if (host.empty()) {
    error = "the server URL has no host";
    return std::nullopt;
  }
  out.host = std::string(host);
  return out;
}

struct HttpClient::Impl {
  HttpUrl url;
  std::string token;
  net::io_context ioc;
  std::optional<beast::tcp_stream> stream;
  beast::flat_buffer buffer;

  http::request<http::string_body> Make(std::string_view method, const std::string& target, const std::string& body,
                                        const std::map<std::string, std::string>& headers) {
    http::request<http::string_body> req;
    req.method_string(beast::string_view(method.data(), method.size()));
    req.target(url.prefix + target);
    req.version(11);
    req.set(http::field::host, url.host + ":" + std::to_string(url.port));
    req.set(http::field::user_agent, "rebarcell-cell");
    if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
    for (const auto& [k, v] : headers) req.set(k, v);
    if (!body.empty()) {
      if (!headers.count("Content-Type")) req.set(http::field::content_type, "application/json");
      req.body() = body;
    }
    req.prepare_payload();
    return req;
  }

  // Connects if needed; returns an error text on failure.
  std::string Connect(std::chrono::milliseconds timeout) {
    if (stream) return {};
    beast::error_code ec;
    tcp::resolver resolver(ioc);
    auto results = resolver.resolve(url.host, std::to_string(url.port), ec);
    if (ec) return "cannot resolve " + url.host + ": " + ec.message();
    stream.emplace(ioc);
    stream->expires_after(timeout);
    stream->connect(results, ec);
    if (ec) {
      stream.reset();
      return "cannot connect to " + url.host + ":" + std::to_string(url.port) + ": " + ec.message();
    }
    buffer.clear();
    return {};
  }

  void Close() {
    if (!stream) return;
    beast::error_code ec;
    stream->socket().shutdown(tcp::socket::shutdown_both, ec);
    stream->close();
    stream.reset();
  }
};

HttpClient::HttpClient(HttpUrl url, std::string token) : impl_(std::make_unique<Impl>()) {
  impl_->url = std::move(url);
  impl_->token = std::move(token);
}

HttpClient::~HttpClient() { impl_->Close(); }

void HttpClient::Close() { impl_->Close(); }

HttpResponse HttpClient::Send(std::string_view method, const std::string& target, const std::string& body,
                              std::chrono::milliseconds timeout, const std::map<std::string, std::string>& headers) {
  HttpResponse out;
  if (std::string e = impl_->Connect(std::min(timeout, std::chrono::milliseconds(10000))); !e.empty()) {
    out.error = e;
    return out;
  }
  auto req = impl_->Make(method, target, body, headers);
  beast::error_code ec;
  impl_->stream->expires_after(timeout);
  http::write(*impl_->stream, req, ec);
  if (ec) {
    out.error = "cannot send " + std::string(method) + " " + target + ": " + ec.message();
    impl_->Close();
    return out;
  }
  http::response_parser<http::string_body> parser;
  parser.body_limit(512ull * 1024 * 1024);
  http::read(*impl_->stream, impl_->buffer, parser, ec);
  if (ec) {
    out.error = "no response to " + std::string(method) + " " + target + ": " + ec.message();
    impl_->Close();
    return out;
  }
  auto& res = parser.get();
  out.status = static_cast<int>(res.result_int());
  for (const auto& f : res) {
    std::string name(f.name_string());
    for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    out.headers[name] = std::string(f.value());
  }
  out.body = std::move(res.body());
  if (!res.keep_alive()) impl_->Close();
  return out;
}

bool HttpClient::SendAndDrop(std::string_view method, const std::string& target, const std::string& body) {
  // The answer is read and thrown away: to the caller it is lost, as if the connection had
  // dropped on its way back, while the server certainly has the request.
  const HttpResponse r = Send(method, target, body, std::chrono::seconds(15));
  impl_->Close();
  return r.status != 0;
}

}  // namespace rebarcell::cell
