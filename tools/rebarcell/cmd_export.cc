// rebarcell export: turn a verified plan (plan JSON) into what the cell uses: the program JSON
// for the cell PC, ABB RAPID MultiMove modules, or BVBS records for the cut-and-bend machine.
// Refuses a plan that is not verified or has a bar that did not plan.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "core/formats/bvbs.h"
#include "core/formats/cage_json.h"
#include "core/formats/cell_json.h"
#include "core/formats/plan_json.h"
#include "core/formats/program_json.h"
#include "core/formats/rapid.h"
#include "core/model/reference_cages.h"
#include "tools/rebarcell/cage_files.h"
#include "tools/rebarcell/commands.h"

namespace rebarcell::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* kExportUsage =
    "usage: rebarcell export PLAN --format rapid|program|bvbs -o DIR [--cell FILE] [--cage CAGE]\n"
    "  PLAN      a plan JSON file (docs/formats/plan-json.md); it must be verified\n"
    "  --format  program: DIR/program.json for the cell PC (docs/formats/program-json.md)\n"
    "            rapid:   DIR/T_ROB1.mod, T_ROB2.mod, T_ROB3.mod (docs/formats/rapid.md)\n"
    "            bvbs:    DIR/bars.abs, one record per bar in installation order\n"
    "                     (docs/formats/bvbs.md); needs --cage\n"
    "  -o DIR    output directory (created); a README.md there says how to load the files\n"
    "  --cell    the cell description (default cells/default.json); rapid checks the joints\n"
    "            against its limits\n"
    "  --cage    the cage the plan was made for: a cage file (JSON or .ifc) or a reference\n"
    "            cage name rc1..rc6; required for bvbs, checked against the plan's cage hash\n";

std::optional<std::string> ReadAll(const std::string& path, std::string& why) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    why = "cannot open " + path;
    return std::nullopt;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) {
    why = "cannot read " + path;
    return std::nullopt;
  }
  return ss.str();
}

bool WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) {
    std::fprintf(stderr, "rebarcell export: cannot write %s\n", path.string().c_str());
    return false;
  }
  return true;
}

void PrintProblems(const std::string& file, const std::vector<formats::Problem>& problems) {
  for (const formats::Problem& p : problems) {
    std::fprintf(stderr, "  %s%s%s: %s\n", file.c_str(), p.where.empty() ? "" : " at ",
                 p.where.c_str(), p.message.c_str());
  }
}

// Compares a hash the plan states with the one of the file given now. Only "fnv1a64:" hashes
// (FileContentHash) can be checked; an empty plan hash is not checked. Returns false with a
// message on a mismatch.
bool HashMatches(const char* what, const std::string& stated, const std::string& actual,
                 const std::string& path) {
  if (stated.empty()) return true;
  if (stated.rfind("fnv1a64:", 0) != 0) {
    std::fprintf(stderr,
                 "rebarcell export: note: the plan's %s hash '%s' is not an fnv1a64 file hash; "
                 "%s is not checked against it\n",
                 what, stated.c_str(), path.c_str());
    return true;
  }
  if (stated == actual) return true;
  std::fprintf(stderr,
               "rebarcell export: %s is not the %s the plan was made for: the plan says %s, the "
               "file gives %s\n",
               path.c_str(), what, stated.c_str(), actual.c_str());
  return false;
}

// BVBS header text: printable ASCII without '@'.
std::string BvbsText(const std::string& s) {
  std::string out;
  for (unsigned char c : s) out += (c >= 0x20 && c < 0x7f && c != '@') ? static_cast<char>(c) : '_';
  return out;
}

constexpr const char* kProgramReadme =
    "# Program JSON export\n\n"
    "`program.json` (format `rebarcell.program` v1, docs/formats/program-json.md) is what the\n"
    "cell PC executes: per bar, in installation order, synchronized moves of the three\n"
    "gantry-robot systems (time-stamped joint trajectories, m and rad), the tool actions (close\n"
    "gripper, open gripper, tie with its tie id) and the expected state of the bar after each\n"
    "step. Its last member `content_hash` covers everything before it; the cell PC must refuse a\n"
    "file whose hash does not match (formats::ReadProgramJson checks it).\n\n"
    "To load: give the file to the cell PC (or the cell simulator, tools/rebarcell-cell) as it\n"
    "is; do not reformat it (that breaks the hash). Bring the robots home before the first bar.\n";

