#include "core/model/reference_cages.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>

#include "core/geometry/segment_distance.h"
#include "core/model/crossings.h"

namespace rebarcell::model {
namespace {

using Eigen::Vector3d;
using geometry::BentPolyline;
using geometry::RigidTransform;

constexpr double kPi = std::numbers::pi;
// Extra clearance for bars that sit on the inside of a bend: the sampled arc (chords) comes
// closer by up to the chord error.
constexpr double kChordMargin = geometry::kDefaultChordErrorM;
// A tie closer than this to a grip point needs that gripper out of the way (tool radius 45 mm
// plus gripper jaw), so the tie is made last, after that robot released the bar.
constexpr double kReleaseDistanceM = 0.10;
const Vector3d kX = Vector3d::UnitX();
const Vector3d kY = Vector3d::UnitY();
const Vector3d kZ = Vector3d::UnitZ();

// What a bar is in its cage, for the tie pattern and the installation order.
enum class Role {
  kMatX,        // mat bar along x (index across y)
  kMatY,        // mat bar along y (index across x)
  kUBar,        // edge U-bar
  kSLink,       // through-thickness link
  kLongCorner,  // longitudinal corner bar of a beam or column
  kLongOther,   // other longitudinal bar
  kLink,        // closed link / stirrup (index = level)
  kDiamond,     // diamond link (index = level)
  kVertical,    // pile vertical (index around the circle)
  kHoop,        // pile hoop (index along the pile)
  kRing,        // stiffening ring
  kHelix,
};

// A grip wish: a point near the bar (or a fraction of its developed length) and the preferred
// tool axis (into the bar). `radial`: the tool axis points at the x-parallel axis through p.
struct GripSpec {
  double fraction = -1.0;
  Vector3d p_Cage = Vector3d::Zero();
  Vector3d z_hint = -Vector3d::UnitZ();
  bool radial = false;
};

struct BarInfo {
  Role role = Role::kMatX;
  int layer = 0;
  int index = 0;
  int count = 0;
  int stage = 0;
  std::vector<GripSpec> grips;  // robot 0, then robot 2
};

void Require(bool ok, const char* what, double value) {
  if (!ok) {
    throw std::invalid_argument(std::string(what) + " is out of range: " + std::to_string(value));
  }
}

// Number of bars for a max spacing over a nominal span (rebar-domain.md §6.1).
int CountFor(double nominal_span_m, double spacing_max_m) {
  return 1 + static_cast<int>(std::ceil(nominal_span_m / spacing_max_m - 1e-9));
}

std::vector<double> Spread(double lo, double hi, int n) {
  std::vector<double> v;
  if (n == 1) return {0.5 * (lo + hi)};
  for (int i = 0; i < n; ++i) v.push_back(lo + (hi - lo) * i / (n - 1));
  return v;
}

// Distance from both legs of a 90° corner (centreline corner of radius r) at which a bar sits
// when it must keep `sum` (sum of radii + gap) from the whole corner, straight legs and arc.
double CornerInset(double r, double sum) {
  if (sum >= r) return sum;
  return std::max(sum, r - (r - sum) / std::sqrt(2.0));
}

// Frame of a bar: origin at its first vertex, x along its first leg, z as close to cage z as
// possible (cage y for legs along z).
RigidTransform BarFrame(const std::vector<Vector3d>& v) {
  Vector3d x = Vector3d::UnitX();
  for (std::size_t i = 1; i < v.size(); ++i) {
    if ((v[i] - v[0]).norm() > 1e-9) {
      x = (v[i] - v[0]).normalized();
      break;
    }
  }
  Vector3d up = std::abs(x.dot(kZ)) > 0.9 ? kY : kZ;
  Vector3d z = (up - up.dot(x) * x).normalized();
  Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return RigidTransform(R, v[0]);
}

class Builder {
 public:
  Builder(std::string name, double gap) : gap_(gap) {
    cage_.name = std::move(name);
    cage_.source = "generator " + cage_.name;
  }

  // Adds a bar given in the Cage frame with the same bend radius at every inner vertex.
  int Add(const std::string& group, ShapeKind shape, double d, const std::vector<Vector3d>& v_Cage,
          double bend_radius_m, BarInfo info) {
    Rebar bar;
    bar.id = RebarId(static_cast<std::int64_t>(cage_.bars.size()));
    bar.mark = group + "-" + std::to_string(++counts_[group]);
    bar.group = group;
    bar.shape = shape;
    bar.diameter_m = d;
    bar.grade = "B500B";
    bar.X_CageRebar = BarFrame(v_Cage);
    const RigidTransform X_RebarCage = bar.X_CageRebar.inverse();
    for (std::size_t i = 0; i < v_Cage.size(); ++i) {
      bar.centerline_Rebar.vertices.push_back(X_RebarCage * v_Cage[i]);
      const bool inner = i > 0 && i + 1 < v_Cage.size();
      bar.centerline_Rebar.bend_radius_m.push_back(inner ? bend_radius_m : 0.0);
    }
    cage_.bars.push_back(std::move(bar));
    info_.push_back(std::move(info));
    return static_cast<int>(cage_.bars.size()) - 1;
  }

  // Straight bar from a to b, gripped at `grip_fraction` L and (1 - grip_fraction) L from above
  // (0.22 by default).
  int AddStraight(const std::string& group, double d, const Vector3d& a, const Vector3d& b,
                  BarInfo info, double grip_fraction = 0.22) {
    info.grips = {GripSpec{grip_fraction, {}, -kZ, false}, GripSpec{1.0 - grip_fraction, {}, -kZ, false}};
    return Add(group, ShapeKind::kStraight, d, {a, b}, 0.0, std::move(info));
  }

  void AddSupport(const Vector3d& centre, const Vector3d& size, const std::string& kind = "chair") {
    Support s;
    s.name = kind + "-" + std::to_string(cage_.supports.size() + 1);
    s.X_CageSupport = RigidTransform(centre);
    s.size_m = size;
    cage_.supports.push_back(std::move(s));
  }

  Cage& cage() { return cage_; }
  const std::vector<BarInfo>& info() const { return info_; }
  double gap() const { return gap_; }

