// Planning routes: start a planning job (Idempotency-Key), jobs, plans (ETag), programs,
// approval (If-Match).
#include <algorithm>
#include <charconv>

#include "api/json_codec.h"
#include "api/planning_job.h"
#include "api/program_export.h"
#include "api/service.h"
#include "api/service_internal.h"
#include "storage/sha256.h"

namespace rebarcell::api {

using namespace internal;

namespace {

json OptTime(const std::optional<storage::Timestamp>& t) { return t ? json(FormatTime(*t)) : json(nullptr); }

json JobJson(const storage::Job& j) {
  json body{{"id", j.id.value()},
            {"kind", j.kind},
            {"state", std::string(storage::ToString(j.state))},
            {"cage_id", j.cage ? json(j.cage->value()) : json(nullptr)},
            {"params", ParsedOrString(j.params)},
            {"attempts", j.attempts},
            {"max_attempts", j.max_attempts},
            {"cancel_requested", j.cancel_requested},
            {"progress", {{"done", j.progress.done}, {"total", j.progress.total}, {"note", j.progress.note}}},
            {"plan_id", j.result_plan ? json(j.result_plan->value()) : json(nullptr)},
            {"error", j.error.empty() ? json(nullptr) : json(j.error)},
            {"created_at", FormatTime(j.created_at)},
            {"updated_at", FormatTime(j.updated_at)},
            {"started_at", OptTime(j.started_at)},
            {"finished_at", OptTime(j.finished_at)},
            {"links", {{"self", "/api/v1/jobs/" + std::to_string(j.id.value())}}}};
  if (j.result_plan) body["links"]["plan"] = "/api/v1/plans/" + std::to_string(j.result_plan->value());
  return body;
}

json ApprovalJson(const storage::Approval& a) {
  return json{{"id", a.id.value()},
              {"plan_id", a.plan.value()},
              {"plan_hash", a.plan_hash},
              {"approved_by", a.approved_by},
              {"approved_at", FormatTime(a.approved_at)}};
}

json PlanJson(const storage::Plan& p) {
  return json{{"id", p.id.value()},
              {"cage_id", p.cage.value()},
              {"cage_version", p.cage_version.value()},
              {"job_id", p.job ? json(p.job->value()) : json(nullptr)},
              {"content_hash", p.content_hash},
              {"created_at", FormatTime(p.created_at)},
              {"approval", p.approval ? ApprovalJson(*p.approval) : json(nullptr)},
              {"report", ParsedOrString(p.report)},
              {"document", ParsedOrString(p.document)}};
}

// The body of a request that starts a planning job: a JSON object, or empty. Checks "seed" and
// "threads" and reports every member that is neither these nor one of `extra` (which the caller
// reads from `body` itself).
struct PlanningBody {
  json body = json::object();
  std::int64_t seed = 0;
};
PlanningBody ParsePlanningBody(const std::string& text, const std::vector<std::string>& extra,
                               std::vector<FieldProblem>& problems) {
  PlanningBody out;
  if (!text.empty()) {
    out.body = json::parse(text, nullptr, false);
    if (out.body.is_discarded() || !out.body.is_object()) {
      problems.push_back({"", "the body must be a JSON object (or empty)"});
      out.body = json::object();
    }
  }
  std::string allowed = "seed";
  for (const std::string& e : extra) allowed += ", " + e;
  allowed += ", threads";
  for (auto it = out.body.begin(); it != out.body.end(); ++it) {
    const std::string& key = it.key();
    if (key == "seed") {
      if (!it->is_number_unsigned()) problems.push_back({"/seed", "expected an integer >= 0"});
      else out.seed = it->get<std::int64_t>();
    } else if (key == "threads") {
      if (!it->is_number_unsigned() || it->get<std::int64_t>() < 1 || it->get<std::int64_t>() > 256)
        problems.push_back({"/threads", "expected an integer from 1 to 256"});
    } else if (std::find(extra.begin(), extra.end(), key) == extra.end()) {
      problems.push_back({"/" + key, "unknown field; allowed: " + allowed});
    }
  }
  return out;
}

// One item of GET /api/v1/cages/{id}/plans.
json PlanSummaryJson(const storage::PlanSummary& s) {
  const storage::Plan& p = s.plan;
  auto opt = [](const auto& v) { return v ? json(*v) : json(nullptr); };
  json item{{"id", p.id.value()},
            {"cage_id", p.cage.value()},
            {"cage_version", p.cage_version.value()},
            {"job_id", p.job ? json(p.job->value()) : json(nullptr)},
            {"created_at", FormatTime(p.created_at)},
            {"content_hash", p.content_hash},
            {"bars_total", opt(s.bars_total)},
            {"bars_planned", opt(s.bars_planned)},
            {"bars_failed", opt(s.bars_failed)},
            {"verified", s.verified.value_or(false)},
            {"approved", p.approval.has_value()},
            {"approval", p.approval ? ApprovalJson(*p.approval) : json(nullptr)},
            {"replans_execution_id", p.replans_execution ? json(p.replans_execution->value()) : json(nullptr)},
            {"links", {{"self", "/api/v1/plans/" + std::to_string(p.id.value())}}}};
  if (p.job) item["links"]["job"] = "/api/v1/jobs/" + std::to_string(p.job->value());
  return item;
}

}  // namespace

Response Service::ListPlans(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["cage"], "/path/cage", problems);
  int limit = 50;
  if (auto l = c.Query("limit")) {
    auto [p, ec] = std::from_chars(l->data(), l->data() + l->size(), limit);
    if (ec != std::errc() || p != l->data() + l->size() || limit < 1 || limit > 1000) {
      problems.push_back({"/query/limit", "expected an integer from 1 to 1000, got '" + l->substr(0, 64) + "'"});
    }
  }
  std::optional<storage::PlanId> cursor;
  if (auto cur = c.Query("cursor")) {
    if (auto after = ParseId(*cur, "/query/cursor", problems)) cursor = storage::PlanId(*after);
  }
  if (!problems.empty()) return ValidationProblem(problems);
  auto page = store_.ListPlansForCage(storage::CageId(*id), cursor, limit);
  if (!page) return StoreProblem(page.error());
  json items = json::array();
  for (const auto& s : page->items) items.push_back(PlanSummaryJson(s));
  json body{{"items", std::move(items)}};
  if (page->next_cursor) {
    const auto next = std::to_string(page->next_cursor->value());
    body["next_cursor"] = next;
    body["links"] = {{"next", "/api/v1/cages/" + std::to_string(*id) + "/plans?cursor=" + next +
                                  "&limit=" + std::to_string(limit)}};
  } else {
    body["next_cursor"] = nullptr;
  }
  return JsonResponse(200, body);
}

