#include "tools/rebarcell-cell/cell_runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <stdexcept>
#include <thread>

#include "core/formats/program_json.h"
#include "storage/sha256.h"
#include "tools/rebarcell-cell/durable_file.h"
#include "tools/rebarcell-cell/http_client.h"
#include "tools/rebarcell-cell/journal.h"
#include "tools/rebarcell-cell/random.h"

namespace rebarcell::cell {

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// An error that ends the run with an exit code.
struct Exit {
  int code;
};

std::chrono::milliseconds Ms(double s) { return std::chrono::milliseconds(static_cast<std::int64_t>(std::llround(s * 1e3))); }

// The detail of a problem+json body (or the start of the body).
std::string ProblemText(const HttpResponse& r) {
  const json p = json::parse(r.body, nullptr, false);
  if (p.is_object()) {
    std::string s = p.value("title", "") + ": " + p.value("detail", "");
    if (p.contains("errors") && p["errors"].is_array()) {
      for (const auto& e : p["errors"]) {
        if (e.is_object()) s += "\n    " + e.value("pointer", "") + ": " + e.value("detail", "");
      }
    }
    return s;
  }
  return r.body.substr(0, 300);
}

bool Transient(const HttpResponse& r) { return r.status == 0 || r.status == 408 || r.status == 429 || r.status >= 500; }

class Runner {
 public:
  Runner(const CellOptions& o, std::FILE* log, HttpUrl url)
      : o_(o), log_(log), http_(std::move(url), o.token), jitter_(o.faults.seed ^ 0xCE11u) {}

  int Run() {
    std::error_code ec;
    std::filesystem::create_directories(o_.state_dir, ec);
    if (ec) {
      Log("cannot create the state directory %s: %s", o_.state_dir.c_str(), ec.message().c_str());
      return kExitLocal;
    }
    try {
      if (auto j = LoadJournal(o_.state_dir)) {
        j_ = std::move(*j);
        if (j_.cell != o_.cell) {
          Log("the state directory %s belongs to cell '%s', not '%s'", o_.state_dir.c_str(), j_.cell.c_str(), o_.cell.c_str());
          return kExitUsage;
        }
      } else {
        j_.cell = o_.cell;
        Save();
      }
      for (;;) {
        if (j_.execution_id != 0) {
          const int rc = ContinueExecution();
          if (o_.once) return rc;
          continue;
        }
        PollAndStart();
      }
    } catch (const Exit& e) {
      return e.code;
    } catch (const std::exception& e) {
      Log("error: %s", e.what());
      return kExitLocal;
    }
  }

 private:
  void Log(const char* format, ...) __attribute__((format(printf, 2, 3))) {
    std::va_list args;
    va_start(args, format);
    std::fprintf(log_, "rebarcell-cell %s: ", o_.cell.c_str());
    std::vfprintf(log_, format, args);
    std::fputc('\n', log_);
    std::fflush(log_);
    va_end(args);
  }

  void Save() { SaveJournal(o_.state_dir, j_); }

  // The next retry delay: base * 2^n up to the maximum, "equal jitter" (half fixed, half drawn).
  double NextBackoff() {
    const double d = std::min(o_.backoff_max_s, o_.backoff_base_s * std::pow(2.0, std::min(backoff_n_, 30)));
    ++backoff_n_;
    return d * (0.5 + 0.5 * jitter_.Uniform());
  }
  void SleepBackoff(const std::string& why) {
    const double d = NextBackoff();
    Log("%s; retrying in %.2f s", why.c_str(), d);
    std::this_thread::sleep_for(Ms(d));
  }

  // The event kinds the server documents (its OpenAPI description of CellEvent.kind).
  void DiscoverKinds() {
    while (server_kinds_.empty()) {
      auto r = http_.Send("GET", "/api/v1/openapi.json", "", std::chrono::seconds(15));
      if (Transient(r)) {
        SleepBackoff("cannot read the server's API description (" + (r.status ? std::to_string(r.status) : r.error) + ")");
        continue;
      }
      if (r.status != 200) {
        Log("GET /api/v1/openapi.json answered %d", r.status);
        throw Exit{kExitRefused};
      }
      const json doc = json::parse(r.body, nullptr, false);
      const json::json_pointer kinds("/components/schemas/CellEvent/properties/kind/enum");
      if (doc.is_discarded() || !doc.contains(kinds) || !doc[kinds].is_array()) {
        Log("the server's API description has no list of event kinds (components/schemas/CellEvent/properties/kind/enum)");
        throw Exit{kExitRefused};
      }
      for (const auto& k : doc[kinds])
        if (k.is_string()) server_kinds_.insert(k.get<std::string>());
      // "message" is the documented name of an event's text; older servers call it "reason".
      const json::json_pointer message("/components/schemas/CellEvent/properties/message");
      message_field_ = doc.contains(message) ? "message" : "reason";
      backoff_n_ = 0;
    }
  }

