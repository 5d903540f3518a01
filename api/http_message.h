#pragma once
// Transport-independent HTTP request and response values. api/ maps a Request to a Response
// without sockets; server/ moves them over Beast. Header names are compared case-insensitively.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace rebarcell::api {

// Case-insensitive ordering of header names (RFC 9110 §5.1).
struct HeaderNameLess {
  bool operator()(std::string_view a, std::string_view b) const;
  using is_transparent = void;
};

// Header fields. A name may appear once here (repeated fields are joined with ", ").
using Headers = std::map<std::string, std::string, HeaderNameLess>;

// One HTTP request as received. `target` is the request-target in origin form
// ("/api/v1/cages?limit=10"). Value type; thread-compatible.
struct Request {
  std::string method;  // "GET", "POST", ...
  std::string target;
  Headers headers;
  std::string body;
  std::string remote;  // peer address for logs, "" when unknown

  // The header's value, or nullopt.
  std::optional<std::string_view> header(std::string_view name) const;
};

// One HTTP response. Value type; thread-compatible.
struct Response {
  int status = 200;
  Headers headers;  // Content-Type among them
  std::string body;

  void set(std::string name, std::string value) { headers[std::move(name)] = std::move(value); }
};

// The path of `target` (before '?'), percent-decoded; nullopt when the encoding is malformed.
std::optional<std::string> DecodePath(std::string_view target);

// Query parameters of `target` in order of appearance, percent-decoded ('+' is a space).
// Malformed escapes are kept literally.
std::vector<std::pair<std::string, std::string>> ParseQuery(std::string_view target);

// Percent-decodes `text`; nullopt on a malformed escape. When `plus_is_space`, '+' becomes ' '.
std::optional<std::string> PercentDecode(std::string_view text, bool plus_is_space);

// The standard reason phrase for `status` ("Not Found"); "Unknown" for unknown codes.
std::string_view ReasonPhrase(int status);

}  // namespace rebarcell::api
