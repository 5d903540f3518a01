// JSON form of the IFC import report (nlohmann-json stays in this .cc).
#include <nlohmann/json.hpp>

#include "core/formats/ifc_import.h"

namespace rebarcell::formats {

std::string WriteIfcImportReportJson(const IfcImportReport& r, const std::vector<Problem>& problems) {
  using nlohmann::ordered_json;
  ordered_json j;
  j["source"] = r.source_name;
  j["file_bytes"] = r.file_bytes;
  j["entity_count"] = r.entity_count;
  j["schema"] = r.schema;
  j["schema_family"] = r.schema_family;
  j["exporter"] = r.exporter;
  j["originating_system"] = r.originating_system;
  j["preprocessor_version"] = r.preprocessor_version;
  j["applications"] = r.applications;
  j["units"] = {{"length_m", r.length_unit_m},
                {"length_name", r.length_unit_name},
                {"plane_angle_rad", r.plane_angle_unit_rad},
                {"plane_angle_name", r.plane_angle_unit_name},
                {"area_m2", r.area_unit_m2}};
  j["bar_occurrences_found"] = r.bar_occurrences_found;
  j["bars_found"] = r.bars_found;
  ordered_json occ = ordered_json::array();
  for (const auto& o : r.occurrences) {
    occ.push_back({{"entity", "#" + std::to_string(o.entity_id)},
                   {"line", o.line},
                   {"global_id", o.global_id},
                   {"mark", o.mark},
                   {"role", o.role},
                   {"shape_code", o.shape_code},
                   {"group", o.group},
                   {"physical_bars", o.physical_bars},
                   {"first_bar_id", o.first_rebar_id}});
  }
  j["occurrences"] = occ;
  ordered_json sk = ordered_json::array();
  for (const auto& s : r.skipped) {
    sk.push_back({{"entity", "#" + std::to_string(s.entity_id)}, {"line", s.line}, {"reason", s.reason}});
  }
  j["bars_skipped"] = sk;
  ordered_json gr = ordered_json::array();
  for (const auto& g : r.groupings) {
    gr.push_back({{"kind", g.kind},
                  {"entity", "#" + std::to_string(g.entity_id)},
                  {"name", g.name},
                  {"bar_occurrences", g.bar_occurrences}});
  }
  j["groupings"] = gr;
  ordered_json pt = ordered_json::object();
  for (const auto& [k, n] : r.param_treatment) pt[k] = n;
  j["start_end_param"] = pt;
  ordered_json wc = ordered_json::object();
  for (const auto& [k, n] : r.warning_counts) wc[k] = n;
  j["warning_counts"] = wc;
  ordered_json pr = ordered_json::array();
  for (const auto& p : problems) {
    pr.push_back({{"severity", p.severity == Severity::kError ? "error" : "warning"},
                  {"where", p.where},
                  {"message", p.message}});
  }
  j["problems"] = pr;
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

}  // namespace rebarcell::formats
