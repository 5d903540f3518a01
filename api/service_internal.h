#pragma once
// Shared helpers of the api/service*.cc files (not API). nlohmann-json is allowed here: this
// header is included only by api/*.cc.

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/http_message.h"
#include "api/problem_json.h"
#include "api/service.h"
#include "storage/result.h"

namespace rebarcell::api {

using json = nlohmann::json;

struct Service::Context {
  const Request& request;
  std::map<std::string, std::string> params;
  std::vector<std::pair<std::string, std::string>> query;
  Principal principal;
  DispatchResult* out = nullptr;

  // The first value of query parameter `name`.
  std::optional<std::string> Query(const std::string& name) const {
    for (const auto& [k, v] : query) {
      if (k == name) return v;
    }
    return std::nullopt;
  }
};

namespace internal {

// A JSON 200 (or `status`) response.
Response JsonResponse(int status, const json& body);
Response JsonResponse(int status, std::string body);

// Maps a storage error to a problem response (404, 409, 412, 422, 503, 500).
Response StoreProblem(const storage::Error& error);

// Parses a positive integer id from a path parameter; adds a problem at `pointer` otherwise.
std::optional<std::int64_t> ParseId(const std::string& text, const std::string& pointer,
                                    std::vector<FieldProblem>& problems);

// A 400 response listing `problems`.
Response ValidationProblem(const std::vector<FieldProblem>& problems,
                           const std::string& detail = "the request has invalid parameters");

// An execution as GET /api/v1/executions/{id} and the twin show it (api/service_cell.cc).
json ExecutionJson(const storage::Execution& e);

// A stored text column as JSON when it parses, else as a JSON string.
inline json ParsedOrString(const std::string& text) {
  if (!text.empty() && json::accept(text)) return json::parse(text);
  return text;
}

}  // namespace internal
}  // namespace rebarcell::api
