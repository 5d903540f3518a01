#pragma once
// Tie points from the crossings of a cage (model::FindCrossings) under a tie pattern, and the
// tie frame the planner expects (model::TiePoint::X_CageTie: origin at the crossing, z = the
// tying tool's approach direction pointing from the tool into the crossing, x along the bar
// placed earlier). Pure functions; thread-safe.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/geometry/rigid_transform.h"
#include "core/model/cage.h"
#include "core/model/crossings.h"

namespace rebarcell::sequencing {

// Which crossings get a tie (rebar-domain.md §3.1, ARCHITECTURE.md §6).
enum class TiePatternKind {
  kAll,                 // every crossing, laps included
  kPerimeterAlternate,  // mats: every perimeter crossing + a checkerboard of the interior ones;
                        // bent bars (links, U-bars, hoops): every corner crossing + alternate
                        // ones; the default
  kEveryNth,            // every n-th crossing of the sorted crossing list
};

struct TiePattern {
  TiePatternKind kind = TiePatternKind::kPerimeterAlternate;
  int n = 2;  // kEveryNth only, >= 1
};

// "all", "perimeter-alternate" (also "default"), "every-N" with N >= 1 (e.g. "every-3").
// Returns nullopt and sets `error` to a sentence naming the text when it is none of these.
std::optional<TiePattern> ParseTiePattern(std::string_view text, std::string* error = nullptr);
// The text ParseTiePattern reads back.
std::string ToString(const TiePattern& pattern);

// True when the two bars of `c` cross at an angle (|cos| < 0.5); false for laps (bars lying
// side by side, e.g. a U-bar leg beside the bar it closes).
bool IsPerpendicularCrossing(const model::Crossing& c);

// One flag per crossing of `crossings` (FindCrossings order): true where `pattern` puts a tie.
// Mats are recognised from the geometry: a crossing of two perpendicular straight bars; a bar's
// index in its mat is its rank among the perpendicular straight bars crossing it, so perimeter
// = first or last on either bar and the checkerboard is (rank on a + rank on b) even. A crossing
// of a bent bar is a corner when it lies on a bend of that bar (within the bend arc plus the
// diameters of both bars of a vertex turning by more than 30°). Laps are tied only by kAll (the
// sequencer adds them where a bar would otherwise have fewer than two ties).
std::vector<bool> SelectTieCrossings(const model::Cage& cage,
                                     const std::vector<model::Crossing>& crossings,
                                     const TiePattern& pattern);

// The normal candidates of the tool axis at a crossing: ±(dir_a × dir_b) for bars that cross,
// and for laps the four directions perpendicular to the bars (±z projected, ± the horizontal
// perpendicular). Unit vectors in the Cage frame, deterministic order.
std::vector<Eigen::Vector3d> ApproachCandidates(const model::Crossing& c);

// The tie frame at crossing `c`: origin c.p_Cage, x along the tangent of the bar placed earlier
// (`earlier` must be c.bar_a or c.bar_b), z = `approach_Cage` made perpendicular to x (the
// direction from the tool into the crossing), y = z × x. Throws std::logic_error for an
// `earlier` that is neither bar, or an approach parallel to the bar.
geometry::RigidTransform TieFrame(const model::Crossing& c, model::RebarId earlier,
                                  const Eigen::Vector3d& approach_Cage);

}  // namespace rebarcell::sequencing
