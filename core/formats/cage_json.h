#pragma once
// Cage JSON v1: the rebarcell file format for a rebar cage (docs/formats/cage-json.md, schema
// api/schemas/cage.schema.json). Units are declared in the file ("units": {"length": "mm"|"m",
// "angle": "deg"|"rad"}) and every dimensioned field name ends in the declared unit
// ("diameter_mm", "xyz_m", "rxyz_deg"); values are converted to SI at this edge.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/formats/problem.h"
#include "core/model/cage.h"

namespace rebarcell::formats {

enum class LengthUnit { kMillimetre, kMetre };
enum class AngleUnit { kDegree, kRadian };

struct CageReadOptions {
  // Bars whose surfaces overlap by more than this are reported (an error): the cage cannot be
  // built as drawn. Default 1 mm (model::kDefaultContactToleranceM). Never enlarge it to make a
  // file pass: it protects the collision checks downstream.
  double contact_tolerance_m = model::kDefaultContactToleranceM;
  // Run the bar-overlap check (model::FindCrossings). It needs valid geometry for every bar, so
  // it only runs when no other error was found.
  bool check_overlaps = true;
};

// What ReadCageJson returns: the cage when there are no errors (warnings allowed), and every
// problem found, each with its RFC 6901 JSON pointer ("/bars/3/diameter_mm"), in the order of
// the file. `cage` is empty exactly when HasErrors(problems).
struct CageReadResult {
  std::optional<model::Cage> cage;
  std::vector<Problem> problems;
};

// Parses and validates a cage JSON v1 document. Never throws on bad input: everything wrong
// with the text is a Problem (syntax errors carry "line L, column C" in their message and an
// empty pointer). Thread-safe: a pure function of its arguments.
CageReadResult ReadCageJson(std::string_view text, const CageReadOptions& options = {});

struct CageWriteOptions {
  // Units of the written file. Metres (the default) round-trip every length bit for bit;
  // millimetres are easier to read and round-trip to within one unit in the last place.
  LengthUnit length = LengthUnit::kMetre;
  // Declared angle unit. The writer gives rotations as unit quaternions, so this only fills in
  // the "units" block.
  AngleUnit angle = AngleUnit::kRadian;
};

// Writes `cage` as cage JSON v1: fixed key order, two-space indentation, numbers in the
// shortest form that reads back to the same double, rotations as unit quaternions wxyz chosen
// so that ReadCageJson followed by WriteCageJson gives the same bytes. Deterministic.
// Thread-safe. Throws std::invalid_argument for a cage that has non-finite numbers (a caller
// bug: the model never holds them when it comes from ReadCageJson or the generator).
std::string WriteCageJson(const model::Cage& cage, const CageWriteOptions& options = {});

// "mm" / "m" and "deg" / "rad".
std::string_view ToString(LengthUnit unit);
std::string_view ToString(AngleUnit unit);

}  // namespace rebarcell::formats