  // One long-poll; starts an execution when a program arrives.
  void PollAndStart() {
    DiscoverKinds();
    // content=none: the answer names the program without embedding it; its bytes come once,
    // from links.program (a server that does not know content=none embeds it all the same).
    const std::string target =
        "/api/v1/cells/" + o_.cell + "/next-program?wait=" + std::to_string(o_.poll_wait_s) + "&format=json&content=none";
    auto r = http_.Send("GET", target, "", std::chrono::seconds(o_.poll_wait_s + 20));
    if (Transient(r)) return SleepBackoff("waiting for the server (" + (r.status ? std::to_string(r.status) : r.error) + ")");
    backoff_n_ = 0;
    if (r.status == 204) return;
    if (r.status != 200) {
      Log("GET next-program answered %d: %s", r.status, ProblemText(r).c_str());
      throw Exit{kExitRefused};
    }
    const json body = json::parse(r.body, nullptr, false);
    if (body.is_discarded() || !body.is_object() || !body.contains("program_id")) {
      Log("next-program: the answer is not a program: %s", r.body.substr(0, 200).c_str());
      throw Exit{kExitRefused};
    }
    const std::int64_t program_id = body.value("program_id", std::int64_t{0});
    const std::int64_t plan_id = body.value("plan_id", std::int64_t{0});
    const std::string hash = body.value("content_hash", "");
    // The exact bytes the server stored, from links.program (a content embedded in the answer
    // would be a parsed JSON value, whose member order and number text a JSON library may change).
    const json::json_pointer link("/links/program");
    if (!body.contains(link) || !body[link].is_string()) {
      Log("next-program: program %lld has no links.program to download its exact bytes from",
          static_cast<long long>(program_id));
      throw Exit{kExitRefused};
    }
    const std::string href = body[link].get<std::string>();
    auto raw = http_.Send("GET", href, "", std::chrono::seconds(60));
    if (Transient(raw)) return SleepBackoff("downloading " + href + " (" + (raw.status ? std::to_string(raw.status) : raw.error) + ")");
    if (raw.status != 200) {
      Log("GET %s answered %d: %s", href.c_str(), raw.status, ProblemText(raw).c_str());
      throw Exit{kExitRefused};
    }
    const std::string bytes = std::move(raw.body);
    const std::string got = storage::Sha256Hex(bytes);
    if (got != hash) {
      Log("program %lld: its bytes hash to %s, the server says %s: not executed", static_cast<long long>(program_id), got.c_str(),
          hash.c_str());
      throw Exit{kExitBadProgram};
    }
    auto read = formats::ReadProgramJson(bytes);
    if (!read.document) {
      Log("program %lld is not a valid program JSON: not executed", static_cast<long long>(program_id));
      for (const auto& p : read.problems) Log("  %s: %s", p.where.c_str(), p.message.c_str());
      throw Exit{kExitBadProgram};
    }
    WriteFileDurably(o_.state_dir / "program.json", bytes);
    Log("program %lld (plan %lld, %zu bars, sha256 %s) checked; starting it", static_cast<long long>(program_id),
        static_cast<long long>(plan_id), read.document->bars.size(), hash.substr(0, 12).c_str());
    // The execution runs the document just checked (the bytes in program.json); only a restart
    // reads and checks the file again.
    program_ = std::move(read.document);
    program_hash_ = hash;
    const std::int64_t execution = StartExecution(program_id);
    Journal fresh;
    fresh.cell = o_.cell;
    fresh.execution_id = execution;
    fresh.program_id = program_id;
    fresh.plan_id = plan_id;
    fresh.content_hash = hash;
    fresh.kinds.assign(server_kinds_.begin(), server_kinds_.end());
    fresh.message_field = message_field_;
    fresh.faults = o_.faults;
    fresh.executions_done = j_.executions_done;
    j_ = std::move(fresh);
    Save();
  }

