#pragma once
// The route table of the REST API: method + path pattern ("/api/v1/cages/{cage}") to a route
// index, with the roles allowed and the statuses each route documents. The OpenAPI document
// (api/openapi.h) is written separately and a test checks the two agree both ways.

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace rebarcell::api {

// Who may call a route. kPublic needs no token; the others are sets of roles.
enum class Role { kViewer, kEngineer, kCell };

// "viewer" | "engineer" | "cell".
std::string_view ToString(Role role);
std::optional<Role> RoleFromString(std::string_view text);

// One route. `pattern` segments in braces are parameters. `statuses` are every HTTP status the
// route can answer with (documented in the OpenAPI document). `roles` empty = public.
struct RouteSpec {
  std::string method;
  std::string pattern;
  std::string operation_id;
  std::vector<Role> roles;
  std::vector<int> statuses;
  // The request body limit class: uploads (cage models) get the large limit and timeout.
  bool upload = false;
};

// Result of matching a request path against the table.
struct RouteMatch {
  enum class Kind { kFound, kMethodNotAllowed, kNotFound };
  Kind kind = Kind::kNotFound;
  int route = -1;                             // index into routes() when kFound
  std::map<std::string, std::string> params;  // path parameters by name
  std::vector<std::string> allow;             // methods allowed on this path (405)
};

// Immutable after construction; thread-safe for concurrent Match calls.
class Router {
 public:
  explicit Router(std::vector<RouteSpec> routes);
  const std::vector<RouteSpec>& routes() const { return routes_; }
  // `path` is the decoded path without the query. HEAD matches GET routes.
  RouteMatch Match(std::string_view method, std::string_view path) const;

 private:
  std::vector<RouteSpec> routes_;
  std::vector<std::vector<std::string>> segments_;
};

// Splits "/a/b/c" into {"a","b","c"}; empty segments (from "//" or a trailing '/') are kept as "".
std::vector<std::string> SplitPath(std::string_view path);

}  // namespace rebarcell::api
