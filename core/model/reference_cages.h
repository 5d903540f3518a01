#pragma once
// The six reference cages rc1 ... rc6 of ARCHITECTURE.md §6 (full detail in
// shared/notes/rebar-domain.md §6), generated parametrically and deterministically, each with
// its supplementary data (installation order, grips, ties, tie instructions). Cell scale 1:2.
//
// Cage frame of every generated cage: x along the length, y across, z up, origin at the lower
// corner of the envelope of the concrete outline. X_CellCage is left unset (the cell places it).
// Bars that cross sit with a clear gap (`crossing_gap_m`, default 5 mm); bars that sit inside a
// bend (corner bars of links, verticals inside hoops) get the sampling chord error (0.5 mm) on top,
// so that the sampled centrelines keep the clear gap too. Counts per group use the notes' rule
// n = 1 + ceil(length of the crossing bars / max spacing), spread evenly over the free span.
// All generators are pure functions (thread-safe) and throw std::invalid_argument naming the
// parameter when a parameter makes the cage impossible (e.g. a spacing <= 0).

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/model/cage.h"

namespace rebarcell::model {

// The six reference cages of rebar-domain.md §6: "rc1" ... "rc6". GenerateReferenceCage also
// accepts "mini" (GenerateMiniMat below).
std::vector<std::string> ReferenceCageNames();
// Every name GenerateReferenceCage accepts: the six, then "mini".
std::vector<std::string> GeneratedCageNames();
// True for a name in GeneratedCageNames() (variants such as rc3's helix are not names).
bool IsGeneratedCageName(std::string_view name);

// Generates reference cage `name` ("rc1" ... "rc6") with its default parameters. `variant` is
// "" for the default; rc3 also accepts "helix" (one helix instead of the 31 hoops); rc1, rc2
// and rc3 (hoops) accept "jig" (built on a jig that holds the straight bars at their ends, the
// closed links or hoops slid on over them along x; named "rc1-jig", "rc2-jig", "rc3-jig": see
// Rc1Params::jig_height_m; plan them with cells/beam-jig.json).
// Throws std::invalid_argument naming the bad name or variant.
Cage GenerateReferenceCage(std::string_view name, std::string_view variant = "");

// rc1 beam_rect: 4 φ12 bottom, 3 φ10 top, 2 φ8 skin bars, 21 closed φ6 stirrups with 135° hooks.
struct Rc1Params {
  double length_m = 3.0, width_m = 0.25, height_m = 0.45, cover_m = 0.025;
  double bottom_diameter_m = 0.012, top_diameter_m = 0.010, skin_diameter_m = 0.008;
  double stirrup_diameter_m = 0.006;
  int bottom_count = 4, top_count = 3;
  double stirrup_spacing_max_m = 0.145;
  double stirrup_end_distance_m = 0.050;  // first and last stirrup from the ends
  double hook_tail_diameters = 10.0;      // straight end after each 135° hook, in bar diameters
  double crossing_gap_m = kDefaultCrossingGapM;
  // 0: the beam lies on the table (the reference cage as rebar-domain.md specifies it; its
  // bottom ties have no open side there). > 0 (variant "jig"): the beam is built on a jig, its
  // lowest bar this high above the table, so that the tying tool reaches the bottom corners
  // from outside and below and the bottom bars from below. The jig is two posts beyond the bar
  // ends, their tops `jig_post_clearance_m` below the cage so that a stirrup slid off an end
  // passes over them; the holders that keep the longitudinal bars in place until the stirrups
  // are tied (they open for a stirrup sliding past) are not modelled.
  double jig_height_m = 0.0;
  double jig_post_clearance_m = 0.10;
  double jig_post_offset_m = 0.05;  // from the bar ends, along the beam
  double jig_post_thickness_m = 0.04;
};
Cage GenerateRc1(const Rc1Params& p = {});
// The jig height of rc1's variant "jig" (plan it with cells/beam-jig.json, whose gantries reach
// high enough to pass over the raised beam).
inline constexpr double kRc1JigHeightM = 0.62;

// rc2 column_sq8 (built lying, axis along x): 8 φ10 verticals, 25 levels of a square and a
// diamond φ6 link.
struct Rc2Params {
  double length_m = 2.5, width_m = 0.25, cover_m = 0.025;
  double vertical_diameter_m = 0.010, link_diameter_m = 0.006;
  double level_spacing_max_m = 0.100;
  double level_end_distance_m = 0.050;
  double hook_tail_diameters = 10.0;
  double crossing_gap_m = kDefaultCrossingGapM;
  // > 0 (variant "jig"): the column built on a jig as rc1's (Rc1Params::jig_height_m): the 8
  // verticals held at their ends by two posts, the squares and diamonds slid on over them.
  double jig_height_m = 0.0;
  double jig_post_clearance_m = 0.10;
  double jig_post_offset_m = 0.05;
  double jig_post_thickness_m = 0.04;
};
Cage GenerateRc2(const Rc2Params& p = {});
inline constexpr double kRc2JigHeightM = kRc1JigHeightM;

// rc3 pile (lying, axis along x): 10 φ12 verticals on a circle, 31 φ6 hoops (or one helix),
// 3 φ10 stiffening rings.
struct Rc3Params {
  bool helix = false;
  double length_m = 3.0, pile_diameter_m = 0.45, end_cover_m = 0.025;
  double vertical_circle_diameter_m = 0.346;
  int vertical_count = 10;
  double vertical_diameter_m = 0.012, hoop_diameter_m = 0.006, ring_diameter_m = 0.010;
  double hoop_spacing_max_m = 0.100;  // hoop spacing, or helix pitch
  double hoop_end_distance_m = 0.040;
  std::vector<double> ring_positions_m = {0.3, 1.5, 2.7};
  double crossing_gap_m = kDefaultCrossingGapM;
  // > 0 (variant "jig", hoops only): the pile built on a jig as rc1's (Rc1Params::jig_height_m):
  // the 10 verticals held at their ends by two posts, the rings slid in along x inside them,
  // then the hoops slid on over them.
  double jig_height_m = 0.0;
  double jig_post_clearance_m = 0.10;
  double jig_post_offset_m = 0.05;
  double jig_post_thickness_m = 0.04;
};
Cage GenerateRc3(const Rc3Params& p = {});
inline constexpr double kRc3JigHeightM = kRc1JigHeightM;

// rc4 footing_pad: bottom mat φ10 @ <= 100, top mat φ8 @ <= 150, φ8 edge U-bars on 4 faces
// (one per top-mat bar), 3 x 3 chairs.
struct Rc4Params {
  double length_m = 1.5, width_m = 1.5, depth_m = 0.5, cover_m = 0.025;
  double bottom_diameter_m = 0.010, top_diameter_m = 0.008, u_diameter_m = 0.008;
  double bottom_spacing_max_m = 0.100, top_spacing_max_m = 0.150;
  double u_leg_m = 0.300;  // from the face to the end of a leg
  int chairs_x = 3, chairs_y = 3;
  double chair_size_m = 0.04;
  double crossing_gap_m = kDefaultCrossingGapM;
  // Straight bars are gripped at this fraction of their length from each end (then slid clear
  // of crossings); the top mat further out than the usual 0.22 (docs/decisions.md, "Mat bars").
  double bottom_grip_fraction = 0.22;
  double top_grip_fraction = 0.18;
};
Cage GenerateRc4(const Rc4Params& p = {});

// rc5 wall_2face lying flat: per face 14 φ8 verticals (inner, along y) and 11 φ8 horizontals
// (outer, along x), 22 φ6 end U-bars, 20 φ6 S-links, 6 spacers between the faces.
struct Rc5Params {
  double length_m = 2.0, height_m = 1.5, thickness_m = 0.2, cover_m = 0.025;
  double bar_diameter_m = 0.008, u_diameter_m = 0.006, s_diameter_m = 0.006;
  double spacing_max_m = 0.150;
  double u_leg_m = 0.300;
  int chairs_x = 3, chairs_y = 2;
  double chair_size_m = 0.04;
  double crossing_gap_m = kDefaultCrossingGapM;
};
Cage GenerateRc5(const Rc5Params& p = {});

// rc6 bridge_base_slab_1to2: 38 A (φ10, long direction, both mats), 74 B (φ8, short direction),
// 112 C U-bars (φ8) closing every A pair on the short faces and every B pair on the long faces,
// 7 x 3 chairs under the top mat.
struct Rc6Params {
  double length_m = 3.6, width_m = 1.8, depth_m = 0.5, cover_m = 0.030;
  double a_diameter_m = 0.010, b_diameter_m = 0.008, c_diameter_m = 0.008;
  double a_spacing_max_m = 0.100, b_spacing_max_m = 0.100;
  double c_leg_m = 0.350;  // from the face to the end of a leg
  int chairs_x = 7, chairs_y = 3;
  double chair_size_m = 0.04;
  double crossing_gap_m = kDefaultCrossingGapM;
};
Cage GenerateRc6(const Rc6Params& p = {});

// mini: not one of the six reference cages of rebar-domain.md, a small single mat for demos and
// end-to-end tests of the service (it plans completely in seconds): 4 short bars (φ8, along y)
// on the table, 3 long bars (φ10, along x) on top, perimeter plus alternate interior ties.
struct MiniMatParams {
  double length_m = 1.3, width_m = 0.8, cover_m = 0.025;
  int x_bars = 3, y_bars = 4;
  double x_diameter_m = 0.010, y_diameter_m = 0.008;
  double crossing_gap_m = kDefaultCrossingGapM;
};
Cage GenerateMiniMat(const MiniMatParams& p = {});

}  // namespace rebarcell::model