 private:
  Cage cage_;
  std::vector<BarInfo> info_;
  std::map<std::string, int> counts_;
  double gap_;
};

// Closed rectangular link with 135° hooks, the rectangle [u0,u1] x [v0,v1] (centreline) in the
// plane o + u eu + v ev. Both hooks wrap corner (u0, v1) (corner (u1, v1) when `mirror`); their
// tails run into the core parallel to the corner's diagonal, one bend radius either side of it.
// The hook ends are offset by -delta / +delta along en so that they do not overlap each other.
std::vector<Vector3d> ClosedLink(const Vector3d& o, const Vector3d& eu, const Vector3d& ev,
                                 const Vector3d& en, double u0, double u1, double v0, double v1,
                                 double r, double tail_m, double delta, bool mirror) {
  const double s2 = std::sqrt(2.0);
  const double reach = r * std::tan(67.5 * kPi / 180.0) + tail_m;
  const Eigen::Vector2d e(1.0 / s2, -1.0 / s2);
  const Eigen::Vector2d h1(u0, v1 + r * s2);
  const Eigen::Vector2d h2(u0 - r * s2, v1);
  const Eigen::Vector2d t1 = h1 + reach * e;
  const Eigen::Vector2d t2 = h2 + reach * e;
  const std::vector<std::pair<Eigen::Vector2d, double>> local = {
      {t1, -delta}, {h1, -delta}, {{u0, v0}, 0.0}, {{u1, v0}, 0.0},
      {{u1, v1}, 0.0}, {h2, delta}, {t2, delta}};
  std::vector<Vector3d> out;
  for (const auto& [q, w] : local) {
    const double u = mirror ? u0 + u1 - q.x() : q.x();
    out.push_back(o + u * eu + q.y() * ev + w * en);
  }
  return out;
}

// Point nearest to `x` on a sampled curve: arc length, point, unit tangent.
struct CurvePoint {
  double s = 0.0;
  Vector3d p = Vector3d::Zero();
  Vector3d tangent = Vector3d::UnitX();
};
CurvePoint NearestOnCurve(const geometry::SampledCurve& c, const Vector3d& x) {
  CurvePoint best;
  double best_d = 1e300;
  for (std::size_t i = 0; i + 1 < c.points.size(); ++i) {
    const double t = geometry::ClosestParameterOnSegment(c.points[i], c.points[i + 1], x);
    const Vector3d q = c.points[i] + t * (c.points[i + 1] - c.points[i]);
    const double d = (q - x).norm();
    if (d < best_d - 1e-12) {
      best_d = d;
      best.s = c.s[i] + t * (c.s[i + 1] - c.s[i]);
      best.p = q;
      best.tangent = (c.points[i + 1] - c.points[i]).normalized();
    }
  }
  return best;
}

CurvePoint AtFraction(const geometry::SampledCurve& c, double f) {
  CurvePoint cp;
  cp.s = f * c.length();
  cp.p = c.PointAt(cp.s);
  cp.tangent = c.TangentAt(cp.s);
  return cp;
}

// Gripper clearance along the bar from a crossing (arc length): half the finger width along the
// bar (10 mm), the crossing bar's radius (up to 6 mm), the collision margin and some room.
constexpr double kGripCrossingClearanceM = 0.035;
constexpr double kGripMaxShiftM = 0.08;

// The grip point slid along the bar (at most kGripMaxShiftM, on the same straight stretch) to the
// nearest place at least kGripCrossingClearanceM from every crossing; where no such place
// exists, the place with the largest clearance.
CurvePoint ClearOfCrossings(const geometry::SampledCurve& c, const CurvePoint& cp,
                            const std::vector<double>& crossing_s) {
  auto clearance = [&](double s) {
    double d = 1e9;
    for (double x : crossing_s) d = std::min(d, std::abs(s - x));
    return d;
  };
  if (clearance(cp.s) >= kGripCrossingClearanceM) return cp;
  const double step = 0.0025;
  CurvePoint best = cp;
  double best_clear = clearance(cp.s);
  for (int k = 1; k * step <= kGripMaxShiftM + 1e-12; ++k) {
    for (double sign : {1.0, -1.0}) {
      const double s = cp.s + sign * k * step;
      if (s < 0.03 || s > c.length() - 0.03) continue;
      if (c.TangentAt(s).dot(cp.tangent) < std::cos(1e-3)) continue;  // left the straight stretch
      const double cl = clearance(s);
      if (cl >= kGripCrossingClearanceM) return CurvePoint{s, c.PointAt(s), c.TangentAt(s)};
      if (cl > best_clear + 1e-9) {
        best_clear = cl;
        best = CurvePoint{s, c.PointAt(s), c.TangentAt(s)};
      }
    }
  }
  return best;
}

// Frame with z as close to `z_hint` as possible while perpendicular to `x`.
RigidTransform FrameAt(const Vector3d& p, const Vector3d& x_dir, const Vector3d& z_hint) {
  const Vector3d x = x_dir.normalized();
  Vector3d z = z_hint - z_hint.dot(x) * x;
  if (z.norm() < 1e-6) {
    const Vector3d alt = std::abs(x.dot(kZ)) < 0.9 ? -kZ : kY;
    z = alt - alt.dot(x) * x;
  }
  z.normalize();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return RigidTransform(R, p);
}

// Ties selected among the crossings: one flag per crossing.
using TieSelector = std::function<std::vector<bool>(const Cage&, const std::vector<BarInfo>&,
                                                    const std::vector<Crossing>&)>;

// Mat rule (rebar-domain.md §3.1): every perimeter crossing of a mat plus a checkerboard of the
// interior ones. True when the crossing of bars a, b is a mat crossing to tie.
bool MatTie(const BarInfo& a, const BarInfo& b) {
  const bool ax = a.role == Role::kMatX, ay = a.role == Role::kMatY;
  const bool bx = b.role == Role::kMatX, by = b.role == Role::kMatY;
  if (!((ax && by) || (ay && bx)) || a.layer != b.layer) return false;
  const BarInfo& x = ax ? a : b;  // along x, indexed across y
  const BarInfo& y = ax ? b : a;
  const bool perimeter =
      x.index == 0 || x.index == x.count - 1 || y.index == 0 || y.index == y.count - 1;
  return perimeter || (x.index + y.index) % 2 == 0;
}

// MatTie for every crossing.
std::vector<bool> MatTies(const std::vector<BarInfo>& info, const std::vector<Crossing>& cr) {
  std::vector<bool> t(cr.size(), false);
  for (std::size_t k = 0; k < cr.size(); ++k) {
    t[k] = MatTie(info[static_cast<std::size_t>(cr[k].bar_a.value())],
                  info[static_cast<std::size_t>(cr[k].bar_b.value())]);
  }
  return t;
}

bool IsMat(const BarInfo& b) { return b.role == Role::kMatX || b.role == Role::kMatY; }

bool Perpendicular(const Crossing& c) { return std::abs(c.dir_a_Cage.dot(c.dir_b_Cage)) < 0.5; }

// For every bar of role `role`: its perpendicular crossings with bars accepted by `other`, split
// into the two halves of the bar (legs), sorted by arc length on the bar. Calls `pick` with the
// crossing indices of each leg (leg 0 = first half of the centreline).
void PerLeg(const Cage& cage, const std::vector<BarInfo>& info, const std::vector<Crossing>& cr,
            Role role, const std::function<bool(const BarInfo&)>& other,
            const std::function<void(int leg, const std::vector<std::size_t>&)>& pick) {
  std::map<std::int64_t, std::vector<std::pair<double, std::size_t>>> per_bar;
  for (std::size_t k = 0; k < cr.size(); ++k) {
    const auto a = static_cast<std::size_t>(cr[k].bar_a.value());
    const auto b = static_cast<std::size_t>(cr[k].bar_b.value());
    if (!Perpendicular(cr[k])) continue;
    if (info[a].role == role && other(info[b])) per_bar[cr[k].bar_a.value()].push_back({cr[k].s_a_m, k});
    if (info[b].role == role && other(info[a])) per_bar[cr[k].bar_b.value()].push_back({cr[k].s_b_m, k});
  }
  for (auto& [id, list] : per_bar) {
    std::sort(list.begin(), list.end());
    const double half = 0.5 * cage.bars[static_cast<std::size_t>(id)].length_m();
    std::vector<std::size_t> legs[2];
    for (const auto& [s, k] : list) legs[s < half ? 0 : 1].push_back(k);
    pick(0, legs[0]);
    pick(1, legs[1]);
  }
}

// Fills the supplementary data from the bars, their roles and the tie selection.
Cage Finalize(Builder& builder, const TieSelector& select, const Vector3d& centre_Cage,
              bool open_below = false) {
  Cage& cage = builder.cage();
  const std::vector<BarInfo>& info = builder.info();
  const std::size_t n = cage.bars.size();
  CrossingOptions options;
  options.gap_tolerance_m = builder.gap() + 0.001;
  const std::vector<Crossing> crossings = FindCrossings(cage, options);
  const std::vector<bool> tied = select(cage, info, crossings);

  SupplementaryData sup;
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return info[a].stage < info[b].stage; });
  std::vector<std::size_t> pos(n);
  for (std::size_t k = 0; k < n; ++k) {
    pos[order[k]] = k;
    sup.installation_order.push_back(cage.bars[order[k]].id);
  }

  // Grips.
  std::vector<geometry::SampledCurve> curves;
  curves.reserve(n);
  for (const auto& bar : cage.bars) curves.push_back(bar.SampledCenterline_Cage());
  std::vector<std::vector<Vector3d>> grip_points(n);
  // Where each bar crosses another (arc length along it): the gripper's fingers must keep clear.
  std::vector<std::vector<double>> crossing_s(n);
  for (const Crossing& c : crossings) {
    crossing_s[static_cast<std::size_t>(c.bar_a.value())].push_back(c.s_a_m);
    crossing_s[static_cast<std::size_t>(c.bar_b.value())].push_back(c.s_b_m);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const auto& specs = info[i].grips;
    for (std::size_t k = 0; k < specs.size(); ++k) {
      const GripSpec& g = specs[k];
      const CurvePoint cp0 =
          g.fraction >= 0.0 ? AtFraction(curves[i], g.fraction) : NearestOnCurve(curves[i], g.p_Cage);
      const CurvePoint cp = ClearOfCrossings(curves[i], cp0, crossing_s[i]);
      Vector3d z_hint = g.z_hint;
      if (g.radial) {
        Vector3d radial = cp.p - g.p_Cage;
        radial.x() = 0.0;
        z_hint = -radial.normalized();
      }
      const RigidTransform X_CageGrip = FrameAt(cp.p, cp.tangent, z_hint);
      GripPoint gp;
      gp.bar = cage.bars[i].id;
      gp.robot = k == 0 ? 0 : 2;
      gp.X_RebarGrip = cage.bars[i].X_CageRebar.inverse() * X_CageGrip;
      sup.grips.push_back(gp);
      grip_points[i].push_back(cp.p);
    }
  }

