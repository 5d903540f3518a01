// Planning routes: start a planning job (Idempotency-Key), jobs, plans (ETag), programs,
// approval (If-Match).
#include "api/json_codec.h"
#include "api/planning_job.h"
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

}  // namespace

Response Service::StartPlanning(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["cage"], "/path/cage", problems);
  json body = json::object();
  if (!c.request.body.empty()) {
    body = json::parse(c.request.body, nullptr, false);
    if (body.is_discarded() || !body.is_object()) {
      problems.push_back({"", "the body must be a JSON object (or empty)"});
      body = json::object();
    }
  }
  std::int64_t seed = 0;
  std::optional<std::int64_t> version_id;
  for (auto it = body.begin(); it != body.end(); ++it) {
    const std::string& key = it.key();
    if (key == "seed") {
      if (!it->is_number_unsigned()) problems.push_back({"/seed", "expected an integer >= 0"});
      else seed = it->get<std::int64_t>();
    } else if (key == "cage_version") {
      if (!it->is_number_integer() || it->get<std::int64_t>() <= 0) problems.push_back({"/cage_version", "expected a positive version id"});
      else version_id = it->get<std::int64_t>();
    } else if (key == "threads") {
      if (!it->is_number_unsigned() || it->get<std::int64_t>() < 1 || it->get<std::int64_t>() > 256)
        problems.push_back({"/threads", "expected an integer from 1 to 256"});
    } else {
      problems.push_back({"/" + key, "unknown field; allowed: seed, cage_version, threads"});
    }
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
  auto program = store_.GetProgram(plan->id, *format);
  if (!program) {
    if (program.error().code != storage::ErrorCode::kNotFound) return StoreProblem(program.error());
    return ProblemResponse(501, "exporter-not-available", "Not Implemented",
                           "no " + format_name + " program exists for plan " + std::to_string(*id) +
                               ": the program exporters (JSON program, RAPID, BVBS) are not in this build yet");
  }
  Response r;
  r.set("Content-Type", *format == storage::ProgramFormat::kJson ? "application/json" : "text/plain; charset=utf-8");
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
  auto approval = store_.ApprovePlan(plan->id, plan->content_hash, c.principal.name);
  if (!approval) {
    const auto code = approval.error().code;
    if (code == storage::ErrorCode::kStale || code == storage::ErrorCode::kConflict) {
      auto now = store_.GetPlan(plan->id);
      return stale(now ? *now : *plan, approval.error().message);
    }
    return StoreProblem(approval.error());
  }
  auto updated = store_.GetPlan(plan->id);
  json body{{"approval", ApprovalJson(*approval)}};
  auto r = JsonResponse(200, body);
  if (updated) r.set("ETag", PlanEtag(*updated));
  return r;
}

}  // namespace rebarcell::api
