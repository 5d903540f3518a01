#pragma once
// Bar centrelines as polylines with a bend radius at each inner vertex, sampled into dense
// point chains with bounded chord error. Lengths in metres.

#include <vector>

#include <Eigen/Core>

namespace rebarcell::geometry {

// A centreline: straight legs between `vertices`, each inner vertex rounded by a circular arc of
// radius `bend_radius_m[i]` (centreline radius; 0 means a sharp corner, e.g. for curves that
// come already sampled). `bend_radius_m` has one entry per vertex; the end entries are ignored.
struct BentPolyline {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<double> bend_radius_m;
};

// Default chord error for sampling: 0.5 mm.
inline constexpr double kDefaultChordErrorM = 0.5e-3;

// A dense centreline: points and the arc length at each point (s[0] = 0).
struct SampledCurve {
  std::vector<Eigen::Vector3d> points;
  std::vector<double> s;

  double length() const { return s.empty() ? 0.0 : s.back(); }
  // Point at arc length `s_m` (clamped to [0, length]), linear between samples.
  Eigen::Vector3d PointAt(double s_m) const;
  // Unit tangent at arc length `s_m` (of the sample segment that contains it).
  Eigen::Vector3d TangentAt(double s_m) const;
};

// Samples the legs and bend arcs. Arcs are split so that the sagitta of each chord is at most
// `chord_error_m`. When two bends would overlap on a leg (tangent lengths longer than the leg),
// the radii are reduced so that the tangent points meet, and the curve stays G1 where it can;
// `BendRadiusFits` tells beforehand whether that will happen. Consecutive duplicate vertices are
// dropped. Precondition: at least 2 distinct vertices (otherwise throws std::invalid_argument).
SampledCurve SampleCenterline(const BentPolyline& line, double chord_error_m = kDefaultChordErrorM);

// Developed (centreline) length: straight parts plus r * (turn angle) for each arc, with the
// same radius reduction as SampleCenterline.
double DevelopedLength(const BentPolyline& line);

// True when every bend's tangent length fits on its adjacent legs without reduction.
bool BendRadiusFits(const BentPolyline& line);

// Turning angle (radians, in [0, pi]) at inner vertex i of `line`; 0 at the ends and where a
// leg next to the vertex has no length.
double TurnAngle(const BentPolyline& line, std::size_t i);

}  // namespace rebarcell::geometry
