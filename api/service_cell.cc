// Cell routes: long-poll for the next approved program, executions and their batched events.
#include <charconv>

#include "api/json_codec.h"
#include "api/service.h"
#include "api/service_internal.h"

namespace rebarcell::api {

using namespace internal;

namespace {

json PauseJson(const std::optional<storage::ExecutionPause>& p) {
  if (!p) return nullptr;
  return json{{"kind", p->kind},
              {"cell_seq", p->cell_seq},
              {"bar", p->bar ? json(p->bar->value()) : json(nullptr)},
              {"tie", p->tie ? json(p->tie->value()) : json(nullptr)},
              {"message", p->message},
              {"at", FormatTime(p->at)}};
}

}  // namespace

json internal::ExecutionJson(const storage::Execution& e) {
  return json{{"id", e.id.value()},
              {"program_id", e.program.value()},
              {"plan_id", e.plan.value()},
              {"cage_version", e.cage_version.value()},
              {"cell_id", e.cell.value()},
              {"state", std::string(storage::ToString(e.state))},
              {"last_cell_seq", e.last_cell_seq},
              {"error", e.error.empty() ? json(nullptr) : json(e.error)},
              {"started_at", FormatTime(e.started_at)},
              {"finished_at", e.finished_at ? json(FormatTime(*e.finished_at)) : json(nullptr)},
              {"accepted_at", e.accepted_at ? json(FormatTime(*e.accepted_at)) : json(nullptr)},
              {"pause", PauseJson(e.pause)},
              {"superseded_by_plan_id", e.superseded_by ? json(e.superseded_by->value()) : json(nullptr)},
              {"links",
               {{"self", "/api/v1/executions/" + std::to_string(e.id.value())},
                {"events", "/api/v1/executions/" + std::to_string(e.id.value()) + "/events"}}}};
}

namespace {

Response Forbidden(const std::string& detail) { return ProblemResponse(403, "forbidden", "Forbidden", detail); }

// A cell token may act only for its own cell.
bool OwnsCell(const Principal& p, storage::CellId cell) { return p.dev_open || (p.cell && *p.cell == cell); }

}  // namespace

std::optional<Response> Service::TryNextProgram(storage::CellId cell, storage::ProgramFormat format, bool with_content) {
  auto next = store_.NextProgramForCell(cell, format, with_content);
  if (!next) return StoreProblem(next.error());
  if (!next->has_value()) return std::nullopt;
  const auto& p = **next;
  // The content is spliced in byte for byte (a json program is a JSON value, the others a JSON
  // string), so that nothing is re-serialized; links.program serves the exact bytes whose
  // SHA-256 is content_hash.
  const std::string href = "/api/v1/plans/" + std::to_string(p.plan.value()) + "/program?format=" +
                           std::string(storage::ToString(p.format));
  std::string body = json{{"program_id", p.id.value()},
                          {"plan_id", p.plan.value()},
                          {"format", std::string(storage::ToString(p.format))},
                          {"content_hash", p.content_hash},
                          {"links", {{"program", href}}}}
                         .dump();
  if (with_content) {
    body.pop_back();  // the closing brace
    body += ",\"content\":";
    if (format == storage::ProgramFormat::kBvbs || !json::accept(p.content)) {
      body += json(p.content).dump();
    } else {
      body += p.content;
    }
    body += "}";
  }
  auto r = JsonResponse(200, std::move(body));
  r.set("ETag", "\"" + p.content_hash + "\"");
  return r;
}

Response Service::NextProgram(Context& c) {
  std::vector<FieldProblem> problems;
  const std::string cell_name = c.params["cell"];
  int wait_s = 0;
  if (auto w = c.Query("wait")) {
    auto [p, ec] = std::from_chars(w->data(), w->data() + w->size(), wait_s);
    const auto max_s = static_cast<int>(std::chrono::duration_cast<std::chrono::seconds>(options_.max_long_poll).count());
    if (ec != std::errc() || p != w->data() + w->size() || wait_s < 0 || wait_s > max_s) {
      problems.push_back({"/query/wait", "expected seconds from 0 to " + std::to_string(max_s) + ", got '" + w->substr(0, 32) + "'"});
    }
  }
  const std::string format_name = c.Query("format").value_or("json");
  const auto format = storage::ParseProgramFormat(format_name);
  if (!format) problems.push_back({"/query/format", "expected json, rapid or bvbs"});
  // content=none: the answer names the program (content_hash, links.program) without embedding
  // it, for a cell that downloads the exact bytes from links.program anyway.
  const std::string content = c.Query("content").value_or("inline");
  if (content != "inline" && content != "none") {
    problems.push_back({"/query/content", "expected inline or none, got '" + content.substr(0, 32) + "'"});
  }
  const bool with_content = content == "inline";
  if (!problems.empty()) return ValidationProblem(problems);
  auto cell = store_.GetCellByName(cell_name);
  if (!cell) {
    if (cell.error().code == storage::ErrorCode::kNotFound && !c.principal.dev_open && c.principal.cell) {
      return Forbidden("this token is bound to another cell");
    }
    return StoreProblem(cell.error());
  }
  if (!OwnsCell(c.principal, cell->id)) return Forbidden("this token is bound to another cell than '" + cell_name.substr(0, 64) + "'");
  if (auto r = TryNextProgram(cell->id, *format, with_content)) return std::move(*r);
  Response none;
  none.status = 204;
  if (wait_s > 0) {
    const auto cell_id = cell->id;
    const auto fmt = *format;
    c.out->poll = [this, cell_id, fmt, with_content] { return TryNextProgram(cell_id, fmt, with_content); };
    c.out->wait = std::chrono::seconds(wait_s);
    c.out->wake_topics = {"plan", "execution"};
  }
  return none;
}

Response Service::StartExecution(Context& c) {
  std::vector<FieldProblem> problems;
  const json body = json::parse(c.request.body, nullptr, false);
  std::optional<std::int64_t> program;
  std::optional<std::string> cell_name;
  if (body.is_discarded() || !body.is_object()) {
    problems.push_back({"", "the body must be a JSON object {\"program_id\": N}"});
  } else {
    for (auto it = body.begin(); it != body.end(); ++it) {
      if (it.key() == "program_id") {
        if (!it->is_number_integer() || it->get<std::int64_t>() <= 0) problems.push_back({"/program_id", "expected a positive program id"});
        else program = it->get<std::int64_t>();
      } else if (it.key() == "cell") {
        if (!it->is_string() || it->get<std::string>().empty()) problems.push_back({"/cell", "expected a cell name"});
        else cell_name = it->get<std::string>();
      } else {
        problems.push_back({"/" + it.key(), "unknown field; allowed: program_id, cell"});
      }
    }
    if (!body.contains("program_id")) problems.push_back({"/program_id", "required"});
  }
  if (!problems.empty()) return ValidationProblem(problems);
  std::optional<storage::CellId> cell = c.principal.cell;
  if (cell_name) {
    auto named = store_.GetCellByName(*cell_name);
    if (!named) return StoreProblem(named.error());
    if (!OwnsCell(c.principal, named->id)) return Forbidden("this token is bound to another cell than '" + *cell_name + "'");
    cell = named->id;
  }
  if (!cell) return ValidationProblem({{"/cell", "required when the token is not bound to a cell"}});
  auto execution = store_.StartExecution(storage::ProgramId(*program), *cell);
  if (!execution) {
    if (execution.error().code == storage::ErrorCode::kConflict) {
      // The cell runs (or has paused) another execution: say which, so that the cell PC can
      // resume it (GET /executions/{id}, then its events) instead of starting over.
      auto active = store_.ActiveExecutionForCell(*cell);
      if (active && active->has_value()) {
        const storage::Execution& e = **active;
        const json extra{{"running_execution", e.id.value()},
                         {"running_execution_state", std::string(storage::ToString(e.state))},
                         {"running_program_id", e.program.value()},
                         {"running_plan_id", e.plan.value()},
                         {"links", {{"running_execution", "/api/v1/executions/" + std::to_string(e.id.value())}}}};
        return ProblemResponse(409, "execution-running", "Conflict",
                               // "running execution N" is what cell PCs written before the field
                               // existed look for (tools/rebarcell-cell): keep it in the detail.
                               "cell " + std::to_string(cell->value()) + " is already running execution " +
                                   std::to_string(e.id.value()) +
                                   (e.state == storage::ExecutionState::kPaused ? " (paused)" : "") +
                                   ": resume it (its events continue its cell_seq), or end it before starting another",
                               {{"/program_id", "the cell is busy with execution " + std::to_string(e.id.value())}},
                               extra.dump());
      }
    }
    return StoreProblem(execution.error());
  }
  auto r = JsonResponse(201, ExecutionJson(*execution));
  r.set("Location", "/api/v1/executions/" + std::to_string(execution->id.value()));
  return r;
}

Response Service::GetExecution(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["execution"], "/path/execution", problems);
  if (!id) return ValidationProblem(problems);
  auto execution = store_.GetExecution(storage::ExecutionId(*id));
  if (!execution) return StoreProblem(execution.error());
  if (c.principal.role == Role::kCell && !OwnsCell(c.principal, execution->cell))
    return Forbidden("execution " + std::to_string(*id) + " runs on another cell");
  return JsonResponse(200, ExecutionJson(*execution));
}

