#include "core/model/rebar.h"

#include <array>
#include <utility>

namespace rebarcell::model {
namespace {
constexpr std::array<std::pair<ShapeKind, std::string_view>, 7> kShapeNames{{
    {ShapeKind::kStraight, "straight"},
    {ShapeKind::kL, "L"},
    {ShapeKind::kU, "U"},
    {ShapeKind::kClosedLink, "closed_link"},
    {ShapeKind::kHoop, "hoop"},
    {ShapeKind::kHelix, "helix"},
    {ShapeKind::kPolyline, "polyline"},
}};
}  // namespace

std::string_view ToString(ShapeKind shape) {
  for (const auto& [k, name] : kShapeNames) {
    if (k == shape) return name;
  }
  return "polyline";
}

std::optional<ShapeKind> ShapeKindFromString(std::string_view text) {
  for (const auto& [k, name] : kShapeNames) {
    if (name == text) return k;
  }
  return std::nullopt;
}

double MassPerMetreKg(double diameter_m) {
  const double d_mm = diameter_m * 1000.0;
  return 0.00617 * d_mm * d_mm;
}

double MinMandrelDiameterM(double diameter_m) {
  return (diameter_m <= 0.016 + 1e-12 ? 4.0 : 7.0) * diameter_m;
}

double MinCenterlineBendRadiusM(double diameter_m) {
  return MinMandrelDiameterM(diameter_m) / 2.0 + diameter_m / 2.0;
}

geometry::SampledCurve Rebar::SampledCenterline_Rebar() const {
  return geometry::SampleCenterline(centerline_Rebar);
}

geometry::SampledCurve Rebar::SampledCenterline_Cage() const {
  geometry::SampledCurve c = SampledCenterline_Rebar();
  for (auto& p : c.points) p = X_CageRebar * p;
  return c;
}

double Rebar::length_m() const { return geometry::DevelopedLength(centerline_Rebar); }

double Rebar::mass_kg() const { return length_m() * MassPerMetreKg(diameter_m); }

std::string Rebar::label() const {
  return mark.empty() ? "#" + std::to_string(id.value()) : mark;
}

}  // namespace rebarcell::model
