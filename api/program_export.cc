#include "api/program_export.h"

#include <exception>
#include <utility>

#include <nlohmann/json.hpp>

#include "core/formats/bvbs.h"
#include "core/formats/cage_json.h"
#include "core/formats/cell_json.h"
#include "core/formats/plan_json.h"
#include "core/formats/program_json.h"
#include "core/formats/rapid.h"

namespace rebarcell::api {

namespace {

void Add(std::vector<FieldProblem>& out, const std::string& prefix,
         const std::vector<formats::Problem>& problems) {
  for (const formats::Problem& p : problems) {
    if (p.severity != formats::Severity::kError) continue;
    out.push_back({prefix + p.where, p.message});
  }
}

// BVBS header text: printable ASCII without '@'.
std::string BvbsText(const std::string& s) {
  std::string out;
  for (unsigned char c : s) out += (c >= 0x20 && c < 0x7f && c != '@') ? static_cast<char>(c) : '_';
  return out;
}

}  // namespace

ProgramExport ExportPrograms(const std::string& plan_document, const std::string& cage_document,
                             const std::string& cell_document) {
  ProgramExport out;
  try {
    const formats::PlanReadResult read = formats::ReadPlanJson(plan_document);
    if (!read.document) {
      out.problems.push_back({"/plan", "the stored plan document does not read as plan JSON"});
      Add(out.problems, "/plan", read.problems);
      return out;
    }
    const formats::PlanDocument& plan = *read.document;
    const std::vector<formats::Problem> refusal = formats::CheckPlanExportable(plan);
    if (formats::HasErrors(refusal)) {
      Add(out.problems, "/plan", refusal);
      return out;
    }
    // The plan must be the one for this cell and this cage (hashes the planning job wrote).
    if (cell_document.empty()) {
      out.problems.push_back({"/programs/rapid", "the server has no cell description (--cell): the RAPID program needs the cell's joint limits"});
      return out;
    }
    const std::string cell_hash = formats::FileContentHash(cell_document);
    if (!plan.cell_hash.empty() && plan.cell_hash != cell_hash) {
      out.problems.push_back({"/plan/cell_hash", "the plan was made for cell hash " + plan.cell_hash +
                                                     ", but the server runs with cell hash " + cell_hash +
                                                     " (another --cell file): replan it in this cell"});
    }
    const std::string cage_hash = formats::FileContentHash(cage_document);
    if (!plan.cage_hash.empty() && plan.cage_hash != cage_hash) {
      out.problems.push_back({"/plan/cage_hash", "the plan was made for cage hash " + plan.cage_hash +
                                                     ", but its cage version has " + cage_hash});
    }
    if (!out.problems.empty()) return out;

    // json
    const formats::ProgramBuildResult built = formats::MakeProgram(plan);
    if (!built.program) {
      out.problems.push_back({"/programs/json", "the plan cannot be turned into a program"});
      Add(out.problems, "/plan", built.problems);
      return out;
    }
    std::vector<storage::NewProgram> programs;
    std::string program_hash;
    programs.push_back({storage::ProgramFormat::kJson, formats::WriteProgramJson(*built.program, &program_hash)});

    // rapid
    formats::CellReadResult cell_read = formats::ReadCellJson(cell_document);
    if (!cell_read.cell) {
      out.problems.push_back({"/programs/rapid", "the server's cell description is invalid"});
      Add(out.problems, "/cell", cell_read.problems);
      return out;
    }
    const kinematics::CellModel cell(std::move(*cell_read.cell));
    formats::RapidOptions rapid_options;
    rapid_options.program_hash = program_hash;
    formats::RapidExport rapid = formats::WriteRapid(*built.program, cell, rapid_options);
    if (formats::HasErrors(rapid.problems) || rapid.files.empty()) {
      out.problems.push_back({"/programs/rapid", "the program cannot be written as RAPID"});
      Add(out.problems, "/program", rapid.problems);
      return out;
    }
    nlohmann::json files = nlohmann::json::array();
    for (formats::RapidFile& f : rapid.files) {
      files.push_back({{"task", std::move(f.task)}, {"file_name", std::move(f.file_name)}, {"text", std::move(f.text)}});
    }
    programs.push_back({storage::ProgramFormat::kRapid,
                        nlohmann::json{{"format", "rebarcell.rapid-bundle"},
                                       {"version", 1},
                                       {"plan_hash", read.content_hash},
                                       {"files", std::move(files)}}
                            .dump()});

    // bvbs: the cage's bars in the plan's order.
    formats::CageReadResult cage_read = formats::ReadCageJson(cage_document);
    if (!cage_read.cage) {
      out.problems.push_back({"/programs/bvbs", "the plan's cage version does not read as cage JSON"});
      Add(out.problems, "/cage", cage_read.problems);
      return out;
    }
    const model::Cage& cage = *cage_read.cage;
    model::Cage ordered = cage;
    ordered.bars.clear();
    ordered.supplementary.reset();  // the order is the plan's
    for (std::size_t i = 0; i < plan.bars.size(); ++i) {
      const model::Rebar* bar = cage.FindBar(plan.bars[i].bar);
      if (!bar) {
        out.problems.push_back({"/plan/bars/" + std::to_string(i) + "/bar_id",
                                "bar " + std::to_string(plan.bars[i].bar.value()) + " is not in the plan's cage"});
        continue;
      }
      ordered.bars.push_back(*bar);
    }
    if (!out.problems.empty()) return out;
    formats::BvbsOptions options;
    options.project = BvbsText(cage.name.empty() ? plan.cage_name : cage.name);
    options.plan = BvbsText(read.content_hash.substr(read.content_hash.find(':') + 1));
    programs.push_back({storage::ProgramFormat::kBvbs, formats::WriteBvbs(ordered, options)});
    out.programs = std::move(programs);
  } catch (const std::exception& e) {
    out.programs.clear();
    out.problems.push_back({"/programs", std::string("an exporter failed: ") + e.what()});
  }
  return out;
}

}  // namespace rebarcell::api
