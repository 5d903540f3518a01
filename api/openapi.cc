#include "api/openapi.h"

#include <nlohmann/json.hpp>

namespace rebarcell::api {

namespace {

using json = nlohmann::ordered_json;

json Ref(const std::string& name) { return json{{"$ref", "#/components/schemas/" + name}}; }

json JsonContent(const json& schema) { return json{{"application/json", {{"schema", schema}}}}; }

json ProblemResponseObject(const std::string& description) {
  return json{{"description", description},
              {"content", {{"application/problem+json", {{"schema", Ref("Problem")}}}}}};
}

json PathParam(const std::string& name, const std::string& description) {
  return json{{"name", name}, {"in", "path"}, {"required", true}, {"description", description},
              {"schema", {{"type", "integer"}, {"minimum", 1}}}};
}

json QueryParam(const std::string& name, const std::string& description, json schema) {
  return json{{"name", name}, {"in", "query"}, {"required", false}, {"description", description}, {"schema", std::move(schema)}};
}

// Adds the statuses shared by every authenticated route.
void AddAuthResponses(json& responses) {
  responses["401"] = ProblemResponseObject("No token, or an unknown or revoked token.");
  responses["403"] = ProblemResponseObject("The token's role (or bound cell) does not allow this.");
  responses["500"] = ProblemResponseObject("Unexpected server error.");
  responses["503"] = ProblemResponseObject("The database is busy or unavailable; retry after Retry-After.");
}

json Operation(const std::string& id, const std::string& summary, const std::vector<std::string>& roles,
               json responses, json parameters = json::array(), json request_body = nullptr) {
  json op{{"operationId", id}, {"summary", summary}};
  if (!roles.empty()) {
    std::string text = "Roles: ";
    for (std::size_t i = 0; i < roles.size(); ++i) text += (i ? ", " : "") + roles[i];
    op["description"] = text + ".";
    op["security"] = json::array({{{"bearer", json::array()}}});
    op["x-roles"] = roles;
    AddAuthResponses(responses);
  } else {
    op["security"] = json::array();
  }
  if (!parameters.empty()) op["parameters"] = std::move(parameters);
  if (!request_body.is_null()) op["requestBody"] = std::move(request_body);
  op["responses"] = std::move(responses);
  return op;
}

json Schemas() {
  json s;
  s["Problem"] = {
      {"type", "object"},
      {"description", "RFC 9457 problem details; `errors` lists every problem found."},
      {"required", {"type", "title", "status", "detail"}},
      {"properties",
       {{"type", {{"type", "string"}, {"format", "uri"}}},
        {"title", {{"type", "string"}}},
        {"status", {{"type", "integer"}}},
        {"detail", {{"type", "string"}}},
        {"errors", {{"type", "array"}, {"items", {{"type", "object"}, {"properties", {{"pointer", {{"type", "string"}, {"description", "JSON pointer into the body, /query/<name>, /headers/<name>, /path/<name>, or an IFC location"}}}, {"detail", {{"type", "string"}}}, {"severity", {{"enum", {"error", "warning"}}}}}}}}}}}}};
  s["CageVersion"] = {{"type", "object"},
                      {"properties",
                       {{"id", {{"type", "integer"}}},
                        {"version", {{"type", "integer"}}},
                        {"content_hash", {{"type", "string"}, {"description", "SHA-256 of the upload"}}},
                        {"media_type", {{"type", "string"}}},
                        {"original_size_bytes", {{"type", "integer"}}},
                        {"bar_count", {{"type", "integer"}}},
                        {"created_at", {{"type", "string"}, {"format", "date-time"}}}}}};
  s["Cage"] = {{"type", "object"},
               {"properties",
                {{"id", {{"type", "integer"}}},
                 {"name", {{"type", "string"}}},
                 {"created_at", {{"type", "string"}, {"format", "date-time"}}},
                 {"latest_version", Ref("CageVersion")},
                 {"versions", {{"type", "array"}, {"items", Ref("CageVersion")}}},
                 {"import_report", {{"type", "object"}, {"description", "format, bar and support counts, warnings; for IFC the importer's full report under `ifc`"}}},
                 {"links", {{"type", "object"}}}}}};
  s["CagePage"] = {{"type", "object"},
                   {"properties",
                    {{"items", {{"type", "array"}, {"items", Ref("Cage")}}},
                     {"next_cursor", {{"type", {"string", "null"}}}},
                     {"links", {{"type", "object"}}}}}};
  s["CageGeometry"] = {
      {"type", "object"},
      {"description", "What the dashboard draws: bar centrelines in the Cage frame (m), X_CellCage, supports, the cell's static geometry."},
      {"properties",
       {{"cage_id", {{"type", "integer"}}},
        {"cage_version", {{"type", "integer"}}},
        {"frame", {{"const", "Cage"}}},
        {"placement", Ref("Pose")},
        {"placement_source", {{"enum", {"given", "default"}}}},
        {"bars", {{"type", "array"}, {"items", {{"type", "object"}, {"properties", {{"id", {{"type", "integer"}}}, {"mark", {{"type", "string"}}}, {"group", {{"type", "string"}}}, {"shape", {{"type", "string"}}}, {"diameter_m", {{"type", "number"}}}, {"length_m", {{"type", "number"}}}, {"ties", {{"type", "integer"}}}, {"centerline_m", {{"type", "array"}, {"items", {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 3}, {"maxItems", 3}}}}}}}}}}},
        {"supports", {{"type", "array"}, {"items", {{"type", "object"}, {"properties", {{"name", {{"type", "string"}}}, {"pose", Ref("Pose")}, {"size_m", {{"type", "array"}, {"items", {{"type", "number"}}}}}}}}}}},
        {"cell", {{"type", {"object", "null"}}, {"description", "the cell description (cells/default.json) when the server loaded one"}}}}}};
  s["Pose"] = {{"type", "object"},
               {"properties", {{"xyz_m", {{"type", "array"}, {"items", {{"type", "number"}}}}}, {"quat_wxyz", {{"type", "array"}, {"items", {{"type", "number"}}}}}}}};
  s["Twin"] = {{"type", "object"},
               {"properties",
                {{"cage_id", {{"type", "integer"}}},
                 {"cage_version", {{"type", "integer"}}},
                 {"as_of_seq", {{"type", "integer"}}},
                 {"summary", {{"type", "object"}}},
                 {"bars", {{"type", "array"}, {"items", {{"type", "object"}, {"properties", {{"bar", {{"type", "integer"}}}, {"state", {{"enum", {"planned", "approved", "requested", "picked", "placed", "tying", "tied", "failed"}}}}, {"ties_done", {{"type", "integer"}}}, {"ties_total", {{"type", "integer"}}}, {"failure_reason", {{"type", "string"}}}}}}}}},
                 {"execution", {{"oneOf", {Ref("Execution"), {{"type", "null"}}}}}}}}};
  s["Job"] = {{"type", "object"},
              {"properties",
               {{"id", {{"type", "integer"}}},
                {"kind", {{"type", "string"}}},
                {"state", {{"enum", {"queued", "running", "succeeded", "failed", "cancelled"}}}},
                {"cage_id", {{"type", {"integer", "null"}}}},
                {"params", {{"type", "object"}}},
                {"attempts", {{"type", "integer"}}},
                {"max_attempts", {{"type", "integer"}}},
                {"cancel_requested", {{"type", "boolean"}}},
                {"progress", {{"type", "object"}, {"properties", {{"done", {{"type", "integer"}}}, {"total", {{"type", "integer"}}}, {"note", {{"type", "string"}}}}}}},
                {"plan_id", {{"type", {"integer", "null"}}}},
                {"error", {{"type", {"string", "null"}}}},
                {"created_at", {{"type", "string"}}},
                {"updated_at", {{"type", "string"}}},
                {"started_at", {{"type", {"string", "null"}}}},
                {"finished_at", {{"type", {"string", "null"}}}}}}};
  s["StartPlanning"] = {{"type", "object"},
                        {"additionalProperties", false},
                        {"properties", {{"seed", {{"type", "integer"}, {"minimum", 0}}}, {"cage_version", {{"type", "integer"}, {"minimum", 1}}}, {"threads", {{"type", "integer"}, {"minimum", 1}, {"maximum", 256}}}}}};
  s["Approval"] = {{"type", "object"},
                   {"properties", {{"id", {{"type", "integer"}}}, {"plan_id", {{"type", "integer"}}}, {"plan_hash", {{"type", "string"}}}, {"approved_by", {{"type", "string"}}}, {"approved_at", {{"type", "string"}}}}}};
  s["Plan"] = {{"type", "object"},
               {"properties",
                {{"id", {{"type", "integer"}}},
                 {"cage_id", {{"type", "integer"}}},
                 {"cage_version", {{"type", "integer"}}},
                 {"job_id", {{"type", {"integer", "null"}}}},
                 {"content_hash", {{"type", "string"}}},
                 {"created_at", {{"type", "string"}}},
                 {"approval", {{"oneOf", {Ref("Approval"), {{"type", "null"}}}}}},
                 {"report", {{"type", "object"}}},
                 {"document", {{"type", "object"}}}}}};
  s["PlanSummary"] = {{"type", "object"},
                      {"description", "A plan as the plan list of a cage shows it (no document, no report); bars_* and verified as its report states them."},
                      {"properties",
                       {{"id", {{"type", "integer"}}},
                        {"cage_id", {{"type", "integer"}}},
                        {"cage_version", {{"type", "integer"}}},
                        {"job_id", {{"type", {"integer", "null"}}}},
                        {"created_at", {{"type", "string"}, {"format", "date-time"}}},
                        {"content_hash", {{"type", "string"}, {"description", "SHA-256 of the plan document (the ETag of GET /plans/{id} before approval)"}}},
                        {"bars_total", {{"type", {"integer", "null"}}}},
                        {"bars_planned", {{"type", {"integer", "null"}}}},
                        {"bars_failed", {{"type", {"integer", "null"}}}},
                        {"verified", {{"type", "boolean"}}},
                        {"approved", {{"type", "boolean"}}},
                        {"approval", {{"oneOf", {Ref("Approval"), {{"type", "null"}}}}}},
                        {"replans_execution_id", {{"type", {"integer", "null"}}, {"description", "set for a replan: the execution whose rest it plans"}}},
                        {"links", {{"type", "object"}, {"properties", {{"self", {{"type", "string"}}}, {"job", {{"type", "string"}}}}}}}}}};
  s["PlanPage"] = {{"type", "object"},
                   {"properties",
                    {{"items", {{"type", "array"}, {"items", Ref("PlanSummary")}}},
                     {"next_cursor", {{"type", {"string", "null"}}}},
                     {"links", {{"type", "object"}, {"properties", {{"next", {{"type", "string"}}}}}}}}}};
  s["Program"] = {{"type", "object"},
                  {"properties", {{"program_id", {{"type", "integer"}}}, {"plan_id", {{"type", "integer"}}}, {"format", {{"enum", {"json", "rapid", "bvbs"}}}}, {"content_hash", {{"type", "string"}, {"description", "SHA-256 (hex) of the program's bytes as GET links.program serves them"}}}, {"links", {{"type", "object"}, {"properties", {{"program", {{"type", "string"}}}}}}}, {"content", {{"description", "json and rapid: the stored JSON spliced in unchanged; bvbs: the text as a JSON string; absent with content=none"}}}}}};
  s["StartExecution"] = {{"type", "object"},
                         {"required", {"program_id"}},
                         {"additionalProperties", false},
                         {"properties", {{"program_id", {{"type", "integer"}, {"minimum", 1}}}, {"cell", {{"type", "string"}}}}}};
  s["Execution"] = {{"type", "object"},
                    {"properties",
                     {{"id", {{"type", "integer"}}},
                      {"program_id", {{"type", "integer"}}},
                      {"plan_id", {{"type", "integer"}}},
                      {"cage_version", {{"type", "integer"}}},
                      {"cell_id", {{"type", "integer"}}},
                      {"state", {{"enum", {"running", "paused", "succeeded", "failed", "cancelled"}}}},
                      {"last_cell_seq", {{"type", "integer"}}},
                      {"error", {{"type", {"string", "null"}}}},
                      {"started_at", {{"type", "string"}}},
                      {"finished_at", {{"type", {"string", "null"}}}},
                      {"accepted_at", {{"type", {"string", "null"}}, {"description", "when the cell sent program_accepted"}}},
                      {"pause", {{"oneOf", {Ref("ExecutionPause"), {{"type", "null"}}}}, {"description", "set exactly while paused"}}},
                      {"superseded_by_plan_id", {{"type", {"integer", "null"}}, {"description", "the approved replan that ended this execution"}}}}}};
  s["ExecutionPause"] = {{"type", "object"},
                         {"description", "What paused the execution and where (docs/api.md, Cell events)."},
                         {"properties",
                          {{"kind", {{"enum", {"tie_failed", "fault", "estop"}}}},
                           {"cell_seq", {{"type", "integer"}}},
                           {"bar", {{"type", {"integer", "null"}}}},
                           {"tie", {{"type", {"integer", "null"}}}},
                           {"message", {{"type", "string"}}},
                           {"at", {{"type", "string"}}}}}};
  s["CellEvent"] = {{"type", "object"},
                    {"required", {"cell_seq", "kind"}},
                    {"additionalProperties", false},
                    {"properties",
                     {{"cell_seq", {{"type", "integer"}, {"minimum", 1}, {"description", "the cell's own sequence number; a resend with a known cell_seq is acknowledged and not applied again"}}},
                      {"kind", {{"enum", {"program_accepted", "bar_requested", "bar_picked", "bar_placed", "tie_made", "tie_failed", "bar_done",
                                          "fault", "estop", "resumed", "program_complete", "program_failed",
                                          "bar_failed", "tie_done", "bar_tied", "execution_succeeded", "execution_failed"}},
                                {"description", "docs/api.md, Cell events: which fields each kind needs; tie_done, bar_tied, execution_succeeded, execution_failed are older names of tie_made, bar_done, program_complete, program_failed"}}},
                      {"bar", {{"type", "integer"}, {"minimum", 0}, {"description", "required for bar events; optional for fault and estop; not allowed otherwise"}}},
                      {"tie", {{"type", "integer"}, {"minimum", 0}, {"description", "required for tie_made and tie_failed; optional for fault and estop"}}},
                      {"message", {{"type", "string"}, {"minLength", 1}, {"maxLength", 1000}, {"description", "required for tie_failed, fault, bar_failed, program_failed"}}},
                      {"reason", {{"type", "string"}, {"minLength", 1}, {"maxLength", 1000}, {"description", "another name for message"}}},
                      {"payload", {}}}}};
  s["EventBatch"] = {{"type", "object"},
                     {"required", {"events"}},
                     {"properties", {{"events", {{"type", "array"}, {"minItems", 1}, {"maxItems", 1000}, {"items", Ref("CellEvent")}}}}}};
  s["IngestResult"] = {{"type", "object"},
                       {"properties", {{"applied", {{"type", "array"}, {"items", {{"type", "integer"}}}}}, {"duplicates", {{"type", "array"}, {"items", {{"type", "integer"}}}}}, {"notes", {{"type", "array"}, {"description", "applied events the twin ignored, and why (a tie_made for a tie already made)"}, {"items", {{"type", "object"}, {"properties", {{"cell_seq", {{"type", "integer"}}}, {"note", {{"type", "string"}}}}}}}}}, {"last_event_seq", {{"type", {"integer", "null"}}}}}}};
  s["Health"] = {{"type", "object"},
                 {"properties", {{"status", {{"const", "ok"}}}, {"version", {{"type", "string"}}}, {"schema_version", {{"type", "integer"}}}, {"last_event_seq", {{"type", "integer"}}}, {"dev_open", {{"type", "boolean"}}}}}};
  s["JobProgressEvent"] = {
      {"type", "object"},
      {"description", "data of a stream message with topic job and type job.progress (docs/api.md, Stream events): every bar of a job is in exactly one progress event's bars_finished; the last progress event precedes the job's terminal event."},
      {"properties",
       {{"type", {{"const", "job.progress"}}},
        {"job_id", {{"type", "integer"}}},
        {"cage_id", {{"type", "integer"}}},
        {"done", {{"type", "integer"}, {"description", "bars finished (planned or failed)"}}},
        {"total", {{"type", "integer"}}},
        {"note", {{"type", "string"}, {"description", "the mark of the bar finished last"}}},
        {"bars_finished", {{"type", "array"}, {"description", "the bars finished since the previous job.progress event of the job"},
                           {"items", {{"type", "object"},
                                      {"properties", {{"bar", {{"type", "integer"}, {"description", "bar id"}}},
                                                      {"mark", {{"type", "string"}}},
                                                      {"status", {{"type", "string"}, {"description", "success, or the plan report's failure status (no_place_configuration, ...)"}}},
                                                      {"message", {{"type", "string"}, {"description", "the report's reason for a failed bar; empty for a planned one"}}},
                                                      {"reused", {{"type", "boolean"}, {"description", "planned by path reuse (report: reused_from)"}}}}}}}}}}}};
  s["StreamEvent"] = {{"type", "object"},
                      {"description", "One WebSocket text message per event."},
                      {"properties", {{"seq", {{"type", "integer"}}}, {"topic", {{"enum", {"cage", "job", "plan", "execution", "twin"}}}}, {"entity", {{"type", "string"}}}, {"time", {{"type", "string"}}}, {"data", {}}}}};
  return s;
}

}  // namespace

