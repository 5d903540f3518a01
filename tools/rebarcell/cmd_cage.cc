// rebarcell cage generate | info | validate: reference cages, cage summaries, cage validation.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "core/formats/cage_json.h"
#include "core/model/crossings.h"
#include "core/model/reference_cages.h"
#include "tools/rebarcell/cage_files.h"
#include "tools/rebarcell/commands.h"

namespace rebarcell::cli {
namespace {

using Json = nlohmann::ordered_json;

constexpr const char* kCageUsage =
    "usage: rebarcell cage generate rc1..rc6|mini [--variant helix|jig] [--units m|mm] [-o FILE]\n"
    "       rebarcell cage info FILE [--json]\n"
    "       rebarcell cage validate FILE\n"
    "\n"
    "  generate  write a reference cage as cage JSON (to FILE, or to standard output)\n"
    "  info      bars by group and shape, length, mass, bounding box, crossings, ties, problems\n"
    "  validate  list every problem with its JSON pointer; exit 0 if valid (warnings allowed),\n"
    "            1 if not, 2 on wrong usage\n"
    "FILE is cage JSON (docs/formats/cage-json.md); '-' reads standard input.\n";

int Usage(const std::string& complaint) {
  std::fprintf(stderr, "rebarcell cage: %s\n\n%s", complaint.c_str(), kCageUsage);
  return 2;
}

const char* SeverityName(formats::Severity s) {
  return s == formats::Severity::kError ? "error" : "warning";
}

void PrintProblems(const std::vector<formats::Problem>& problems, std::FILE* out) {
  for (const auto& p : problems) {
    std::fprintf(out, "%-7s %s%s%s\n", SeverityName(p.severity), p.where.c_str(),
                 p.where.empty() ? "" : ": ", p.message.c_str());
  }
}

std::size_t CountErrors(const std::vector<formats::Problem>& problems) {
  return static_cast<std::size_t>(
      std::count_if(problems.begin(), problems.end(),
                    [](const auto& p) { return p.severity == formats::Severity::kError; }));
}

// ---- generate

int Generate(const Args& args) {
  std::string name, variant, output;
  formats::CageWriteOptions options;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> const std::string* {
      return i + 1 < args.size() ? &args[++i] : nullptr;
    };
    if (a == "--variant") {
      const auto* v = value();
      if (!v) return Usage("--variant needs a value");
      variant = *v;
    } else if (a == "-o" || a == "--output") {
      const auto* v = value();
      if (!v) return Usage("-o needs a file name");
      output = *v;
    } else if (a == "--units") {
      const auto* v = value();
      if (!v) return Usage("--units needs m or mm");
      if (*v == "m") {
        options.length = formats::LengthUnit::kMetre;
        options.angle = formats::AngleUnit::kRadian;
      } else if (*v == "mm") {
        options.length = formats::LengthUnit::kMillimetre;
        options.angle = formats::AngleUnit::kDegree;
      } else {
        return Usage("--units must be m or mm, got '" + *v + "'");
      }
    } else if (!a.empty() && a[0] == '-') {
      return Usage("unknown option '" + a + "'");
    } else if (name.empty()) {
      name = a;
    } else {
      return Usage("unexpected argument '" + a + "'");
    }
  }
  if (name.empty()) return Usage("generate needs a reference cage name (rc1 ... rc6, or mini)");
  model::Cage cage;
  try {
    cage = model::GenerateReferenceCage(name, variant);
  } catch (const std::invalid_argument& e) {
    return Usage(e.what());
  }
  const std::string text = formats::WriteCageJson(cage, options);
  if (output.empty()) {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return 0;
  }
  std::ofstream out(output, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) {
    std::fprintf(stderr, "rebarcell cage generate: cannot write '%s'\n", output.c_str());
    return 1;
  }
  std::fprintf(stderr, "wrote %s: cage %s, %zu bars\n", output.c_str(), cage.name.c_str(),
               cage.bars.size());
  return 0;
}

// ---- info

struct Tally {
  std::size_t bars = 0;
  double length_m = 0.0;
  double mass_kg = 0.0;
};

struct Summary {
  std::map<std::string, Tally> by_group;
  std::map<std::string, Tally> by_shape;
  Tally total;
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  std::size_t crossings = 0;
  std::size_t crossing_pairs = 0;
  double min_clearance_m = std::numeric_limits<double>::infinity();
};

Summary Summarize(const model::Cage& cage, const model::CrossingOptions& crossing_options) {
  Summary s;
  for (const auto& b : cage.bars) {
    const double length = b.length_m();
    const double mass = b.mass_kg();
    for (Tally* t : {&s.by_group[b.group.empty() ? "-" : b.group],
                     &s.by_shape[std::string(model::ToString(b.shape))], &s.total}) {
      ++t->bars;
      t->length_m += length;
      t->mass_kg += mass;
    }
    // Bounding box of the bar surfaces: sampled centreline grown by the bar radius.
    const double r = b.diameter_m / 2.0;
    for (const auto& p : b.SampledCenterline_Cage().points) {
      s.bbox_min = s.bbox_min.cwiseMin(p - Eigen::Vector3d::Constant(r));
      s.bbox_max = s.bbox_max.cwiseMax(p + Eigen::Vector3d::Constant(r));
    }
  }
  const auto crossings = model::FindCrossings(cage, crossing_options);
  s.crossings = crossings.size();
  std::size_t pairs = 0;
  for (std::size_t i = 0; i < crossings.size(); ++i) {
    if (i == 0 || crossings[i].bar_a != crossings[i - 1].bar_a ||
        crossings[i].bar_b != crossings[i - 1].bar_b) {
      ++pairs;
    }
    s.min_clearance_m = std::min(s.min_clearance_m, crossings[i].clearance_m);
  }
  s.crossing_pairs = pairs;
  return s;
}

Json TallyJson(const Tally& t) {
  return {{"bars", t.bars}, {"length_m", t.length_m}, {"mass_kg", t.mass_kg}};
}

Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json ProblemsJson(const std::vector<formats::Problem>& problems) {
  Json a = Json::array();
  for (const auto& p : problems) {
    a.push_back({{"severity", SeverityName(p.severity)}, {"where", p.where},
                 {"message", p.message}});
  }
  return a;
}

int Info(const Args& args) {
  std::string file;
  bool json = false;
  for (const auto& a : args) {
    if (a == "--json") {
      json = true;
    } else if (a.size() > 1 && a[0] == '-') {
      return Usage("unknown option '" + a + "'");
    } else if (file.empty()) {
      file = a;
    } else {
      return Usage("unexpected argument '" + a + "'");
    }
  }
  if (file.empty()) return Usage("info needs a cage FILE");
  const LoadedCage loaded = LoadCageFile(file);
  const model::CrossingOptions crossing_options;

  if (json) {
    Json j = Json::object();
    j["file"] = file;
    j["format"] = loaded.format;
    j["valid"] = loaded.cage.has_value();
    if (loaded.cage) {
      const model::Cage& c = *loaded.cage;
      const Summary s = Summarize(c, crossing_options);
      j["name"] = c.name;
      j["source"] = c.source;
      j["bars"] = c.bars.size();
      Json by_group = Json::object();
      for (const auto& [g, t] : s.by_group) by_group[g] = TallyJson(t);
      j["by_group"] = by_group;
      Json by_shape = Json::object();
      for (const auto& [k, t] : s.by_shape) by_shape[k] = TallyJson(t);
      j["by_shape"] = by_shape;
      j["length_m"] = s.total.length_m;
      j["mass_kg"] = s.total.mass_kg;
      j["bbox_m"] = {{"frame", "Cage"},
                     {"min", Vec(s.bbox_min)},
                     {"max", Vec(s.bbox_max)},
                     {"size", Vec(s.bbox_max - s.bbox_min)}};
      j["supports"] = c.supports.size();
      j["crossings"] = s.crossings;
      j["crossing_pairs"] = s.crossing_pairs;
      j["crossing_gap_tolerance_m"] = crossing_options.gap_tolerance_m;
      j["min_clearance_m"] = s.crossings ? Json(s.min_clearance_m) : Json(nullptr);
      const auto& sup = c.supplementary;
      j["ties"] = sup ? sup->ties.size() : 0;
      j["supplementary"] =
          sup ? Json{{"installation_order", sup->installation_order.size()},
                     {"grips", sup->grips.size()},
                     {"ties", sup->ties.size()},
                     {"tie_instructions", sup->tie_instructions.size()}}
              : Json(nullptr);
    } else {
      for (const char* k : {"name", "source", "bars", "by_group", "by_shape", "length_m",
                            "mass_kg", "bbox_m", "crossings", "ties"}) {
        j[k] = nullptr;
      }
    }
    j["problems"] = ProblemsJson(loaded.problems);
    const std::string text = j.dump(2, ' ', false, Json::error_handler_t::replace) + "\n";
    std::fwrite(text.data(), 1, text.size(), stdout);
    return loaded.cage ? 0 : 1;
  }

  if (!loaded.cage) {
    std::fprintf(stderr, "%s: not a valid cage (%zu error(s)):\n", file.c_str(),
                 CountErrors(loaded.problems));
    PrintProblems(loaded.problems, stderr);
    return 1;
  }
  const model::Cage& c = *loaded.cage;
  const Summary s = Summarize(c, crossing_options);
  std::printf("cage %s%s%s%s\n", c.name.empty() ? "(unnamed)" : c.name.c_str(),
              c.source.empty() ? "" : " (", c.source.c_str(), c.source.empty() ? "" : ")");
  std::printf("file        %s (%s)\n", file.c_str(), loaded.format.c_str());
  std::printf("bars        %zu, total length %.2f m, mass %.1f kg\n", c.bars.size(),
              s.total.length_m, s.total.mass_kg);
  auto print_tallies = [](const char* title, const std::map<std::string, Tally>& m) {
    bool first = true;
    for (const auto& [k, t] : m) {
      std::printf("%-11s %-12s %4zu bars %9.2f m %8.1f kg\n", first ? title : "", k.c_str(),
                  t.bars, t.length_m, t.mass_kg);
      first = false;
    }
  };
  print_tallies("by group", s.by_group);
  print_tallies("by shape", s.by_shape);
  const Eigen::Vector3d size = s.bbox_max - s.bbox_min;
  std::printf("bbox        %.3f x %.3f x %.3f m (cage frame: x %.3f..%.3f, y %.3f..%.3f, "
              "z %.3f..%.3f)\n",
              size.x(), size.y(), size.z(), s.bbox_min.x(), s.bbox_max.x(), s.bbox_min.y(),
              s.bbox_max.y(), s.bbox_min.z(), s.bbox_max.z());
  std::printf("supports    %zu\n", c.supports.size());
  if (s.crossings) {
    std::printf("crossings   %zu between %zu pairs of bars (surfaces within %.1f mm; smallest "
                "clearance %.1f mm)\n",
                s.crossings, s.crossing_pairs, crossing_options.gap_tolerance_m * 1000.0,
                s.min_clearance_m * 1000.0);
  } else {
    std::printf("crossings   0\n");
  }
  if (c.supplementary) {
    const auto& sup = *c.supplementary;
    std::printf("ties        %zu\n", sup.ties.size());
    std::printf("sequence    installation order of %zu bars, %zu grips, %zu tie instructions\n",
                sup.installation_order.size(), sup.grips.size(), sup.tie_instructions.size());
  } else {
    std::printf("ties        0 (no supplementary data: no installation order, grips or ties)\n");
  }
  if (loaded.problems.empty()) {
    std::printf("problems    none\n");
  } else {
    std::printf("problems    %zu warning(s)\n", loaded.problems.size());
    PrintProblems(loaded.problems, stdout);
  }
  return 0;
}

// ---- validate

int Validate(const Args& args) {
  if (args.size() != 1 || (args[0].size() > 1 && args[0][0] == '-')) {
    return Usage(args.empty() ? "validate needs a cage FILE" : "validate takes one FILE");
  }
  const std::string& file = args[0];
  const LoadedCage loaded = LoadCageFile(file);
  const std::size_t errors = CountErrors(loaded.problems);
  const std::size_t warnings = loaded.problems.size() - errors;
  if (loaded.cage) {
    PrintProblems(loaded.problems, stdout);
    std::printf("%s: valid cage '%s', %zu bars, %zu warning(s)\n", file.c_str(),
                loaded.cage->name.c_str(), loaded.cage->bars.size(), warnings);
    return 0;
  }
  PrintProblems(loaded.problems, stdout);
  std::printf("%s: invalid, %zu error(s), %zu warning(s)\n", file.c_str(), errors, warnings);
  return 1;
}

}  // namespace

int RunCage(const Args& args) {
  if (args.empty()) return Usage("missing subcommand");
  const std::string& sub = args[0];
  const Args rest(args.begin() + 1, args.end());
  if (sub == "generate") return Generate(rest);
  if (sub == "info") return Info(rest);
  if (sub == "validate") return Validate(rest);
  if (sub == "--help" || sub == "-h" || sub == "help") {
    std::fputs(kCageUsage, stdout);
    return 0;
  }
  return Usage("unknown subcommand '" + sub + "'");
}

}  // namespace rebarcell::cli