Response Service::StartPlanning(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["cage"], "/path/cage", problems);
  const PlanningBody parsed = ParsePlanningBody(c.request.body, {"cage_version"}, problems);
  const json& body = parsed.body;
  const std::int64_t seed = parsed.seed;
  std::optional<std::int64_t> version_id;
  if (body.contains("cage_version")) {
    const json& v = body["cage_version"];
    if (!v.is_number_integer() || v.get<std::int64_t>() <= 0) problems.push_back({"/cage_version", "expected a positive version id"});
    else version_id = v.get<std::int64_t>();
  }
  std::optional<std::string> key;
  if (auto k = c.request.header("Idempotency-Key")) {
    key = std::string(*k);
    if (key->empty() || key->size() > 255) problems.push_back({"/headers/Idempotency-Key", "a key has 1 to 255 characters"});
  }
  if (!problems.empty()) return ValidationProblem(problems);
  auto cage = store_.GetCage(storage::CageId(*id));
  if (!cage) return StoreProblem(cage.error());
  storage::CageVersionId version = cage->latest.id;
  if (version_id) {
    auto v = store_.GetCageVersion(storage::CageVersionId(*version_id));
    if (!v || v->cage != cage->id) {
      return ProblemResponse(404, "not-found", "Not Found",
                             "cage " + std::to_string(*id) + " has no version " + std::to_string(*version_id));
    }
    version = v->id;
  }
  json params{{"cage_version", version.value()}, {"seed", seed}};
  if (body.contains("threads")) params["threads"] = body["threads"];
  storage::NewJob job;
  job.kind = "plan";
  job.params = params.dump();
  job.cage = cage->id;
  job.max_attempts = 3;
  if (key) {
    job.idempotency = storage::IdempotencyKey{
        "POST /api/v1/cages/{cage}/plans", *key,
        storage::Sha256Hex("cage " + std::to_string(*id) + "\n" + c.request.body)};
  }
  auto enqueued = store_.EnqueueJob(job);
  if (!enqueued) {
    if (enqueued.error().code == storage::ErrorCode::kConflict && key) {
      return ProblemResponse(422, "idempotency-key-reused", "Unprocessable Content",
                             "the Idempotency-Key '" + key->substr(0, 100) +
                                 "' was already used for a different request",
                             {{"/headers/Idempotency-Key", enqueued.error().message}});
    }
    return StoreProblem(enqueued.error());
  }
  json out = JobJson(enqueued->job);
  auto r = JsonResponse(202, out);
  r.set("Location", "/api/v1/jobs/" + std::to_string(enqueued->job.id.value()));
  if (!enqueued->created) r.set("Idempotent-Replayed", "true");
  return r;
}

