// Cage routes: upload (cage JSON or IFC), list, get, geometry for the dashboard, delete, twin.
#include <algorithm>
#include <charconv>
#include <map>

#include "api/json_codec.h"
#include "api/service.h"
#include "api/service_internal.h"
#include "core/formats/problem.h"
#include "core/model/cage.h"
#include "core/formats/cage_json.h"
#include "core/formats/cell_json.h"
#include "core/formats/ifc_import.h"
#include "core/kinematics/cell_model.h"

namespace rebarcell::api {

using namespace internal;

namespace {

json VersionJson(const storage::CageVersion& v) {
  return json{{"id", v.id.value()},
              {"version", v.version},
              {"content_hash", v.content_hash},
              {"media_type", v.media_type},
              {"original_size_bytes", v.original_size},
              {"bar_count", v.bar_count},
              {"created_at", FormatTime(v.created_at)}};
}

json CageJson(const storage::Cage& c, bool with_report) {
  const std::string self = "/api/v1/cages/" + std::to_string(c.id.value());
  json j{{"id", c.id.value()},
         {"name", c.name},
         {"created_at", FormatTime(c.created_at)},
         {"latest_version", VersionJson(c.latest)},
         {"links",
          {{"self", self}, {"geometry", self + "/geometry"}, {"twin", self + "/twin"}, {"plans", self + "/plans"}}}};
  if (with_report) j["import_report"] = ParsedOrString(c.latest.import_report);
  return j;
}

std::string MediaType(const Request& request) {
  auto h = request.header("Content-Type");
  if (!h) return "";
  std::string v(h->substr(0, h->find(';')));
  while (!v.empty() && v.back() == ' ') v.pop_back();
  while (!v.empty() && v.front() == ' ') v.erase(v.begin());
  std::transform(v.begin(), v.end(), v.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return v;
}

bool IsCageJsonType(const std::string& t) {
  return t == "application/json" || t == "application/vnd.rebarcell.cage+json";
}
bool IsIfcType(const std::string& t) {
  return t == "model/ifc" || t == "application/ifc" || t == "application/x-step" || t == "application/p21";
}

std::vector<FieldProblem> ToFieldProblems(const std::vector<formats::Problem>& problems) {
  std::vector<FieldProblem> out;
  for (const auto& p : problems) {
    out.push_back({p.where, p.message, p.severity == formats::Severity::kError ? "error" : "warning"});
  }
  return out;
}

json ProblemsJson(const std::vector<formats::Problem>& problems) {
  json list = json::array();
  for (const auto& p : problems) {
    list.push_back({{"where", p.where},
                    {"severity", p.severity == formats::Severity::kError ? "error" : "warning"},
                    {"message", p.message}});
  }
  return list;
}

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

[[maybe_unused]] json PoseJson(const geometry::RigidTransform& X) {
  const auto q = X.quaternion_wxyz();
  return json{{"xyz_m", Vec(X.translation())}, {"quat_wxyz", json::array({q[0], q[1], q[2], q[3]})}};
}

}  // namespace

Response Service::CreateCage(Context& c) {
  const std::string type = MediaType(c.request);
  std::vector<FieldProblem> problems;
  std::optional<std::string> name = c.Query("name");
  if (name && (name->empty() || name->size() > 256)) {
    problems.push_back({"/query/name", "a cage name has 1 to 256 characters"});
  }
  if (!problems.empty()) return ValidationProblem(problems);
  if (!IsCageJsonType(type) && !IsIfcType(type)) {
    return ProblemResponse(415, "unsupported-media-type", "Unsupported Media Type",
                           "upload a cage as application/json (cage JSON v1) or model/ifc (IFC STEP); got '" +
                               type.substr(0, 100) + "'");
  }
  if (c.request.body.empty()) {
    return ValidationProblem({{"", "the request body is empty: send the cage file"}}, "empty upload");
  }
  std::optional<model::Cage> cage;
  std::vector<formats::Problem> found;
  std::string format;
  std::string ifc_report;
  if (IsCageJsonType(type)) {
    format = "cage-json";
    auto read = formats::ReadCageJson(c.request.body);
    cage = std::move(read.cage);
    found = std::move(read.problems);
  } else {
    format = "ifc";
    auto imported = formats::ImportIfc(c.request.body, name ? *name : "upload.ifc");
    cage = std::move(imported.cage);
    found = std::move(imported.problems);
    ifc_report = formats::WriteIfcImportReportJson(imported.report, found);
  }
  if (!cage || formats::HasErrors(found)) {
    return ProblemResponse(422, "invalid-cage", "Unprocessable Content",
                           "the " + format + " upload has " + std::to_string(found.size()) +
                               " problem(s); nothing was stored",
                           ToFieldProblems(found));
  }
  storage::NewCageVersion version;
  version.media_type = type;
  version.original = c.request.body;
  version.cage_document = formats::WriteCageJson(*cage);
  version.bar_count = static_cast<int>(cage->bars.size());
  version.import_report = json{{"format", format},
                               {"bars", cage->bars.size()},
                               {"supports", cage->supports.size()},
                               {"has_supplementary", cage->supplementary.has_value()},
                               {"total_length_m", cage->total_length_m()},
                               {"total_mass_kg", cage->total_mass_kg()},
                               {"problems", ProblemsJson(found)}}
                              .dump();
  if (!ifc_report.empty() && json::accept(ifc_report)) {
    json report = json::parse(version.import_report);
    report["ifc"] = json::parse(ifc_report);
    version.import_report = report.dump();
  }
  const std::string cage_name = name ? *name : (cage->name.empty() ? "unnamed cage" : cage->name);
  auto created = store_.CreateCage(cage_name, version);
  if (!created) return StoreProblem(created.error());
  auto r = JsonResponse(201, CageJson(*created, true));
  r.set("Location", "/api/v1/cages/" + std::to_string(created->id.value()));
  return r;
}

Response Service::ListCages(Context& c) {
  std::vector<FieldProblem> problems;
  int limit = 50;
  if (auto l = c.Query("limit")) {
    auto [p, ec] = std::from_chars(l->data(), l->data() + l->size(), limit);
    if (ec != std::errc() || p != l->data() + l->size() || limit < 1 || limit > 1000) {
      problems.push_back({"/query/limit", "expected an integer from 1 to 1000, got '" + l->substr(0, 64) + "'"});
    }
  }
  std::optional<storage::CageId> cursor;
  if (auto cur = c.Query("cursor")) {
    if (auto id = ParseId(*cur, "/query/cursor", problems)) cursor = storage::CageId(*id);
  }
  if (!problems.empty()) return ValidationProblem(problems);
  auto page = store_.ListCages(cursor, limit);
  if (!page) return StoreProblem(page.error());
  json items = json::array();
  for (const auto& cage : page->items) items.push_back(CageJson(cage, false));
  json body{{"items", std::move(items)}};
  if (page->next_cursor) {
    const auto next = std::to_string(page->next_cursor->value());
    body["next_cursor"] = next;
    body["links"] = {{"next", "/api/v1/cages?cursor=" + next + "&limit=" + std::to_string(limit)}};
  } else {
    body["next_cursor"] = nullptr;
  }
  return JsonResponse(200, body);
}

Response Service::GetCage(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["cage"], "/path/cage", problems);
  if (!id) return ValidationProblem(problems);
  auto cage = store_.GetCage(storage::CageId(*id));
  if (!cage) return StoreProblem(cage.error());
  json body = CageJson(*cage, true);
  if (auto versions = store_.ListCageVersions(cage->id)) {
    json list = json::array();
    for (const auto& v : *versions) list.push_back(VersionJson(v));
    body["versions"] = std::move(list);
  }
  return JsonResponse(200, body);
}

Response Service::DeleteCage(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["cage"], "/path/cage", problems);
  if (!id) return ValidationProblem(problems);
  auto done = store_.DeleteCage(storage::CageId(*id));
  if (!done) return StoreProblem(done.error());
  Response r;
  r.status = 204;
  return r;
}