  // POST /executions; an answer lost on the way is recovered from the 409 of the retry.
  std::int64_t StartExecution(std::int64_t program_id) {
    const std::string body = json{{"program_id", program_id}}.dump();
    bool retried = false;
    for (;;) {
      auto r = http_.Send("POST", "/api/v1/executions", body, std::chrono::seconds(30));
      if (Transient(r)) {
        retried = true;
        SleepBackoff("starting the execution (" + (r.status ? std::to_string(r.status) : r.error) + ")");
        continue;
      }
      backoff_n_ = 0;
      if (r.status == 201) {
        const json e = json::parse(r.body, nullptr, false);
        const std::int64_t id = e.is_object() ? e.value("id", std::int64_t{0}) : 0;
        if (id <= 0) break;
        Log("execution %lld started", static_cast<long long>(id));
        return id;
      }
      if (r.status == 409 && retried) {
        // Our first POST may have been applied: the cell then runs that execution already.
        std::smatch m;
        const std::string detail = ProblemText(r);
        if (std::regex_search(detail, m, std::regex("running execution ([0-9]+)"))) {
          const std::string id = m[1];
          auto g = http_.Send("GET", "/api/v1/executions/" + id, "", std::chrono::seconds(15));
          const json e = json::parse(g.body, nullptr, false);
          if (g.status == 200 && e.is_object() && e.value("program_id", std::int64_t{0}) == program_id) {
            Log("execution %s of program %lld was started by the request whose answer was lost; continuing it", id.c_str(),
                static_cast<long long>(program_id));
            return std::stoll(id);
          }
        }
      }
      Log("POST /api/v1/executions answered %d: %s", r.status, ProblemText(r).c_str());
      throw Exit{kExitRefused};
    }
    Log("POST /api/v1/executions: the answer has no execution id");
    throw Exit{kExitRefused};
  }

