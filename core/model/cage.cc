#include "core/model/cage.h"

namespace rebarcell::model {

const Rebar* Cage::FindBar(RebarId id) const {
  for (const auto& b : bars) {
    if (b.id == id) return &b;
  }
  return nullptr;
}

double Cage::total_length_m() const {
  double s = 0.0;
  for (const auto& b : bars) s += b.length_m();
  return s;
}

double Cage::total_mass_kg() const {
  double s = 0.0;
  for (const auto& b : bars) s += b.mass_kg();
  return s;
}

}  // namespace rebarcell::model
