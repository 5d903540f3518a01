// rebarcell import FILE.ifc -o cage.json [--report report.json] [--keep-partial]
//                           [--assume-length-unit-m X]
// Imports the reinforcing bars of an IFC export into cage JSON and writes the import report.
// Exit 0 when the cage was written, 1 when the file has errors (the report still lists them),
// 2 on wrong usage.
#include <cstdio>
#include <fstream>
#include <string>

#include "core/formats/ifc_import.h"
#include "tools/rebarcell/commands.h"

#include "core/formats/cage_json.h"

namespace rebarcell::cli {
namespace {

constexpr const char* kImportUsage =
    "usage: rebarcell import FILE.ifc -o cage.json [--report report.json] [--keep-partial]\n"
    "                        [--assume-length-unit-m X]\n";

[[maybe_unused]] bool WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  return static_cast<bool>(out);
}

}  // namespace

int RunImport(const Args& args) {
  std::string input, output, report_path;
  formats::IfcImportOptions options;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& into) {
      if (i + 1 >= args.size()) return false;
      into = args[++i];
      return true;
    };
    if (a == "-o" || a == "--output") {
      if (!value(output)) return std::fputs(kImportUsage, stderr), 2;
    } else if (a == "--report") {
      if (!value(report_path)) return std::fputs(kImportUsage, stderr), 2;
    } else if (a == "--keep-partial") {
      options.keep_partial = true;
    } else if (a == "--assume-length-unit-m") {
      std::string v;
      if (!value(v)) return std::fputs(kImportUsage, stderr), 2;
      try {
        options.assume_length_unit_m = std::stod(v);
      } catch (...) {
        std::fprintf(stderr, "rebarcell import: --assume-length-unit-m needs a number\n");
        return 2;
      }
    } else if (a == "-h" || a == "--help") {
      std::fputs(kImportUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "rebarcell import: unknown option '%s'\n%s", a.c_str(), kImportUsage);
      return 2;
    } else if (input.empty()) {
      input = a;
    } else {
      std::fputs(kImportUsage, stderr);
      return 2;
    }
  }
  if (input.empty() || output.empty()) {
    std::fputs(kImportUsage, stderr);
    return 2;
  }
  const formats::IfcImportResult r = formats::ImportIfcFile(input, options);
  const auto& rep = r.report;
  std::printf("%s: %s, exporter %s, length unit %s (%g m), angle unit %s\n", input.c_str(),
              rep.schema.empty() ? "no schema" : rep.schema.c_str(), rep.exporter.c_str(),
              rep.length_unit_name.c_str(), rep.length_unit_m, rep.plane_angle_unit_name.c_str());
  std::printf("  %d IfcReinforcingBar -> %d bars, %zu skipped\n", rep.bar_occurrences_found,
              rep.bars_found, rep.skipped.size());
  for (const auto& [code, n] : rep.warning_counts) std::printf("  warning %s: %d\n", code.c_str(), n);
  int errors = 0;
  for (const auto& p : r.problems) {
    if (p.severity != formats::Severity::kError) continue;
    if (++errors <= 20) std::fprintf(stderr, "error: %s: %s\n", p.where.c_str(), p.message.c_str());
  }
  if (errors > 20) std::fprintf(stderr, "... %d errors in all (see the report)\n", errors);
  if (!report_path.empty() && !WriteFile(report_path, formats::WriteIfcImportReportJson(rep, r.problems))) {
    std::fprintf(stderr, "rebarcell import: cannot write %s\n", report_path.c_str());
    return 1;
  }
  if (!r.cage) {
    std::fprintf(stderr, "rebarcell import: %s has errors; no cage written\n", input.c_str());
    return 1;
  }
  if (!WriteFile(output, formats::WriteCageJson(*r.cage, formats::CageWriteOptions{}))) {
    std::fprintf(stderr, "rebarcell import: cannot write %s\n", output.c_str());
    return 1;
  }
  std::printf("  wrote %s\n", output.c_str());
  return 0;
}

}  // namespace rebarcell::cli
