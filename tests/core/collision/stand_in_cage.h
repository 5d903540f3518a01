#pragma once
// TEMPORARY stand-in for model::GenerateReferenceCage until the model module's reference cages
// land on main: slabs like rc6 (A phi 10 along x, B phi 8 along y in two mats with a 5 mm gap
// at the crossings, U-bars phi 8 along the two long edges), with the bar count of the named
// reference cage. Not the reference cages: only for collision tests and benchmarks meanwhile.

#include <string>

#include "core/model/cage.h"
#include "tests/core/collision/hand_cell.h"

namespace rebarcell::collision::testing {

inline model::Cage StandInCage(const std::string& name) {
  // Bars of the real cage: rc1 30, rc2 58, rc3 44, rc4 98, rc5 92, rc6 224.
  int n_a = 19, n_b = 37, n_c = 112;
  if (name == "rc1") { n_a = 3; n_b = 6; n_c = 12; }
  if (name == "rc2") { n_a = 5; n_b = 11; n_c = 26; }
  if (name == "rc3") { n_a = 4; n_b = 8; n_c = 20; }
  if (name == "rc4") { n_a = 8; n_b = 16; n_c = 50; }
  if (name == "rc5") { n_a = 8; n_b = 15; n_c = 46; }
  model::Cage c;
  c.name = name + " stand-in";
  const double length_x = 3.6 * n_b / 37.0;
  const double width_y = 1.8 * n_a / 19.0;
  int id = 1;
  for (int layer = 0; layer < 2; ++layer) {
    const double z = layer == 0 ? 0.005 : 0.445;
    for (int i = 0; i < n_a; ++i) {
      const double y = 0.05 + (width_y - 0.1) * i / std::max(1, n_a - 1);
      c.bars.push_back(StraightBar(id++, "A-" + std::to_string(i + n_a * layer + 1), 0.010, {0.038, y, z},
                                   {length_x - 0.038, y, z}));
    }
    for (int i = 0; i < n_b; ++i) {
      const double x = 0.05 + (length_x - 0.1) * i / std::max(1, n_b - 1);
      c.bars.push_back(StraightBar(id++, "B-" + std::to_string(i + n_b * layer + 1), 0.008, {x, 0.038, z + 0.014},
                                   {x, width_y - 0.038, z + 0.014}));
    }
  }
  for (int i = 0; i < n_c; ++i) {
    const double y = (i % 2 == 0) ? 0.03 : width_y - 0.03;
    const double x = 0.07 + (length_x - 0.2) * (i / 2) / std::max(1, n_c / 2 - 1);
    c.bars.push_back(UBar(id++, "C-" + std::to_string(i + 1), 0.008, x, x + 0.05, y, 0.47, 0.01, 0.02));
  }
  return c;
}

}  // namespace rebarcell::collision::testing