  // Ties: bar_a placed earlier, bar_b the bar being tied in.
  struct Draft {
    std::size_t crossing;
    std::size_t a, b;  // bar indices
    double s_b;
  };
  std::vector<std::vector<Draft>> per_bar(n);
  for (std::size_t k = 0; k < crossings.size(); ++k) {
    if (!tied[k]) continue;
    const Crossing& c = crossings[k];
    std::size_t a = static_cast<std::size_t>(c.bar_a.value());
    std::size_t b = static_cast<std::size_t>(c.bar_b.value());
    double s_b = c.s_b_m;
    if (pos[a] > pos[b]) {
      std::swap(a, b);
      s_b = c.s_a_m;
    }
    per_bar[b].push_back({k, a, b, s_b});
  }
  std::int64_t next_tie = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t b = order[k];
    std::vector<Draft>& drafts = per_bar[b];
    // Tie order and releases (the cell's gantries share the x rails, so the tying robot works
    // between the two placing robots while both hold the bar):
    //   phase 0: ties between the grips, clear of both grippers, both robots holding;
    //   phase 1: robot 1 lets go and leaves; the ties on its side (x below the grip of robot 1
    //            plus the gripper clearance), from the grip outwards;
    //   phase 2: robot 3 lets go and leaves; the ties on its side, from the grip outwards.
    // A bar whose grips are at nearly the same x (a link across the cage) has no sides: only
    // the ties near a gripper wait for its release. When fewer than two ties would be made
    // before the first release, the ones closest to the middle move into phase 0 (the bar must
    // hold by two ties before a robot lets go; the planner reports a tie it cannot reach).
    const auto& gp = grip_points[b];
    const bool sided = gp.size() == 2 && gp[1].x() - gp[0].x() > 2.0 * kReleaseDistanceM;
    auto phase_of = [&](const Draft& d) -> int {
      const Vector3d& p = crossings[d.crossing].p_Cage;
      if (sided) {
        if (p.x() < gp[0].x() + kReleaseDistanceM) return 1;
        if (p.x() > gp[1].x() - kReleaseDistanceM) return 2;
        return 0;
      }
      for (std::size_t g = 0; g < gp.size(); ++g) {
        if ((p - gp[g]).norm() < kReleaseDistanceM) return g == 0 ? 1 : 2;
      }
      return 0;
    };
    // Distance from the middle of the grips along x (sided) or along the bar.
    const double x_mid = gp.size() == 2 ? 0.5 * (gp[0].x() + gp[1].x()) : 0.0;
    auto from_middle = [&](const Draft& d) {
      return sided ? std::abs(crossings[d.crossing].p_Cage.x() - x_mid) : d.s_b;
    };
    std::vector<int> phase(drafts.size());
    for (std::size_t i = 0; i < drafts.size(); ++i) phase[i] = phase_of(drafts[i]);
    int in_phase0 = static_cast<int>(std::count(phase.begin(), phase.end(), 0));
    while (in_phase0 < 2 && in_phase0 < static_cast<int>(drafts.size())) {
      std::size_t best = drafts.size();
      for (std::size_t i = 0; i < drafts.size(); ++i) {
        if (phase[i] != 0 && (best == drafts.size() || from_middle(drafts[i]) < from_middle(drafts[best]))) best = i;
      }
      phase[best] = 0;
      ++in_phase0;
    }
    std::vector<std::size_t> idx(drafts.size());
    for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t x, std::size_t y) {
      if (phase[x] != phase[y]) return phase[x] < phase[y];
      return from_middle(drafts[x]) < from_middle(drafts[y]);
    });
    std::vector<Draft> sorted;
    std::vector<int> sorted_phase;
    for (std::size_t i : idx) {
      sorted.push_back(drafts[i]);
      sorted_phase.push_back(phase[i]);
    }
    drafts = std::move(sorted);
    TieInstruction instr;
    instr.bar = cage.bars[b].id;
    bool released[3] = {false, false, false};
    for (std::size_t di = 0; di < drafts.size(); ++di) {
      const Draft& d = drafts[di];
      const Crossing& c = crossings[d.crossing];
      TiePoint tie;
      tie.id = TieId(next_tie++);
      tie.bar_a = cage.bars[d.a].id;
      tie.bar_b = cage.bars[d.b].id;
      const bool a_is_ca = c.bar_a == tie.bar_a;
      const Vector3d dir_a = a_is_ca ? c.dir_a_Cage : c.dir_b_Cage;
      const Vector3d dir_b = a_is_ca ? c.dir_b_Cage : c.dir_a_Cage;
      Vector3d nrm = dir_a.cross(dir_b);
      if (nrm.norm() < 1e-6) {
        nrm = kZ - kZ.dot(dir_a) * dir_a;
        if (nrm.norm() < 1e-6) nrm = kY - kY.dot(dir_a) * dir_a;
      }
      nrm.normalize();
      // Approach: from above when the bars lie in a horizontal-ish plane (mats), else from the
      // outside of the cage (vertical faces, beam and column sides). A cage that is open below
      // (built on a jig) is approached from the outside everywhere, its bottom from below.
      Vector3d approach = nrm;
      if (std::abs(nrm.z()) >= 0.5 && !open_below) {
        if (approach.z() > 0) approach = -approach;
      } else if (approach.dot(c.p_Cage - centre_Cage) > 0) {
        approach = -approach;
      }
      tie.X_CageTie = FrameAt(c.p_Cage, dir_a, approach);
      const int robot = sorted_phase[di] == 1 ? 0 : sorted_phase[di] == 2 ? 2 : -1;
      if (robot >= 0 && !released[robot]) {
        instr.releases.push_back({tie.id, robot});
        released[robot] = true;
      }
      instr.tie_order.push_back(tie.id);
      sup.ties.push_back(tie);
    }
    sup.tie_instructions.push_back(std::move(instr));
  }
  // Ties listed by id.
  cage.supplementary = std::move(sup);
  return std::move(cage);
}

// U-bar: web from `web_bottom` to `web_top` (centreline corners), both legs `leg_vec` long from
// the web towards the leg ends. Vertices start at the end of the bottom leg.
std::vector<Vector3d> UBar(const Vector3d& web_bottom, const Vector3d& web_top,
                           const Vector3d& leg_vec) {
  return {web_bottom + leg_vec, web_bottom, web_top, web_top + leg_vec};
}

// Installation rank of the k-th of n closed links slid on over the longitudinal bars along x:
// from the middle outwards, alternating ends (middle 0, next towards +x 1, next towards -x 2,
// ...), so that each one slides on from the nearer end past no link already in place.
int SlideOnRank(int k, int n) {
  const int mid = (n - 1) / 2;
  const int off = k - mid;
  return off <= 0 ? -2 * off : 2 * off - 1;
}

// A jig (variant "jig" of rc1, rc2, rc3): the cage raised `height_m` above the table on two
// posts beyond the ends of its straight bars along x.
struct JigSpec {
  double height_m, post_clearance_m, post_offset_m, post_thickness_m;
};