Response Service::PostExecutionEvents(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["execution"], "/path/execution", problems);
  const json body = json::parse(c.request.body, nullptr, false);
  std::vector<storage::CellEvent> batch;
  constexpr std::size_t kMaxBatch = 1000;
  if (body.is_discarded() || !body.is_object() || !body.contains("events") || !body["events"].is_array()) {
    problems.push_back({"/events", "the body must be {\"events\": [...]}"});
  } else if (body["events"].empty() || body["events"].size() > kMaxBatch) {
    problems.push_back({"/events", "a batch has 1 to " + std::to_string(kMaxBatch) + " events"});
  } else {
    const auto& events = body["events"];
    for (std::size_t i = 0; i < events.size(); ++i) {
      const auto& e = events[i];
      const std::string at = "/events/" + std::to_string(i);
      if (!e.is_object()) {
        problems.push_back({at, "expected an object"});
        continue;
      }
      storage::CellEvent ev;
      bool ok = true;
      for (auto it = e.begin(); it != e.end(); ++it) {
        const auto& k = it.key();
        if (k == "cell_seq") {
          if (!it->is_number_integer() || it->get<std::int64_t>() < 1) {
            problems.push_back({at + "/cell_seq", "expected an integer >= 1"});
            ok = false;
          } else {
            ev.cell_seq = it->get<std::int64_t>();
          }
        } else if (k == "kind") {
          auto kind = it->is_string() ? storage::ParseCellEventKind(it->get<std::string>()) : std::nullopt;
          if (!kind) {
            problems.push_back({at + "/kind",
                                "expected one of program_accepted, bar_requested, bar_picked, bar_placed, "
                                "tie_made, tie_failed, bar_done, fault, estop, resumed, program_complete, "
                                "program_failed (or the older tie_done, bar_tied, bar_failed, "
                                "execution_succeeded, execution_failed)"});
            ok = false;
          } else {
            ev.kind = *kind;
          }
        } else if (k == "bar") {
          if (!it->is_number_integer() || it->get<std::int64_t>() < 0) {
            problems.push_back({at + "/bar", "expected a bar id (integer >= 0)"});
            ok = false;
          } else {
            ev.bar = model::RebarId(it->get<std::int64_t>());
          }
        } else if (k == "tie") {
          if (!it->is_number_integer() || it->get<std::int64_t>() < 0) {
            problems.push_back({at + "/tie", "expected a tie id (integer >= 0)"});
            ok = false;
          } else {
            ev.tie = model::TieId(it->get<std::int64_t>());
          }
        } else if (k == "reason" || k == "message") {
          if (!it->is_string() || it->get<std::string>().empty() || it->get<std::string>().size() > 1000) {
            problems.push_back({at + "/" + k, "expected a string of 1 to 1000 characters"});
            ok = false;
          } else if (e.contains("reason") && e.contains("message")) {
            if (k == "message") problems.push_back({at + "/message", "give message or reason, not both"});
            ok = false;
          } else {
            ev.reason = it->get<std::string>();
          }
        } else if (k == "payload") {
          ev.payload = it->dump();
        } else {
          problems.push_back({at + "/" + k, "unknown field; allowed: cell_seq, kind, bar, tie, message (or reason), payload"});
          ok = false;
        }
      }
      if (!e.contains("cell_seq")) problems.push_back({at + "/cell_seq", "required"}), ok = false;
      if (!e.contains("kind")) problems.push_back({at + "/kind", "required"}), ok = false;
      if (ok) {
        const std::string kind(storage::ToString(ev.kind));
        if (storage::CellEventNeedsBar(ev.kind) && !e.contains("bar")) problems.push_back({at + "/bar", "required for " + kind});
        if (!storage::CellEventMayHaveBar(ev.kind) && e.contains("bar")) problems.push_back({at + "/bar", "not allowed for " + kind});
        const bool needs_tie = ev.kind == storage::CellEventKind::kTieDone || ev.kind == storage::CellEventKind::kTieFailed;
        const bool may_tie = needs_tie || ev.kind == storage::CellEventKind::kFault || ev.kind == storage::CellEventKind::kEstop;
        if (needs_tie && !ev.tie) problems.push_back({at + "/tie", "required for " + kind});
        if (!may_tie && ev.tie) problems.push_back({at + "/tie", "not allowed for " + kind});
        const bool needs_message = ev.kind == storage::CellEventKind::kTieFailed || ev.kind == storage::CellEventKind::kBarFailed ||
                                   ev.kind == storage::CellEventKind::kFault || ev.kind == storage::CellEventKind::kExecutionFailed;
        if (needs_message && ev.reason.empty()) problems.push_back({at + "/message", "required for " + kind});
      }
      batch.push_back(std::move(ev));
    }
  }
  if (!problems.empty()) return ValidationProblem(problems, "the event batch has invalid events; none was applied");
  auto execution = store_.GetExecution(storage::ExecutionId(*id));
  if (!execution) return StoreProblem(execution.error());
  if (!OwnsCell(c.principal, execution->cell))
    return Forbidden("execution " + std::to_string(*id) + " runs on another cell");
  auto result = store_.IngestCellEvents(execution->id, batch);
  if (!result) return StoreProblem(result.error());
  json notes = json::array();
  for (const auto& [seq, note] : result->notes) notes.push_back({{"cell_seq", seq}, {"note", note}});
  return JsonResponse(200, json{{"applied", result->applied},
                                {"duplicates", result->duplicates},
                                {"notes", std::move(notes)},
                                {"last_event_seq", result->last_event.value() > 0 ? json(result->last_event.value()) : json(nullptr)}});
}

}  // namespace rebarcell::api
