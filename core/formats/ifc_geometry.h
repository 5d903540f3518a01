#pragma once
// Curve pieces of an IFC directrix (straight segments and circular arcs), their parameter
// ranges, trimming, and the conversion into a BentPolyline. Internal to the IFC importer;
// exposed for its unit tests. SI units (metres, radians); parameters in the file's own units.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/geometry/polyline.h"
#include "core/model/rebar.h"

namespace rebarcell::formats::internal {

// A straight segment p0 -> p1, or a circular arc from p0 about `axis` (unit, right-handed)
// through `angle` radians (> 0) around `centre`. [u0, u1] is its range in the directrix's
// parameter space (IFC semantics), used for StartParam/EndParam.
struct CurvePiece {
  bool arc = false;
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1 = Eigen::Vector3d::Zero();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  double radius = 0.0;
  double angle = 0.0;
  double u0 = 0.0;
  double u1 = 0.0;

  double length() const;
  // Point at fraction f in [0, 1] of the piece.
  Eigen::Vector3d PointAt(double f) const;
};

using CurvePath = std::vector<CurvePiece>;

// A general affine map x -> A x + t (mapped items may scale or mirror).
struct Affine {
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Affine operator*(const Affine& o) const { return {A * o.A, A * o.t + t}; }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return A * p + t; }
  // Uniform scale s when A = s Q with Q orthogonal (within 1e-9 relative); nullopt otherwise.
  std::optional<double> UniformScale() const;
};

// The arc through three points (IfcArcIndex); nullopt when they are collinear or coincide.
std::optional<CurvePiece> ArcThroughPoints(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                           const Eigen::Vector3d& c);

// The piece run backwards (parameters mirrored about `u_total`).
CurvePiece Reversed(const CurvePiece& p, double u_total);

// Total parameter range [path.front().u0, path.back().u1] (0 for an empty path).
double ParamEnd(const CurvePath& path);
double PathLength(const CurvePath& path);

// The part of `path` between parameters s < e (clipped to the path's range).
CurvePath TrimPath(const CurvePath& path, double s, double e);

// Applies `X` to every piece. Arcs stay arcs under a similarity; under a non-uniform map they
// are sampled into segments with chord error <= chord_error_m (measured after the map).
CurvePath Transform(const CurvePath& path, const Affine& X, double chord_error_m);

// Vertices and bend radii: each arc becomes one corner vertex per sub-arc of at most 90 deg,
// with its radius (exact: BentPolyline's fillets reproduce the arc). Collinear and duplicate
// vertices are dropped. `max_gap_m` receives the largest gap between consecutive pieces.
geometry::BentPolyline ToBentPolyline(const CurvePath& path, double* max_gap_m);

// Shape of a centreline from its geometry alone (diameter for the thresholds).
model::ShapeKind ClassifyShape(const geometry::BentPolyline& line, double diameter_m);

}  // namespace rebarcell::formats::internal
