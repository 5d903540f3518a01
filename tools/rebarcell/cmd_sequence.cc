// rebarcell sequence: the installation sequence of a cage (order, grips, ties, tie
// instructions) generated from its geometry, or the check of the sequence the cage came with.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include "core/formats/cage_json.h"
#include "core/formats/cell_json.h"
#include "core/model/reference_cages.h"
#include "core/planning/planning_scene.h"
#include "core/sequencing/sequencer.h"
#include "tools/rebarcell/cage_files.h"
#include "tools/rebarcell/commands.h"

namespace rebarcell::cli {

namespace {

constexpr const char* kUsage =
    "usage: rebarcell sequence CAGE [-o FILE] [--tie-pattern P] [--regenerate] [--no-reach]\n"
    "                          [--seed N] [--cell FILE]\n"
    "  CAGE           a cage file (cage JSON or .ifc), or a reference cage name rc1..rc6 or mini,\n"
    "                 rc3-helix (generated, with its supplementary data stripped)\n"
    "  -o FILE        write the cage with the generated sequence as cage JSON\n"
    "  --tie-pattern  all | perimeter-alternate (default) | every-N\n"
    "  --regenerate   ignore the sequence the cage file carries and generate a new one\n"
    "                 (default: a supplied sequence is checked, not replaced)\n"
    "  --no-reach     order and ties from geometry only: no place / tie configurations\n"
    "  --seed N       seed of the gantry sampling (default 1)\n"
    "  --cell FILE    the cell description (default cells/default.json)\n"
    "Exit status: 0 a feasible sequence (written with -o), 1 infeasible or bad input, 2 usage.\n";

void PrintReport(const sequencing::SequenceResult& r, bool checked) {
  std::printf("%s: %zu bars, %d ties, %d releases, %d crossings\n",
              checked ? "checked sequence" : "generated sequence", r.bars.size(), r.stats.ties,
              r.stats.releases, r.stats.crossings);
  std::printf("search: %d extraction checks (%d blocked, %d out but not to the fixture), %d backtracks, "
              "%d support rejections; %.2f s\n",
              r.stats.oracle_calls, r.stats.extraction_failures, r.stats.transport_failures,
              r.stats.backtracks, r.stats.support_rejections, r.stats.wall_time_s);
  if (!r.bars.empty()) {
    std::printf("%4s  %-10s %-14s %5s  %s\n", "#", "bar", "rests on", "ties", "releases");
    for (const sequencing::BarSequenceReport& b : r.bars) {
      std::string rel;
      for (const model::Release& x : b.releases) {
        if (!rel.empty()) rel += ", ";
        rel += "robot " + std::to_string(x.robot + 1) + " before tie #" + std::to_string(x.before_tie.value());
      }
      std::printf("%4d  %-10s %-14s %5d  %s\n", b.position + 1, b.label.c_str(),
                  b.rests ? b.rests_on.c_str() : "-", b.ties, rel.empty() ? "-" : rel.c_str());
    }
  }
  if (r.infeasible.empty()) {
    std::printf("infeasible: none\n");
  } else {
    std::printf("infeasible: %zu\n", r.infeasible.size());
    for (const sequencing::Infeasibility& f : r.infeasible) {
      std::printf("  [%s]%s %s\n", sequencing::ToString(f.kind),
                  f.tie ? (" tie #" + std::to_string(f.tie->value())).c_str() : "", f.message.c_str());
    }
  }
}

}  // namespace

int RunSequence(const Args& args) {
  std::string cage_arg, out_path;
  std::string cell_path = std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json";
  sequencing::SequencerParams params;
  bool regenerate = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](const char* name) -> std::optional<std::string> {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "rebarcell sequence: %s needs a value\n%s", name, kUsage);
        return std::nullopt;
      }
      return args[++i];
    };
    if (a == "-o") {
      auto v = value("-o");
      if (!v) return 2;
      out_path = *v;
    } else if (a == "--tie-pattern") {
      auto v = value("--tie-pattern");
      if (!v) return 2;
      std::string error;
      auto p = sequencing::ParseTiePattern(*v, &error);
      if (!p) {
        std::fprintf(stderr, "rebarcell sequence: %s\n", error.c_str());
        return 2;
      }
      params.tie_pattern = *p;
    } else if (a == "--seed") {
      auto v = value("--seed");
      if (!v) return 2;
      try {
        std::size_t used = 0;
        params.seed = std::stoull(*v, &used);
        if (used != v->size()) throw std::invalid_argument("trailing characters");
      } catch (const std::exception&) {
        std::fprintf(stderr, "rebarcell sequence: --seed '%s' is not a non-negative integer\n", v->c_str());
        return 2;
      }
    } else if (a == "--cell") {
      auto v = value("--cell");
      if (!v) return 2;
      cell_path = *v;
    } else if (a == "--regenerate") {
      regenerate = true;
    } else if (a == "--no-reach") {
      params.check_reachability = false;
    } else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-' && a != "-") {
      std::fprintf(stderr, "rebarcell sequence: unknown option '%s'\n%s", a.c_str(), kUsage);
      return 2;
    } else if (cage_arg.empty()) {
      cage_arg = a;
    } else {
      std::fprintf(stderr, "rebarcell sequence: more than one CAGE ('%s', '%s')\n%s", cage_arg.c_str(),
                   a.c_str(), kUsage);
      return 2;
    }
  }
  if (cage_arg.empty()) {
    std::fprintf(stderr, "rebarcell sequence: no CAGE given\n%s", kUsage);
    return 2;
  }

  // The cage: a reference name (generated, supplementary stripped) or a file.
  std::optional<model::Cage> cage;
  std::error_code ec;
  const bool is_file = cage_arg == "-" || std::filesystem::exists(cage_arg, ec);
  if (!is_file) {
    std::string name = cage_arg, variant;
    if (name == "rc3-helix") {
      name = "rc3";
      variant = "helix";
    }
    try {
      cage = model::GenerateReferenceCage(name, variant);
      cage->supplementary.reset();
    } catch (const std::invalid_argument&) {
      std::fprintf(stderr, "rebarcell sequence: '%s' is neither a readable file nor a reference cage "
                   "(rc1..rc6, rc3-helix, mini)\n", cage_arg.c_str());
      return 1;
    }
  } else {
    LoadedCage loaded = LoadCageFile(cage_arg);
    for (const formats::Problem& p : loaded.problems) {
      std::fprintf(stderr, "%s %s%s%s\n", p.severity == formats::Severity::kError ? "error  " : "warning",
                   p.where.c_str(), p.where.empty() ? "" : ": ", p.message.c_str());
    }
    if (!loaded.cage) {
      std::fprintf(stderr, "rebarcell sequence: %s cannot be read (errors above)\n", cage_arg.c_str());
      return 1;
    }
    cage = std::move(loaded.cage);
  }

  std::shared_ptr<const kinematics::CellModel> cell;
  std::optional<planning::PlanningScene> scene;
  try {
    cell = std::make_shared<const kinematics::CellModel>(formats::LoadCellModel(cell_path));
    scene = planning::MakePlanningScene(cell, *cage);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rebarcell sequence: %s\n", e.what());
    return 1;
  }
  const bool check = scene->cage.supplementary.has_value() && !regenerate;
  std::printf("cage %s: %zu bars, tie pattern %s, seed %llu\n", scene->cage.name.c_str(), scene->cage.bars.size(),
              sequencing::ToString(params.tie_pattern).c_str(), static_cast<unsigned long long>(params.seed));
  const sequencing::SequenceResult result =
      check ? sequencing::CheckSequence(*scene, *scene->cage.supplementary, params)
            : sequencing::GenerateSequence(*scene, params);
  PrintReport(result, check);
  if (!result.ok()) return 1;
  if (!out_path.empty()) {
    model::Cage out = *cage;
    out.supplementary = result.sequence;
    const std::string text = formats::WriteCageJson(out);
    std::ofstream f(out_path, std::ios::binary);
    f << text;
    if (!f) {
      std::fprintf(stderr, "rebarcell sequence: cannot write %s\n", out_path.c_str());
      return 1;
    }
    std::printf("wrote %s\n", out_path.c_str());
  }
  return 0;
}

}  // namespace rebarcell::cli