// Adds the two posts of `jig` to the cage built so far: 0.5 thickness + offset beyond the bar
// ends x0 and x1, `width_m` across y centred on `y_centre`, their tops post_clearance_m below
// the lowest bar surface (a link slid off an end passes over them), their feet height_m below
// it (on the table). `who` names the parameter struct in errors.
void AddJigPosts(Builder& B, const JigSpec& jig, const std::string& who, double x0, double x1,
                 double y_centre, double width_m) {
  Require(jig.height_m > jig.post_clearance_m, (who + ".jig_height_m").c_str(), jig.height_m);
  Require(jig.post_thickness_m > 0, (who + ".jig_post_thickness_m").c_str(), jig.post_thickness_m);
  double z_low = std::numeric_limits<double>::infinity();
  for (const Rebar& bar : B.cage().bars) {
    for (const Vector3d& q : bar.SampledCenterline_Cage().points) {
      z_low = std::min(z_low, q.z() - 0.5 * bar.diameter_m);
    }
  }
  const double top = z_low - jig.post_clearance_m, bottom = z_low - jig.height_m;
  const double off = jig.post_offset_m + 0.5 * jig.post_thickness_m;
  for (double x : {x0 - off, x1 + off}) {
    B.AddSupport({x, y_centre, 0.5 * (top + bottom)}, {jig.post_thickness_m, width_m, top - bottom}, "jig-post");
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
Cage GenerateRc1(const Rc1Params& p) {
  Require(p.length_m > 0.2, "Rc1Params.length_m", p.length_m);
  Require(p.width_m > 0.05, "Rc1Params.width_m", p.width_m);
  Require(p.height_m > 0.05, "Rc1Params.height_m", p.height_m);
  Require(p.cover_m >= 0, "Rc1Params.cover_m", p.cover_m);
  Require(p.stirrup_spacing_max_m > 0, "Rc1Params.stirrup_spacing_max_m", p.stirrup_spacing_max_m);
  Require(p.bottom_count >= 2, "Rc1Params.bottom_count", p.bottom_count);
  Require(p.top_count >= 2, "Rc1Params.top_count", p.top_count);
  Require(p.crossing_gap_m >= 0, "Rc1Params.crossing_gap_m", p.crossing_gap_m);
  for (double d : {p.bottom_diameter_m, p.top_diameter_m, p.skin_diameter_m, p.stirrup_diameter_m}) {
    Require(d > 0, "Rc1Params diameter", d);
  }
  Builder B("rc1", p.crossing_gap_m);
  const double g = p.crossing_gap_m, c = p.cover_m, L = p.length_m, W = p.width_m, H = p.height_m;
  const double dS = p.stirrup_diameter_m, rS = MinCenterlineBendRadiusM(dS);
  const double u0 = c + dS / 2, u1 = W - c - dS / 2, v0 = c + dS / 2, v1 = H - c - dS / 2;
  const double delta = 0.5 * (dS + 0.001);
  const int n_st = CountFor(L - 2 * p.stirrup_end_distance_m, p.stirrup_spacing_max_m);
  const std::vector<double> xs = Spread(p.stirrup_end_distance_m, L - p.stirrup_end_distance_m, n_st);
  // Installation (rebar-domain.md §6.3 "or the stirrups slid on"): the longitudinal bars first
  // (stages 0-4), then the closed stirrups slid on over them along x, from the middle of the
  // beam outwards, alternating ends, so that each stirrup slides on from the nearer end past no
  // other stirrup. The other way round, a longitudinal bar threaded through closed stirrups, a
  // gripper holding it would have to pass every stirrup (that needs regrasping, which the
  // planner does not do).
  for (int k = 0; k < n_st; ++k) {
    BarInfo bi{Role::kLink, 0, k, n_st, 10 + SlideOnRank(k, n_st), {}};
    const double vm = 0.5 * (v0 + v1);
    bi.grips = {GripSpec{-1, {xs[k], u0, vm}, kY, false}, GripSpec{-1, {xs[k], u1, vm}, -kY, false}};
    B.Add("D", ShapeKind::kClosedLink, dS,
          ClosedLink({xs[k], 0, 0}, kY, kZ, kX, u0, u1, v0, v1, rS, p.hook_tail_diameters * dS,
                     delta, k % 2 == 1),
          rS, bi);
  }
  const double x0 = c, x1 = L - c;
  auto longitudinal = [&](const std::string& group, double d, double y, double z, bool corner,
                          int stage, int index) {
    BarInfo bi{corner ? Role::kLongCorner : Role::kLongOther, 0, index, 0, stage, {}};
    B.AddStraight(group, d, {x0, y, z}, {x1, y, z}, bi);
  };
  // Bottom: corners in the stirrup corners, the others on the bottom leg.
  {
    const double d = p.bottom_diameter_m;
    const double t = CornerInset(rS, dS / 2 + g + kChordMargin + d / 2);
    const double z_mid = v0 + dS / 2 + g + d / 2;
    const std::vector<double> ys = Spread(u0 + t, u1 - t, p.bottom_count);
    for (int i = 0; i < p.bottom_count; ++i) {
      const bool corner = i == 0 || i == p.bottom_count - 1;
      longitudinal("A", d, ys[i], corner ? v0 + t : z_mid, corner, corner ? 0 : 1, i);
    }
  }
  // Skin bars at mid-height against the side legs.
  {
    const double d = p.skin_diameter_m;
    const double off = dS / 2 + g + d / 2;
    longitudinal("C", d, u0 + off, H / 2, false, 2, 0);
    longitudinal("C", d, u1 - off, H / 2, false, 2, 1);
  }
  // Top.
  {
    const double d = p.top_diameter_m;
    const double t = CornerInset(rS, dS / 2 + g + kChordMargin + d / 2);
    const double z_mid = v1 - (dS / 2 + g + d / 2);
    const std::vector<double> ys = Spread(u0 + t, u1 - t, p.top_count);
    for (int i = 0; i < p.top_count; ++i) {
      const bool corner = i == 0 || i == p.top_count - 1;
      longitudinal("B", d, ys[i], corner ? v1 - t : z_mid, corner, corner ? 3 : 4, i);
    }
  }
  // Ties: every corner bar at every stirrup; the other bars at alternate stirrups.
  const TieSelector select = [](const Cage&, const std::vector<BarInfo>& info,
                                const std::vector<Crossing>& cr) {
    std::vector<bool> t(cr.size(), false);
    for (std::size_t k = 0; k < cr.size(); ++k) {
      const BarInfo& a = info[static_cast<std::size_t>(cr[k].bar_a.value())];
      const BarInfo& b = info[static_cast<std::size_t>(cr[k].bar_b.value())];
      const BarInfo* link = a.role == Role::kLink ? &a : b.role == Role::kLink ? &b : nullptr;
      const BarInfo* bar = link == &a ? &b : &a;
      if (!link || bar->role == Role::kLink) continue;
      t[k] = bar->role == Role::kLongCorner || link->index % 2 == 0;
    }
    return t;
  };
  const bool on_jig = p.jig_height_m > 0;
  if (on_jig) {
    AddJigPosts(B, {p.jig_height_m, p.jig_post_clearance_m, p.jig_post_offset_m, p.jig_post_thickness_m},
                "Rc1Params", x0, x1, W / 2, W);
  }
  return Finalize(B, select, {L / 2, W / 2, H / 2}, on_jig);
}

// ---------------------------------------------------------------------------------------------
Cage GenerateRc2(const Rc2Params& p) {
  Require(p.length_m > 0.2, "Rc2Params.length_m", p.length_m);
  Require(p.width_m > 0.08, "Rc2Params.width_m", p.width_m);
  Require(p.cover_m >= 0, "Rc2Params.cover_m", p.cover_m);
  Require(p.level_spacing_max_m > 0.03, "Rc2Params.level_spacing_max_m", p.level_spacing_max_m);
  Require(p.vertical_diameter_m > 0, "Rc2Params.vertical_diameter_m", p.vertical_diameter_m);
  Require(p.link_diameter_m > 0, "Rc2Params.link_diameter_m", p.link_diameter_m);
  Require(p.crossing_gap_m >= 0, "Rc2Params.crossing_gap_m", p.crossing_gap_m);
  Builder B("rc2", p.crossing_gap_m);
  const double g = p.crossing_gap_m, c = p.cover_m, L = p.length_m, W = p.width_m;
  const double dS = p.link_diameter_m, rS = MinCenterlineBendRadiusM(dS), dV = p.vertical_diameter_m;
  const double u0 = c + dS / 2, u1 = W - c - dS / 2;
  const double mid = W / 2;
  const double delta = 0.5 * (dS + 0.001);
  // The diamond sits beside the square, far enough that neither touches the other.
  const double diamond_offset = dS + g + 2 * delta + 0.002;
  const int n_lv = CountFor(L - 2 * p.level_end_distance_m, p.level_spacing_max_m);
  const std::vector<double> xs = Spread(p.level_end_distance_m, L - p.level_end_distance_m, n_lv);
  const double t_corner = CornerInset(rS, dS / 2 + g + kChordMargin + dV / 2);
  const double mid_off = dS / 2 + g + kChordMargin + dV / 2;  // mid bars from the square legs
  const double m_lo = u0 + mid_off, m_hi = u1 - mid_off;       // mid bars' coordinates
  const double t_diamond = CornerInset(rS, dS / 2 + g + kChordMargin + dV / 2);
  const double reach = t_diamond * std::sqrt(2.0);  // mid bar centre to diamond vertex
  // On the table: squares, diamonds, corner verticals, mid-face verticals (threaded). On a jig
  // (jig_height_m > 0): the 8 verticals first, held at their ends by the jig, then level by level
  // the square and the diamond slid on over them along x, from the middle outwards, alternating
  // ends (as rc1's stirrups); of a level the one nearer the middle first (the diamond lies on
  // the +x side of its square).
  const bool on_jig = p.jig_height_m > 0;
  auto level_stage = [&](int k, bool diamond) {
    if (!on_jig) return diamond ? 1 : 0;
    const bool plus_side = k > (n_lv - 1) / 2;
    return 10 + 2 * SlideOnRank(k, n_lv) + (diamond != plus_side ? 0 : 1);
  };
  for (int k = 0; k < n_lv; ++k) {
    BarInfo bi{Role::kLink, 0, k, n_lv, level_stage(k, false), {}};
    bi.grips = {GripSpec{-1, {xs[k], u0, mid}, kY, false}, GripSpec{-1, {xs[k], u1, mid}, -kY, false}};
    B.Add("B", ShapeKind::kClosedLink, dS,
          ClosedLink({xs[k], 0, 0}, kY, kZ, kX, u0, u1, u0, u1, rS, p.hook_tail_diameters * dS,
                     delta, k % 2 == 1),
          rS, bi);
  }
  for (int k = 0; k < n_lv; ++k) {
    const double x = xs[k] + diamond_offset;
    const Vector3d left(x, m_lo - reach, mid), bottom(x, mid, m_lo - reach), top(x, mid, m_hi + reach);
    const double side = (bottom - left).norm();
    const Vector3d eu = (bottom - left).normalized(), ev = (top - left).normalized();
    BarInfo bi{Role::kDiamond, 0, k, n_lv, level_stage(k, true), {}};
    const Vector3d centre(x, mid, mid);
    const Vector3d m1 = 0.5 * (left + top), m2 = top + 0.5 * (bottom - left);
    bi.grips = {GripSpec{-1, m1, (centre - m1).normalized(), false},
                GripSpec{-1, m2, (centre - m2).normalized(), false}};
    B.Add("C", ShapeKind::kClosedLink, dS,
          ClosedLink(left, eu, ev, kX, 0.0, side, 0.0, side, rS, p.hook_tail_diameters * dS, delta,
                     false),
          rS, bi);
  }
  const double x0 = c, x1 = L - c;
  int idx = 0;
  for (const auto& [y, z] : std::vector<std::pair<double, double>>{
           {u0 + t_corner, u0 + t_corner}, {u1 - t_corner, u0 + t_corner},
           {u1 - t_corner, u1 - t_corner}, {u0 + t_corner, u1 - t_corner}}) {
    B.AddStraight("A", dV, {x0, y, z}, {x1, y, z}, BarInfo{Role::kLongCorner, 0, idx++, 4, on_jig ? 0 : 2, {}});
  }
  idx = 0;
  for (const auto& [y, z] : std::vector<std::pair<double, double>>{
           {mid, m_lo}, {m_hi, mid}, {mid, m_hi}, {m_lo, mid}}) {
    B.AddStraight("A", dV, {x0, y, z}, {x1, y, z}, BarInfo{Role::kLongOther, 0, idx++, 4, on_jig ? 1 : 3, {}});
  }
  // Ties: corner bars at every square, mid bars at every diamond and at alternate squares.
  const TieSelector select = [](const Cage&, const std::vector<BarInfo>& info,
                                const std::vector<Crossing>& cr) {
    std::vector<bool> t(cr.size(), false);
    for (std::size_t k = 0; k < cr.size(); ++k) {
      const BarInfo& a = info[static_cast<std::size_t>(cr[k].bar_a.value())];
      const BarInfo& b = info[static_cast<std::size_t>(cr[k].bar_b.value())];
      const bool a_link = a.role == Role::kLink || a.role == Role::kDiamond;
      const bool b_link = b.role == Role::kLink || b.role == Role::kDiamond;
      if (a_link == b_link) continue;
      const BarInfo& link = a_link ? a : b;
      const BarInfo& bar = a_link ? b : a;
      if (link.role == Role::kDiamond) t[k] = bar.role == Role::kLongOther;
      else t[k] = bar.role == Role::kLongCorner || link.index % 2 == 0;
    }
    return t;
  };
  if (on_jig) {
    AddJigPosts(B, {p.jig_height_m, p.jig_post_clearance_m, p.jig_post_offset_m, p.jig_post_thickness_m},
                "Rc2Params", x0, x1, W / 2, W);
  }
  return Finalize(B, select, {L / 2, W / 2, W / 2}, on_jig);
}

// ---------------------------------------------------------------------------------------------
Cage GenerateRc3(const Rc3Params& p) {
  Require(p.length_m > 0.2, "Rc3Params.length_m", p.length_m);
  Require(p.pile_diameter_m > p.vertical_circle_diameter_m, "Rc3Params.pile_diameter_m",
          p.pile_diameter_m);
  Require(p.vertical_circle_diameter_m > 0.05, "Rc3Params.vertical_circle_diameter_m",
          p.vertical_circle_diameter_m);
  Require(p.vertical_count >= 3, "Rc3Params.vertical_count", p.vertical_count);
  Require(p.hoop_spacing_max_m > 0.02, "Rc3Params.hoop_spacing_max_m", p.hoop_spacing_max_m);
  Require(p.crossing_gap_m >= 0, "Rc3Params.crossing_gap_m", p.crossing_gap_m);
  for (double d : {p.vertical_diameter_m, p.hoop_diameter_m, p.ring_diameter_m}) {
    Require(d > 0, "Rc3Params diameter", d);
  }
  Builder B(p.helix ? "rc3-helix" : "rc3", p.crossing_gap_m);
  const double g = p.crossing_gap_m, L = p.length_m, D = p.pile_diameter_m;
  const double yc = D / 2, zc = D / 2;
  const double Rv = p.vertical_circle_diameter_m / 2, dV = p.vertical_diameter_m;
  const double dH = p.hoop_diameter_m, dR = p.ring_diameter_m;
  const double Rh = Rv + dV / 2 + g + kChordMargin + dH / 2;  // verticals sit inside the hoops
  const double Rr = Rv - dV / 2 - g - dR / 2;                 // rings inside the verticals
  const int nv = p.vertical_count;
  const double seam = kPi / 2 + kPi / nv;  // between two verticals
  auto at = [&](double x, double r, double th) {
    return Vector3d(x, yc + r * std::cos(th), zc + r * std::sin(th));
  };
  // Closed circle as a circumscribed octagon with the circle's radius at every corner: exact arcs.
  auto circle = [&](double x, double r) {
    constexpr int kN = 8;
    std::vector<Vector3d> v{at(x, r, seam)};
    for (int k = 0; k < kN; ++k) v.push_back(at(x, r / std::cos(kPi / kN), seam + (k + 0.5) * 2 * kPi / kN));
    v.push_back(at(x, r, seam));
    return v;
  };
  auto ring_grips = [&](double x, double r) {
    const double a = 50.0 * kPi / 180.0;
    return std::vector<GripSpec>{GripSpec{-1, at(x, r, kPi / 2 + a), (Vector3d(x, yc, zc) - at(x, r, kPi / 2 + a)).normalized(), false},
                                 GripSpec{-1, at(x, r, kPi / 2 - a), (Vector3d(x, yc, zc) - at(x, r, kPi / 2 - a)).normalized(), false}};
  };
  // On the table: rings, hoops, verticals (threaded). On a jig (jig_height_m > 0, hoops only):
  // the verticals first, held at their ends by the jig; then the rings (slid in along x inside
  // them) and the hoops (slid on over them) together, from the middle outwards by their
  // distance from the middle, so that each slides in from the nearer end past none in place.
  // A ring's gripper reaches out between the verticals past the hoops, a hoop's in past the
  // verticals: neither passes the other.
  const bool on_jig = p.jig_height_m > 0;
  Require(!(on_jig && p.helix), "Rc3Params.jig_height_m (a helix cannot be slid on)", p.jig_height_m);
  const double h0 = p.hoop_end_distance_m, h1 = L - p.hoop_end_distance_m;
  const std::vector<double> hoop_xs = Spread(h0, h1, CountFor(h1 - h0, p.hoop_spacing_max_m));
  // On the jig a ring is not put in the plane of a hoop (rc3's middle ring lies in the middle
  // hoop's plane: the gripper of the one slid in second would meet the other): each ring moves
  // to the nearest midpoint between two hoops (at most half a hoop spacing).
  std::vector<double> ring_xs;
  for (double x : p.ring_positions_m) {
    Require(x > 0 && x < L, "Rc3Params.ring_positions_m", x);
    double best = x, best_d = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; on_jig && k + 1 < hoop_xs.size(); ++k) {
      const double m = 0.5 * (hoop_xs[k] + hoop_xs[k + 1]);
      if (std::abs(m - x) < best_d - 1e-12) {
        best_d = std::abs(m - x);
        best = m;
      }
    }
    ring_xs.push_back(best);
  }
  // Jig stage of a closed bar at x: 10 + its rank among all rings and hoops by distance from the
  // middle (then by x).
  auto slide_stage = [&](double x) {
    int rank = 0;
    const auto key = [&](double y) { return std::make_pair(std::abs(y - L / 2), y); };
    for (double y : ring_xs) rank += key(y) < key(x) ? 1 : 0;
    for (double y : hoop_xs) rank += !p.helix && key(y) < key(x) ? 1 : 0;
    return 10 + rank;
  };
  int ri = 0;
  for (double x : ring_xs) {
    const int stage = on_jig ? slide_stage(x) : 0;
    BarInfo bi{Role::kRing, 0, ri++, static_cast<int>(ring_xs.size()), stage, ring_grips(x, Rr)};
    B.Add("C", ShapeKind::kHoop, dR, circle(x, Rr), Rr, bi);
  }
  if (!p.helix) {
    const int nh = static_cast<int>(hoop_xs.size());
    const std::vector<double>& xs = hoop_xs;
    for (int k = 0; k < nh; ++k) {
      BarInfo bi{Role::kHoop, 0, k, nh, on_jig ? slide_stage(xs[k]) : 1, ring_grips(xs[k], Rh)};
      B.Add("B", ShapeKind::kHoop, dH, circle(xs[k], Rh), Rh, bi);
    }
  } else {
    const int turns = static_cast<int>(std::ceil((h1 - h0) / p.hoop_spacing_max_m - 1e-9));
    const double pitch = (h1 - h0) / turns;
    // Pre-sampled: sagitta of each chord at most half the chord error.
    const int per_turn = static_cast<int>(
        std::ceil(kPi / std::acos(1.0 - 0.5 * geometry::kDefaultChordErrorM / Rh)));
    std::vector<Vector3d> v;
    for (int i = 0; i <= turns * per_turn; ++i) {
      const double f = static_cast<double>(i) / per_turn;
      v.push_back(at(h0 + pitch * f, Rh, seam + 2 * kPi * f));
    }
    BarInfo bi{Role::kHelix, 0, 0, 1, 1, {}};
    bi.grips = {GripSpec{0.22, {0, yc, zc}, -kZ, true}, GripSpec{0.78, {0, yc, zc}, -kZ, true}};
    B.Add("B", ShapeKind::kHelix, dH, v, 0.0, bi);
  }
  for (int k = 0; k < nv; ++k) {
    const double th = kPi / 2 + 2 * kPi * k / nv;
    B.AddStraight("A", dV, at(p.end_cover_m, Rv, th), at(L - p.end_cover_m, Rv, th),
                  BarInfo{Role::kVertical, 0, k, nv, on_jig ? 0 : 2, {}});
  }
  // Ties: rings at every crossing; hoops at alternate verticals (a checkerboard along the
  // pile); the helix at alternate crossings along it.
  const TieSelector select = [](const Cage&, const std::vector<BarInfo>& info,
                                const std::vector<Crossing>& cr) {
    std::vector<bool> t(cr.size(), false);
    std::vector<std::pair<double, std::size_t>> helix;
    for (std::size_t k = 0; k < cr.size(); ++k) {
      const BarInfo& a = info[static_cast<std::size_t>(cr[k].bar_a.value())];
      const BarInfo& b = info[static_cast<std::size_t>(cr[k].bar_b.value())];
      const BarInfo* v = a.role == Role::kVertical ? &a : b.role == Role::kVertical ? &b : nullptr;
      if (!v) continue;
      const BarInfo& o = v == &a ? b : a;
      if (o.role == Role::kRing) t[k] = true;
      if (o.role == Role::kHoop) t[k] = (o.index + v->index) % 2 == 0;
      if (o.role == Role::kHelix) helix.push_back({&o == &a ? cr[k].s_a_m : cr[k].s_b_m, k});
    }
    std::sort(helix.begin(), helix.end());
    for (std::size_t i = 0; i < helix.size(); i += 2) t[helix[i].second] = true;
    return t;
  };
  if (on_jig) {
    AddJigPosts(B, {p.jig_height_m, p.jig_post_clearance_m, p.jig_post_offset_m, p.jig_post_thickness_m},
                "Rc3Params", p.end_cover_m, L - p.end_cover_m, yc, D);
  }
  return Finalize(B, select, {L / 2, yc, zc}, on_jig);
}

// ---------------------------------------------------------------------------------------------
Cage GenerateRc4(const Rc4Params& p) {
  Require(p.length_m > 0.4, "Rc4Params.length_m", p.length_m);
  Require(p.width_m > 0.4, "Rc4Params.width_m", p.width_m);
  Require(p.depth_m > 0.1, "Rc4Params.depth_m", p.depth_m);
  Require(p.cover_m >= 0, "Rc4Params.cover_m", p.cover_m);
  Require(p.bottom_spacing_max_m > 0.02, "Rc4Params.bottom_spacing_max_m", p.bottom_spacing_max_m);
  Require(p.top_spacing_max_m > 0.02, "Rc4Params.top_spacing_max_m", p.top_spacing_max_m);
  Require(p.u_leg_m > 0.05, "Rc4Params.u_leg_m", p.u_leg_m);
  Require(p.crossing_gap_m >= 0, "Rc4Params.crossing_gap_m", p.crossing_gap_m);
  for (double d : {p.bottom_diameter_m, p.top_diameter_m, p.u_diameter_m}) {
    Require(d > 0, "Rc4Params diameter", d);
  }
  Builder B("rc4", p.crossing_gap_m);
  const double g = p.crossing_gap_m, c = p.cover_m, L = p.length_m, W = p.width_m, H = p.depth_m;
  const double d0 = p.bottom_diameter_m, d1 = p.top_diameter_m, dU = p.u_diameter_m;
  const double rU = MinCenterlineBendRadiusM(dU);
  // Layers: bottom x (lowest), bottom y, top y, top x (uppermost).
  const double z_bx = c + d0 / 2, z_by = z_bx + d0 + g, z_tx = H - c - d1 / 2, z_ty = z_tx - d1 - g;
  // Bars end one U diameter inside the cover (the U webs are there).
  const double end = c + dU;
  const double in0 = c + dU / 2 + rU + std::max(d0, d1) / 2 + g;  // first bar past the U bends
  const int nb = CountFor(L - 2 * end, p.bottom_spacing_max_m);
  const int nbx = CountFor(W - 2 * end, p.bottom_spacing_max_m);  // x-bars across y
  const int nt = CountFor(W - 2 * end, p.top_spacing_max_m);
  const std::vector<double> y_bx = Spread(c + dU + d0 / 2, W - (c + dU + d0 / 2), nbx);
  const std::vector<double> x_by = Spread(in0, L - in0, nb);
  const std::vector<double> y_tx = Spread(in0, W - in0, nt);
  const std::vector<double> x_ty = Spread(in0, L - in0, nt);
  for (int i = 0; i < nbx; ++i)
    B.AddStraight("A", d0, {end, y_bx[i], z_bx}, {L - end, y_bx[i], z_bx}, BarInfo{Role::kMatX, 0, i, nbx, 0, {}}, p.bottom_grip_fraction);
  for (int j = 0; j < nb; ++j)
    B.AddStraight("A", d0, {x_by[j], end, z_by}, {x_by[j], W - end, z_by}, BarInfo{Role::kMatY, 0, j, nb, 1, {}}, p.bottom_grip_fraction);
  // The top mat is gripped at 0.18 L / 0.82 L (not 0.22 / 0.78): at 0.22 L the fingers of a top
  // y-bar came down on the chairs it rests on (B-4, B-6, B-8: finger vs chair), and on every
  // other top x-bar only one tie lay clear of both grippers (the next one, 9 cm from the
  // grip, cannot be reached while both robots hold the bar, and a robot may let go only after
  // two ties). See docs/decisions.md, "Mat bars".
  const double top_grip = p.top_grip_fraction;
  for (int j = 0; j < nt; ++j)
    B.AddStraight("B", d1, {x_ty[j], end, z_ty}, {x_ty[j], W - end, z_ty}, BarInfo{Role::kMatY, 1, j, nt, 2, {}}, top_grip);
  for (int i = 0; i < nt; ++i)
    B.AddStraight("B", d1, {end, y_tx[i], z_tx}, {L - end, y_tx[i], z_tx}, BarInfo{Role::kMatX, 1, i, nt, 3, {}}, top_grip);
  // U-bars: one per top-mat bar on each face; the top leg laps that bar, the bottom leg rests on
  // the bottom mat (x faces) or one U diameter higher (y faces, above the x-face legs).
  const double lap = dU / 2 + g + d1 / 2;
  const double zx_lo = z_by + d0 / 2 + g + dU / 2, zy_lo = zx_lo + dU + g;
  const double web = c + dU / 2;
  int ui = 0;
  // A web on an x face is gripped from the +y side, along the face (its neighbours on that side
  // come later in the order): from outside the face one of the placing robots would have to
  // reach back past the other. A web on a y face is gripped from outside the face.
  auto add_u = [&](const Vector3d& wb, const Vector3d& wt, const Vector3d& leg, const Vector3d& grip_z,
                   const Vector3d& grip_z2, bool robot1_upper) {
    BarInfo bi{Role::kUBar, 0, ui++, 0, 4, {}};
    // Both grips on the web, 0.35 of the web from its middle (clear of the bends and of the
    // bars at the web's ends), tool axis `grip_z`: the legs lie a clear gap beside the bars they
    // close and under the crossing layer, so no parallel jaw fits around them. Robot 1 takes
    // the upper grip. Both wrists sit over the same point of the web, one above the other:
    // at a quarter of the web (0.2 m apart) the two forearms (0.087 m capsules) touched while
    // the pair carried the bar, at 0.7 of it (0.29 m) they keep clear.
    const GripSpec upper{-1, 0.5 * (wb + wt) + 0.35 * (wt - wb), grip_z, false};
    const GripSpec lower{-1, 0.5 * (wb + wt) - 0.35 * (wt - wb), grip_z2, false};
    bi.grips = robot1_upper ? std::vector<GripSpec>{upper, lower} : std::vector<GripSpec>{lower, upper};
    B.Add("C", ShapeKind::kU, dU, UBar(wb, wt, leg), rU, bi);
  };
  const double leg_len = p.u_leg_m - dU / 2;
  for (int face = 0; face < 2; ++face) {  // x = 0, x = L
    const double xw = face == 0 ? web : L - web;
    const double sx = face == 0 ? 1.0 : -1.0;
    for (int i = 0; i < nt; ++i) {
      const double y = y_tx[i] + (y_tx[i] <= W / 2 ? lap : -lap);
      if (i + 1 == nt) {
        // The last U of the face (C-11, C-22): its +y side is outside the cage, and gripped
        // from there, along the face, it plans (C-11; docs/decisions.md, "U-bars").
        add_u({xw, y, zx_lo}, {xw, y, z_tx}, {sx * leg_len, 0, 0}, -kY, -kY, true);
      } else {
        add_u({xw, y, zx_lo}, {xw, y, z_tx}, {sx * leg_len, 0, 0}, {sx, 0, 0}, {sx, 0, 0}, face == 1);
      }
    }
  }
  for (int face = 0; face < 2; ++face) {  // y = 0, y = W
    const double yw = face == 0 ? web : W - web;
    const double sy = face == 0 ? 1.0 : -1.0;
    for (int j = 0; j < nt; ++j) {
      const double x = x_ty[j] + (x_ty[j] <= L / 2 ? lap : -lap);
      add_u({x, yw, zy_lo}, {x, yw, z_ty}, {0, sy * leg_len, 0}, {0, sy, 0}, {0, sy, 0}, true);
    }
  }
  // Chairs between the mats, under top-mat y-bars, clear of the U legs.
  const double margin = c + p.u_leg_m + 0.05;
  const double zc_lo = z_by + d0 / 2, zc_hi = z_ty - d1 / 2;
  for (double y : Spread(margin, W - margin, p.chairs_y)) {
    for (double xg : Spread(margin, L - margin, p.chairs_x)) {
      // The nearest top y-bar that is itself clear of the U legs (snapping to any y-bar put
      // chairs on the x-face U-bars' bottom legs, which then could never be taken out).
      double x = xg, best = 1e9;
      for (double xt : x_ty) {
        if (xt < margin || xt > L - margin) continue;
        if (std::abs(xt - xg) < best) best = std::abs(xt - xg), x = xt;
      }
      B.AddSupport({x, y, 0.5 * (zc_lo + zc_hi)}, {p.chair_size_m, p.chair_size_m, zc_hi - zc_lo});
    }
  }
  const TieSelector select = [](const Cage& cage, const std::vector<BarInfo>& info,
                                const std::vector<Crossing>& cr) {
    std::vector<bool> t = MatTies(info, cr);
    // U-bars: 2 ties, the first and last crossing of the top leg with the top mat.
    PerLeg(cage, info, cr, Role::kUBar, [](const BarInfo& o) { return IsMat(o) && o.layer == 1; },
           [&](int leg, const std::vector<std::size_t>& ks) {
             if (leg != 1 || ks.empty()) return;
             t[ks.front()] = true;
             t[ks.back()] = true;
           });
    return t;
  };
  return Finalize(B, select, {L / 2, W / 2, H / 2});
}

// ---------------------------------------------------------------------------------------------
Cage GenerateRc5(const Rc5Params& p) {
  Require(p.length_m > 0.5, "Rc5Params.length_m", p.length_m);
  Require(p.height_m > 0.5, "Rc5Params.height_m", p.height_m);
  Require(p.thickness_m > 0.08, "Rc5Params.thickness_m", p.thickness_m);
  Require(p.cover_m >= 0, "Rc5Params.cover_m", p.cover_m);
  Require(p.spacing_max_m > 0.05, "Rc5Params.spacing_max_m", p.spacing_max_m);
  Require(p.u_leg_m > 0.05, "Rc5Params.u_leg_m", p.u_leg_m);
  Require(p.crossing_gap_m >= 0, "Rc5Params.crossing_gap_m", p.crossing_gap_m);
  for (double d : {p.bar_diameter_m, p.u_diameter_m, p.s_diameter_m}) Require(d > 0, "Rc5Params diameter", d);
  Builder B("rc5", p.crossing_gap_m);
  const double g = p.crossing_gap_m, c = p.cover_m, L = p.length_m, W = p.height_m, T = p.thickness_m;
  const double d = p.bar_diameter_m, dU = p.u_diameter_m, dS = p.s_diameter_m;
  const double rU = MinCenterlineBendRadiusM(dU), rS = MinCenterlineBendRadiusM(dS);
  // Faces: horizontals (x-bars) outer, verticals (y-bars) inner.
  const double z_x0 = c + d / 2, z_y0 = z_x0 + d + g, z_x1 = T - c - d / 2, z_y1 = z_x1 - d - g;
  const double x_end = c + dU;        // x-bars end inside the U webs
  const double y_end = c;             // y-bars run to the cover
  const double in_x = c + dU / 2 + rU + 0.01;
  const int nv = CountFor(L - 2 * x_end, p.spacing_max_m);  // verticals across x
  const int nh = CountFor(W - 2 * y_end, p.spacing_max_m);  // horizontals across y
  const std::vector<double> xv = Spread(in_x, L - in_x, nv);
  const std::vector<double> yh = Spread(c + d / 2, W - c - d / 2, nh);
  for (int i = 0; i < nh; ++i)
    B.AddStraight("A", d, {x_end, yh[i], z_x0}, {L - x_end, yh[i], z_x0}, BarInfo{Role::kMatX, 0, i, nh, 0, {}});
  for (int j = 0; j < nv; ++j)
    B.AddStraight("B", d, {xv[j], y_end, z_y0}, {xv[j], W - y_end, z_y0}, BarInfo{Role::kMatY, 0, j, nv, 1, {}});
  for (int j = 0; j < nv; ++j)
    B.AddStraight("B", d, {xv[j], y_end, z_y1}, {xv[j], W - y_end, z_y1}, BarInfo{Role::kMatY, 1, j, nv, 2, {}});
  for (int i = 0; i < nh; ++i)
    B.AddStraight("A", d, {x_end, yh[i], z_x1}, {L - x_end, yh[i], z_x1}, BarInfo{Role::kMatX, 1, i, nh, 3, {}});
  // End U-bars on the two vertical edges (x = 0, x = L), one per horizontal pair, legs lapping
  // the horizontals and crossing the verticals on their inner side.
  const double sum_u = d / 2 + g + dU / 2;
  const double zl0 = z_y0 - sum_u, zl1 = z_y1 + sum_u;
  const double dz = zl0 - z_x0;
  const double lap = std::sqrt(std::max(0.0, sum_u * sum_u - dz * dz));
  const double leg_len = p.u_leg_m - dU / 2;
  int ui = 0;
  for (int face = 0; face < 2; ++face) {
    const double xw = face == 0 ? c + dU / 2 : L - c - dU / 2;
    const double sx = face == 0 ? 1.0 : -1.0;
    for (int i = 0; i < nh; ++i) {
      const double y = yh[i] + (yh[i] <= W / 2 ? lap : -lap);
      BarInfo bi{Role::kUBar, 0, ui++, 0, 4, {}};
      const Vector3d wb(xw, y, zl0), wt(xw, y, zl1), leg(sx * leg_len, 0, 0);
      bi.grips = {GripSpec{-1, wt + leg.normalized() * (rU + 0.5 * (leg_len - rU)), -kZ, false},
                  GripSpec{-1, 0.5 * (wb + wt), {sx, 0, 0}, false}};
      B.Add("C", ShapeKind::kU, dU, UBar(wb, wt, leg), rU, bi);
    }
  }
  // S-links (Z-shaped) in yz planes beside a vertical: the lower leg crosses horizontal j of the
  // bottom face, the upper leg horizontal j+1 of the top face. Every 3rd vertical, every 2nd
  // interior horizontal (the edge horizontals have no room for a link within the cover).
  const double sum_s = d / 2 + g + dS / 2;
  const double zs0 = z_x0 + sum_s, zs1 = z_x1 - sum_s;
  // Full offset (not reduced by the 1 mm height difference as for the U legs): the link's bends
  // pass through the height of the vertical it laps.
  const double s_lap = sum_s;
  const double pitch_h = nh > 1 ? yh[1] - yh[0] : 0.1;
  const double past = d / 2 + dS / 2 + 0.015;  // leg end beyond the crossed bar
  int si = 0;
  for (int j = 1; j < nv; j += 3) {
    for (int i = 2; i + 1 < nh; i += 2) {
      const double x = xv[j] + (xv[j] <= L / 2 ? s_lap : -s_lap);
      const double y_sh = yh[i] + 0.5 * pitch_h;
      const std::vector<Vector3d> v = {{x, yh[i] - past, zs0}, {x, y_sh, zs0}, {x, y_sh, zs1},
                                       {x, yh[i + 1] + past, zs1}};
      BarInfo bi{Role::kSLink, 0, si++, 0, 5, {}};
      bi.grips = {GripSpec{-1, {x, 0.5 * (y_sh + yh[i + 1] + past), zs1}, -kZ, false},
                  GripSpec{-1, {x, y_sh, 0.5 * (zs0 + zs1)}, (xv[j] <= L / 2 ? kX : -kX), false}};
      B.Add("D", ShapeKind::kPolyline, dS, v, rS, bi);
    }
  }
  // Spacers between the faces, under top verticals, away from links and U-bars.
  const double zc_lo = z_y0 + d / 2, zc_hi = z_y1 - d / 2;
  for (double y : Spread(0.35 * W, 0.65 * W, p.chairs_y)) {
    for (double xg : Spread(0.25 * L, 0.75 * L, p.chairs_x)) {
      int best = -1;
      for (int j = 0; j < nv; ++j) {
        if ((j - 1) % 3 == 0) continue;  // verticals with S-links beside them
        if (best < 0 || std::abs(xv[j] - xg) < std::abs(xv[best] - xg)) best = j;
      }
      double yy = y;
      // Between two horizontals.
      for (int i = 0; i + 1 < nh; ++i) if (yh[i] <= y && y <= yh[i + 1]) yy = 0.5 * (yh[i] + yh[i + 1]);
      B.AddSupport({xv[best], yy, 0.5 * (zc_lo + zc_hi)}, {p.chair_size_m, p.chair_size_m, zc_hi - zc_lo});
    }
  }
  const TieSelector select = [](const Cage& cage, const std::vector<BarInfo>& info,
                                const std::vector<Crossing>& cr) {
    std::vector<bool> t = MatTies(info, cr);
    // U-bars: 2 ties, the first and last crossing of the top leg. The bottom leg lies under the
    // top leg in the U's own plane, so no tool axis perpendicular to both bars reaches it when
    // the U is placed (the table below, its own top leg above): not a tie point (issue 7.1).
    PerLeg(cage, info, cr, Role::kUBar, IsMat, [&](int leg, const std::vector<std::size_t>& ks) {
      if (leg != 1 || ks.empty()) return;
      t[ks.front()] = true;
      t[ks.back()] = true;
    });
    // S-links: both crossings with the horizontals (one per face).
    PerLeg(cage, info, cr, Role::kSLink, [](const BarInfo& o) { return o.role == Role::kMatX; },
           [&](int, const std::vector<std::size_t>& ks) {
             for (std::size_t k : ks) t[k] = true;
           });
    return t;
  };
  return Finalize(B, select, {L / 2, W / 2, T / 2});
}

// ---------------------------------------------------------------------------------------------
Cage GenerateRc6(const Rc6Params& p) {
  Require(p.length_m > 1.0, "Rc6Params.length_m", p.length_m);
  Require(p.width_m > 1.0, "Rc6Params.width_m", p.width_m);
  Require(p.depth_m > 0.1, "Rc6Params.depth_m", p.depth_m);
  Require(p.cover_m >= 0, "Rc6Params.cover_m", p.cover_m);
  Require(p.a_spacing_max_m > 0.02, "Rc6Params.a_spacing_max_m", p.a_spacing_max_m);
  Require(p.b_spacing_max_m > 0.02, "Rc6Params.b_spacing_max_m", p.b_spacing_max_m);
  Require(p.c_leg_m > 0.05, "Rc6Params.c_leg_m", p.c_leg_m);
  Require(p.crossing_gap_m >= 0, "Rc6Params.crossing_gap_m", p.crossing_gap_m);
  for (double d : {p.a_diameter_m, p.b_diameter_m, p.c_diameter_m}) Require(d > 0, "Rc6Params diameter", d);
  Builder B("rc6", p.crossing_gap_m);
  const double g = p.crossing_gap_m, c = p.cover_m, L = p.length_m, W = p.width_m, H = p.depth_m;
  const double dA = p.a_diameter_m, dB = p.b_diameter_m, dC = p.c_diameter_m;
  const double rC = MinCenterlineBendRadiusM(dC);
  const double zA0 = c + dA / 2, zB0 = zA0 + dA / 2 + g + dB / 2;
  const double zA1 = H - c - dA / 2, zB1 = zA1 - (dA / 2 + g + dB / 2);
  const double a_end = c + dC, b_end = c + dC;  // A and B end inside the U webs
  const int nA = CountFor(W - 2 * b_end, p.a_spacing_max_m);
  const int nB = CountFor(L - 2 * a_end, p.b_spacing_max_m);
  const std::vector<double> yA = Spread(c + dC + dA / 2, W - (c + dC + dA / 2), nA);
  const double xB_in = c + dC / 2 + rC + dB / 2 + g;  // first B past the U bends
  const std::vector<double> xB = Spread(xB_in, L - xB_in, nB);
  for (int i = 0; i < nA; ++i)
    B.AddStraight("A", dA, {a_end, yA[i], zA0}, {L - a_end, yA[i], zA0}, BarInfo{Role::kMatX, 0, i, nA, 0, {}});
  for (int i = 0; i < nA; ++i)
    B.AddStraight("A", dA, {a_end, yA[i], zA1}, {L - a_end, yA[i], zA1}, BarInfo{Role::kMatX, 1, i, nA, 3, {}});
  for (int j = 0; j < nB; ++j)
    B.AddStraight("B", dB, {xB[j], b_end, zB0}, {xB[j], W - b_end, zB0}, BarInfo{Role::kMatY, 0, j, nB, 1, {}});
  for (int j = 0; j < nB; ++j)
    B.AddStraight("B", dB, {xB[j], b_end, zB1}, {xB[j], W - b_end, zB1}, BarInfo{Role::kMatY, 1, j, nB, 2, {}});
  // C U-bars. Closing A (short faces): legs beside the A bars, just under/over the B layer.
  // Closing B (long faces): legs beside the B bars, just over/under the A layer.
  const double web = c + dC / 2;
  const double leg_len = p.c_leg_m - dC / 2;
  int ui = 0;
  // A web on an x face is gripped from the +y side, along the face (its neighbours on that side
  // come later in the order): from outside the face one of the placing robots would have to
  // reach back past the other. A web on a y face is gripped from outside the face.
  auto add_u = [&](const Vector3d& wb, const Vector3d& wt, const Vector3d& leg, const Vector3d& grip_z) {
    BarInfo bi{Role::kUBar, 0, ui++, 0, 4, {}};
    // Both grips on the web, 0.35 of the web from its middle (as rc4), tool axis `grip_z`: the
    // legs lie a clear gap beside the bars they close and under the crossing layer, so no
    // parallel jaw fits around them.
    bi.grips = {GripSpec{-1, 0.5 * (wb + wt) + 0.35 * (wt - wb), grip_z, false},
                GripSpec{-1, 0.5 * (wb + wt) - 0.35 * (wt - wb), grip_z, false}};
    B.Add("C", ShapeKind::kU, dC, UBar(wb, wt, leg), rC, bi);
  };
  {
    const double sum_b = dB / 2 + g + dC / 2, sum_a = dA / 2 + g + dC / 2;
    const double z0 = zB0 - sum_b, z1 = zB1 + sum_b;
    const double dz = z0 - zA0;
    const double off = std::sqrt(std::max(0.0, sum_a * sum_a - dz * dz));
    for (int face = 0; face < 2; ++face) {
      const double xw = face == 0 ? web : L - web;
      const double sx = face == 0 ? 1.0 : -1.0;
      for (int i = 0; i < nA; ++i) {
        const double y = yA[i] + (yA[i] <= W / 2 + 1e-9 ? off : -off);
        add_u({xw, y, z0}, {xw, y, z1}, {sx * leg_len, 0, 0}, -kY);  // from +y (see below)
      }
    }
  }
  {
    const double sum_a = dA / 2 + g + dC / 2, sum_b = dB / 2 + g + dC / 2;
    const double z0 = zA0 + sum_a, z1 = zA1 - sum_a;
    const double dz = z0 - zB0;
    const double off = std::sqrt(std::max(0.0, sum_b * sum_b - dz * dz));
    for (int face = 0; face < 2; ++face) {
      const double yw = face == 0 ? web : W - web;
      const double sy = face == 0 ? 1.0 : -1.0;
      for (int j = 0; j < nB; ++j) {
        const double x = xB[j] + (xB[j] <= L / 2 + 1e-9 ? off : -off);
        add_u({x, yw, z0}, {x, yw, z1}, {0, sy * leg_len, 0}, {0, sy, 0});
      }
    }
  }
  // Chairs (stools) between the mats, under top B bars, clear of the U legs.
  const double margin = c + p.c_leg_m + 0.05;
  const double zc_lo = zB0 + dB / 2, zc_hi = zB1 - dB / 2;
  for (double y : Spread(margin, W - margin, p.chairs_y)) {
    for (double xg : Spread(margin, L - margin, p.chairs_x)) {
      // The nearest top B bar that is itself clear of the U legs (see rc4).
      double x = xg, best = 1e9;
      for (double xb : xB) {
        if (xb < margin || xb > L - margin) continue;
        if (std::abs(xb - xg) < best) best = std::abs(xb - xg), x = xb;
      }
      B.AddSupport({x, y, 0.5 * (zc_lo + zc_hi)}, {p.chair_size_m, p.chair_size_m, zc_hi - zc_lo});
    }
  }
  const TieSelector select = [](const Cage& cage, const std::vector<BarInfo>& info,
                                const std::vector<Crossing>& cr) {
    std::vector<bool> t = MatTies(info, cr);
    // U-bars: 4 ties, every crossing of the top leg with the top mat. The bottom leg lies under
    // the top leg in the U's own plane: with the table below and its own top leg above, no tool
    // axis perpendicular to both bars reaches it once the U is in place (issue 7.1: a tie is
    // approached from the side that is open when it is made), so it is not a tie point.
    PerLeg(cage, info, cr, Role::kUBar, IsMat, [&](int leg, const std::vector<std::size_t>& ks) {
      if (leg != 1) return;
      for (std::size_t k : ks) t[k] = true;
    });
    return t;
  };
  return Finalize(B, select, {L / 2, W / 2, H / 2});
}

// ---------------------------------------------------------------------------------------------
Cage GenerateMiniMat(const MiniMatParams& p) {
  Require(p.length_m > 0.3, "MiniMatParams.length_m", p.length_m);
  Require(p.width_m > 0.3, "MiniMatParams.width_m", p.width_m);
  Require(p.cover_m >= 0, "MiniMatParams.cover_m", p.cover_m);
  Require(p.x_bars >= 2, "MiniMatParams.x_bars", p.x_bars);
  Require(p.y_bars >= 2, "MiniMatParams.y_bars", p.y_bars);
  Require(p.x_diameter_m > 0, "MiniMatParams.x_diameter_m", p.x_diameter_m);
  Require(p.y_diameter_m > 0, "MiniMatParams.y_diameter_m", p.y_diameter_m);
  Require(p.crossing_gap_m >= 0, "MiniMatParams.crossing_gap_m", p.crossing_gap_m);
  Builder B("mini", p.crossing_gap_m);
  const double g = p.crossing_gap_m, c = p.cover_m, L = p.length_m, W = p.width_m;
  const double dX = p.x_diameter_m, dY = p.y_diameter_m;
  // The short bars (along y) lie on the table, the long ones (along x) on top of them: the long
  // bars are tied in with the tying robot working between the two placing robots.
  const double zY = c + dY / 2, zX = zY + dY / 2 + g + dX / 2;
  const double x_in = c + 0.05, y_in = c + 0.05;
  const std::vector<double> xs = Spread(x_in, L - x_in, p.y_bars);
  const std::vector<double> ys = Spread(y_in, W - y_in, p.x_bars);
  for (int j = 0; j < p.y_bars; ++j)
    B.AddStraight("B", dY, {xs[static_cast<std::size_t>(j)], c, zY}, {xs[static_cast<std::size_t>(j)], W - c, zY},
                  BarInfo{Role::kMatY, 0, j, p.y_bars, 0, {}});
  for (int i = 0; i < p.x_bars; ++i)
    B.AddStraight("A", dX, {c, ys[static_cast<std::size_t>(i)], zX}, {L - c, ys[static_cast<std::size_t>(i)], zX},
                  BarInfo{Role::kMatX, 0, i, p.x_bars, 1, {}});
  const TieSelector select = [](const Cage&, const std::vector<BarInfo>& info,
                                const std::vector<Crossing>& cr) { return MatTies(info, cr); };
  return Finalize(B, select, {L / 2, W / 2, zX});
}

// ---------------------------------------------------------------------------------------------
std::vector<std::string> ReferenceCageNames() { return {"rc1", "rc2", "rc3", "rc4", "rc5", "rc6"}; }

std::vector<std::string> GeneratedCageNames() {
  std::vector<std::string> names = ReferenceCageNames();
  names.push_back("mini");
  return names;
}

bool IsGeneratedCageName(std::string_view name) {
  const std::vector<std::string> names = GeneratedCageNames();
  return std::find(names.begin(), names.end(), name) != names.end();
}

namespace {
// The variant "jig" of a cage whose parameters have jig_height_m: generated at that height,
// named `name`.
template <typename Params>
Cage OnJig(Cage (*generate)(const Params&), double height_m, const char* name) {
  Params p;
  p.jig_height_m = height_m;
  Cage cage = generate(p);
  cage.name = name;
  return cage;
}
}  // namespace

Cage GenerateReferenceCage(std::string_view name, std::string_view variant) {
  if (name == "rc3") {
    if (variant.empty() || variant == "hoop") return GenerateRc3({});
    if (variant == "helix") {
      Rc3Params p;
      p.helix = true;
      return GenerateRc3(p);
    }
    if (variant == "jig") return OnJig(GenerateRc3, kRc3JigHeightM, "rc3-jig");
    throw std::invalid_argument("reference cage rc3 has no variant \"" + std::string(variant) +
                                "\" (known: hoop, helix, jig)");
  }
  if (name == "rc1" && variant == "jig") return OnJig(GenerateRc1, kRc1JigHeightM, "rc1-jig");
  if (name == "rc2" && variant == "jig") return OnJig(GenerateRc2, kRc2JigHeightM, "rc2-jig");
  if (!variant.empty()) {
    throw std::invalid_argument("reference cage " + std::string(name) + " has no variant \"" +
                                std::string(variant) + "\"");
  }
  if (name == "rc1") return GenerateRc1({});
  if (name == "rc2") return GenerateRc2({});
  if (name == "rc4") return GenerateRc4({});
  if (name == "rc5") return GenerateRc5({});
  if (name == "rc6") return GenerateRc6({});
  if (name == "mini") return GenerateMiniMat({});
  throw std::invalid_argument("unknown reference cage \"" + std::string(name) +
                              "\" (known: rc1, rc2, rc3, rc4, rc5, rc6, mini)");
}

}  // namespace rebarcell::model
