#pragma once
// The REST API of rebarcell as a pure dispatcher: (method, target, headers, body) -> response,
// over a storage::Store. server/ does the I/O (Beast) and calls Dispatch; tests call it
// directly without sockets. Routes, statuses and roles: docs/api.md and api/openapi.cc.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <unordered_map>
#include <variant>
#include <vector>

#include "api/event_hub.h"
#include "api/http_message.h"
#include "api/metrics.h"
#include "api/router.h"
#include "storage/store.h"

namespace rebarcell::api {

// Who is calling: from a bearer token, or everything allowed under --dev-open.
struct Principal {
  Role role = Role::kViewer;
  std::optional<storage::CellId> cell;  // set for cell tokens
  std::string name;                     // "token/12" or "dev-open", for approvals and logs
  bool dev_open = false;                // no token given and the server runs with --dev-open
};

struct ServiceOptions {
  // Local demos only: a request without a token acts with every role and any cell. A request
  // that carries a token is still checked.
  bool dev_open = false;
  // Origins allowed to open the WebSocket stream besides the server's own (same host).
  std::vector<std::string> allowed_origins;
  std::size_t default_body_limit = 64 * 1024;         // bytes
  std::size_t upload_body_limit = 64 * 1024 * 1024;   // bytes (POST /api/v1/cages)
  std::chrono::milliseconds max_long_poll{60000};     // cap of next-program?wait
  // The cell description (cells/default.json text) served at /api/v1/cells/default and inside
  // the cage geometry; empty when none was loaded.
  std::string cell_document;
  // Version string for /healthz.
  std::string version = "0.1.0";
};

// What Dispatch returns. Usually just `response`. For a long-poll, `poll` is set: the server
// waits up to `wait` for a live event on one of `wake_topics`, calling `poll` after each; the
// first response `poll` returns is sent; at the deadline (or at shutdown) `response` is sent.
struct DispatchResult {
  Response response;
  std::function<std::optional<Response>()> poll;
  std::chrono::milliseconds wait{0};
  std::vector<std::string> wake_topics;
  std::string route;  // operation id for metrics and the access log ("unmatched" if none)
};

// A granted WebSocket subscription: events with seq > after_seq on `topics` (all when empty).
struct StreamGrant {
  Principal principal;
  std::int64_t after_seq = 0;
  std::set<std::string> topics;
};

// Limits that apply to a request's body, known from its method and target before the body is
// read.
struct BodyPolicy {
  std::size_t limit = 0;
  bool upload = false;  // model upload: large limit and the upload timeout
};

// Thread-safe: Dispatch and every other method may be called from any thread concurrently.
// The store must outlive the service. The service installs itself as the store's event
// listener (feeding hub()).
class Service {
 public:
  Service(storage::Store& store, ServiceOptions options);
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Handles one complete request. Never throws: failures become problem+json responses.
  DispatchResult Dispatch(const Request& request);

  // True when `path` (decoded, without query) belongs to the API (/api/..., /healthz,
  // /metrics) rather than to the static dashboard files.
  static bool IsApiPath(std::string_view path);
  BodyPolicy BodyPolicyFor(std::string_view method, std::string_view target) const;

  // Checks a WebSocket upgrade request for GET /api/v1/stream: token (Authorization header or
  // ?access_token=), role, Origin, after= and topics=. A grant or the error response.
  std::variant<StreamGrant, Response> AuthorizeStream(const Request& request);

  // Committed events with seq > after (all topics), at most `limit`, as stream messages.
  // Empty on a storage error (the caller retries on the next wake-up).
  std::vector<LiveEvent> ReadEvents(std::int64_t after, int limit);

  // A problem+json response built for errors the server detects itself (413, 408, 503...).
  static Response Problem(int status, const std::string& detail);

  EventHub& hub() { return hub_; }
  Metrics& metrics() { return metrics_; }
  const Router& router() const { return router_; }
  storage::Store& store() { return store_; }
  const ServiceOptions& options() const { return options_; }

  // Gauges for /metrics supplied by the server (connections, streams).
  void SetGaugeSource(std::function<std::vector<std::pair<std::string, double>>()> source);

  // The route table (every route the service answers), as documented in the OpenAPI document.
  static std::vector<RouteSpec> Routes();

 private:
  struct Context;
  using Handler = Response (Service::*)(Context&);

  // Authentication: the principal of the request, or the 401 response.
  std::variant<Principal, Response> Authenticate(const Request& request,
                                                 std::optional<std::string_view> query_token);

  Response Healthz(Context& c);
  Response MetricsText(Context& c);
  Response OpenApi(Context& c);
  Response GetSession(Context& c);
  Response GetCell(Context& c);
  Response CreateCage(Context& c);
  Response ListCages(Context& c);
  Response GetCage(Context& c);
  Response GetCageGeometry(Context& c);
  Response DeleteCage(Context& c);
  Response GetTwin(Context& c);
  Response ListPlans(Context& c);
  Response StartPlanning(Context& c);
  Response GetJob(Context& c);
  Response CancelJob(Context& c);
  Response GetPlan(Context& c);
  Response GetProgram(Context& c);
  Response ApprovePlan(Context& c);
  Response NextProgram(Context& c);
  Response StartExecution(Context& c);
  Response PostExecutionEvents(Context& c);
  Response GetExecution(Context& c);
  Response ReplanExecution(Context& c);
  Response StreamWithoutUpgrade(Context& c);

  // The next program's answer for `cell` (nullopt: none yet), with the program's content
  // spliced in when `with_content` (next-program's content=inline).
  std::optional<Response> TryNextProgram(storage::CellId cell, storage::ProgramFormat format, bool with_content);

  storage::Store& store_;
  ServiceOptions options_;
  Router router_;
  std::vector<Handler> handlers_;
  EventHub hub_;
  Metrics metrics_;
  std::function<std::vector<std::pair<std::string, double>>()> gauges_;
  std::mutex gauges_mutex_;

  // Immutable derived documents cached by cage version (geometry) and the twin cache that is
  // valid while no event was appended after it was built.
  struct TwinCacheEntry {
    std::int64_t seq = -1;
    std::string etag;
    std::string body;
  };
  std::mutex cache_mutex_;
  std::unordered_map<std::int64_t, std::shared_ptr<const std::string>> geometry_cache_;
  std::unordered_map<std::int64_t, TwinCacheEntry> twin_cache_;

  struct CachedPrincipal {
    Principal principal;
    std::chrono::steady_clock::time_point expires;
  };
  std::mutex token_mutex_;
  std::unordered_map<std::string, CachedPrincipal> token_cache_;
};

}  // namespace rebarcell::api
