// Dispatch, authentication, the route table and the operational routes (/healthz, /metrics,
// /api/v1/openapi.json). Resource handlers: api/service_cages.cc, api/service_plans.cc,
// api/service_cell.cc.
#include "api/service.h"

#include <algorithm>
#include <charconv>
#include <exception>
#include <unordered_map>

#include "api/json_codec.h"
#include "api/openapi.h"
#include "api/service_internal.h"

namespace rebarcell::api {

namespace internal {

Response JsonResponse(int status, const json& body) {
  return JsonResponse(status, body.dump(-1, ' ', false, json::error_handler_t::replace));
}

Response JsonResponse(int status, std::string body) {
  Response r;
  r.status = status;
  r.set("Content-Type", kJsonContentType);
  r.body = std::move(body);
  return r;
}

Response StoreProblem(const storage::Error& error) {
  using storage::ErrorCode;
  switch (error.code) {
    case ErrorCode::kNotFound: return ProblemResponse(404, "not-found", "Not Found", error.message);
    case ErrorCode::kConflict:
    case ErrorCode::kInvalidState:
    case ErrorCode::kInUse:
    case ErrorCode::kLeaseLost:
      return ProblemResponse(409, "conflict", "Conflict", error.message);
    case ErrorCode::kStale:
      return ProblemResponse(412, "stale", "Precondition Failed", error.message);
    case ErrorCode::kInvalidArgument:
      return ProblemResponse(422, "invalid", "Unprocessable Content", error.message);
    case ErrorCode::kBusy:
    case ErrorCode::kIoError: {
      auto r = ProblemResponse(503, "storage-unavailable", "Service Unavailable",
                               "the database is not available right now: " + error.message);
      r.set("Retry-After", "1");
      return r;
    }
    default:
      return ProblemResponse(500, "internal", "Internal Server Error",
                             std::string("storage error (") + storage::ToString(error.code) +
                                 "): " + error.message);
  }
}

std::optional<std::int64_t> ParseId(const std::string& text, const std::string& pointer,
                                    std::vector<FieldProblem>& problems) {
  std::int64_t v = 0;
  const auto* end = text.data() + text.size();
  auto [p, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc() || p != end || v <= 0) {
    problems.push_back({pointer, "expected a positive integer id, got '" + text.substr(0, 64) + "'"});
    return std::nullopt;
  }
  return v;
}

Response ValidationProblem(const std::vector<FieldProblem>& problems, const std::string& detail) {
  return ProblemResponse(400, "validation", "Bad Request", detail, problems);
}

}  // namespace internal

using namespace internal;

namespace {
constexpr std::initializer_list<Role> kReaders = {Role::kViewer, Role::kEngineer};
constexpr std::initializer_list<Role> kEngineers = {Role::kEngineer};
constexpr std::initializer_list<Role> kCells = {Role::kCell};

Role FromStorage(storage::Role r) {
  switch (r) {
    case storage::Role::kViewer: return Role::kViewer;
    case storage::Role::kEngineer: return Role::kEngineer;
    case storage::Role::kCell: return Role::kCell;
  }
  return Role::kViewer;
}
}  // namespace

std::vector<RouteSpec> Service::Routes() {
  // Statuses every authenticated route can answer besides its own.
  auto with_auth = [](std::vector<int> s) {
    for (int extra : {401, 403, 500, 503}) s.push_back(extra);
    std::sort(s.begin(), s.end());
    s.erase(std::unique(s.begin(), s.end()), s.end());
    return s;
  };
  std::vector<RouteSpec> r = {
      {"GET", "/healthz", "getHealth", {}, {200, 503}, false},
      {"GET", "/metrics", "getMetrics", {}, {200}, false},
      {"GET", "/api/v1/openapi.json", "getOpenApi", {}, {200}, false},
      {"GET", "/api/v1/session", "getSession", {Role::kViewer, Role::kEngineer, Role::kCell}, with_auth({200}), false},
      {"GET", "/api/v1/cells/{cell}", "getCell", kReaders, with_auth({200, 404}), false},
      {"POST", "/api/v1/cages", "createCage", kEngineers, with_auth({201, 400, 413, 415, 422, 501}), true},
      {"GET", "/api/v1/cages", "listCages", kReaders, with_auth({200, 400}), false},
      {"GET", "/api/v1/cages/{cage}", "getCage", kReaders, with_auth({200, 400, 404}), false},
      {"DELETE", "/api/v1/cages/{cage}", "deleteCage", kEngineers, with_auth({204, 400, 404, 409}), false},
      {"GET", "/api/v1/cages/{cage}/geometry", "getCageGeometry", kReaders, with_auth({200, 400, 404, 422}), false},
      {"GET", "/api/v1/cages/{cage}/twin", "getTwin", kReaders, with_auth({200, 304, 400, 404}), false},
      {"GET", "/api/v1/cages/{cage}/plans", "listPlans", kReaders, with_auth({200, 400, 404}), false},
      {"POST", "/api/v1/cages/{cage}/plans", "startPlanning", kEngineers, with_auth({202, 400, 404, 409, 422}), false},
      {"GET", "/api/v1/jobs/{job}", "getJob", kReaders, with_auth({200, 400, 404}), false},
      {"DELETE", "/api/v1/jobs/{job}", "cancelJob", kEngineers, with_auth({200, 400, 404, 409}), false},
      {"GET", "/api/v1/plans/{plan}", "getPlan", kReaders, with_auth({200, 304, 400, 404}), false},
      {"GET", "/api/v1/plans/{plan}/program", "getProgram", {Role::kViewer, Role::kEngineer, Role::kCell}, with_auth({200, 400, 404, 409}), false},
      {"POST", "/api/v1/plans/{plan}/approve", "approvePlan", kEngineers, with_auth({200, 400, 404, 409, 412, 422, 428}), false},
      {"GET", "/api/v1/cells/{cell}/next-program", "getNextProgram", kCells, with_auth({200, 204, 400, 404}), false},
      {"POST", "/api/v1/executions", "startExecution", kCells, with_auth({201, 400, 404, 409, 422}), false},
      {"GET", "/api/v1/executions/{execution}", "getExecution", {Role::kViewer, Role::kEngineer, Role::kCell}, with_auth({200, 400, 404}), false},
      {"POST", "/api/v1/executions/{execution}/events", "postExecutionEvents", kCells, with_auth({200, 400, 404, 409, 422}), false},
      {"POST", "/api/v1/executions/{execution}/replan", "replanExecution", kEngineers, with_auth({202, 400, 404, 409, 422}), false},
      {"GET", "/api/v1/stream", "openStream", kReaders, with_auth({101, 400, 426}), false},
  };
  return r;
}

Service::Service(storage::Store& store, ServiceOptions options)
    : store_(store), options_(std::move(options)), router_(Routes()) {
  const std::unordered_map<std::string, Handler> by_id = {
      {"getHealth", &Service::Healthz},
      {"getMetrics", &Service::MetricsText},
      {"getOpenApi", &Service::OpenApi},
      {"getSession", &Service::GetSession},
      {"getCell", &Service::GetCell},
      {"createCage", &Service::CreateCage},
      {"listCages", &Service::ListCages},
      {"getCage", &Service::GetCage},
      {"deleteCage", &Service::DeleteCage},
      {"getCageGeometry", &Service::GetCageGeometry},
      {"getTwin", &Service::GetTwin},
      {"listPlans", &Service::ListPlans},
      {"startPlanning", &Service::StartPlanning},
      {"getJob", &Service::GetJob},
      {"cancelJob", &Service::CancelJob},
      {"getPlan", &Service::GetPlan},
      {"getProgram", &Service::GetProgram},
      {"approvePlan", &Service::ApprovePlan},
      {"getNextProgram", &Service::NextProgram},
      {"startExecution", &Service::StartExecution},
      {"getExecution", &Service::GetExecution},
      {"postExecutionEvents", &Service::PostExecutionEvents},
      {"replanExecution", &Service::ReplanExecution},
      {"openStream", &Service::StreamWithoutUpgrade},
  };
  for (const auto& spec : router_.routes()) {
    auto it = by_id.find(spec.operation_id);
    if (it == by_id.end()) throw std::logic_error("no handler for route " + spec.operation_id);
    handlers_.push_back(it->second);
  }
  // Live events: the store calls this after each commit, in seq order.
  store_.SetEventListener([this](const std::vector<storage::Event>& events) {
    std::vector<LiveEvent> live;
    live.reserve(events.size());
    for (const auto& e : events) live.push_back({e.seq.value(), e.topic, EncodeEvent(e)});
    hub_.Publish(std::move(live));
  });
  if (auto last = store_.LastEventSeq()) hub_.NoteSeq(last->value());
}

Service::~Service() { store_.SetEventListener(nullptr); }

void Service::SetGaugeSource(std::function<std::vector<std::pair<std::string, double>>()> source) {
  std::lock_guard lock(gauges_mutex_);
  gauges_ = std::move(source);
}

bool Service::IsApiPath(std::string_view path) {
  return path == "/healthz" || path == "/metrics" || path == "/api" || path.rfind("/api/", 0) == 0;
}

BodyPolicy Service::BodyPolicyFor(std::string_view method, std::string_view target) const {
  const auto q = target.find('?');
  const auto path = target.substr(0, q);
  if (method == "POST" && (path == "/api/v1/cages" || path == "/api/v1/cages/"))
    return {options_.upload_body_limit, true};
  return {options_.default_body_limit, false};
}

Response Service::Problem(int status, const std::string& detail) {
  static const std::map<int, std::string> kSlugs = {
      {400, "bad-request"}, {404, "not-found"}, {405, "method-not-allowed"},
      {408, "timeout"},     {413, "too-large"}, {431, "header-too-large"},
      {426, "upgrade-required"}, {500, "internal"}, {503, "unavailable"}};
  auto it = kSlugs.find(status);
  auto r = ProblemResponse(status, it == kSlugs.end() ? "error" : it->second,
                           std::string(ReasonPhrase(status)), detail);
  if (status == 503) r.set("Retry-After", "1");
  return r;
}

namespace {
Response Unauthorized(const std::string& detail) {
  auto r = ProblemResponse(401, "unauthorized", "Unauthorized", detail);
  r.set("WWW-Authenticate", "Bearer realm=\"rebarcell\"");
  return r;
}
}  // namespace

std::variant<Principal, Response> Service::Authenticate(const Request& request,
                                                         std::optional<std::string_view> query_token) {
  std::optional<std::string> token;
  if (auto h = request.header("Authorization")) {
    std::string_view v = *h;
    constexpr std::string_view kBearer = "Bearer ";
    if (v.size() > kBearer.size() &&
        std::equal(kBearer.begin(), kBearer.end(), v.begin(),
                   [](char a, char b) { return std::tolower(a) == std::tolower(b); })) {
      token = std::string(v.substr(kBearer.size()));
    } else {
      return Unauthorized("the Authorization header must be 'Bearer <token>'");
    }
  } else if (query_token) {
    token = std::string(*query_token);
  }
  if (!token) {
    if (options_.dev_open) {
      Principal p;
      p.role = Role::kEngineer;
      p.name = "dev-open";
      p.dev_open = true;
      return p;
    }
    return Unauthorized("this route needs a bearer token (Authorization: Bearer <token>)");
  }
  // A short cache of verified tokens keeps the hot read paths off the database; a revoked token
  // stops working within kTokenCacheTtl.
  constexpr auto kTokenCacheTtl = std::chrono::seconds(10);
  const auto now = std::chrono::steady_clock::now();
  {
    std::lock_guard lock(token_mutex_);
    auto it = token_cache_.find(*token);
    if (it != token_cache_.end() && it->second.expires > now) return it->second.principal;
  }
  auto info = store_.VerifyToken(*token);
  if (!info) {
    if (info.error().code == storage::ErrorCode::kNotFound) return Unauthorized("unknown or revoked token");
    return StoreProblem(info.error());
  }
  Principal p;
  p.role = FromStorage(info->role);
  p.cell = info->cell;
  p.name = "token/" + std::to_string(info->id.value()) + (info->label.empty() ? "" : " (" + info->label + ")");
  {
    std::lock_guard lock(token_mutex_);
    if (token_cache_.size() > 10000) token_cache_.clear();
    token_cache_[*token] = {p, now + kTokenCacheTtl};
  }
  return p;
}

namespace {
bool Allowed(const Principal& p, const RouteSpec& spec) {
  if (spec.roles.empty() || p.dev_open) return true;
  return std::find(spec.roles.begin(), spec.roles.end(), p.role) != spec.roles.end();
}

std::string RolesText(const RouteSpec& spec) {
  std::string s;
  for (auto r : spec.roles) s += (s.empty() ? "" : " or ") + std::string(ToString(r));
  return s;
}
}  // namespace

DispatchResult Service::Dispatch(const Request& request) {
  DispatchResult out;
  out.route = "unmatched";
  try {
    const auto path = DecodePath(request.target);
    if (!path) {
      out.response = Problem(400, "malformed percent-encoding in the request path");
      return out;
    }
    auto match = router_.Match(request.method, *path);
    if (match.kind == RouteMatch::Kind::kNotFound) {
      out.response = Problem(404, "no route for " + path->substr(0, 200));
      return out;
    }
    if (match.kind == RouteMatch::Kind::kMethodNotAllowed) {
      std::string allow;
      for (const auto& m : match.allow) allow += (allow.empty() ? "" : ", ") + m;
      out.response = Problem(405, request.method + " is not allowed here; allowed: " + allow);
      out.response.set("Allow", allow);
      return out;
    }
    const auto& spec = router_.routes()[static_cast<std::size_t>(match.route)];
    out.route = spec.operation_id;
    Context c{request, std::move(match.params), ParseQuery(request.target), {}, &out};
    if (!spec.roles.empty()) {
      auto auth = Authenticate(request, std::nullopt);
      if (auto* r = std::get_if<Response>(&auth)) {
        out.response = std::move(*r);
        return out;
      }
      c.principal = std::get<Principal>(std::move(auth));
      if (!Allowed(c.principal, spec)) {
        out.response = ProblemResponse(403, "forbidden", "Forbidden",
                                       "this route needs the " + RolesText(spec) + " role; the token has " +
                                           std::string(ToString(c.principal.role)));
        return out;
      }
    }
    out.response = (this->*handlers_[static_cast<std::size_t>(match.route)])(c);
  } catch (const std::exception& e) {
    out.poll = nullptr;
    out.response = ProblemResponse(500, "internal", "Internal Server Error",
                                   std::string("unexpected error: ") + e.what());
  }
  return out;
}

std::variant<StreamGrant, Response> Service::AuthorizeStream(const Request& request) {
  const auto query = ParseQuery(request.target);
  std::optional<std::string> query_token, after, topics;
  for (const auto& [k, v] : query) {
    if (k == "access_token") query_token = v;
    if (k == "after") after = v;
    if (k == "topics") topics = v;
  }
  auto auth = Authenticate(request, query_token ? std::optional<std::string_view>(*query_token) : std::nullopt);
  if (auto* r = std::get_if<Response>(&auth)) return std::move(*r);
  StreamGrant grant;
  grant.principal = std::get<Principal>(std::move(auth));
  const auto& spec = router_.routes()[static_cast<std::size_t>(router_.Match("GET", "/api/v1/stream").route)];
  if (!Allowed(grant.principal, spec)) {
    return ProblemResponse(403, "forbidden", "Forbidden",
                           "the stream needs the viewer or engineer role; the token has " +
                               std::string(ToString(grant.principal.role)));
  }
  // Origin: browsers send it; the page must come from this server (same host) or an allowed
  // origin. Non-browser clients send none.
  if (auto origin = request.header("Origin")) {
    const std::string o(*origin);
    bool ok = std::find(options_.allowed_origins.begin(), options_.allowed_origins.end(), o) !=
              options_.allowed_origins.end();
    if (!ok) {
      if (auto host = request.header("Host")) {
        ok = o == "http://" + std::string(*host) || o == "https://" + std::string(*host);
      }
    }
    if (!ok) {
      return ProblemResponse(403, "origin", "Forbidden",
                             "WebSocket connections from origin '" + o.substr(0, 200) +
                                 "' are not allowed (same host or --allow-origin only)");
    }
  }
  std::vector<FieldProblem> problems;
  if (after) {
    std::int64_t v = -1;
    auto [p, ec] = std::from_chars(after->data(), after->data() + after->size(), v);
    if (ec != std::errc() || p != after->data() + after->size() || v < 0) {
      problems.push_back({"/query/after", "expected a sequence number >= 0, got '" + after->substr(0, 64) + "'"});
    } else {
      grant.after_seq = v;
    }
  } else {
    grant.after_seq = hub_.latest_seq();  // live only
  }
  static const std::set<std::string> kTopics = {"cage", "job", "plan", "execution", "twin"};
  if (topics) {
    std::string_view rest = *topics;
    while (!rest.empty()) {
      const auto comma = rest.find(',');
      const std::string t(rest.substr(0, comma));
      rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
      if (t.empty()) continue;
      if (!kTopics.count(t)) {
        problems.push_back({"/query/topics", "unknown topic '" + t.substr(0, 64) +
                                                 "'; topics are cage, job, plan, execution, twin"});
      } else {
        grant.topics.insert(t);
      }
    }
  }
  if (!problems.empty()) return ValidationProblem(problems);
  return grant;
}

std::vector<LiveEvent> Service::ReadEvents(std::int64_t after, int limit) {
  std::vector<LiveEvent> out;
  auto events = store_.ReadEventsAfter(storage::EventSeq(after), {}, limit);
  if (!events) return out;
  out.reserve(events->size());
  for (const auto& e : *events) out.push_back({e.seq.value(), e.topic, EncodeEvent(e)});
  return out;
}

Response Service::Healthz(Context&) {
  auto version = store_.SchemaVersion();
  if (!version) {
    auto r = ProblemResponse(503, "unhealthy", "Service Unavailable",
                             "the database does not answer: " + version.error().message);
    r.set("Retry-After", "1");
    return r;
  }
  return JsonResponse(200, json{{"status", "ok"},
                                {"version", options_.version},
                                {"schema_version", *version},
                                {"last_event_seq", hub_.latest_seq()},
                                // The dashboard asks here (no token needed) whether to offer
                                // the sign-in dialog or to work without a token.
                                {"dev_open", options_.dev_open}});
}

Response Service::MetricsText(Context&) {
  std::vector<std::pair<std::string, double>> gauges;
  if (auto counts = store_.CountJobsByState()) {
    gauges.emplace_back("rebarcell_jobs{state=\"queued\"}", static_cast<double>(counts->queued));
    gauges.emplace_back("rebarcell_jobs{state=\"running\"}", static_cast<double>(counts->running));
    gauges.emplace_back("rebarcell_jobs{state=\"succeeded\"}", static_cast<double>(counts->succeeded));
    gauges.emplace_back("rebarcell_jobs{state=\"failed\"}", static_cast<double>(counts->failed));
    gauges.emplace_back("rebarcell_jobs{state=\"cancelled\"}", static_cast<double>(counts->cancelled));
  }
  gauges.emplace_back("rebarcell_last_event_seq", static_cast<double>(hub_.latest_seq()));
  {
    std::lock_guard lock(gauges_mutex_);
    if (gauges_) {
      for (auto& g : gauges_()) gauges.push_back(std::move(g));
    }
  }
  Response r;
  r.set("Content-Type", "text/plain; version=0.0.4; charset=utf-8");
  r.body = metrics_.Render(gauges);
  return r;
}

Response Service::OpenApi(Context&) {
  static const std::string kDocument = OpenApiDocument();
  Response r;
  r.set("Content-Type", kJsonContentType);
  r.body = kDocument;
  return r;
}

Response Service::GetSession(Context& c) {
  json body{{"role", std::string(ToString(c.principal.role))},
            {"name", c.principal.name},
            {"dev_open", c.principal.dev_open},
            {"cell_id", c.principal.cell ? json(c.principal.cell->value()) : json(nullptr)}};
  return JsonResponse(200, body);
}

Response Service::GetCell(Context& c) {
  const std::string& name = c.params["cell"];
  if (name != "default" || options_.cell_document.empty()) {
    return ProblemResponse(404, "not-found", "Not Found",
                           options_.cell_document.empty()
                               ? "no cell description is loaded (start the server with --cell cells/default.json)"
                               : "only the 'default' cell description is served, not '" + name.substr(0, 64) + "'");
  }
  return JsonResponse(200, options_.cell_document);
}

Response Service::StreamWithoutUpgrade(Context&) {
  auto r = ProblemResponse(426, "upgrade-required", "Upgrade Required",
                           "GET /api/v1/stream is a WebSocket endpoint: send an Upgrade: websocket request");
  r.set("Upgrade", "websocket");
  r.set("Connection", "Upgrade");
  return r;
}

}  // namespace rebarcell::api