constexpr const char* kBvbsReadme =
    "# BVBS export\n\n"
    "`bars.abs`: BVBS records (docs/formats/bvbs.md), CRLF-terminated, one per bar in the\n"
    "plan's installation order, so that the cut-and-bend machine delivers the bars in the order\n"
    "the cell installs them. BF2D for planar bars, BF3D for 3D shapes; every record carries its\n"
    "checksum (@C).\n\n"
    "To load: import `bars.abs` into the machine's control software (BVBS / ABS import) as one\n"
    "job; keep the record order.\n";

}  // namespace

int RunExport(const Args& args) {
  std::string plan_path, format, out_dir, cage_arg;
  std::string cell_path = std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json";
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](const char* name) -> std::optional<std::string> {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "rebarcell export: %s needs a value\n%s", name, kExportUsage);
        return std::nullopt;
      }
      return args[++i];
    };
    std::optional<std::string> v;
    if (a == "--format") {
      if (!(v = value("--format"))) return 2;
      format = *v;
    } else if (a == "-o") {
      if (!(v = value("-o"))) return 2;
      out_dir = *v;
    } else if (a == "--cell") {
      if (!(v = value("--cell"))) return 2;
      cell_path = *v;
    } else if (a == "--cage") {
      if (!(v = value("--cage"))) return 2;
      cage_arg = *v;
    } else if (a == "--help" || a == "-h") {
      std::fputs(kExportUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "rebarcell export: unknown option '%s'\n%s", a.c_str(), kExportUsage);
      return 2;
    } else if (plan_path.empty()) {
      plan_path = a;
    } else {
      std::fprintf(stderr, "rebarcell export: unexpected argument '%s'\n%s", a.c_str(),
                   kExportUsage);
      return 2;
    }
  }
  if (plan_path.empty() || out_dir.empty() || format.empty()) {
    std::fputs(kExportUsage, stderr);
    return 2;
  }
  if (format != "rapid" && format != "program" && format != "bvbs") {
    std::fprintf(stderr, "rebarcell export: unknown format '%s' (rapid, program or bvbs)\n",
                 format.c_str());
    return 2;
  }
  if (format == "bvbs" && cage_arg.empty()) {
    std::fprintf(stderr,
                 "rebarcell export: --format bvbs needs the cage: --cage FILE (or rc1..rc6); the "
                 "plan names its cage but does not contain its bars' shapes\n");
    return 2;
  }

  // The plan: readable, intact, verified, every bar planned.
  std::string why;
  const std::optional<std::string> plan_text = ReadAll(plan_path, why);
  if (!plan_text) {
    std::fprintf(stderr, "rebarcell export: %s\n", why.c_str());
    return 1;
  }
  formats::PlanReadResult read = formats::ReadPlanJson(*plan_text);
  if (!read.document) {
    std::fprintf(stderr, "rebarcell export: %s is not a valid plan:\n", plan_path.c_str());
    PrintProblems(plan_path, read.problems);
    return 1;
  }
  const formats::PlanDocument& plan = *read.document;
  const std::vector<formats::Problem> refusal = formats::CheckPlanExportable(plan);
  if (formats::HasErrors(refusal)) {
    std::fprintf(stderr, "rebarcell export: refusing to export %s: %s\n", plan_path.c_str(),
                 plan.report.verified ? "not every bar is planned"
                                      : "the plan is not verified (report \"verified\": false)");
    PrintProblems(plan_path, refusal);
    return 1;
  }

  std::vector<std::pair<std::string, std::string>> files;  // name, content
  if (format == "program" || format == "rapid") {
    const formats::ProgramBuildResult built = formats::MakeProgram(plan);
    if (!built.program) {
      std::fprintf(stderr, "rebarcell export: %s cannot be turned into a program:\n",
                   plan_path.c_str());
      PrintProblems(plan_path, built.problems);
      return 1;
    }
    if (format == "program") {
      files.emplace_back("program.json", formats::WriteProgramJson(*built.program));
      files.emplace_back("README.md", kProgramReadme);
    } else {
      const formats::CellFileText cell_file = formats::ReadCellFileText(cell_path);
      if (!cell_file.text) {
        std::fprintf(stderr, "rebarcell export: the cell file %s cannot be read:\n", cell_path.c_str());
        PrintProblems(cell_path, cell_file.problems);
        return 1;
      }
      const std::optional<std::string>& cell_text = cell_file.text;
      formats::CellReadResult cell_read = formats::ReadCellJson(*cell_text);
      if (!cell_read.cell) {
        std::fprintf(stderr, "rebarcell export: the cell file %s is invalid:\n",
                     cell_path.c_str());
        PrintProblems(cell_path, cell_read.problems);
        return 1;
      }
      if (!HashMatches("cell", plan.cell_hash, formats::FileContentHash(*cell_text), cell_path)) {
        return 1;
      }
      const kinematics::CellModel cell(std::move(*cell_read.cell));
      const formats::RapidExport ex = formats::WriteRapid(*built.program, cell);
      if (formats::HasErrors(ex.problems)) {
        std::fprintf(stderr, "rebarcell export: the program of %s cannot be written as RAPID:\n",
                     plan_path.c_str());
        PrintProblems("program", ex.problems);
        return 1;
      }
      for (const formats::RapidFile& f : ex.files) files.emplace_back(f.file_name, f.text);
    }
  } else {
    // BVBS: the cage's bars, in the plan's order.
    model::Cage cage;
    std::string cage_hash;
    if (model::IsGeneratedCageName(cage_arg) && !fs::exists(cage_arg)) {
      cage = model::GenerateReferenceCage(cage_arg);
      cage_hash = formats::FileContentHash(formats::WriteCageJson(cage));
    } else {
      const std::optional<std::string> cage_text = ReadAll(cage_arg, why);
      if (!cage_text) {
        std::fprintf(stderr, "rebarcell export: %s\n", why.c_str());
        return 1;
      }
      LoadedCage loaded = LoadCageFile(cage_arg);
      if (!loaded.cage) {
        std::fprintf(stderr, "rebarcell export: the cage %s is invalid:\n", cage_arg.c_str());
        PrintProblems(cage_arg, loaded.problems);
        return 1;
      }
      cage = std::move(*loaded.cage);
      cage_hash = formats::FileContentHash(*cage_text);
    }
    if (!HashMatches("cage", plan.cage_hash, cage_hash, cage_arg)) return 1;
    model::Cage ordered = cage;
    ordered.bars.clear();
    ordered.supplementary.reset();  // the order is the plan's
    std::vector<formats::Problem> missing;
    for (std::size_t i = 0; i < plan.bars.size(); ++i) {
      const model::Rebar* bar = cage.FindBar(plan.bars[i].bar);
      if (!bar) {
        missing.push_back({formats::Severity::kError, "/bars/" + std::to_string(i) + "/bar_id",
                           "bar " + std::to_string(plan.bars[i].bar.value()) +
                               " is not in the cage " + cage_arg});
        continue;
      }
      ordered.bars.push_back(*bar);
    }
    if (!missing.empty()) {
      std::fprintf(stderr, "rebarcell export: %s was not made for the cage %s:\n",
                   plan_path.c_str(), cage_arg.c_str());
      PrintProblems(plan_path, missing);
      return 1;
    }
    formats::BvbsOptions options;
    options.project = BvbsText(cage.name.empty() ? plan.cage_name : cage.name);
    options.plan = BvbsText(read.content_hash.substr(read.content_hash.find(':') + 1));
    files.emplace_back("bars.abs", formats::WriteBvbs(ordered, options));
    files.emplace_back("README.md", kBvbsReadme);
  }

  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "rebarcell export: cannot create %s: %s\n", out_dir.c_str(),
                 ec.message().c_str());
    return 1;
  }
  for (const auto& [name, text] : files) {
    if (!WriteFile(fs::path(out_dir) / name, text)) return 1;
  }
  std::printf("rebarcell export: %s (%zu bars, plan %s) -> %s:", format.c_str(),
              plan.bars.size(), read.content_hash.c_str(), out_dir.c_str());
  for (const auto& f : files) std::printf(" %s", f.first.c_str());
  std::printf("\n");
  return 0;
}

}  // namespace rebarcell::cli
