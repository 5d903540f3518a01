#include "api/problem_json.h"

#include <nlohmann/json.hpp>

namespace rebarcell::api {

Response ProblemResponse(int status, const std::string& slug, const std::string& title,
                         const std::string& detail, const std::vector<FieldProblem>& errors,
                         const std::string& extra_json) {
  nlohmann::json body = nlohmann::json::object();
  if (!extra_json.empty()) {
    auto extra = nlohmann::json::parse(extra_json, nullptr, false);
    if (extra.is_object()) body = std::move(extra);
  }
  body["type"] = "urn:rebarcell:problem:" + slug;
  body["title"] = title;
  body["status"] = status;
  body["detail"] = detail;
  if (!errors.empty()) {
    auto list = nlohmann::json::array();
    for (const auto& e : errors) {
      list.push_back({{"pointer", e.pointer}, {"detail", e.detail}, {"severity", e.severity}});
    }
    body["errors"] = std::move(list);
  }
  Response r;
  r.status = status;
  r.set("Content-Type", kProblemContentType);
  r.body = body.dump();
  return r;
}

}  // namespace rebarcell::api
