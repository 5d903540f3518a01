#include "tools/rebarcell-cell/journal.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "tools/rebarcell-cell/durable_file.h"

namespace rebarcell::cell {

using json = nlohmann::ordered_json;

namespace {

json EventJson(const JournalEvent& e, const std::string& message_field) {
  json j = {{"cell_seq", e.cell_seq}, {"kind", e.kind}};
  if (e.bar) j["bar"] = *e.bar;
  if (e.tie) j["tie"] = *e.tie;
  if (!e.reason.empty()) j[message_field] = e.reason;
  j["payload"] = {{"sim_t_s", e.t_s}};
  return j;
}

}  // namespace

std::string EventToJson(const JournalEvent& event, const std::string& message_field) {
  return EventJson(event, message_field).dump();
}

std::string JournalToJson(const Journal& j) {
  json pending = json::array();
  for (const auto& e : j.pending) pending.push_back(EventJson(e, "message"));
  json faults = {{"seed", j.faults.seed},
                 {"fail_tie_prob", j.faults.fail_tie_prob},
                 {"fail_ties", j.faults.fail_ties},
                 {"displace_bars", j.faults.displace_bars},
                 {"estop_at_s", j.faults.estop_at_s ? json(*j.faults.estop_at_s) : json(nullptr)}};
  json out = {{"format", "rebarcell.cell-journal"},
              {"version", 1},
              {"cell", j.cell},
              {"execution_id", j.execution_id},
              {"program_id", j.program_id},
              {"plan_id", j.plan_id},
              {"content_hash", j.content_hash},
              {"kinds", j.kinds},
              {"message_field", j.message_field},
              {"faults", faults},
              {"next_item", j.next_item},
              {"sim_t_s", j.sim_t_s},
              {"next_cell_seq", j.next_cell_seq},
              {"timeline_done", j.timeline_done},
              {"crash_done", j.crash_done},
              {"disconnect_done", j.disconnect_done},
              {"executions_done", j.executions_done},
              {"pending", pending}};
  return out.dump(1) + "\n";
}

Journal ParseJournal(const std::string& text) {
  const json in = json::parse(text, nullptr, false);
  if (in.is_discarded() || !in.is_object()) throw std::runtime_error("the journal is not a JSON object");
  if (in.value("format", "") != "rebarcell.cell-journal" || in.value("version", 0) != 1)
    throw std::runtime_error("the journal is not a rebarcell.cell-journal version 1");
  try {
    Journal j;
    j.cell = in.at("cell").get<std::string>();
    j.execution_id = in.at("execution_id").get<std::int64_t>();
    j.program_id = in.at("program_id").get<std::int64_t>();
    j.plan_id = in.at("plan_id").get<std::int64_t>();
    j.content_hash = in.at("content_hash").get<std::string>();
    j.kinds = in.at("kinds").get<std::vector<std::string>>();
    j.message_field = in.at("message_field").get<std::string>();
    const json& f = in.at("faults");
    j.faults.seed = f.at("seed").get<std::uint64_t>();
    j.faults.fail_tie_prob = f.at("fail_tie_prob").get<double>();
    j.faults.fail_ties = f.at("fail_ties").get<std::vector<std::int64_t>>();
    j.faults.displace_bars = f.at("displace_bars").get<std::vector<std::int64_t>>();
    if (!f.at("estop_at_s").is_null()) j.faults.estop_at_s = f.at("estop_at_s").get<double>();
    j.next_item = in.at("next_item").get<std::size_t>();
    j.sim_t_s = in.at("sim_t_s").get<double>();
    j.next_cell_seq = in.at("next_cell_seq").get<std::int64_t>();
    j.timeline_done = in.at("timeline_done").get<bool>();
    j.crash_done = in.at("crash_done").get<bool>();
    j.disconnect_done = in.at("disconnect_done").get<bool>();
    j.executions_done = in.at("executions_done").get<std::int64_t>();
    for (const json& e : in.at("pending")) {
      JournalEvent ev;
      ev.cell_seq = e.at("cell_seq").get<std::int64_t>();
      ev.kind = e.at("kind").get<std::string>();
      if (e.contains("bar")) ev.bar = e.at("bar").get<std::int64_t>();
      if (e.contains("tie")) ev.tie = e.at("tie").get<std::int64_t>();
      ev.reason = e.value("message", "");
      ev.t_s = e.at("payload").value("sim_t_s", 0.0);
      j.pending.push_back(std::move(ev));
    }
    return j;
  } catch (const json::exception& e) {
    throw std::runtime_error(std::string("the journal has a missing or mistyped member: ") + e.what());
  }
}

std::optional<Journal> LoadJournal(const std::filesystem::path& dir) {
  auto text = ReadWholeFile(dir / "journal.json");
  if (!text) return std::nullopt;
  try {
    return ParseJournal(*text);
  } catch (const std::exception& e) {
    throw std::runtime_error((dir / "journal.json").string() + ": " + e.what());
  }
}

void SaveJournal(const std::filesystem::path& dir, const Journal& journal) {
  WriteFileDurably(dir / "journal.json", JournalToJson(journal));
}

}  // namespace rebarcell::cell