  // Runs (or resumes) the journal's execution to its end and sends every event.
  int ContinueExecution() {
    if (!program_ || program_hash_ != j_.content_hash) {
      // After a restart: the program the journal names, from the state directory.
      program_.reset();
      const auto bytes = ReadWholeFile(o_.state_dir / "program.json");
      if (!bytes || storage::Sha256Hex(*bytes) != j_.content_hash) {
        Log("the journal's program (%s) is missing or changed: cannot resume execution %lld",
            (o_.state_dir / "program.json").c_str(), static_cast<long long>(j_.execution_id));
        throw Exit{kExitLocal};
      }
      auto read = formats::ReadProgramJson(*bytes);
      if (!read.document) {
        Log("the journal's program does not read back: cannot resume");
        throw Exit{kExitLocal};
      }
      program_ = std::move(read.document);
      program_hash_ = j_.content_hash;
    }
    kinds_ = std::set<std::string>(j_.kinds.begin(), j_.kinds.end());
    timeline_ = BuildTimeline(*program_, j_.faults, o_.sim);
    if (j_.next_item > 0 || !j_.pending.empty()) {
      Log("resuming execution %lld at item %zu of %zu (t = %.2f s); %zu events to resend", static_cast<long long>(j_.execution_id),
          j_.next_item, timeline_.size(), j_.sim_t_s, j_.pending.size());
      CheckServerState();
    }
    sim_anchor_ = j_.sim_t_s;
    wall_anchor_ = Clock::now();
    last_flush_ = Clock::now();
    for (std::size_t i = j_.next_item; i < timeline_.size() && !j_.timeline_done; ++i) {
      const TimelineItem& item = timeline_[i];
      WaitUntil(item.t_s);
      if (o_.verbose && !item.event) Log("[t=%8.2f s] %s", item.t_s, item.note.c_str());
      if (item.event) Emit(*item.event, item.t_s);
      j_.next_item = i + 1;
      j_.sim_t_s = item.t_s;
      Save();
      Pump(false);
    }
    if (!j_.timeline_done) {
      j_.timeline_done = true;
      Save();
    }
    while (!j_.pending.empty()) {
      Triggers(j_.sim_t_s);
      Pump(true);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const bool stopped = !timeline_.empty() && timeline_.back().event &&
                         (timeline_.back().event->type == CellEventType::kTieFailed ||
                          timeline_.back().event->type == CellEventType::kFault);
    Log("execution %lld %s; %lld events sent, every one acknowledged", static_cast<long long>(j_.execution_id),
        stopped ? "stopped on a fault (the server pauses it; waiting for a new program)" : "complete", static_cast<long long>(j_.next_cell_seq - 1));
    Journal idle;
    idle.cell = o_.cell;
    idle.executions_done = j_.executions_done + 1;
    j_ = std::move(idle);
    Save();
    return stopped ? kExitStopped : kExitCompleted;
  }

  // After a restart: the server's view of the execution. A finished execution takes no new events.
  void CheckServerState() {
    auto r = http_.Send("GET", "/api/v1/executions/" + std::to_string(j_.execution_id), "", std::chrono::seconds(10));
    if (r.status != 200) return;  // the sends will retry and tell
    const json e = json::parse(r.body, nullptr, false);
    if (!e.is_object()) return;
    const std::string state = e.value("state", "");
    const std::int64_t last = e.value("last_cell_seq", std::int64_t{0});
    Log("the server has execution %lld %s with events up to cell_seq %lld", static_cast<long long>(j_.execution_id), state.c_str(),
        static_cast<long long>(last));
    if (state != "running" && state != "paused" && !j_.timeline_done) {
      Log("the server ended the execution (%s): not continuing it", state.c_str());
      j_.timeline_done = true;
      Save();
    }
  }

  // Waits until simulated time `t_s`, sending events and firing the connection / crash faults
  // on the way.
  void WaitUntil(double t_s) {
    const auto target = wall_anchor_ + Ms(std::max(0.0, (t_s - sim_anchor_) / o_.time_scale));
    for (;;) {
      const auto now = Clock::now();
      const double sim_now =
          std::min(t_s, sim_anchor_ + std::chrono::duration<double>(now - wall_anchor_).count() * o_.time_scale);
      Triggers(sim_now);
      if (now >= target) break;
      Pump(false);
      std::this_thread::sleep_for(std::min<Clock::duration>(target - Clock::now(), std::chrono::milliseconds(20)));
    }
    Triggers(t_s);
  }

  void Triggers(double sim_now) {
    if (o_.crash_at_s && !j_.crash_done && sim_now >= *o_.crash_at_s) {
      j_.crash_done = true;
      Save();
      Log("[t=%8.2f s] crash (--crash-at-s %.2f): exiting hard with %zu events not yet acknowledged", sim_now, *o_.crash_at_s,
          j_.pending.size());
      std::_Exit(kExitCrashed);
    }
    // The connection drops at the first moment from --disconnect-at-s on when events wait, so
    // that a batch is in flight.
    if (o_.disconnect_at_s && !j_.disconnect_done && sim_now >= *o_.disconnect_at_s && !j_.pending.empty()) {
      j_.disconnect_done = true;
      Save();
      std::size_t in_flight = 0;
      const std::string body = BatchBody(in_flight);
      const bool answered = http_.SendAndDrop("POST", EventsTarget(), body);
      if (!answered) in_flight = 0;
      link_down_until_ = Clock::now() + Ms(o_.disconnect_for_s);
      Log("[t=%8.2f s] connection dropped (--disconnect-at-s %.2f) with %zu events in flight, their answer lost; link down for %.1f s",
          sim_now, *o_.disconnect_at_s, in_flight, o_.disconnect_for_s);
    }
  }

  void Emit(const SimEvent& e, double t_s) {
    // The first of the type's names that the server documents.
    const auto names = CellEventWireNames(e.type);
    std::string kind = names.front();
    for (const auto& n : names) {
      if (kinds_.count(n)) {
        kind = n;
        break;
      }
    }
    if (e.type == CellEventType::kBarDone && !kinds_.count(kind)) {
      // A server without "bar_done": bar_tied completes a bar that has no ties (one with ties is
      // tied by its last tie event already).
      bool ties = false;
      for (const auto& b : program_->bars)
        if (e.bar && b.bar == *e.bar)
          for (const auto& s : b.steps) ties = ties || s.kind == formats::ProgramStepKind::kTie;
      if (!ties) kind = "bar_tied";
    }
    const std::string what = (e.bar ? "bar " + std::to_string(e.bar->value()) + " " : std::string()) + kind +
                             (e.tie ? " tie " + std::to_string(e.tie->value()) : std::string()) +
                             (e.reason.empty() ? std::string() : ": " + e.reason);
    if (!kinds_.count(kind)) {
      Log("[t=%8.2f s] %s (not an event kind this server documents: logged here only)", t_s, what.c_str());
      return;
    }
    JournalEvent ev;
    ev.cell_seq = j_.next_cell_seq++;
    ev.kind = kind;
    if (e.bar) ev.bar = e.bar->value();
    if (e.tie) ev.tie = e.tie->value();
    ev.reason = e.reason;
    ev.t_s = t_s;
    j_.pending.push_back(std::move(ev));
    Log("[t=%8.2f s] #%lld %s", t_s, static_cast<long long>(j_.next_cell_seq - 1), what.c_str());
  }

  std::string EventsTarget() const { return "/api/v1/executions/" + std::to_string(j_.execution_id) + "/events"; }

  std::string BatchBody(std::size_t& n) const {
    n = std::min<std::size_t>({j_.pending.size(), o_.max_batch, 1000});
    std::string body = "{\"events\":[";
    for (std::size_t i = 0; i < n; ++i) body += (i ? "," : "") + EventToJson(j_.pending[i], j_.message_field);
    return body + "]}";
  }

  // Sends a batch when one is due (or `force`), unless the link is down or a backoff runs.
  void Pump(bool force) {
    if (j_.pending.empty()) return;
    const auto now = Clock::now();
    if (now < link_down_until_ || now < next_send_) return;
    if (!force && j_.pending.size() < o_.max_batch && now - last_flush_ < Ms(o_.flush_interval_s)) return;
    last_flush_ = now;
    std::size_t n = 0;
    const std::string body = BatchBody(n);
    auto r = http_.Send("POST", EventsTarget(), body, std::chrono::seconds(15));
    if (Transient(r)) {
      const double d = NextBackoff();
      next_send_ = Clock::now() + Ms(d);
      Log("sending %zu events failed (%s); %zu waiting, retry in %.2f s", n, r.status ? std::to_string(r.status).c_str() : r.error.c_str(),
          j_.pending.size(), d);
      return;
    }
    if (r.status != 200) {
      Log("the server refused events of execution %lld (%d): %s", static_cast<long long>(j_.execution_id), r.status,
          ProblemText(r).c_str());
      Log("they stay in %s", (o_.state_dir / "journal.json").c_str());
      throw Exit{kExitRefused};
    }
    backoff_n_ = 0;
    const json a = json::parse(r.body, nullptr, false);
    std::set<std::int64_t> acked;
    std::size_t duplicates = 0;
    if (a.is_object()) {
      for (const char* key : {"applied", "duplicates"}) {
        if (!a.contains(key) || !a[key].is_array()) continue;
        for (const auto& s : a[key])
          if (s.is_number_integer()) acked.insert(s.get<std::int64_t>());
        if (std::string(key) == "duplicates") duplicates = a[key].size();
      }
    }
    const std::size_t before = j_.pending.size();
    j_.pending.erase(std::remove_if(j_.pending.begin(), j_.pending.end(), [&](const JournalEvent& e) { return acked.count(e.cell_seq) > 0; }),
                     j_.pending.end());
    if (j_.pending.size() != before) Save();
    if (duplicates) Log("%zu resent events were already applied (acknowledged as duplicates, not applied again)", duplicates);
    if (before - j_.pending.size() < n) Log("warning: the server acknowledged %zu of %zu events sent", before - j_.pending.size(), n);
  }

  const CellOptions& o_;
  std::FILE* log_;
  HttpClient http_;
  SplitMix64 jitter_;
  Journal j_;
  std::set<std::string> server_kinds_;
  std::string message_field_ = "reason";
  std::set<std::string> kinds_;
  std::optional<formats::ProgramDocument> program_;
  std::string program_hash_;  // the SHA-256 of the bytes program_ was read from
  std::vector<TimelineItem> timeline_;
  int backoff_n_ = 0;
  double sim_anchor_ = 0.0;
  Clock::time_point wall_anchor_;
  Clock::time_point last_flush_;
  Clock::time_point next_send_;
  Clock::time_point link_down_until_;
};

}  // namespace

int RunCell(const CellOptions& options, std::FILE* log) {
  std::string error;
  auto url = ParseHttpUrl(options.server, error);
  if (!url) {
    std::fprintf(log, "rebarcell-cell: %s\n", error.c_str());
    return kExitUsage;
  }
  Runner runner(options, log, *url);
  return runner.Run();
}

}  // namespace rebarcell::cell
