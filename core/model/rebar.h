#pragma once
// One reinforcing bar: its identity, shape, diameter and centreline. SI units.

#include <optional>
#include <string>
#include <string_view>

#include "core/geometry/polyline.h"
#include "core/geometry/rigid_transform.h"
#include "core/model/ids.h"

namespace rebarcell::model {

enum class ShapeKind { kStraight, kL, kU, kClosedLink, kHoop, kHelix, kPolyline };

// "straight", "L", "U", "closed_link", "hoop", "helix", "polyline".
std::string_view ToString(ShapeKind shape);
std::optional<ShapeKind> ShapeKindFromString(std::string_view text);

// Steel density based mass per metre: 0.00617 * d^2 kg/m with d in mm (rebar-domain.md §1.1).
double MassPerMetreKg(double diameter_m);

// Minimum mandrel (bending former) diameter, EN 1992-1-1 Table 8.1N: 4 d for d <= 16 mm,
// 7 d above. The centreline bend radius is then mandrel/2 + d/2.
double MinMandrelDiameterM(double diameter_m);
double MinCenterlineBendRadiusM(double diameter_m);

// A bar. `centerline_Rebar` is given in the bar's own frame Rebar, placed in the cage by
// X_CageRebar. Value type; thread-compatible.
struct Rebar {
  RebarId id;
  std::string mark;   // BIM mark / name, e.g. "A-17" or the IFC Tag; used in messages
  std::string group;  // group label A / B / C / ... (role in the cage)
  ShapeKind shape = ShapeKind::kStraight;
  double diameter_m = 0.0;  // nominal diameter
  std::string grade;        // e.g. "B500B"; may be empty
  geometry::BentPolyline centerline_Rebar;
  geometry::RigidTransform X_CageRebar;

  // Centreline sampled with the default chord error, in the Rebar frame.
  geometry::SampledCurve SampledCenterline_Rebar() const;
  // The same points mapped into the Cage frame.
  geometry::SampledCurve SampledCenterline_Cage() const;
  double length_m() const;  // developed length of the centreline
  double mass_kg() const;   // length * MassPerMetreKg(diameter)
  // A label for messages: the mark when there is one, else "#<id>".
  std::string label() const;
};

}  // namespace rebarcell::model
