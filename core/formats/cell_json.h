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

// The text of the cell file at `path` with its "extends" chain resolved (docs/formats/
// cell-json.md): the base cell with the file laid over it as a JSON merge patch, or the file's
// own bytes when it extends nothing. It is what ReadCellJsonFile parses and what a plan's cell
// hash is taken over, so a plan made in an extending cell no longer matches once its base
// changes. `text` is nullopt when a file cannot be read or a base is not a JSON object; the
// reason is in `problems` (pointer "" for the file itself, "/extends" for a base).
struct CellFileText {
  std::optional<std::string> text;
  std::vector<Problem> problems;
};
CellFileText ReadCellFileText(const std::string& path);

// Reads the file at `path` (its "extends" resolved) and parses it; an unreadable file is a
// Problem with an empty pointer.
CellReadResult ReadCellJsonFile(const std::string& path);

// Reads `path` and builds the model; throws std::runtime_error listing every problem when the
// file is invalid. For programs and tests that need a cell and cannot go on without one.
kinematics::CellModel LoadCellModel(const std::string& path);

}  // namespace rebarcell::formats