Response Service::GetCageGeometry(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["cage"], "/path/cage", problems);
  if (!id) return ValidationProblem(problems);
  auto cage = store_.GetCage(storage::CageId(*id));
  if (!cage) return StoreProblem(cage.error());
  const auto version = cage->latest.id.value();
  {
    std::lock_guard lock(cache_mutex_);
    auto it = geometry_cache_.find(version);
    if (it != geometry_cache_.end()) return JsonResponse(200, *it->second);
  }
  auto content = store_.GetCageContent(cage->latest.id);
  if (!content) return StoreProblem(content.error());
  auto read = formats::ReadCageJson(content->cage_document);
  if (!read.cage) {
    return ProblemResponse(422, "invalid-cage", "Unprocessable Content",
                           "the stored cage document of version " + std::to_string(version) +
                               " no longer reads as cage JSON",
                           ToFieldProblems(read.problems));
  }
  const model::Cage& m = *read.cage;
  // The cage's own pose in the cell, else the default placement on the build table
  // (ARCHITECTURE.md §3: lowest bar a spacer height above the table, centred, longest extent
  // along x), from the loaded cell description. A BIM export is in site coordinates, so a fixed
  // offset would put it kilometres away.
  const bool given = m.X_CellCage.has_value();
  geometry::RigidTransform X_CellCage;
  std::string placement_source = "given";
  if (given) {
    X_CellCage = *m.X_CellCage;
  } else if (auto cell = formats::ReadCellJson(options_.cell_document); cell.cell && !m.bars.empty()) {
    X_CellCage = kinematics::DefaultCagePlacement(kinematics::CellModel(*cell.cell), m);
    placement_source = "default";
  } else {
    placement_source = "none";
  }
  // Ties made on each bar, from the cage's tie instructions (absent without supplementary data).
  std::map<std::int64_t, int> ties;
  if (m.supplementary) {
    for (const auto& ti : m.supplementary->tie_instructions)
      ties[ti.bar.value()] = static_cast<int>(ti.tie_order.size());
  }
  json bars = json::array();
  for (const auto& bar : m.bars) {
    json points = json::array();
    for (const auto& p : bar.SampledCenterline_Cage().points) points.push_back(Vec(p));
    bars.push_back({{"id", bar.id.value()},
                    {"mark", bar.mark},
                    {"group", bar.group},
                    {"shape", std::string(model::ToString(bar.shape))},
                    {"diameter_m", bar.diameter_m},
                    {"length_m", bar.length_m()},
                    {"centerline_m", std::move(points)}});
    if (m.supplementary) bars.back()["ties"] = ties[bar.id.value()];
  }
  json supports = json::array();
  for (const auto& s : m.supports) {
    supports.push_back({{"name", s.name}, {"pose", PoseJson(s.X_CageSupport)}, {"size_m", Vec(s.size_m)}});
  }
  json body{
      {"cage_id", cage->id.value()},
      {"cage_version", version},
      {"frame", "Cage"},
      // X_CellCage: the cage frame in the cell.
      {"placement", PoseJson(X_CellCage)},
      {"placement_source", placement_source},
      {"bars", std::move(bars)},
      {"supports", std::move(supports)}};
  // The cell's static geometry: the loaded cell description (cells/default.json), if any.
  if (!options_.cell_document.empty() && json::accept(options_.cell_document)) {
    body["cell"] = json::parse(options_.cell_document);
  } else {
    body["cell"] = nullptr;
  }
  auto text = std::make_shared<const std::string>(body.dump());
  {
    std::lock_guard lock(cache_mutex_);
    if (geometry_cache_.size() > 64) geometry_cache_.clear();
    geometry_cache_[version] = text;
  }
  return JsonResponse(200, *text);
}

