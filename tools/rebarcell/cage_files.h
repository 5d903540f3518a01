#pragma once
// Loading a cage file for the CLI, whatever its format: one place that turns a path into a
// model::Cage plus every problem found, so that each command that takes a CAGE argument
// (cage info, cage validate, plan, sequence, ...) accepts the same files.

#include <optional>
#include <string>
#include <vector>

#include "core/formats/problem.h"
#include "core/model/cage.h"

namespace rebarcell::cli {

// The result of LoadCageFile. `cage` is set exactly when `problems` has no error.
struct LoadedCage {
  std::optional<model::Cage> cage;
  std::vector<formats::Problem> problems;
  std::string format;  // "cage-json" or "ifc"; empty when the file could not be read
};

// Reads `path` ("-" reads standard input) by its extension: .ifc as an IFC export, anything
// else as cage JSON v1 (docs/formats/cage-json.md). A file that cannot be read is one error
// problem naming the path and the reason. Never throws on bad input. Not thread-safe only in
// that it reads standard input for "-".
LoadedCage LoadCageFile(const std::string& path);

}  // namespace rebarcell::cli