Response Service::GetJob(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["job"], "/path/job", problems);
  if (!id) return ValidationProblem(problems);
  auto job = store_.GetJob(storage::JobId(*id));
  if (!job) return StoreProblem(job.error());
  return JsonResponse(200, JobJson(*job));
}

Response Service::CancelJob(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["job"], "/path/job", problems);
  if (!id) return ValidationProblem(problems);
  auto before = store_.GetJob(storage::JobId(*id));
  if (!before) return StoreProblem(before.error());
  if (before->state == storage::JobState::kSucceeded || before->state == storage::JobState::kFailed ||
      before->state == storage::JobState::kCancelled) {
    return ProblemResponse(409, "job-finished", "Conflict",
                           "job " + std::to_string(*id) + " already finished (" +
                               std::string(storage::ToString(before->state)) + ")");
  }
  auto job = store_.CancelJob(storage::JobId(*id));
  if (!job) return StoreProblem(job.error());
  return JsonResponse(200, JobJson(*job));
}

Response Service::GetPlan(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["plan"], "/path/plan", problems);
  if (!id) return ValidationProblem(problems);
  auto plan = store_.GetPlan(storage::PlanId(*id));
  if (!plan) return StoreProblem(plan.error());
  const std::string etag = PlanEtag(*plan);
  if (auto inm = c.request.header("If-None-Match"); inm && *inm == etag) {
    Response r;
    r.status = 304;
    r.set("ETag", etag);
    return r;
  }
  auto r = JsonResponse(200, PlanJson(*plan));
  r.set("ETag", etag);
  return r;
}

Response Service::GetProgram(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["plan"], "/path/plan", problems);
  const std::string format_name = c.Query("format").value_or("json");
  const auto format = storage::ParseProgramFormat(format_name);
  if (!format) problems.push_back({"/query/format", "expected json, rapid or bvbs, got '" + format_name.substr(0, 32) + "'"});
  if (!problems.empty()) return ValidationProblem(problems);
  auto plan = store_.GetPlan(storage::PlanId(*id));
  if (!plan) return StoreProblem(plan.error());
  if (!plan->approval) {
    return ProblemResponse(409, "plan-not-approved", "Conflict",
                           "plan " + std::to_string(*id) +
                               " is not approved: its programs (json, rapid, bvbs) are generated and stored when it is "
                               "approved (POST /api/v1/plans/" + std::to_string(*id) + "/approve)",
                           {{"/path/plan", "not approved"}});
  }
  auto program = store_.GetProgram(plan->id, *format);
  if (!program) {
    if (program.error().code != storage::ErrorCode::kNotFound) return StoreProblem(program.error());
    return ProblemResponse(404, "program-missing", "Not Found",
                           "plan " + std::to_string(*id) + " has no " + format_name +
                               " program: it was approved by a server that did not generate programs at approval; "
                               "plan and approve the cage again");
  }
  Response r;
  r.set("Content-Type", *format == storage::ProgramFormat::kBvbs ? "text/plain; charset=utf-8" : "application/json");
  r.set("ETag", "\"" + program->content_hash + "\"");
  r.body = program->content;
  return r;
}