Response Service::GetTwin(Context& c) {
  std::vector<FieldProblem> problems;
  auto id = ParseId(c.params["cage"], "/path/cage", problems);
  if (!id) return ValidationProblem(problems);
  const auto if_none_match = c.request.header("If-None-Match");
  auto respond = [&](const std::string& etag, const std::string& body) {
    if (if_none_match && *if_none_match == etag) {
      Response r;
      r.status = 304;
      r.set("ETag", etag);
      return r;
    }
    auto r = JsonResponse(200, body);
    r.set("ETag", etag);
    r.set("Cache-Control", "no-cache");
    return r;
  };
  // The twin changes only through events: a cached body is valid while no event was appended.
  const auto seq = hub_.latest_seq();
  {
    std::lock_guard lock(cache_mutex_);
    auto it = twin_cache_.find(*id);
    if (it != twin_cache_.end() && it->second.seq == seq) return respond(it->second.etag, it->second.body);
  }
  auto cage = store_.GetCage(storage::CageId(*id));
  if (!cage) return StoreProblem(cage.error());
  auto twin = store_.GetTwin(cage->latest.id);
  if (!twin) return StoreProblem(twin.error());
  json bars = json::array();
  std::map<std::string, int> counts;
  std::int64_t ties_done = 0, ties_total = 0;
  for (const auto& b : twin->bars) {
    const std::string state(storage::ToString(b.state));
    ++counts[state];
    ties_done += b.ties_done;
    ties_total += b.ties_total;
    json j{{"bar", b.bar.value()},
           {"state", state},
           {"ties_done", b.ties_done},
           {"ties_total", b.ties_total},
           {"plan_id", b.plan ? json(b.plan->value()) : json(nullptr)},
           {"execution_id", b.execution ? json(b.execution->value()) : json(nullptr)},
           {"updated_at", FormatTime(b.updated_at)}};
    if (!b.failure_reason.empty()) j["failure_reason"] = b.failure_reason;
    bars.push_back(std::move(j));
  }
  json execution = nullptr;
  if (twin->current_execution) {
    execution = ExecutionJson(*twin->current_execution);
  }
  json body{{"cage_id", cage->id.value()},
            {"cage_version", cage->latest.id.value()},
            {"as_of_seq", seq},
            {"summary", {{"bars", twin->bars.size()}, {"by_state", counts}, {"ties_done", ties_done}, {"ties_total", ties_total}}},
            {"bars", std::move(bars)},
            {"execution", std::move(execution)}};
  TwinCacheEntry entry;
  entry.seq = seq;
  entry.etag = "\"twin-" + std::to_string(cage->latest.id.value()) + "-" + std::to_string(seq) + "\"";
  entry.body = body.dump();
  {
    std::lock_guard lock(cache_mutex_);
    if (twin_cache_.size() > 256) twin_cache_.clear();
    twin_cache_[*id] = entry;
  }
  return respond(entry.etag, entry.body);
}

}  // namespace rebarcell::api
