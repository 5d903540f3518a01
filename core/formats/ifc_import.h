#pragma once
// Import of reinforcing bars from IFC (IFC2X3, IFC4, IFC4X3) STEP files into a model::Cage.
// One model::Rebar per physical bar: an IfcReinforcingBar with several IfcMappedItems stands for
// several bars. Centrelines come from the IfcSweptDiskSolid directrix, in the BIM (project)
// frame; X_CellCage is left unset. What is supported and what is not: docs/formats/ifc-import.md.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/formats/problem.h"
#include "core/model/cage.h"

namespace rebarcell::formats {

struct IfcImportOptions {
  // Used only when the file declares no length unit (an error otherwise). Metres per unit.
  std::optional<double> assume_length_unit_m;
  // Keep the cage even when errors were found (bars with errors are left out). Off by default:
  // a cage with silently missing bars must not reach the planner.
  bool keep_partial = false;
  // Cap on recorded problems (the rest are counted).
  std::size_t max_problems = 200;
};

// One IfcReinforcingBar occurrence that was imported.
struct IfcBarOccurrence {
  std::uint64_t entity_id = 0;
  std::uint32_t line = 0;
  std::string global_id;
  std::string mark;        // pset mark, else Tag, else Name (may be empty)
  std::string role;        // BarRole / PredefinedType (occurrence, else type), e.g. "LIGATURE"
  std::string shape_code;  // type BendingShapeCode or pset shape code (a hint only)
  std::string group;       // the Rebar::group given to its bars
  int physical_bars = 0;   // bars created (one per mapped item / swept disk)
  std::int64_t first_rebar_id = -1;
};

struct IfcSkippedBar {
  std::uint64_t entity_id = 0;
  std::uint32_t line = 0;
  std::string reason;
};

// IfcElementAssembly (via IfcRelAggregates) or IfcGroup (via IfcRelAssignsToGroup).
struct IfcGrouping {
  std::string kind;  // "assembly" or "group"
  std::uint64_t entity_id = 0;
  std::string name;
  int bar_occurrences = 0;
};

struct IfcImportReport {
  std::string source_name;
  std::size_t file_bytes = 0;
  std::size_t entity_count = 0;
  std::string schema;         // as in FILE_SCHEMA, e.g. "IFC4X3_ADD2"
  std::string schema_family;  // "IFC2X3", "IFC4" or "IFC4X3" ("" when unknown)
  std::string exporter;       // best guess: "Allplan", "Tekla", "Revit", "Geometry Gym / bSI", ...
  std::string originating_system;    // FILE_NAME
  std::string preprocessor_version;  // FILE_NAME
  std::vector<std::string> applications;  // IfcApplication full names
  double length_unit_m = 0.0;
  double plane_angle_unit_rad = 0.0;
  double area_unit_m2 = 0.0;
  std::string length_unit_name;       // "millimetre", "metre", "foot", ...
  std::string plane_angle_unit_name;  // "radian", "degree"
  int bar_occurrences_found = 0;      // IfcReinforcingBar instances
  int bars_found = 0;                 // physical bars imported (Rebars in the cage)
  std::vector<IfcBarOccurrence> occurrences;
  std::vector<IfcSkippedBar> skipped;
  std::vector<IfcGrouping> groupings;
  // How StartParam/EndParam were treated, e.g. {"absent: whole directrix", 34}.
  std::vector<std::pair<std::string, int>> param_treatment;
  // Data-quality warnings by code ("cross_section_area_zero", "cross_section_area_cm2",
  // "bar_length_feet", "bar_length_mismatch", "nominal_diameter_outer", ...).
  std::vector<std::pair<std::string, int>> warning_counts;
  // Count of a warning code (0 when absent).
  int WarningCount(std::string_view code) const;
};

struct IfcImportResult {
  std::optional<model::Cage> cage;  // absent when errors were found (unless keep_partial)
  IfcImportReport report;
  std::vector<Problem> problems;  // errors and warnings, where = "line N, #id ENTITY"
};

// Imports the bars of an IFC STEP file held in `bytes`. Never throws on bad input; every
// problem is returned. Thread-safe (no shared state). `source_name` goes into messages and
// Cage::source ("ifc:<source_name>").
IfcImportResult ImportIfc(std::string_view bytes, std::string_view source_name,
                          const IfcImportOptions& options = {});

// Reads the file and imports it; a file that cannot be read gives an error problem.
IfcImportResult ImportIfcFile(const std::string& path, const IfcImportOptions& options = {});

// The report and the problems as a JSON document (2-space indented, stable key order).
std::string WriteIfcImportReportJson(const IfcImportReport& report,
                                     const std::vector<Problem>& problems);

}  // namespace rebarcell::formats
