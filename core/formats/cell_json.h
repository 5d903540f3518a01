#pragma once
// Reader of the cell description JSON (docs/formats/cell-json.md; cells/default.json). It
// validates everything and returns every problem at once, each with its JSON pointer.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/formats/problem.h"
#include "core/kinematics/cell_model.h"

namespace rebarcell::formats {

struct CellReadResult {
  // Set when there is no error (warnings may remain in `problems`).
  std::optional<kinematics::CellDescription> cell;
  std::vector<Problem> problems;
};

// Parses and validates a cell description. Never throws on bad input: a syntax error, a missing
// or misspelt field, a value out of range, an inconsistent arm (URDF joints vs OPW parameters),
// a home outside the limits or the gantry order: each becomes a Problem with its pointer.
// Thread-safe (pure function).
CellReadResult ReadCellJson(std::string_view text);

// Reads the file at `path`; an unreadable file is a Problem with an empty pointer.
CellReadResult ReadCellJsonFile(const std::string& path);

// Reads `path` and builds the model; throws std::runtime_error listing every problem when the
// file is invalid. For programs and tests that need a cell and cannot go on without one.
kinematics::CellModel LoadCellModel(const std::string& path);

}  // namespace rebarcell::formats
