#include "api/router.h"

#include <algorithm>

namespace rebarcell::api {

std::string_view ToString(Role role) {
  switch (role) {
    case Role::kViewer: return "viewer";
    case Role::kEngineer: return "engineer";
    case Role::kCell: return "cell";
  }
  return "viewer";
}

std::optional<Role> RoleFromString(std::string_view text) {
  if (text == "viewer") return Role::kViewer;
  if (text == "engineer") return Role::kEngineer;
  if (text == "cell") return Role::kCell;
  return std::nullopt;
}

std::vector<std::string> SplitPath(std::string_view path) {
  std::vector<std::string> out;
  if (!path.empty() && path.front() == '/') path.remove_prefix(1);
  while (true) {
    const auto slash = path.find('/');
    out.emplace_back(path.substr(0, slash));
    if (slash == std::string_view::npos) break;
    path.remove_prefix(slash + 1);
  }
  return out;
}

Router::Router(std::vector<RouteSpec> routes) : routes_(std::move(routes)) {
  for (const auto& r : routes_) segments_.push_back(SplitPath(r.pattern));
}

RouteMatch Router::Match(std::string_view method, std::string_view path) const {
  const auto parts = SplitPath(path);
  RouteMatch result;
  const std::string_view effective = method == "HEAD" ? std::string_view("GET") : method;
  for (std::size_t i = 0; i < routes_.size(); ++i) {
    const auto& pattern = segments_[i];
    if (pattern.size() != parts.size()) continue;
    std::map<std::string, std::string> params;
    bool ok = true;
    for (std::size_t k = 0; k < parts.size() && ok; ++k) {
      const auto& seg = pattern[k];
      if (seg.size() > 2 && seg.front() == '{' && seg.back() == '}') {
        if (parts[k].empty()) ok = false;
        else params[seg.substr(1, seg.size() - 2)] = parts[k];
      } else if (seg != parts[k]) {
        ok = false;
      }
    }
    if (!ok) continue;
    if (routes_[i].method == effective) {
      result.kind = RouteMatch::Kind::kFound;
      result.route = static_cast<int>(i);
      result.params = std::move(params);
      result.allow.clear();
      return result;
    }
    result.kind = RouteMatch::Kind::kMethodNotAllowed;
    if (std::find(result.allow.begin(), result.allow.end(), routes_[i].method) == result.allow.end())
      result.allow.push_back(routes_[i].method);
  }
  return result;
}

}  // namespace rebarcell::api