Response Service::ApprovePlan(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["plan"], "/path/plan", problems);
  if (!id) return ValidationProblem(problems);
  auto if_match = c.request.header("If-Match");
  if (!if_match || if_match->empty() || *if_match == "*") {
    return ProblemResponse(428, "precondition-required", "Precondition Required",
                           "approving needs If-Match with the plan's ETag from GET /api/v1/plans/" +
                               std::to_string(*id),
                           {{"/headers/If-Match", "missing (or '*')"}});
  }
  auto plan = store_.GetPlan(storage::PlanId(*id));
  if (!plan) return StoreProblem(plan.error());
  const std::string current = PlanEtag(*plan);
  auto stale = [&](const storage::Plan& p, const std::string& detail) {
    json extra{{"current_etag", PlanEtag(p)}, {"content_hash", p.content_hash}, {"sent_etag", std::string(*if_match)}};
    if (p.approval) extra["approval"] = ApprovalJson(*p.approval);
    return ProblemResponse(412, "stale", "Precondition Failed", detail, {{"/headers/If-Match", "does not match the current ETag"}},
                           extra.dump());
  };
  if (plan->approval) {
    return stale(*plan, "plan " + std::to_string(*id) + " was already approved by " + plan->approval->approved_by +
                            " at " + FormatTime(plan->approval->approved_at));
  }
  if (*if_match != current) {
    return stale(*plan, "the If-Match ETag is not the plan's current one (" + current + "): reload the plan and review it");
  }
  {
    // A plan drives real robots: only a plan whose every bar planned and passed the verifier can
    // be approved.
    const json report = json::parse(plan->report, nullptr, false);
    if (!report.is_object() || !report.value("verified", false)) {
      std::string detail = "plan " + std::to_string(*id) + " is not verified";
      if (report.is_object() && report.contains("bars_failed")) {
        detail += ": " + report["bars_failed"].dump() + " of " + report.value("bars_total", json(0)).dump() +
                  " bars did not plan";
        if (report.contains("failed") && report["failed"].is_array() && !report["failed"].empty()) {
          const json& f = report["failed"][0];
          detail += " (first: " + f.value("mark", std::string("?")) + ": " + f.value("reason", std::string("?")) + ")";
        }
      }
      return ProblemResponse(409, "not-verified", "Conflict", detail + "; it cannot be approved",
                             {{"/report/verified", "must be true"}});
    }
  }
  // The programs in all three formats, generated before anything is written, then stored in the
  // approval's own transaction: an approved plan always has its programs, a failed export
  // approves nothing.
  auto content = store_.GetCageContent(plan->cage_version);
  if (!content) return StoreProblem(content.error());
  ProgramExport exported = ExportPrograms(plan->document, content->cage_document, options_.cell_document);
  if (!exported.problems.empty()) {
    return ProblemResponse(422, "program-export-failed", "Unprocessable Content",
                           "plan " + std::to_string(*id) +
                               " was not approved: its programs cannot be generated (" + exported.problems[0].pointer +
                               ": " + exported.problems[0].detail + ")",
                           exported.problems);
  }
  auto approved = store_.ApprovePlanWithPrograms(plan->id, plan->content_hash, c.principal.name, exported.programs);
  if (!approved) {
    const auto code = approved.error().code;
    if (code == storage::ErrorCode::kInvalidState) {
      return ProblemResponse(409, "replan-not-applicable", "Conflict", approved.error().message);
    }
    if (code == storage::ErrorCode::kStale || code == storage::ErrorCode::kConflict) {
      auto now = store_.GetPlan(plan->id);
      return stale(now ? *now : *plan, approved.error().message);
    }
    return StoreProblem(approved.error());
  }
  json programs = json::object();
  for (const auto& p : approved->programs) {
    const std::string f(storage::ToString(p.format));
    programs[f] = {{"content_hash", p.content_hash},
                   {"href", "/api/v1/plans/" + std::to_string(*id) + "/program?format=" + f}};
  }
  json body{{"approval", ApprovalJson(approved->approval)}, {"programs", std::move(programs)}};
  auto r = JsonResponse(200, body);
  // The approved plan's ETag (GET /plans/{id} gives the same): its content hash and the approval.
  plan->approval = approved->approval;
  r.set("ETag", PlanEtag(*plan));
  return r;
}

