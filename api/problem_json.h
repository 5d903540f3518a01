#pragma once
// RFC 9457 problem details ("application/problem+json") for every error the API returns.
// Validation errors list every problem found, each with a JSON pointer (or an IFC location).

#include <string>
#include <vector>

#include "api/http_message.h"

namespace rebarcell::api {

// One problem in the request: where (JSON pointer into the body, "/query/limit" for a query
// parameter, "/headers/If-Match" for a header, or an IFC location) and what is wrong.
struct FieldProblem {
  std::string pointer;
  std::string detail;
  std::string severity = "error";  // "error" | "warning"
};

// A problem response. `slug` names the problem type (the body's "type" becomes
// "urn:rebarcell:problem:<slug>"); `extra_json` is an optional JSON object whose members are
// added to the body (e.g. {"approved_by": ...}); it must be a serialized JSON object or empty.
Response ProblemResponse(int status, const std::string& slug, const std::string& title,
                         const std::string& detail, const std::vector<FieldProblem>& errors = {},
                         const std::string& extra_json = "");

inline constexpr const char* kProblemContentType = "application/problem+json";
inline constexpr const char* kJsonContentType = "application/json";

}  // namespace rebarcell::api
