#include "api/router.h"

#include <gtest/gtest.h>

#include "api/http_message.h"

namespace rebarcell::api {
namespace {

Router MakeRouter() {
  return Router({{"GET", "/api/v1/cages", "list", {}, {200}, false},
                 {"POST", "/api/v1/cages", "create", {}, {201}, true},
                 {"GET", "/api/v1/cages/{cage}", "get", {}, {200}, false},
                 {"DELETE", "/api/v1/cages/{cage}", "delete", {}, {204}, false},
                 {"GET", "/api/v1/cages/{cage}/twin", "twin", {}, {200}, false}});
}

TEST(RouterTest, MatchesLiteralAndParameterSegments) {
  const auto router = MakeRouter();
  auto m = router.Match("GET", "/api/v1/cages/42/twin");
  ASSERT_EQ(m.kind, RouteMatch::Kind::kFound);
  EXPECT_EQ(router.routes()[m.route].operation_id, "twin");
  EXPECT_EQ(m.params.at("cage"), "42");
  m = router.Match("POST", "/api/v1/cages");
  ASSERT_EQ(m.kind, RouteMatch::Kind::kFound);
  EXPECT_EQ(router.routes()[m.route].operation_id, "create");
}

TEST(RouterTest, WrongMethodListsTheAllowedOnes) {
  const auto router = MakeRouter();
  auto m = router.Match("PUT", "/api/v1/cages/7");
  ASSERT_EQ(m.kind, RouteMatch::Kind::kMethodNotAllowed);
  EXPECT_EQ(m.allow, (std::vector<std::string>{"GET", "DELETE"}));
}

TEST(RouterTest, UnknownPathsAndEmptyParametersDoNotMatch) {
  const auto router = MakeRouter();
  EXPECT_EQ(router.Match("GET", "/api/v1/nope").kind, RouteMatch::Kind::kNotFound);
  EXPECT_EQ(router.Match("GET", "/api/v1/cages//twin").kind, RouteMatch::Kind::kNotFound);
  EXPECT_EQ(router.Match("GET", "/api/v1/cages/1/twin/extra").kind, RouteMatch::Kind::kNotFound);
}

TEST(RouterTest, HeadIsServedByGetRoutes) {
  const auto router = MakeRouter();
  auto m = router.Match("HEAD", "/api/v1/cages");
  ASSERT_EQ(m.kind, RouteMatch::Kind::kFound);
  EXPECT_EQ(router.routes()[m.route].operation_id, "list");
}

TEST(HttpMessageTest, DecodesPathsAndQueries) {
  EXPECT_EQ(DecodePath("/a%20b/c?x=1").value(), "/a b/c");
  EXPECT_FALSE(DecodePath("/bad%2").has_value());
  EXPECT_FALSE(DecodePath("/bad%zz").has_value());
  const auto q = ParseQuery("/p?after=12&topics=job%2Ctwin&name=a+b&flag");
  ASSERT_EQ(q.size(), 4u);
  EXPECT_EQ(q[0], (std::pair<std::string, std::string>{"after", "12"}));
  EXPECT_EQ(q[1].second, "job,twin");
  EXPECT_EQ(q[2].second, "a b");
  EXPECT_EQ(q[3].first, "flag");
}

TEST(HttpMessageTest, HeaderNamesAreCaseInsensitive) {
  Request r;
  r.headers["content-type"] = "application/json";
  EXPECT_EQ(r.header("Content-Type").value(), "application/json");
  EXPECT_FALSE(r.header("Content-Length").has_value());
}

}  // namespace
}  // namespace rebarcell::api