Response Service::ReplanExecution(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["execution"], "/path/execution", problems);
  const PlanningBody parsed = ParsePlanningBody(c.request.body, {}, problems);
  const json& body = parsed.body;
  const std::int64_t seed = parsed.seed;
  std::optional<storage::IdempotencyKey> key;
  if (auto k = c.request.header("Idempotency-Key")) {
    if (k->empty() || k->size() > 255) {
      problems.push_back({"/headers/Idempotency-Key", "a key has 1 to 255 characters"});
    } else if (id) {
      key = storage::IdempotencyKey{"POST /api/v1/executions/{execution}/replan", std::string(*k),
                                    storage::Sha256Hex("execution " + std::to_string(*id) + "\n" + c.request.body)};
    }
  }
  if (!problems.empty()) return ValidationProblem(problems);
  auto key_reused = [&](const storage::Error& e) {
    return ProblemResponse(422, "idempotency-key-reused", "Unprocessable Content",
                           "the Idempotency-Key '" + key->key.substr(0, 100) + "' was already used for a different request",
                           {{"/headers/Idempotency-Key", e.message}});
  };
  auto accepted = [](const storage::EnqueueResult& e) {
    auto r = JsonResponse(202, JobJson(e.job));
    r.set("Location", "/api/v1/jobs/" + std::to_string(e.job.id.value()));
    if (!e.created) r.set("Idempotent-Replayed", "true");
    return r;
  };
  if (key) {
    // A replayed key answers with its job whatever happened since (the execution may be
    // superseded by that very job's plan by now).
    auto found = store_.FindJobByIdempotencyKey(*key);
    if (!found) {
      if (found.error().code == storage::ErrorCode::kConflict) return key_reused(found.error());
      return StoreProblem(found.error());
    }
    if (found->has_value()) return accepted({**found, false});
  }
  auto execution = store_.GetExecution(storage::ExecutionId(*id));
  if (!execution) return StoreProblem(execution.error());
  const std::string what = "execution " + std::to_string(*id);
  if (execution->superseded_by) {
    return ProblemResponse(409, "already-replanned", "Conflict",
                           what + " was already superseded by plan " + std::to_string(execution->superseded_by->value()));
  }
  if (execution->state != storage::ExecutionState::kPaused && execution->state != storage::ExecutionState::kFailed) {
    return ProblemResponse(409, "execution-not-stopped", "Conflict",
                           what + " is " + std::string(storage::ToString(execution->state)) +
                               ": only a paused or failed execution can be replanned",
                           {{"/path/execution", "must be paused or failed"}});
  }
  auto plan = store_.GetPlan(execution->plan);
  if (!plan) return StoreProblem(plan.error());
  const json doc = json::parse(plan->document, nullptr, false);
  if (!doc.is_object() || !doc.contains("bars") || !doc["bars"].is_array()) {
    return ProblemResponse(422, "plan-unreadable", "Unprocessable Content",
                           "plan " + std::to_string(plan->id.value()) + " of " + what + " has no readable bar list");
  }
  auto twin = store_.GetTwin(execution->cage_version);
  if (!twin) return StoreProblem(twin.error());
  std::map<std::int64_t, const storage::BarStatus*> status;
  for (const auto& b : twin->bars) status[b.bar.value()] = &b;
  json bars = json::array(), flagged = json::array();
  for (const json& b : doc["bars"]) {
    if (!b.is_object() || !b.contains("bar_id") || !b["bar_id"].is_number_integer()) continue;
    const std::int64_t bar = b["bar_id"].get<std::int64_t>();
    auto it = status.find(bar);
    const storage::BarState state = it == status.end() ? storage::BarState::kApproved : it->second->state;
    if (state == storage::BarState::kTied) continue;
    bars.push_back(bar);
    std::string reason;
    switch (state) {
      case storage::BarState::kFailed:
        reason = it->second->failure_reason + "; it may be in the cage, held or displaced: take it out of the cell and put it back into the fixture before approving";
        break;
      case storage::BarState::kPicked:
      case storage::BarState::kPlaced:
      case storage::BarState::kTying:
        reason = "it was " + std::string(storage::ToString(state)) +
                 " when the execution stopped: take it out of the cell and put it back into the fixture before approving";
        break;
      case storage::BarState::kRequested:
        reason = "it was requested from the cut-and-bend machine: the new program requests it again; use the one delivered or cancel the request";
        break;
      default:
        break;
    }
    if (!reason.empty()) flagged.push_back({{"bar", bar}, {"state", std::string(storage::ToString(state))}, {"reason", reason}});
  }
  if (bars.empty()) {
    return ProblemResponse(409, "nothing-to-replan", "Conflict", "every bar of " + what + " is tied: nothing is left to plan");
  }
  json params{{"cage_version", execution->cage_version.value()},
              {"seed", seed},
              {"replan", {{"execution_id", *id}, {"bars", bars}, {"flagged", flagged}}}};
  if (body.contains("threads")) params["threads"] = body["threads"];
  storage::NewJob job;
  job.kind = "plan";
  job.params = params.dump();
  job.cage = plan->cage;
  job.max_attempts = 3;
  job.idempotency = key;  // a concurrent request with the same key gets this job (created=false)
  auto enqueued = store_.EnqueueJob(job);
  if (!enqueued) {
    if (enqueued.error().code == storage::ErrorCode::kConflict && key) return key_reused(enqueued.error());
    return StoreProblem(enqueued.error());
  }
  return accepted(*enqueued);
}

}  // namespace rebarcell::api
