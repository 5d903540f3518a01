#pragma once
// Crossing detection: where two bars' centrelines pass within (d1 + d2)/2 + a gap tolerance.
// Uses a spatial index over centreline segments, not all pairs of bars.

#include <vector>

#include <Eigen/Core>

#include "core/model/cage.h"

namespace rebarcell::model {

// One place where two bars meet. A pair of bars can meet in several places (a U-bar crossing a
// straight bar with both legs): each contiguous contact region is one crossing. bar_a < bar_b.
struct Crossing {
  RebarId bar_a;
  RebarId bar_b;
  Eigen::Vector3d p_Cage;       // midpoint of the closest points of the two centrelines
  Eigen::Vector3d dir_a_Cage;   // unit tangent of bar_a there
  Eigen::Vector3d dir_b_Cage;   // unit tangent of bar_b there
  double s_a_m = 0.0;           // arc length along bar_a's centreline
  double s_b_m = 0.0;           // arc length along bar_b's centreline
  double distance_m = 0.0;      // centreline-to-centreline distance
  double clearance_m = 0.0;     // distance_m - (d_a + d_b)/2; negative means overlap
};

struct CrossingOptions {
  // Bars whose surfaces are at most this far apart count as crossing. Generated cages use a
  // 5 mm clear gap at crossings, so the default finds them with 1 mm to spare.
  double gap_tolerance_m = 0.006;
};

// All crossings, sorted by (bar_a, bar_b, s_a_m). Deterministic.
std::vector<Crossing> FindCrossings(const Cage& cage, const CrossingOptions& options = {});

// Reference implementation over all pairs of bars and all pairs of segments; same result as
// FindCrossings. For tests only: quadratic.
std::vector<Crossing> FindCrossingsBruteForce(const Cage& cage, const CrossingOptions& options = {});

}  // namespace rebarcell::model
