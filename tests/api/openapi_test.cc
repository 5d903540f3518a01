// The OpenAPI document and the router describe the same routes and statuses, both ways.
#include "api/openapi.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <set>

#include <nlohmann/json.hpp>

#include "api/service.h"

namespace rebarcell::api {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

TEST(OpenApiTest, IsOpenApi31) {
  const auto doc = nlohmann::json::parse(OpenApiDocument());
  EXPECT_EQ(doc["openapi"], "3.1.0");
  EXPECT_TRUE(doc["components"]["schemas"].contains("Problem"));
}

TEST(OpenApiTest, EveryRouteIsDescribedWithEveryStatus) {
  const auto doc = nlohmann::json::parse(OpenApiDocument());
  for (const auto& route : Service::Routes()) {
    SCOPED_TRACE(route.method + " " + route.pattern);
    ASSERT_TRUE(doc["paths"].contains(route.pattern));
    const auto& path = doc["paths"][route.pattern];
    ASSERT_TRUE(path.contains(Lower(route.method)));
    const auto& op = path[Lower(route.method)];
    EXPECT_EQ(op["operationId"], route.operation_id);
    std::set<int> documented;
    for (auto it = op["responses"].begin(); it != op["responses"].end(); ++it) documented.insert(std::stoi(it.key()));
    const std::set<int> declared(route.statuses.begin(), route.statuses.end());
    EXPECT_EQ(documented, declared) << "responses of " << route.operation_id;
    std::set<std::string> roles;
    for (auto r : route.roles) roles.insert(std::string(ToString(r)));
    std::set<std::string> doc_roles;
    if (op.contains("x-roles")) {
      for (const auto& r : op["x-roles"]) doc_roles.insert(r.get<std::string>());
    }
    EXPECT_EQ(doc_roles, roles) << "roles of " << route.operation_id;
  }
}

TEST(OpenApiTest, EveryDescribedOperationIsARoute) {
  const auto doc = nlohmann::json::parse(OpenApiDocument());
  const auto routes = Service::Routes();
  int operations = 0;
  for (auto p = doc["paths"].begin(); p != doc["paths"].end(); ++p) {
    for (auto m = p.value().begin(); m != p.value().end(); ++m) {
      ++operations;
      const bool found = std::any_of(routes.begin(), routes.end(), [&](const RouteSpec& r) {
        return r.pattern == p.key() && Lower(r.method) == m.key();
      });
      EXPECT_TRUE(found) << m.key() << " " << p.key() << " is documented but not routed";
    }
  }
  EXPECT_EQ(operations, static_cast<int>(routes.size()));
}

TEST(OpenApiTest, ErrorResponsesAreProblemJson) {
  const auto doc = nlohmann::json::parse(OpenApiDocument());
  for (auto p = doc["paths"].begin(); p != doc["paths"].end(); ++p) {
    for (auto m = p.value().begin(); m != p.value().end(); ++m) {
      for (auto r = m.value()["responses"].begin(); r != m.value()["responses"].end(); ++r) {
        if (std::stoi(r.key()) < 400) continue;
        EXPECT_TRUE(r.value()["content"].contains("application/problem+json")) << p.key() << " " << r.key();
      }
    }
  }
}

}  // namespace
}  // namespace rebarcell::api
