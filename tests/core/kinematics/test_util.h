#pragma once
// Helpers shared by the kinematics tests: where the default cell lives, a cached model.

#include <cstdlib>
#include <string>

#include "core/formats/cell_json.h"
#include "core/kinematics/cell_model.h"

namespace rebarcell::kinematics::testing {

inline std::string DefaultCellPath() { return std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json"; }

// The default cell, read once per test binary.
inline const CellModel& DefaultCell() {
  static const CellModel cell = formats::LoadCellModel(DefaultCellPath());
  return cell;
}

inline double Deg(double d) { return d * 3.14159265358979323846 / 180.0; }

}  // namespace rebarcell::kinematics::testing