std::string OpenApiDocument() {
  json paths = json::object();
  const json cage_id = PathParam("cage", "cage id");
  const std::vector<std::string> readers = {"viewer", "engineer"};
  const std::vector<std::string> engineers = {"engineer"};
  const std::vector<std::string> cells = {"cell"};

  paths["/healthz"]["get"] = Operation(
      "getHealth", "Liveness and database check.", {},
      {{"200", {{"description", "Healthy."}, {"content", JsonContent(Ref("Health"))}}},
       {"503", ProblemResponseObject("The database does not answer.")}});
  paths["/metrics"]["get"] = Operation(
      "getMetrics", "Prometheus metrics (text exposition format 0.0.4).", {},
      {{"200", {{"description", "Metrics: requests, latencies, jobs by state, planning time, streams."},
                {"content", {{"text/plain", {{"schema", {{"type", "string"}}}}}}}}}});
  paths["/api/v1/openapi.json"]["get"] = Operation(
      "getOpenApi", "This document.", {},
      {{"200", {{"description", "OpenAPI 3.1 document."}, {"content", JsonContent({{"type", "object"}})}}}});

  paths["/api/v1/session"]["get"] = Operation(
      "getSession", "Who the token is: role, bound cell, dev-open.", {"viewer", "engineer", "cell"},
      {{"200", {{"description", "The caller."}, {"content", JsonContent({{"type", "object"}, {"properties", {{"role", {{"enum", {"viewer", "engineer", "cell"}}}}, {"name", {{"type", "string"}}}, {"dev_open", {{"type", "boolean"}}}, {"cell_id", {{"type", {"integer", "null"}}}}}}})}}}});
  paths["/api/v1/cells/{cell}"]["get"] = Operation(
      "getCell", "The cell description (cells/default.json) the server loaded.", readers,
      {{"200", {{"description", "The cell JSON document."}, {"content", JsonContent({{"type", "object"}})}}},
       {"404", ProblemResponseObject("No cell description is loaded, or the name is not 'default'.")}},
      json::array({{{"name", "cell"}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}}}}}));
  paths["/api/v1/cages"]["post"] = Operation(
      "createCage", "Upload a cage (cage JSON v1 or IFC, by Content-Type); returns it with its import report.", engineers,
      {{"201", {{"description", "Stored (after commit). Location: the new cage."}, {"content", JsonContent(Ref("Cage"))}}},
       {"400", ProblemResponseObject("Bad query parameter or empty body.")},
       {"413", ProblemResponseObject("The upload exceeds 64 MiB.")},
       {"415", ProblemResponseObject("Content-Type is neither cage JSON nor IFC.")},
       {"422", ProblemResponseObject("The file has errors; every problem is listed with its JSON pointer or IFC line and #id.")},
       {"501", ProblemResponseObject("The reader for this format is not in this build.")}},
      json::array({QueryParam("name", "cage name (default: from the file)", {{"type", "string"}, {"minLength", 1}, {"maxLength", 256}})}),
      json{{"required", true},
           {"content",
            {{"application/json",
              {{"schema", {{"type", "object"}, {"description", "cage JSON v1 (api/schemas/cage.schema.json)"}}}}},
             {"model/ifc", {{"schema", {{"type", "string"}, {"description", "IFC STEP file"}}}}}}}});
  paths["/api/v1/cages"]["get"] = Operation(
      "listCages", "List cages, newest first, with cursor pagination.", readers,
      {{"200", {{"description", "One page."}, {"content", JsonContent(Ref("CagePage"))}}},
       {"400", ProblemResponseObject("Bad limit or cursor.")}},
      json::array({QueryParam("limit", "page size", {{"type", "integer"}, {"minimum", 1}, {"maximum", 1000}, {"default", 50}}),
                   QueryParam("cursor", "next_cursor of the previous page", {{"type", "string"}})}));
  paths["/api/v1/cages/{cage}"]["get"] = Operation(
      "getCage", "One cage with its versions and import report.", readers,
      {{"200", {{"description", "The cage."}, {"content", JsonContent(Ref("Cage"))}}},
       {"400", ProblemResponseObject("The id is not a positive integer.")},
       {"404", ProblemResponseObject("No such cage.")}},
      json::array({cage_id}));
  paths["/api/v1/cages/{cage}"]["delete"] = Operation(
      "deleteCage", "Delete a cage with its versions, unapproved plans and finished jobs.", engineers,
      {{"204", {{"description", "Deleted."}}},
       {"400", ProblemResponseObject("The id is not a positive integer.")},
       {"404", ProblemResponseObject("No such cage.")},
       {"409", ProblemResponseObject("An approved plan or a queued/running job depends on it; the detail names it.")}},
      json::array({cage_id}));
  paths["/api/v1/cages/{cage}/geometry"]["get"] = Operation(
      "getCageGeometry", "3D geometry for the dashboard: sampled bar centrelines with diameter, group and mark; supports; the cell's static geometry.", readers,
      {{"200", {{"description", "Geometry of the latest version."}, {"content", JsonContent(Ref("CageGeometry"))}}},
       {"400", ProblemResponseObject("The id is not a positive integer.")},
       {"404", ProblemResponseObject("No such cage.")},
       {"422", ProblemResponseObject("The stored cage document cannot be read.")}},
      json::array({cage_id}));
  paths["/api/v1/cages/{cage}/twin"]["get"] = Operation(
      "getTwin", "The digital twin of the latest version: per-bar status, ties made, current execution.", readers,
      {{"200", {{"description", "The twin; ETag changes with every event."}, {"content", JsonContent(Ref("Twin"))}}},
       {"304", {{"description", "If-None-Match matched: unchanged."}}},
       {"400", ProblemResponseObject("The id is not a positive integer.")},
       {"404", ProblemResponseObject("No such cage.")}},
      json::array({cage_id}));
  paths["/api/v1/cages/{cage}/plans"]["get"] = Operation(
      "listPlans", "The plans of a cage (every version), newest first, with cursor pagination: id, created, job, bars planned/failed, verified, approved, content hash.", readers,
      {{"200", {{"description", "One page."}, {"content", JsonContent(Ref("PlanPage"))}}},
       {"400", ProblemResponseObject("Bad id, limit or cursor.")},
       {"404", ProblemResponseObject("No such cage.")}},
      json::array({cage_id,
                   QueryParam("limit", "page size", {{"type", "integer"}, {"minimum", 1}, {"maximum", 1000}, {"default", 50}}),
                   QueryParam("cursor", "next_cursor of the previous page", {{"type", "string"}})}));
  paths["/api/v1/cages/{cage}/plans"]["post"] = Operation(
      "startPlanning", "Start a planning job for the cage (Idempotency-Key honoured).", engineers,
      {{"202", {{"description", "The job (queued, or the earlier job for a replayed Idempotency-Key: Idempotent-Replayed: true)."}, {"content", JsonContent(Ref("Job"))}}},
       {"400", ProblemResponseObject("Bad body or header; every problem listed.")},
       {"404", ProblemResponseObject("No such cage or version.")},
       {"409", ProblemResponseObject("Conflict in the store.")},
       {"422", ProblemResponseObject("The Idempotency-Key was used for a different request.")}},
      json::array({cage_id, {{"name", "Idempotency-Key"}, {"in", "header"}, {"required", false}, {"schema", {{"type", "string"}, {"maxLength", 255}}}}}),
      {{"required", false}, {"content", JsonContent(Ref("StartPlanning"))}});
  paths["/api/v1/jobs/{job}"]["get"] = Operation(
      "getJob", "A job: state, attempts, progress, error, plan.", readers,
      {{"200", {{"description", "The job."}, {"content", JsonContent(Ref("Job"))}}},
       {"400", ProblemResponseObject("The id is not a positive integer.")},
       {"404", ProblemResponseObject("No such job.")}},
      json::array({PathParam("job", "job id")}));
  paths["/api/v1/jobs/{job}"]["delete"] = Operation(
      "cancelJob", "Cancel a job: a queued job at once, a running one at its next check.", engineers,
      {{"200", {{"description", "The job after the request (cancelled, or cancel_requested)."}, {"content", JsonContent(Ref("Job"))}}},
       {"400", ProblemResponseObject("The id is not a positive integer.")},
       {"404", ProblemResponseObject("No such job.")},
       {"409", ProblemResponseObject("The job already finished.")}},
      json::array({PathParam("job", "job id")}));
  paths["/api/v1/plans/{plan}"]["get"] = Operation(
      "getPlan", "An immutable plan with its report and approval; ETag for approval.", readers,
      {{"200", {{"description", "The plan; ETag header."}, {"content", JsonContent(Ref("Plan"))}}},
       {"304", {{"description", "If-None-Match matched."}}},
       {"400", ProblemResponseObject("The id is not a positive integer.")},
       {"404", ProblemResponseObject("No such plan.")}},
      json::array({PathParam("plan", "plan id")}));
  paths["/api/v1/plans/{plan}/program"]["get"] = Operation(
      "getProgram", "The plan's program in one format, byte for byte as stored at approval (its SHA-256 is the ETag and next-program's content_hash).", {"viewer", "engineer", "cell"},
      {{"200", {{"description", "The program stored at approval: json = program JSON; rapid = a JSON bundle {format: rebarcell.rapid-bundle, files: [{task, file_name, text}]}; bvbs = BVBS text."}, {"content", {{"application/json", {{"schema", {{"type", "object"}}}}}, {"text/plain", {{"schema", {{"type", "string"}}}}}}}}},
       {"400", ProblemResponseObject("Unknown format, or the id is not a positive integer.")},
       {"404", ProblemResponseObject("No such plan, or (a plan approved by an older server) no program stored in that format.")},
       {"409", ProblemResponseObject("The plan is not approved: programs are generated and stored when it is approved.")}},
      json::array({PathParam("plan", "plan id"), QueryParam("format", "program format", {{"enum", {"json", "rapid", "bvbs"}}, {"default", "json"}})}));
  paths["/api/v1/plans/{plan}/approve"]["post"] = Operation(
      "approvePlan", "Approve a plan; If-Match with its ETag is required.", engineers,
      {{"200", {{"description", "Approved (after commit) together with its programs in all three formats (json, rapid, bvbs); the new ETag."}, {"content", JsonContent({{"type", "object"}, {"properties", {{"approval", Ref("Approval")}, {"programs", {{"type", "object"}, {"description", "per format: content_hash and href"}}}}}})}}},
       {"400", ProblemResponseObject("The id is not a positive integer.")},
       {"404", ProblemResponseObject("No such plan.")},
       {"409", ProblemResponseObject("The plan is not verified (some bar did not plan or failed the verifier; the detail names the first); or it is a replan whose execution is no longer paused or failed (it was resumed or superseded).")},
       {"422", ProblemResponseObject("The programs cannot be generated (an exporter refused the plan: e.g. made for another cell or cage, a joint outside the cell's limits); every problem listed; nothing approved, nothing stored.")},
       {"412", ProblemResponseObject("Stale If-Match: the body says who approved it and when, and the current ETag.")},
       {"428", ProblemResponseObject("If-Match is missing.")}},
      json::array({PathParam("plan", "plan id"), {{"name", "If-Match"}, {"in", "header"}, {"required", true}, {"schema", {{"type", "string"}}}}}));
  paths["/api/v1/cells/{cell}/next-program"]["get"] = Operation(
      "getNextProgram", "Long-poll for the cell's next approved program (cell role, own cell only).", cells,
      {{"200", {{"description", "The next program."}, {"content", JsonContent(Ref("Program"))}}},
       {"204", {{"description", "None within `wait` seconds."}}},
       {"400", ProblemResponseObject("Bad wait, format or content.")},
       {"404", ProblemResponseObject("No such cell.")}},
      json::array({{{"name", "cell"}, {"in", "path"}, {"required", true}, {"description", "cell name"}, {"schema", {{"type", "string"}}}},
                   QueryParam("wait", "seconds to wait for a program", {{"type", "integer"}, {"minimum", 0}, {"maximum", 60}, {"default", 0}}),
                   QueryParam("format", "program format", {{"enum", {"json", "rapid", "bvbs"}}, {"default", "json"}}),
                   QueryParam("content", "inline: the program is embedded as `content`; none: only content_hash and links.program (download the exact bytes from there, once)",
                              {{"enum", {"inline", "none"}}, {"default", "inline"}})}));
  paths["/api/v1/executions"]["post"] = Operation(
      "startExecution", "Start executing an approved program on the token's cell.", cells,
      {{"201", {{"description", "Started (after commit)."}, {"content", JsonContent(Ref("Execution"))}}},
       {"400", ProblemResponseObject("Bad body; every problem listed.")},
       {"404", ProblemResponseObject("No such program or cell.")},
       {"409", ProblemResponseObject("The plan is not approved, or the cell runs (or has paused) another execution: then the body has running_execution (its id), running_execution_state, running_program_id, running_plan_id.")},
       {"422", ProblemResponseObject("The store refused a value.")}},
      json::array(), {{"required", true}, {"content", JsonContent(Ref("StartExecution"))}});
  paths["/api/v1/executions/{execution}"]["get"] = Operation(
      "getExecution", "An execution (a cell token sees only its own cell's).", {"viewer", "engineer", "cell"},
      {{"200", {{"description", "The execution."}, {"content", JsonContent(Ref("Execution"))}}},
       {"400", ProblemResponseObject("The id is not a positive integer.")},
       {"404", ProblemResponseObject("No such execution.")}},
      json::array({PathParam("execution", "execution id")}));
  paths["/api/v1/executions/{execution}/events"]["post"] = Operation(
      "postExecutionEvents", "A batch of cell events (each with the cell's own seq); resends are acknowledged, not applied twice.", cells,
      {{"200", {{"description", "Applied (after commit) and duplicates."}, {"content", JsonContent(Ref("IngestResult"))}}},
       {"400", ProblemResponseObject("Invalid events; every problem listed with its pointer; none applied.")},
       {"404", ProblemResponseObject("No such execution.")},
       {"409", ProblemResponseObject("A resent cell_seq differs from the first, or the execution is finished.")},
       {"422", ProblemResponseObject("The twin refused an event (unknown bar, transition not allowed).")}},
      json::array({PathParam("execution", "execution id")}), {{"required", true}, {"content", JsonContent(Ref("EventBatch"))}});
  paths["/api/v1/executions/{execution}/replan"]["post"] = Operation(
      "replanExecution", "Replan the rest of a paused or failed execution: a planning job for the bars not yet tied, with every other bar standing.", engineers,
      {{"202", {{"description", "The planning job (params.replan: execution_id, bars, flagged); for a replayed Idempotency-Key (same execution, same body) the earlier job, with Idempotent-Replayed: true."}, {"content", JsonContent(Ref("Job"))}}},
       {"400", ProblemResponseObject("Bad id, body or Idempotency-Key; every problem listed.")},
       {"404", ProblemResponseObject("No such execution.")},
       {"409", ProblemResponseObject("The execution is running, succeeded or cancelled, or every bar of it is tied.")},
       {"422", ProblemResponseObject("The Idempotency-Key was used for a different request.")}},
      json::array({PathParam("execution", "execution id"), {{"name", "Idempotency-Key"}, {"in", "header"}, {"required", false}, {"schema", {{"type", "string"}, {"maxLength", 255}}}}}),
      {{"required", false}, {"content", JsonContent({{"type", "object"}, {"additionalProperties", false}, {"properties", {{"seed", {{"type", "integer"}, {"minimum", 0}}}, {"threads", {{"type", "integer"}, {"minimum", 1}, {"maximum", 256}}}}}})}});
  paths["/api/v1/stream"]["get"] = Operation(
      "openStream", "WebSocket event stream: every event after `after` from the database, then live; no gap, no duplicate.", readers,
      {{"101", {{"description", "Switching to WebSocket; text messages are StreamEvent objects."}, {"content", JsonContent(Ref("StreamEvent"))}}},
       {"400", ProblemResponseObject("Bad after or topics.")},
       {"426", ProblemResponseObject("Not a WebSocket upgrade request.")}},
      json::array({QueryParam("after", "resume after this seq (default: live only)", {{"type", "integer"}, {"minimum", 0}}),
                   QueryParam("topics", "comma-separated topics", {{"type", "string"}, {"example", "job,twin"}}),
                   QueryParam("access_token", "bearer token (browsers cannot set headers on WebSocket)", {{"type", "string"}})}));

  json doc;
  doc["openapi"] = "3.1.0";
  doc["info"] = {{"title", "rebarcell API"}, {"version", "1.0.0"},
                 {"description", "Planning service for a robotized rebar-cage cell. Errors are RFC 9457 problem+json. See docs/api.md."}};
  doc["servers"] = json::array({{{"url", "/"}}});
  doc["paths"] = std::move(paths);
  doc["components"] = {{"schemas", Schemas()},
                       {"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}, {"description", "rebarcell-server token create --role viewer|engineer|cell"}}}}}};
  return doc.dump(2);
}

}  // namespace rebarcell::api
